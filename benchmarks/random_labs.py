"""Random labs: one calibration lap each, then a run; the report's method side by side.

    python benchmarks/random_labs.py                       # labs 1-100 and the 20 held-out labs, 2 workers
    python benchmarks/random_labs.py --labs 1-10 --held-out 0 --workers 2
    python benchmarks/random_labs.py --labs 1-80 --held-out 20 --report-every 10   # the report's method on 10 labs

Each lab is ``sim.randomize: {seed: LAB}`` (hal/sim/randomize.py: floor grey to beige, tape
15-50 mm, pale patches brighter or darker than the floor with shifted hues, patch sizes, either
lens preset at 60-90 degrees within mount tolerances, exposure drift, floor texture) over
missions/lab_calibrated.yaml. For each lab: a simulated calibration lap (``mission calibrate``'s
drive_lap, fit and save, into a temporary folder), then one run of the calibrated mission, and one
run of the same mission with the report's Table 1 thresholds and Table 4 model
(missions/seed.yaml) on the same lab. A lab whose lap fails counts as a failed run.

Two sets of labs: the tuning labs (``--labs``, default 1-100) and the held-out labs
(``--held-out`` of them, seeds from HELD_OUT_FIRST), never looked at while tuning perception;
they are reported apart. Results go to benchmarks/results/random_labs.json; the markdown table
printed at the end is the one in README.md.

``--facing against`` puts the robot down the wrong way round for the runs (``sim.start_facing``;
the calibration lap still drives along the map, as a user's would): the direction test
(``localization.direction``) must notice and turn round on labs it was never tuned on.

``--drawings`` also draws the lab itself from the seed (:func:`drawing`): the loop's size and corner
radius, how many offices and their colours, the targets and where the robot is put down. Every
other figure keeps lab.yaml's 5 x 3 m loop, its 12 offices and its start.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import platform
import statistics
import sys
import tempfile
import time
from itertools import zip_longest
from pathlib import Path
from typing import Any

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

MISSION = "missions/lab_calibrated.yaml"
#: Held-out lab seeds start here (never used while tuning).
HELD_OUT_FIRST = 900001
#: Runs that do not finish end here (simulated seconds): the lab round takes about 75 s.
MAX_TIME_S = 200.0
#: Put down against the map, a run first drives most of a lap the wrong way (the direction test's window).
AGAINST_MAX_TIME_S = 300.0
#: The calibration lap's backend seed is the lab's plus this (the run's is the lab's).
LAP_SEED_OFFSET = 5000
#: ``--drawings``: the random stream of a lab's drawing (hal/sim/randomize.py uses streams 0-3).
DRAWING_STREAM = 7
#: ``--drawings``: the loop's width and height (m), the least corner radius, how many offices, the least
#: straight tape per office (m: a patch of at most 0.5 m and the floor between), the targets.
LOOP_WIDTH_M, LOOP_HEIGHT_M, MIN_RADIUS_M = (3.5, 7.0), (2.0, 4.0), 0.3
OFFICES, MIN_TAPE_PER_OFFICE_M, TARGETS = (8, 16), 0.8, 3
COLOURS = ["blue", "green", "yellow", "orange"]
#: ``--drawings``: a run ends after this many laps of its loop at this mean speed (m/s), or MAX_TIME_S.
LAPS_ALLOWED, LAP_SPEED = 3.5, 0.2


def labs_from(text: str) -> list[int]:
    out: list[int] = []
    for part in text.split(","):
        if "-" in part:
            a, b = part.split("-")
            out.extend(range(int(a), int(b) + 1))
        elif part:
            out.append(int(part))
    return out


def drawing(lab: int) -> dict[str, Any]:
    """A random lab's loop, map, targets and start, from the lab's seed.

    Any 4-colour map of 8-16 offices with every colour on it, on a rounded rectangle of 3.5-7 x
    2-4 m with corners of 0.3 m up to 1 m (never past 40% of the shorter side), leaving at least
    0.8 m of straight tape per office; 3 targets and the start office uniformly.
    """
    rng = np.random.default_rng([lab, DRAWING_STREAM])
    while True:
        w, h = float(rng.uniform(*LOOP_WIDTH_M)), float(rng.uniform(*LOOP_HEIGHT_M))
        r = float(rng.uniform(MIN_RADIUS_M, max(MIN_RADIUS_M, min(1.0, 0.4 * min(w, h)))))
        straights = 2.0 * (w - 2.0 * r) + 2.0 * (h - 2.0 * r)
        most = min(OFFICES[1], int(straights // MIN_TAPE_PER_OFFICE_M))
        if most >= OFFICES[0]:
            break
    n = int(rng.integers(OFFICES[0], most + 1))
    offices = [str(c) for c in rng.choice(COLOURS, n)]
    while missing := [c for c in COLOURS if c not in offices]:  # the mission's colours: every one on the map
        offices[int(rng.integers(n))] = missing[0]
    targets = sorted(int(t) for t in rng.choice(n, TARGETS, replace=False))
    loop_m = straights + 2.0 * np.pi * r
    return {"width_m": round(w, 3), "height_m": round(h, 3), "corner_radius_m": round(r, 3), "offices": offices,
            "targets": targets, "start_before": int(rng.integers(n)), "loop_m": round(float(loop_m), 3),
            "max_time_s": max(MAX_TIME_S, round(LAPS_ALLOWED * float(loop_m) / LAP_SPEED))}


def mission_text(lab: int, colours: str, calibration: Path | None, facing: str = "along",
                 drawn: dict[str, Any] | None = None) -> str:
    data = yaml.safe_load((ROOT / MISSION).read_text())
    data["sim"]["randomize"] = {"seed": lab}
    data["sim"]["start_facing"] = facing
    if drawn is not None:
        data["sim"]["world"].update({k: drawn[k] for k in ("width_m", "height_m", "corner_radius_m")})
        data["map"] = {**data["map"], "offices": drawn["offices"], "start_before": drawn["start_before"]}
        data["targets"] = drawn["targets"]
    if colours == "calibrated":
        data["colours"] = {**data["colours"], "file": str(calibration)}
    else:  # the report's Table 1 thresholds and Table 4 model
        seed = yaml.safe_load((ROOT / "missions/seed.yaml").read_text())
        data["colours"] = seed["colours"]
        data["localization"]["measurement_model"] = seed["localization"]["measurement_model"]
        data["localization"].pop("odometry", None)  # the report's filter had colours alone (and no lap to measure)
    return yaml.safe_dump(data, sort_keys=False)


def run_summary(result: Any) -> dict[str, Any]:
    s = result.summary()
    keep = ["outcome", "reason", "delivered", "false_deliveries", "missed_targets", "offices_to_localize",
            "readings", "true_offices", "sim_time_s", "wall_time_s"]
    turns = sum(kind == "turned_round" for _, kind, _ in result.state.events)  # localization.direction
    return {**{k: s.get(k) for k in keep}, "turns_round": turns}


def one_lab(job: tuple[int, bool, str, bool]) -> dict[str, Any]:
    """Calibration lap, calibrated run and (if asked) the report's method on a lab (an error is a failed lab).
    ``job``: the lab, whether to run the report's method, how the runs face, and whether to draw the lab."""
    lab, with_report, facing, drawings = job
    try:
        return _one_lab(lab, with_report, facing, drawings)
    except Exception as e:  # noqa: BLE001 - reported per lab, the other labs go on
        failed = {"outcome": "error", "reason": f"{type(e).__name__}: {e}", "delivered": [], "false_deliveries": [],
                  "missed_targets": [], "offices_to_localize": None}
        return {"lab": lab, "drawn": {}, "lap": {"ok": False, "reason": failed["reason"]},
                **({"report": failed} if with_report else {})}


def _one_lab(lab: int, with_report: bool = True, facing: str = "along", drawings: bool = False) -> dict[str, Any]:
    from hal.sim.randomize import describe
    from missions.backends import open_backend
    from missions.commands import calibrate as cal
    from missions.compiler import compile_mission
    from missions.errors import CalibrationError
    from missions.loader import load_mission_text
    from missions.runner import run_mission

    started = time.monotonic()
    drawn = drawing(lab) if drawings else None
    max_time_s = AGAINST_MAX_TIME_S if facing == "against" else MAX_TIME_S
    if drawn is not None:
        max_time_s = max(max_time_s, drawn["max_time_s"])
    out: dict[str, Any] = {"lab": lab}
    with tempfile.TemporaryDirectory(prefix=f"random_lab_{lab}_") as tmp:
        cal_file = Path(tmp) / "calibration.yaml"
        text = mission_text(lab, "calibrated", cal_file, drawn=drawn)
        mission = load_mission_text(text, f"random lab {lab}", base_path=ROOT / MISSION, calibration_required=False)
        out["drawn"] = {**describe(mission.spec.sim, mission.spec.robot.camera), **({"drawing": drawn} if drawn else {})}
        try:
            frames, lap = cal.drive_lap(mission, open_backend(mission, name="sim", seed=lab + LAP_SEED_OFFSET))
            result = cal.save(mission, cal.fit(mission, frames), {"kind": "sim", "mission": f"random lab {lab}",
                                                                 "seed": lab + LAP_SEED_OFFSET, "lighting": "random"},
                              cal_file, lap=lap)
            out["lap"] = {"ok": True, "lap_s": round(lap.sim_time_s, 1),
                          "labels_match_truth": result.calibration.accuracy.get("labels_match_truth")}
        except CalibrationError as e:
            out["lap"] = {"ok": False, "reason": str(e)}
        if out["lap"]["ok"]:
            text = mission_text(lab, "calibrated", cal_file, facing, drawn)
            mission = load_mission_text(text, f"random lab {lab}", base_path=ROOT / MISSION)
            out["calibrated"] = run_summary(run_mission(compile_mission(mission), open_backend(mission, name="sim", seed=lab),
                                                        max_time_s=max_time_s))
    if with_report:
        report = load_mission_text(mission_text(lab, "thresholds", None, facing, drawn), f"random lab {lab} (report)",
                                   base_path=ROOT / MISSION)
        out["report"] = run_summary(run_mission(compile_mission(report), open_backend(report, name="sim", seed=lab),
                                                max_time_s=max_time_s))
    out["wall_s"] = round(time.monotonic() - started, 1)
    return out


def exact(run: dict[str, Any] | None) -> bool:
    return bool(run) and run["outcome"] == "completed" and not run["false_deliveries"] and not run["missed_targets"]


def summarise(labs: list[dict[str, Any]], method: str) -> dict[str, Any]:
    if method == "report":  # run on every --report-every'th lab only
        labs = [lab for lab in labs if "report" in lab]
    runs = [lab.get(method) for lab in labs]
    loc = [r["offices_to_localize"] for r in runs if r and r["offices_to_localize"] is not None]
    out = {
        "labs": len(labs),
        "exact": sum(exact(r) for r in runs),
        "false_deliveries": sum(len(r["false_deliveries"]) for r in runs if r),
        "runs_with_false": sum(bool(r and r["false_deliveries"]) for r in runs),
        "localized_runs": len(loc),
        "median_offices_to_localize": statistics.median(loc) if loc else None,
    }
    if method == "calibrated":
        out["laps_failed"] = sum(not lab["lap"]["ok"] for lab in labs)
    return out


def failures(labs: list[dict[str, Any]]) -> list[str]:
    lines = []
    for lab in labs:
        if not lab["lap"]["ok"]:
            lines.append(f"lab {lab['lab']}: lap: {lab['lap']['reason']}  {lab['drawn']}")
        elif not exact(lab["calibrated"]):
            r = lab["calibrated"]
            lines.append(f"lab {lab['lab']}: run {r['outcome']} ({r['reason']}), delivered {r['delivered']}, "
                         f"false {r['false_deliveries']}  {lab['drawn']}")
    return lines


def table(results: dict[str, Any]) -> str:
    lines = ["| labs | calibration laps that failed | calibrated: exactly the targets | false deliveries (runs) "
             "| median offices to localize | report's method: exactly the targets | false deliveries (runs) "
             "| median offices to localize |",
             "|---|---|---|---|---|---|---|---|"]
    for name, entry in results["sets"].items():
        c, t = entry["calibrated"], entry["report"]
        n = c["labs"]
        lines.append(f"| {name} ({n}) | {c['laps_failed']} | {c['exact']}/{n} ({100 * c['exact'] / max(n, 1):.0f}%) "
                     f"| {c['false_deliveries']} ({c['runs_with_false']}) | {c['median_offices_to_localize']} "
                     f"| {t['exact']}/{t['labs']} | {t['false_deliveries']} ({t['runs_with_false']}) "
                     f"| {t['median_offices_to_localize']} |")
    return "\n".join(lines)


def collect(args: Any, sets: dict[str, list[int]], done: dict[int, dict[str, Any]], started: float, *,
            finished: bool) -> dict[str, Any]:
    results: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d"),
        "machine": f"{platform.machine()} {platform.processor() or ''}, {multiprocessing.cpu_count()} cores".strip(),
        "python": platform.python_version(), "mission": MISSION, "facing": args.facing, "drawings": args.drawings,
        "max_time_s": AGAINST_MAX_TIME_S if args.facing == "against" else MAX_TIME_S,
        "command": "python benchmarks/random_labs.py " + " ".join(sys.argv[1:]), "finished": finished, "sets": {},
    }
    for name, labs in sets.items():
        entries = [done[lab] for lab in labs if lab in done]
        if entries:
            results["sets"][name] = {"seeds": [labs[0], labs[-1]], "calibrated": summarise(entries, "calibrated"),
                                     "report": summarise(entries, "report"), "failures": failures(entries),
                                     "labs": entries}
    results["wall_s"] = round(time.monotonic() - started, 1)
    return results


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--labs", default="1-100", help="tuning lab seeds, e.g. 1-100 or 3,7,9")
    p.add_argument("--held-out", type=int, default=20, help=f"how many held-out labs (seeds {HELD_OUT_FIRST}...)")
    p.add_argument("--held-out-first", type=int, default=HELD_OUT_FIRST,
                   help="the first held-out seed: a fresh set once the earlier one has been looked at")
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--report-every", type=int, default=1,
                   help="run the report's method on every N-th lab of each set only (it takes as long as the rest)")
    p.add_argument("--facing", choices=["along", "against"], default="along",
                   help="how the runs are put down on the loop (sim.start_facing; the calibration lap drives along)")
    p.add_argument("--drawings", action="store_true",
                   help="draw each lab's loop, map, targets and start from its seed too (else lab.yaml's)")
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "random_labs.json"))
    args = p.parse_args()
    first = args.held_out_first
    sets = {"tuning": labs_from(args.labs), "held out": list(range(first, first + args.held_out))}
    sets = {k: v for k, v in sets.items() if v}
    started = time.monotonic()
    done: dict[int, dict[str, Any]] = {}
    # held-out labs interleaved with the tuning ones, so a run cut short still reports on both
    every = [lab for pair in zip_longest(*sets.values()) for lab in pair if lab is not None]
    with_report = {lab for labs in sets.values() for k, lab in enumerate(labs) if k % max(1, args.report_every) == 0}
    jobs = [(lab, lab in with_report, args.facing, args.drawings) for lab in every]
    results: dict[str, Any] = {}
    with multiprocessing.get_context("spawn").Pool(max(1, args.workers)) as pool:
        for k, lab in enumerate(pool.imap_unordered(one_lab, jobs), 1):
            done[lab["lab"]] = lab
            c = lab.get("calibrated")
            verdict = (f"lap failed ({lab['lap']['reason']})" if not lab["lap"]["ok"] else "exact" if exact(c)
                       else f"run delivered {c['delivered']}, false {c['false_deliveries']} ({c['reason']})")
            print(f"[{k}/{len(every)} {time.monotonic() - started:.0f} s] lab {lab['lab']}: {verdict}; "
                  f"report {'-' if 'report' not in lab else 'exact' if exact(lab['report']) else lab['report']['delivered']}",
                  file=sys.stderr)
            results = collect(args, sets, done, started, finished=k == len(every))
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            Path(args.out).write_text(json.dumps(results, indent=1))  # after every lab: a cut-short run still counts
    for name, entry in results["sets"].items():
        for line in entry["failures"]:
            print(f"{name}: {line}", file=sys.stderr)
    print(table(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
