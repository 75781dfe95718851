"""Issue 14, item 3: tests write their run logs into temporary folders, never the user's ./runs."""

from __future__ import annotations

import json
import os
from pathlib import Path

from logged_runs import ROOT, cli

from missions.commands.cli import LOG_DIR_ENV


def _listing(folder: Path) -> set[str]:
    return {p.name for p in folder.iterdir()} if folder.is_dir() else set()


def test_a_run_started_as_the_tests_start_them_logs_outside_the_users_runs(tmp_path: Path) -> None:
    before = _listing(ROOT / "runs")
    proc = cli("missions/lab.yaml", "--sim", "--max-time", "1", "--json")  # cwd: the repository, no --log
    assert proc.returncode == 1, proc.stderr
    log = Path(json.loads(proc.stdout)["log"])
    assert _listing(ROOT / "runs") == before
    assert log.is_file() and log.parent == Path(os.environ[LOG_DIR_ENV])
    assert not log.resolve().is_relative_to(ROOT)


def test_without_the_variable_the_default_is_still_runs(tmp_path: Path) -> None:
    env = {k: v for k, v in os.environ.items() if k != LOG_DIR_ENV}
    proc = cli(str(ROOT / "missions" / "lab.yaml"), "--sim", "--max-time", "1", "--json", cwd=tmp_path, env=env)
    assert proc.returncode == 1, proc.stderr
    assert Path(json.loads(proc.stdout)["log"]).parent == Path("runs")
    assert (tmp_path / "runs").is_dir()
