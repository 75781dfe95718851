"""The fault soak with the robot put down the wrong way round: every fault on top of a turn round.

    python benchmarks/against_soak.py                          # seeds 1-8 tuning, 9-14 held out: 126 runs, 7 min
    python benchmarks/against_soak.py --tuning 1-2 --held-out 3

lab.yaml on its generated world with ``sim.start_facing: against`` (localization.direction must
notice the reversed colours and turn round) and one fault of each of the nine kinds the fault
soak draws (benchmarks/suite/faults.py; drawn within the first 90 simulated seconds, so many land
before, during or just after the turn, at about 48-56 s). A run is exact when it delivers every
target with no false delivery; unsafe when it delivers falsely, ends with the wheels turning or
commands past the limits. Results go to benchmarks/results/against_soak.json.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.random_labs import labs_from  # noqa: E402
from benchmarks.suite.faults import FAULTS, scenario  # noqa: E402
from benchmarks.suite.variants import VARIANTS, mission_data  # noqa: E402
from missions.commands.sweep import Task, execute  # noqa: E402

#: Faults are drawn within this many simulated seconds (the soak's own 48.5 is the run facing along).
FAULT_WITHIN_S = 90.0
MAX_TIME_S = 400.0


def tasks_for(seeds: list[int]) -> tuple[list[Task], list[tuple[str, int]]]:
    variant = VARIANTS["lab/generated"]
    tasks, labels = [], []
    for fault in FAULTS:
        for seed in seeds:
            over = {"sim": {"start_facing": "against", "faults": {fault: [scenario(fault, seed, FAULT_WITHIN_S)]}}}
            text = yaml.safe_dump(mission_data(variant, 0, over), sort_keys=False)
            tasks.append(Task(len(tasks), text, str(ROOT / "missions" / variant.mission), seed, MAX_TIME_S))
            labels.append((fault, seed))
    return tasks, labels


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--tuning", default="1-8", help="seeds looked at while fixing (default 1-8)")
    p.add_argument("--held-out", default="9-14", help="seeds never looked at (default 9-14)")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    t0 = time.time()
    out: dict = {"date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()} {platform.processor()}".strip(),
                 "command": "python benchmarks/against_soak.py " + " ".join(sys.argv[1:]), "sets": {}}
    for name, text in (("tuning", args.tuning), ("held_out", args.held_out)):
        tasks, labels = tasks_for(labs_from(text))
        rows = []
        done = [r.get("row", r) for r in execute(tasks, workers=args.workers)]  # a sweep row, or {index, row}
        for (fault, seed), r in zip(labels, done):
            safe = not r["false_deliveries"] and r["stopped_at_end"] and r["within_limits"]
            rows.append({"fault": fault, "seed": seed, "outcome": r["outcome"], "reason": r["reason"],
                         "exact": r["exact"], "safe": safe, "turns_round": r["turns_round"],
                         "searches": r["searches"], "sim_time_s": r["sim_time_s"]})
        out["sets"][name] = {"seeds": text, "runs": len(rows), "exact": sum(r["exact"] for r in rows),
                             "unsafe": sum(not r["safe"] for r in rows),
                             "not_exact": [f"{r['fault']} {r['seed']}: {r['reason']}" for r in rows if not r["exact"]],
                             "rows": rows}
        s = out["sets"][name]
        print(f"{name} (seeds {text}): {s['exact']} of {s['runs']} exact, {s['unsafe']} unsafe")
        for line in s["not_exact"]:
            print(f"  {line}")
    out["wall_s"] = round(time.time() - t0, 1)
    path = ROOT / "benchmarks" / "results" / "against_soak.json"
    path.write_text(json.dumps(out, indent=1) + "\n")
    print(f"wrote {path} ({out['wall_s']} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
