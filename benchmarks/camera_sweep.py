"""One camera of truth, measured: the shipped missions over both lens presets and tilts 60-90 degrees.

For each mission (default ``missions/lab.yaml`` and ``missions/lab_floor.yaml``) a grid of
``robot.camera.preset`` {picam-v2, course-sim} x ``robot.camera.mount.pitch_deg`` {60, 70, 80, 90}
x seeds, each run the one ``mission sweep`` makes (missions/commands/sweep.py: ``plan`` and
``run_sweep``; a row is ``run-mission MISSION --sim --seed N`` with those settings). Per cell: runs
that delivered exactly the targets, false deliveries, line searches, the slowest run and its
ratio to the median of the mission's course-sim 90 degree runs (a slow outlier shows there).

Results (rows and a per-cell summary, with date and machine) go to
``benchmarks/results/camera_sweep.json``, rewritten after each mission.

Run from the repository root:
``python benchmarks/camera_sweep.py [--seeds 1-10] [--missions missions/lab.yaml,...] [--workers 2]``.
Seeds 11-15 were held out of the tuning (``--seeds 11-15 --out benchmarks/results/camera_sweep_held_out.json``).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import platform
import statistics
import sys
import time
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from missions.commands.sweep import ProgressBar, plan, run_sweep  # noqa: E402

OUT = ROOT / "benchmarks" / "results" / "camera_sweep.json"
MISSIONS = ("missions/lab.yaml", "missions/lab_floor.yaml")
PRESETS = ("picam-v2", "course-sim")
PITCHES = (60, 70, 80, 90)
KEEP = ("run", "seed", "robot.camera.preset", "robot.camera.mount.pitch_deg", "outcome", "reason", "delivered",
        "false_deliveries", "missed_targets", "exact", "offices_to_localize", "sim_time_s", "searches",
        "relocalizations", "stopped_at_end", "within_limits")


def cells(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """One line per preset and pitch: exact runs, false deliveries, searches, times."""
    reference = [r["sim_time_s"] for r in rows if r["robot.camera.preset"] == "course-sim"
                 and r["robot.camera.mount.pitch_deg"] == 90 and r.get("sim_time_s") is not None]
    ref = statistics.median(reference) if reference else None
    out = []
    for preset in PRESETS:
        for pitch in PITCHES:
            group = [r for r in rows if r["robot.camera.preset"] == preset and r["robot.camera.mount.pitch_deg"] == pitch]
            if not group:
                continue
            times = [r["sim_time_s"] for r in group if r.get("sim_time_s") is not None]
            slowest = max(group, key=lambda r: r.get("sim_time_s") or 0.0)
            out.append({
                "preset": preset, "pitch_deg": pitch, "runs": len(group),
                "exact": sum(bool(r.get("exact")) for r in group),
                "false_deliveries": sum(len(r.get("false_deliveries") or []) for r in group),
                "searches": sum(r.get("searches") or 0 for r in group),
                "not_exact_seeds": [r["seed"] for r in group if not r.get("exact")],
                "median_time_s": round(statistics.median(times), 2) if times else None,
                "max_time_s": slowest.get("sim_time_s"), "slowest_seed": slowest["seed"],
                "max_over_reference_median": round(slowest["sim_time_s"] / ref, 2) if ref and times else None,
            })
    return out


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--missions", default=",".join(MISSIONS))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    result: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d %H:%M"),
        "machine": f"{platform.machine()} {platform.processor() or ''}, {multiprocessing.cpu_count()} cores".strip(),
        "python": platform.python_version(), "seeds": args.seeds, "presets": list(PRESETS),
        "pitches_deg": list(PITCHES), "command": "python benchmarks/camera_sweep.py " + " ".join(argv or sys.argv[1:]),
        "missions": {},
    }
    sets = [f"robot.camera.preset={','.join(PRESETS)}", f"robot.camera.mount.pitch_deg={','.join(map(str, PITCHES))}"]
    all_exact = True
    for mission in args.missions.split(","):
        sweep = plan(str(ROOT / mission), seeds=args.seeds, sets=sets)
        t0 = time.perf_counter()
        rows = run_sweep(sweep, workers=args.workers, progress=ProgressBar(len(sweep.tasks())))
        wall = time.perf_counter() - t0
        rows = [{k: r.get(k) for k in KEEP} for r in rows]
        summary = cells(rows)
        result["missions"][mission] = {"wall_s": round(wall, 1), "cells": summary, "rows": rows}
        args.out.parent.mkdir(parents=True, exist_ok=True)
        args.out.write_text(json.dumps(result, indent=1) + "\n")
        print(f"\n{mission} ({len(rows)} runs, {wall:.0f} s wall)")
        print(f"{'preset':<11} {'pitch':>5} {'exact':>7} {'false':>5} {'searches':>8} {'median s':>8} {'max s':>7}  not exact")
        for c in summary:
            print(f"{c['preset']:<11} {c['pitch_deg']:>5} {c['exact']:>3}/{c['runs']:<3} {c['false_deliveries']:>5} "
                  f"{c['searches']:>8} {c['median_time_s']!s:>8} {c['max_time_s']!s:>7}  {c['not_exact_seeds'] or ''}")
            all_exact &= c["exact"] == c["runs"] and c["false_deliveries"] == 0
    print(f"\nwritten: {args.out.relative_to(ROOT) if args.out.is_relative_to(ROOT) else args.out}")
    return 0 if all_exact else 1


if __name__ == "__main__":
    sys.exit(main())
