"""RecordLap: the Perceive of a calibration lap (no colour model yet), recording every frame.

It fills the same run-state fields Perceive does (line, patch tracker, frame age), so the
mission's own FollowLine and CrossPatch drive the lap; a patch is anything far from floor
and tape (:class:`perception.lap.LapReader`). The lap is complete when the first patch comes
round again and has been crossed: ``n_offices + 1`` patches, so the lap's start and end
overlap and every office has been seen once whole. The patches are counted as the fit will
count them (a tracker episode that a flicker dropout split in two is one patch).
"""

from __future__ import annotations

import py_trees

from behaviours.base import MissionBehaviour
from perception.config import ColourReading, LineDetector
from perception.lap import LapReader


class RecordLap(MissionBehaviour):
    """Always SUCCESS; sets ``state.finished`` when the lap is complete, ``state.failure`` on timeout."""

    def __init__(self, name: str, line: LineDetector, colour: ColourReading, n_offices: int, *,
                 max_time_s: float, rate: float = 0.05) -> None:
        super().__init__(name)
        self.line_cfg = line
        self.colour_cfg = colour
        self.n_offices = n_offices
        self.max_time_s = max_time_s
        self.rate = rate
        self.reader = LapReader(line, colour, rate=rate)
        self._last_seq = -1
        self._start = 0.0

    def setup(self, **kwargs: object) -> None:
        super().setup(**kwargs)
        self.reader = LapReader(self.line_cfg, self.colour_cfg, rate=self.rate)
        self._last_seq = -1
        self._start = self.hal.now()

    def update(self) -> py_trees.common.Status:
        state = self.state
        frame = self.hal.latest_frame()
        now = self.hal.now()
        odo = self.hal.odometry()
        if odo is not None:  # the distance driven, as Perceive keeps it
            state.odometer.observe(odo.x, odo.y, odo.theta, odo.stamp)
        state.frame = frame
        state.frame_age = float("inf") if frame is None else now - frame.stamp
        state.new_frame = frame is not None and frame.seq != self._last_seq
        if now - self._start > self.max_time_s and state.finished is None:
            state.failure = (f"the calibration lap took more than {self.max_time_s:g} s and met "
                             f"{state.tracker.episode} of the {self.n_offices + 1} patches expected")
        if not state.new_frame:
            return py_trees.common.Status.SUCCESS
        assert frame is not None
        self._last_seq = frame.seq
        truth = self.hal.ground_truth()
        office = truth.office_under_camera if truth is not None else None
        decision = self.reader.read(frame.image, frame.stamp, on_patch=state.tracker.on_patch, true_office=office)
        state.line = self.reader.line
        was_on = state.tracker.on_patch
        state.tracker.observe(decision)
        if state.tracker.on_patch and not was_on:
            state.event(now, "patch_detected", colour=decision, episode=state.tracker.episode,
                        **({"distance_m": round(state.odometer.distance, 4)} if odo is not None else {}))
        elif was_on and not state.tracker.on_patch:
            state.event(now, "patch_cleared", episode=state.tracker.episode)
            if state.tracker.episode > self.n_offices and state.finished is None:
                seen = self.reader.patches_seen()
                if seen > self.n_offices:
                    state.finished = f"calibration lap complete ({seen} patches)"
        self.feedback_message = f"patches {state.tracker.episode}/{self.n_offices + 1}"
        return py_trees.common.Status.SUCCESS
