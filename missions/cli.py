"""Command line: ``run-mission`` and ``mission``. The one composition root.

This is the only module that picks and constructs a concrete backend; everything below it
gets the backend passed in. There is no silent fallback from the robot to the simulator.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from typing import Any, Sequence

from behaviours.state import MissionState
from hal.base import Backend
from missions.errors import BackendNotAvailable, MissionRunnerError, UsageError
from missions.loader import LoadedMission, load_mission
from missions.runner import Interrupted, RunResult, run_mission


# ------------------------------------------------------------------- backends


def make_backend(mission: LoadedMission, *, force_sim: bool, seed: int, realtime: bool) -> Backend:
    """Construct the backend the mission names (or the simulator with --sim)."""
    name = "sim" if force_sim else mission.spec.robot.backend
    if name == "sim":
        from hal.sim.backend import SimBackend
        from hal.sim.worlds import build_world

        spec = mission.spec
        world = build_world(list(mission.colours), mission.start_before, spec.sim, mission.base_dir,
                            mission_file=mission.where("sim", "world"))
        return SimBackend(world, spec.sim, seed=seed, realtime=realtime)
    raise BackendNotAvailable(
        f"{mission.where('robot', 'backend')}: robot.backend: the '{name}' backend is not in this build yet; "
        "run with --sim to use the simulator"
    )


# -------------------------------------------------------------------- progress


class Progress:
    """Human progress lines on stderr: one per patch, delivery and guard event."""

    def __init__(self, mission: LoadedMission, stream: Any = sys.stderr, enabled: bool = True) -> None:
        self.mission = mission
        self.stream = stream
        self.enabled = enabled
        self._seen = 0

    def __call__(self, state: MissionState, t: float) -> None:
        if not self.enabled:
            return
        for when, kind, data in state.events[self._seen:]:
            line = self._describe(kind, data)
            if line:
                print(f"[{when:7.1f} s] {line}", file=self.stream)
        self._seen = len(state.events)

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
        if kind == "guard_triggered":
            return "camera frames stale: robot stopped"
        if kind == "guard_cleared":
            return "camera frames back: resuming"
        if kind == "line_lost":
            return "line lost"
        return None


# ------------------------------------------------------------------ run-mission


def _parser_run() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="run-mission", description="Run a delivery mission from a YAML file.")
    p.add_argument("mission", help="mission YAML file, e.g. missions/lab.yaml")
    p.add_argument("--sim", action="store_true", help="run on the simulator whatever robot.backend says")
    p.add_argument("--seed", type=int, default=1, help="simulator random seed (default 1)")
    p.add_argument("--max-time", type=_positive, default=None, metavar="S",
                   help="end the run after S seconds on the backend's clock (simulated seconds in the simulator)")
    p.add_argument("--realtime", action="store_true", help="pace the simulator to wall-clock time")
    p.add_argument("--json", action="store_true", help="print the run summary as one JSON object on stdout")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")
    return p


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


def run_mission_main(argv: Sequence[str] | None = None) -> int:
    args = _parser_run().parse_args(argv)
    previous = signal.signal(signal.SIGTERM, _raise_interrupted)
    try:
        mission = load_mission(args.mission)
        from missions.compiler import compile_mission

        compiled = compile_mission(mission)
        backend = make_backend(mission, force_sim=args.sim, seed=args.seed, realtime=args.realtime)
        progress = Progress(mission, enabled=not args.quiet)
        result = run_mission(compiled, backend, max_time_s=args.max_time, on_tick=progress)
    except MissionRunnerError as exc:
        print(f"run-mission: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except (KeyboardInterrupt, Interrupted):
        print("run-mission: interrupted", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    _report(result, args.json)
    return result.exit_code


def _report(result: RunResult, as_json: bool) -> None:
    summary = result.summary()
    if as_json:
        print(json.dumps(summary))
    delivered = ", ".join(str(o) for o in summary["delivered"]) or "none"
    print(f"{result.outcome}: {result.reason}; delivered to {delivered} "
          f"in {result.sim_time_s:.1f} s ({result.ticks} ticks, {result.wall_time_s:.1f} s wall)", file=sys.stderr)


# ---------------------------------------------------------------------- mission


def _parser_tools() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="mission", description="Mission file tools.")
    sub = p.add_subparsers(dest="command", required=True)
    check = sub.add_parser("check", help="validate mission files (exit 0 if all are valid, 2 otherwise)")
    check.add_argument("files", nargs="+")
    show = sub.add_parser("show", help="print the compiled behaviour tree")
    show.add_argument("file")
    return p


def mission_main(argv: Sequence[str] | None = None) -> int:
    args = _parser_tools().parse_args(argv)
    try:
        if args.command == "check":
            return _check(args.files)
        if args.command == "show":
            return _show(args.file)
    except MissionRunnerError as exc:
        print(f"mission: error: {exc}", file=sys.stderr)
        return exc.exit_code
    raise UsageError(f"unknown command {args.command}")


def _check(files: list[str]) -> int:
    status = 0
    for file in files:
        try:
            m = load_mission(file)
        except MissionRunnerError as exc:
            print(f"mission: error: {exc}", file=sys.stderr)
            status = max(status, exc.exit_code)
            continue
        print(f"{file}: ok ({m.n_offices} offices, targets {', '.join(m.labels[t] for t in m.targets)})")
    return status


def _show(file: str) -> int:
    import py_trees

    from missions.compiler import compile_mission

    compiled = compile_mission(load_mission(file))
    print(py_trees.display.unicode_tree(compiled.root))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(run_mission_main())
