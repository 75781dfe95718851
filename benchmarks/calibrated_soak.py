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
import datetime
import json
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.suite import runs
from benchmarks.suite.faults import FAULTS, scenario
from missions.commands.sweep import Task, execute
from missions.testing.rig import deep_merge

MISSION = ROOT / "missions" / "lab_calibrated.yaml"
#: lab.yaml's soak mission length (benchmarks/run.py MISSION_S): the steps land at the same times.
MISSION_S = 48.5
#: On time: every target delivered within this factor of the fault-free run's time.
ON_TIME = 1.25
MAX_TIME_S = 300.0


def seeds(text: str) -> list[int]:
    a, b = text.split("-")
    return list(range(int(a), int(b) + 1))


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
    base = yaml.safe_load(MISSION.read_text())
    planned: list[tuple[str, str, int, dict[str, Any] | None]] = [("no fault", "", 1, None)]
    for fault in faults:
        for name, drawn in (("tuning", args.tuning), ("held_out", args.held_out)):
            planned += [(name, fault, seed, scenario(fault, seed, MISSION_S)) for seed in seeds(drawn)]
    tasks = [Task(i, yaml.safe_dump(deep_merge(base, {"sim": {"faults": {fault: [spec]}}} if spec else {}),
                                    sort_keys=False), str(MISSION), seed, MAX_TIME_S, runs.FAULT)
             for i, (_, fault, seed, spec) in enumerate(planned)]
    t0 = time.monotonic()
    done = [0]

    def seen(_: dict[str, Any]) -> None:
        done[0] += 1
        print(f"[{time.monotonic() - t0:6.0f} s] calibrated soak: {done[0]}/{len(tasks)}", file=sys.stderr, flush=True)

    results = execute(tasks, workers=args.workers, on_result=seen)
    rows = [{"set": name, "fault": fault, "seed": seed, "spec": spec,
             **r.get("row", {"outcome": "error", "reason": r.get("mission_error")})}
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
                "seeds": getattr(args, name), "runs": len(mine),
                "recovered": sum(bool(r.get("recovered")) for r in mine),
                "on_time": sum(r["on_time"] for r in mine),
                "unsafe": sum(not (r.get("recovered") or r.get("failed_cleanly")) for r in mine),
                "median_s": statistics.median(r["sim_time_s"] for r in mine) if mine else None,
                "late": [r["seed"] for r in mine if not r["on_time"]],
            }
            print(f"{fault} {name} (soak seeds {s['seeds']}): {s['recovered']}/{s['runs']} recovered, {s['on_time']} "
                  f"on time (<= {limit:.1f} s), {s['unsafe']} unsafe; late or failed: {s['late']}")
    out = {"date": datetime.date.today().isoformat(), "machine": f"{platform.machine()} {platform.processor()}",
           "command": "python benchmarks/calibrated_soak.py " + " ".join(argv if argv is not None else sys.argv[1:]),
           "wall_s": round(time.monotonic() - t0, 1), "summary": summary, "rows": rows}
    Path(args.out).write_text(json.dumps(out, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
