"""How `mission sweep` scales with workers: the same runs with 1, 2, ... workers, in one run.

    python benchmarks/sweep_scaling.py                       # lab.yaml, seeds 1-8, 1 and 2 workers
    python benchmarks/sweep_scaling.py --workers 1,2,4 --ray local   # also on a local Ray instance
    python benchmarks/sweep_scaling.py --ray auto                    # on a running Ray cluster
    python benchmarks/sweep_scaling.py --one-by-one                  # also the runs as separate run-mission calls

Each sweep is the `mission sweep` command itself, in a fresh process, timed from outside; the
rows of every sweep are checked to be the same runs (wall times aside). Results go to
benchmarks/results/sweep_scaling.json, and one line to paste into README's benchmark section.
:func:`measure` is benchmarks/run.py's scaling section.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MISSION_BIN = Path(sys.executable).with_name("mission")


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def sweep(mission: str, seeds: str, extra: list[str], out: Path) -> tuple[float, float]:
    """(wall seconds, CPU seconds of the command and its worker processes; Ray's own workers not counted)."""
    cmd = [str(MISSION_BIN), "sweep", mission, "--seeds", seeds, "--quiet", "--out", str(out), *extra]
    t0, cpu0 = time.monotonic(), _children_cpu()
    subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return time.monotonic() - t0, _children_cpu() - cpu0


def one_by_one(mission: str, seeds: str) -> tuple[float, float]:
    """The same runs one after another, each its own `run-mission --sim --seed N --no-log` process."""
    from missions.commands.sweep import parse_seeds

    t0, cpu0 = time.monotonic(), _children_cpu()
    for seed in parse_seeds(seeds):
        subprocess.run([str(MISSION_BIN.with_name("run-mission")), mission, "--sim", "--seed", str(seed), "--no-log",
                        "--quiet"], check=False, cwd=ROOT, stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL)
    return time.monotonic() - t0, _children_cpu() - cpu0


def same_runs(a: Path, b: Path) -> bool:
    strip = lambda rows: [{k: v for k, v in r.items() if k != "wall_time_s"} for r in rows]
    return strip(json.loads(a.read_text())) == strip(json.loads(b.read_text()))


def measure(mission: str = "missions/lab.yaml", seeds: str = "1-8", workers: tuple[int, ...] = (1, 2),
            ray: str | None = None, ray_workers: int | None = None, one_by_one_first: bool = False,
            say=lambda line: None) -> dict:
    """The same sweep with each worker count (and on Ray at ``ray``), each timed from outside: wall
    and CPU seconds, the speed-up over the first (``speed_up``: its wall over this one's, a ratio),
    cores used, and whether the rows are the same runs. benchmarks/run.py's scaling section."""
    results = []
    load = os.getloadavg()[0]
    if one_by_one_first:
        wall, cpu = one_by_one(mission, seeds)
        results.append({"label": "run-mission one by one", "args": [], "wall_s": round(wall, 2),
                        "cpu_s": round(cpu, 2), "same_runs_as_first_sweep": None})
        say(f"run-mission one by one: {wall:.1f} s")
    with tempfile.TemporaryDirectory() as tmp:
        outs = []
        configs = [(f"{n} worker{'s' * (n > 1)}", ["--workers", str(n)]) for n in workers]
        if ray:
            ray_extra = ["--ray", ray] + (["--workers", str(ray_workers)] if ray_workers else [])
            configs.append((f"Ray {ray}" + (f", {ray_workers} CPUs" if ray_workers else ""), ray_extra))
        for label, extra in configs:
            out = Path(tmp) / f"{len(outs)}.json"
            wall, cpu = sweep(mission, seeds, extra, out)
            outs.append(out)
            results.append({"label": label, "args": extra, "wall_s": round(wall, 2), "cpu_s": round(cpu, 2),
                            "same_runs_as_first_sweep": same_runs(outs[0], out)})
            say(f"{label}: {wall:.1f} s wall, {cpu:.1f} s CPU")
    base = results[0]["wall_s"]  # the first: one by one, or the first worker count
    for r in results:
        r["speed_up"] = round(base / r["wall_s"], 2)
        r["cores_used"] = round(r["cpu_s"] / r["wall_s"], 2)  # below the workers: the machine was busy
    return {
        "date": time.strftime("%Y-%m-%d"), "mission": mission, "seeds": seeds,
        "cores": os.cpu_count(), "load_average_at_start": load, "load_average_at_end": os.getloadavg()[0],
        "python": platform.python_version(), "sweeps": results,
        "same_runs": all(r["same_runs_as_first_sweep"] is not False for r in results),
    }


def line(report: dict) -> str:
    """The one line for README's benchmark section."""
    runs = ", ".join(f"{r['label']} {r['wall_s']:.1f} s ({r['speed_up']:.2f}x, {r['cores_used']:.2f} cores used)"
                     for r in report["sweeps"])
    return (f"`mission sweep {report['mission']} --seeds {report['seeds']}` timed from outside: {runs}; "
            f"same runs in every sweep: {report['same_runs']}; load average {report['load_average_at_start']:.1f} "
            f"at the start, {report['load_average_at_end']:.1f} at the end")


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mission", default="missions/lab.yaml")
    p.add_argument("--seeds", default="1-8")
    p.add_argument("--workers", default="1,2", help="worker counts for the process pool (default 1,2)")
    p.add_argument("--ray", metavar="ADDRESS", help="also run the sweep on Ray at ADDRESS (local: start one here)")
    p.add_argument("--ray-workers", type=int, default=None, help="with --ray local: its CPUs (default: every core)")
    p.add_argument("--one-by-one", action="store_true",
                   help="first time the runs as one run-mission process each, one after another")
    args = p.parse_args()
    report = measure(args.mission, args.seeds, tuple(map(int, args.workers.split(","))), args.ray, args.ray_workers,
                     args.one_by_one, lambda text: print(text, file=sys.stderr, flush=True))
    path = ROOT / "benchmarks" / "results" / "sweep_scaling.json"
    path.write_text(json.dumps(report, indent=1) + "\n")
    print(line(report))
    print(f"wrote {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
