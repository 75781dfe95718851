"""How fast the simulator runs a mission: the product's own figure and the whole process (a benchmark, not a test).

Two figures for missions/lab.yaml (640x480 camera, run log on, seed 1):

- **in process**: ``sim_time_s / wall_time_s`` of ``run-mission --json`` (the run loop's own clock);
- **whole process**: simulated seconds over the wall time of the whole ``run-mission`` process
  (start-up, world building and the log included), timed from outside, with its CPU seconds
  (``resource.getrusage`` of the finished child, what ``/usr/bin/time`` reports). The runs use
  Python's bytecode cache, as a user's do (an uncounted first run fills it).

With ``--before REV`` the same runs are made, in turn (A B A B ...), on a temporary git worktree
of REV (or on a folder holding another copy of the repository), so each figure also comes as a ratio pair by pair, which holds when a shared machine's
speed drifts. Results go to ``benchmarks/results/sim_speed.json``.

Run from the repository root: ``python benchmarks/sim_speed.py [--runs 5] [--before REV]``.
:func:`measure` is benchmarks/run.py's sim section (the working tree, a couple of runs).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "benchmarks" / "results" / "sim_speed.json"
ENTRY = "import sys; from missions.commands.cli import run_mission_main; sys.exit(run_mission_main())"


def one_run(tree: Path, mission: str, seed: int, log_dir: str) -> dict[str, float]:
    """One whole ``run-mission`` process on ``tree``'s code: its summary and what it cost."""
    env = dict(os.environ, PYTHONPATH=str(tree))  # this tree's packages before the installed ones
    # Python's own default: compiled modules cached in __pycache__ (the uncounted first run writes
    # them), as on a user's machine; a PYTHONDONTWRITEBYTECODE=1 environment (this sandbox sets it)
    # would recompile every module in every process, 0.2 s of each run's start-up
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-c", ENTRY, mission, "--sim", "--seed", str(seed), "--json", "--quiet",
                           "--log", log_dir], cwd=tree, env=env, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    summary = json.loads(done.stdout.strip().splitlines()[-1])
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    sim = float(summary["sim_time_s"])
    return {"in_process_x": sim / float(summary["wall_time_s"]), "whole_process_x": sim / wall,
            "process_wall_s": wall, "process_cpu_s": cpu, "cpu_per_wall": cpu / wall, "sim_time_s": sim,
            "readings": summary["readings"], "delivered": summary["delivered"]}


def medians(runs: list[dict[str, float]]) -> dict[str, float]:
    keys = ["in_process_x", "whole_process_x", "process_wall_s", "process_cpu_s", "cpu_per_wall"]
    return {k: round(statistics.median(r[k] for r in runs), 3) for k in keys}


def measure_trees(trees: dict[str, Path], mission: str, seed: int, runs: int, log_dir: str,
                  say=print) -> dict[str, list[dict[str, float]]]:
    """``runs`` counted runs per tree, in turn (A B A B ...), after one uncounted round that warms
    the file cache; ``say`` gets a line per counted run."""
    out: dict[str, list[dict[str, float]]] = {name: [] for name in trees}
    for i in range(runs + 1):
        for name, tree in trees.items():
            r = one_run(tree, mission, seed, log_dir)
            if i > 0:  # the first round warms the file cache
                out[name].append(r)
                say(f"{name:6s} run {i}: in process {r['in_process_x']:5.1f}x, whole process "
                    f"{r['whole_process_x']:5.1f}x ({r['process_wall_s']:.2f} s wall, "
                    f"{r['process_cpu_s']:.2f} s CPU)")
    return out


def measure(mission: str = "missions/lab.yaml", seed: int = 1, runs: int = 2, say=lambda line: None) -> dict:
    """The working tree's figures (benchmarks/run.py's sim section): ``runs`` whole ``run-mission``
    processes after one uncounted, their medians and each run."""
    with tempfile.TemporaryDirectory() as tmp:
        got = measure_trees({"after": ROOT}, mission, seed, runs, f"{tmp}/logs", say)["after"]
    return {"mission": mission, "seed": seed, "camera": "640x480", "run_log": True, "runs": runs,
            "medians": medians(got), "runs_detail": got}


def machine() -> str:
    model = platform.processor() or platform.machine()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                model = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    return f"{model}, {os.cpu_count()} cores (load {load:.1f} at start), Python {platform.python_version()}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5, help="counted runs per tree (one more, first, is not counted)")
    parser.add_argument("--before", metavar="REV", help="also time this git revision (or a folder holding a copy of "
                        "the repository), in turn with the working tree")
    parser.add_argument("--mission", default="missions/lab.yaml")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--out", type=Path, default=OUT)
    args = parser.parse_args()
    started = machine()
    trees = {"after": ROOT}
    with tempfile.TemporaryDirectory() as tmp:
        worktree = bool(args.before) and not Path(args.before).is_dir()
        if worktree:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", f"{tmp}/before", args.before],
                           check=True, capture_output=True)
        if args.before:
            trees = {"before": Path(tmp) / "before" if worktree else Path(args.before).resolve(), **trees}
        try:
            runs = measure_trees(trees, args.mission, args.seed, args.runs, f"{tmp}/logs",
                                 lambda line: print(line, flush=True))
        finally:
            if worktree:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", f"{tmp}/before"],
                               check=False, capture_output=True)
    result: dict[str, object] = {
        "date": date.today().isoformat(), "machine": started, "mission": args.mission, "seed": args.seed,
        "camera": "640x480", "run_log": True, "runs": args.runs,
        "before_rev": args.before, "medians": {name: medians(r) for name, r in runs.items()},
        "runs_detail": {name: [{k: v for k, v in x.items() if k not in ("readings", "delivered")} for x in r]
                        for name, r in runs.items()},
    }
    if args.before:
        same = all(a["readings"] == b["readings"] and a["delivered"] == b["delivered"]
                   and a["sim_time_s"] == b["sim_time_s"] for a, b in zip(runs["before"], runs["after"]))
        ratios = {}
        for k in ("in_process_x", "whole_process_x", "process_cpu_s"):
            pairs = sorted(b[k] / a[k] for a, b in zip(runs["before"], runs["after"]))
            ratios[k] = {"median": round(statistics.median(pairs), 3), "min": round(pairs[0], 3),
                         "max": round(pairs[-1], 3)}
        result["after_over_before"] = ratios
        result["same_run"] = same
    args.out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps({k: result[k] for k in result if k != "runs_detail"}, indent=1))


if __name__ == "__main__":
    main()
