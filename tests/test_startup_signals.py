"""Issue 14 item 6: a SIGINT at any moment of start-up is one line and exit 130; a closed pipe is no traceback.

The console scripts start in ``missions.commands.entry``, which installs the handlers before any mission
code (NumPy, OpenCV, py_trees, pydantic: most of a second) is imported. A shell's background job
starts with SIGINT ignored; it is honoured all the same. What Python does before running any code of
ours (importing its ``site`` module, some milliseconds) is outside our reach: a signal there is
Python's own "init_import_site" error, and is not counted here.
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
DELAYS = (0.1, 0.2, 0.3, 0.5, 1.0, 2.0)


def _interrupt(command: list[str], delay: float, *, ignored: bool) -> subprocess.CompletedProcess:
    proc = subprocess.Popen(command, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=(lambda: signal.signal(signal.SIGINT, signal.SIG_IGN)) if ignored else None)
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=120)
    return subprocess.CompletedProcess(command, proc.returncode, out, err)


@pytest.mark.parametrize("ignored", [False, True], ids=["foreground", "background-job"])
def test_sigint_during_start_up_is_one_line_and_130(ignored: bool) -> None:
    # --realtime: the run lasts its 30 s whatever the machine, so every delay lands before its end
    command = [str(BIN / "run-mission"), "missions/lab.yaml", "--sim", "--realtime", "--quiet", "--no-log", "--max-time", "30"]
    # a background job starts with SIGINT ignored: one that arrives before Python runs our first line (its
    # start-up takes ~0.1 s on a busy machine) is dropped by the kernel, out of anyone's reach. A foreground
    # one at 0.1 s on a machine loaded twice over (a clean-clone CI beside a benchmark, 2026-12-25) was
    # never seen either: it landed in CPython's own initialisation and the run went its full 30 s
    for delay in DELAYS[1:]:
        proc = _interrupt(command, delay, ignored=ignored)
        if "init_import_site" in proc.stderr:  # Python's own start-up, before any code of ours
            continue
        # before the run: "run-mission: interrupted"; once it runs, its summary line "interrupted: ..."
        assert proc.returncode == 130 and proc.stderr.count("\n") == 1, (delay, proc.stderr[-2000:])
        assert proc.stderr in ("run-mission: interrupted\n",) or proc.stderr.startswith("interrupted: "), proc.stderr


def test_sigint_while_mission_check_loads() -> None:
    for delay in (0.2, 0.4):  # as a background job: see above
        proc = _interrupt([str(BIN / "mission"), "check", "missions/lab.yaml"], delay, ignored=True)
        if "init_import_site" in proc.stderr:
            continue
        assert (proc.returncode, proc.stderr) == (130, "mission: interrupted\n"), (delay, proc.stderr[-2000:])


def test_the_entry_module_imports_no_mission_code() -> None:
    """Only the (empty) packages it lives in come before the handlers."""
    code = ("import sys, missions.commands.entry; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in {'missions', 'hal', 'numpy', 'cv2', 'behaviours',"
            " 'pydantic', 'py_trees', 'yaml'}))")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=60)
    expected = ["missions", "missions.commands", "missions.commands.entry"]
    assert proc.stdout.strip() == str(expected), proc.stdout + proc.stderr


@pytest.mark.parametrize("command", [
    ["mission", "schema"],
    ["mission", "show", "missions/lab.yaml", "--svg"],
    ["run-mission", "missions/lab.yaml", "--sim", "--json", "--quiet", "--no-log", "--max-time", "1"],
], ids=["schema", "show", "run-json"])
def test_a_reader_closing_the_pipe_is_no_traceback(command: list[str]) -> None:
    """`... | head`: the reader goes away before we write; exit 141 (as SIGPIPE), nothing on stderr."""
    proc = subprocess.Popen([str(BIN / command[0]), *command[1:]], cwd=ROOT, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    proc.stdout.close()  # before the command writes a byte
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert "Traceback" not in err and "BrokenPipe" not in err and "Exception ignored" not in err, err
    assert proc.returncode == 141, (proc.returncode, err)
