"""Calibrate once under one light, then run under every other light: the issue-4 done-when matrix.

    python benchmarks/calibration.py                       # both worlds, 20 seeds, all lights
    python benchmarks/calibration.py --seeds 1-3 --worlds generated

The mission is missions/lab_calibrated.yaml (the lab round with calibrated colours and a
camera with realistic optics), on two worlds: its generated loop, and the floor image of
missions/lab_floor.yaml. For each world a simulated calibration lap runs under
``--calibrate-under`` (default fluorescent, a typical lab); then the mission runs with that
calibration (calibrated classifier, learned measurement model) under every other lighting
preset and under drift (ramps and exposure steps through several presets during the run),
and the same mission with the report's Table 1 thresholds and Table 4 model
(missions/seed.yaml) side by side. Results go to benchmarks/results/calibration.json; the
markdown table printed at the end is the one in README.md.
"""

from __future__ import annotations

import argparse
import copy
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

from hal.sim.backend import SimBackend  # noqa: E402
from missions.backends import open_backend  # noqa: E402
from missions.commands import calibrate as cal  # noqa: E402
from missions.compiler import compile_mission  # noqa: E402
from missions.loader import LoadedMission, load_mission_text  # noqa: E402
from missions.runner import run_mission  # noqa: E402

MISSION = "missions/lab_calibrated.yaml"
#: World name -> the mission whose sim.world is used (None: the mission's own generated loop).
WORLDS: dict[str, str | None] = {"generated": None, "floor image": "missions/lab_floor.yaml"}
PRESETS = ["neutral", "sunny", "cloudy", "night", "fluorescent"]
#: Light that changes during the run: slow ramps between presets and sudden exposure steps.
DRIFT: dict[str, Any] = {"preset": "cloudy", "changes": [
    {"at_s": 10, "preset": "sunny", "ramp_s": 30},       # clouds clear over half a minute
    {"at_s": 45, "preset": "night", "ramp_s": 0},        # a step: blinds down, lamps on
    {"at_s": 60, "preset": "fluorescent", "ramp_s": 20},  # the tubes warm up
    {"at_s": 95, "gain": 0.8, "ramp_s": 0},               # an exposure step
    {"at_s": 110, "preset": "sunny", "ramp_s": 40},
]}
#: Runs that do not finish end here (simulated seconds): the lab round takes about 75 s.
MAX_TIME_S = 200.0


def seeds_from(text: str) -> list[int]:
    if "-" in text:
        a, b = text.split("-")
        return list(range(int(a), int(b) + 1))
    return [int(s) for s in text.split(",")]


def lighting_for(condition: str) -> dict[str, Any]:
    return copy.deepcopy(DRIFT) if condition == "drift" else {"preset": condition}


def variant(world: str, lighting: dict[str, Any], colours: str, calibration: Path | None = None, *,
            required: bool = True) -> LoadedMission:
    """The mission on ``world`` under ``lighting``, with calibrated colours or the report's thresholds."""
    path = ROOT / MISSION
    data = yaml.safe_load(path.read_text())
    source = WORLDS[world]
    if source is not None:  # same folder, so relative image paths still hold
        data["sim"]["world"] = yaml.safe_load((ROOT / source).read_text())["sim"]["world"]
    data["sim"]["lighting"] = lighting
    if colours == "calibrated":
        assert calibration is not None
        data["colours"] = {"method": "calibrated", "file": str(calibration)}
        data["localization"]["measurement_model"] = "calibration"
    elif colours == "references":
        pass  # the mission's own hand-measured reference colours (colours.method: nearest)
    elif colours == "thresholds":
        seed = yaml.safe_load((ROOT / "missions/seed.yaml").read_text())
        data["colours"] = seed["colours"]
        data["localization"]["measurement_model"] = seed["localization"]["measurement_model"]
    text = yaml.safe_dump(data, sort_keys=False)
    return load_mission_text(text, f"{world} ({colours}, {lighting.get('preset')})", base_path=path,
                             calibration_required=required)


def backend(mission: LoadedMission, seed: int) -> SimBackend:
    return open_backend(mission, name="sim", seed=seed)


def calibrate(world: str, preset: str, seed: int, out: Path) -> dict[str, Any]:
    """One simulated calibration lap under ``preset``; writes ``out`` and returns its summary."""
    mission = variant(world, {"preset": preset}, "calibrated", out, required=False)
    frames, lap = cal.drive_lap(mission, backend(mission, seed))
    result = cal.save(mission, cal.fit(mission, frames),
                      {"kind": "sim", "mission": world, "seed": seed, "lighting": preset}, out, lap=lap)
    return {"file": str(out.relative_to(ROOT)), "lap_s": round(lap.sim_time_s, 1), "seed": seed,
            "patches": len(result.calibration.episodes), "accuracy": result.calibration.accuracy,
            "measurement_model": result.calibration.measurement}


def run_one(mission: LoadedMission, seed: int) -> dict[str, Any]:
    result = run_mission(compile_mission(mission), backend(mission, seed), max_time_s=MAX_TIME_S)
    s = result.summary()
    keep = ["outcome", "reason", "delivered", "false_deliveries", "missed_targets", "offices_to_localize",
            "readings", "true_offices", "sim_time_s", "wall_time_s"]
    out = {k: s.get(k) for k in keep}
    out["seed"] = seed
    fit = s.get("calibration_fit")
    if fit is not None:
        out["calibration_fit"] = {k: fit[k] for k in ("fits", "first_unfit_s", "read_share", "floor_change")}
    return out


def summarise(runs: list[dict[str, Any]]) -> dict[str, Any]:
    ok = [r for r in runs if r["outcome"] == "completed" and not r["false_deliveries"] and not r["missed_targets"]]
    loc = [r["offices_to_localize"] for r in runs if r["offices_to_localize"] is not None]
    fits = [r["calibration_fit"]["fits"] for r in runs if "calibration_fit" in r]
    return {
        "runs": len(runs),
        "all_targets_no_false": len(ok),
        "false_deliveries": sum(len(r["false_deliveries"]) for r in runs),
        "missed_targets": sum(len(r["missed_targets"]) for r in runs),
        "localized_runs": len(loc),
        "median_offices_to_localize": statistics.median(loc) if loc else None,
        "fits_calibration": sum(fits) if fits else None,
    }


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--worlds", nargs="*", default=list(WORLDS), choices=list(WORLDS))
    p.add_argument("--seeds", default="1-20")
    p.add_argument("--calibrate-under", default="fluorescent", choices=PRESETS)
    p.add_argument("--calibration-seed", type=int, default=101, help="seed of the calibration lap (not a run seed)")
    p.add_argument("--methods", nargs="*", default=["calibrated", "thresholds"])
    p.add_argument("--out", default=str(ROOT / "benchmarks" / "results" / "calibration.json"))
    args = p.parse_args()
    seeds = seeds_from(args.seeds)
    conditions = [c for c in PRESETS if c != args.calibrate_under] + ["drift"]
    results: dict[str, Any] = {
        "date": time.strftime("%Y-%m-%d"), "machine": f"{platform.machine()} {platform.processor() or ''}".strip(),
        "python": platform.python_version(), "mission": MISSION, "seeds": [seeds[0], seeds[-1]],
        "calibrated_under": args.calibrate_under,
        "drift": DRIFT, "max_time_s": MAX_TIME_S, "worlds": {},
    }
    started = time.monotonic()
    for world in args.worlds:
        stem = world.replace(" ", "_")
        cal_file = ROOT / "benchmarks" / "results" / f"calibration_{stem}_{args.calibrate_under}.yaml"
        entry: dict[str, Any] = {"calibration": calibrate(world, args.calibrate_under, args.calibration_seed, cal_file),
                                 "conditions": {}}
        print(f"{world}: calibrated under {args.calibrate_under}: {entry['calibration']['accuracy']['frames_right']}",
              file=sys.stderr)
        for condition in conditions:
            entry["conditions"][condition] = {}
            for method in args.methods:
                mission = variant(world, lighting_for(condition), method, cal_file)
                runs = [run_one(mission, seed) for seed in seeds]
                entry["conditions"][condition][method] = {"summary": summarise(runs), "runs": runs}
                elapsed = time.monotonic() - started
                print(f"  {condition:12} {method:10} {json.dumps(summarise(runs))}  [{elapsed:.0f} s]",
                      file=sys.stderr)
        results["worlds"][world] = entry
    results["offices_to_localize"] = {
        world: {method: _median([r["offices_to_localize"] for c in entry["conditions"].values()
                                 for r in c.get(method, {}).get("runs", [])]) for method in args.methods}
        for world, entry in results["worlds"].items()}
    results["wall_s"] = round(time.monotonic() - started, 1)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(results, indent=1))
    print(table(results))
    return 0


def _median(values: list[int | None]) -> dict[str, Any]:
    """Median over the runs that localized, and how many did (runs that never do have no count)."""
    done = [v for v in values if v is not None]
    return {"median": statistics.median(done) if done else None, "localized": len(done), "runs": len(values)}


def table(results: dict[str, Any]) -> str:
    """The README table: runs with every target delivered and no false delivery, per light."""
    n = results["seeds"][1] - results["seeds"][0] + 1
    lines = [f"| world | light during the run | calibrated: all targets, no false delivery (of {n}) | false deliveries "
             f"| median offices to localize | report's thresholds: all targets, no false (of {n}) | false deliveries |",
             "|---|---|---|---|---|---|---|"]
    for world, entry in results["worlds"].items():
        for condition, methods in entry["conditions"].items():
            c = methods.get("calibrated", {}).get("summary", {})
            t = methods.get("thresholds", {}).get("summary", {})
            lines.append(f"| {world} | {condition} | {c.get('all_targets_no_false', '-')} "
                         f"| {c.get('false_deliveries', '-')} | {c.get('median_offices_to_localize', '-')} "
                         f"| {t.get('all_targets_no_false', '-')} | {t.get('false_deliveries', '-')} |")
    return "\n".join(lines)


if __name__ == "__main__":
    sys.exit(main())
