"""Issue 14, "Watch it live": `run-mission MISSION --live [HOST:]PORT` over the Foxglove WebSocket protocol.

A real WebSocket client (the `websockets` package, tests/foxglove_client.py) on loopback only;
every wait is bounded.
"""

from __future__ import annotations

import json
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from logged_runs import ROOT

pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from foxglove_client import FoxgloveClient  # noqa: E402

from missions.telemetry import channels as ch  # noqa: E402
from missions.telemetry.live import listening_line, parse_address  # noqa: E402
from missions.telemetry.reader import read_log  # noqa: E402

RUN = [sys.executable, "-m", "missions.commands.cli", "missions/lab.yaml", "--sim", "--seed", "2", "--json"]


def _start(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, int, str]:
    proc = subprocess.Popen([*RUN, "--log", str(tmp_path / "runs"), *extra], cwd=ROOT, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    assert proc.stderr is not None
    line = proc.stderr.readline()
    match = re.search(r"ws://127\.0\.0\.1:(\d+)", line)
    if match is None:
        proc.kill()
        pytest.fail(f"no listening line: {line!r} {proc.communicate(timeout=30)}")
    return proc, int(match.group(1)), line


def _finish(proc: subprocess.Popen) -> dict:
    out, _ = proc.communicate(timeout=120)
    assert proc.returncode in (0, 1)
    return json.loads(out)


def _same_run(summary: dict) -> dict:
    return {k: summary[k] for k in ("outcome", "reason", "delivered", "deliveries", "readings", "true_offices",
                                    "ticks", "sim_time_s", "offices_to_localize")}


def test_a_client_subscribed_to_the_belief_channel_decodes_the_logged_beliefs(tmp_path: Path) -> None:
    proc, port, line = _start(tmp_path, "--realtime", "--max-time", "6", "--live", "0")
    assert "localhost only" in line
    try:
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", timeout_s=10)
        client.subscribe(ch.BELIEF.topic)
        advertised = client.channels[ch.BELIEF.topic]
        assert advertised["schemaName"] == ch.BELIEF.schema_name and advertised["encoding"] == "json"
        assert json.loads(advertised["schema"]) == ch.BELIEF.schema  # the log's JSON Schema
        received = [(topic, ns, msg) for topic, ns, msg in client.messages(timeout_s=30)]
    finally:
        summary = _finish(proc)
    beliefs = [msg for topic, _, msg in received if topic == ch.BELIEF.topic]
    assert len(beliefs) >= 40  # 20 Hz for most of 6 s
    logged = {m["t"]: m for m in read_log(summary["log"]).messages(ch.BELIEF)}
    for msg in beliefs:
        assert msg == logged[msg["t"]]  # message for message the run log's
    assert [m["t"] for m in beliefs] == sorted(m["t"] for m in beliefs)


def test_clients_that_stall_or_are_killed_mid_run_change_nothing(tmp_path: Path) -> None:
    plain = subprocess.run([*RUN, "--log", str(tmp_path / "plain"), "--max-time", "6"], cwd=ROOT, text=True,
                           capture_output=True, timeout=120)
    assert plain.returncode in (0, 1), plain.stderr
    proc, port, _ = _start(tmp_path, "--realtime", "--max-time", "6", "--live", "0")  # paced: clients join mid-run
    url = f"ws://127.0.0.1:{port}"
    stalled = FoxgloveClient(url)  # subscribes to everything, then never reads (its queue fills: TCP pushes back)
    stalled.subscribe(*[c.topic for c in ch.ALL])
    killed = subprocess.Popen([sys.executable, str(ROOT / "tests" / "foxglove_client.py"), url,
                               *[c.topic for c in ch.ALL]], stdout=subprocess.PIPE, text=True)
    try:
        assert killed.stdout is not None and killed.stdout.readline().strip() == "receiving"
        killed.send_signal(signal.SIGKILL)  # mid-run: the connection drops without a close
        killed.wait(timeout=10)
        summary = _finish(proc)
    finally:
        killed.kill()
        stalled.close()
    assert _same_run(summary) == _same_run(json.loads(plain.stdout))


def test_live_address_localhost_unless_a_host_is_given_and_every_interface_is_said() -> None:
    assert parse_address("8765").host == "127.0.0.1" and parse_address("8765").port == 8765
    assert parse_address("0.0.0.0:9000").every_interface
    assert parse_address("[::1]:9000").host == "::1"
    assert "EVERY network interface" in listening_line(parse_address("0.0.0.0:9000"), 9000)
    assert "localhost only" in listening_line(parse_address("9000"), 9000)
    proc = subprocess.run([*RUN, "--no-log", "--max-time", "1", "--live", "0", "--quiet"], cwd=ROOT,
                          text=True, capture_output=True, timeout=60)
    assert "--live serves the run log" in proc.stderr and proc.returncode == 2
    for bad in ("http", "70000", "host:"):
        proc = subprocess.run([*RUN, "--no-log", "--live", bad], cwd=ROOT, text=True, capture_output=True, timeout=60)
        assert proc.returncode == 2 and "--live" in proc.stderr


def test_the_shipped_foxglove_layout_shows_camera_belief_tree_and_commands() -> None:
    layout = json.loads((ROOT / "docs" / "foxglove" / "mission-runner.json").read_text())
    panels = layout["configById"]

    def leaves(node):
        return [node] if isinstance(node, str) else leaves(node["first"]) + leaves(node["second"])

    assert sorted(leaves(layout["layout"])) == sorted(panels)  # every panel placed, none missing
    schemas = {c.topic: c.schema for c in ch.ALL}
    used = set()
    for config in panels.values():
        paths = [p["value"] for p in config.get("paths", [])] + [config[k] for k in ("topicPath",) if k in config]
        paths += [config["imageMode"]["imageTopic"]] if "imageMode" in config else []
        for path in paths:
            topic, _, field = path.partition(".")
            assert topic in schemas, path
            if field:
                assert field.split("[")[0] in schemas[topic]["properties"], path  # a field the channel has
            used.add(topic)
    assert {ch.CAMERA.topic, ch.BELIEF.topic, ch.SNAPSHOT.topic, ch.CMD.topic} <= used
    assert panels["Plot!belief"]["xAxisVal"] == "index"  # p(office) against the office: a bar-like chart
