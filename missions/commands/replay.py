"""Replay a logged run's perception and localization, with its own or another mission's models.

The robot's motion is what it was: the replay walks the logged ticks and, at every new
camera frame, classifies the colour again, debounces patches, takes the double-check
majority and steps the Bayes filter, exactly as the behaviours do (and, mid-delivery or mid-search, skips
patch tracking, like ``Perceive``). So replaying a log with the mission that made it gives
the logged readings and beliefs back, and replaying it with other models shows what they
would have believed and where they would have delivered.

Two sources: the logged colour readings (every frame's band mean and the floor colour the
classifier tracked), or the logged camera frames themselves (perception from pixels: line
and colour band; needs ``log.frames_hz`` at least the tick rate to see every frame).
"""

from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import py_trees

from behaviours.localize import BayesUpdate
from behaviours.perceive import Perceive
from hal.base import Frame, GroundTruth, Odometry, Pose
from localization.bayes import readings_to_localize
from missions.compiler import compile_mission, new_state
from missions.errors import RunLogError, UsageError
from missions.loader import LoadedMission, load_mission, load_mission_text
from missions.telemetry import channels as ch
from missions.telemetry.reader import LoggedRun, decode_frame, read_log
from perception.calibrated import CalibratedClassifier
from perception.classifiers import make_classifier
from perception.colour import NOTHING, read_colour
from perception.line import detect_line

Status = py_trees.common.Status
#: "auto" replays from frames when they cover at least this share of the frames the robot used.
FRAMES_ENOUGH = 0.9


@dataclass
class PatchReading:
    """One Bayes update: when, what was read, what the filter then believed."""

    index: int
    t: float
    reading: str
    office: int
    probability: float
    true_office: int | None
    delivers: bool = False
    belief: tuple[float, ...] = ()  # p(office) after the update, map order


@dataclass
class ReplayResult:
    run: Path
    mission: str
    models: str  # where the models came from
    source: str  # readings | frames
    frame_coverage: float
    labels: tuple[str, ...]
    colours: tuple[str, ...]
    targets: tuple[int, ...]
    logged: list[PatchReading] = field(default_factory=list)
    replayed: list[PatchReading] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        return {
            "run": str(self.run), "mission": self.mission, "models": self.models, "source": self.source,
            "frame_coverage": round(self.frame_coverage, 3),
            "logged": _outcome(self.logged, self.colours, self.targets),
            "replay": _outcome(self.replayed, self.colours, self.targets),
            "patches": {"logged": [_row(u) for u in self.logged], "replay": [_row(u) for u in self.replayed]},
        }

    def text(self) -> str:
        lab = self.labels
        lines = [f"replay of {self.run} ({self.mission}) with the models of {self.models}, from the logged {self.source}"
                 + (f" ({self.frame_coverage:.0%} of the robot's frames)" if self.source == "frames" else "")]
        lines.append(f"{'#':>3} {'time s':>7} {'true':>5}   {'logged: read -> office (p)':<32} {'replay: read -> office (p)'}")
        for i, (a, b) in enumerate(pair_by_time(self.logged, self.replayed), start=1):
            ref = a or b
            assert ref is not None
            truth = "" if ref.true_office is None else lab[ref.true_office]
            lines.append(f"{i:>3} {ref.t:>7.1f} {truth:>5}   {_cell(a, lab):<32} {_cell(b, lab)}".rstrip())
        simulated = any(u.true_office is not None for u in self.logged + self.replayed)
        for name, ups in (("logged", self.logged), ("replay", self.replayed)):
            o = _outcome(ups, self.colours, self.targets)
            parts = [f"{o['readings']} readings"]
            if o["correct_readings"] is not None:
                parts.append(f"{o['correct_readings']} of the true colour")
            loc = o["offices_to_localize"]
            if simulated:
                parts.append(f"localized after {loc} patches" if loc is not None else "never localized")
            verb = "delivered" if name == "logged" else "would deliver"
            parts.append(f"{verb} to {', '.join(lab[d] for d in o['deliveries']) or 'none'}")
            if o["false_deliveries"] is not None:
                parts.append(f"{o['false_deliveries']} false")
            lines.append(f"{name}: " + "; ".join(parts))
        return "\n".join(lines)


def pair_by_time(a: list[PatchReading], b: list[PatchReading], window_s: float = 1.5
                 ) -> list[tuple[PatchReading | None, PatchReading | None]]:
    """Rows of a side-by-side table: readings less than ``window_s`` apart are the same patch."""
    rows: list[tuple[PatchReading | None, PatchReading | None]] = []
    i = j = 0
    while i < len(a) or j < len(b):
        if i < len(a) and j < len(b) and abs(a[i].t - b[j].t) < window_s:
            rows.append((a[i], b[j]))
            i, j = i + 1, j + 1
        elif j >= len(b) or (i < len(a) and a[i].t < b[j].t):
            rows.append((a[i], None))
            i += 1
        else:
            rows.append((None, b[j]))
            j += 1
    return rows


def _cell(u: PatchReading | None, labels: tuple[str, ...]) -> str:
    if u is None:
        return "-"
    mark = "  deliver" if u.delivers else ""
    return f"{u.reading} -> {labels[u.office]} ({u.probability:.2f}){mark}"


def _row(u: PatchReading) -> dict[str, Any]:
    return {"t": u.t, "reading": u.reading, "office": u.office, "probability": round(u.probability, 4),
            "true_office": u.true_office, "delivers": u.delivers}


def _outcome(updates: list[PatchReading], colours: tuple[str, ...], targets: tuple[int, ...]) -> dict[str, Any]:
    known = [u for u in updates if u.true_office is not None]
    localized = readings_to_localize(None if u.true_office is None else u.probability if u.office == u.true_office
                                     else 0.0 for u in updates)
    deliveries = [u for u in updates if u.delivers]
    return {
        "readings": len(updates),
        "correct_readings": sum(u.reading == colours[u.true_office] for u in known) if known else None,
        "offices_to_localize": localized,
        "deliveries": [u.office for u in deliveries],
        "false_deliveries": sum(u.true_office != u.office or u.true_office not in targets for u in deliveries)
        if known else None,
    }


# ---------------------------------------------------------------------- replay


def replay_run(run: str | Path, models: str | Path | None = None, *, source: str = "auto") -> ReplayResult:
    """Replay the log ``run`` with the models of mission file ``models`` (default: the logged mission)."""
    log = read_log(run, frames=False)  # frames streamed from the file as the replay reaches them
    start = log.start
    if models is None:
        mission = load_mission_text(start["mission_yaml"], f"{log.path}:/run/start.mission_yaml",
                                    base_path=Path(start.get("mission_path") or start["mission_file"]))
        models_from = f"the logged mission ({start['mission_file']})"
    else:
        mission = load_mission(models)
        models_from = str(models)
    if tuple(mission.colours) != tuple(start["colours"]):
        raise UsageError(f"{models_from}: its map ({' '.join(mission.colours)}) is not the logged run's "
                         f"({' '.join(start['colours'])}); replay needs the same offices")
    return replay_log(log, mission, models_from, source=source)


def replay_log(log: LoggedRun, mission: LoadedMission, models_from: str, *, source: str = "auto") -> ReplayResult:
    ticks = log.messages(ch.PERCEPTION)
    poses = log.messages(ch.POSE)
    frames = log.frames()
    used = [p["frame_seq"] for p in ticks if p["new_frame"]]
    coverage = sum(seq in frames for seq in used) / len(used) if used else 0.0
    if source == "auto":
        source = "frames" if coverage >= FRAMES_ENOUGH else "readings"
    if source not in ("frames", "readings"):
        raise UsageError(f"--replay-from: expected auto, frames or readings, got {source!r}")
    if source == "frames" and not frames:
        raise RunLogError(f"{log.path}: the log has no camera frames; replay from the readings, or log frames "
                          "(mission log.frames_hz) in the next run")
    if source == "frames" and coverage < FRAMES_ENOUGH:
        hz = (log.start.get("log") or {}).get("frames_hz")
        tick = log.start.get("tick_hz")
        raise RunLogError(f"{log.path}: its camera frames cover {coverage:.0%} of the frames the robot used "
                          f"(log.frames_hz {hz:g} against {tick:g} Hz ticks), too few to replay from: log the "
                          f"run with `log: {{frames_hz: {tick:g}}}` in the mission, or --replay-from readings"
                          if isinstance(hz, (int, float)) and isinstance(tick, (int, float)) else
                          f"{log.path}: its camera frames cover {coverage:.0%} of the frames the robot used, too "
                          "few to replay from: raise log.frames_hz to the tick rate, or --replay-from readings")
    start = log.start
    result = ReplayResult(log.path, start["mission"], models_from, source, coverage, tuple(start["labels"]),
                          tuple(start["colours"]), tuple(start["targets"]))
    result.logged = _logged_updates(log)
    result.replayed = _Replayer(mission, frames if source == "frames" else None, log).run(ticks, poses)
    return result


def _logged_updates(log: LoggedRun) -> list[PatchReading]:
    out = []
    for i, e in enumerate(log.events("bayes_update"), start=1):
        d = e["data"]
        out.append(PatchReading(i, e["t"], d["reading"], d["office"], d["probability"], d.get("true_office"),
                                belief=tuple(d.get("belief") or ())))
    for e in log.events("delivery_started"):
        match = [u for u in out if abs(u.t - e["t"]) < 1e-6 and u.office == e["data"]["office"]]
        if match:
            match[-1].delivers = True
    return out


class _LogClock:
    """What the replayed leaves may ask of the robot: the logged time, truth and odometry.

    Their commands go nowhere: the motion is the log's, so a replay changes what the robot
    believes and where it would deliver, not where it drove.
    """

    def __init__(self) -> None:
        self.t = 0.0
        self.truth: GroundTruth | None = None
        self.odom: Odometry | None = None
        self.frame: Frame | None = None  # the newest logged camera frame (replay from frames)

    def now(self) -> float:
        return self.t

    def ground_truth(self) -> GroundTruth | None:
        return self.truth

    def odometry(self) -> Odometry | None:
        return self.odom

    def latest_frame(self) -> Frame | None:
        return self.frame

    def command(self, linear: float, angular: float) -> None:
        """Dropped: the logged run already drove."""

    def stop(self) -> None:
        """Dropped: the logged run already drove."""

    def see(self, t: float, pose: dict[str, Any]) -> None:
        self.t = t
        true, odom = pose.get("true"), pose.get("odom")
        self.truth = None if not true else GroundTruth(Pose(true["x"], true["y"], true["theta"]),
                                                       true.get("office_under_camera"), true.get("distance_m", 0.0))
        self.odom = None if not odom else Odometry(odom["x"], odom["y"], odom["theta"], t)


def _read_patch_branch(root: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
    """The mission tree's branch that reads a patch and updates the filter (the parent of BayesUpdate)."""
    for node in root.iterate():
        if isinstance(node, BayesUpdate) and node.parent is not None:
            return node.parent
    raise UsageError("the mission's tree has no Bayes update to replay")


class _Replayer:
    """Perception, then the mission's own patch-reading branch (double-check, Bayes update), per logged tick.

    Perceive's part is redone here (it needs a live camera): from the logged readings, classify
    each frame's band mean with the floor colour the classifier tracked, gated by the logged
    patch detector's verdict; from the logged frames, the mission's own Perceive over the
    pixels. Either way patches are debounced unless the logged robot was delivering, searching
    or lifted. The branch is the compiled mission's, ticked on the clock the logged tree read
    (full precision: a double-check's time test must fall on the same tick), whenever the
    logged tree ticked it (its /bt/snapshot status), so a reading the run took is taken at the
    same tick, never cut off by the delivery it started and read again after the turn. A
    delivery it starts is counted at once (the log holds the motion).
    """

    def __init__(self, mission: LoadedMission, frames: dict[int, dict[str, Any]] | None,
                 log: LoggedRun | None = None) -> None:
        self.spec = mission.spec
        self.frames = frames
        self.classifier = make_classifier(mission.colour_spec)
        self.state = new_state(mission)
        self.clock = _LogClock()
        root = compile_mission(mission).root
        self.branch = _read_patch_branch(root)
        for node in self.branch.iterate():
            node.setup(hal=self.clock, state=self.state)
        self.perceive: Perceive | None = None
        if frames is not None:
            self.perceive = next((n for n in root.iterate() if isinstance(n, Perceive)), None)
            if self.perceive is not None:
                self.perceive.setup(hal=self.clock, state=self.state)
        self.branch_ticked = _branch_ticked(log, self.branch.name) if log is not None else None

    def run(self, ticks: list[dict[str, Any]], poses: list[dict[str, Any]]) -> list[PatchReading]:
        state = self.state
        paused_before = False  # delivering, searching or lifted before this tick: Perceive then tracks no patches
        floor_before: list[float] | None = None
        tracks_floor = hasattr(self.classifier, "floor_seen") and bool(getattr(self.spec.colours, "track_floor", False))
        delivered_at: list[float] = []
        run_time: dict[float, float] = {}  # the clock the tree read -> the run's time, as logged
        for i, tick in enumerate(ticks):
            clock = float(tick.get("clock", tick["t"]))
            run_time[clock] = tick["t"]
            self.clock.see(clock, poses[i] if i < len(poses) else {})
            odo = self.clock.odometry()
            if odo is not None:  # the distance driven, as Perceive keeps it on every tick
                state.odometer.observe(odo.x, odo.y, odo.theta, odo.stamp)
            if self.perceive is not None:
                self._perceive_frame(tick, paused_before)
            else:
                colour = None
                if tick["new_frame"]:
                    if self.frames is None:
                        if tracks_floor and floor_before is not None:
                            self.classifier.floor_seen = np.array(floor_before, dtype=float)
                        colour = self._classify_reading(tick)
                    else:
                        colour = self._classify_frame(tick)
                state.new_frame = colour is not None
                if colour is not None:
                    state.colour = colour
                    if not paused_before:
                        state.tracker.observe(colour)
            ticked = (not paused_before) if self.branch_ticked is None else self.branch_ticked(tick["t"])
            if ticked:
                self.branch.tick_once()
            elif self.branch.status == Status.RUNNING:
                self.branch.stop(Status.INVALID)  # pre-empted by the delivery or search, as in the tree
            done = state.finish_delivery(clock)  # a delivery the replayed models would make here
            if done is not None:
                delivered_at.append(done.time)
            paused_before = bool(tick.get("delivering") or tick.get("searching") or tick.get("lifted"))
            if tick.get("searching"):  # as SearchLine marks it: the distance to the next reading is less sure
                state.searched = True
            if tick.get("floor_seen") is not None:
                floor_before = tick["floor_seen"]
        return [PatchReading(u.index, run_time.get(u.time, u.time), u.reading, u.office, u.probability, u.true_office,
                             delivers=any(abs(u.time - d) < 1e-9 for d in delivered_at),
                             belief=tuple(float(p) for p in u.belief)) for u in state.updates]

    def _perceive_frame(self, tick: dict[str, Any], paused_before: bool) -> None:
        """The mission's Perceive on the logged frame (none logged: as if no new frame came)."""
        assert self.perceive is not None and self.frames is not None
        frame = self.frames.get(tick["frame_seq"]) if tick["new_frame"] else None
        if frame is not None:
            self.clock.frame = Frame(_decode(frame), float(tick["clock"]) - float(tick.get("frame_age_s") or 0.0)
                                     if "clock" in tick else float(frame["t"]), int(frame["seq"]))
        state = self.state
        lifted = state.lifted
        state.lifted = lifted or paused_before  # Perceive tracks no patches then, as the logged robot did not
        try:
            self.perceive.update()
        finally:
            state.lifted = lifted

    def _classify_reading(self, tick: dict[str, Any]) -> str | None:
        if tick.get("rgb") is None:
            return None
        rgb = np.array(tick["rgb"], dtype=float)
        patch = tick.get("patch")  # None: a log from before the patch detector
        if isinstance(self.classifier, CalibratedClassifier):
            colour = self.classifier.classify_detail(rgb, on_patch=bool(patch)).colour
        else:
            colour = self.classifier.classify_detail(rgb).colour
        return colour if patch is None or patch else NOTHING  # the classifier only names a patch's colour

    def _classify_frame(self, tick: dict[str, Any]) -> str | None:
        assert self.frames is not None
        frame = self.frames.get(tick["frame_seq"])
        if frame is None:
            return None  # not logged: as if no new frame came
        image = _decode(frame)
        perception = self.spec.perception
        line = detect_line(image, perception.line)
        colour = self.classifier.classify_detail(read_colour(image, perception.colour)).colour
        if colour == NOTHING and line.found and not self.state.tracker.on_patch:
            self.classifier.adapt(image, perception.colour, perception.line, line)  # follow the light, as Perceive
        return colour


def _decode(frame: dict[str, Any]) -> np.ndarray:
    """A logged JPEG camera frame as the RGB image perception reads (refused above the pixel budget)."""
    return decode_frame(frame, "the run log")


def _branch_ticked(log: LoggedRun, name: str) -> Any:
    """``ticked(t)``: whether the logged tree ticked its node ``name`` on the tick at ``t`` (None: cannot tell).

    A selector stops (INVALID, '-') the children below the one that ran, so a snapshot status
    other than '-' is a tick; a snapshot holds until the next one.
    """
    tree = log.one(ch.TREE)
    snapshots = log.messages(ch.SNAPSHOT)
    ids = [n["id"] for n in (tree or {}).get("nodes", []) if n.get("name") == name]
    if len(ids) != 1 or not snapshots:
        return None
    node = ids[0]
    times = [s["t"] for s in snapshots]
    ticked = [len(s["status"]) > node and s["status"][node] != "-" for s in snapshots]

    def at(t: float) -> bool:
        k = bisect.bisect_right(times, t) - 1
        return ticked[k] if k >= 0 else False

    return at
