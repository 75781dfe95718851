"""Issue 14, item 7 (part): options that would be silently ignored are refused or warned about."""

from __future__ import annotations

import pytest

from missions.commands.cli import run_mission_main


def test_mission_without_replay_is_refused(capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(SystemExit) as exc:
        run_mission_main(["missions/lab.yaml", "--sim", "--mission", "missions/seed.yaml"])
    assert exc.value.code == 2 and "--mission OTHER.yaml goes with --replay" in capsys.readouterr().err


@pytest.mark.parametrize("option", ["--port", "--camera"])
def test_robot_options_with_sim_are_warned_about(option: str, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_mission_main(["missions/lab.yaml", "--sim", option, "x", "--max-time", "0.2", "--no-log",
                             "--quiet"]) == 1
    assert f"warning: {option} is for a real robot; ignored with --sim" in capsys.readouterr().err
