"""Run logs: a simulated run leaves an MCAP log that the mcap reader opens, with every
channel; an interrupted or crashed run closes it properly; a SIGKILLed one leaves a log
readable up to shortly before the kill."""

from __future__ import annotations

import base64
import json
import os
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import cv2
import jsonschema
import numpy as np
import pytest
from logged_runs import ROOT, lab_run
from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader, make_reader

from hal.sim.backend import SimBackend
from hal.sim.worlds import build_world
from missions.commands.cli import run_mission_main
from missions.compiler import compile_mission
from missions.loader import load_mission
from missions.runner import run_mission
from missions.telemetry import channels as ch
from missions.telemetry.reader import read_log
from missions.telemetry.world import world_sketch
from missions.telemetry.writer import RunLog


def test_a_simulated_lab_run_leaves_a_log_the_mcap_reader_opens() -> None:
    path, summary = lab_run()
    assert path.parent.is_dir() and path.suffix == ".mcap"
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None  # finished: summary and footer written
        by_topic: dict[str, list[dict]] = {}
        for schema, channel, message in reader.iter_messages():
            assert schema is not None and schema.encoding == "jsonschema" and channel.message_encoding == "json"
            by_topic.setdefault(channel.topic, []).append(json.loads(message.data))
    assert set(by_topic) == {c.topic for c in ch.ALL}
    ticks = summary["ticks"]
    for channel in (ch.CMD, ch.PERCEPTION, ch.BELIEF, ch.POSE):
        assert len(by_topic[channel.topic]) == ticks, channel.topic
    # each channel's messages match the schema it declares (first and last of each)
    for channel in ch.ALL:
        for message in (by_topic[channel.topic][0], by_topic[channel.topic][-1]):
            jsonschema.validate(message, channel.schema)
    end = by_topic["/run/end"][0]
    assert end["outcome"] == "completed" and end["summary"]["delivered"] == [4, 6, 8]
    assert end["summary"]["last_command"] == [0.0, 0.0]
    start = by_topic["/run/start"][0]
    assert start["mission_yaml"] == (ROOT / "missions" / "lab.yaml").read_text()
    assert start["seed"] == 2 and start["simulated"] is True


def test_the_log_holds_what_the_robot_thought() -> None:
    path, summary = lab_run()
    log = read_log(path)
    assert log.complete and not log.cut_off
    kinds = [e["kind"] for e in log.events()]
    for kind in ("patch_detected", "double_check", "bayes_update", "delivery_started", "delivery_finished"):
        assert kind in kinds, kind
    updates = log.events("bayes_update")
    assert [u["data"]["reading"] for u in updates] == summary["readings"]
    for u in updates:  # the belief at each patch is logged with the reading, and sums to one
        assert len(u["data"]["belief"]) == 12 and sum(u["data"]["belief"]) == pytest.approx(1.0, abs=1e-4)
    assert [e["data"]["office"] for e in log.events("delivery_started")] == [4, 6, 8]
    # per tick: commands, line position, colour class, belief, tree status and the true pose
    per = log.messages(ch.PERCEPTION)
    assert {p["colour"] for p in per} >= {"nothing", "blue", "green", "yellow", "orange"}
    assert any(p["line_found"] and p["line_error_px"] is not None for p in per)
    assert max(log.series(ch.CMD, "linear")) == pytest.approx(0.26, abs=1e-3)  # cruise speed
    final_belief = log.messages(ch.BELIEF)[-1]
    assert final_belief["delivered"] == [4, 6, 8] and final_belief["remaining"] == []
    snapshots = log.messages(ch.SNAPSHOT)
    nodes = log.one(ch.TREE)["nodes"]
    assert all(len(s["status"]) == len(nodes) for s in snapshots)
    assert {"Follow line", "Turn to office", "Double-check colour"} <= {s["active"] for s in snapshots}
    truth = [p["true"]["office_under_camera"] for p in log.messages(ch.POSE)]
    assert set(truth) >= {0, 1, 2, 3, 4, 5, 6, 7, 8}
    # camera frames: about one per simulated second by default, 320 px wide JPEGs
    frames = log.messages(ch.CAMERA)
    assert abs(len(frames) - summary["sim_time_s"]) <= 2
    image = cv2.imdecode(np.frombuffer(base64.b64decode(frames[10]["data"]), np.uint8), cv2.IMREAD_COLOR)
    assert image.shape == (240, 320, 3)


def _simulate_with_log(tmp_path: Path, on_tick_extra=None):
    mission = load_mission(ROOT / "missions" / "lab.yaml")
    world = build_world(list(mission.colours), mission.start_before, mission.spec.sim, mission.base_dir)
    hal = SimBackend(world, mission.spec.sim, seed=1)
    compiled = compile_mission(mission)
    with RunLog(tmp_path / "run.mcap", compiled, hal, backend="sim", seed=1, world=world_sketch(world)) as run_log:
        def on_tick(state, t):
            run_log.tick(state, t)
            if on_tick_extra is not None:
                on_tick_extra(state, t)
        result = run_mission(compiled, hal, on_tick=on_tick)
        run_log.close(result.summary())
    return result, hal


def test_ctrl_c_ends_the_log_with_the_interrupted_outcome(tmp_path: Path) -> None:
    def press_ctrl_c(state, t):
        if t >= 5.0:
            raise KeyboardInterrupt

    result, hal = _simulate_with_log(tmp_path, press_ctrl_c)
    assert result.outcome == "interrupted"
    log = read_log(tmp_path / "run.mcap")
    assert log.complete
    assert log.end["outcome"] == "interrupted" and log.end["summary"]["last_command"] == [0.0, 0.0]
    assert log.duration_s == pytest.approx(5.0, abs=0.06)


def test_a_crash_is_logged_as_an_error_and_the_log_is_closed(tmp_path: Path) -> None:
    def crash(state, t):
        if t >= 3.0:
            raise RuntimeError("camera driver exploded")

    with pytest.raises(RuntimeError):
        _simulate_with_log(tmp_path, crash)
    log = read_log(tmp_path / "run.mcap")
    assert log.complete and log.end["outcome"] == "error"
    assert "camera driver exploded" in log.events("error")[0]["data"]["message"]


def test_sigkill_mid_run_leaves_a_log_readable_up_to_shortly_before_the_kill(tmp_path: Path) -> None:
    path = tmp_path / "killed.mcap"
    proc = subprocess.Popen([sys.executable, "-m", "missions.commands.cli", "missions/lab.yaml", "--sim", "--realtime",
                             "--log", str(path)], cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 30
        while not path.exists() and time.monotonic() < deadline:
            time.sleep(0.02)
        assert path.exists(), "run-mission did not create its log"
        opened = time.monotonic()  # the log is created just before the run starts
        time.sleep(2.0)
        alive_for = time.monotonic() - opened
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == -signal.SIGKILL
    # the plain mcap reader reads it linearly up to the cut
    ticks = []
    with open(path, "rb") as f:
        with pytest.raises((McapError, struct.error)):  # no footer: the file ends where the kill cut it
            for _schema, channel, message in NonSeekingReader(f).iter_messages(log_time_order=False):
                if channel.topic == "/cmd":
                    ticks.append(json.loads(message.data)["t"])
    assert ticks, "nothing of the run survived"
    # at wall-clock pace, at most the flush interval (0.5 s) plus start-up is missing
    assert alive_for - 1.2 <= ticks[-1] <= alive_for + 0.1
    assert len(ticks) == round(ticks[-1] * 20) + 1  # every tick up to there, none lost in between
    log = read_log(path)
    assert not log.complete and log.end is None and log.start["mission"] == "Lab mail round"


def test_logs_go_to_a_runs_folder_by_default_and_no_log_writes_none(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    mission = str(ROOT / "missions" / "lab.yaml")
    monkeypatch.chdir(tmp_path)
    monkeypatch.delenv("MISSION_RUNNER_LOG_DIR")  # the test session sets it (tests/conftest.py): the default here
    assert run_mission_main([mission, "--sim", "--max-time", "1"]) == 1  # --max-time ends the run as failed
    logs = list((tmp_path / "runs").glob("*_lab_sim_seed1.mcap"))
    assert len(logs) == 1 and f"run log: runs/{logs[0].name}" in capsys.readouterr().err
    assert read_log(logs[0]).end["outcome"] == "failed"
    other = tmp_path / "elsewhere"
    other.mkdir()
    monkeypatch.chdir(other)
    assert run_mission_main([mission, "--sim", "--max-time", "1", "--no-log"]) == 1
    assert not any(other.iterdir()) and "run log" not in capsys.readouterr().err


def test_a_log_that_cannot_be_written_is_one_clear_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    assert run_mission_main([str(ROOT / "missions" / "lab.yaml"), "--sim", "--log", str(blocker / "runs")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "cannot create the run log" in err and err.startswith("run-mission: error: ")
