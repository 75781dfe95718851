"""An emulated OpenCR on a pseudo-terminal, for trying `mission doctor` and `run-mission` without a robot.

    python tests/emulators/serve_opencr.py --battery 10.2        # prints its port, e.g. /dev/pts/3
    mission doctor missions/lab.yaml --port /dev/pts/3 --camera run.mp4

It prints the port on the first line of stdout, then answers as the OpenCR with the TurtleBot3
ROS 2 firmware (tests/emulators/opencr.py) until Ctrl-C or SIGTERM. ``--link PATH`` also makes
PATH a symlink to it (a stable name such as /tmp/ttyACM0). README's doctor example runs this
(tests/test_readme.py).
"""

from __future__ import annotations

import argparse
import signal
import sys
import threading
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the `emulators` package lives in tests/

from emulators.opencr import OpenCREmulator  # noqa: E402


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="serve_opencr", description=__doc__.split("\n\n")[0])
    parser.add_argument("--battery", type=float, default=12.1, metavar="V", help="battery voltage (default 12.1)")
    parser.add_argument("--link", metavar="PATH", help="also make PATH a symlink to the pseudo-terminal")
    args = parser.parse_args(argv)
    done = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: done.set())
    with OpenCREmulator(battery_v=args.battery, link_path=args.link) as emu:
        print(emu.path, flush=True)
        while not done.wait(0.2):
            pass
    return 0


if __name__ == "__main__":
    sys.exit(main())
