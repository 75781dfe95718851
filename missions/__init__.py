"""The mission language, its loader and the commands."""

from hal.image_limits import limit_opencv

limit_opencv()  # before anything imports cv2 (see hal/image_limits.py)
