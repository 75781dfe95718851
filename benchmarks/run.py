"""The benchmark suite: the report's method (missions/seed.yaml) against ours (missions/lab.yaml),
side by side in one run, on the generated lab world and on the floor-image world, and issue 13's
figures (the lap ratio, the simulator's speed, the fault soak, the sweep's scaling) in the same run.

    python benchmarks/run.py              # the full suite (budget: 15 min on 2 cores); prints its estimate
    python benchmarks/run.py --quick      # every section with small counts (about 4 min on 2 idle cores)
    python benchmarks/run.py --ablation-runs 5 --seed-soak 1   # also recoveries switched off (~4 min more)
    python benchmarks/run.py --sections faults --soak 80       # just a longer soak
    python benchmarks/run.py --sections faults --soak-first 51 # a held-out soak: seeds 51-100, never tuned on
    python benchmarks/run.py --ray auto   # the scaling section also times the sweep on a Ray cluster
    python benchmarks/run.py --readme     # also put the tables into README.md

Sections (all on by default) and what the default run counts, to stay within 15 minutes on 2 cores
(what it costs is the simulator's speed: on 2026-12-15 a lab.yaml run was ~2.6 CPU s, one of the
report's method ~20, and the fault soak's 450 runs were about two thirds of the whole):

- missions: localization and deliveries from every start office (seed k starts before office
  (k - 1) mod 12; fewer than 12 seeds are spread over the start offices): ``--report-seeds`` (12)
  runs per world of the report's method, ``--seeds`` (12) of ours, one per start office. Both
  methods are deterministic enough that more seeds add little: on 2026-12-14, over 100 seeds, the
  runs from one start office agreed across all their 8-9 seeds (the same offices to localize, the
  same outcome, mission times within 2 s) for both methods on the generated world and for ours on
  the image world. Seeds 1-12 alone gave the same table there as all 100 (offices to localize
  median / p90, shares localized, exact, false deliveries; mission time medians 1-3% higher, as
  the 12 start offices weigh equally). The report's method takes ~540 simulated seconds a run
  (~20 CPU s): its 200 runs were most of the 54 minutes. On the floor-image world the report's
  method does vary with the seed (over 100 seeds 73% exact, 17 false deliveries, localized
  median / p90 6 / 16 offices; seeds 1-12: 83%, 2, 5 / 11): that column is a rough figure, and
  the table's header says how many runs it rests on.
- laps: one lap with the deliveries on the way against the physical limit, and the highest
  cruise speed that never loses the line (ours and the report's at 4 speeds each, one seed).
- lap_ratio: lab.yaml's own mission (its start, its targets) over ``--lap-ratio-seeds`` (10):
  the summary's lap_ratio (median, max), false deliveries, line lost (benchmarks/lap_ratio.py).
- faults: one random injected fault per run: ``--soak`` (50) runs per fault for lab.yaml (450
  runs); ``--ablation-runs`` of them again with a recovery switched off and ``--seed-soak`` for the
  report's method (both 0 by default: 5 and 1 add ~4 min).
- cost: per-tick time, simulator speed, memory, scaling with offices and camera resolution
  (``--cost-seconds`` 20 simulated seconds each, each in a fresh process, one at a time).
- sim: the simulator's speed for lab.yaml, in process and whole process (benchmarks/sim_speed.py).
- scaling: `mission sweep missions/lab.yaml --seeds 1-8` with 1 and 2 workers (and on Ray with
  ``--ray``), timed from outside, as ratios (benchmarks/sweep_scaling.py).

The mission, lap, lap-ratio and fault runs are one `mission sweep` task list
(missions/commands/sweep.py: each a ``Task`` whose runner is the benchmark's measurement,
benchmarks/suite/runs.py; all run by ``execute`` on ``--workers`` processes, longest first). sim,
scaling and cost run first, alone, since they time the machine. At the end the run prints what
the default run would take, from this run's CPU seconds per run of each kind. Results go to
benchmarks/results/benchmark.json and benchmark.md.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import re
import statistics
import sys
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from benchmarks import lap_ratio, sim_speed, sweep_scaling  # noqa: E402
from benchmarks.suite import cost, report, runs  # noqa: E402
from benchmarks.suite.faults import FAULTS, scenario  # noqa: E402
from benchmarks.suite.variants import MISSIONS, VARIANTS, load, mission_data  # noqa: E402
from missions.commands.sweep import Task, default_workers, execute  # noqa: E402
from missions.limits import MAX_OFFICES  # noqa: E402

SECTIONS = ["missions", "laps", "lap_ratio", "faults", "cost", "sim", "scaling"]
POOL_SECTIONS = ("missions", "laps", "lap_ratio", "faults")  # one sweep task list
#: Lap speeds (each variant's shipped speed is added): the report's method at 4 (its lap at 0.03 m/s is
#: ~550 sim s, the others 100-200 s), ours at 4; 0.22-0.26 is where the line was lost before.
SPEEDS = {"seed": [0.03, 0.14, 0.22, 0.26], "lab": [0.14, 0.18, 0.22, 0.26]}
MISSION_S = {"seed": 370.0, "lab": 48.5}  # typical mission time from office 0, for placing soak faults
LAP_TIME_LIMIT_S = 5000.0
LAB_START = yaml.safe_load((MISSIONS / "lab.yaml").read_text())["map"]["start_before"]  # its own mission's start
NO_MISMATCH = ("no mismatch test", {"localization": {"mismatch": None}})
NO_LIFT = ("no lift guard", {"safety": {"lift": None}})
NO_ODOMETRY = ("no odometry", {"localization": {"odometry": None}})
#: The same fault runs with a recovery switched off: what each recovery is worth.
ABLATIONS: dict[str, list[tuple[str, dict[str, Any]]]] = {
    "kidnaps": [NO_LIFT, ("no lift guard, no mismatch test", {**NO_LIFT[1], **NO_MISMATCH[1]})],
    "missed_patches": [NO_ODOMETRY, NO_MISMATCH], "false_patches": [NO_ODOMETRY, NO_MISMATCH],
}
README_BEGIN, README_END = "<!-- benchmark:begin -->", "<!-- benchmark:end -->"

#: Counts of the default run and of --quick (an option given explicitly wins over both).
DEFAULTS = {"seeds": 12, "report_seeds": 12, "lap_seeds": 1, "lap_ratio_seeds": 10, "soak": 50, "ablation_runs": 0,
            "seed_soak": 0, "cost_seconds": 20.0, "sim_runs": 2, "scaling_seeds": "1-8"}
QUICK = {"seeds": 4, "report_seeds": 2, "lap_seeds": 1, "lap_ratio_seeds": 2, "soak": 2, "ablation_runs": 1,
         "seed_soak": 0, "cost_seconds": 10.0, "sim_runs": 1, "scaling_seeds": "1-2"}
COUNTS = list(DEFAULTS)
#: Rough simulated seconds of a run, to start the longest first (the pool then ends together).
EXPECTED_SIM_S = {"seed": 520.0, "lab": 60.0}


@dataclass
class Planned:
    """One run of the pool sections: its section, what the benchmark planned (added to its row) and its task."""

    section: str
    meta: dict[str, Any]
    variant: str
    start: int
    seed: int
    overrides: dict[str, Any] | None = None
    runner: str = runs.MISSION
    max_time_s: float | None = None
    expected_s: float = 0.0
    kind: tuple[str, ...] = field(default_factory=tuple)  # what its cost is estimated by

    def task(self, index: int) -> Task:
        v = VARIANTS[self.variant]
        text = yaml.safe_dump(mission_data(v, self.start, self.overrides), sort_keys=False)
        return Task(index, text, str(MISSIONS / v.mission), self.seed, self.max_time_s, self.runner)


def counts(args: argparse.Namespace) -> dict[str, Any]:
    base = QUICK if args.quick else DEFAULTS
    return {k: base[k] if getattr(args, k) is None else getattr(args, k) for k in COUNTS}


def mission_seeds(count: int) -> list[int]:
    """Seeds 1..count; fewer than 12 are spread over the start offices (2: seeds 1 and 7, starts 0 and 6)."""
    if count <= 0 or count >= 12:
        return list(range(1, count + 1))
    return sorted({1 + (i * 12) // count for i in range(count)})


def shipped_speed(variant: str) -> float:
    return load(VARIANTS[variant], 0).spec.line_following.cruise_speed


def plan(args: argparse.Namespace) -> list[Planned]:
    """Every run of the pool sections (missions, laps, lap_ratio, faults) that ``args`` asks for."""
    n = counts(args)
    out: list[Planned] = []
    if "missions" in args.sections:
        for name, v in VARIANTS.items():  # seed k starts before office (k - 1) mod 12: all start offices
            for seed in mission_seeds(n["report_seeds"] if v.method == "seed" else n["seeds"]):
                start = (seed - 1) % 12
                out.append(Planned("missions", {"variant": name, "start": start, "seed": seed}, name, start, seed,
                                   expected_s=EXPECTED_SIM_S[v.method], kind=("missions", name)))
    if "laps" in args.sections:
        for name, v in VARIANTS.items():
            shipped = shipped_speed(name)
            speeds = sorted(set(SPEEDS[v.method]) | {shipped}) if not args.quick else sorted({shipped,
                                                                                              SPEEDS[v.method][-1]})
            for speed in speeds:
                for seed in range(1, n["lap_seeds"] + 1):
                    overrides = {"stop_when": {"all_delivered": False, "time_s": LAP_TIME_LIMIT_S},
                                 "line_following": {"cruise_speed": speed}}
                    out.append(Planned("laps", {"variant": name}, name, 0, seed, overrides, runs.LAP,
                                       expected_s=15.0 / speed + 60.0, kind=("laps", name, f"{speed:.2f}")))
    if "lap_ratio" in args.sections:
        for seed in range(1, n["lap_ratio_seeds"] + 1):  # the mission's own start (lab.yaml: before office 0)
            out.append(Planned("lap_ratio", {"mission": "missions/lab.yaml"}, "lab/generated", LAB_START, seed,
                               runner="benchmarks.lap_ratio:measure",
                               expected_s=MISSION_S["lab"], kind=("lap_ratio",)))
    if "faults" in args.sections:
        first = getattr(args, "soak_first", 1)
        for fault in args.faults or FAULTS:
            for seed in range(first, first + n["soak"]):
                spec = scenario(fault, seed, MISSION_S["lab"])
                meta = {"variant": "lab/generated", "fault": fault, "spec": spec}
                with_fault = {"sim": {"faults": {fault: [spec]}}}
                out.append(Planned("faults", {**meta, "label": "lab/generated"}, "lab/generated", 0, seed, with_fault,
                                   runs.FAULT, expected_s=MISSION_S["lab"], kind=("faults", "lab/generated")))
                for label, overrides in ABLATIONS.get(fault, []) if seed - first < n["ablation_runs"] else []:
                    if args.ablations is not None and label not in args.ablations:
                        continue
                    out.append(Planned("faults", {**meta, "label": f"lab/generated, {label}"}, "lab/generated", 0,
                                       seed, {**overrides, **with_fault}, runs.FAULT, expected_s=MISSION_S["lab"],
                                       kind=("faults", "lab/generated, ablation")))
            for seed in range(first, first + n["seed_soak"]):
                spec = scenario(fault, seed, MISSION_S["seed"])
                out.append(Planned("faults", {"variant": "seed/generated", "label": "seed/generated", "fault": fault,
                                              "spec": spec}, "seed/generated", 0, seed,
                                   {"sim": {"faults": {fault: [spec]}}}, runs.FAULT, expected_s=MISSION_S["seed"],
                                   kind=("faults", "seed/generated")))
    return out


def run_pool(planned: list[Planned], workers: int, out: Path) -> tuple[dict[str, list[dict]], float, float]:
    """Every planned run as one sweep task list on ``workers`` processes, the longest first; the
    rows by section (planned fields, then the runner's row), the wall seconds it took and the
    workers' start-up (to the first result, less that run's own CPU time). Each row
    is also appended, as it comes, to ``<out>.<section>.jsonl``."""
    order = sorted(range(len(planned)), key=lambda i: -planned[i].expected_s)  # stable: groups stay together
    tasks = [planned[i].task(k) for k, i in enumerate(order)]
    by_task = [planned[i] for i in order]
    for section in {p.section for p in planned}:
        out.with_suffix(f".{section}.jsonl").unlink(missing_ok=True)
    done: dict[str, int] = defaultdict(int)
    total: dict[str, int] = defaultdict(int)
    for p in planned:
        total[p.section] += 1
    rows: dict[str, list[dict]] = defaultdict(list)
    t0 = time.monotonic()
    startup: list[float] = []

    def seen(result: dict[str, Any]) -> None:
        p = by_task[result["index"]]
        if not startup:
            startup.append(max(0.0, time.monotonic() - t0 - result.get("row", {}).get("cpu_s", 0.0)))
        if "mission_error" in result:
            raise SystemExit(f"benchmark: {p.section} {p.meta}: {result['mission_error']}")
        row = {**p.meta, **result["row"]}
        with out.with_suffix(f".{p.section}.jsonl").open("a") as f:
            f.write(json.dumps(row, default=str) + "\n")
        # what the estimate groups by (dropped before the rows are saved)
        rows[p.section].append({**row, "_kind": _kind_chain(p), "_method": VARIANTS[p.variant].method})
        done[p.section] += 1
        print(f"[{time.monotonic() - t0:6.0f} s] {p.section}: {done[p.section]}/{total[p.section]}", file=sys.stderr,
              flush=True)

    execute(tasks, workers=workers, on_result=seen)
    wall = time.monotonic() - t0
    for section, rs in rows.items():
        errors = [r for r in rs if r.get("outcome") == "error"]
        if errors:
            raise SystemExit(f"benchmark: {len(errors)} {section} runs raised an error, e.g. {errors[0]}")
    return dict(rows), wall, (startup or [0.0])[0]


def _call(task: tuple[Callable[..., Any], dict[str, Any]]) -> Any:
    fn, kwargs = task
    t0 = time.monotonic()
    result = fn(**kwargs)
    return {**result, "process_wall_s": round(time.monotonic() - t0, 3)}


def fresh_processes(tasks: list[tuple[Callable[..., Any], dict[str, Any]]], label: str) -> list[Any]:
    """One at a time, each in a new process: its timings and memory peak are its own (the cost section)."""
    results: list[Any] = []
    ctx = multiprocessing.get_context("fork")
    t0 = time.monotonic()
    with ctx.Pool(1, maxtasksperchild=1) as pool:
        for i, result in enumerate(pool.imap(_call, tasks), 1):
            results.append(result)
            print(f"[{time.monotonic() - t0:6.0f} s] {label}: {i}/{len(tasks)}", file=sys.stderr, flush=True)
    return results


def cost_tasks(seconds: float) -> list[tuple[Callable[..., Any], dict[str, Any]]]:
    tasks: list[tuple[Callable[..., Any], dict[str, Any]]] = [
        (cost.per_tick, {"variant": n, "seconds": seconds}) for n in ("lab/generated", "seed/generated")]
    tasks += [(cost.offices, {"n": n, "seconds": seconds * 2 / 3}) for n in (12, 100, MAX_OFFICES)]  # the most allowed
    tasks += [(cost.resolution, {"width": w, "seconds": seconds / 2}) for w in (160, 320, 640, 1280)]
    return tasks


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
    load_avg = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    return {"cpu": cpu, "cores": cores, "load_average_at_start": load_avg, "python": platform.python_version(),
            "numpy": numpy.__version__, "opencv": cv2.__version__, "platform": platform.platform(),
            "summary": f"{cpu}, {cores} cores (load {load_avg:.1f} at start), Python {platform.python_version()}"}


def update_readme(table: str) -> None:
    path = ROOT / "README.md"
    text = path.read_text()
    if README_BEGIN not in text or README_END not in text:
        raise SystemExit(f"README.md has no {README_BEGIN} ... {README_END} section to update")
    block = f"{README_BEGIN}\n{table}\n{README_END}"
    path.write_text(re.sub(re.escape(README_BEGIN) + ".*?" + re.escape(README_END), lambda _: block, text, flags=re.S))

# ------------------------------------------------------------------ the estimate


def _mean(values: list[float]) -> float | None:
    return statistics.fmean(values) if values else None


def estimate(results: dict[str, Any], args: argparse.Namespace, workers: int) -> dict[str, Any]:
    """The default run's wall time, from this run's costs: each default pool run costs the mean CPU
    seconds of this run's runs of its kind (else of its section and method, else of its method per
    expected simulated second); the pool's wall is their sum over the workers, at this run's
    parallel efficiency and at a perfect one; sim, scaling and cost scale with their counts."""
    rows = [r for section in POOL_SECTIONS for r in results.get("raw", {}).get(section, [])]
    kinds: dict[tuple[str, ...], list[float]] = defaultdict(list)
    per_sim_s: dict[str, list[float]] = defaultdict(list)
    for r in rows:
        for k in r["_kind"]:
            kinds[k].append(r["cpu_s"])
        if r.get("sim_time_s"):
            per_sim_s[r["_method"]].append(r["cpu_s"] / r["sim_time_s"])
    default = argparse.Namespace(**{**vars(args), "quick": False, "sections": SECTIONS, "faults": None,
                                    "ablations": None, **{k: None for k in COUNTS}})
    cpu, by_kind = 0.0, {}
    for p in plan(default):
        method = VARIANTS[p.variant].method
        cost_s = next((_mean(kinds[k]) for k in _kind_chain(p) if kinds.get(k)), None)
        if cost_s is None:
            rate = _mean(per_sim_s.get(method, []) or [x for v in per_sim_s.values() for x in v])
            cost_s = (rate or 0.1) * p.expected_s
        cpu += cost_s
        key = " ".join(p.kind[:2])
        by_kind.setdefault(key, [0, 0.0])
        by_kind[key][0] += 1
        by_kind[key][1] += cost_s
    pool_wall, pool_cpu = results.get("pool_wall_s"), sum(r["cpu_s"] for r in rows)
    startup = results.get("pool_startup_s", 0.0)  # the workers' start, before the first run's own time
    efficiency = min(1.0, pool_cpu / (workers * (pool_wall - startup))) if pool_wall and rows else 1.0
    serial = {}
    n_now, n_default = counts(args), DEFAULTS
    if "cost" in results:
        c = results["cost"]
        items = [*c.get("per_tick", []), *c.get("offices", []), *c.get("resolution", [])]
        scale = n_default["cost_seconds"] / n_now["cost_seconds"]
        serial["cost"] = sum(r["process_wall_s"] + r["wall_s"] * (scale - 1) for r in items)
    if "sim" in results:
        serial["sim"] = results["sim"]["section_wall_s"] * (n_default["sim_runs"] + 1) / (n_now["sim_runs"] + 1)
    if "scaling" in results:  # each sweep: its start (this run's, less its runs) and the default's runs
        from missions.commands.sweep import parse_seeds

        per_run = _mean(kinds.get(("lap_ratio",), [])) or 3.0  # the same mission's runs
        n_now_runs, n_default_runs = (len(parse_seeds(x["scaling_seeds"])) for x in (n_now, n_default))
        serial["scaling"] = 0.0
        for sweep in results["scaling"]["sweeps"]:
            cores = min(int(sweep["args"][-1]) if sweep["args"][:1] == ["--workers"] else workers, workers)
            start = max(0.0, sweep["wall_s"] - n_now_runs * per_run / cores)
            serial["scaling"] += start + n_default_runs * per_run / cores
    serial_s = sum(serial.values())
    return {
        "workers": workers, "pool_cpu_s": round(cpu, 1), "parallel_efficiency_measured": round(efficiency, 2),
        "pool_startup_s": round(startup, 1),
        "pool_wall_s_at_measured_efficiency": round(startup + cpu / workers / efficiency, 1),
        "pool_wall_s_at_full_efficiency": round(startup + cpu / workers, 1),
        "serial_wall_s": {k: round(v, 1) for k, v in serial.items()},
        "total_min": round((startup + cpu / workers / efficiency + serial_s) / 60, 1),
        "total_min_at_full_efficiency": round((startup + cpu / workers + serial_s) / 60, 1),
        "by_kind": {k: {"runs": v[0], "cpu_s_per_run": round(v[1] / v[0], 2), "cpu_s": round(v[1], 1)}
                    for k, v in by_kind.items()},
        "load_average_at_start": results["machine"]["load_average_at_start"],
        "note": "sim, scaling and cost not run here count as 0" if not all(s in results for s in ("cost", "sim",
                                                                                                   "scaling")) else "",
    }


def _kind_chain(p: Planned) -> list[tuple[str, ...]]:
    method = VARIANTS[p.variant].method
    return [p.kind, p.kind[:2], (p.section, method)]


def estimate_text(e: dict[str, Any]) -> str:
    lines = [(f"default run estimate: {e['total_min']} min on {e['workers']} workers at this run's parallel "
              f"efficiency ({e['parallel_efficiency_measured']}), {e['total_min_at_full_efficiency']} min at a full "
              f"one (load {e['load_average_at_start']:.1f} at this run's start)"
              f"{'; ' + e['note'] if e['note'] else ''}"),
             f"  pool: {e['pool_cpu_s']:.0f} CPU s; serial sections (wall s): "
             + ", ".join(f"{k} {v:.0f}" for k, v in e["serial_wall_s"].items())]
    for k, v in sorted(e["by_kind"].items(), key=lambda kv: -kv[1]["cpu_s"]):
        lines.append(f"  {k}: {v['runs']} runs x {v['cpu_s_per_run']:.2f} CPU s = {v['cpu_s']:.0f} CPU s")
    return "\n".join(lines)

# ------------------------------------------------------------------ main


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="small counts for every section (a few minutes)")
    p.add_argument("--seeds", type=int, help=f"our mission runs per world (default {DEFAULTS['seeds']}; "
                   f"--quick {QUICK['seeds']})")
    p.add_argument("--report-seeds", type=int, help="the report's method's mission runs per world (default "
                   f"{DEFAULTS['report_seeds']}: one per start office; --quick {QUICK['report_seeds']})")
    p.add_argument("--lap-seeds", type=int, help=f"laps per speed (default {DEFAULTS['lap_seeds']})")
    p.add_argument("--lap-ratio-seeds", type=int, help=f"runs of lab.yaml's own mission for the lap ratio (default "
                   f"{DEFAULTS['lap_ratio_seeds']})")
    p.add_argument("--soak", type=int, help=f"fault runs per fault for lab.yaml (default {DEFAULTS['soak']}; "
                   f"--quick {QUICK['soak']})")
    p.add_argument("--soak-first", type=int, default=1,
                   help="the soak's first seed (default 1; seeds 1-50 have been looked at while tuning: a held-out "
                   "soak takes fresh ones, e.g. --soak-first 51)")
    p.add_argument("--ablation-runs", type=int, help="of those, how many also run with a recovery switched off "
                   f"(default {DEFAULTS['ablation_runs']})")
    p.add_argument("--faults", nargs="+", choices=FAULTS, help="soak only these faults, in this order (default all)")
    p.add_argument("--ablations", nargs="*", help="only these switched-off recoveries (e.g. 'no odometry'; default all)")
    p.add_argument("--seed-soak", type=int, help=f"fault runs per fault for seed.yaml (default {DEFAULTS['seed_soak']})")
    p.add_argument("--cost-seconds", type=float, help="simulated seconds per cost measurement (default "
                   f"{DEFAULTS['cost_seconds']:g}; offices 2/3 and resolution 1/2 of it)")
    p.add_argument("--sim-runs", type=int, help=f"counted whole-process runs for the sim section (default "
                   f"{DEFAULTS['sim_runs']}, after one uncounted)")
    p.add_argument("--scaling-seeds", help=f"seeds of the scaling sweep (default {DEFAULTS['scaling_seeds']})")
    p.add_argument("--ray", metavar="ADDRESS", help="the scaling section also times the sweep on Ray at ADDRESS "
                   "(local: a Ray instance started here)")
    p.add_argument("--workers", type=int, default=None, help="worker processes for the runs (default: every core)")
    p.add_argument("--sections", nargs="+", default=SECTIONS, choices=SECTIONS)
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "benchmark.json"))
    p.add_argument("--readme", action="store_true", help="write the tables into README.md's benchmark section")
    args = p.parse_args(argv)
    workers = args.workers or default_workers()
    n = counts(args)
    t0 = time.monotonic()
    command = "python benchmarks/run.py" + "".join(f" {a}" for a in (argv if argv is not None else sys.argv[1:]))
    results: dict[str, Any] = {"date": time.strftime("%Y-%m-%d"), "machine": machine(), "command": command,
                               "quick": args.quick, "workers": workers, "counts": n, "sections": args.sections}
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    say = lambda line: print(line, file=sys.stderr, flush=True)  # noqa: E731
    if "sim" in args.sections:
        s0 = time.monotonic()
        results["sim"] = sim_speed.measure("missions/lab.yaml", 1, n["sim_runs"], lambda line: say(f"sim: {line}"))
        results["sim"]["section_wall_s"] = round(time.monotonic() - s0, 1)
    if "scaling" in args.sections:
        s0 = time.monotonic()
        results["scaling"] = sweep_scaling.measure("missions/lab.yaml", n["scaling_seeds"], (1, 2), args.ray,
                                                   say=lambda line: say(f"scaling: {line}"))
        results["scaling"]["section_wall_s"] = round(time.monotonic() - s0, 1)
    if "cost" in args.sections:
        got = fresh_processes(cost_tasks(n["cost_seconds"]), "cost")
        results["cost"] = {
            "per_tick": sorted([r for r in got if "variant" in r], key=lambda r: r["variant"]),
            "offices": sorted([r for r in got if "offices" in r], key=lambda r: r["offices"]),
            "resolution": sorted([r for r in got if "width" in r], key=lambda r: r["width"]),
        }
        results["cost"]["ratios"] = report.cost_ratios(results["cost"])
    planned = plan(args)
    raw: dict[str, list[dict]] = {}
    if planned:
        say(f"runs: {len(planned)} on {workers} workers (" + ", ".join(
            f"{s} {sum(p.section == s for p in planned)}" for s in POOL_SECTIONS if any(p.section == s for p in planned))
            + ")")
        raw, results["pool_wall_s"], results["pool_startup_s"] = run_pool(planned, workers, out)
    results["raw"] = raw
    if "missions" in raw:
        results["missions"] = report.missions(raw["missions"])
    if "laps" in raw:
        shipped = {name: shipped_speed(name) for name in VARIANTS}
        results["laps"] = report.laps(raw["laps"], shipped)
        results["speeds"] = report.speeds(raw["laps"])
    if "lap_ratio" in raw:
        rs = sorted(raw["lap_ratio"], key=lambda r: r["seed"])
        results["lap_ratio"] = {"mission": "missions/lab.yaml", "seeds": [r["seed"] for r in rs],
                                **lap_ratio.summarize(rs)}
    if "faults" in raw:
        results["faults"] = report.faults(raw["faults"])
    results["wall_min"] = (time.monotonic() - t0) / 60.0
    results["estimate_default"] = estimate(results, args, workers)
    for section in raw.values():
        for r in section:
            r.pop("_kind", None)
            r.pop("_method", None)
    out.write_text(json.dumps(results, indent=1, default=str))
    table = report.markdown(results)
    out.with_suffix(".md").write_text(table + "\n")
    print(table)
    print(estimate_text(results["estimate_default"]), file=sys.stderr)
    if args.readme:
        update_readme(table)
    return 0



if __name__ == "__main__":
    sys.exit(main())
