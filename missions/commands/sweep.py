"""``mission sweep MISSION``: the same mission over many seeds, start offices, lights and settings.

Every combination of the swept values (a grid) is one mission, checked up front by loading it
(a bad ``--set`` path or value is a located error naming that ``--set``); every (combination,
seed) is one simulated run, in worker processes (``--workers``, default every core) or on a Ray
cluster (``--ray ADDRESS``, the optional extra ``cluster``). Each run gives one row: the swept
values and the run summary's fields (what ``run-mission --json`` prints). A run in a sweep is the
same run as ``run-mission MISSION --sim --seed N --no-log`` with the same settings.

:func:`run_one` is the run itself. The benchmark suite (benchmarks/run.py) runs on the same
machinery: its runs are :class:`Task` lists (a task may name its own ``runner``, a measurement
on the same run) given to :func:`execute`.
"""

from __future__ import annotations

import contextlib
import copy
import csv
import functools
import importlib
import itertools
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from missions.errors import HANDLED, MissingExtra, MissionError, UsageError
from missions.loader import LoadedMission, load_mission_text, read_mission_text

#: Thread pools of the numeric libraries, one thread each in a worker: the parallelism is the runs.
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS")

# ------------------------------------------------------------------ one run


def run_one(mission: LoadedMission, seed: int, *, world: Any = None, max_time_s: float | None = None) -> dict[str, Any]:
    """One simulated run of ``mission`` with ``seed``: the run summary, plus what a sweep counts.

    ``world`` is the mission's simulated world if already built (it depends on the mission only, not
    on the seed, so runs of one mission can share it). The extra fields: ``exact`` (completed, every
    delivery at its true target, none missed), ``relocalizations``, ``turns_round`` (the colours came
    in reverse order: localization.direction), ``searches`` (line searches),
    ``stopped_at_end`` (the last command was zero) and ``within_limits`` (no command past the
    robot's speed limits).
    """
    from missions.backends import open_backend
    from missions.compiler import compile_mission
    from missions.runner import run_mission

    compiled = compile_mission(mission)
    hal = open_backend(mission, name="sim", seed=seed, world=world)
    result = run_mission(compiled, hal, max_time_s=max_time_s)
    s = result.summary()
    events = [kind for _, kind, _ in result.state.events]
    log = hal.command_log
    s.update({
        "exact": s["outcome"] == "completed" and not s["false_deliveries"] and not s["missed_targets"],
        "relocalizations": events.count("relocalize"),
        "turns_round": events.count("turned_round"),  # localization.direction: driving the loop the wrong way
        "searches": events.count("search_started"),
        "stopped_at_end": bool(log) and tuple(log[-1][1:]) == (0.0, 0.0),
        "within_limits": all(abs(a) <= hal.max_linear and abs(b) <= hal.max_angular for _, a, b in log),
    })
    return s


@dataclass(frozen=True)
class Task:
    """One run of a sweep, as plain data a worker process (or a Ray node) can take."""

    index: int
    text: str  # the mission as YAML, overrides applied
    file: str  # the mission file (relative paths in it resolve from here)
    seed: int
    max_time_s: float | None
    #: ``"module:function"`` run instead of :func:`run_one`, with its arguments (``mission, seed, *,
    #: world, max_time_s``) and returning the row: a measurement of its own on the same run (the
    #: benchmark suite's laps and fault runs). Named, not passed, so a worker or a Ray node imports it.
    runner: str | None = None


def _threads_to_one() -> None:
    """In a worker: one thread per numeric library (env for those still to load, OpenCV's pool now)."""
    for name in THREAD_ENV:
        os.environ[name] = "1"
    try:
        import cv2

        cv2.setNumThreads(1)
    except ImportError:  # pragma: no cover - opencv is a dependency
        pass


@functools.lru_cache(maxsize=8)
def _mission(text: str, file: str) -> LoadedMission:
    return load_mission_text(text, f"{_GENERATED_PREFIX} {file}", base_path=Path(file))


def world_text(text: str) -> str:
    """The mission without ``sim.faults``: what its world is built from (injected faults repaint a
    copy of the world in the backend), so runs that differ only in their faults share one world."""
    data = yaml.safe_load(text)
    sim = data.get("sim") if isinstance(data, dict) else None
    if not isinstance(sim, dict) or "faults" not in sim:
        return text
    sim.pop("faults")
    return yaml.safe_dump(data, sort_keys=False)


@functools.lru_cache(maxsize=4)
def _world(text: str, file: str) -> Any:
    from missions.backends import sim_world

    return sim_world(_mission(text, file))


@functools.lru_cache(maxsize=16)
def _runner(name: str) -> Callable[..., dict[str, Any]]:
    module, _, attr = name.partition(":")
    return getattr(importlib.import_module(module), attr)


def run_task(task: Task) -> dict[str, Any]:
    """A worker's side: the task's row (``{"index", "row"}``), or the error that stopped it.

    A mission error (a bad value only the simulator's world refuses) comes back as ``{"index",
    "mission_error", "exit_code"}`` and stops the sweep; any other exception as an ``error`` row.
    """
    _threads_to_one()
    try:
        world = _world(world_text(task.text), task.file)
        run = run_one if task.runner is None else _runner(task.runner)
        row = run(_mission(task.text, task.file), task.seed, world=world, max_time_s=task.max_time_s)
    except HANDLED as exc:
        return {"index": task.index, "mission_error": _detail(exc), "exit_code": getattr(exc, "exit_code", 2)}
    except Exception as exc:  # noqa: BLE001 - one broken run must not lose the others
        return {"index": task.index, "row": {"outcome": "error", "reason": f"{type(exc).__name__}: {exc}"}}
    return {"index": task.index, "row": row}


def _detail(exc: BaseException) -> str:
    """An error's field and message, without its place in a generated file (that place is the --set)."""
    detail = getattr(exc, "detail", None)
    if detail is None:
        return str(exc)
    where = getattr(exc, "where", "")
    fld = getattr(exc, "field", "")
    prefix = f"{where}: " if where and not where.startswith(_GENERATED_PREFIX) else ""
    return f"{prefix}{fld + ': ' if fld else ''}{detail}"


_GENERATED_PREFIX = "<sweep>"

# --------------------------------------------------------------- the grid


@dataclass(frozen=True)
class Axis:
    """One swept dimension: its column name, the option that gave it, and what each value sets."""

    name: str  # the column: "start", "lighting" or the --set path
    option: str  # how the user wrote it, for errors: "--starts", "--lighting", "--set"
    path: tuple[Any, ...]  # where in the mission data it goes
    values: tuple[Any, ...]
    data_of: Callable[[Any], Any] = field(default=lambda v: v, compare=False)  # the value as mission data

    @property
    def label(self) -> str:
        return f"--set {self.name}" if self.option == "--set" else self.option

    def argument(self, value: Any) -> str:
        shown = value if isinstance(value, str) else json.dumps(value)
        if self.option == "--set":
            return f"--set {self.name}={shown}"
        return f"{self.option} {shown}"


def parse_seeds(text: str) -> list[int]:
    """``1-100``, ``1,2,5`` or ``1-4,10``: the seeds in the order given (duplicates dropped)."""
    seeds: list[int] = []
    for part in text.split(","):
        part = part.strip()
        lo_text, dash, hi_text = part.partition("-")
        try:
            lo = int(lo_text)
            hi = int(hi_text) if dash else lo
        except ValueError:
            raise UsageError(f"--seeds {text}: expected seeds 0 or more and ranges such as 1-100 or 1,3,5, "
                             f"got {part!r}") from None
        if hi < lo:
            raise UsageError(f"--seeds {text}: the range {part} ends before it starts")
        seeds.extend(range(lo, hi + 1))
    if any(s < 0 for s in seeds):
        raise UsageError(f"--seeds {text}: seeds are 0 or more")
    return list(dict.fromkeys(seeds))


def split_values(text: str) -> list[str]:
    """Split at the commas outside brackets, braces and quotes: ``[1,2],[3,4]`` is two values."""
    out, depth, quote, current = [], 0, "", []
    for c in text:
        if quote:
            quote = "" if c == quote else quote
        elif c in "\"'":
            quote = c
        elif c in "[{":
            depth += 1
        elif c in "]}":
            depth -= 1
        elif c == "," and depth == 0:
            out.append("".join(current))
            current = []
            continue
        current.append(c)
    out.append("".join(current))
    return [v.strip() for v in out]


def parse_value(text: str, argument: str) -> Any:
    """A --set value as YAML reads it (0.2 a number, null nothing, [1, 2] a list, anything else text)."""
    try:
        return yaml.safe_load(text) if text else ""
    except yaml.YAMLError as exc:
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise MissionError(f"the value {text!r} is not YAML ({problem})", where=argument) from None


def parse_set(text: str) -> Axis:
    """``key.path=v1,v2``: the path (list items by index: ``tasks.0.at``) and its values."""
    argument = f"--set {text}"
    path_text, sep, values_text = text.partition("=")
    path_text = path_text.strip()
    if not sep or not path_text:
        raise MissionError("expected key.path=value[,value...], e.g. line_following.cruise_speed=0.14,0.18",
                           where=argument)
    parts = path_text.split(".")
    if any(not p for p in parts):
        raise MissionError(f"the path {path_text!r} has an empty part", where=argument)
    path = tuple(int(p) if p.isdigit() else p for p in parts)
    raw = split_values(values_text)
    values = tuple(parse_value(v, f"--set {path_text}={v}") for v in raw)
    return Axis(path_text, "--set", path, values)


def set_path(data: Any, path: tuple[Any, ...], value: Any, argument: str) -> None:
    """Put ``value`` at ``path`` in the mission data (missing sections are made), or a located error."""
    node = data
    for depth, key in enumerate(path):
        here = ".".join(str(p) for p in path[:depth]) or "(top level)"
        last = depth == len(path) - 1
        if isinstance(node, dict):
            if last:
                node[key] = copy.deepcopy(value)
            elif node.get(key) is None:
                if isinstance(path[depth + 1], int):
                    name = ".".join(str(p) for p in path[:depth + 1])
                    raise MissionError(f"{name} is not in the mission, so it has no item {path[depth + 1]} "
                                       f"(set the whole list instead: {name}=[...])", where=argument)
                node[key] = {}
        elif isinstance(node, list):
            if not isinstance(key, int) or not 0 <= key < len(node):
                raise MissionError(_bad_index(node, key, here), where=argument)
            if last:
                node[key] = copy.deepcopy(value)
        else:
            raise MissionError(f"{here} is a value ({_short(node)}), not a section with fields", where=argument)
        if not last:
            node = node[key]


def _bad_index(items: list[Any], key: Any, where: str) -> str:
    span = f"0..{len(items) - 1}" if items else "none: the list is empty"
    return f"{where} is a list of {len(items)}: expected an item index ({span}), got {key!r}"


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


@dataclass
class Combination:
    """One point of the grid: a value per axis and the mission it makes."""

    values: dict[str, Any]
    arguments: list[str]
    text: str


@dataclass
class Sweep:
    """What a sweep runs: the mission file, its axes, the seeds, and one checked mission per grid point."""

    file: str
    axes: list[Axis]
    seeds: list[int]
    combinations: list[Combination]
    max_time_s: float | None = None

    def tasks(self) -> list[Task]:
        file = str(Path(self.file).resolve())  # a worker (a Ray node) may start elsewhere: its files by full path
        return [Task(i, combo.text, file, seed, self.max_time_s)
                for i, (combo, seed) in enumerate(itertools.product(self.combinations, self.seeds))]

    def swept(self, index: int) -> dict[str, Any]:
        combo = self.combinations[index // len(self.seeds)]
        return {"run": index, "seed": self.seeds[index % len(self.seeds)], **combo.values}


def plan(file: str, *, seeds: str = "1", starts: str | None = None, lighting: str | None = None,
         sets: Sequence[str] = (), max_time_s: float | None = None) -> Sweep:
    """Read the mission, build the grid, and load every grid point (errors name the option)."""
    path = Path(file)
    text = read_mission_text(path)
    base = load_mission_text(text, file, base_path=path)  # the file's own errors, at their lines
    data = yaml.safe_load(text)
    axes: list[Axis] = []
    if starts is not None:
        values: list[Any] = (list(range(base.n_offices)) if starts.strip() == "all"
                             else [parse_value(v, f"--starts {v}") for v in split_values(starts)])
        axes.append(Axis("start", "--starts", ("map", "start_before"), tuple(values)))
    if lighting is not None:
        axes.append(Axis("lighting", "--lighting", ("sim", "lighting"), tuple(split_values(lighting)),
                         data_of=lambda preset: {"preset": preset}))
    for each in sets:
        axes.append(parse_set(each))
    _no_overlaps(axes)
    for axis in axes:
        if any(v == "" for v in axis.values):
            raise UsageError(f"{axis.option} {axis.name if axis.option == '--set' else ''}".rstrip()
                             + ": an empty value (values are separated by single commas)")
    combos = [_combination(data, file, path, axes, point) for point in itertools.product(*(a.values for a in axes))]
    return Sweep(file, axes, parse_seeds(seeds), combos, max_time_s)


def _no_overlaps(axes: list[Axis]) -> None:
    for a, b in itertools.combinations(axes, 2):
        shorter = min(len(a.path), len(b.path))
        if a.path[:shorter] == b.path[:shorter]:
            raise UsageError(f"{a.label} and {b.label} set the same mission field "
                             f"({'.'.join(str(p) for p in a.path[:shorter])}): sweep it once")


def _combination(data: dict[str, Any], file: str, path: Path, axes: list[Axis], point: tuple[Any, ...]) -> Combination:
    mission = copy.deepcopy(data)
    arguments = [axis.argument(value) for axis, value in zip(axes, point)]
    for axis, value, argument in zip(axes, point, arguments):
        set_path(mission, axis.path, axis.data_of(value), argument)
    text = yaml.safe_dump(mission, sort_keys=False)
    try:
        load_mission_text(text, f"{_GENERATED_PREFIX} {file}", base_path=path)
    except MissionError as exc:
        raise _blame(exc, data, file, path, axes, point) from None
    return Combination({axis.name: value for axis, value in zip(axes, point)}, arguments, text)


def _blame(exc: MissionError, data: dict[str, Any], file: str, path: Path, axes: list[Axis],
           point: tuple[Any, ...]) -> MissionError:
    """The error located at the one option that causes it alone, else at the combination of them."""
    culprits = []
    for axis, value in zip(axes, point):
        alone = copy.deepcopy(data)
        set_path(alone, axis.path, axis.data_of(value), axis.argument(value))
        try:
            load_mission_text(yaml.safe_dump(alone, sort_keys=False), f"{_GENERATED_PREFIX} {file}", base_path=path)
        except MissionError:
            culprits.append(axis.argument(value))
            break
    where = culprits[0] if culprits else " ".join(axis.argument(v) for axis, v in zip(axes, point))
    error = MissionError(_detail(exc), where=where)
    error.field = exc.field
    return error

# ---------------------------------------------------------------- running


class ProgressBar:
    """``sweep [#####.....] 5/8 runs, 12 s, about 8 s left`` on stderr: redrawn on a terminal,
    a line each tenth of the runs otherwise."""

    def __init__(self, total: int, stream: Any = None, enabled: bool = True) -> None:
        stream = sys.stderr if stream is None else stream
        self.total, self.stream, self.enabled = total, stream, enabled
        self.tty = enabled and hasattr(stream, "isatty") and stream.isatty()
        self.t0 = time.monotonic()
        self.done = 0
        self._last_tenth = 0

    def step(self) -> None:
        self.done += 1
        if not self.enabled:
            return
        tenth = self.done * 10 // max(self.total, 1)
        if not self.tty and tenth == self._last_tenth and self.done != self.total:
            return
        self._last_tenth = tenth
        elapsed = time.monotonic() - self.t0
        left = elapsed / self.done * (self.total - self.done)
        width = 30
        filled = self.done * width // max(self.total, 1)
        line = (f"sweep [{'#' * filled}{'.' * (width - filled)}] {self.done}/{self.total} runs, "
                f"{elapsed:.0f} s" + (f", about {left:.0f} s left" if self.done < self.total else ""))
        if self.tty:
            self.stream.write("\r" + line + ("\n" if self.done == self.total else ""))
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and 0 < self.done < self.total:
            self.stream.write("\n")
            self.stream.flush()


def default_workers() -> int:
    """Every core this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


@contextlib.contextmanager
def _one_thread_env() -> Iterator[None]:
    """Thread counts of 1 in the environment the worker processes start with."""
    before = {name: os.environ.get(name) for name in THREAD_ENV}
    os.environ.update({name: "1" for name in THREAD_ENV})
    try:
        yield
    finally:
        for name, value in before.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def execute(tasks: list[Task], *, workers: int = 1, ray_address: str | None = None,
            on_result: Callable[[dict[str, Any]], None] = lambda r: None) -> list[dict[str, Any]]:
    """Run every task: here (one worker), in worker processes, or on Ray; results in task order.

    ``on_result`` sees each result as it comes (the progress bar, and a mission error's early stop:
    it may raise to end the sweep).
    """
    results: dict[int, dict[str, Any]] = {}

    def take(result: dict[str, Any]) -> None:
        results[result["index"]] = result
        on_result(result)

    if ray_address is not None:
        _execute_ray(tasks, ray_address, workers, take)
    elif workers <= 1 or len(tasks) <= 1:
        for task in tasks:
            take(run_task(task))
    else:
        import multiprocessing
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        # spawn: a clean interpreter per worker (no forked OpenCV or thread state), thread counts set first
        with _one_thread_env():
            pool = ProcessPoolExecutor(min(workers, len(tasks)), mp_context=multiprocessing.get_context("spawn"),
                                       initializer=_threads_to_one)
        try:
            with _one_thread_env():
                pending = {pool.submit(run_task, task) for task in tasks}
            while pending:
                done, pending = wait(pending, return_when=FIRST_COMPLETED)
                for future in done:
                    take(future.result())
        finally:
            pool.shutdown(wait=True, cancel_futures=True)
    return [results[i] for i in sorted(results)]


def _execute_ray(tasks: list[Task], address: str, workers: int, take: Callable[[dict[str, Any]], None]) -> None:
    """On a Ray cluster (``address``: ``ray://host:10001``, ``host:6379``, ``auto``), or ``local``: a
    Ray instance started here with ``workers`` CPUs (or the one this process already started)."""
    try:
        import ray
    except ImportError:
        raise MissingExtra("--ray needs Ray, which is not installed: pip install 'mission-runner[cluster]'") from None
    started = False
    if not ray.is_initialized():
        options: dict[str, Any] = {"include_dashboard": False, "log_to_driver": False, "logging_level": "WARNING",
                                   "runtime_env": {"env_vars": {name: "1" for name in THREAD_ENV}}}
        if address == "local":
            options["num_cpus"] = workers
        else:
            options["address"] = address
        try:
            ray.init(**options)
        except Exception as exc:  # noqa: BLE001 - ConnectionError, RuntimeError, ValueError, by version
            raise UsageError(f"--ray {address}: cannot reach a Ray cluster there ({one_line_of(exc)})") from None
        started = True
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(run_task)
        pending = [remote.remote(task) for task in tasks]
        try:
            while pending:
                done, pending = ray.wait(pending, num_returns=1)
                for ref in done:
                    take(ray.get(ref))
        finally:
            for ref in pending:
                ray.cancel(ref, force=True)
    finally:
        if started:
            ray.shutdown()


def one_line_of(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__


class SweepMissionError(MissionError):
    """A grid point's mission that only the simulator refused (its world): located at its options."""


class SweepInterrupted(KeyboardInterrupt):
    """Ctrl-C during a sweep: the rows of the runs that had finished (``rows``)."""

    def __init__(self, rows: list[dict[str, Any]]) -> None:
        super().__init__(f"{len(rows)} runs done")
        self.rows = rows


def run_sweep(sweep: Sweep, *, workers: int = 1, ray_address: str | None = None,
              progress: ProgressBar | None = None) -> list[dict[str, Any]]:
    """Every run of the sweep; one row each: the swept values, then the run summary's fields."""
    tasks = sweep.tasks()
    finished: dict[int, dict[str, Any]] = {}

    def seen(result: dict[str, Any]) -> None:
        if "mission_error" in result:
            combo = sweep.combinations[result["index"] // len(sweep.seeds)]
            where = " ".join(combo.arguments) or sweep.file
            raise SweepMissionError(result["mission_error"], where=where)
        if result["row"].get("outcome") != "interrupted":  # a worker that got the Ctrl-C too
            finished[result["index"]] = result
        if progress is not None:
            progress.step()

    try:
        results = execute(tasks, workers=workers, ray_address=ray_address, on_result=seen)
    except KeyboardInterrupt:
        raise SweepInterrupted([_row(sweep, finished[i]) for i in sorted(finished)]) from None
    return [_row(sweep, r) for r in results]


def _row(sweep: Sweep, result: dict[str, Any]) -> dict[str, Any]:
    row = sweep.swept(result["index"])  # the swept values first, and they win over a summary field of the same name
    row.update({k: v for k, v in result["row"].items() if k not in row})
    return row

# ---------------------------------------------------------------- outputs


def write_rows(rows: list[dict[str, Any]], out: str) -> None:
    """``.json``: a list of objects as they are; otherwise CSV, lists and mappings as JSON text."""
    path = Path(out)
    try:
        if path.suffix.lower() == ".json":
            path.write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
            return
        columns = list(dict.fromkeys(key for row in rows for key in row))
        with path.open("w", newline="", encoding="utf-8") as f:
            writer = csv.DictWriter(f, columns)
            writer.writeheader()
            for row in rows:
                writer.writerow({k: json.dumps(v) if isinstance(v, (list, dict)) else v for k, v in row.items()})
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot write the results ({exc.strerror or exc})") from None


def _median(values: list[float]) -> float | None:
    return statistics.median(values) if values else None


def group_stats(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Share of exact runs, false deliveries (and runs with one), median offices to localize (a run
    that never localized counts as never: infinity) and median mission time."""
    ran = [r for r in rows if r.get("outcome") != "error"]
    false = [len(r.get("false_deliveries") or []) for r in ran]
    localize = [math.inf if r.get("offices_to_localize") is None else r["offices_to_localize"] for r in ran]
    return {
        "runs": len(rows), "errors": len(rows) - len(ran),
        "exact": sum(bool(r.get("exact")) for r in ran) / len(ran) if ran else None,
        "false_deliveries": sum(false), "runs_with_false": sum(1 for n in false if n),
        "offices_to_localize": _median(localize),
        "time_s": _median([r["sim_time_s"] for r in ran if r.get("sim_time_s") is not None]),
    }


def _shown(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def tables(sweep: Sweep, rows: list[dict[str, Any]]) -> str:
    """A table per swept option (by value), and one line for all runs."""
    blocks = []
    axes = [(axis.name, list(axis.values)) for axis in sweep.axes]
    if not axes and len(sweep.seeds) <= 12:
        axes = [("seed", sweep.seeds)]
    for name, values in axes:
        blocks.append(_table(name, [(_shown(v), [r for r in rows if r.get(name) == v]) for v in values]))
    blocks.append(_table("all runs", [(f"{len(sweep.seeds)} seeds x {len(sweep.combinations)} settings", rows)]))
    return "\n\n".join(blocks)


def _table(name: str, groups: list[tuple[str, list[dict[str, Any]]]]) -> str:
    header = [name, "runs", "exact", "false deliveries (runs)", "offices to localize, median", "time, median (s)"]
    lines = []
    for label, group in groups:
        s = group_stats(group)
        loc = s["offices_to_localize"]
        lines.append([
            label, f"{s['runs']}" + (f" ({s['errors']} errors)" if s["errors"] else ""),
            "-" if s["exact"] is None else f"{100 * s['exact']:.0f}%",
            f"{s['false_deliveries']} ({s['runs_with_false']})",
            "-" if loc is None else ("never" if loc == math.inf else f"{loc:g}"),
            "-" if s["time_s"] is None else f"{s['time_s']:.1f}",
        ])
    widths = [max(len(str(x)) for x in col) for col in zip(header, *lines)]
    fmt = lambda cells: "  ".join(str(c).ljust(w) if i == 0 else str(c).rjust(w)
                                  for i, (c, w) in enumerate(zip(cells, widths))).rstrip()
    return "\n".join([fmt(header), fmt(["-" * w for w in widths]), *map(fmt, lines)])


def plot(sweep: Sweep, rows: list[dict[str, Any]], out: str) -> None:
    """Share of exact runs and median mission time per value of each swept option (PNG)."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise MissingExtra("--plot draws with matplotlib, which is not installed: pip install matplotlib") from None
    axes = [(axis.name, list(axis.values)) for axis in sweep.axes] or [("seed", sweep.seeds)]
    fig, grid = plt.subplots(2, len(axes), figsize=(4.5 * len(axes), 6), squeeze=False)
    for col, (name, values) in enumerate(axes):
        labels = [_shown(v) for v in values]
        stats = [group_stats([r for r in rows if r.get(name) == v]) for v in values]
        exact = [100 * (s["exact"] or 0) for s in stats]
        times = [s["time_s"] or 0 for s in stats]
        grid[0][col].bar(labels, exact, color="tab:green")
        grid[0][col].set_ylim(0, 100)
        grid[0][col].set_ylabel("exact deliveries (%)")
        grid[0][col].set_title(name)
        grid[1][col].bar(labels, times, color="tab:blue")
        grid[1][col].set_ylabel("median mission time (s)")
        grid[1][col].set_xlabel(name)
        for ax in (grid[0][col], grid[1][col]):
            ax.tick_params(axis="x", labelrotation=45 if len(labels) > 6 else 0)
    fig.suptitle(f"mission sweep {sweep.file}: {len(rows)} runs")
    fig.tight_layout()
    try:
        fig.savefig(out, dpi=100)
    except OSError as exc:
        raise UsageError(f"--plot {out}: cannot write the figure ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)

# ---------------------------------------------------------------- command


def add_parser(sub: Any, positive: Callable[[str], float]) -> None:
    """``mission sweep``'s options (``sub``: the ``mission`` command's subparsers)."""
    p = sub.add_parser("sweep", help="run the mission in the simulator over seeds, start offices, lights and "
                       "settings (a grid), on every core or a Ray cluster; a row per run and a table per value")
    p.add_argument("file", help="the mission YAML file")
    p.add_argument("--seeds", default="1", metavar="SEEDS", help="simulator seeds: 1-100, 1,3,5 or 1-4,9 (default 1)")
    p.add_argument("--starts", metavar="all|0,3,7",
                   help="start before each of these offices (map.start_before: indices or labels; all: every office)")
    p.add_argument("--lighting", metavar="PRESET,...",
                   help="the room light for the whole run, one of neutral, sunny, cloudy, night, fluorescent "
                        "(replaces sim.lighting)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY.PATH=V1,V2",
                   help="any mission field (dotted path; list items by index: tasks.0.at), one or more values "
                        "(YAML: 0.2, null, [1, 2]); repeat for a grid of every combination")
    p.add_argument("--workers", type=int, default=None, metavar="N",
                   help="worker processes (default: every core); with --ray local, Ray's CPUs")
    p.add_argument("--ray", metavar="ADDRESS",
                   help="run on a Ray cluster: its address (ray://HOST:10001, HOST:6379, auto), or local to start "
                        "one here; needs the extra cluster, and the project and mission files on every node")
    p.add_argument("--max-time", type=positive, default=None, metavar="S",
                   help="end each run after S simulated seconds (as run-mission --max-time)")
    p.add_argument("--out", metavar="FILE", help="write one row per run: FILE.csv, or FILE.json")
    p.add_argument("--plot", nargs="?", const="", default=None, metavar="PNG",
                   help="draw exact deliveries and mission time per swept value (default file: beside --out, "
                        "else sweep.png)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def sweep_main(args: Any) -> int:
    """``mission sweep``: 0 when every run ran (whatever its outcome); 1 if a run raised an error."""
    workers = default_workers() if args.workers is None else args.workers
    if workers < 1:
        raise UsageError(f"--workers {args.workers}: expected 1 or more")
    sweep = plan(args.file, seeds=args.seeds, starts=args.starts, lighting=args.lighting, sets=args.sets,
                 max_time_s=args.max_time)
    total = len(sweep.combinations) * len(sweep.seeds)
    where = f"Ray at {args.ray}" if args.ray else f"{min(workers, total)} worker{'s' * (min(workers, total) > 1)}"
    if not args.quiet:
        print(f"sweep: {total} runs ({len(sweep.seeds)} seeds x {len(sweep.combinations)} settings) on {where}",
              file=sys.stderr, flush=True)
    progress = ProgressBar(total, enabled=not args.quiet)
    t0 = time.monotonic()
    try:
        rows = run_sweep(sweep, workers=workers, ray_address=args.ray, progress=progress)
    except SweepInterrupted as stop:
        progress.close()
        if args.out and stop.rows:
            write_rows(stop.rows, args.out)
        kept = f"; the {len(stop.rows)} finished are in {args.out}" if args.out and stop.rows else ""
        print(f"mission: sweep interrupted after {len(stop.rows)} of {total} runs{kept}", file=sys.stderr)
        return 130
    finally:
        progress.close()
    wall = time.monotonic() - t0
    if args.out:
        write_rows(rows, args.out)
    print(tables(sweep, rows))
    if args.plot is not None:
        figure = args.plot or (str(Path(args.out).with_suffix(".png")) if args.out else "sweep.png")
        plot(sweep, rows, figure)
    if not args.quiet:
        if args.out:
            print(f"wrote {args.out} ({len(rows)} rows)", file=sys.stderr)
        if args.plot is not None:
            print(f"wrote {figure}", file=sys.stderr)
        print(f"sweep: {total} runs in {wall:.1f} s wall", file=sys.stderr)
    errors = [r for r in rows if r.get("outcome") == "error"]
    for r in errors[:3]:
        print(f"mission: error: run {r['run']} (seed {r['seed']}): {r['reason']}", file=sys.stderr)
    return 1 if errors else 0
