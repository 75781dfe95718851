"""Run missions over many simulator seeds; write the results to JSON and print a table.

    python benchmarks/run_missions.py                     # lab, lab_floor, seed; seeds 1-20
    python benchmarks/run_missions.py --seeds 1-5 missions/lab.yaml

Speed is the simulated time over the wall time of the run loop (rendering, perception,
tree, physics; not the one-off world build), in the same process, one mission at a time.
Each run also writes its run log, as run-mission does by default (to a temporary folder;
``--no-log`` for none), so the speed includes the logging.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from missions.backends import open_backend  # noqa: E402
from missions.compiler import compile_mission  # noqa: E402
from missions.loader import load_mission  # noqa: E402
from missions.runner import run_mission  # noqa: E402
from missions.telemetry.paths import new_log_path  # noqa: E402
from missions.telemetry.world import world_sketch  # noqa: E402
from missions.telemetry.writer import RunLog  # noqa: E402

DEFAULT = ["missions/lab.yaml", "missions/lab_floor.yaml", "missions/seed.yaml"]


def seeds_from(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def run_one(path: str, seed: int, log_dir: Path | None = None) -> dict:
    mission = load_mission(ROOT / path)
    hal = open_backend(mission, name="sim", seed=seed)
    world = hal.world
    compiled = compile_mission(mission)
    if log_dir is None:
        result = run_mission(compiled, hal)
    else:  # as run-mission does by default: the run log's cost is part of the speed
        log_path = new_log_path(log_dir, path, "sim", seed)
        with RunLog(log_path, compiled, hal, backend="sim", seed=seed, world=world_sketch(world)) as run_log:
            result = run_mission(compiled, hal, on_tick=run_log.tick)
            run_log.close(result.summary())
    s = result.summary()
    s["seed"] = seed
    s["speed_x_realtime"] = result.sim_time_s / max(result.wall_time_s, 1e-9)
    s["last_command"] = list(hal.command_log[-1][1:]) if hal.command_log else None
    return s


def summarise(runs: list[dict]) -> dict:
    ok = [r for r in runs if r["outcome"] == "completed" and not r["false_deliveries"] and not r["missed_targets"]]
    loc = [r["offices_to_localize"] for r in runs if r["offices_to_localize"] is not None]
    return {
        "runs": len(runs),
        "all_targets_no_false": len(ok),
        "false_deliveries": sum(len(r["false_deliveries"]) for r in runs),
        "missed_targets": sum(len(r["missed_targets"]) for r in runs),
        "median_offices_to_localize": statistics.median(loc) if loc else None,
        "median_sim_time_s": statistics.median(r["sim_time_s"] for r in runs),
        "median_speed_x_realtime": statistics.median(r["speed_x_realtime"] for r in runs),
        "min_speed_x_realtime": min(r["speed_x_realtime"] for r in runs),
        "stopped_at_end": all(r["last_command"] == [0.0, 0.0] for r in runs),
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("missions", nargs="*", default=DEFAULT)
    p.add_argument("--seeds", default="1-20")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "missions.json"))
    p.add_argument("--no-log", action="store_true",
                   help="write no run logs (by default each run writes one, as run-mission does, to a temporary folder)")
    args = p.parse_args()
    seeds = seeds_from(args.seeds)
    results = {"date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
               "python": platform.python_version(), "seeds": [seeds[0], seeds[-1]], "run_logs": not args.no_log,
               "missions": {}}
    logs = contextlib.nullcontext(None) if args.no_log else tempfile.TemporaryDirectory(prefix="run-logs-")
    with logs as log_dir:
        for path in args.missions:
            runs = [run_one(path, seed, None if log_dir is None else Path(log_dir)) for seed in seeds]
            results["missions"][path] = {"summary": summarise(runs), "runs": runs}
            print(f"{path}: {json.dumps(results['missions'][path]['summary'])}", file=sys.stderr)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1))
    print("| mission | runs | all targets, no false delivery | false deliveries | missed | median offices to localize "
          "| median mission time (sim s) | speed x real time (median / min) |")
    print("|---|---|---|---|---|---|---|---|")
    for path, r in results["missions"].items():
        s = r["summary"]
        print(f"| {path} | {s['runs']} | {s['all_targets_no_false']} | {s['false_deliveries']} | {s['missed_targets']} "
              f"| {s['median_offices_to_localize']} | {s['median_sim_time_s']:.0f} "
              f"| {s['median_speed_x_realtime']:.0f} / {s['min_speed_x_realtime']:.0f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
