"""What `run-mission --live` costs the control loop (a benchmark, not a test).

Runs missions/lab.yaml in the simulator three times, same seed: with the run log only, with
the log and a live server no one watches, and with a Foxglove client (another process, on
loopback) subscribed to every channel, camera included. For each it times the control loop's
own work per tick, the tree's tick plus the log's (the simulator's physics and rendering
between ticks are not the robot's loop and are left out), and checks the run is the same.

Run from the repository root: ``python benchmarks/live_tick.py [SIM_SECONDS]``.
"""

from __future__ import annotations

import platform
import statistics
import subprocess
import sys
import tempfile
import time
from datetime import date
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from missions.backends import open_backend  # noqa: E402
from missions.compiler import compile_mission  # noqa: E402
from missions.loader import load_mission  # noqa: E402
from missions.runner import run_mission  # noqa: E402
from missions.telemetry import channels as ch  # noqa: E402
from missions.telemetry.live import LiveServer, parse_address  # noqa: E402
from missions.telemetry.writer import RunLog  # noqa: E402


def run(seconds: float, mode: str, folder: Path) -> tuple[list[float], dict]:
    mission = load_mission(ROOT / "missions" / "lab.yaml")
    compiled = compile_mission(mission)
    hal = open_backend(mission, name="sim", seed=2)
    live = LiveServer(parse_address("0")) if mode != "log only" else None
    client = None
    if mode == "client":
        client = subprocess.Popen([sys.executable, str(ROOT / "tests" / "foxglove_client.py"),
                                   f"ws://127.0.0.1:{live.port}", *[c.topic for c in ch.ALL]],
                                  stdout=subprocess.PIPE, text=True, cwd=ROOT)
    costs: list[float] = []
    root = compiled.root
    tick_once = root.tick_once

    def timed_tick() -> None:
        start = time.perf_counter()
        tick_once()
        costs.append(time.perf_counter() - start)

    root.tick_once = timed_tick
    log = RunLog(folder / f"{mode.replace(' ', '_')}.mcap", compiled, hal, backend="sim", seed=2, live=live)
    started = [False]

    def on_tick(state, t):
        if client is not None and not started[0]:  # the client is connected and receiving before we measure
            assert client.stdout is not None and client.stdout.readline().strip() == "receiving"
            started[0] = True
        start = time.perf_counter()
        log.tick(state, t)
        costs[-1] += time.perf_counter() - start

    with log:
        result = run_mission(compiled, hal, max_time_s=seconds, on_tick=on_tick)
        log.close(result.summary())
    if live is not None:
        live.close()
    if client is not None:
        client.kill()
    s = result.summary()
    return costs, {k: s[k] for k in ("readings", "delivered", "ticks")}


def main() -> None:
    seconds = float(sys.argv[1]) if len(sys.argv) > 1 else 60.0
    with tempfile.TemporaryDirectory() as tmp:
        rows = {mode: run(seconds, mode, Path(tmp)) for mode in ("log only", "server, no client", "client")}
    same = len({repr(r[1]) for r in rows.values()}) == 1
    cpu = next((line.split(":", 1)[1].strip() for line in Path("/proc/cpuinfo").read_text().splitlines()
                if line.startswith("model name")), platform.processor()) if Path("/proc/cpuinfo").exists() else ""
    import os
    print(f"{date.today()} {platform.machine()} {cpu} x{os.cpu_count()} {sys.platform}, python "
          f"{platform.python_version()}, lab.yaml seed 2, {seconds:g} simulated s")
    for mode, (costs, _) in rows.items():
        ms = sorted(c * 1000 for c in costs)
        print(f"  {mode:<18} tree + log per tick: median {statistics.median(ms):.3f} ms, "
              f"p99 {ms[int(0.99 * (len(ms) - 1))]:.3f} ms, max {ms[-1]:.3f} ms ({len(ms)} ticks)")
    print(f"  same run in all three: {same}")


if __name__ == "__main__":
    main()
