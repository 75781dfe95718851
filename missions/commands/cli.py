"""Command line: ``run-mission`` and ``mission``. The one composition root.

Backends come from hal's table by name (hal/backends.py, through missions/backends.py);
everything below gets the backend passed in. There is no silent fallback from the robot to the simulator.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import sys
from typing import Any, NoReturn, Sequence

from behaviours.state import MissionState
from hal.base import Backend
from hal.errors import one_line
from localization.map_limits import readings_to_localize_at_best
from missions.backends import backend_entry, open_backend
from missions.commands.status_line import StatusLine
from missions.errors import (
    HANDLED,
    CameraError,
    CommunicationError,
    DeviceError,
    UsageError,
)
from missions.loader import LoadedMission, load_mission
from missions.runner import Interrupted, RunResult, run_mission

# ------------------------------------------------------------------- backends


def make_backend(mission: LoadedMission, *, force_sim: bool, seed: int, realtime: bool,
                 port: str | None = None, camera: str | None = None) -> Backend:
    """The backend the mission names (or the simulator with --sim), from hal's backend table.

    ``port`` and ``camera`` override ``robot.port`` and ``robot.camera.source`` (real robots).
    """
    return open_backend(mission, name="sim" if force_sim else None, seed=seed, realtime=realtime,
                        port=port, camera=camera)


# -------------------------------------------------------------------- progress


class Progress:
    """Human progress lines on stderr: one per patch, delivery and guard event."""

    def __init__(self, mission: LoadedMission, stream: Any = None, enabled: bool = True,
                 status: StatusLine | None = None, warnings: tuple[str, ...] = ()) -> None:
        self.mission = mission
        self.stream = stream if stream is not None else sys.stderr  # today's stderr, not the one at import
        self.enabled = enabled
        self.status = status  # the live line on a terminal (None when stderr is not one)
        # said once the run is under way (first tick, --quiet or not), so a robot that fails to
        # start is still one error line
        self.warnings = list(warnings)
        self._seen = 0

    def __call__(self, state: MissionState, t: float) -> None:
        for warning in self.warnings:
            print(f"run-mission: warning: {warning}", file=self.stream)
        self.warnings.clear()
        if not self.enabled:
            return
        for when, kind, data in state.events[self._seen:]:
            line = self._describe(kind, data)
            if line:
                if self.status is not None:
                    self.status.clear()
                print(f"[{when:7.1f} s] {line}", file=self.stream)
        self._seen = len(state.events)
        if self.status is not None:
            self.status.update(state, t)

    def close(self) -> None:
        if self.status is not None:
            self.status.clear()

    def _describe(self, kind: str, data: dict[str, Any]) -> str | None:
        labels = self.mission.labels
        truth = data.get("true_office")
        true_text = "" if truth is None else f"  [true office {labels[truth]}]"
        if kind == "bayes_update":
            return (f"read {data['reading']:<7} -> office {labels[data['office']]} "
                    f"p={data['probability']:.2f}{true_text}")
        if kind == "delivery_started":
            return f"delivering to office {labels[data['office']]} (confidence {data['confidence']:.2f}){true_text}"
        if kind == "delivery_finished":
            return f"delivered to office {labels[data['office']]}"
        if kind == "task_started":
            return (f"{data.get('task_kind')} at office {labels[data['office']]} (task {data['task'] + 1}, "
                    f"confidence {data['confidence']:.2f}){true_text}")
        if kind == "task_finished":
            what = "stopped" if data.get("task_kind") == "return" else f"{data.get('task_kind')} done"
            return f"{what} at office {labels[data['office']]}"
        if kind == "task_state" and data.get("state") in ("retriable", "failed"):
            return f"task {data['task'] + 1} {data['state']} (attempt {data.get('attempt')})"
        if kind == "guard_triggered":
            return "camera frames stale: robot stopped"
        if kind == "guard_cleared":
            return "camera frames back: resuming"
        if kind == "line_lost":
            return "line lost"
        if kind == "relocalize":
            return f"read {data['reading']}, which the belief said was very unlikely: re-localizing"
        if kind == "wrong_way_round":
            return (f"the last {data['readings']} colours came in reverse order: driving the loop the wrong way round, "
                    f"turning round at office {labels[data['office']]}{true_text}")
        if kind == "turned_round":
            return f"turned round ({data['turned_deg']:.0f} deg); deliveries wait for fresh readings"
        if kind == "search_started":
            return "searching for the line: " + ", ".join(data.get("legs", []))
        if kind == "search_done":
            return "line found again" if data.get("found") else f"search failed: {data.get('reason', '')}"
        if kind == "frames_rejected":
            return f"camera frames {data.get('reason', '')}: ignored"
        return None


# ------------------------------------------------------------------ run-mission


class _Parser(argparse.ArgumentParser):
    """argparse, with an argument's control characters escaped so its error stays one line."""

    def error(self, message: str) -> NoReturn:
        super().error(one_line(message))


def _parser_run() -> argparse.ArgumentParser:
    p = _Parser(prog="run-mission", description="Run a delivery mission from a YAML file.")
    p.add_argument("mission", nargs="?", help="mission YAML file, e.g. missions/lab.yaml")
    p.add_argument("--sim", action="store_true", help="run on the simulator whatever robot.backend says")
    p.add_argument("--seed", type=_seed, default=1, help="simulator random seed (default 1)")
    p.add_argument("--max-time", type=_positive, default=None, metavar="S",
                   help="end the run after S seconds on the backend's clock (simulated seconds in the simulator)")
    p.add_argument("--realtime", action="store_true", help="pace the simulator to wall-clock time")
    p.add_argument("--json", action="store_true", help="print the run summary as one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    p.add_argument("--port", metavar="DEV", help="real robot: serial port of the OpenCR or U2D2 (overrides robot.port)")
    p.add_argument("--camera", metavar="SRC",
                   help="real robot: camera index, /dev/videoN, GStreamer pipeline, video file or image folder "
                        "(overrides robot.camera.source)")
    p.add_argument("--log", default=None, metavar="DIR",
                   help="write the run log (MCAP) into DIR, or to DIR itself if it ends in .mcap "
                        f"(default: ${LOG_DIR_ENV} if set, else ./runs)")
    p.add_argument("--no-log", action="store_true", help="write no run log")
    p.add_argument("--live", metavar="[HOST:]PORT",
                   help="serve the run live over the Foxglove WebSocket protocol (localhost unless HOST is given; "
                        "0.0.0.0:PORT serves every interface; port 0 picks a free one). Needs foxglove-sdk")
    p.add_argument("--replay", metavar="RUN",
                   help="do not drive: re-run perception and localization over the run log RUN (an .mcap file, or "
                        "a folder: its newest log), with the models of the mission given (default: the logged one)")
    p.add_argument("--mission", dest="replay_mission", metavar="OTHER.yaml",
                   help="with --replay: the mission whose perception and localization models to replay with")
    p.add_argument("--replay-from", choices=["auto", "frames", "readings"], default="auto",
                   help="with --replay: the logged camera frames, the logged colour readings, or frames if they "
                        "cover the run (default auto)")
    return p


def _seed(text: str) -> int:
    """A simulator seed: numpy's seed sequences take non-negative integers only."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a seed of 0 or more, got {text!r}")
    return value


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {text!r}") from None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a positive number of seconds, got {text!r}")
    return value


def _raise_interrupted(signum: int, frame: Any) -> None:
    raise Interrupted(signal.Signals(signum).name)


#: Where run logs go without --log (tests set it to a temporary folder: never the user's ./runs).
LOG_DIR_ENV = "MISSION_RUNNER_LOG_DIR"

#: The simulator's time limit (simulated seconds) for a mission with no stop_when.time_s run without
#: --max-time: a map that can never localize would otherwise run for ever (issue 14 item 9).
SIM_DEFAULT_MAX_TIME_S = 20 * 60.0


def _time_limit(args: argparse.Namespace, mission: LoadedMission) -> tuple[float | None, str | None]:
    """The run's --max-time, or the simulator's default limit and the reason the summary gives for it."""
    simulated = args.sim or mission.spec.robot.backend == "sim"
    if args.max_time is not None or not simulated or mission.spec.stop_when.time_s is not None:
        return args.max_time, None
    limit = SIM_DEFAULT_MAX_TIME_S
    return limit, (f"the simulator's default time limit of {limit:g} simulated s reached (the mission has no "
                   "stop_when.time_s; set one, or give --max-time)")


def run_mission_main(argv: Sequence[str] | None = None) -> int:
    parser = _parser_run()
    args = parser.parse_args(argv)
    if args.replay is not None:
        return _replay(args)
    if args.mission is None:
        parser.error("a mission file is required (or --replay RUN)")
    if args.replay_mission is not None:
        parser.error("--mission OTHER.yaml goes with --replay RUN; to run a mission, give its file first")
    for option, value in (("--port", args.port), ("--camera", args.camera)):
        if value is not None and args.sim:
            print(f"run-mission: warning: {option} is for a real robot; ignored with --sim", file=sys.stderr)
    previous = signal.signal(signal.SIGTERM, _raise_interrupted)
    # Ctrl-C must stop the robot even when the launcher ignored SIGINT (a shell's background job).
    previous_int = signal.signal(signal.SIGINT, signal.default_int_handler)
    run_log = None
    live_server = None
    backend: Backend | None = None
    try:
        mission = load_mission(args.mission)
        from missions.compiler import compile_mission, on_the_robot

        simulated = args.sim or backend_entry(mission).simulated
        warnings: tuple[str, ...] = ()
        if not simulated:
            mission, warning = on_the_robot(mission)
            warnings = (warning,) if warning else ()
        compiled = compile_mission(mission)
        backend = make_backend(mission, force_sim=args.sim, seed=args.seed, realtime=args.realtime,
                               port=args.port, camera=args.camera)
        live = None if args.quiet or not sys.stderr.isatty() else StatusLine(
            mission.labels, sys.stderr, simulated=simulated)
        progress = Progress(mission, enabled=not args.quiet, status=live, warnings=warnings)
        live_server = _start_live(args, mission)
        run_log = _open_run_log(args, mission, compiled, backend, argv, live_server)
        with run_log if run_log is not None else contextlib.nullcontext():
            max_time, max_time_reason = _time_limit(args, mission)
            try:
                result = run_mission(compiled, backend, max_time_s=max_time, max_time_reason=max_time_reason,
                                     on_tick=progress if run_log is None else _each_tick(progress, run_log.tick))
            finally:
                progress.close()
            if max_time_reason is not None:  # the summary names the limit it ran under
                result.extra["time_limit_s"] = max_time
                result.extra["time_limit"] = "simulator default (no stop_when.time_s, no --max-time)"
            if run_log is not None:
                result.extra["log"] = str(run_log.path)
                run_log.close(result.summary())
    except (CameraError, CommunicationError, DeviceError) as exc:  # from a real robot's devices
        problems = [exc, *getattr(exc, "also", [])]  # every problem found (a bad port and no camera)
        for i, problem in enumerate(problems):
            hint = _no_robot_hint(mission, backend) if i == len(problems) - 1 else ""
            print(f"run-mission: error: {problem}{hint}", file=sys.stderr)
        _print_log_path(run_log)
        return exc.exit_code
    except HANDLED as exc:
        print(f"run-mission: error: {exc}", file=sys.stderr)
        _print_log_path(run_log)
        return exc.exit_code
    except (KeyboardInterrupt, Interrupted):
        print("run-mission: interrupted", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
        signal.signal(signal.SIGINT, previous_int)
        if live_server is not None:
            live_server.close()
    _report(result, args.json)
    if run_log is not None and not args.quiet:
        print(f"run log: {run_log.path} (figures: mission report {run_log.path})", file=sys.stderr)
    return result.exit_code


def _print_log_path(run_log: Any) -> None:
    """A run that failed once its log was open (a robot that did not start) still has a log: say where."""
    if run_log is not None:
        print(f"run log: {run_log.path}", file=sys.stderr)


def _no_robot_hint(mission: LoadedMission, backend: Backend | None) -> str:
    """When the robot never came up: say that this mission drives a real one, and how not to."""
    if backend is not None and getattr(backend, "ran", False):
        return ""
    how_not = "; add --sim to run on the simulator" if mission.spec.sim is not None else ""  # robot-only: no sim:
    return (f" ({mission.where('robot', 'backend')}: robot.backend is '{mission.spec.robot.backend}', "
            f"a real robot{how_not})")


def _report(result: RunResult, as_json: bool) -> None:
    summary = result.summary()
    if as_json:
        print(json.dumps(summary))
    delivered = ", ".join(summary["delivered_labels"]) or "none"
    print(f"{result.outcome}: {result.reason}; delivered to {delivered} "
          f"in {result.sim_time_s:.1f} s ({result.ticks} ticks, {result.wall_time_s:.1f} s wall)", file=sys.stderr)


def _start_live(args: argparse.Namespace, mission: LoadedMission) -> Any:
    """The Foxglove WebSocket server of ``--live`` (None without it); says where it listens."""
    if args.live is None:
        return None
    from missions.telemetry.live import LiveServer, parse_address

    address = parse_address(args.live)
    if args.no_log:
        raise UsageError("--live serves the run log's messages: drop --no-log")
    server = LiveServer(address, name=f"mission-runner: {mission.spec.name}")
    print(f"run-mission: {server.listening_line()}", file=sys.stderr, flush=True)
    return server


def _open_run_log(args: argparse.Namespace, mission: LoadedMission, compiled: Any, backend: Backend,
                  argv: Sequence[str] | None, live: Any = None) -> Any:
    """The run log for this run (see missions/telemetry), or None with --no-log."""
    if args.no_log:
        return None
    from missions.telemetry.paths import new_log_path
    from missions.telemetry.world import world_sketch
    from missions.telemetry.writer import RunLog

    name = "sim" if args.sim else mission.spec.robot.backend
    seed = args.seed if name == "sim" else None
    world = getattr(backend, "world", None)  # the simulator's floor, for the trajectory figure
    folder = args.log or os.environ.get(LOG_DIR_ENV) or "runs"
    return RunLog(new_log_path(folder, args.mission, name, seed), compiled, backend, backend=name, seed=seed,
                  argv=list(sys.argv[1:] if argv is None else argv),
                  world=world_sketch(world) if world is not None else None, live=live)


def _each_tick(*observers: Any) -> Any:
    def on_tick(state: MissionState, t: float) -> None:
        for observer in observers:
            observer(state, t)
    return on_tick


def _replay(args: argparse.Namespace) -> int:
    """run-mission --replay RUN [--mission OTHER.yaml]: no driving; print the comparison."""
    from missions.commands.replay import replay_run

    if args.mission and args.replay_mission:
        print("run-mission: error: give the replay's mission once (as MISSION or --mission), not both", file=sys.stderr)
        return 2
    try:
        result = replay_run(args.replay, args.replay_mission or args.mission, source=args.replay_from)
    except HANDLED as exc:
        print(f"run-mission: error: {exc}", file=sys.stderr)
        return exc.exit_code
    print(json.dumps(result.summary()) if args.json else result.text())
    return 0


# ---------------------------------------------------------------------- mission


def _parser_tools() -> argparse.ArgumentParser:
    p = _Parser(prog="mission", description="Mission file tools.")
    sub = p.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="validate mission files (exit 0 if all are valid, 2 otherwise)")
    check.add_argument("files", nargs="+")
    show = sub.add_parser("show", help="print the compiled behaviour tree")
    show.add_argument("file")
    view = show.add_mutually_exclusive_group()
    view.add_argument("--dot", dest="view", action="store_const", const="dot", help="as Graphviz dot text")
    view.add_argument("--svg", dest="view", action="store_const", const="svg", help="as an SVG picture (no Graphviz needed)")
    view.add_argument("--xml", dest="view", action="store_const", const="xml",
                      help="as BehaviorTree.CPP v4 XML (opens in Groot2)")
    report = sub.add_parser("report", help="figures (PNG) and a text summary from a run log")
    report.add_argument("run", help="a run log (.mcap), or a folder of them (the newest is used)")
    report.add_argument("--out", metavar="DIR", help="where to write them (default: beside the log, RUN-report/)")
    schema = sub.add_parser("schema", help="print the JSON Schema of mission files (editor completion and checks)")
    schema.add_argument("--out", metavar="FILE", help="write it to FILE instead of stdout")
    doctor = sub.add_parser("doctor", help="check the robot's hardware before a run (exit 0 if ready, 1 if not, "
                            "2 if there is nothing to check: robot.backend sim)")
    doctor.add_argument("file", help="the mission to run (its robot section names the devices)")
    doctor.add_argument("--port", metavar="DEV", help="serial port (overrides robot.port)")
    doctor.add_argument("--camera", metavar="SRC", help="camera source (overrides robot.camera.source)")
    calibrate = sub.add_parser("calibrate", help="learn the colours from one lap and write the calibration file "
                               "(exit 0; 1 if the lap fails or does not match the map)")
    calibrate.add_argument("file", help="the mission (its map says which colours come in which order)")
    calibrate.add_argument("--sim", action="store_true", help="drive the lap in the simulator, whatever robot.backend says")
    calibrate.add_argument("--seed", type=_seed, default=1, help="simulator random seed (default 1)")
    calibrate.add_argument("--from", dest="recording", metavar="RUN_OR_VIDEO",
                           help="read a recorded lap (a run log .mcap with camera frames, a video file or a folder "
                           "of images) instead of driving one")
    calibrate.add_argument("--out", metavar="FILE",
                           help="where to write it (default: the file colours.file names, else calibration/NAME.yaml)")
    from missions.commands.sweep import add_parser as add_sweep

    add_sweep(sub, _positive)
    return p


def mission_main(argv: Sequence[str] | None = None) -> int:
    args = _parser_tools().parse_args(argv)
    try:
        if args.command == "check":
            return _check(args.files)
        if args.command == "show":
            return _show(args.file, args.view)
        if args.command == "report":
            return _report_run(args.run, args.out)
        if args.command == "schema":
            return _schema(args.out)
        if args.command == "doctor":
            return _doctor(args.file, args.port, args.camera)
        if args.command == "calibrate":
            return _calibrate(args.file, args.sim, args.seed, args.recording, args.out)
        if args.command == "sweep":
            from missions.commands.sweep import sweep_main

            return sweep_main(args)
    except HANDLED as exc:
        print(f"mission: error: {exc}", file=sys.stderr)
        return exc.exit_code
    raise UsageError(f"unknown command {args.command}")


def _calibrate(file: str, sim: bool, seed: int, recording: str | None, out: str | None) -> int:
    """mission calibrate: one lap (driven here, or a recording) -> the calibration file; a report on stdout."""
    from pathlib import Path

    from missions.commands import calibrate as cal
    from missions.commands.calibrate import describe_lighting

    mission = load_mission(file, calibration_required=False)
    lap = None  # the lap driven: its odometry gives the patch spacing (none from a recording)
    if recording is not None:
        frames = cal.read_recording(mission, Path(recording))
        source = {"kind": "recording", "mission": file, "path": recording}
    else:
        backend = make_backend(mission, force_sim=sim, seed=seed, realtime=False)
        previous = signal.signal(signal.SIGTERM, _raise_interrupted)
        try:
            frames, lap = cal.drive_lap(mission, backend)
        except (KeyboardInterrupt, Interrupted):
            print("mission: calibration interrupted (robot stopped); nothing written", file=sys.stderr)
            return 130
        finally:
            signal.signal(signal.SIGTERM, previous)
        if sim or mission.spec.robot.backend == "sim":
            source = {"kind": "sim", "mission": file, "seed": seed, "lighting": describe_lighting(mission.spec.sim.lighting)}
        else:
            source = {"kind": "robot", "mission": file, "backend": mission.spec.robot.backend}
    result = cal.save(mission, cal.fit(mission, frames), source, Path(out) if out else None, lap=lap)
    print("\n".join(cal.report(result)))
    if result.tracked:  # a shipped file changed: said where it is seen even with stdout elsewhere
        print(f"mission: warning: {result.path}: rewrote a file git tracks (`git checkout -- {result.path}` restores it)",
              file=sys.stderr)
    return 0


def _doctor(file: str, port: str | None, camera: str | None) -> int:
    """mission doctor: the hardware report on stdout; exit 0 when ready, 1 with problems."""
    from hal.real.capture import resolve_source
    from missions.commands.doctor import run_doctor

    mission = load_mission(file)
    source = camera if camera is not None else resolve_source(mission.spec.robot.camera.source, mission.base_dir)
    report = run_doctor(mission, port=port, camera=source)
    print(report.render())
    return report.exit_code


def _check(files: list[str]) -> int:
    """mission check: everything run-mission would refuse (the file, its tree, its simulated world, the
    backend's capabilities), every error of a file on its own line; and what the map allows."""
    status = 0
    for file in files:
        try:
            m = check_mission(file)
        except HANDLED as exc:
            for problem in [exc, *getattr(exc, "also", [])]:
                print(f"mission: error: {problem}", file=sys.stderr)
            status = max(status, exc.exit_code)
            continue
        best = readings_to_localize_at_best(m.colours)
        if best is None:
            print(f"mission: warning: {file}: map.offices: the colour sequence repeats under rotation, so no number "
                  "of readings tells its offices apart: the robot can never localize (give the map a colour order "
                  "that does not repeat)", file=sys.stderr)
        what = (f"targets {', '.join(m.labels[t] for t in m.targets)}" if not m.tasks_ordered
                else f"{len(m.tasks)} tasks")
        limit = "never localizes" if best is None else f"localizes after {best} reading{'s' if best > 1 else ''} at best"
        print(f"{file}: ok ({m.n_offices} offices, {what}; {limit})")
    return status


def check_mission(file: str) -> LoadedMission:
    """Load ``file`` and build what a run builds from it: the tree, and the simulated world."""
    from missions.backends import sim_world
    from missions.compiler import compile_mission

    mission = load_mission(file)
    compile_mission(mission)
    if mission.spec.sim is not None:
        sim_world(mission)
    return mission


def _show(file: str, view: str | None = None) -> int:
    import py_trees

    from missions.compiler import compile_mission

    compiled = compile_mission(load_mission(file))
    if view is not None:
        from missions import treeviews

        if view == "dot":
            sys.stdout.write(treeviews.to_dot(compiled.root))
        elif view == "svg":
            sys.stdout.write(treeviews.to_svg(compiled.root))
        else:
            sys.stdout.write(treeviews.to_btcpp_xml(compiled.root, source=f"mission show --xml {file}"))
        return 0
    print(py_trees.display.unicode_tree(compiled.root))
    return 0


def _report_run(run: str, out: str | None) -> int:
    from missions.commands.report import make_report

    report = make_report(run, out)
    print(report.summary, flush=True)
    for path in report.files:
        print(f"wrote {path}", file=sys.stderr)
    if report.warning is not None:
        print(f"mission: warning: {report.warning}", file=sys.stderr)
    return 0


def _schema(out: str | None) -> int:
    from missions.json_schema import mission_json_schema

    text = json.dumps(mission_json_schema(), indent=2) + "\n"
    if out is None:
        sys.stdout.write(text)
        return 0
    try:
        with open(out, "w", encoding="utf-8") as f:
            f.write(text)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write the schema ({exc.strerror or exc})") from None
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":  # pragma: no cover
    # the run-mission script starts in missions/commands/entry.py (signals before these imports); this is for
    # `python -m missions.commands.cli`, which has already imported everything
    sys.exit(run_mission_main())
