"""Corner gaps: the soak's tape gaps that end where the tape has turned off the straight it left.

    python benchmarks/corner_gaps.py                        # tuning seeds 1000-1999, held out 2000-2999
    python benchmarks/corner_gaps.py --tuning 1000-1199 --held-out 0-0 --workers 2

The line_gaps soak (benchmarks/suite/faults.py) draws a gap anywhere between two offices, 0.05-0.4 m
long. Most lie on a straight or inside a corner and are easy; the hard ones begin on a straight and end
in the corner that follows, so the tape past the gap lies off to one side, turned, with no bend to
follow where the line was lost. About 7% of the soak's draws are such gaps (the far end 0.07 m or more
off the tangent at the near end), 3-4 in a 50-run soak: too few to tell a fix from luck. This draws the
soak's own scenarios over many seeds and runs only those. The held-out seeds are not looked at while
tuning. Results go to benchmarks/results/corner_gaps.json.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.suite.faults import scenario
from benchmarks.suite.focused import (
    MISSION_S,
    run_faults,
    seed_range,
    tally,
    write_results,
)
from hal.sim.faults import between, point_at
from missions.backends import sim_world
from missions.loader import load_mission

LAB = ROOT / "missions" / "lab.yaml"
#: A gap is a corner gap when its far end lies at least this far off the tangent at its near end (m).
MIN_ASIDE_M = 0.07
MAX_TIME_S = 200.0


def aside_m(world: Any, gap: dict[str, Any]) -> float:
    """How far the gap's far end lies off the tangent at its near end (left positive)."""
    s = between(world, gap["after_office"], gap["at"])
    x0, y0, heading = point_at(world, s - gap["length_m"] / 2)
    x1, y1, _ = point_at(world, s + gap["length_m"] / 2)
    return -(x1 - x0) * math.sin(heading) + (y1 - y0) * math.cos(heading)


def corner_gaps(world: Any, drawn: list[int]) -> list[tuple[int, dict[str, Any]]]:
    gaps = ((seed, scenario("line_gaps", seed, MISSION_S)) for seed in drawn)
    return [(seed, gap) for seed, gap in gaps if abs(aside_m(world, gap)) >= MIN_ASIDE_M]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tuning", default="1000-1999", help="soak seeds drawn for the tuning set")
    p.add_argument("--held-out", default="2000-2999", help="soak seeds drawn for the held-out set")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "corner_gaps.json"))
    args = p.parse_args(argv)
    world = sim_world(load_mission(LAB))
    sets = {"tuning": corner_gaps(world, seed_range(args.tuning)),
            "held_out": corner_gaps(world, seed_range(args.held_out))}
    planned = [(name, seed, gap) for name, items in sets.items() for seed, gap in items]
    t0 = time.monotonic()
    results = run_faults(LAB, [("line_gaps", seed, gap) for _, seed, gap in planned], workers=args.workers,
                         max_time_s=MAX_TIME_S, label="corner gaps")
    rows = [{"set": name, "seed": seed, "spec": gap, "aside_m": round(aside_m(world, gap), 3), **r}
            for (name, seed, gap), r in zip(planned, results)]
    summary = {}
    for name in sets:
        mine = [r for r in rows if r["set"] == name]
        summary[name] = s = tally(mine, getattr(args, name))
        print(f"{name} (soak seeds {s['seeds']}): {s['recovered']}/{s['runs']} recovered, {s['unsafe']} unsafe; "
              f"failed {s['failed']}")
    write_results(args.out, "corner_gaps.py", argv, t0, summary, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
