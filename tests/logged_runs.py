"""One simulated lab.yaml run through run-mission, with its run log, shared by the run-log,
report and replay tests (a run takes seconds; they all read the same log)."""

from __future__ import annotations

import atexit
import functools
import json
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]


def cli(*args: str, cwd: Path = ROOT, **kwargs: Any) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "missions.commands.cli", *args], capture_output=True, text=True, cwd=cwd,
                          timeout=120, **kwargs)


@functools.lru_cache(maxsize=None)
def lab_run() -> tuple[Path, dict[str, Any]]:
    """(log path, run summary) of ``run-mission missions/lab.yaml --sim --seed 2 --json --log DIR``."""
    folder = Path(tempfile.mkdtemp(prefix="lab-run-"))
    atexit.register(shutil.rmtree, folder, ignore_errors=True)
    proc = cli("missions/lab.yaml", "--sim", "--seed", "2", "--json", "--log", str(folder))
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    summary["stderr"] = proc.stderr  # what a user saw, with stderr not a terminal
    return Path(summary["log"]), summary
