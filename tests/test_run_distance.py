"""Issue 13 item 1: the run summary's distance_m (odometry), true_distance_m (the simulator's path
actually driven) and the physical limit they give (physical_limit_s, lap_ratio)."""

from __future__ import annotations

import math

import pytest

from hal.base import Backend
from missions.backends import open_backend
from missions.compiler import compile_mission
from missions.loader import load_mission
from missions.runner import physical_limit_s, run_mission

LAB = "missions/lab.yaml"


class _Real(Backend):
    """The simulator seen as a real robot: no ground truth (and, with ``odometry=False``, no encoders)."""

    def __init__(self, sim: Backend, odometry: bool = True) -> None:
        self.sim, self.has_odometry = sim, odometry
        self.max_linear, self.max_angular = sim.max_linear, sim.max_angular

    def start(self) -> None: self.sim.start()
    def close(self) -> None: self.sim.close()
    def now(self) -> float: return self.sim.now()
    def latest_frame(self): return self.sim.latest_frame()
    def _send(self, linear: float, angular: float) -> None: self.sim.command(linear, angular)
    def advance(self, dt: float) -> None: self.sim.advance(dt)
    def odometry(self): return self.sim.odometry() if self.has_odometry else None


def test_the_simulated_summary_gives_both_distances_and_the_ratio_to_the_physical_limit() -> None:
    mission = load_mission(LAB)
    hal = open_backend(mission, name="sim", seed=1)
    result = run_mission(compile_mission(mission), hal, max_time_s=8.0)
    s = result.summary()
    true = hal.ground_truth().distance_travelled_m
    assert s["true_distance_m"] == pytest.approx(true, abs=1e-3) and true > 0.8
    # odometry: the encoders' path, within the wheels' slip of the truth (never the same number)
    assert s["distance_m"] == pytest.approx(true, rel=0.05) and s["distance_m"] != s["true_distance_m"]
    limit = true / 0.26 + len(result.state.deliveries) * (2 * math.radians(90) / 1.82 + 1.0)
    assert s["physical_limit_s"] == pytest.approx(limit, abs=1e-3)
    assert s["lap_ratio"] == pytest.approx(s["sim_time_s"] / limit, abs=1e-3)
    assert s["line_lost"] == 0


def test_the_limit_counts_two_turns_and_the_pause_per_delivery() -> None:
    assert physical_limit_s(2.6, 0, 90, 1.0, 0.26, 1.82) == pytest.approx(10.0)
    assert physical_limit_s(2.6, 3, 90, 1.0, 0.26, 1.82) == pytest.approx(10.0 + 3 * (math.pi / 1.82 + 1.0))


@pytest.mark.parametrize("odometry", [True, False])
def test_a_real_robot_has_no_true_distance_and_odometry_only_with_encoders(odometry: bool) -> None:
    mission = load_mission(LAB)
    hal = _Real(open_backend(mission, name="sim", seed=2), odometry=odometry)
    s = run_mission(compile_mission(mission), hal, max_time_s=3.0).summary()
    assert "true_distance_m" not in s and "lap_ratio" not in s and "physical_limit_s" not in s
    if odometry:
        assert s["distance_m"] == pytest.approx(hal.sim.ground_truth().distance_travelled_m, rel=0.05)
        assert s["distance_m"] > 0.3
    else:
        assert s["distance_m"] is None
