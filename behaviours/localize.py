"""Reading a patch twice and feeding the Bayes filter; deciding whether to deliver."""

from __future__ import annotations

import copy
from collections import Counter
from typing import Any

import py_trees

from behaviours.base import MissionBehaviour
from behaviours.config import DoubleCheck as DoubleCheckSpec
from behaviours.state import DeliveryRecord, Doubt, PatchUpdate, TurnRequest
from localization.bayes import CONTROLS
from localization.config import Localization
from localization.mismatch import MismatchDetector
from localization.odometry import DistanceStep, SpacingModel
from perception.colour import NOTHING

Status = py_trees.common.Status


class DoubleCheck(MissionBehaviour):
    """Creep forward, then take the second reading (majority of N new frames).

    Only the second reading counts: the first is taken at the patch edge, where the band
    mixes colours. A second reading of 'nothing' ends the episode without an update.
    """

    moves = True

    def __init__(self, name: str, cfg: DoubleCheckSpec) -> None:
        super().__init__(name)
        self.cfg = cfg
        self._start = 0.0
        self._votes: Counter[str] = Counter()

    def initialise(self) -> None:
        self._start = self.hal.now()
        self._votes = Counter()
        self.hal.command(self.cfg.speed, 0.0)

    def update(self) -> Status:
        state = self.state
        if self.hal.now() - self._start < self.cfg.duration_s:
            self.hal.command(self.cfg.speed, 0.0)
            return Status.RUNNING
        if state.new_frame:
            self._votes[state.colour] += 1
        if sum(self._votes.values()) < self.cfg.readings:
            self.hal.command(self.cfg.speed, 0.0)
            return Status.RUNNING
        colour = self._votes.most_common(1)[0][0]
        state.last_checked_colour = colour
        state.event(self.hal.now(), "double_check", colour=colour, votes=dict(self._votes))
        if colour == NOTHING:
            state.tracker.mark_handled()
            return Status.FAILURE
        return Status.SUCCESS


#: After a line search that backed up or drove on: the next patch may be the one just read (-1),
#: the expected one (0), or the one after it, if the search passed a patch it did not read (+1).
SEARCH_SHIFT = {-1: 0.2, 0: 0.4, 1: 0.4}


class BayesUpdate(MissionBehaviour):
    """Predict with u, update with the checked colour; queue a delivery if confident at a target."""

    def __init__(self, name: str, cfg: Localization, spacing: SpacingModel | None = None) -> None:
        super().__init__(name)
        self.cfg = cfg
        self.spacing = spacing  # with localization.odometry: the spacing map and odometry error model
        self.detector: MismatchDetector | None = None

    def setup(self, **kwargs: Any) -> None:
        super().setup(**kwargs)
        mismatch = self.cfg.mismatch
        self.detector = MismatchDetector(mismatch.min_evidence_ratio) if mismatch is not None else None  # per run

    def update(self) -> Status:
        state = self.state
        colour = state.last_checked_colour
        state.tracker.mark_handled()
        if colour is None:
            return Status.FAILURE
        now = self.hal.now()
        filt = state.filter
        u = CONTROLS[self.cfg.control]
        odo = self.hal.odometry() if self.spacing is not None else None  # only a spacing map asks the distance
        driven = None if odo is None else state.odometer.observe(odo.x, odo.y, odo.theta, odo.stamp)
        self._second_look(u, colour, driven, now)
        detector_before, origin_before = copy.copy(self.detector), state.reading_distance
        step = self._distance_step(u, colour, driven)
        if step is not None and step.not_an_office > self.cfg.odometry.not_an_office_above:  # type: ignore[union-attr]
            filt.undo_predict()  # a stain between offices: the belief and the distance origin stay
            state.not_an_office += 1
            state.tracker.judged_stain(colour)  # a patch it runs into is read on its own
            truth = self.hal.ground_truth()
            state.event(now, "not_an_office", reading=colour, distance_m=round(step.distance, 4),
                        probability=round(step.not_an_office, 6),
                        true_office=truth.office_under_camera if truth is not None else None)
            self.feedback_message = f"not an office ({colour}, {step.distance:.2f} m on)"
            return Status.SUCCESS
        state.not_an_office = 0
        state.reading_distance = driven
        if step is None:
            filt.predict(u)
            if state.search_moved:  # a line search drove along the loop: maybe one office more, or one less
                filt.shift_mix(SEARCH_SHIFT)
        state.search_moved = state.searched = False
        verdict = self.detector.check(filt.predictive(), colour) if self.detector is not None else None
        filt.update(colour)
        mismatch = self.cfg.mismatch
        if verdict is not None and verdict.mismatch and mismatch is not None:
            filt.relocalize(mismatch.relocalize_mix)
            state.event(now, "relocalize", reading=colour, evidence=verdict.evidence, expected=verdict.expected)
        elif (step is not None and self.detector is not None and mismatch is not None
              and step.agreement < mismatch.min_evidence_ratio):  # the distance driven contradicts the belief
            self.detector.flag()
            filt.relocalize(mismatch.relocalize_mix)
            state.event(now, "relocalize", reading=colour, distance_m=round(step.distance, 4),
                        agreement=round(step.agreement, 6))
        doubtful = step is not None and step.not_an_office > self.cfg.odometry.second_look_above  # type: ignore[union-attr]
        estimate = filt.estimate()
        truth = self.hal.ground_truth()
        true_office = truth.office_under_camera if truth is not None else None
        if doubtful:
            state.doubt = Doubt(colour, now, step.not_an_office, filt.before_predict(), origin_before,  # type: ignore[union-attr]
                                detector_before, true_office)
        update = PatchUpdate(len(state.updates) + 1, now, colour, estimate.office, estimate.probability,
                             state.filter.belief.copy(), true_office)
        state.updates.append(update)
        moved = {} if step is None else {"distance_m": round(step.distance, 4),
                                          "passed": {k: round(p, 4) for k, p in step.passed.items() if p >= 1e-4}}
        state.event(now, "bayes_update", reading=colour, office=estimate.office,
                    probability=estimate.probability, true_office=true_office, **moved,
                    **({"not_an_office": round(step.not_an_office, 6)} if doubtful else {}))  # type: ignore[union-attr]
        self.feedback_message = f"office {estimate.office} p={estimate.probability:.2f}"
        wrong_way, forward = self._wrong_way(colour, now, step)
        deliverable = (
            not doubtful  # maybe a stain: the next reading decides
            and not wrong_way  # driving the loop the other way round: turn round first
            and state.task_here(estimate.office) is not None
            # the report's `self.conf > 0.5`; sure of the office *and* of driving the map's way round
            and estimate.probability * forward > self.cfg.deliver_confidence
            and self._agreeing_readings() >= self.cfg.min_updates
        )
        if deliverable:
            task = state.task_here(estimate.office)
            kind = state.tasks[task].kind if task is not None else "deliver"
            state.queue_delivery(DeliveryRecord(estimate.office, estimate.probability, now, true_office, task=task,
                                                kind=kind))
            state.event(now, "delivery_started" if kind == "deliver" else "task_started", office=estimate.office,
                        confidence=estimate.probability, true_office=true_office, task=task, task_kind=kind)
        return Status.SUCCESS

    def _wrong_way(self, colour: str, now: float, step: DistanceStep | None) -> tuple[bool, float]:
        """Feed the direction test (localization.direction); ask for a turn round when the readings come in
        reverse order. Also how sure the test is that the robot drives the map's way round (1 without it).

        Put down facing the other way, the robot reads the colours in reverse, and the filter, which
        assumes the map's way, can still grow sure of a wrong office (a reading taken for a stain, a
        distance that fits a skip) before the test has seen enough to turn round: a delivery there is a
        false one (random drawn labs put down against the map: 8 false deliveries in 40 runs)."""
        state = self.state
        if state.direction is None:
            return False, 1.0
        verdict = state.direction.observe(colour, None if step is None else step.distance, self.spacing)
        forward = state.direction.forward_probability(verdict)
        if not verdict.reversed or state.turn_round is not None:
            return state.turn_round is not None, forward
        state.turn_round = TurnRequest(now, verdict.belief.copy(), verdict.log_factor, verdict.readings)
        truth = self.hal.ground_truth()
        office = int(verdict.belief.argmax())
        state.event(now, "wrong_way_round", log_factor=round(verdict.log_factor, 3), readings=verdict.readings,
                    office=office, probability=round(float(verdict.belief[office]), 6),
                    true_office=truth.office_under_camera if truth is not None else None)
        return True, forward

    def _second_look(self, u: int, colour: str, driven: float | None, now: float) -> None:
        """Decide the last reading's doubt with this one: if the two readings and the distances fit better
        with it as a stain, take it back (belief, distance origin and mismatch count as before it)."""
        state, odometry = self.state, self.cfg.odometry
        doubt, state.doubt = state.doubt, None
        if doubt is None or odometry is None or self.spacing is None or driven is None or doubt.origin is None:
            return
        if state.reading_distance is None or self._carried():
            return  # carried since: the distance says nothing
        extra = self._search_sigma()
        filt = state.filter
        as_office = filt.distance_evidence(filt.belief, u, driven - state.reading_distance, self.spacing, colour,
                                           extra_sigma_m=extra)
        as_stain = filt.distance_evidence(doubt.belief, u, driven - doubt.origin, self.spacing, colour,
                                          extra_sigma_m=extra)
        office = (1.0 - doubt.not_an_office) * as_office.evidence
        stain = doubt.not_an_office * as_stain.evidence
        if not stain > office:
            return
        filt.belief = doubt.belief.copy()
        if state.direction is not None:
            state.direction.forget_last()  # nor does the direction test count it
        state.reading_distance = doubt.origin
        state.not_an_office += 1
        self.detector = doubt.detector
        state.event(now, "not_an_office", reading=doubt.colour, read_at=round(doubt.time, 4), second_look=True,
                    probability=round(stain / (stain + office), 6), true_office=doubt.true_office)

    def _distance_step(self, u: int, colour: str, driven: float | None) -> DistanceStep | None:
        """Predict with the distance driven since the last accepted reading (None: colours alone, when
        there is no spacing map, no odometry, no reading yet, or none since the robot was lifted)."""
        state, odometry = self.state, self.cfg.odometry
        if self.spacing is None or odometry is None or driven is None or state.reading_distance is None:
            return None
        if self._carried():
            return None  # carried since the last reading: the distance says nothing about the loop
        step = state.filter.predict_distance(u, driven - state.reading_distance, self.spacing, colour,
                                             extra_sigma_m=self._search_sigma(), fit_sigmas=odometry.contradiction_sigmas,
                                             allow_not_an_office=state.not_an_office < odometry.max_not_an_office)
        return step if step.informative else None

    def _carried(self) -> bool:
        """Lifted since the last reading: the distance driven says nothing about the loop."""
        lifted_at = self.state.updates_at_lift
        return lifted_at is not None and lifted_at >= len(self.state.updates)

    def _search_sigma(self) -> float:
        """The distance's further error when a line search ran since the last reading."""
        state, odometry = self.state, self.cfg.odometry
        return odometry.search_sigma_m if state.search_moved or state.searched else 0.0  # type: ignore[union-attr]

    def _agreeing_readings(self) -> int:
        """Readings the delivery guard counts: all of them, or those since the last mismatch, and never
        any from before the robot was last lifted (the belief was void).

        After a turn round the belief rests on the direction test's window, readings that all fit the
        loop driven the other way: they count too, once a reading after the turn fits (no mismatch
        since). Until then, and after a mismatch, only the readings since the turn count."""
        state = self.state
        n = len(state.updates)
        count = self.detector.consistent if self.detector is not None else n
        if state.updates_at_turn is not None:
            fresh = n - state.updates_at_turn
            count = fresh + state.turn_readings if count >= fresh >= 1 else min(count, fresh)
        if state.updates_at_lift is not None:
            count = min(count, n - state.updates_at_lift)
        return count


class FinishDelivery(MissionBehaviour):
    """Move the pending delivery to the delivered list."""

    def update(self) -> Status:
        state = self.state
        done = state.finish_delivery(self.hal.now())
        if done is not None:
            kind = "delivery_finished" if done.kind == "deliver" else "task_finished"
            state.event(self.hal.now(), kind, office=done.office, task=done.task, task_kind=done.kind)
        return Status.SUCCESS
