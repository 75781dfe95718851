"""Perceive: turn the newest camera frame into line position, colour class and patch state."""

from __future__ import annotations

import py_trees

from behaviours.base import MissionBehaviour
from missions.schema import ColourReading, LineDetector
from perception.colour import NOTHING, make_classifier, read_colour, read_floor
from perception.line import detect_line


class Perceive(MissionBehaviour):
    """Runs first on every tick; always SUCCESS. Only a new frame changes the readings."""

    def __init__(self, name: str, line: LineDetector, colour: ColourReading, classifier_spec: object) -> None:
        super().__init__(name)
        self.line_cfg = line
        self.colour_cfg = colour
        self.classifier_spec = classifier_spec
        self.classifier = make_classifier(classifier_spec)  # pure; its floor tracker is per run
        self._last_seq = -1

    def initialise(self) -> None:
        pass

    def setup(self, **kwargs: object) -> None:
        super().setup(**kwargs)
        self.classifier = make_classifier(self.classifier_spec)
        self._last_seq = -1

    def update(self) -> py_trees.common.Status:
        state = self.state
        frame = self.hal.latest_frame()
        now = self.hal.now()
        state.frame = frame
        state.frame_age = float("inf") if frame is None else now - frame.stamp
        state.new_frame = frame is not None and frame.seq != self._last_seq
        if not state.new_frame:
            return py_trees.common.Status.SUCCESS
        assert frame is not None
        self._last_seq = frame.seq
        image = frame.image
        state.line = detect_line(image, self.line_cfg)
        rgb = read_colour(image, self.colour_cfg)
        detail = self.classifier.classify_detail(rgb)
        state.reading_rgb = rgb
        state.colour = detail.colour
        state.colour_distance = detail.distance
        if detail.colour == NOTHING and state.line.found and not state.tracker.on_patch:
            floor = read_floor(image, self.colour_cfg)
            if floor is not None:
                self.classifier.observe_floor(floor)
        if state.pending is not None:
            return py_trees.common.Status.SUCCESS  # mid-delivery the camera swings off the patch and back
        was_on = state.tracker.on_patch
        state.tracker.observe(detail.colour)
        if state.tracker.on_patch and not was_on:
            state.event(now, "patch_detected", colour=detail.colour, episode=state.tracker.episode)
        elif was_on and not state.tracker.on_patch:
            state.event(now, "patch_cleared", episode=state.tracker.episode)
        self.feedback_message = f"line={state.line.position_px} colour={detail.colour}"
        return py_trees.common.Status.SUCCESS
