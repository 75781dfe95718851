"""Whole missions in the simulator, and the run-mission command's contract."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
from pathlib import Path

import pytest

from hal.sim.backend import SimBackend
from hal.sim.worlds import build_world
from missions.compiler import compile_mission
from missions.loader import load_mission
from missions.runner import run_mission

ROOT = Path(__file__).resolve().parents[1]


def simulate(path: str, seed: int, **kwargs):
    mission = load_mission(ROOT / path)
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    hal = SimBackend(world, mission.spec.sim, seed=seed)
    return run_mission(compile_mission(mission), hal, **kwargs), hal


def assert_delivered_exactly_the_targets(result, hal) -> None:
    summary = result.summary()
    assert summary["outcome"] == "completed", summary["reason"]
    assert summary["delivered"] == [4, 6, 8]
    assert [d["true_office"] for d in summary["deliveries"]] == [4, 6, 8]
    assert summary["false_deliveries"] == [] and summary["missed_targets"] == []
    assert hal.command_log[-1][1:] == (0.0, 0.0)


@pytest.mark.parametrize("seed", [1, 2, 3, 4, 5])
def test_lab_mission_delivers_to_4_6_8(seed: int) -> None:
    result, hal = simulate("missions/lab.yaml", seed)
    assert_delivered_exactly_the_targets(result, hal)
    assert result.summary()["offices_to_localize"] <= 4


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_lab_mission_on_a_floor_image_world(seed: int) -> None:
    result, hal = simulate("missions/lab_floor.yaml", seed)
    assert_delivered_exactly_the_targets(result, hal)


def test_seed_mission_reproduces_the_report() -> None:
    """One seed (each run is ~540 simulated seconds); the benchmark runs the report's method over 12 start offices."""
    result, hal = simulate("missions/seed.yaml", 1)
    assert_delivered_exactly_the_targets(result, hal)
    # The report's models localize slowly even with good readings (its section 6.2).
    assert result.summary()["offices_to_localize"] >= 4


def test_max_time_ends_the_run_as_failed_with_the_robot_stopped() -> None:
    result, hal = simulate("missions/lab.yaml", 1, max_time_s=10.0)
    assert result.outcome == "failed" and "--max-time" in result.reason
    assert result.sim_time_s == pytest.approx(10.0, abs=0.1)
    assert hal.command_log[-1][1:] == (0.0, 0.0)


def cli(*args: str, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "missions.commands.cli", *args], capture_output=True, text=True, cwd=ROOT,
                          timeout=120, **kwargs)


def test_run_mission_json_summary() -> None:
    proc = cli("missions/lab.yaml", "--sim", "--seed", "2", "--json")
    assert proc.returncode == 0, proc.stderr
    summary = json.loads(proc.stdout)
    for key in ("outcome", "reason", "targets", "delivered", "deliveries", "false_deliveries", "missed_targets",
                "offices_visited", "offices_to_localize", "sim_time_s", "wall_time_s", "ticks"):
        assert key in summary
    assert summary["outcome"] == "completed" and summary["delivered"] == [4, 6, 8]
    assert all({"office", "confidence", "time_s", "true_office"} <= set(d) for d in summary["deliveries"])
    assert "delivering to office 4" in proc.stderr  # human progress goes to stderr


def test_run_mission_max_time_exits_1() -> None:
    proc = cli("missions/lab.yaml", "--sim", "--max-time", "3", "--json")
    assert proc.returncode == 1
    assert json.loads(proc.stdout)["outcome"] == "failed"


def test_bad_arguments_exit_2() -> None:
    assert cli("missions/lab.yaml", "--sim", "--max-time", "-4").returncode == 2
    assert cli("missions/lab.yaml", "--sim", "--seed", "x").returncode == 2


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_interrupts_the_run_with_130(sig: int) -> None:
    proc = subprocess.Popen([sys.executable, "-m", "missions.commands.cli", "missions/lab.yaml", "--sim", "--realtime", "--json"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    # Wait for the first event line (a patch read, 1.2 s into the run in real time), not a fixed time:
    # on a loaded machine the start-up alone can take seconds, and a signal then is a start-up signal
    # (tests/test_startup_signals.py), which ends with 130 before any JSON.
    watchdog = threading.Timer(120.0, proc.kill)
    watchdog.start()
    try:
        first = proc.stderr.readline()
    finally:
        watchdog.cancel()
    assert "read" in first, first
    os.kill(proc.pid, sig)
    out, err = proc.communicate(timeout=30)
    err = first + err
    assert proc.returncode == 130, err
    summary = json.loads(out)
    assert summary["outcome"] == "interrupted"
    assert summary["last_command"] == [0.0, 0.0]
    assert "Traceback" not in err
