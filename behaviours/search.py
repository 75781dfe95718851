"""Finding a lost line: back up to where it was last seen and sweep; drive on; or stop and fail.

Why these moves: line following already drives on while the line is lost (straight, or along
the tape's last bend), which bridges a short gap in the tape. When that is not enough, the tape
was left behind: a turn too sharp for the controller, a slip or a kidnap put the robot off it.
So the search reverses (on odometry, holding the heading) to where the line was last seen, then
turns in place, first towards the side the line was last seen on: the camera, ahead of the
axle, sweeps an arc across the tape. Tape seen at one side of the image is crept towards,
steering onto it, until it is in the middle; so is tape seen only along the image's far edge
(FAR_BAND), which reaches farther from the axle than the line band. Tape seen straight ahead
there while backing up is tape past a gap: the back leg becomes a drive on to it. If the line is
lost again at the same place, what the search found leads nowhere (a long gap, a patch that
was not recognised): the next search drives straight on past the place instead, along the
line as the robot followed it before its first search there (the sweep that found the tape may
have left the robot pointing across it), or, where the tape was bending when the line was first
lost there, along the arc it bent along (a gap in a corner: straight on, the camera leaves the
arc within 0.2 m). Where it ran straight, that drive on stops part way (``sweep_ahead_m``) and
sweeps there, looking across the whole image: a gap where a straight meets a curve hides the turn,
and the tape past it lies off to one side, beyond the camera's view straight on (held-out gap seeds
71 and 89: 0.34 m on and 0.11 m aside, turned 35 degrees). Driving on past the
place is driving along the loop: a patch seen on the way is read (a gap may reach from one
patch to the next, hiding all the tape between them). If that finds nothing either, or the
line is lost there a third time, the robot stops and the mission fails rather than wander off
or shuttle for ever. A search cut short by another branch (a patch read on the way) is not a
loss of its own: with the line still unseen, the next search goes on with the legs it had left.

A search that drives along the loop (backing up, driving on) may pass a patch it does not
read (one the changed light washed out, say) or back onto the one just read, which the
filter's motion model does not expect: the next Bayes update then also allows one office
more or one less (``SEARCH_SHIFT`` in behaviours/localize.py). A sweep in place does not.
"""

from __future__ import annotations

import math

import py_trees

from behaviours.base import Condition, MissionBehaviour
from behaviours.config import LineSearch
from behaviours.motion import steer_onto, wrap_angle
from behaviours.state import TapeArc
from behaviours.turning import turn_rate
from perception.config import Band, LineDetector
from perception.line import LineObservation, detect_line

Status = py_trees.common.Status

#: A sighting wider than this share of the image is the tape seen across, not along: not found.
MAX_WIDTH_SHARE = 2.0 / 3.0
#: The line counts as found within this share of the half width from the middle ...
CENTRED = 0.5
#: ... seen farther out, the robot creeps towards it (up to this far per search), steering to it.
CREEP_M = 0.5
TOLERANCE_RAD = math.radians(2.0)
#: A search starting this close to where the previous one found the line is a repeat ...
REPEAT_RADIUS_M = 0.5
#: ... the first repeat drives straight on past the place; the next one fails the mission.
MAX_REPEATS = 2
#: Only a search this soon after the last one can be a repeat (a lap later the same place is a new loss).
REPEAT_WITHIN_S = 30.0
#: Where the line band shows no tape, the search also looks at the image's far edge (this band of rows):
#: turning in place, the line band near the bottom reaches tape about 0.12 m from the axle, the far edge 0.21 m.
FAR_BAND = Band(rows=[0.0, 0.15])
#: Turning in place, the search also looks between the far edge and the line band (far to near): tape
#: past a gap where a straight meets a curve can lie 0.13-0.17 m from the axle, seen by neither band.
SWEEP_BANDS = (Band(rows=[0.15, 0.4]), Band(rows=[0.4, 0.8]))
#: A sighting counts only with the robot turned at most this much past the sweep from the search's heading:
#: creeping towards tape at the image's edge can turn the robot round onto the loop behind it.
REACH_MARGIN_RAD = math.radians(15.0)
#: A search driving farther than this along the loop (backing up, driving on) may pass a patch unread.
ALONG_M = 0.05
#: A search cut short by another branch (a patch read on the way, a delivery) goes on with the legs it
#: had left when the line is lost again within this time and REPEAT_RADIUS_M of where it stopped, with
#: no frame showing the line in between: it had not ended, so it is not a repeat.
RESUME_WITHIN_S = 10.0


class LineLost(Condition):
    """Holds when no frame has shown the line for ``after_s`` (and the robot is not on a patch),
    or at once when a patch crossing has come off the patch without the line.

    The time on a patch does not count: the tape is hidden under it, so after a patch episode the
    clock starts when the patch is left, not at the last sighting before it. The colour band, higher
    in the image, leaves the patch before the line band does; a flap of the patch tracker there
    (clear, enter, clear) used to end the crossing with the line band still on the patch and the
    line "lost" for the whole crossing and delivery, and the search backed the camera onto the
    patch, out of sight of the tape 5 cm ahead (random lab 43)."""

    def __init__(self, name: str, after_s: float) -> None:
        super().__init__(name)
        self.after_s = after_s
        self._start = 0.0
        self._episode = 0

    def setup(self, **kwargs: object) -> None:
        super().setup(**kwargs)
        self._start = self.hal.now()  # a line never seen counts as lost since the run began
        self._episode = self.state.tracker.episode

    def check(self) -> bool:
        state = self.state
        if state.tracker.on_patch or state.pending is not None:
            return False  # the tape is hidden under a patch; the delivery turn looks away on purpose
        if state.line_lost_crossing:
            return True  # the crossing came off the patch beside the tape: no point driving on
        now = self.hal.now()
        if state.tracker.episode != self._episode:  # a patch since the last look: count from now
            self._episode = state.tracker.episode
            self._start = now
        seen = state.line_seen.time if state.line_seen is not None else self._start
        return now - max(seen, self._start) >= self.after_s


class SearchLine(MissionBehaviour):
    """One search (see the module docstring); SUCCESS as soon as a frame shows the line ahead.

    FAILURE, with the robot stopped and ``state.failure`` set, when the search finds nothing
    or the line is lost at the same place for the third time.
    """

    moves = True

    def __init__(self, name: str, cfg: LineSearch, line: LineDetector | None = None) -> None:
        super().__init__(name)
        self.cfg = cfg
        self._far = line.model_copy(update={"band": FAR_BAND}) if line is not None else None
        self._sweep_bands = [line.model_copy(update={"band": band}) for band in SWEEP_BANDS] if line is not None else []
        self._legs: list[tuple[str, float]] = []
        self._planned: list[str] = []  # this search's legs as it started them (its failure says what it did)
        self._origin: tuple[float, float] = (0.0, 0.0)
        self._heading = 0.0
        self._found_at: tuple[float, float, float] | None = None  # odometry x, y and time the last search succeeded
        self._repeats = 0
        self._crept, self._creeping, self._last_xy = 0.0, False, (0.0, 0.0)
        self._drove_to_far = False  # this search turned its back leg into driving on to tape seen far ahead
        self._far_seen: tuple[int, float | None] = (-1, None)  # the frame the far edge was last read on, and what it showed
        self._between_seen: tuple[int, float | None] = (-1, None)  # the same for SWEEP_BANDS
        self._paused: tuple[float, float, float] | None = None  # odometry x, y and time a search was cut short
        self._along: float | None = None  # odometry heading while the line was followed, before this place's first search
        self._bend: TapeArc | None = None  # the arc the tape bent along where this place's line was first lost
        self._found_mark: int | None = None  # state.updates_at_turn when the last search found the line ...
        self._paused_mark: int | None = None  # ... and when a search was cut short

    def setup(self, **kwargs: object) -> None:
        super().setup(**kwargs)
        self._found_at, self._repeats, self._paused, self._along = None, 0, None, None
        self._bend = None
        self._found_mark = self._paused_mark = None

    def _turned_round(self, mark: int | None) -> bool:
        """The robot turned round (localization.direction) since ``mark`` (a search found the line, or paused):
        lost at the same place, it meets it from the other side, so it is neither a repeat nor a resume."""
        return self.state.updates_at_turn != mark

    def initialise(self) -> None:
        state = self.state
        from_crossing, state.line_lost_crossing = state.line_lost_crossing, False
        odo = self.hal.odometry()
        if odo is None:
            raise RuntimeError(f"{self.name}: the backend has no odometry; a line search needs it")
        now = self.hal.now()
        paused, self._paused = self._paused, None
        # a crossing that came off its patch without the line is a new place to search from (its own legs)
        if (paused is not None and self._legs and not from_crossing and not self._turned_round(self._paused_mark)
                and self._resumes(paused, odo.x, odo.y, now)):
            self._crept, self._creeping = 0.0, False  # the legs left, from the leg's own origin and heading
            state.searching = self._legs[0][0] != "ahead"
            state.searched = True
            state.event(now, "search_started", legs=[kind for kind, _ in self._legs], repeat=self._repeats,
                        resumed=True)
            self.feedback_message = "searching for the line"
            return
        if (self._found_at is not None and math.dist(self._found_at[:2], (odo.x, odo.y)) < REPEAT_RADIUS_M
                and now - self._found_at[2] < REPEAT_WITHIN_S and not self._turned_round(self._found_mark)):
            self._repeats += 1
        else:
            self._repeats = 0
        self._start_leg(odo.x, odo.y, odo.theta)
        self._crept, self._creeping = 0.0, False
        self._drove_to_far = False
        if self._repeats == 0:
            seen = state.line_seen
            self._along = seen.odometry.theta if seen is not None and seen.odometry is not None else None
            self._bend = None if from_crossing else state.lost_bend  # patches lie on straights
            self._legs = self._near_legs(odo.x, odo.y, odo.theta)
            if from_crossing:  # off a patch beside the tape, or on one the colours no longer show: on
                self._legs.append(("ahead", self.cfg.ahead_m))
        else:  # what was found last time leads nowhere (a gap, a patch not recognised): go on past it,
            # along the line as it was followed before this place's first search, not the way the sweep
            # that found it left the robot pointing (a wide tape is "found" well before the robot is along it)
            self._legs = self._ahead_legs()
            if self._along is not None:
                self._heading = self._along
        state.searching = self._legs[0][0] != "ahead"
        state.searched = True  # backing up, sweeping and creeping: the odometer's distance is off the loop's
        self._planned = [kind for kind, _ in self._legs]
        state.event(self.hal.now(), "search_started", legs=self._planned, repeat=self._repeats)
        self.feedback_message = "searching for the line"

    def _resumes(self, paused: tuple[float, float, float], x: float, y: float, now: float) -> bool:
        """Whether this search goes on with the one cut short at ``paused`` (see RESUME_WITHIN_S)."""
        seen = self.state.line_seen
        unseen = seen is None or seen.time <= paused[2]
        return unseen and now - paused[2] <= RESUME_WITHIN_S and math.dist(paused[:2], (x, y)) < REPEAT_RADIUS_M

    def _near_legs(self, x: float, y: float, heading: float) -> list[tuple[str, float]]:
        """Back to the last sighting, then sweep, first to the side the line was on."""
        back = 0.0
        seen = self.state.line_seen
        if seen is not None and seen.odometry is not None:  # how far ahead of the sighting we are, along our heading
            dx, dy = x - seen.odometry.x, y - seen.odometry.y
            back = dx * math.cos(heading) + dy * math.sin(heading)
        return [("back", max(0.0, min(back, self.cfg.back_up_m))), *self._sweep_legs()]

    def _ahead_legs(self) -> list[tuple[str, float]]:
        """Straight on past the place; where the tape ran straight, with a sweep on the way (sweep_ahead_m)."""
        ahead, at = self.cfg.ahead_m, self.cfg.sweep_ahead_m
        if self._bend is not None or not 0.0 < at < ahead:
            return [("ahead", ahead)]  # in a corner the arc leads on to the tape
        return [("ahead", at), *self._sweep_legs(), ("ahead", ahead - at)]

    def _sweep_legs(self) -> list[tuple[str, float]]:
        """Turn sweep_deg each way and back, first to the side the line was last seen on (left of centre: left)."""
        seen = self.state.line_seen
        side = 1.0 if seen is None or seen.position_px <= seen.image_width / 2.0 else -1.0
        sweep = math.radians(self.cfg.sweep_deg)
        return [("turn", side * sweep), ("turn", -side * sweep), ("turn", 0.0)]

    def _start_leg(self, x: float, y: float, heading: float | None = None) -> None:
        self._origin = (x, y)
        if heading is not None:
            self._heading = heading

    def update(self) -> Status:
        state = self.state
        if self._repeats >= MAX_REPEATS:
            return self._fail(f"line lost at the same place {MAX_REPEATS + 1} times")
        odo = self.hal.odometry()
        assert odo is not None
        offset = self._line_offset()
        within = abs(wrap_angle(odo.theta - self._heading)) <= self._reach
        if not within:
            offset = None  # turned past the sweep (creeping round): tape there is the loop behind, not ahead
        leg = self._legs[0][0] if self._legs else None
        far = self._far_offset(sweeping=leg == "turn") if offset is None else None
        if far is not None and leg == "back":  # tape ahead, past a gap: drive on to it instead (once)
            if abs(far) <= CENTRED and not self._drove_to_far:
                self._drove_to_far = True
                self._legs[0] = ("ahead", self.cfg.ahead_m)
                self._start_leg(odo.x, odo.y)
            far = None  # creeping to it and backing again would shuttle at the band's edge (gap seeds 28, 47)
        if far is not None and within:
            offset = 0.0 if abs(far) <= CENTRED else far  # never found there: crept towards
            self._crept += math.dist(self._last_xy, (odo.x, odo.y)) if self._creeping else 0.0
            if self._crept < CREEP_M:
                self._creeping, self._last_xy = True, (odo.x, odo.y)
                self.hal.command(self.cfg.speed, self.cfg.angular_speed * offset)
                return Status.RUNNING
        if offset is not None and abs(offset) <= CENTRED:
            self._found_at, self._found_mark = (odo.x, odo.y, self.hal.now()), state.updates_at_turn
            state.event(self.hal.now(), "search_done", found=True)
            return Status.SUCCESS
        if offset is not None and self._crept < CREEP_M:  # in view at one side: creep towards it
            self._crept += math.dist(self._last_xy, (odo.x, odo.y)) if self._creeping else 0.0
            self._creeping, self._last_xy = True, (odo.x, odo.y)
            self.hal.command(self.cfg.speed, self.cfg.angular_speed * offset)
            return Status.RUNNING
        if self._creeping:  # out of view again: the legs go on from here
            self._creeping = False
            self._start_leg(odo.x, odo.y)
        while self._legs:
            kind, goal = self._legs[0]
            # driving on past the place is driving along the loop, as line following does: a patch seen on
            # the way is the next one, to be read (the module docstring)
            state.searching = kind != "ahead"
            if kind in ("back", "ahead"):
                if math.dist(self._origin, (odo.x, odo.y)) < goal:
                    if goal > ALONG_M:
                        state.search_moved = True  # it may pass a patch unread, or back onto the last one
                    if kind == "ahead" and self._repeats and self._bend is not None:  # a gap in a corner:
                        steer = self.cfg.speed * steer_onto(self._bend, odo)  # on along the arc the tape bent along
                    else:
                        steer = max(-0.5, min(0.5, 2.0 * wrap_angle(self._heading - odo.theta)))
                    self.hal.command(-self.cfg.speed if kind == "back" else self.cfg.speed, steer)
                    return Status.RUNNING
            else:
                error = wrap_angle(self._heading + goal - odo.theta)
                if abs(error) > TOLERANCE_RAD:
                    self.hal.command(0.0, turn_rate(error, self.cfg.angular_speed))
                    return Status.RUNNING
            self._legs.pop(0)
            self._start_leg(odo.x, odo.y)
        if self._repeats:
            swept = f", sweeping {self.cfg.sweep_deg:g} deg each way on the way" if "turn" in self._planned else ""
            return self._fail(f"line lost at the same place again and not found {self.cfg.ahead_m:g} m further on{swept}")
        drove_on = f" and drove {self.cfg.ahead_m:g} m on" if "ahead" in self._planned else ""  # off a patch
        return self._fail(f"line lost and not found: backed up to where it was last seen and swept "
                          f"{self.cfg.sweep_deg:g} deg each way{drove_on}")

    @property
    def _reach(self) -> float:
        """How far from the search's heading a sighting still counts (rad): the sweep and a margin."""
        return math.radians(self.cfg.sweep_deg) + REACH_MARGIN_RAD

    def _far_offset(self, sweeping: bool = False) -> float | None:
        """Where tape shows along the image's far edge (FAR_BAND), as in :meth:`_line_offset`, and while
        ``sweeping`` also nearer (SWEEP_BANDS, far to near): read once per frame and held until the next,
        as the line band's sighting is (a camera slower than the tick would otherwise have the robot creep
        on one tick and turn in place on the next)."""
        frame = self.state.frame
        if self._far is None or frame is None:
            return None
        if self._far_seen[0] != frame.seq:
            self._far_seen = (frame.seq, _offset(detect_line(frame.image, self._far), frame.image.shape[1]))
        if self._far_seen[1] is not None or not sweeping:
            return self._far_seen[1]
        if self._between_seen[0] != frame.seq:
            found = (_offset(detect_line(frame.image, band), frame.image.shape[1]) for band in self._sweep_bands)
            self._between_seen = (frame.seq, next((o for o in found if o is not None), None))
        return self._between_seen[1]

    def _line_offset(self) -> float | None:
        """Where the line band shows the tape (see :func:`_offset`)."""
        line, frame = self.state.line, self.state.frame
        if line is None or frame is None:
            return None
        return _offset(line, frame.image.shape[1])

    def _fail(self, reason: str) -> Status:
        self.hal.stop()
        self.state.failure = reason
        self.state.event(self.hal.now(), "search_done", found=False, reason=reason)
        return Status.FAILURE

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID and self.status == Status.RUNNING and self._hal is not None:
            odo = self._hal.odometry()  # cut short by another branch: the next search may go on with it
            self._paused = None if odo is None else (odo.x, odo.y, self._hal.now())
            self._paused_mark = self._state.updates_at_turn if self._state is not None else None
        if self._state is not None:
            self._state.searching = False
        super().terminate(new_status)


def _offset(line: LineObservation, width: int) -> float | None:
    """Where ``line`` shows the tape in an image ``width`` pixels wide, -1 (right edge) .. 1 (left edge),
    or None when it is not in view (or seen across rather than along the robot)."""
    if not line.found or line.position_px is None:
        return None
    half = width / 2.0
    if line.width_px > MAX_WIDTH_SHARE * 2 * half:
        return None
    return max(-1.0, min(1.0, (half - line.position_px) / half))
