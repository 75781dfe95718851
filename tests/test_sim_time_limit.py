"""Issue 14 item 9: a simulated mission with no stop_when.time_s and no --max-time ends at the simulator's
default time limit, which the summary names (a map that never localizes ran for ever)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from missions.commands import cli

ROOT = Path(__file__).resolve().parents[1]


def _mission(tmp_path: Path, **stop_when: object) -> Path:
    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    # the colours repeat under rotation: no number of readings localizes, so no delivery ever starts
    data["map"]["offices"] = ["green", "orange", "yellow", "blue"] * 3
    data["stop_when"] = {"all_delivered": True, **stop_when}
    path = tmp_path / "never_localizes.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def test_the_default_is_twenty_simulated_minutes() -> None:
    assert cli.SIM_DEFAULT_MAX_TIME_S == 1200.0


def test_a_run_with_no_time_limit_ends_at_the_default_and_says_so(tmp_path: Path, capsys, monkeypatch) -> None:
    monkeypatch.setattr(cli, "SIM_DEFAULT_MAX_TIME_S", 4.0)  # the same code path, four simulated seconds
    assert cli.run_mission_main([str(_mission(tmp_path)), "--sim", "--json", "--quiet", "--no-log"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert summary["outcome"] == "failed" and 4.0 <= summary["sim_time_s"] < 4.2
    assert summary["reason"] == ("the simulator's default time limit of 4 simulated s reached (the mission has no "
                                 "stop_when.time_s; set one, or give --max-time)")
    assert summary["time_limit_s"] == 4.0


@pytest.mark.parametrize("args,stop_when,reason", [
    (["--max-time", "2"], {}, "--max-time of 2 s reached"),
    ([], {"time_s": 2}, "time limit of 2 s reached"),
])
def test_a_given_limit_is_the_limit(tmp_path: Path, capsys, monkeypatch, args, stop_when, reason) -> None:
    monkeypatch.setattr(cli, "SIM_DEFAULT_MAX_TIME_S", 1.0)  # would end the run first, if it applied
    cli.run_mission_main([str(_mission(tmp_path, **stop_when)), "--sim", "--json", "--quiet", "--no-log", *args])
    summary = json.loads(capsys.readouterr().out)
    assert reason in summary["reason"] and "time_limit_s" not in summary
