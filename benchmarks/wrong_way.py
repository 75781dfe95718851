"""How often does the direction test (localization.direction) fire wrongly, and how soon does it fire rightly?

    python benchmarks/wrong_way.py            # lab.yaml's map and models; about 6 minutes

Sequences of readings drawn on lab.yaml's map with its measurement model's alphabet: the robot
moves one office per patch (two with probability ``miss``, none with ``miss / 2``) and a reading
is another colour with probability ``misread``. Driven the right way round, any verdict
"reversed" within three laps (36 readings) is a false turn; driven the wrong way, the figure is
the readings until the verdict (the window is its least). Each setting of window and Bayes
factor against each error level; the shipped one (window 10, 1e5) is marked. Results go to
benchmarks/results/wrong_way.json.
"""

from __future__ import annotations

import json
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from localization.bayes import LoopBayesFilter  # noqa: E402
from localization.direction import DirectionCheck  # noqa: E402

SETTINGS = [(6, 1e2), (8, 1e3), (8, 1e4), (10, 1e4), (10, 1e5)]
ERRORS = [(0.03, 0.02), (0.1, 0.02), (0.2, 0.05)]  # (misread, miss)
READINGS = 36
RIGHT_WAY_RUNS = 2000
WRONG_WAY_RUNS = 500


def lab_models() -> tuple[list[str], LoopBayesFilter, list[str]]:
    data = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    offices = data["map"]["offices"]
    model = data["localization"]["measurement_model"]
    sm = data["localization"]["state_model"]
    return offices, LoopBayesFilter(offices, {+1: dict(zip(sm["offsets"], sm["forward"]))}, model), sorted(model)


def first_reversed(rng: np.random.Generator, check: DirectionCheck, offices: list[str], colours: list[str],
                   direction: int, misread: float, miss: float) -> int | None:
    office = int(rng.integers(len(offices)))
    for k in range(1, READINGS + 1):
        u = rng.random()
        step = 2 * direction if u < miss else 0 if u < 1.5 * miss else direction
        office = (office + step) % len(offices)
        colour = offices[office]
        if rng.random() < misread:
            colour = str(rng.choice([c for c in colours if c != colour]))
        if check.observe(colour).reversed:
            return k
    return None


def main() -> int:
    offices, filt, colours = lab_models()
    t0 = time.time()
    rows = []
    for window, factor in SETTINGS:
        for misread, miss in ERRORS:
            rng = np.random.default_rng(2026)
            make = lambda: DirectionCheck(filt, +1, window=window, bayes_factor=factor)  # noqa: E731
            false = sum(first_reversed(rng, make(), offices, colours, +1, misread, miss) is not None
                        for _ in range(RIGHT_WAY_RUNS))
            found = [first_reversed(rng, make(), offices, colours, -1, misread, miss) for _ in range(WRONG_WAY_RUNS)]
            hits = [k for k in found if k is not None]
            rows.append({"window": window, "bayes_factor": factor, "misread": misread, "miss": miss,
                         "false_turns": false, "right_way_runs": RIGHT_WAY_RUNS, "found": len(hits),
                         "wrong_way_runs": WRONG_WAY_RUNS,
                         "readings_to_find_median": statistics.median(hits) if hits else None,
                         "shipped": (window, factor) == (10, 1e5)})
    out = {"date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()} {platform.processor()}".strip(),
           "command": "python benchmarks/wrong_way.py", "readings_per_run": READINGS, "wall_s": round(time.time() - t0, 1),
           "rows": rows}
    path = ROOT / "benchmarks" / "results" / "wrong_way.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print("| window | Bayes factor | misread | missed | false turns (right way, 3 laps) | found (wrong way) | readings to find, median |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        mark = " (shipped)" if r["shipped"] else ""
        print(f"| {r['window']}{mark} | {r['bayes_factor']:.0e} | {r['misread']:.0%} | {r['miss']:.0%} | "
              f"{r['false_turns']} of {r['right_way_runs']} | {r['found']} of {r['wrong_way_runs']} | "
              f"{r['readings_to_find_median']} |")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
