"""Issue 14 item 7: run-mission reports every problem it found, says where a failed start's log is, and
that a --log naming a file is not a folder."""

from __future__ import annotations

from pathlib import Path

import pytest

from missions.commands.cli import LOG_DIR_ENV, run_mission_main

ROOT = Path(__file__).resolve().parents[1]
LAB = str(ROOT / "missions" / "lab.yaml")


def _errors(capsys: pytest.CaptureFixture[str]) -> list[str]:
    return capsys.readouterr().err.strip().splitlines()


def test_a_bad_port_and_a_missing_camera_file_are_both_reported(tmp_path: Path, capsys) -> None:
    code = run_mission_main([LAB, "--port", str(tmp_path / "no-such-port"), "--camera", str(tmp_path / "none.mp4"),
                             "--max-time", "1"])
    lines = _errors(capsys)
    assert code == 1
    assert lines[0].startswith("run-mission: error: camera: ") and "none.mp4" in lines[0]
    assert lines[1].startswith(f"run-mission: error: cannot open serial port {tmp_path / 'no-such-port'}")
    assert "add --sim" in lines[-1] and len(lines) == 2


def test_a_failed_robot_start_says_where_its_log_is(tmp_path: Path, capsys, monkeypatch) -> None:
    """The camera fails at start, once the log is open: the log holds the failure, and its path is printed."""
    monkeypatch.setenv(LOG_DIR_ENV, str(tmp_path / "runs"))
    code = run_mission_main([LAB, "--port", str(tmp_path / "no-such-port"), "--camera", "/dev/video99", "--max-time", "1"])
    lines = _errors(capsys)
    assert code == 1
    assert lines[0].startswith("run-mission: error: camera: /dev/video99")
    assert lines[1].startswith("run-mission: error: cannot open serial port")
    assert lines[-1].startswith("run log: ")
    log = Path(lines[-1].removeprefix("run log: "))
    assert log.parent == tmp_path / "runs" and log.is_file() and log.stat().st_size > 0


def test_log_naming_a_file_says_not_a_folder(tmp_path: Path, capsys) -> None:
    afile = tmp_path / "notes.txt"
    afile.write_text("mine\n")
    assert run_mission_main([LAB, "--sim", "--max-time", "1", "--quiet", "--log", str(afile)]) == 2
    assert _errors(capsys) == [f"run-mission: error: {afile}: not a folder; the run log goes into a folder, "
                               "or give a file name ending in .mcap"]
    assert afile.read_text() == "mine\n"
