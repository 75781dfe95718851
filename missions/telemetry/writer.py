"""The run log writer: an observer the runner calls after every tick.

Crash safety: messages collect in an in-memory chunk and reach the file in one write at
least every ``log.flush_s`` wall-clock seconds (and at the end). The file is opened with a
buffer larger than any flush, so a SIGKILL cuts it at a record boundary or inside the last
write at worst; :func:`missions.telemetry.reader.read_log` reads such a file up to the cut.
Ctrl-C, SIGTERM and exceptions end the run through :meth:`RunLog.close`, which writes the
summary and the MCAP footer.
"""

from __future__ import annotations

import base64
import json
import math
import sys
import time
import traceback
from datetime import datetime, timezone
from pathlib import Path
from typing import Any, Sequence

import cv2
import numpy as np
import py_trees
from mcap.writer import CompressionType, Writer

from behaviours.state import MissionState
from hal.base import Backend
from missions.compiler import CompiledMission
from missions.errors import RunLogError
from missions.telemetry import channels as ch
from missions.treeviews import flatten, unicode_text

#: Bytes of the file buffer: bigger than any flush, so a flush is a single write.
FILE_BUFFER = 8 << 20
#: A chunk is closed (compressed and written) at this size even between timed flushes.
CHUNK_BYTES = 1 << 20
_STATUS = {py_trees.common.Status.SUCCESS: "S", py_trees.common.Status.FAILURE: "F",
           py_trees.common.Status.RUNNING: "R", py_trees.common.Status.INVALID: "-"}


def _num(x: Any, digits: int | None = None) -> float | None:
    """A JSON-safe float: None for None, NaN and infinities."""
    if x is None:
        return None
    x = float(x)
    if not math.isfinite(x):
        return None
    return round(x, digits) if digits is not None else x


def _clean(value: Any) -> Any:
    """Event data made JSON-safe: numpy to Python, non-finite floats to None."""
    if isinstance(value, dict):
        return {str(k): _clean(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_clean(v) for v in value]
    if isinstance(value, np.ndarray):
        return _clean(value.tolist())
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _num(value)
    if value is None or isinstance(value, str):
        return value
    return str(value)


#: One encoder for every message: ``json.dumps`` with options builds a new one per call. Messages are
#: trees of plain values (never circular), so the encoder does not keep a set of the containers it is in.
_ENCODER = json.JSONEncoder(separators=(",", ":"), allow_nan=False, check_circular=False)


def _dumps(obj: dict[str, Any]) -> bytes:
    return _ENCODER.encode(obj).encode()


class RunLog:
    """Writes one run to ``path`` (MCAP). Use as a context manager around the run.

    ``tick(state, t)`` has the runner's ``on_tick`` signature. ``world`` is a
    :func:`missions.telemetry.world.world_sketch` in the simulator, else None.
    """

    def __init__(self, path: str | Path, compiled: CompiledMission, hal: Backend, *, backend: str,
                 seed: int | None = None, argv: Sequence[str] = (), world: dict[str, Any] | None = None,
                 live: Any = None) -> None:
        self.path = Path(path)
        mission = compiled.mission
        self.spec = mission.spec.log
        self.hal = hal
        self.live = live  # a missions.telemetry.live.LiveServer: every message, and the newest frame, also go there
        self._nodes = flatten(compiled.root)
        self._behaviours = [n.behaviour for n in self._nodes]
        self._last_status = self._last_active = ""
        self._perceive = next((n.behaviour for n in self._nodes if hasattr(n.behaviour, "classifier")), None)
        self._setpoint = mission.spec.line_following.setpoint_px
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            self._file = open(self.path, "xb", buffering=FILE_BUFFER)
        except OSError as exc:
            raise RunLogError(f"{self.path}: cannot create the run log ({exc.strerror or exc})") from None
        self._writer = Writer(self._file, chunk_size=CHUNK_BYTES, compression=CompressionType.ZSTD)
        self._writer.start(profile="", library="mission-runner")
        self._ids: dict[str, int] = {}
        for channel in ch.ALL:
            schema_id = self._writer.register_schema(channel.schema_name, "jsonschema", channel.schema_bytes())
            self._ids[channel.topic] = self._writer.register_channel(channel.topic, "json", schema_id)
        self._start_ns = time.time_ns()
        self._t0: float | None = None
        self._events_seen = 0
        self._updates_seen = 0
        self._last_frame_t = -math.inf
        # At the tick rate or faster every frame perception used is logged: the camera's frames reach the
        # ticks unevenly (30 fps read at 20 Hz: 1/30 s and 2/30 s apart), so a 1/frames_hz spacing kept half.
        self._every_frame = self.spec.frames_hz >= mission.spec.runner.tick_hz
        self._last_flush = time.monotonic()
        self._closed = False
        self.messages = 0
        try:
            yaml_text = mission.path.read_text(encoding="utf-8")
        except OSError:
            yaml_text = ""
        camera = mission.spec.sim.camera if backend == "sim" and mission.spec.sim is not None else mission.spec.robot.camera
        self._put(ch.RUN_START, 0.0, {
            "t": 0.0, "mission": mission.spec.name, "mission_file": str(mission.path), "mission_path": str(mission.path.resolve()),
            "mission_yaml": yaml_text,
            "backend": backend, "simulated": world is not None, "seed": seed, "argv": list(argv),
            "started_at": datetime.now(timezone.utc).isoformat(timespec="seconds"),
            "labels": list(mission.labels), "colours": list(mission.colours), "targets": list(mission.targets),
            "tick_hz": mission.spec.runner.tick_hz, "setpoint_px": self._setpoint, "image_width": camera.width,
            "log": self.spec.model_dump(),
        })
        if world is not None:
            self._put(ch.WORLD, 0.0, {"t": 0.0, **world})
        self._put(ch.TREE, 0.0, {
            "t": 0.0, "text": unicode_text(compiled.root),
            "nodes": [{"id": n.id, "name": n.name, "type": n.kind, "parent": n.parent} for n in self._nodes],
        })
        self.flush()

    # ----------------------------------------------------------------- writing

    def _put(self, channel: ch.Channel, t: float, message: dict[str, Any]) -> None:
        ns = self._start_ns + max(0, int(round(t * 1e9)))
        data = _dumps(message)
        self._writer.add_message(self._ids[channel.topic], log_time=ns, publish_time=ns, data=data)
        self.messages += 1
        if self.live is not None:
            self.live.put(channel.topic, ns, data)

    def flush(self) -> None:
        """Close the open chunk and put everything on disk (one write)."""
        self._writer.flush()
        self._last_flush = time.monotonic()

    # ------------------------------------------------------------------- ticks

    def tick(self, state: MissionState, t: float) -> None:
        """Log this tick: command, perception, belief, tree, pose, new events, maybe a frame."""
        if self._closed:
            return
        hal = self.hal
        if self._t0 is None:
            self._t0 = hal.now() - t
        t = round(t, 6)
        cmd = hal.last_command or (0.0, 0.0)
        self._put(ch.CMD, t, {"t": t, "linear": float(cmd[0]), "angular": float(cmd[1])})
        self._put(ch.PERCEPTION, t, self._perception(state, t))
        belief = state.filter.belief
        best = int(np.argmax(belief))
        self._put(ch.BELIEF, t, {
            "t": t, "belief": np.round(belief, 6).tolist(), "office": best, "probability": round(float(belief[best]), 6),
            "updates": len(state.updates), "delivered": state.delivered_offices, "remaining": state.remaining_targets,
        })
        behaviours = self._behaviours
        status = "".join([_STATUS[b.status] for b in behaviours])
        if status != self._last_status or state.active != self._last_active:  # a snapshot holds until the next
            self._put(ch.SNAPSHOT, t, {
                "t": t, "status": status, "active": state.active,
                "running": [b.name for b, s in zip(behaviours, status) if s == "R"],
            })
            self._last_status, self._last_active = status, state.active
        self._put(ch.POSE, t, {"t": t, "odom": self._odometry(), "true": self._truth()})
        self._log_events(state)
        if self.live is not None and state.new_frame and state.frame is not None:
            stamp = state.frame.stamp - self._t0
            self.live.frame(state.frame.image, self._start_ns + max(0, int(round(stamp * 1e9))), stamp, state.frame.seq)
        if self.spec.frames_hz > 0 and state.new_frame and state.frame is not None:
            stamp = state.frame.stamp - self._t0
            if self._every_frame or stamp - self._last_frame_t >= 1.0 / self.spec.frames_hz - 1e-6:
                self._log_frame(state, stamp)
        if time.monotonic() - self._last_flush >= self.spec.flush_s:
            self.flush()

    def _perception(self, state: MissionState, t: float) -> dict[str, Any]:
        line = state.line
        pos = None if line is None else line.position_px
        floor = getattr(getattr(self._perceive, "classifier", None), "floor_seen", None)
        seen = getattr(self._perceive, "patch", None)  # the colour-agnostic detector's verdict
        return {
            "t": t, "new_frame": bool(state.new_frame),
            "frame_seq": None if state.frame is None else int(state.frame.seq),
            "frame_age_s": _num(state.frame_age, 4),
            "line_found": bool(line is not None and line.found),
            "line_px": _num(pos, 3), "line_error_px": None if pos is None else _num(pos - self._setpoint, 3),
            "line_contrast": None if line is None else _num(line.contrast, 3),
            # full precision (JSON floats round-trip exactly): a replay reclassifies these and must get
            # the same colour at a class boundary, and tick the tree on the very clock it read
            "rgb": None if state.reading_rgb is None else [float(v) for v in state.reading_rgb],
            "colour": state.colour, "distance": _num(state.colour_distance, 4),
            "floor_seen": None if floor is None else [float(v) for v in floor],
            "patch": None if seen is None else bool(seen.patch),
            "clock": float(self.hal.now()),
            "on_patch": bool(state.tracker.on_patch), "episode": int(state.tracker.episode),
            "delivering": state.pending is not None, "searching": bool(state.searching),
            "lifted": bool(state.lifted),
        }

    def _odometry(self) -> dict[str, float] | None:
        odo = self.hal.odometry()
        return None if odo is None else {"x": round(odo.x, 5), "y": round(odo.y, 5), "theta": round(odo.theta, 5)}

    def _truth(self) -> dict[str, Any] | None:
        truth = self.hal.ground_truth()
        if truth is None:
            return None
        p = truth.pose
        return {"x": round(p.x, 5), "y": round(p.y, 5), "theta": round(p.theta, 5),
                "office_under_camera": truth.office_under_camera, "distance_m": round(truth.distance_travelled_m, 4)}

    def _log_events(self, state: MissionState) -> None:
        assert self._t0 is not None
        for when, kind, data in state.events[self._events_seen:]:
            data = _clean(data)
            if kind == "bayes_update" and self._updates_seen < len(state.updates):
                update = state.updates[self._updates_seen]
                data["index"] = update.index
                data["belief"] = np.round(update.belief, 6).tolist()
                self._updates_seen += 1
            t = round(when - self._t0, 6)
            self._put(ch.EVENTS, t, {"t": t, "kind": kind, "data": data})
        self._events_seen = len(state.events)

    def _log_frame(self, state: MissionState, stamp: float) -> None:
        assert state.frame is not None
        image = state.frame.image
        h, w = image.shape[:2]
        width = min(self.spec.frame_width, w)
        if width != w:
            image = cv2.resize(image, (width, max(1, round(h * width / w))), interpolation=cv2.INTER_AREA)
        fmt = self.spec.frame_format
        ok, jpeg = cv2.imencode(".png" if fmt == "png" else ".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR),
                                [] if fmt == "png" else [cv2.IMWRITE_JPEG_QUALITY, self.spec.jpeg_quality])
        if not ok:
            return
        ns = self._start_ns + max(0, int(round(stamp * 1e9)))
        self._put(ch.CAMERA, stamp, {
            "timestamp": {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}, "frame_id": "camera",
            "data": base64.b64encode(jpeg.tobytes()).decode("ascii"), "format": fmt,
            "t": round(stamp, 6), "seq": int(state.frame.seq),
        })
        self._last_frame_t = stamp

    # ------------------------------------------------------------------- ending

    def close(self, summary: dict[str, Any] | None = None, error: BaseException | None = None) -> None:
        """Write the end of the run (summary or error) and the MCAP footer. Idempotent."""
        if self._closed:
            return
        t = round(self.hal.now() - self._t0, 6) if self._t0 is not None else 0.0
        try:
            if error is not None:
                text = "".join(traceback.format_exception_only(type(error), error)).strip()
                self._put(ch.EVENTS, t, {"t": t, "kind": "error", "data": {"type": type(error).__name__, "message": text}})
            outcome = summary["outcome"] if summary else "error"
            reason = summary["reason"] if summary else ((str(error) or type(error).__name__) if error else "ended")
            self._put(ch.RUN_END, t, {"t": t, "outcome": outcome, "reason": reason, "summary": _clean(summary or {})})
            self._writer.finish()
        finally:
            self._closed = True
            self._file.close()

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, exc_type: Any, exc: BaseException | None, tb: Any) -> bool:
        try:
            self.close(error=exc)
        except Exception as close_error:  # never hide the run's own error behind the log's
            print(f"run-mission: warning: could not finish the run log {self.path}: {close_error}", file=sys.stderr)
        return False
