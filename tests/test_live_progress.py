"""Live progress: a status line redrawn in place when stderr is a terminal, none when it is not."""

from __future__ import annotations

import fcntl
import os
import pty
import re
import select
import struct
import subprocess
import sys
import termios
import time
from pathlib import Path

from logged_runs import lab_run

ROOT = Path(__file__).resolve().parents[1]
CLEAR = "\r\x1b[K"


def run_on_a_terminal(*args: str, timeout: float = 60.0) -> tuple[int, str]:
    """Run run-mission with stderr on a pseudo-terminal; return its exit code and what the terminal got."""
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))  # a 120-column terminal
    proc = subprocess.Popen([sys.executable, "-m", "missions.commands.cli", *args], cwd=ROOT, stdout=subprocess.DEVNULL,
                            stderr=slave, stdin=subprocess.DEVNULL)
    os.close(slave)
    chunks = []
    deadline = time.monotonic() + timeout
    try:
        while time.monotonic() < deadline:
            ready, _, _ = select.select([master], [], [], 0.1)
            if ready:
                try:
                    data = os.read(master, 65536)
                except OSError:  # the other side closed: the process is done
                    break
                if not data:
                    break
                chunks.append(data)
            elif proc.poll() is not None:
                break
    finally:
        os.close(master)
        if proc.poll() is None:
            proc.kill()
    return proc.wait(timeout=10), b"".join(chunks).decode("utf-8", "replace")


def test_a_terminal_gets_a_live_status_line_between_the_event_lines() -> None:
    code, screen = run_on_a_terminal("missions/lab.yaml", "--sim", "--no-log", "--max-time", "30")
    assert code == 1, screen  # --max-time: just after the first delivery (office 4's, 19.7-23.3 s)
    statuses = [part.split("\r")[0].split("\n")[0] for part in screen.split(CLEAR)[1:]]
    statuses = [s for s in statuses if s.strip()]
    assert len(statuses) >= 3, screen
    assert any(" s sim " in s and " s wall |" in s for s in statuses)
    assert any("| office ? |" in s for s in statuses)  # before the first patch
    assert any(re.search(r"\| office 4 (9\d|100)% \|", s) for s in statuses), statuses  # estimate and confidence
    assert any("| delivered 1/3 |" in s for s in statuses)
    assert any(s.endswith("| Follow line") for s in statuses)  # the active behaviour
    # the event lines are still there, each on a clean line, and the status is gone at the end
    assert "delivering to office 4 (confidence" in screen
    last_line = screen.rstrip("\r\n").split("\r\n")[-1]
    assert last_line.split(CLEAR)[-1].startswith("failed: --max-time of 30 s reached")  # status erased first


def test_no_status_line_when_stderr_is_not_a_terminal() -> None:
    _, summary = lab_run()  # run-mission with stderr on a pipe
    err = summary["stderr"]
    assert "\r" not in err and "\x1b" not in err
    assert "read green" in err and "delivering to office 4" in err  # one line per event, as before


def test_quiet_on_a_terminal_prints_no_status_line() -> None:
    code, screen = run_on_a_terminal("missions/lab.yaml", "--sim", "--no-log", "--max-time", "5", "--quiet")
    assert code == 1 and CLEAR not in screen and "read green" not in screen
