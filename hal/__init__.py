"""Hardware abstraction: the simulator (hal.sim) and the real robots (hal.real)."""

from hal.image_limits import limit_opencv, limit_opencv_threads

limit_opencv()  # OpenCV reads its decoder limits once, when cv2 is first imported: set them before that
limit_opencv_threads()  # one OpenCV thread, deliberately (hal/image_limits.py)
