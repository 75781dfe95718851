"""`run-mission --replay RUN`: perception and localization again over a logged run."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from logged_runs import ROOT, lab_run

from missions.commands.cli import run_mission_main
from missions.commands.replay import replay_run


def _rows(updates):
    return [(u.reading, u.office, round(u.probability, 6), u.true_office, u.delivers) for u in updates]


def test_replaying_a_log_with_its_own_mission_gives_the_logged_beliefs_back() -> None:
    log, summary = lab_run()
    result = replay_run(log)
    assert result.source == "readings"  # one frame a second by default: too few to replay from
    assert len(result.logged) == summary["offices_visited"]
    assert _rows(result.replayed) == _rows(result.logged)
    assert [u.office for u in result.replayed if u.delivers] == [4, 6, 8]


def test_replaying_with_another_missions_models_shows_what_they_would_have_done(
        capsys: pytest.CaptureFixture[str]) -> None:
    log, _ = lab_run()
    # the report's fixed RGB thresholds (seed.yaml) never match lab.yaml's washed-out patch colours
    assert run_mission_main(["--replay", str(log), "--mission", str(ROOT / "missions" / "seed.yaml"), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["models"].endswith("seed.yaml") and out["source"] == "readings"
    assert out["logged"]["deliveries"] == [4, 6, 8] and out["logged"]["false_deliveries"] == 0
    assert out["replay"]["readings"] < out["logged"]["readings"]
    assert out["replay"]["offices_to_localize"] is None and out["replay"]["deliveries"] == []


def test_a_stricter_delivery_rule_replayed_delivers_later(tmp_path: Path) -> None:
    log, _ = lab_run()
    stricter = tmp_path / "stricter.yaml"
    text = (ROOT / "missions" / "lab.yaml").read_text()
    assert "min_updates: 3" in text
    stricter.write_text(text.replace("min_updates: 3", "min_updates: 6"))
    result = replay_run(log, stricter)
    assert _rows(result.replayed) != _rows(result.logged)
    assert [u.reading for u in result.replayed] == [u.reading for u in result.logged]  # same perception
    assert [u.office for u in result.replayed if u.delivers] == [6, 8]  # office 4 comes before the 6th reading
    text_out = result.text()
    assert "would deliver to 6, 8" in text_out and "delivered to 4, 6, 8" in text_out


def test_replay_from_logged_frames_reruns_perception_on_the_pixels(tmp_path: Path) -> None:
    mission = tmp_path / "lab_frames.yaml"  # every frame logged, so a replay can see them all
    mission.write_text((ROOT / "missions" / "lab.yaml").read_text() + "\nlog: {frames_hz: 30}\n")
    log = tmp_path / "run.mcap"
    assert run_mission_main([str(mission), "--sim", "--max-time", "20", "--log", str(log), "--quiet"]) == 1
    result = replay_run(log, source="auto")
    assert result.source == "frames" and result.frame_coverage == 1.0
    assert len(result.logged) >= 3
    # JPEG frames scaled to 320 px give the same patch colours and beliefs as the live camera did
    assert [(u.reading, u.office) for u in result.replayed] == [(u.reading, u.office) for u in result.logged]
    for a, b in zip(result.replayed, result.logged):
        assert a.probability == pytest.approx(b.probability, abs=0.05)


def test_replay_needs_a_mission_with_the_same_map(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    log, _ = lab_run()
    other = tmp_path / "other_map.yaml"
    text = (ROOT / "missions" / "lab.yaml").read_text()
    other.write_text(text.replace("yellow, blue, green, orange", "yellow, blue, blue, orange", 1))
    assert run_mission_main(["--replay", str(log), str(other)]) == 2
    err = capsys.readouterr().err
    assert "is not the logged run's" in err and "\n" not in err.strip()


def test_replay_of_a_missing_log_is_one_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run_mission_main(["--replay", str(tmp_path / "nothing.mcap")]) == 2
    assert "no such run log" in capsys.readouterr().err  # and without a mission or a log: usage, exit 2
    with pytest.raises(SystemExit) as exit_info:
        run_mission_main([])
    assert exit_info.value.code == 2
