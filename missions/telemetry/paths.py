"""Where run logs go and how a RUN argument names one."""

from __future__ import annotations

import re
import time
from pathlib import Path

from missions.errors import RunLogError

DEFAULT_DIR = Path("runs")
SUFFIX = ".mcap"


def new_log_path(target: str | Path, mission_file: str | Path, backend: str, seed: int | None) -> Path:
    """A fresh file for this run: ``target`` itself if it ends in .mcap, else a new name inside it.

    Names sort by start time: ``2026-05-01_14-03-22_lab_sim_seed1.mcap``.
    """
    target = Path(target)
    if target.suffix == SUFFIX:
        return target
    if target.exists() and not target.is_dir():
        raise RunLogError(f"{target}: not a folder; the run log goes into a folder, or give a file name ending in {SUFFIX}")
    stem = re.sub(r"[^A-Za-z0-9_.-]+", "-", Path(mission_file).stem) or "mission"
    name = f"{time.strftime('%Y-%m-%d_%H-%M-%S')}_{stem}_{backend}" + (f"_seed{seed}" if seed is not None else "")
    candidate = target / f"{name}{SUFFIX}"
    n = 2
    while candidate.exists():
        candidate = target / f"{name}_{n}{SUFFIX}"
        n += 1
    return candidate


def resolve_run(run: str | Path) -> Path:
    """A run log file: the path itself, or the newest log in a folder."""
    path = Path(run)
    if path.is_dir():
        logs = sorted(path.glob(f"*{SUFFIX}"), key=lambda p: (p.stat().st_mtime, p.name))
        if not logs:
            raise RunLogError(f"{path}: no run logs (*{SUFFIX}) in this folder")
        return logs[-1]
    if not path.exists():
        raise RunLogError(f"{path}: no such run log; expected an {SUFFIX} file written by run-mission, or its folder")
    return path
