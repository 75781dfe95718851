"""Motion leaves: line following, timed drives and turns, patch crossing, halting.

None of them blocks: a timed manoeuvre records its start on the HAL clock in
``initialise`` and checks the elapsed time in each ``update``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Iterator

import numpy as np
import py_trees

from behaviours.base import MissionBehaviour
from behaviours.config import Crossing, LineFollowing
from behaviours.state import LineSighting, TapeArc
from hal.base import Odometry
from hal.camera_model import CameraModel
from hal.config import CameraDevice
from perception.config import Band, LineDetector
from perception.line import band_rows, detect_line

Status = py_trees.common.Status


def wrap_angle(a: float) -> float:
    return (a + math.pi) % (2.0 * math.pi) - math.pi


#: The tape's course ahead of a patch is the straight line fitted to where the line follower saw the
#: tape (odometry frame) over this much of the tape before the patch ...
TRAIL_FIT_M = 0.2
#: ... from at least this many sightings spanning at least this much tape (else: the heading at entry).
TRAIL_MIN_POINTS = 5
TRAIL_MIN_SPAN_M = 0.1
#: The two halves of the trail must run within this of each other (degrees), else the tape bends there.
TRAIL_MAX_BEND_DEG = 3.0
#: The newest sighting must be this recent when the crossing starts (s), else the trail is stale.
TRAIL_MAX_AGE_S = 2.0
#: The crossing steers for the point this far ahead on the tape's fitted line (pure pursuit).
PURSUIT_M = 0.3
#: The tape's bend where the line was lost is read from this much of the trail ...
CURVE_FIT_M = 0.12
#: ... before its newest this much (the line band sees the tape's cut end there, not its course) ...
CURVE_SKIP_M = 0.04
#: ... never taken sharper than this (1/m; lab.yaml's corners: 1/0.6): a weave or a slip is no corner ...
MAX_CURVATURE = 2.5
#: ... nor a bend gentler than this one (a straight, with the line follower's weave).
MIN_CURVATURE = 0.5
#: A drive on along the tape's arc steers for the point this far on along it (pure pursuit).
ARC_PURSUIT_M = 0.15


class TapeTrail:
    """Where the line follower saw the tape, in the odometry frame: the tape's course under the next patch.

    A crossing that holds the heading the robot had when the patch came into view drives off the tape
    by the angle the line follower was weaving at then (a camera looking straight down sees 5 cm either
    side: 5 degrees over a 0.5 m patch is enough); the tape itself, seen at the line band over the last
    stretch, runs straight on under a patch (patches lie on straights), whatever the robot's heading.
    """

    def __init__(self) -> None:
        self.points: deque[tuple[float, float, float]] = deque(maxlen=200)  # (time, x, y)

    def clear(self) -> None:
        self.points.clear()

    def add(self, time: float, odo: Odometry, ahead: float, left: float) -> None:
        c, s = math.cos(odo.theta), math.sin(odo.theta)
        self.points.append((time, odo.x + ahead * c - left * s, odo.y + ahead * s + left * c))

    def _back_from_newest(self) -> Iterator[tuple[float, float, float]]:
        """(distance along the trail from the newest sighting, x, y) of each sighting, newest first."""
        length, last = 0.0, None
        for _t, x, y in reversed(self.points):
            if last is not None:
                length += math.dist(last, (x, y))
            yield length, x, y
            last = (x, y)

    def line(self, now: float, heading: float) -> tuple[float, float, float] | None:
        """(x, y, direction) of the straight the tape's last TRAIL_FIT_M follows (odometry frame), None if
        too few recent sightings; the direction is the one within 90 degrees of ``heading``."""
        if not self.points or now - self.points[-1][0] > TRAIL_MAX_AGE_S:
            return None
        recent: list[tuple[float, float]] = []
        for length, x, y in self._back_from_newest():
            if length > TRAIL_FIT_M:
                break
            recent.append((x, y))
        pts = np.array(recent)
        if len(pts) < TRAIL_MIN_POINTS or float(np.linalg.norm(pts[0] - pts[-1])) < TRAIL_MIN_SPAN_M:
            return None
        half = len(pts) // 2
        newer, older = pts[0] - pts[half], pts[half] - pts[-1]
        bend = abs(wrap_angle(math.atan2(newer[1], newer[0]) - math.atan2(older[1], older[0])))
        if bend > math.radians(TRAIL_MAX_BEND_DEG):  # the tape bends (a curve) up to the patch: no straight
            # to fit, but a curve meets the straight after it tangentially, so the tape's tangent at the newest
            # sighting is its course under a patch just past a corner (the robot's own heading lags it there)
            fit = _arc_fit(pts[::-1])
            return None if fit is None else (float(pts[0][0]), float(pts[0][1]), _along(fit[1], heading))
        centre = pts.mean(axis=0)
        _, _, vt = np.linalg.svd(pts - centre, full_matrices=False)
        d = vt[0]
        on_line = centre + float((pts[0] - centre) @ d) * d  # the newest sighting, on the fitted line
        return float(on_line[0]), float(on_line[1]), _along(math.atan2(float(d[1]), float(d[0])), heading)

    def bend(self, now: float) -> TapeArc | None:
        """The arc the tape ran along over CURVE_FIT_M of the trail before its newest CURVE_SKIP_M, in the
        odometry frame: the least-squares circle through the points' offsets from their chord (an arc's
        offset at the share u of its chord L is L^2 u (1 - u) / (2 R), away from the turn). The newest
        sightings are left out: where the tape ends in a gap, the line band sees its cut end, not its
        course. None when the newest sighting is stale, the trail too short to tell or the tape straight
        (bent less than MIN_CURVATURE)."""
        if not self.points or now - self.points[-1][0] > TRAIL_MAX_AGE_S:
            return None
        recent: list[tuple[float, float]] = []
        length = 0.0
        for length, x, y in self._back_from_newest():
            if length > CURVE_SKIP_M + CURVE_FIT_M:
                break
            if length >= CURVE_SKIP_M:
                recent.append((x, y))
        if len(recent) < TRAIL_MIN_POINTS or length < CURVE_SKIP_M + 0.9 * CURVE_FIT_M:
            return None
        fit = _arc_fit(np.array(recent[::-1]), min_span=0.5 * CURVE_FIT_M)  # oldest first
        if fit is None or abs(fit[0]) < MIN_CURVATURE:
            return None
        curvature, direction = fit
        x, y = recent[0]  # the newest of the points fitted
        return TapeArc(float(x), float(y), direction, curvature)


def _along(direction: float, heading: float) -> float:
    """``direction`` or its opposite, whichever is within 90 degrees of ``heading`` (a fitted line has two)."""
    return wrap_angle(direction + math.pi) if abs(wrap_angle(direction - heading)) > math.pi / 2 else direction


def _arc_fit(pts: np.ndarray, *, min_span: float = 0.0) -> tuple[float, float] | None:
    """(curvature 1/m, left positive, at most MAX_CURVATURE; the tangent's direction at the newest point) of
    the least-squares circle through ``pts`` (oldest first), from their offsets from the chord: an arc's
    offset at the share u of its chord L is L^2 u (1 - u) / (2 R), away from the turn. None when the chord is
    shorter than ``min_span`` (m), or has no length."""
    chord = pts[-1] - pts[0]
    span = float(np.linalg.norm(chord))
    if span <= 0.0 or span < min_span:
        return None
    along = chord / span
    rel = pts - pts[0]
    u = (rel @ along) / span
    g = u * (1.0 - u)
    left = rel[:, 1] * along[0] - rel[:, 0] * along[1]  # offset left of the chord
    sag = float(left @ g) / max(float(g @ g), 1e-12)  # offset = sag u (1 - u), right of it on a left turn
    curvature = max(-MAX_CURVATURE, min(MAX_CURVATURE, -2.0 * sag / span**2))
    return curvature, math.atan2(float(chord[1]), float(chord[0])) + curvature * span / 2.0  # the tangent at the end


def steer_onto(arc: TapeArc, odo: Odometry) -> float:
    """The curvature (1/m) that brings the robot back onto ``arc`` and along it: pure pursuit of the
    point ARC_PURSUIT_M on along the arc past the robot's nearest point on it."""
    k = arc.curvature
    radius = 1.0 / k
    cx, cy = arc.x - radius * math.sin(arc.direction), arc.y + radius * math.cos(arc.direction)
    angle = math.atan2(odo.y - cy, odo.x - cx)  # the robot's bearing from the arc's centre
    goal = angle + ARC_PURSUIT_M * k  # on along the arc (the turn's own sense)
    gx, gy = cx + abs(radius) * math.cos(goal), cy + abs(radius) * math.sin(goal)
    alpha = wrap_angle(math.atan2(gy - odo.y, gx - odo.x) - odo.theta)
    return max(-2.0 * MAX_CURVATURE, min(2.0 * MAX_CURVATURE, 2.0 * math.sin(alpha) / ARC_PURSUIT_M))


class Halt(MissionBehaviour):
    """Command zero velocity; RUNNING (hold still) or a fixed status."""

    moves = True

    def __init__(self, name: str, status: Status = Status.RUNNING) -> None:
        super().__init__(name)
        self.result = status

    def update(self) -> Status:
        self.hal.stop()
        return self.result


class FollowLine(MissionBehaviour):
    """P/PD/PID on the line position; while lost, on along the tape's last bend (``lost_line.follow_bend``,
    straight ahead on a straight), failing after a timeout.

    A gap in the tape in a corner: driven straight on, the camera (it sees some 8 cm to each side) leaves
    the tape's arc within 0.2 m; along the arc the tape ran on before the gap it finds the tape after it."""

    moves = True

    def __init__(self, name: str, cfg: LineFollowing, camera: CameraModel | None = None,
                 band: Band | None = None, line: LineDetector | None = None) -> None:
        super().__init__(name)
        self.cfg = cfg
        # error 'm': the line's floor point through this camera (default: robot.camera's default, the
        # course camera) at the middle row of the line band (default: perception.line's default)
        self.camera = camera if camera is not None else CameraModel.from_device(CameraDevice())
        self.band = band if band is not None else (line.band if line is not None else LineDetector().band)
        # look_ahead: the mission's line detector (perception.line) on the look-ahead band
        ahead = cfg.look_ahead
        self._ahead_cfg = None if ahead is None else (line or LineDetector()).model_copy(update={"band": ahead.band})
        self.bend_deg: float | None = None  # look_ahead: the tape's bend ahead on the newest frame (None: not seen)
        self._sent: tuple[float, float] | None = None  # the command this leaf last sent (the HAL's own tuple)
        self._integral = 0.0
        self._last_error: float | None = None
        self._last_time: float | None = None
        self._lost_since: float | None = None
        self.trail = TapeTrail()  # where the tape was seen since this leaf last took over (a crossing reads it)

    def initialise(self) -> None:
        self._integral = 0.0  # accumulators never carry over from before a patch
        self._last_error = None
        self._last_time = None
        self._lost_since = None
        self._sent = None
        self.trail.clear()  # a patch, a search or a delivery since: the tape is seen afresh
        self.state.lost_bend = None  # ... and a search after this leaf's next loss reads that loss's bend, no older one

    def terminate(self, new_status: Status) -> None:
        """Pre-empted: stop the wheels, unless (hand_over 'moving') another leaf has commanded them since this
        one's last command, in this tick: it drives now (a patch read on the move). Every command makes a new
        tuple in ``hal.last_command``, so identity tells whose it is."""
        if (self.cfg.hand_over == "moving" and new_status == Status.INVALID and self._hal is not None
                and self._sent is not None and self._hal.last_command is not self._sent):
            return
        super().terminate(new_status)

    def _command(self, linear: float, angular: float) -> None:
        self.hal.command(linear, angular)
        self._sent = self.hal.last_command

    def update(self) -> Status:
        state = self.state
        if not state.new_frame or state.line is None:
            return Status.RUNNING  # nothing new to react to; the last command stands
        now = self.hal.now()
        line = state.line
        if not line.found or line.position_px is None:
            if self._lost_since is None:
                self._lost_since = now
                state.lost_bend = self.trail.bend(now) if self.cfg.lost_line.follow_bend else None
                state.event(now, "line_lost", **({} if state.lost_bend is None else
                                                 {"curvature": round(state.lost_bend.curvature, 2)}))
            if now - self._lost_since > self.cfg.lost_line.timeout_s:
                self.hal.stop()
                state.failure = f"line lost for more than {self.cfg.lost_line.timeout_s:g} s"
                return Status.FAILURE
            speed, odo = self.cfg.lost_line.speed, self.hal.odometry()
            bend = state.lost_bend if odo is not None else None
            self._command(speed, 0.0 if bend is None or odo is None else speed * steer_onto(bend, odo))
            self.feedback_message = "line lost: straight ahead" if bend is None else "line lost: on along the bend"
            return Status.RUNNING
        if self._lost_since is not None:
            state.event(now, "line_found", lost_s=now - self._lost_since)
            self._lost_since = None
        c = self.cfg.controller
        height, width = state.frame.image.shape[:2] if state.frame is not None else (480, 640)
        near = self._floor(line.position_px, width, height, self.band)  # the trail, the error and the bend ahead
        self._record_tape(near, state.frame.stamp if state.frame is not None else now)
        error, full_scale = self._error(line.position_px, width, near)
        angular = c.kp * error
        if c.kind in ("pd", "pid") and self._last_error is not None and self._last_time is not None:
            dt = now - self._last_time
            if dt > 0:
                angular += c.kd * (error - self._last_error) / dt
        if c.kind == "pid" and self._last_time is not None:
            dt = now - self._last_time
            self._integral += error * dt
            limit = c.max_angular / c.ki if c.ki > 0 else 0.0
            self._integral = max(-limit, min(limit, self._integral))  # anti-windup
            angular += c.ki * self._integral
        self._last_error, self._last_time = error, now
        angular = max(-c.max_angular, min(c.max_angular, angular))
        speed = self.cfg.cruise_speed * max(0.2, 1.0 - self.cfg.slow_down * min(1.0, abs(error) / full_scale))
        if self._ahead_cfg is not None and state.frame is not None:
            speed = min(speed, self._curve_speed(state.frame.image, near))
        if self.cfg.wheel_limit:  # the outer wheel turns at speed + |angular| x half the track: at most max_linear
            turn = min(abs(angular), self.hal.max_angular) / self.hal.max_angular
            speed = min(speed, self.hal.max_linear * (1.0 - turn))
        self._command(speed, angular)
        self.feedback_message = f"error {error * 100:+.1f} cm" if self.cfg.error == "m" else f"error {error:+.1f} px"
        return Status.RUNNING

    def _record_tape(self, near: tuple[float, float] | None, stamp: float) -> None:
        """The tape's floor point at the line band's middle row, in the odometry frame, into the trail."""
        odo = self.hal.odometry()
        if odo is not None and near is not None:
            self.trail.add(stamp, odo, *near)

    def _curve_speed(self, image: np.ndarray, near_pt: tuple[float, float] | None) -> float:
        """look_ahead: the speed for the bend of the tape between the line band and the look-ahead band
        (the angle of the floor chord between the two line points from the robot's heading); cruise_speed
        when the tape ahead is not seen (a patch ahead hides it) or bends less than start_deg."""
        ahead = self.cfg.look_ahead
        assert ahead is not None and self._ahead_cfg is not None
        far = detect_line(image, self._ahead_cfg)
        self.bend_deg = None
        if not far.found or far.position_px is None:
            return self.cfg.cruise_speed
        h, w = image.shape[:2]
        far_pt = self._floor(far.position_px, w, h, ahead.band)
        if near_pt is None or far_pt is None or far_pt[0] <= near_pt[0]:
            return self.cfg.cruise_speed
        self.bend_deg = bend = abs(math.degrees(math.atan2(far_pt[1] - near_pt[1], far_pt[0] - near_pt[0])))
        share = min(1.0, max(0.0, (bend - ahead.start_deg) / max(ahead.full_deg - ahead.start_deg, 1e-9)))
        return self.cfg.cruise_speed + share * (min(ahead.curve_speed, self.cfg.cruise_speed) - self.cfg.cruise_speed)

    def _floor(self, position_px: float, width: int, height: int, band: Band) -> tuple[float, float] | None:
        """(ahead, left) metres of the image column ``position_px`` at the middle row of ``band``."""
        rows = band_rows(height, band)
        scale = self.camera.width / width
        v = (rows.start + rows.stop - 1) / 2.0 * (self.camera.height / height)
        ahead, left = self.camera.floor_point(position_px * scale, v)
        return None if ahead != ahead or left != left else (ahead, left)

    def _error(self, position_px: float, width: int, near: tuple[float, float] | None) -> tuple[float, float]:
        """(line error, full-scale error): image columns from the set-point, or metres on the floor
        sideways (left positive) at the line band's middle row (``near``, through the camera model)."""
        if self.cfg.error == "px":
            return self.cfg.setpoint_px - position_px, width / 2.0
        if near is not None:
            left = near[1]
        else:  # the band row is above the horizon: no floor point
            scale = self.camera.width / width  # frames of another size than the model's: same field of view
            left = (self.camera.cx - position_px * scale) / self.camera.f * self.camera.z_m
        return left - self.cfg.setpoint_m, self.cfg.full_scale_m


class DriveFor(MissionBehaviour):
    """Drive straight at ``speed`` for ``duration_s`` of HAL time (the report's forward(); sleep())."""

    moves = True

    def __init__(self, name: str, speed: float, duration_s: float) -> None:
        super().__init__(name)
        self.speed = speed
        self.duration_s = duration_s
        self._start = 0.0

    def initialise(self) -> None:
        self._start = self.hal.now()
        self.hal.command(self.speed, 0.0)

    def update(self) -> Status:
        if self.hal.now() - self._start >= self.duration_s:
            return Status.SUCCESS
        self.hal.command(self.speed, 0.0)
        return Status.RUNNING


class TimedTurn(MissionBehaviour):
    """Turn in place at ``rate`` rad/s for angle/|rate| seconds (no feedback, as in the report)."""

    moves = True

    def __init__(self, name: str, angle_rad: float, rate: float) -> None:
        super().__init__(name)
        self.rate = math.copysign(abs(rate), angle_rad)
        self.duration_s = abs(angle_rad) / abs(rate)
        self._start = 0.0

    def initialise(self) -> None:
        self._start = self.hal.now()
        self.hal.command(0.0, self.rate)

    def update(self) -> Status:
        if self.hal.now() - self._start >= self.duration_s:
            self.hal.stop()
            return Status.SUCCESS
        self.hal.command(0.0, self.rate)
        return Status.RUNNING


class OdometryTurn(MissionBehaviour):
    """Turn in place to ``offset_rad`` from the heading at the start of the current delivery.

    Turning back to offset 0 cancels whatever the first turn got wrong. Slows down near the
    goal so the motor lag does not overshoot (``decel``: at a constant deceleration, so the turn
    holds its full rate until it must brake); gives up after three times the nominal time.
    """

    moves = True
    tolerance = math.radians(0.5)
    #: ``decel``: how long the wheels take to follow a new command (the motor lag, ~0.1 s, and a tick)
    lag_s = 0.1

    def __init__(self, name: str, offset_rad: float, rate: float, decel: float | None = None) -> None:
        super().__init__(name)
        self.offset_rad = offset_rad
        self.rate = abs(rate)
        self.decel = decel  # rad/s^2 (delivery.turn_decel); None: the proportional slow-down
        self._start = 0.0
        self._goal = 0.0
        self._last: Odometry | None = None

    def _rate(self, odo: Odometry) -> float:
        """The turn rate odometry measured since the last tick, rad/s (0 on the first)."""
        last, self._last = self._last, odo
        if last is None or odo.stamp <= last.stamp:
            return 0.0
        return wrap_angle(odo.theta - last.theta) / (odo.stamp - last.stamp)

    def initialise(self) -> None:
        odo = self.hal.odometry()
        pending = self.state.pending
        if odo is None:
            raise RuntimeError(f"{self.name}: the backend has no odometry; use delivery.turn_control: timed")
        if pending is not None and pending.heading0 is None:
            pending.heading0 = odo.theta
        base = pending.heading0 if pending is not None and pending.heading0 is not None else odo.theta
        self._goal = base + self.offset_rad
        self._start = self.hal.now()
        self._last = None

    def update(self) -> Status:
        odo = self.hal.odometry()
        assert odo is not None
        error = wrap_angle(self._goal - odo.theta)
        if abs(error) <= self.tolerance:
            self.hal.stop()
            return Status.SUCCESS
        nominal = max(abs(self.offset_rad), math.radians(10)) / self.rate
        if self.hal.now() - self._start > 3.0 * nominal + 2.0:
            self.hal.stop()
            self.state.event(self.hal.now(), "turn_timeout", error_deg=math.degrees(error))
            return Status.SUCCESS
        if self.decel is not None:  # the fastest rate that still brakes to a stop in the angle left ...
            turning = self._rate(odo)
            # ... once the wheels have caught up with the command (the angle the lag still turns is gone)
            left = max(0.0, abs(error) - max(0.0, math.copysign(1.0, error) * turning) * self.lag_s)
            speed = min(self.rate, max(0.05, math.sqrt(2.0 * self.decel * left)))
        else:
            speed = min(self.rate, max(0.05, 2.5 * abs(error)))
        self.hal.command(0.0, math.copysign(speed, error))
        return Status.RUNNING


#: The line band counts as bare floor (not a patch the colour reading failed to recognise)
#: when at least this share of it is unsaturated.
BARE_FLOOR_SHARE = 0.5


class CrossPatch(MissionBehaviour):
    """Drive straight over a patch (the line is hidden under it).

    'timed': for ``duration_s``. 'until_clear': until the patch has ended and the line is
    seen again, holding the odometry heading if asked; fails the mission if the patch has
    not ended after ``max_distance_m``. When the patch has ended and the line band shows bare
    floor but no line within ``beyond_patch_m`` (the patch lies on a curve and the straight
    crossing left the tape beside it), the crossing hands over to the line search at once: the
    tape ran under the patch, so it is near, and a sweep in place finds it. (A band that is
    still saturated is a patch the colour reading no longer recognises: drive on.)
    """

    moves = True

    def __init__(self, name: str, cfg: Crossing) -> None:
        super().__init__(name)
        self.cfg = cfg
        self._start = 0.0
        self._heading: float | None = None
        self._patch_end: tuple[float, Odometry | None] | None = None  # when and where the patch ended
        self._tape: tuple[float, float, float] | None = None  # hold_heading: the tape's straight (odometry frame)

    def initialise(self) -> None:
        self._start = self.hal.now()
        self._patch_end = None
        odo = self.hal.odometry()
        self._heading = odo.theta if (odo is not None and self.cfg.hold_heading) else None
        self._tape = None
        if self._heading is not None:
            trail = self._trail()
            self._tape = trail.line(self.hal.now(), self._heading) if trail is not None else None
        self._drive()

    def _trail(self) -> TapeTrail | None:
        """The tape trail of the tree's line follower (None when there is none, as in a bare test)."""
        root: py_trees.behaviour.Behaviour = self
        while root.parent is not None:
            root = root.parent
        for node in root.iterate():
            if isinstance(node, FollowLine):
                return node.trail
        return None

    def _drive(self) -> None:
        angular = 0.0
        if self._heading is not None:
            odo = self.hal.odometry()
            if odo is not None:
                goal = self._heading if self._tape is None else self._pursue(odo, *self._tape)
                angular = max(-0.5, min(0.5, 2.0 * wrap_angle(goal - odo.theta)))
        self.hal.command(self.cfg.speed, angular)

    @staticmethod
    def _pursue(odo: Odometry, x: float, y: float, direction: float) -> float:
        """The heading to the point PURSUIT_M ahead on the tape's straight through (x, y), past the robot's
        foot on it: back onto the tape and along it."""
        c, s = math.cos(direction), math.sin(direction)
        along = (odo.x - x) * c + (odo.y - y) * s
        gx, gy = x + (along + PURSUIT_M) * c, y + (along + PURSUIT_M) * s
        return math.atan2(gy - odo.y, gx - odo.x)

    def update(self) -> Status:
        elapsed = self.hal.now() - self._start
        if self.cfg.mode == "timed":
            if elapsed >= self.cfg.duration_s:
                return Status.SUCCESS
        else:
            state = self.state
            line_seen = state.line is not None and state.line.found
            if not state.tracker.on_patch and line_seen:
                return Status.SUCCESS
            if not state.tracker.on_patch and self._beyond_patch():
                return Status.SUCCESS  # the line search takes over beside the patch
            limit = self.cfg.max_distance_m + (self.cfg.beyond_patch_m if self._patch_end is not None else 0.0)
            if elapsed * self.cfg.speed > limit:
                self.hal.stop()
                state.failure = f"patch did not end within {self.cfg.max_distance_m:g} m"
                return Status.FAILURE
        self._drive()
        return Status.RUNNING

    def _beyond_patch(self) -> bool:
        """Off the patch without the line: True once ``beyond_patch_m`` past its end with the line
        band on bare floor, asking for a search."""
        now, odo = self.hal.now(), self.hal.odometry()
        if self._patch_end is None:
            self._patch_end = (now, odo)
        end_time, end_odo = self._patch_end
        if odo is not None and end_odo is not None:
            gone = math.dist((odo.x, odo.y), (end_odo.x, end_odo.y))
        else:
            gone = (now - end_time) * self.cfg.speed
        state = self.state
        on_floor = state.line is not None and state.line.floor_share >= BARE_FLOOR_SHARE
        if gone < self.cfg.beyond_patch_m or not on_floor:
            return False
        seen = state.line_seen  # the side the line was last seen on is the first side to sweep
        position, width = (seen.position_px, seen.image_width) if seen is not None else (0.0, 0)
        state.line_seen = LineSighting(now, odo, position, width)  # the tape left the patch near here
        state.line_lost_crossing = True
        state.event(now, "crossing_lost_line", beyond_m=round(gone, 3))
        return True
