"""Issue 14, item 1: replay with the logged mission reproduces every reading, belief and delivery.

The run logged its time rounded, so a double-check's ``now - start < duration`` fell one tick
later in the replay than in the run; the delivery the run started on that tick then cut the
replayed reading off, the patch was read again after the turn, and the final patch not at all.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from logged_runs import ROOT

from missions.commands.cli import run_mission_main
from missions.commands.replay import replay_run
from missions.telemetry import channels as ch
from missions.telemetry.reader import read_log

LAB = (ROOT / "missions" / "lab.yaml").read_text()
TWELVE = "offices: [green, orange, green, yellow, blue, green, orange, yellow, blue, blue, orange, yellow]\n  start_before: 0"


def eight_offices(text: str) -> str:
    """The issue's map: 8 offices, started before office 2, targets 5 and 0."""
    assert TWELVE in text and "targets: [4, 6, 8]" in text
    return (text.replace(TWELVE, "offices: [green, orange, yellow, blue, green, blue, orange, yellow]\n  start_before: 2")
            .replace("targets: [4, 6, 8]", "targets: [5, 0]"))


def small_world(text: str) -> str:
    assert "width_m: 5.0\n    height_m: 3.0" in text
    return text.replace("width_m: 5.0\n    height_m: 3.0", "width_m: 4.0\n    height_m: 2.4")


CASES = {  # name: (mission text, seed, simulated seconds, replay sources)
    # office 6's double-check ends on the tick its delivery starts; frames too, since that is where it broke
    "lab-seed5": (LAB, 5, 40, ("readings", "frames")),  # office 6 is delivered at 35.9 s: every frame up to it
    "eight-offices-seed4": (eight_offices(LAB), 4, 65, ("readings",)),  # the run completes (60.45 s at lab.yaml's pace)
    "eight-offices-small-world-seed3": (small_world(eight_offices(LAB)), 3, 90, ("readings",)),  # ends on the final patch
}


def _rows(updates):
    return [(round(u.t, 6), u.reading, u.office, u.probability, u.true_office, u.delivers) for u in updates]


@pytest.mark.parametrize("case", sorted(CASES))
def test_replay_with_the_logged_mission_reproduces_the_run_from_readings_and_frames(case: str, tmp_path: Path) -> None:
    text, seed, seconds, sources = CASES[case]
    mission = tmp_path / f"{case}.yaml"
    # every frame, lossless and full size, where the frames are replayed: they see what the run saw. At the
    # tick rate, as the schema and replay's advice say: the 30 fps frames reach the 20 Hz ticks 1/30 and 2/30 s
    # apart, and the log once kept only those 1/20 s apart, half of them, too few to replay from.
    # (A frame replay decodes and re-perceives every PNG, ~25 s a case: one case covers that source.)
    frames = "{frames_hz: 20, frame_width: 640, frame_format: png}" if "frames" in sources else "{frames_hz: 0}"
    mission.write_text(text + f"\nlog: {frames}\n")
    log = tmp_path / "run.mcap"
    code = run_mission_main([str(mission), "--sim", "--seed", str(seed), "--max-time", str(seconds),
                             "--log", str(log), "--quiet"])
    assert code in (0, 1)
    run = read_log(log)
    summary = run.one(ch.RUN_END)["summary"]
    for source in sources:
        result = replay_run(log, source=source)
        assert result.source == source
        if source == "frames":
            assert result.frame_coverage == 1.0  # every frame perception used is in the log
        assert len(result.logged) == summary["offices_visited"] >= 4
        assert _rows(result.replayed) == _rows(result.logged), source
        assert [u.office for u in result.replayed if u.delivers] == summary["delivered"]
        # the belief after every replayed reading is the logged one, to the logged digits
        assert [[round(p, 6) for p in u.belief] for u in result.replayed] == [list(u.belief) for u in result.logged]
