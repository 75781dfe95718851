"""Property tests over the command lines: any arguments give exit 0, 1 or 2 with, on a usage or
mission error, a message on stderr, never a traceback and never a hang.

The commands run in-process on a tiny simulated mission (two offices, a one-second time
limit), from a scratch directory so run logs land there. Left out on purpose: ``--realtime``
(it only paces the same code to the wall clock), and the ``doctor`` and ``calibrate``
commands, which talk to hardware or drive a whole lap.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path
from typing import Callable, Sequence

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from time_limit import time_limit

from missions.commands.cli import mission_main, run_mission_main

ROOT = Path(__file__).resolve().parents[1]
SECONDS_PER_CALL = 30.0
TINY = {
    "map": {"offices": ["blue", "orange"]}, "targets": [1],
    "stop_when": {"all_delivered": True, "time_s": 1.0},
    "robot": {"backend": "sim"},
    "sim": {"world": {"width_m": 2.4, "height_m": 1.6, "corner_radius_m": 0.5}},
}


@pytest.fixture(scope="module")
def scratch(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    """A tiny valid mission, a broken one, a non-YAML file and a directory, in a scratch folder."""
    base = tmp_path_factory.mktemp("cli")
    doc = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    doc.update({k: v for k, v in TINY.items() if k != "sim"})
    doc["sim"]["world"].update(TINY["sim"]["world"])
    doc["sim"]["lighting"] = {"gain": 1.0}
    tiny = base / "tiny.yaml"
    tiny.write_text(yaml.safe_dump(doc, sort_keys=False))
    broken = base / "broken.yaml"
    broken.write_text(yaml.safe_dump({**doc, "targets": [7]}, sort_keys=False))
    binary = base / "binary.yaml"
    binary.write_bytes(bytes(range(256)))
    bomb = base / "bomb.yaml"  # the billion laughs: refused at the alias that passes the node budget
    bomb.write_text("a0: &a0 [" + ", ".join(["lol"] * 10) + "]\n"
                    + "".join(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]\n" for i in range(1, 9)))
    return {"tiny": tiny, "broken": broken, "binary": binary, "dir": base, "missing": base / "nope.yaml", "bomb": bomb}


def call(main: Callable[[Sequence[str]], int], argv: list[str], cwd: Path) -> tuple[int, str]:
    """Exit code and stderr of ``main(argv)``; argparse's SystemExit counts as an exit code."""
    err = io.StringIO()
    with time_limit(SECONDS_PER_CALL, "the command"), contextlib.chdir(cwd), contextlib.redirect_stderr(err), \
            contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    return code, err.getvalue()


def assert_clean(code: int, stderr: str) -> None:
    assert code in (0, 1, 2), (code, stderr)
    assert "Traceback" not in stderr, stderr
    if code == 2:
        assert "error:" in stderr.strip().splitlines()[-1], stderr


values = st.one_of(
    st.integers(-10**6, 10**30).map(str), st.floats(allow_nan=True, allow_infinity=True).map(str),
    st.sampled_from(["", "-1", "0", "1", "0.5", "1e9", "nan", "inf", "-inf", "--", "-", "x", "/dev/null", "runs",
                     "auto", "frames", "readings", "bogus"]),
    st.text(max_size=10),
)
RUN_OPTIONS = ["--seed", "--max-time", "--port", "--camera", "--log", "--replay", "--mission", "--replay-from"]
RUN_FLAGS = ["--sim", "--json", "--quiet", "--no-log", "-h"]


@st.composite
def run_argv(draw: st.DrawFn) -> tuple[str, list[str]]:
    mission = draw(st.sampled_from(["tiny", "tiny", "tiny", "broken", "binary", "dir", "missing", "bomb", None]))
    parts: list[list[str]] = []
    for _ in range(draw(st.integers(0, 5))):
        kind = draw(st.sampled_from(["option", "flag", "junk"]))
        if kind == "option":
            parts.append([draw(st.sampled_from(RUN_OPTIONS)), draw(values)])
        elif kind == "flag":
            parts.append([draw(st.sampled_from(RUN_FLAGS))])
        else:
            parts.append([draw(values)])
    if mission is not None:
        parts.insert(draw(st.integers(0, len(parts))), ["<mission>"])
    return mission or "", [token for part in parts for token in part]


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(run_argv())
def test_run_mission_arguments_exit_cleanly(scratch: dict[str, Path], case: tuple[str, list[str]]) -> None:
    mission, argv = case
    argv = [str(scratch[mission]) if token == "<mission>" else token for token in argv]
    assert_clean(*call(run_mission_main, argv, scratch["dir"]))


@st.composite
def tools_argv(draw: st.DrawFn) -> list[str]:
    command = draw(st.sampled_from(["check", "show", "schema", "report", "bogus", "--help", ""]))
    files = draw(st.lists(st.sampled_from(["tiny", "broken", "binary", "dir", "missing", "bomb"]), max_size=3))
    extra = draw(st.lists(st.one_of(st.sampled_from(["--out", "--dot", "--svg", "--xml", "-h"]), values), max_size=2))
    return [command, *(f"<{f}>" for f in files), *extra]


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(tools_argv())
def test_mission_tool_arguments_exit_cleanly(scratch: dict[str, Path], argv: list[str]) -> None:
    argv = [str(scratch[token[1:-1]]) if token.startswith("<") and token.endswith(">") else token for token in argv]
    assert_clean(*call(mission_main, argv, scratch["dir"]))


def test_the_tiny_mission_really_runs(scratch: dict[str, Path]) -> None:
    """The fuzzed command lines reach a real run, not only argument errors."""
    code, stderr = call(run_mission_main, [str(scratch["tiny"]), "--sim", "--no-log"], scratch["dir"])
    assert code == 1 and "time limit of 1 s reached" in stderr


@pytest.mark.parametrize("argv, expected", [
    (["<tiny>", "--sim", "--seed", "-1"], "expected a seed of 0 or more"),  # was a numpy traceback
    (["--replay", "no\nsuch run"], "no\\nsuch run"),  # a newline in a path no longer splits the message
])
def test_arguments_found_by_fuzzing_give_one_clean_line(scratch: dict[str, Path], argv: list[str], expected: str) -> None:
    argv = [str(scratch["tiny"]) if token == "<tiny>" else token for token in argv]
    code, stderr = call(run_mission_main, argv, scratch["dir"])
    assert code == 2 and expected in stderr
    lines = stderr.strip().splitlines()
    assert [line for line in lines if "error:" in line] == lines[-1:]  # argparse's usage, then one error line
