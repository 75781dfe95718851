"""Turning round when the colours come in reverse order (``localization.direction``).

BayesUpdate feeds every reading it uses to the direction test (localization/direction.py);
when the latest readings are far likelier driven the other way round the loop, it asks for a
turn (``state.turn_round``) instead of deciding a delivery. This branch then turns the robot
180 degrees in place on odometry, summing the heading so the half turn is counted whole, and
hands the filter the belief the mirrored motion model holds: the office just read, now with
the loop ahead in the map's order. The camera, ahead of the axle, swings back over the tape
the robot came along, so line following picks it up again.

The belief rests on the direction test's window of readings. Deliveries count them towards
``localization.min_updates`` once a reading taken after the turn fits that belief (a turn that
timed out counts only readings after it). The distance driven since the last reading says nothing
(the turn moved the camera back along the loop): the next reading uses colours alone.
"""

from __future__ import annotations

import math

import py_trees

from behaviours.base import Condition, MissionBehaviour
from behaviours.state import TurnRequest
from behaviours.turning import TurnedAngle, turn_rate

Status = py_trees.common.Status


class WrongWayRound(Condition):
    """Holds when the readings asked for a turn round."""

    def check(self) -> bool:
        return self.state.turn_round is not None


class TurnRound(MissionBehaviour):
    """Turn 180 degrees in place at up to ``angular_speed`` (odometry), then take the mirrored belief."""

    moves = True
    tolerance = math.radians(1.0)

    def __init__(self, name: str, angular_speed: float) -> None:
        super().__init__(name)
        self.rate = abs(angular_speed)
        self._angle = TurnedAngle()
        self._start = 0.0
        self._serving: TurnRequest | None = None  # the request the angle so far was turned for

    def initialise(self) -> None:
        odo = self.hal.odometry()
        if odo is None:
            raise RuntimeError(f"{self.name}: the backend has no odometry to turn round on")
        self._start = self.hal.now()
        if self.state.turn_round is None or self.state.turn_round is not self._serving:
            self._serving = self.state.turn_round
            self._angle.start(odo.theta)
        # else: pre-empted mid-turn (the stale-camera guard) and back: the half turn goes on from where it
        # stopped, counting whatever the robot turned meanwhile; starting again would turn it past the tape

    def update(self) -> Status:
        state = self.state
        request = state.turn_round
        if request is None:
            return Status.FAILURE
        odo = self.hal.odometry()
        assert odo is not None
        turned = self._angle.add(odo.theta)
        error = math.pi - turned
        timed_out = self.hal.now() - self._start > 3.0 * math.pi / self.rate + 2.0
        if abs(error) > self.tolerance and not timed_out:
            self.hal.command(0.0, turn_rate(error, self.rate))
            self.feedback_message = f"turning round: {math.degrees(turned):.0f} deg"
            return Status.RUNNING
        self.hal.stop()
        state.filter.belief = request.belief.copy()
        state.turn_round = self._serving = None
        state.updates_at_turn = len(state.updates)
        state.turn_readings = 0 if timed_out else request.readings  # a turn cut short: the belief is less sure
        state.reading_distance = None  # the turn moved the camera back along the loop
        state.doubt = None
        if state.direction is not None:
            state.direction.turned()
        estimate = state.filter.estimate()
        state.event(self.hal.now(), "turned_round", turned_deg=round(math.degrees(turned), 2),
                    office=estimate.office, probability=round(estimate.probability, 6), timed_out=timed_out)
        return Status.SUCCESS
