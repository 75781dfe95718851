"""The run log's channels: topic, schema name and JSON Schema of each.

Every message carries ``t``, seconds on the backend's clock since the run started
(simulated seconds in the simulator); the MCAP log time is the wall-clock start of the run
plus ``t``. Schemas are plain ``"type": "object"`` JSON Schemas, which Foxglove requires;
binary data is base64 with ``contentEncoding``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any

T = {"type": "number", "description": "Seconds since the run started, on the backend's clock."}
NUMBER_OR_NULL = {"type": ["number", "null"]}
RGB = {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3}
XYTHETA = {
    "x": {"type": "number", "description": "Metres."},
    "y": {"type": "number", "description": "Metres."},
    "theta": {"type": "number", "description": "Heading, radians, counter-clockwise from +x."},
}


@dataclass(frozen=True)
class Channel:
    topic: str
    schema_name: str
    schema: dict[str, Any]

    def schema_bytes(self) -> bytes:
        return json.dumps(self.schema).encode()


def _object(description: str, properties: dict[str, Any], required: list[str] | None = None) -> dict[str, Any]:
    return {"type": "object", "description": description, "properties": properties,
            "required": required if required is not None else ["t"]}


RUN_START = Channel("/run/start", "mission_runner.RunStart", _object(
    "Once, first: what ran. Enough to read the rest of the log without the mission file.",
    {"t": T,
     "mission": {"type": "string", "description": "The mission's name."},
     "mission_file": {"type": "string", "description": "Path of the mission file as given."},
     "mission_path": {"type": "string", "description": "The same, absolute (files it names are relative to it)."},
     "mission_yaml": {"type": "string", "description": "The mission file's text at the start of the run."},
     "backend": {"type": "string"},
     "simulated": {"type": "boolean"},
     "seed": {"type": ["integer", "null"]},
     "argv": {"type": "array", "items": {"type": "string"}},
     "started_at": {"type": "string", "description": "Wall-clock start, ISO 8601."},
     "labels": {"type": "array", "items": {"type": "string"}, "description": "Office labels, map order."},
     "colours": {"type": "array", "items": {"type": "string"}, "description": "Office colours, map order."},
     "targets": {"type": "array", "items": {"type": "integer"}},
     "tick_hz": {"type": "number"},
     "setpoint_px": {"type": "number"},
     "image_width": {"type": ["integer", "null"], "description": "Camera image width, pixels."},
     "log": {"type": "object", "description": "The log settings in force (mission `log:` section)."}},
))

RUN_END = Channel("/run/end", "mission_runner.RunEnd", _object(
    "Once, last, when the run ended cleanly or with an error: the run summary (as `run-mission --json`).",
    {"t": T, "outcome": {"type": "string"}, "reason": {"type": "string"},
     "summary": {"type": "object"}},
))

WORLD = Channel("/world", "mission_runner.World", _object(
    "Simulator only, once: the floor, the tape centreline and the patches, for plots.",
    {"t": T,
     "floor_png": {"type": "string", "contentEncoding": "base64", "description": "Downscaled floor image (PNG)."},
     "extent_m": {"type": "array", "items": {"type": "number"}, "description": "[x_min, x_max, y_min, y_max] of the image."},
     "path": {"type": "array", "items": {"type": "array", "items": {"type": "number"}}, "description": "Tape centreline [x, y]."},
     "patches": {"type": "array", "items": {"type": "object"}, "description": "{office, colour, centre_xy}."},
     "start_pose": {"type": "array", "items": {"type": "number"}}},
))

TREE = Channel("/bt/tree", "mission_runner.BehaviourTree", _object(
    "Once: the compiled tree. Node ids are indices into `nodes`, depth-first, root first.",
    {"t": T,
     "nodes": {"type": "array", "items": {"type": "object", "properties": {
         "id": {"type": "integer"}, "name": {"type": "string"}, "type": {"type": "string"},
         "parent": {"type": ["integer", "null"]}}}},
     "text": {"type": "string", "description": "The tree as `mission show` prints it."}},
))

SNAPSHOT = Channel("/bt/snapshot", "mission_runner.TreeSnapshot", _object(
    "The status of every node after a tick, whenever it changed (a snapshot holds until the next one).",
    {"t": T,
     "status": {"type": "string", "description": "One letter per node id: S success, F failure, R running, - not ticked."},
     "running": {"type": "array", "items": {"type": "string"}, "description": "Names of the running nodes, root first."},
     "active": {"type": "string", "description": "The behaviour in control (the tree's tip)."}},
))

CMD = Channel("/cmd", "mission_runner.Command", _object(
    "Every tick: the velocity command that reached the wheels (after clamping).",
    {"t": T, "linear": {"type": "number", "description": "m/s, forward."},
     "angular": {"type": "number", "description": "rad/s, counter-clockwise."}},
))

PERCEPTION = Channel("/perception", "mission_runner.Perception", _object(
    "Every tick: what perception made of the newest frame (unchanged while no new frame came).",
    {"t": T,
     "new_frame": {"type": "boolean"}, "frame_seq": {"type": ["integer", "null"]},
     "frame_age_s": NUMBER_OR_NULL,
     "line_found": {"type": "boolean"},
     "line_px": {**NUMBER_OR_NULL, "description": "Line column, pixels from the left."},
     "line_error_px": {**NUMBER_OR_NULL, "description": "Line column minus the set-point."},
     "line_contrast": NUMBER_OR_NULL,
     "rgb": {"type": ["array", "null"], "items": {"type": "number"}, "description": "Mean RGB of the colour band."},
     "colour": {"type": "string", "description": "The class of that reading, or 'nothing'."},
     "distance": {**NUMBER_OR_NULL, "description": "Distance to the nearest class (nearest classifier)."},
     "floor_seen": {"type": ["array", "null"], "items": {"type": "number"},
                    "description": "The floor colour the classifier normalises by (nearest classifier)."},
     "patch": {"type": ["boolean", "null"],
               "description": "The colour-agnostic patch detector's verdict on the newest frame (colour is 'nothing' "
                              "unless it saw a patch)."},
     "clock": {"type": "number", "description": "The backend clock the tree read this tick, full precision "
                                                "(replay ticks the mission's branch on it)."},
     "on_patch": {"type": "boolean"}, "episode": {"type": "integer", "description": "Patch episodes so far."},
     "delivering": {"type": "boolean", "description": "A delivery manoeuvre is under way."},
     "searching": {"type": "boolean", "description": "A line search is moving the robot."},
     "lifted": {"type": "boolean", "description": "The robot is off the floor (safety.lift)."}},
))

BELIEF = Channel("/belief", "mission_runner.Belief", _object(
    "Every tick: the Bayes filter's belief over offices.",
    {"t": T,
     "belief": {"type": "array", "items": {"type": "number"}, "description": "p(office), map order."},
     "office": {"type": "integer", "description": "The most probable office."},
     "probability": {"type": "number"},
     "updates": {"type": "integer", "description": "Patch readings fed to the filter so far."},
     "delivered": {"type": "array", "items": {"type": "integer"}},
     "remaining": {"type": "array", "items": {"type": "integer"}}},
))

POSE = Channel("/pose", "mission_runner.Pose", _object(
    "Every tick: odometry, and in the simulator the true pose and the office under the camera.",
    {"t": T,
     "odom": {"type": ["object", "null"], "properties": XYTHETA},
     "true": {"type": ["object", "null"], "properties": {**XYTHETA, "office_under_camera": {"type": ["integer", "null"]},
                                                          "distance_m": {"type": "number"}}}},
))

EVENTS = Channel("/events", "mission_runner.Event", _object(
    "Each event as it happens: patch_detected, double_check, bayes_update, delivery_started, "
    "delivery_finished, guard_triggered, guard_cleared, line_lost, error, ...",
    {"t": T, "kind": {"type": "string"}, "data": {"type": "object"}},
))

CAMERA = Channel("/camera/compressed", "foxglove.CompressedImage", {
    "type": "object",
    "description": "Camera frames at the mission's `log.frames_hz`, scaled to `log.frame_width`, JPEG.",
    "properties": {
        "timestamp": {"type": "object", "properties": {"sec": {"type": "integer"}, "nsec": {"type": "integer"}}},
        "frame_id": {"type": "string"},
        "data": {"type": "string", "contentEncoding": "base64"},
        "format": {"type": "string"},
        "t": T,
        "seq": {"type": "integer", "description": "The frame's sequence number (matches /perception frame_seq)."},
    },
})

ALL = (RUN_START, WORLD, TREE, SNAPSHOT, CMD, PERCEPTION, BELIEF, POSE, EVENTS, CAMERA, RUN_END)
