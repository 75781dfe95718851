"""A patch just past a corner: the crossing follows the tape's course, not the robot's lagging heading.

Random drawings (benchmarks/random_labs.py --drawings) put patches 5 cm after a curve's end. The tape
seen over the last 0.2 m before such a patch is mostly curve, so no straight fits it, and the crossing
held the robot's heading at the patch, which still lags the tape coming out of the corner by 10-15
degrees: it drove off the tape beside the patch (a line search after it, or, on a calibration lap,
straight on into the next patch and "patch did not end within 1 m": 6 of 30 drawings). A curve meets
the straight after it tangentially, so the tape's tangent at the newest sighting is the course.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import yaml

from behaviours.motion import TapeTrail
from hal.base import Odometry
from missions.backends import open_backend
from missions.compiler import compile_mission
from missions.loader import load_mission_text
from missions.runner import run_mission

LAB = Path(__file__).resolve().parents[1] / "missions" / "lab.yaml"


def trail_out_of_a_corner(radius: float, arc_m: float, straight_m: float) -> TapeTrail:
    """Sightings every 1 cm along a left-hand quarter circle ending at (0, 0) heading +x, then the straight."""
    trail = TapeTrail()
    t = 0.0
    here = Odometry(0.0, 0.0, 0.0, 0.0)  # the sightings are given as (ahead, left) of a robot at the origin
    for s in np.arange(-arc_m, straight_m + 1e-9, 0.01):
        if s < 0:  # on the arc: centre (0, radius), the tape's angle s / radius before its end
            a = s / radius
            x, y = radius * math.sin(a), radius * (1.0 - math.cos(a))
        else:
            x, y = s, 0.0
        trail.add(t, here, x, y)
        t += 0.05
    return trail


def test_the_tape_out_of_a_corner_is_followed_along_its_tangent() -> None:
    trail = trail_out_of_a_corner(radius=0.415, arc_m=0.15, straight_m=0.05)
    fitted = trail.line(now=trail.points[-1][0], heading=math.radians(-10.0))  # the robot still turning
    assert fitted is not None  # was None: the trail bends, no straight fits it
    x, y, direction = fitted
    assert abs(x - 0.05) < 1e-9 and abs(y) < 1e-9
    # the straight runs along +x: the circle fitted to 15 cm of arc and 5 cm of straight leans 4 degrees into the
    # turn (the chord alone would be 8 degrees off the other way, the robot's heading 10-15)
    assert abs(math.degrees(direction)) < 5.0


def test_a_straight_trail_is_still_fitted_as_a_straight() -> None:
    trail = trail_out_of_a_corner(radius=0.415, arc_m=0.0, straight_m=0.2)
    x, y, direction = trail.line(now=trail.points[-1][0], heading=0.1)
    assert abs(direction) < 1e-9 and abs(y) < 1e-9


def test_a_patch_just_past_a_corner_is_crossed_without_losing_the_line() -> None:
    # lab.yaml's mission on a 3.955 x 2.759 m loop with 0.415 m corners and 9 offices: offices 4 and 8 begin
    # 5 cm after a corner; the camera tilted to 62 degrees sees the patch while the robot is still turning
    data = yaml.safe_load(LAB.read_text())
    data["sim"]["world"].update({"width_m": 3.955, "height_m": 2.759, "corner_radius_m": 0.415, "patch_length_m": 0.49})
    data["map"].update({"offices": ["blue", "green", "orange", "green", "blue", "orange", "orange", "blue", "yellow"],
                        "start_before": 8})
    data["targets"] = [1, 6, 7]
    data["robot"]["camera"]["mount"] = {"pitch_deg": 62}
    mission = load_mission_text(yaml.safe_dump(data, sort_keys=False), "corner patches", base_path=LAB)
    result = run_mission(compile_mission(mission), open_backend(mission, name="sim", seed=1), max_time_s=200.0)
    s = result.summary()
    assert s["outcome"] == "completed" and s["delivered"] == [1, 6, 7] and not s["false_deliveries"], s["reason"]
    searches = [data for _, kind, data in result.state.events if kind == "search_started"]
    assert not searches  # holding the lagging heading, the crossing of office 4 left the tape: a search
