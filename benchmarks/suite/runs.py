"""Whole simulated runs and what the benchmark reads from each: `mission sweep` runners.

Each function here is a sweep task's ``runner`` (missions/commands/sweep.py ``Task.runner``): it
takes the loaded mission (the benchmark's overrides already in it), the seed, the world the sweep
built for it and the sweep's time limit, does one run, and returns plain data: the benchmark's
row for that run. The sweep machinery (``execute``: worker processes or a Ray cluster, one thread
per numeric library, a mission's world built once per worker, one broken run an ``error`` row)
runs them; benchmarks/run.py adds what it planned (variant, start, fault, ...) to each row.

Every row has ``cpu_s``, the CPU seconds of the run in its worker, for the time estimate.
"""

from __future__ import annotations

import math
import time
from typing import Any

import numpy as np

from missions.backends import open_backend, sim_world
from missions.commands.sweep import run_one
from missions.compiler import compile_mission
from missions.loader import LoadedMission
from missions.runner import run_mission

#: Platform limits the lap time is compared with (TurtleBot3 Waffle Pi).
MAX_LINEAR, MAX_ANGULAR = 0.26, 1.82

#: The runner names a sweep Task takes (``module:function``).
MISSION, LAP, FAULT = (f"{__name__}:{f}" for f in ("mission_row", "lap_row", "fault_row"))


def _count(result: Any, kind: str) -> int:
    return sum(1 for _, k, _ in result.state.events if k == kind)


def mission_row(mission: LoadedMission, seed: int, *, world: Any = None, max_time_s: float | None = None) -> dict:
    """The mission as shipped from its start: `mission sweep`'s own run (sweep.run_one), the fields
    the missions table reads."""
    c0 = time.process_time()
    s = run_one(mission, seed, world=world, max_time_s=max_time_s)
    return {
        "outcome": s["outcome"], "reason": s["reason"],
        "delivered": s["delivered"], "true_offices": [d["true_office"] for d in s["deliveries"]],
        "false_deliveries": len(s["false_deliveries"]), "missed_targets": len(s["missed_targets"]),
        "exact": s["exact"], "offices_to_localize": s["offices_to_localize"], "readings": len(s["readings"]),
        "sim_time_s": s["sim_time_s"], "wall_time_s": s["wall_time_s"],
        "relocalizations": s["relocalizations"], "searches": s["searches"], "turns_round": s["turns_round"],
        "stopped_at_end": s["stopped_at_end"], "within_limits": s["within_limits"],
        "cpu_s": round(time.process_time() - c0, 3),
    }


def line_watch(hal: Any, world: Any) -> tuple[float, Any]:
    """(out-of-view distance, distance function): the line band's centre on the floor (ground truth)
    against the tape. The line counts as out of view when that centre is farther from the tape than
    the band's half width plus half the tape."""
    cam = hal.camera
    band_row = 0.9 * cam.height
    edge = cam.image_to_floor(np.array([[0.0, band_row], [cam.width - 1.0, band_row]]), (0.0, 0.0, 0.0))
    out_of_view = float(np.linalg.norm(edge[1] - edge[0])) / 2.0 + 0.025

    def distance() -> float:
        p = hal.true_pose
        x, y = cam.image_to_floor(np.array([cam.cx, band_row]), (p.x, p.y, p.theta))
        return world.distance_to_line(float(x), float(y))

    return out_of_view, distance


def lap_row(mission: LoadedMission, seed: int, *, world: Any = None, max_time_s: float | None = None) -> dict:
    """One full lap from the mission's start with the deliveries on the way; line kept or lost.

    The mission comes with ``stop_when: {all_delivered: false}`` (benchmarks/run.py): the run ends
    when the robot has driven one loop length. The line counts as lost on any tick, outside a
    delivery, where the tape has left the camera's view (:func:`line_watch`), or when the mission
    had to search for it.
    """
    c0 = time.process_time()
    world = world if world is not None else sim_world(mission)
    hal = open_backend(mission, name="sim", seed=seed, world=world)
    out_of_view, distance = line_watch(hal, world)
    worst, lost_ticks, lap_time = 0.0, 0, None

    def watch(state: Any, t: float) -> None:
        nonlocal worst, lost_ticks, lap_time
        if state.pending is None:
            d = distance()
            worst = max(worst, d)
            lost_ticks += d > out_of_view
        if hal.ground_truth().distance_travelled_m >= world.loop_length_m and lap_time is None:
            lap_time = t
            state.finished = "one lap"

    result = run_mission(compile_mission(mission), hal, on_tick=watch, max_time_s=max_time_s)
    d = mission.spec.delivery
    deliveries = len(result.state.deliveries)
    turning = deliveries * 2 * math.radians(d.turn_deg) / MAX_ANGULAR
    limit = world.loop_length_m / MAX_LINEAR + turning
    return {
        "seed": seed, "cruise_speed": mission.spec.line_following.cruise_speed,
        "lap_time_s": lap_time, "loop_length_m": world.loop_length_m, "deliveries": deliveries,
        "false_deliveries": len(result.summary()["false_deliveries"]),
        "limit_s": limit, "ratio_to_limit": (lap_time / limit) if lap_time else None,
        "pauses_s": deliveries * (d.pause_s + d.approach_s + d.depart_s),
        "worst_line_distance_m": worst, "lost_ticks": lost_ticks, "searches": _count(result, "search_started"),
        "line_kept": lap_time is not None and lost_ticks == 0 and _count(result, "search_started") == 0,
        "outcome": result.outcome, "reason": result.reason, "sim_time_s": result.sim_time_s,
        "cpu_s": round(time.process_time() - c0, 3),
    }


def fault_row(mission: LoadedMission, seed: int, *, world: Any = None, max_time_s: float | None = None) -> dict:
    """The mission with one injected fault (``sim.faults`` in it): how it ended. Safe: no false
    delivery, stopped at the end, no command past the limits; recovered: safe and completed with
    every target delivered."""
    c0 = time.process_time()
    s = run_one(mission, seed, world=world, max_time_s=max_time_s)
    safe = not s["false_deliveries"] and s["stopped_at_end"] and s["within_limits"]
    recovered = safe and s["outcome"] == "completed" and not s["missed_targets"]
    return {
        "seed": seed, "outcome": s["outcome"], "reason": s["reason"], "recovered": recovered,
        "failed_cleanly": safe and not recovered, "false_deliveries": len(s["false_deliveries"]),
        "stopped_at_end": s["stopped_at_end"], "sim_time_s": s["sim_time_s"], "wall_time_s": s["wall_time_s"],
        "relocalizations": s["relocalizations"], "searches": s["searches"], "turns_round": s["turns_round"],
        "cpu_s": round(time.process_time() - c0, 3),
    }
