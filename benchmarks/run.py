"""The benchmark suite: the report's method (missions/seed.yaml) against ours (missions/lab.yaml),
side by side in one run, on the generated lab world and on the floor-image world.

    python benchmarks/run.py              # the full suite (54 min measured on 2 busy cores)
    python benchmarks/run.py --quick      # every section with small counts (about 10 min)
    python benchmarks/run.py --soak 40    # a longer fault soak
    python benchmarks/run.py --sections faults --soak 50 --ablation-runs 20 --seed-soak 0   # just the soak
    python benchmarks/run.py --readme     # also put the tables into README.md

Sections: missions (localization and deliveries over seeds and all start offices), laps (a
lap with deliveries against the physical limit, and the highest cruise speed that never
loses the line), cost (per-tick time, simulator speed, memory, scaling with offices and
camera resolution) and faults (one random injected fault per run). Results go to
benchmarks/results/benchmark.json and benchmark.md.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import re
import sys
import time
from pathlib import Path
from typing import Any, Callable

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks.suite import cost, report, runs  # noqa: E402
from benchmarks.suite.faults import FAULTS, scenario  # noqa: E402
from benchmarks.suite.variants import VARIANTS  # noqa: E402

DEFAULT_SPEED = {"seed": 0.03, "lab": 0.18}
SPEEDS = {"seed": [0.03, 0.06, 0.10, 0.14, 0.18, 0.22, 0.26], "lab": [0.14, 0.18, 0.20, 0.22, 0.24, 0.26]}
MISSION_S = {"seed": 370.0, "lab": 48.5}  # typical mission time, for placing soak faults
NO_MISMATCH = ("no mismatch test", {"localization": {"mismatch": None}})
NO_LIFT = ("no lift guard", {"safety": {"lift": None}})
NO_ODOMETRY = ("no odometry", {"localization": {"odometry": None}})
#: The same fault runs with a recovery switched off: what each recovery is worth.
ABLATIONS: dict[str, list[tuple[str, dict[str, Any]]]] = {
    "kidnaps": [NO_LIFT, ("no lift guard, no mismatch test", {**NO_LIFT[1], **NO_MISMATCH[1]})],
    "missed_patches": [NO_ODOMETRY, NO_MISMATCH], "false_patches": [NO_ODOMETRY, NO_MISMATCH],
}
README_BEGIN, README_END = "<!-- benchmark:begin -->", "<!-- benchmark:end -->"


def plan(args: argparse.Namespace) -> dict[str, list[tuple[Callable[..., Any], dict[str, Any]]]]:
    """Every run of the suite, by section; each is (function, keyword arguments)."""
    quick = args.quick
    seeds = args.seeds or (12 if quick else 100)
    tasks: dict[str, list[tuple[Callable[..., Any], dict[str, Any]]]] = {s: [] for s in ("missions", "laps", "cost",
                                                                                         "faults")}
    for name in VARIANTS:  # seed k starts before office (k - 1) mod 12: all start offices, 8-9 seeds each
        by_start: dict[int, list[int]] = {}
        for seed in range(1, seeds + 1):
            by_start.setdefault((seed - 1) % 12, []).append(seed)
        for start, group in by_start.items():
            tasks["missions"].append((runs.mission_runs, {"variant": name, "start": start, "seeds": group}))
    lap_seeds = 1 if quick else 2
    for name, v in VARIANTS.items():
        speeds = SPEEDS[v.method] if not quick else [DEFAULT_SPEED[v.method], SPEEDS[v.method][-1]]
        for speed in speeds:
            for seed in range(1, lap_seeds + 1):
                tasks["laps"].append((runs.lap, {"variant": name, "seed": seed, "cruise_speed": speed}))
    soak = args.soak if args.soak is not None else (2 if quick else 8)
    ablation_runs = soak if args.ablation_runs is None else args.ablation_runs
    seed_runs = max(1, soak // 4) if args.seed_soak is None else args.seed_soak
    for fault in args.faults or FAULTS:
        for seed in range(1, soak + 1):
            spec = scenario(fault, seed, MISSION_S["lab"])
            tasks["faults"].append((runs.fault_run, {"variant": "lab/generated", "fault": fault, "seed": seed,
                                                     "spec": spec}))
            for label, overrides in ABLATIONS.get(fault, []) if seed <= ablation_runs else []:
                if args.ablations is not None and label not in args.ablations:
                    continue
                tasks["faults"].append((runs.fault_run, {
                    "variant": "lab/generated", "fault": fault, "seed": seed, "spec": spec,
                    "overrides": overrides, "label": f"lab/generated, {label}"}))
        for seed in range(1, seed_runs + 1):
            tasks["faults"].append((runs.fault_run, {"variant": "seed/generated", "fault": fault, "seed": seed,
                                                     "spec": scenario(fault, seed, MISSION_S["seed"])}))
    sim_s = 15.0 if quick else 60.0
    tasks["cost"] += [(cost.per_tick, {"variant": n, "seconds": sim_s}) for n in ("lab/generated", "seed/generated")]
    tasks["cost"] += [(cost.offices, {"n": n, "seconds": sim_s * 2 / 3}) for n in (12, 100, 1000, 10000)]
    tasks["cost"] += [(cost.resolution, {"width": w, "seconds": sim_s / 2}) for w in (160, 320, 640, 1280)]
    return {k: v for k, v in tasks.items() if k in args.sections}


def _call(task: tuple[Callable[..., Any], dict[str, Any]]) -> Any:
    fn, kwargs = task
    return fn(**kwargs)


def run_tasks(tasks: list[tuple[Callable[..., Any], dict[str, Any]]], workers: int, fresh: bool,
              label: str, partial: Path | None = None) -> list[Any]:
    """Run in ``workers`` processes (``fresh``: a new process per task, for clean memory peaks);
    with ``partial``, each result is also appended to that file (JSON lines) as it comes in."""
    results: list[Any] = []
    if not tasks:
        return results
    ctx = multiprocessing.get_context("fork")
    t0 = time.monotonic()
    with ctx.Pool(workers, maxtasksperchild=1 if fresh else None) as pool:
        for i, result in enumerate(pool.imap_unordered(_call, tasks), 1):
            results.append(result)
            if partial is not None:
                with partial.open("a") as f:
                    f.write(json.dumps(result, default=str) + "\n")
            print(f"[{time.monotonic() - t0:6.0f} s] {label}: {i}/{len(tasks)}", file=sys.stderr, flush=True)
    return results


def machine() -> dict[str, Any]:
    cpu = platform.processor() or platform.machine()
    try:
        cpu = next(line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                   if line.startswith("model name"))
    except (OSError, StopIteration):
        pass
    import cv2
    import numpy

    cores = os.cpu_count()
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {"cpu": cpu, "cores": cores, "load_average_at_start": load, "python": platform.python_version(),
            "numpy": numpy.__version__, "opencv": cv2.__version__, "platform": platform.platform(),
            "summary": f"{cpu}, {cores} cores (load {load:.1f} at start), Python {platform.python_version()}"}


def update_readme(table: str) -> None:
    path = ROOT / "README.md"
    text = path.read_text()
    if README_BEGIN not in text or README_END not in text:
        raise SystemExit(f"README.md has no {README_BEGIN} ... {README_END} section to update")
    block = f"{README_BEGIN}\n{table}\n{README_END}"
    path.write_text(re.sub(re.escape(README_BEGIN) + ".*?" + re.escape(README_END), lambda _: block, text, flags=re.S))


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small counts for every section (about 10 min)")
    p.add_argument("--seeds", type=int, help="mission runs per method and world (default 100; --quick 12)")
    p.add_argument("--soak", type=int, help="fault runs per fault for lab.yaml (default 8; --quick 2)")
    p.add_argument("--ablation-runs", type=int,
                   help="of those, how many also run with a recovery switched off (default: all of them)")
    p.add_argument("--faults", nargs="+", choices=FAULTS, help="soak only these faults, in this order (default all)")
    p.add_argument("--ablations", nargs="*", help="only these switched-off recoveries (e.g. 'no odometry'; default all)")
    p.add_argument("--seed-soak", type=int, help="fault runs per fault for seed.yaml (default a quarter of --soak)")
    p.add_argument("--workers", type=int, default=2, help="parallel processes (default 2)")
    p.add_argument("--sections", nargs="+", default=["missions", "laps", "cost", "faults"],
                   choices=["missions", "laps", "cost", "faults"])
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "benchmark.json"))
    p.add_argument("--readme", action="store_true", help="write the tables into README.md's benchmark section")
    args = p.parse_args(argv)
    t0 = time.monotonic()
    command = "python benchmarks/run.py" + "".join(f" {a}" for a in (argv if argv is not None else sys.argv[1:]))
    results: dict[str, Any] = {"date": time.strftime("%Y-%m-%d"), "machine": machine(), "command": command,
                               "quick": args.quick, "workers": args.workers}
    tasks = plan(args)
    raw: dict[str, Any] = {}
    for section in ("missions", "laps", "faults"):
        if section in tasks:
            got = run_tasks(sorted(tasks[section], key=lambda t: t[1].get("variant", "").startswith("lab")),
                            args.workers, False, section, Path(args.out).with_suffix(f".{section}.jsonl"))
            raw[section] = [r for chunk in got for r in (chunk if isinstance(chunk, list) else [chunk])]
    if "cost" in tasks:  # one at a time, each in a fresh process: timings and memory peaks are its own
        got = run_tasks(tasks["cost"], 1, True, "cost")
        results["cost"] = {
            "per_tick": sorted([r for r in got if "variant" in r], key=lambda r: r["variant"]),
            "offices": sorted([r for r in got if "offices" in r], key=lambda r: r["offices"]),
            "resolution": sorted([r for r in got if "width" in r], key=lambda r: r["width"]),
        }
        results["cost"]["ratios"] = report.cost_ratios(results["cost"])
    if "missions" in raw:
        results["missions"] = report.missions(raw["missions"])
    if "laps" in raw:
        results["laps"] = report.laps(raw["laps"], DEFAULT_SPEED)
        results["speeds"] = report.speeds(raw["laps"])
    if "faults" in raw:
        results["faults"] = report.faults(raw["faults"])
    results["wall_min"] = (time.monotonic() - t0) / 60.0
    results["raw"] = raw
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1, default=str))
    table = report.markdown(results)
    out.with_suffix(".md").write_text(table + "\n")
    print(table)
    if args.readme:
        update_readme(table)
    return 0


if __name__ == "__main__":
    sys.exit(main())
