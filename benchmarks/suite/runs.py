"""Whole simulated runs and what the benchmark reads from each (one run per call, any process).

Every function takes plain arguments and returns plain data, so a process pool can run it.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from benchmarks.suite.variants import VARIANTS, load, world_for
from missions.backends import open_backend
from missions.commands.sweep import run_one
from missions.compiler import compile_mission
from missions.runner import run_mission

#: Platform limits the lap time is compared with (TurtleBot3 Waffle Pi).
MAX_LINEAR, MAX_ANGULAR = 0.26, 1.82


def _count(result: Any, kind: str) -> int:
    return sum(1 for _, k, _ in result.state.events if k == kind)


def mission_runs(variant: str, start: int, seeds: list[int], overrides: dict[str, Any] | None = None) -> list[dict]:
    """The mission as shipped, from ``start``, once per seed (one world build for all of them).

    Each run is `mission sweep`'s (missions/commands/sweep.py run_one): the same run, the same summary.
    """
    v = VARIANTS[variant]
    mission = load(v, start, overrides)
    world = world_for(mission)
    out = []
    for seed in seeds:
        s = run_one(mission, seed, world=world)
        out.append({
            "variant": variant, "start": start, "seed": seed, "outcome": s["outcome"], "reason": s["reason"],
            "delivered": s["delivered"], "true_offices": [d["true_office"] for d in s["deliveries"]],
            "false_deliveries": len(s["false_deliveries"]), "missed_targets": len(s["missed_targets"]),
            "exact": s["exact"], "offices_to_localize": s["offices_to_localize"], "readings": len(s["readings"]),
            "sim_time_s": s["sim_time_s"], "wall_time_s": s["wall_time_s"],
            "relocalizations": s["relocalizations"], "searches": s["searches"],
            "stopped_at_end": s["stopped_at_end"], "within_limits": s["within_limits"],
        })
    return out


def lap(variant: str, seed: int, cruise_speed: float | None = None) -> dict:
    """One full lap from before office 0 with the deliveries on the way; line kept or lost.

    The line counts as lost on any tick, outside a delivery, where the tape has left the camera's
    view (ground truth: the line band's centre farther from the tape than the band's half width
    plus half the tape), or when the mission had to search for it.
    """
    v = VARIANTS[variant]
    overrides: dict[str, Any] = {"stop_when": {"all_delivered": False, "time_s": 5000}}
    if cruise_speed is not None:
        overrides["line_following"] = {"cruise_speed": cruise_speed}
    mission = load(v, 0, overrides)
    world = world_for(mission)
    hal = open_backend(mission, name="sim", seed=seed, world=world)
    cam = hal.camera
    band_row = 0.9 * cam.height
    edge = cam.image_to_floor(np.array([[0.0, band_row], [cam.width - 1.0, band_row]]), (0.0, 0.0, 0.0))
    out_of_view = float(np.linalg.norm(edge[1] - edge[0])) / 2.0 + 0.025
    worst, lost_ticks, lap_time = 0.0, 0, None

    def watch(state: Any, t: float) -> None:
        nonlocal worst, lost_ticks, lap_time
        pose = hal.true_pose
        if state.pending is None:
            x, y = cam.image_to_floor(np.array([cam.cx, band_row]), (pose.x, pose.y, pose.theta))
            d = world.distance_to_line(float(x), float(y))
            worst = max(worst, d)
            lost_ticks += d > out_of_view
        if hal.ground_truth().distance_travelled_m >= world.loop_length_m and lap_time is None:
            lap_time = t
            state.finished = "one lap"

    result = run_mission(compile_mission(mission), hal, on_tick=watch)
    d = mission.spec.delivery
    deliveries = len(result.state.deliveries)
    turning = deliveries * 2 * math.radians(d.turn_deg) / MAX_ANGULAR
    limit = world.loop_length_m / MAX_LINEAR + turning
    return {
        "variant": variant, "seed": seed, "cruise_speed": mission.spec.line_following.cruise_speed,
        "lap_time_s": lap_time, "loop_length_m": world.loop_length_m, "deliveries": deliveries,
        "false_deliveries": len(result.summary()["false_deliveries"]),
        "limit_s": limit, "ratio_to_limit": (lap_time / limit) if lap_time else None,
        "pauses_s": deliveries * (d.pause_s + d.approach_s + d.depart_s),
        "worst_line_distance_m": worst, "lost_ticks": lost_ticks, "searches": _count(result, "search_started"),
        "line_kept": lap_time is not None and lost_ticks == 0 and _count(result, "search_started") == 0,
        "outcome": result.outcome, "reason": result.reason,
    }


def fault_run(variant: str, fault: str, seed: int, spec: dict[str, Any], overrides: dict[str, Any] | None = None,
              label: str = "") -> dict:
    """The mission from before office 0 with one injected fault; how it ended."""
    v = VARIANTS[variant]
    mission = load(v, 0, {**(overrides or {}), "sim": {"faults": {fault: [spec]}}})
    hal = open_backend(mission, name="sim", seed=seed, world=world_for(mission))
    t0 = time.monotonic()
    result = run_mission(compile_mission(mission), hal)
    s = result.summary()
    safe = (not s["false_deliveries"] and hal.command_log[-1][1:] == (0.0, 0.0)
            and all(abs(a) <= hal.max_linear and abs(b) <= hal.max_angular for _, a, b in hal.command_log))
    recovered = safe and s["outcome"] == "completed" and not s["missed_targets"]
    return {
        "variant": variant, "label": label or variant, "fault": fault, "seed": seed, "spec": spec,
        "outcome": s["outcome"], "reason": s["reason"], "recovered": recovered, "failed_cleanly": safe and not recovered,
        "false_deliveries": len(s["false_deliveries"]), "stopped_at_end": hal.command_log[-1][1:] == (0.0, 0.0),
        "sim_time_s": result.sim_time_s, "wall_time_s": time.monotonic() - t0,
        "relocalizations": _count(result, "relocalize"), "searches": _count(result, "search_started"),
    }
