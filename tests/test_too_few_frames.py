"""Issue 14, item 5: too few logged frames are refused, naming the fix (log.frames_hz)."""

from __future__ import annotations

import pytest
from logged_runs import lab_run

from missions.commands.cli import mission_main, run_mission_main


def test_replay_from_frames_of_a_1_hz_log_is_refused_naming_frames_hz(capsys: pytest.CaptureFixture[str]) -> None:
    log, _ = lab_run()  # the default log: one frame a second
    assert run_mission_main(["--replay", str(log), "--replay-from", "frames"]) == 2
    err = capsys.readouterr().err
    assert "too few to replay from" in err and "frames_hz: 20" in err and "never localized" not in err


def test_calibrate_from_a_1_hz_log_is_refused_naming_frames_hz(capsys: pytest.CaptureFixture[str]) -> None:
    log, _ = lab_run()
    code = mission_main(["calibrate", "missions/lab.yaml", "--from", str(log), "--out", "/dev/null"])
    err = capsys.readouterr().err
    assert code in (1, 2) and "at 1 Hz" in err and "frames_hz: 20" in err and "too faint" not in err
