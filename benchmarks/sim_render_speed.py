"""How fast the simulator renders frames and runs 20 Hz ticks (a benchmark, not a test).

Why: the product must run a mission at least 30x faster than real time; at 20 Hz that is
1.67 ms per tick for physics, rendering and perception together.

Run from the repository root: ``python benchmarks/sim_render_speed.py``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from hal.sim.backend import SimBackend  # noqa: E402
from hal.sim.config import Lighting, LightingStep, SimCamera
from hal.sim.synthetic import SyntheticFloor  # noqa: E402
from hal.sim.world import World  # noqa: E402
from missions.schema import SimSpec  # noqa: E402

FLOOR, LINE = (200, 200, 200), (30, 30, 30)


def loop_world(mpp: float = 0.004) -> World:
    """A 6.2 m x 4.2 m floor with a 5 m x 3 m rectangular tape loop (the default generated size)."""
    floor = SyntheticFloor(6.2, 4.2, mpp=mpp, colour=FLOOR).rectangle_loop(2.5, 1.5, LINE, half_width=0.025)
    floor.fill((220, 120, 30), x=(-0.199, 0.199), y=(-1.749, -1.251))  # an orange block on the bottom side
    return floor.world([[-2.5, -1.5], [2.5, -1.5], [2.5, 1.5], [-2.5, 1.5]], (-1.0, -1.5, 0.0))


def bench(width: int, height: int, *, pitch: float = 90.0, lighting: Lighting = Lighting(), n: int = 600) -> None:
    spec = SimSpec(
        palette={"floor": list(FLOOR), "line": list(LINE)},
        camera=SimCamera(width=width, height=height, pitch_deg=pitch),
        lighting=lighting,
    )
    sim = SimBackend(loop_world(), spec)
    sim.start()
    sim.command(0.2, 0.05)
    for _ in range(20):  # warm up caches and the lit floor
        sim.advance(1 / 30)
        sim.latest_frame()
    render = 0.0
    t_all = time.perf_counter()
    for _ in range(n):
        sim.advance(1 / 30)  # one new capture per step
        t0 = time.perf_counter()
        sim.latest_frame()
        render += time.perf_counter() - t0
    per_frame = (time.perf_counter() - t_all) / n
    sim2 = SimBackend(loop_world(), spec)
    sim2.start()
    sim2.command(0.2, 0.05)
    t0 = time.perf_counter()
    ticks = n
    for _ in range(ticks):  # the runner's pattern: advance one 20 Hz tick, read the newest frame
        sim2.advance(0.05)
        sim2.latest_frame()
    per_tick = (time.perf_counter() - t0) / ticks
    label = f"{width}x{height} pitch {pitch:g}{' ramping light' if lighting.changes else ''}"
    print(
        f"{label:34s} render {render / n * 1e3:5.2f} ms/frame, advance+render {per_frame * 1e3:5.2f} ms/frame, "
        f"20 Hz tick {per_tick * 1e3:5.2f} ms = {0.05 / per_tick:5.0f}x real time (sim only)"
    )


def main() -> None:
    ramp = Lighting(changes=[LightingStep(at_s=0.0, gain=0.5, cast=[1.1, 1.0, 0.9], ramp_s=1000.0)])
    bench(640, 480)
    bench(640, 480, pitch=60.0)
    bench(640, 480, lighting=ramp)
    bench(160, 120)


if __name__ == "__main__":
    main()
