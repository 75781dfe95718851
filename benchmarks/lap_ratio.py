"""Issue 13 item 1: lab.yaml's own mission against its physical limit, over seeds, with settings overridden.

    python benchmarks/lap_ratio.py --seeds 1-10                       # missions/lab.yaml as it is
    python benchmarks/lap_ratio.py --seeds 1-10 --set line_following.cruise_speed=0.26 --label fast
    python benchmarks/lap_ratio.py --seeds 1-10 --overrides fast.yaml # a YAML mapping merged onto the mission

Each run is the mission's own (its start, its targets, stop when all delivered). Per run: the summary's
``lap_ratio`` (sim_time_s / physical_limit_s: true_distance_m at 0.26 m/s + per delivery two turns at
1.82 rad/s + delivery.pause_s), exact deliveries, false deliveries, line_lost events, line searches,
and the line kept by ground truth: on no tick outside a delivery was the line band's centre farther
from the tape than the band's half width plus half the tape (as benchmarks/suite/runs.py's lap).
Results are appended to benchmarks/results/lap_ratio.json under the label.

:func:`measure` (one run) and :func:`summarize` (over runs) are what benchmarks/run.py's lap_ratio
section runs, through `mission sweep`'s workers.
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

from benchmarks.suite.runs import line_watch  # noqa: E402
from missions.backends import open_backend, sim_world  # noqa: E402
from missions.compiler import compile_mission  # noqa: E402
from missions.loader import load_mission_text  # noqa: E402
from missions.runner import run_mission  # noqa: E402
from missions.testing import deep_merge  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "lap_ratio.json"


def seeds_from(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        a, _, b = part.partition("-")
        out += list(range(int(a), int(b or a) + 1))
    return out


def set_path(data: dict, dotted: str, value: Any) -> None:
    keys = dotted.split(".")
    for k in keys[:-1]:
        data = data.setdefault(k, {})
    data[keys[-1]] = value


def measure(mission: Any, seed: int, *, world: Any = None, max_time_s: float | None = None) -> dict:
    """One run of the loaded mission as it is: the lap ratio and whether the line was kept.

    A `mission sweep` task runner (missions/commands/sweep.py ``Task.runner``): benchmarks/run.py's
    lap_ratio section runs it in the sweep's workers; :func:`run` here, one run after another.
    """
    world = world if world is not None else sim_world(mission)
    hal = open_backend(mission, name="sim", seed=seed, world=world)
    out_of_view, distance = line_watch(hal, world)
    worst, lost_ticks = 0.0, 0

    def watch(state: Any, t: float) -> None:
        nonlocal worst, lost_ticks
        if state.pending is None:
            d = distance()
            worst = max(worst, d)
            lost_ticks += d > out_of_view

    t0, c0 = time.monotonic(), time.process_time()
    result = run_mission(compile_mission(mission), hal, on_tick=watch, max_time_s=max_time_s)
    s = result.summary()
    events = [k for _, k, _ in result.state.events]
    log = hal.command_log
    return {
        "seed": seed, "outcome": s["outcome"], "reason": s["reason"], "delivered": s["delivered"],
        "exact": s["outcome"] == "completed" and not s["false_deliveries"] and not s["missed_targets"],
        "false_deliveries": len(s["false_deliveries"]), "sim_time_s": s["sim_time_s"],
        "distance_m": s["distance_m"], "true_distance_m": s["true_distance_m"],
        "physical_limit_s": s["physical_limit_s"], "lap_ratio": s["lap_ratio"], "line_lost": s["line_lost"],
        "searches": events.count("search_started"), "lost_ticks": lost_ticks, "worst_line_distance_m": round(worst, 4),
        "line_kept": lost_ticks == 0 and events.count("search_started") == 0 and s["line_lost"] == 0,
        "stopped_at_end": bool(log) and tuple(log[-1][1:]) == (0.0, 0.0),
        "within_limits": all(abs(a) <= hal.max_linear + 1e-12 and abs(b) <= hal.max_angular + 1e-12 for _, a, b in log),
        "offices_to_localize": s["offices_to_localize"], "wall_time_s": round(time.monotonic() - t0, 2),
        "cpu_s": round(time.process_time() - c0, 3),
    }


def summarize(runs: list[dict]) -> dict:
    """Over the runs: exact runs, false deliveries, runs with the line kept (and with line_lost
    events), the lap ratio's median and maximum, the median mission time."""
    ratios = [r["lap_ratio"] for r in runs if r.get("lap_ratio") is not None]
    return {
        "runs": len(runs), "exact": sum(bool(r.get("exact")) for r in runs),
        "false_deliveries": sum(r.get("false_deliveries", 0) for r in runs),
        "line_kept": sum(bool(r.get("line_kept")) for r in runs),
        "runs_with_line_lost": sum(1 for r in runs if r.get("line_lost")),
        "lap_ratio_median": round(statistics.median(ratios), 4) if ratios else None,
        "lap_ratio_max": round(max(ratios), 4) if ratios else None,
        "sim_time_s_median": statistics.median(r["sim_time_s"] for r in runs) if runs else None,
    }


def load(mission_path: Path, overrides: dict) -> Any:
    text = yaml.safe_dump(deep_merge(yaml.safe_load(mission_path.read_text()), overrides), sort_keys=False)
    return load_mission_text(text, f"{mission_path} (with overrides)", base_path=mission_path)


def run(mission_path: Path, overrides: dict, seed: int, world: Any = None) -> tuple[dict, Any]:
    mission = load(mission_path, overrides)
    world = world if world is not None else sim_world(mission)
    return measure(mission, seed, world=world), world


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mission", default="missions/lab.yaml")
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE", help="a mission field (YAML value)")
    ap.add_argument("--overrides", help="a YAML file merged onto the mission")
    ap.add_argument("--label", default="")
    ap.add_argument("--no-save", action="store_true")
    args = ap.parse_args(argv)
    overrides: dict = yaml.safe_load(Path(args.overrides).read_text()) if args.overrides else {}
    for item in args.set:
        key, _, value = item.partition("=")
        set_path(overrides, key, yaml.safe_load(value))
    path = ROOT / args.mission
    runs, world = [], None
    for seed in seeds_from(args.seeds):
        r, world = run(path, overrides, seed, world)
        runs.append(r)
        print(f"seed {seed:3d}: {r['outcome']:9s} {r['sim_time_s']:6.2f} s / limit {r['physical_limit_s']:5.2f} s = "
              f"{r['lap_ratio']:.3f}x  delivered {r['delivered']} false {r['false_deliveries']} line_lost "
              f"{r['line_lost']} searches {r['searches']} lost_ticks {r['lost_ticks']} worst {r['worst_line_distance_m']:.3f} m"
              f"  ({r['wall_time_s']:.1f} s wall)", flush=True)
    summary = {
        "label": args.label, "mission": args.mission, "overrides": overrides, "seeds": args.seeds,
        **summarize(runs),
        "date": datetime.date.today().isoformat(), "machine": f"{platform.processor() or platform.machine()}, "
        f"Python {platform.python_version()}",
    }
    print(json.dumps(summary))
    if not args.no_save:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        data = json.loads(RESULTS.read_text()) if RESULTS.exists() else []
        data.append({**summary, "per_run": runs})
        RESULTS.write_text(json.dumps(data, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
