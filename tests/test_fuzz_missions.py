"""Property tests over mission files: whatever a user writes, the loader answers with a valid
mission or one clean MissionError (exit code 2, one line, file:line:column), never a
traceback and never a hang.

Three sources of bad input: structural mutations of the shipped missions (a key removed,
renamed or added, a value replaced by something of the wrong type or range, a list grown or
emptied), character-level edits of their text (YAML syntax errors), and arbitrary YAML.
"""

from __future__ import annotations

import copy
import math
import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from memory_limit import memory_limit
from time_limit import time_limit

from missions.compiler import compile_mission
from missions.errors import MissionError
from missions.loader import LoadedMission, load_mission_text

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = {name: (ROOT / "missions" / name).read_text() for name in ("lab.yaml", "seed.yaml", "lab_floor.yaml")}
FILE = "fuzz.yaml"
LOCATED = re.compile(rf"^{re.escape(FILE)}:\d+:\d+: \S")
FUZZ = settings(max_examples=60, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])
SECONDS_PER_EXAMPLE = 5.0


def load_or_reject(text: str, base: str = "lab.yaml") -> LoadedMission | MissionError:
    """The loader's answer; any other exception, or a slow answer, fails the test."""
    with time_limit(SECONDS_PER_EXAMPLE, "loading"):
        try:
            mission = load_mission_text(text, FILE, base_path=ROOT / "missions" / base)
        except MissionError as error:
            return error
        compile_mission(mission)  # a valid mission must also compile
        return mission


def assert_clean(answer: LoadedMission | MissionError) -> None:
    if isinstance(answer, MissionError):
        message = str(answer)
        assert answer.exit_code == 2
        assert "\n" not in message, message
        assert LOCATED.match(message), f"no file:line:column in {message!r}"
        assert "Traceback" not in message


# ------------------------------------------------------------ mutations


def paths(node: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    """Every key/index path in a loaded YAML document."""
    out = [prefix]
    if isinstance(node, dict):
        for k, v in node.items():
            out += paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            out += paths(v, (*prefix, i))
    return out


def parent_of(doc: Any, path: tuple[Any, ...]) -> Any:
    for part in path[:-1]:
        doc = doc[part]
    return doc


scalars = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12), st.sampled_from([0, 1, -1, 12, 255, 256, 4097]),
    st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, -0.0, 1e-12, 0.26, 1.82, 1e300]),
    st.text(max_size=12), st.sampled_from(["green", "nothing", "floor", "pd", "odometry", "until_clear", "image"]),
)
values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner,
                                                                                          max_size=3), max_leaves=8)


@st.composite
def mutated(draw: st.DrawFn) -> tuple[str, str]:
    """A shipped mission with one to three structural mutations, as YAML text."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    doc = yaml.safe_load(SHIPPED[name])
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(paths(doc)))
        op = draw(st.sampled_from(["replace", "delete", "rename", "add", "grow", "empty"]))
        if not path:
            op = "add"
        parent = parent_of(doc, path) if path else doc
        key = path[-1] if path else None
        if op == "replace":
            parent[key] = draw(values)
        elif op == "delete":
            del parent[key]
        elif op == "rename" and isinstance(parent, dict):
            new = draw(st.sampled_from([f"{key}s", str(key)[:-1], str(key).upper(), f"x_{key}"]))
            if new not in parent:
                parent[new] = parent.pop(key)
        elif op == "add":
            target = doc[path[0]] if path and isinstance(doc.get(path[0]), dict) else doc
            target[draw(st.text(min_size=1, max_size=8))] = draw(values)
        elif op == "grow":
            node = parent[key]
            if isinstance(node, list):
                node.append(copy.deepcopy(node[-1]) if node else draw(values))
        elif op == "empty":
            node = parent[key]
            if isinstance(node, (list, dict)):
                node.clear()
        if not isinstance(doc, dict):
            break
    return name, yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)


@FUZZ
@given(mutated())
def test_mutated_shipped_missions_load_or_fail_cleanly(case: tuple[str, str]) -> None:
    name, text = case
    assert_clean(load_or_reject(text, name))


@st.composite
def edited_text(draw: st.DrawFn) -> tuple[str, str]:
    """A shipped mission's text with characters deleted, inserted or lines swapped."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    text = SHIPPED[name]
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, max(len(text) - 1, 0)))
        op = draw(st.sampled_from(["delete", "insert", "swap_lines", "truncate"]))
        if op == "delete":
            text = text[:i] + text[i + draw(st.integers(1, 20)):]
        elif op == "insert":
            text = text[:i] + draw(st.sampled_from([":", "-", " ", "\t", "[", "{", "'", "\"", "&a", "*a", "!!binary",
                                                     "\n", "#", "?", "%", "@", "\x00", "é"])) + text[i:]
        elif op == "swap_lines":
            lines = text.splitlines(keepends=True)
            j = draw(st.integers(0, len(lines) - 1))
            k = draw(st.integers(0, len(lines) - 1))
            lines[j], lines[k] = lines[k], lines[j]
            text = "".join(lines)
        else:
            text = text[:i]
    return name, text


@FUZZ
@given(edited_text())
def test_edited_mission_text_loads_or_fails_cleanly(case: tuple[str, str]) -> None:
    name, text = case
    assert_clean(load_or_reject(text, name))


@settings(max_examples=40, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.one_of(values.map(lambda v: yaml.safe_dump(v, allow_unicode=True)), st.text(max_size=200)))
def test_arbitrary_yaml_fails_cleanly(text: str) -> None:
    answer = load_or_reject(text)
    assert isinstance(answer, MissionError)  # nothing random is a whole mission
    assert_clean(answer)


# ------------------------------------------------------ found by fuzzing


@pytest.mark.parametrize("field, value", [
    (("sim", "world", "resolution_m"), 0.0006),  # a 10 000 x 7 000 px floor: refused before building it
    (("sim", "faults", "kidnaps"), [{"at_s": 3, "to_office": 12}]),
    (("sim", "faults", "false_patches"), [{"after_office": 1, "colour": "purple"}]),
    (("localization", "measurement_model", "blue", "blue"), math.nan),
])
def test_values_that_would_break_a_run_are_rejected_with_their_location(field: tuple[str, ...], value: Any) -> None:
    doc = yaml.safe_load(SHIPPED["lab.yaml"])
    node = doc
    for part in field[:-1]:
        node = node.setdefault(part, {})
    node[field[-1]] = value
    answer = load_or_reject(yaml.safe_dump(doc, sort_keys=False))
    assert isinstance(answer, MissionError)
    assert_clean(answer)
    assert field[0] in answer.field


# ------------------------------------------- anchors, aliases and merge keys (issue 15)


def _slots(node: yaml.Node) -> list[tuple[yaml.Node, int]]:
    """(collection, index) of every value in a composed YAML document."""
    out: list[tuple[yaml.Node, int]] = []
    stack, seen = [node], set()
    while stack:
        n = stack.pop()
        if id(n) in seen:
            continue
        seen.add(id(n))
        if isinstance(n, yaml.MappingNode):
            out += [(n, i) for i in range(len(n.value))]
            stack += [v for _, v in n.value]
        elif isinstance(n, yaml.SequenceNode):
            out += [(n, i) for i in range(len(n.value))]
            stack += list(n.value)
    return out


def _get(slot: tuple[yaml.Node, int]) -> yaml.Node:
    parent, i = slot
    return parent.value[i][1] if isinstance(parent, yaml.MappingNode) else parent.value[i]


def _put(slot: tuple[yaml.Node, int], value: yaml.Node) -> None:
    parent, i = slot
    if isinstance(parent, yaml.MappingNode):
        parent.value[i] = (parent.value[i][0], value)
    else:
        parent.value[i] = value


@st.composite
def aliased(draw: st.DrawFn) -> tuple[str, str]:
    """A shipped mission written out with shared nodes (anchors and aliases, sometimes one inside
    itself), merge keys (``<<: *x`` and ``<<: [*x, *y]``), or a nested alias bomb of random
    width and depth in some value."""
    name = draw(st.sampled_from(sorted(SHIPPED)))
    root = yaml.compose(SHIPPED[name])
    for _ in range(draw(st.integers(1, 3))):
        slots = _slots(root)
        op = draw(st.sampled_from(["share", "share", "merge", "bomb"]))
        if op == "share":
            _put(draw(st.sampled_from(slots)), _get(draw(st.sampled_from(slots))))
        elif op == "merge":
            mappings = [n for n in {id(_get(s)): _get(s) for s in slots}.values() if isinstance(n, yaml.MappingNode)]
            target = draw(st.sampled_from([root, *mappings]))
            sources = draw(st.lists(st.sampled_from(mappings), min_size=1, max_size=3))
            value: yaml.Node = sources[0] if len(sources) == 1 else \
                yaml.SequenceNode("tag:yaml.org,2002:seq", list(sources))
            target.value.insert(draw(st.integers(0, len(target.value))),
                                (yaml.ScalarNode("tag:yaml.org,2002:merge", "<<"), value))
        else:
            width, depth = draw(st.integers(2, 12)), draw(st.integers(2, 10))
            level: yaml.Node = yaml.SequenceNode("tag:yaml.org,2002:seq",
                                                 [yaml.ScalarNode("tag:yaml.org,2002:str", "lol")] * width)
            for _ in range(depth - 1):
                level = yaml.SequenceNode("tag:yaml.org,2002:seq", [level] * width)
            _put(draw(st.sampled_from(slots)), level)
    return name, yaml.serialize(root)


@FUZZ
@given(aliased())
def test_missions_with_anchors_aliases_and_merge_keys_load_or_fail_cleanly(case: tuple[str, str]) -> None:
    """Never a traceback, never past 5 s, never past 600 MB more memory: a bomb is refused, located."""
    name, text = case
    with memory_limit(600):
        assert_clean(load_or_reject(text, name))
