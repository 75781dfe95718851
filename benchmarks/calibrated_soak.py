"""The fault soak on the calibrated lab (missions/lab_calibrated.yaml: fluorescent tubes, 100 Hz flicker).

    python benchmarks/calibrated_soak.py                                   # lighting steps, seeds 1-20 and 21-100
    python benchmarks/calibrated_soak.py --faults all --tuning 1-10 --held-out 11-30

The fault soak (benchmarks/run.py) runs lab.yaml, whose nearest-colour classifier and steady light
never exercise the calibrated path: colours from `mission calibrate`, followed by
perception.normalise.Background, under flickering tubes. This draws the soak's own scenarios
(benchmarks/suite/faults.py) onto that mission. A run is on time when it delivers every target no
later than ON_TIME x the run without a fault (a delivery a lap late is safe, but late). Results go
to benchmarks/results/calibrated_soak.json.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.suite.faults import FAULTS, scenario
from benchmarks.suite.focused import (
    MISSION_S,
    run_faults,
    seed_range,
    tally,
    write_results,
)

MISSION = ROOT / "missions" / "lab_calibrated.yaml"
#: On time: every target delivered within this factor of the fault-free run's time.
ON_TIME = 1.25
MAX_TIME_S = 300.0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tuning", default="1-20", help="soak seeds looked at while fixing")
    p.add_argument("--held-out", default="21-100", help="soak seeds not looked at")
    p.add_argument("--faults", nargs="+", default=["lighting_steps"], help=f"of {FAULTS}, or all")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "calibrated_soak.json"))
    args = p.parse_args(argv)
    faults = FAULTS if args.faults == ["all"] else args.faults
    if unknown := sorted(set(faults) - set(FAULTS)):
        p.error(f"--faults: expected some of {', '.join(FAULTS)} (or all), found {', '.join(unknown)}")
    planned: list[tuple[str, str, int, dict[str, Any] | None]] = [("no fault", "", 1, None)]
    for fault in faults:
        for name, drawn in (("tuning", args.tuning), ("held_out", args.held_out)):
            planned += [(name, fault, seed, scenario(fault, seed, MISSION_S)) for seed in seed_range(drawn)]
    t0 = time.monotonic()
    results = run_faults(MISSION, [(fault, seed, spec) for _, fault, seed, spec in planned], workers=args.workers,
                         max_time_s=MAX_TIME_S, label="calibrated soak")
    rows = [{"set": name, "fault": fault, "seed": seed, "spec": spec, **r}
            for (name, fault, seed, spec), r in zip(planned, results)]
    limit = ON_TIME * rows[0]["sim_time_s"]
    for r in rows:
        r["on_time"] = bool(r.get("recovered")) and r["sim_time_s"] <= limit
    summary: dict[str, Any] = {"no_fault_s": rows[0]["sim_time_s"], "on_time_limit_s": round(limit, 1)}
    for fault in faults:
        summary[fault] = {}
        for name in ("tuning", "held_out"):
            mine = [r for r in rows if r["set"] == name and r["fault"] == fault]
            summary[fault][name] = s = {
                **tally(mine, getattr(args, name)), "on_time": sum(r["on_time"] for r in mine),
                "median_s": statistics.median(r["sim_time_s"] for r in mine) if mine else None,
                "late": [r["seed"] for r in mine if not r["on_time"]],
            }
            print(f"{fault} {name} (soak seeds {s['seeds']}): {s['recovered']}/{s['runs']} recovered, {s['on_time']} "
                  f"on time (<= {limit:.1f} s), {s['unsafe']} unsafe; late or failed: {s['late']}")
    write_results(args.out, "calibrated_soak.py", argv, t0, summary, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
