"""What a tick costs: perception + behaviour tree, rendering, physics; memory; how it scales.

The tick loop is the runner's (perceive, tick the tree, advance the clock) with a clock around
each part. The frame is rendered before the tree ticks, so "tick" is the product's own work
(perception and the tree) and "render" the simulator's camera. Each measurement runs in a
fresh process, so its peak resident memory is its own.
"""

from __future__ import annotations

import random
import resource
import time
from typing import Any

import numpy as np
import py_trees

from benchmarks.suite.variants import VARIANTS, load, world_for
from hal.sim.backend import SimBackend
from missions.backends import open_backend
from missions.compiler import compile_mission
from missions.loader import LoadedMission

MAP = ["green", "orange", "green", "yellow", "blue", "green", "orange", "yellow", "blue", "blue", "orange", "yellow"]


def timed_loop(mission: LoadedMission, hal: SimBackend, seconds: float) -> dict[str, Any]:
    """Tick ``mission`` on ``hal`` for ``seconds`` of simulated time, timing each part of each tick."""
    compiled = compile_mission(mission)
    state = compiled.new_state()
    root = compiled.root
    period = 1.0 / mission.spec.runner.tick_hz
    render, tick, physics, update_ticks = [], [], [], []
    hal.start()
    for node in root.iterate():
        node.setup(hal=hal, state=state)
    wall0 = time.perf_counter()
    while hal.now() < seconds and state.failure is None and state.finished is None:
        t0 = time.perf_counter()
        hal.latest_frame()
        t1 = time.perf_counter()
        before = len(state.updates)
        root.tick_once()
        t2 = time.perf_counter()
        hal.advance(period)
        t3 = time.perf_counter()
        render.append(t1 - t0)
        tick.append(t2 - t1)
        physics.append(t3 - t2)
        if len(state.updates) != before:
            update_ticks.append(t2 - t1)
    wall = time.perf_counter() - wall0
    root.stop(py_trees.common.Status.INVALID)
    hal.close()
    ms = lambda v, q: round(float(np.percentile(v, q)) * 1000, 4) if v else None  # noqa: E731
    return {
        "sim_s": round(hal.now(), 2), "ticks": len(tick), "wall_s": round(wall, 3),
        "speed_x_realtime": round(hal.now() / wall, 2) if wall else None,
        "tick_ms_median": ms(tick, 50), "tick_ms_p99": ms(tick, 99),
        "render_ms_median": ms(render, 50), "render_ms_p99": ms(render, 99), "physics_ms_median": ms(physics, 50),
        "patch_tick_ms_median": ms(update_ticks, 50), "patch_ticks": len(update_ticks),
        "failure": state.failure,
    }


def _peak_mb() -> float:
    return round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1)  # kB on Linux


def per_tick(variant: str, seconds: float, seed: int = 1) -> dict[str, Any]:
    """The shipped mission at 640x480, from before office 0."""
    baseline = _peak_mb()
    mission = load(VARIANTS[variant], 0)
    out = timed_loop(mission, open_backend(mission, name="sim", seed=seed, world=world_for(mission)), seconds)
    return {"variant": variant, **out, "peak_rss_mb": _peak_mb(), "rss_before_world_mb": baseline}


def offices(n: int, seconds: float, seed: int = 1) -> dict[str, Any]:
    """lab.yaml's tree with an ``n``-office map (colours drawn at random), ticked on the 12-office lab
    world: perception and the tree do the same work per frame, the filter works over ``n`` offices."""
    lab = VARIANTS["lab/generated"]
    world = world_for(load(lab, 0))
    rng = random.Random(n)
    colours = MAP if n == 12 else [rng.choice(MAP) for _ in range(n)]
    mission = load(lab, 0, {"map": {"offices": colours}})
    out = timed_loop(mission, open_backend(mission, name="sim", seed=seed, world=world), seconds)
    return {"offices": n, **out, "peak_rss_mb": _peak_mb()}


def resolution(width: int, seconds: float, seed: int = 1) -> dict[str, Any]:
    """lab.yaml with a ``width`` x 3/4 ``width`` camera (``robot.camera``: the same lens, more or fewer
    pixels; the simulator renders it and perception reads through it). Line following in metres
    (``error: m``) needs no new gains; in pixels, the gains and set-point are scaled with the width.
    The line detector's smoothing is in pixels, so it is scaled either way."""
    base = load(VARIANTS["lab/generated"], 0).spec
    k = width / base.robot.camera.width
    follow = base.line_following
    overrides: dict[str, Any] = {
        "robot": {"camera": {"width": width, "height": width * 3 // 4}},
        "perception": {"line": {"smoothing_px": max(1, round(base.perception.line.smoothing_px * k))}},
    }
    if follow.error == "px":
        overrides["line_following"] = {"setpoint_px": follow.setpoint_px * k,
                                       "controller": {"kp": follow.controller.kp / k, "kd": follow.controller.kd / k}}
    mission = load(VARIANTS["lab/generated"], 0, overrides)
    out = timed_loop(mission, open_backend(mission, name="sim", seed=seed, world=world_for(mission)), seconds)
    return {"width": width, "height": width * 3 // 4, **out, "peak_rss_mb": _peak_mb()}
