"""Perceive: turn the newest camera frame into line position, colour class and patch state."""

from __future__ import annotations

import numpy as np
import py_trees

from behaviours.base import MissionBehaviour
from behaviours.config import Safety
from behaviours.state import LineSighting
from hal.base import Frame
from perception.calibrated import CalibratedClassifier
from perception.classifiers import make_classifier
from perception.colour import NOTHING, read_colour
from perception.config import ColourReading, LineDetector
from perception.frame_health import garbled_rows, same_signature, signature
from perception.line import detect_line
from perception.normalise import Background
from perception.patches import PatchDetector, PatchReading

#: A frame counts as frozen from the second identical repeat on: one repeat can be chance
#: (a static scene and sensor noise that happens to match), two in a row is a stuck camera.
FROZEN_REPEATS = 2
#: Floor and tape tracking rate of the patch detector's own tracker (classifiers without one).
OWN_TRACKING_RATE = 0.05
#: A "nothing" on a patch the detector still sees covering the band does not leave it while the reading
#: stays within this share of the patch-to-floor distance of what the episode read as its colour: the
#: same patch, read just off its model (a pale patch seen again after a delivery turn, exposure drift).
#: A light step moves the reading by far more (x0.57: half the patch's whole brightness) and is left.
SAME_PATCH_SHARE = 0.5


class Perceive(MissionBehaviour):
    """Runs first on every tick; always SUCCESS. Only a new frame changes the readings."""

    def __init__(self, name: str, line: LineDetector, colour: ColourReading, classifier_spec: object,
                 safety: Safety | None = None) -> None:
        super().__init__(name)
        self.line_cfg = line
        self.colour_cfg = colour
        self.classifier_spec = classifier_spec
        self.classifier = make_classifier(classifier_spec)  # pure; its floor tracker is per run
        self.patches, self._own_background = self._patch_detector()
        self.patch: PatchReading | None = None  # the detector's verdict on the newest frame
        self.safety = safety  # which unusable frames (frozen, corrupted) to ignore
        self._last_seq = -1
        self._accepted: Frame | None = None  # the newest frame that passed the checks
        self._signature: np.ndarray | None = None  # of the last frame that differed from its predecessor
        self._repeats = 0  # frames in a row identical to it
        self._rejecting: str | None = None
        self._episode_rgb = EpisodeColour()
        self._delivered_on = -1  # the tracker episode a delivery turn last swung the camera off and back on

    def initialise(self) -> None:
        pass

    def setup(self, **kwargs: object) -> None:
        super().setup(**kwargs)
        self.classifier = make_classifier(self.classifier_spec)
        self.patches, self._own_background = self._patch_detector()
        self.patch = None
        self.state.colour_fit = self.classifier.fit  # None unless the colours are calibrated
        self._last_seq = -1
        self._accepted = None
        self._signature = None
        self._repeats = 0
        self._rejecting = None
        self._episode_rgb = EpisodeColour()
        self._delivered_on = -1

    def update(self) -> py_trees.common.Status:
        state = self.state
        latest = self.hal.latest_frame()
        now = self.hal.now()
        odo = self.hal.odometry()
        if odo is not None:  # the distance driven, every tick (localization.odometry)
            state.odometer.observe(odo.x, odo.y, odo.theta, odo.stamp)
        fresh = latest is not None and latest.seq != self._last_seq
        if latest is not None and fresh:
            self._last_seq = latest.seq
            fresh = self._usable(latest, now)
            if fresh:
                self._accepted = latest
        frame = self._accepted  # a rejected frame is as good as none: the stale guard sees its age
        state.frame = frame
        state.frame_age = float("inf") if frame is None else now - frame.stamp
        state.new_frame = fresh
        if not state.new_frame:
            return py_trees.common.Status.SUCCESS
        assert frame is not None
        image = frame.image
        state.line = detect_line(image, self.line_cfg)
        if state.line.found and state.line.position_px is not None:
            state.line_seen = LineSighting(frame.stamp, self.hal.odometry(), state.line.position_px, image.shape[1])
            state.line_lost_crossing = False
        rgb = read_colour(image, self.colour_cfg)
        held = state.pending is not None and self.patches.active
        self.patch = seen = self.patches.observe(image)  # patch or not: the colour-agnostic detector
        if held:  # a delivery turn swings the camera off the patch and back: the patch was not left, so
            self.patches.active = True  # back on it is still on it (not a new entry, which needs floor in view)
            self._delivered_on = state.tracker.episode
        if isinstance(self.classifier, CalibratedClassifier):
            detail = self.classifier.classify_detail(rgb, on_patch=seen.patch, covered=seen.covered)
        else:
            detail = self.classifier.classify_detail(rgb)
        colour = detail.colour if seen.patch else NOTHING  # the classifier only names the patch's colour
        state.reading_rgb = rgb
        state.colour = colour
        state.colour_distance = detail.distance
        if not seen.in_view and state.line.found and not state.tracker.on_patch:
            self.classifier.adapt(image, self.colour_cfg, self.line_cfg, state.line)  # follow the light
            if self._own_background is not None:
                self._own_background.observe(image, self.colour_cfg, self.line_cfg, state.line)
            self.patches.learn_floor()
        elif self._own_background is not None:
            self._own_background.interrupt()
        if state.pending is not None or state.searching or state.lifted or state.turn_round is not None:
            # mid-delivery the camera swings off the patch and back; a line search may back onto one;
            # a lifted camera sees whatever it is carried past; turning round, it sweeps the floor around
            return py_trees.common.Status.SUCCESS
        if state.colour_fit is not None:
            state.colour_fit.observe(detail, frame.stamp, patch=seen.patch)  # do readings still fit the calibration?
        was_on, episode = state.tracker.on_patch, state.tracker.episode
        if not (colour == NOTHING and was_on and seen.covered and state.tracker.episode == self._delivered_on
                and self._episode_rgb.same_patch(rgb, self.patches.background.floor)):
            state.tracker.observe(colour)
        if state.tracker.episode != episode:  # entered a patch (or, from a stain, the patch it touches)
            self._episode_rgb = EpisodeColour()
            state.event(now, "patch_detected", colour=colour, episode=state.tracker.episode,
                        **({"after_stain": True} if was_on else {}))
        elif was_on and not state.tracker.on_patch:
            state.event(now, "patch_cleared", episode=state.tracker.episode)
        if state.tracker.on_patch and colour != NOTHING:
            self._episode_rgb.add(rgb)
        self.feedback_message = f"line={state.line.position_px} colour={colour}"
        return py_trees.common.Status.SUCCESS

    def _patch_detector(self) -> tuple[PatchDetector, Background | None]:
        """The detector over the calibrated classifier's floor and tape, else over its own tracker."""
        background = getattr(self.classifier, "background", None)
        own = None
        if not isinstance(background, Background):
            own = background = Background(np.full(3, np.nan), np.full(3, np.nan), OWN_TRACKING_RATE)
        return PatchDetector(background, self.colour_cfg.band), own

    def _usable(self, frame: Frame, now: float) -> bool:
        """False for a frame the safety settings reject: garbled, or a repeat of the last one."""
        checks = self.safety
        if checks is None or not (checks.reject_corrupted_frames or checks.reject_frozen_frames):
            return True
        reason = None
        if checks.reject_corrupted_frames and garbled_rows(frame.image) > 0.0:
            reason = "corrupted"
        elif checks.reject_frozen_frames:
            sample = signature(frame.image)
            if same_signature(sample, self._signature):
                self._repeats += 1
            else:
                self._signature, self._repeats = sample, 0
            if self._repeats >= FROZEN_REPEATS:
                reason = "frozen"
        if reason != self._rejecting:
            if reason is None:
                self.state.event(now, "frames_usable", after=self._rejecting)
            else:
                self.state.event(now, "frames_rejected", reason=reason)
            self._rejecting = reason
        return reason is None


class EpisodeColour:
    """The mean camera reading of one patch episode's colour frames: what "this patch" looks like now."""

    def __init__(self) -> None:
        self._sum = np.zeros(3)
        self._n = 0

    def add(self, rgb: np.ndarray) -> None:
        self._sum += rgb
        self._n += 1

    def same_patch(self, rgb: np.ndarray, floor: np.ndarray) -> bool:
        """Does ``rgb`` read as this episode's patch did, well apart from the floor?"""
        floor = np.asarray(floor, dtype=np.float64)
        if self._n == 0 or not np.all(np.isfinite(floor)):
            return False
        mean = self._sum / self._n
        return bool(np.linalg.norm(rgb - mean) < SAME_PATCH_SHARE * np.linalg.norm(mean - floor))
