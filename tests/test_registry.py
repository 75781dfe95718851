"""The behaviour registry is the one place node types are known, and it tells the truth.

Every registered node type declares the run-state fields it writes; these tests read the
code of each class and check the declarations against it, so a field written by a node that
does not say so (or a stale declaration) fails here. The compiler builds every node through
the registry.
"""

from __future__ import annotations

import ast
import inspect
import textwrap
from dataclasses import fields

import pytest

from behaviours.registry import BuildContext, build, node_types, settings, state_use
from behaviours.state import MissionState
from missions.compiler import build_context, compile_mission
from missions.loader import load_mission

#: Method calls that change the field they are called on (or, for MissionState's own methods, these fields).
MUTATING = {"append", "insert", "observe", "mark_handled", "predict", "update", "relocalize", "shift_mix", "reset",
            "turned", "forget_last"}
STATE_METHODS = {"queue_delivery": ("pending", "tasks"), "finish_delivery": ("pending", "deliveries", "tasks"),
                 "drop_delivery": ("pending", "tasks"), "fail_task": ("pending", "tasks"), "event": ("events",)}


def _is_state(node: ast.AST) -> bool:
    if isinstance(node, ast.Name):
        return node.id == "state"
    return isinstance(node, ast.Attribute) and node.attr in ("state", "_state") and isinstance(node.value, ast.Name) \
        and node.value.id == "self"


def _field_of(node: ast.AST) -> str | None:
    """``state.X...`` -> X."""
    while isinstance(node, (ast.Attribute, ast.Subscript)):
        if isinstance(node, ast.Attribute) and _is_state(node.value):
            return node.attr
        node = node.value
    return None


def _alias_of(node: ast.AST, aliases: dict[str, str]) -> str | None:
    """``filt.x = ...`` or ``filt.update()`` where ``filt = state.filter``."""
    if isinstance(node, ast.Attribute):
        node = node.value
        while isinstance(node, ast.Attribute):
            node = node.value
    return aliases.get(node.id) if isinstance(node, ast.Name) else None


def written_fields(cls: type) -> set[str]:
    tree = ast.parse(textwrap.dedent(inspect.getsource(cls)))
    out: set[str] = set()
    aliases: dict[str, str] = {}  # local name -> the state field it holds (``filt = state.filter``)
    for node in ast.walk(tree):
        target = node.targets[0] if isinstance(node, ast.Assign) and len(node.targets) == 1 else \
            node.target if isinstance(node, ast.AnnAssign) and node.value is not None else None
        if isinstance(target, ast.Name):
            held = _field_of(node.value)
            if held:
                aliases[target.id] = held
    for node in ast.walk(tree):
        targets: list[ast.AST] = []
        if isinstance(node, ast.Assign):
            targets = [t for target in node.targets for t in (target.elts if isinstance(target, ast.Tuple) else [target])]
        elif isinstance(node, (ast.AugAssign, ast.AnnAssign)):
            targets = [node.target]
        for t in targets:
            name = _field_of(t) or (_alias_of(t, aliases) if isinstance(t, ast.Attribute) else None)
            if name:
                out.add(name)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            method, owner = node.func.attr, node.func.value
            if _is_state(owner) and method in STATE_METHODS:
                out.update(STATE_METHODS[method])
            elif method in MUTATING:
                name = _field_of(owner) or _alias_of(owner, aliases)
                if name:
                    out.add(name)
    return out


@pytest.mark.parametrize("name", sorted(node_types()))
def test_each_node_type_declares_exactly_the_fields_it_writes(name: str) -> None:
    nt = node_types()[name]
    assert written_fields(nt.cls) == set(nt.writes), f"{name}: the code writes {sorted(written_fields(nt.cls))}"


def test_every_run_state_field_has_a_documented_writer() -> None:
    use = state_use()
    by_runner = {"active"}  # the runner records which leaf was active
    set_at_start = {"filter", "targets", "n_offices", "tasks_ordered"}  # given when the state is made (missions.compiler.new_state)
    for f in fields(MissionState):
        if f.name in by_runner | set_at_start:
            continue
        assert f.name in use.writers, f"MissionState.{f.name} has no declared writer"
    declared = {f.name for f in fields(MissionState)}
    assert set(use.writers) <= declared and set(use.readers) <= declared | {"deliveries"}


def test_the_compiled_tree_holds_only_registered_node_types() -> None:
    mission = load_mission("missions/lab.yaml")
    classes = {nt.cls for nt in node_types().values()}
    leaves = [n for n in compile_mission(mission).root.iterate() if not n.children]
    assert leaves and all(type(n) in classes for n in leaves)


def test_a_parameter_overrides_the_mission_section_and_is_range_checked() -> None:
    mission = load_mission("missions/lab.yaml")
    context = build_context(mission)
    assert settings("FollowLine", context).cruise_speed == mission.spec.line_following.cruise_speed
    faster = build("FollowLine", "Fast", context, {"cruise_speed": 0.25})
    assert faster.cfg.cruise_speed == 0.25 and faster.cfg.controller == mission.spec.line_following.controller
    with pytest.raises(ValueError):  # pydantic's ValidationError: above the Waffle Pi's 0.26 m/s
        build("FollowLine", "Too fast", context, {"cruise_speed": 0.5})
    with pytest.raises(KeyError, match="unknown node type 'FollowTheLine'"):
        build("FollowTheLine", "x", BuildContext(mission.spec))
