"""Read a mission file into a validated, resolved :class:`LoadedMission`.

Three layers, each with errors that name file:line:column and the field:
YAML syntax (:mod:`missions.yaml_positions`), the schema (:mod:`missions.schema`, via
pydantic), and cross-field checks (:mod:`missions.checks`).
"""

from __future__ import annotations

import copy
import difflib
import types
import typing
from pathlib import Path
from typing import Any

import pydantic
from pydantic import BaseModel

from missions.checks import first_of, resolve
from missions.errors import MissionError
from missions.limits import MAX_MISSION_BYTES, check_counts, read_text
from missions.loaded import LoadedMission
from missions.schema import Mission
from missions.yaml_positions import PositionIndex, load_with_positions


def load_mission(path: str | Path, *, calibration_required: bool = True) -> LoadedMission:
    """Load and validate ``path``; raise :class:`MissionError` on any problem.

    ``calibration_required=False`` lets a referenced calibration file be missing (only for
    `mission calibrate`, which writes it).
    """
    path = Path(path)
    return load_mission_text(read_mission_text(path), str(path), base_path=path,
                             calibration_required=calibration_required)


def read_mission_text(path: Path) -> str:
    """A mission file's text, at most MAX_MISSION_BYTES; a located error if it cannot be read."""
    file = str(path)
    try:
        return read_text(path, MAX_MISSION_BYTES, "mission file")
    except FileNotFoundError:
        raise MissionError("no such file; expected a mission YAML file", where=file) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MissionError(f"cannot read the file ({exc})", where=file) from None


def load_mission_text(
    text: str, file: str = "<mission>", base_path: Path | None = None, *, calibration_required: bool = True
) -> LoadedMission:
    data, positions = load_with_positions(text, file)
    if not isinstance(data, dict):
        raise MissionError(
            f"expected a mapping of mission fields at the top level, got {type(data).__name__}",
            where=positions.where(()),
        )
    check_counts(data, positions.where)  # before validation walks them
    try:
        # strict: no coercion (true is not office 1, "20" is not 20): the loader accepts what the JSON
        # Schema of `mission schema` accepts, one source of truth (tests/test_schema_export.py)
        spec = Mission.model_validate(data, strict=True)
    except pydantic.ValidationError as exc:
        raise _and_beyond_typos(_all_errors(exc, data, positions), exc, data, positions, base_path or Path(file),
                                calibration_required) from None
    return resolve(spec, positions, base_path or Path(file), calibration_required=calibration_required)


# --------------------------------------------------------------- error mapping


def _all_errors(exc: pydantic.ValidationError, data: Any, positions: PositionIndex) -> MissionError:
    """The first problem, carrying every other one in ``also`` (one per place in the file)."""
    groups: dict[tuple[Any, ...], list[Any]] = {}
    for error in _without_typo_echoes(exc.errors(include_url=False)):
        groups.setdefault(_place_in_file(_data_path(error["loc"], data), data), []).append(error)
    order = {"extra_forbidden": 0, "missing": 1}
    ranked = []
    for errors in groups.values():
        rank = min(order.get(e["type"], 2) for e in errors)
        ranked.append((rank, _first_error(errors, data, positions)))
    ranked.sort(key=lambda item: (item[0], _position(item[1].where)))
    mapped = [e for _, e in ranked]
    first = mapped[0]
    first.also = mapped[1:]
    return first


def _and_beyond_typos(error: MissionError, exc: pydantic.ValidationError, data: Any, positions: PositionIndex,
                      path: Path, calibration_required: bool) -> MissionError:
    """When every schema error is a misspelt key, also the file's other problems: the checks run on the file
    read as if the keys were spelt as suggested (mission check then lists every mistake at once)."""
    fixed = copy.deepcopy(data)
    for e in _without_typo_echoes(exc.errors(include_url=False)):
        parent, name = tuple(e["loc"][:-1]), str(e["loc"][-1]) if e["loc"] else ""
        close = difflib.get_close_matches(name, _allowed_fields(parent), n=1) if e["type"] == "extra_forbidden" else []
        node = fixed
        for part in _data_path(parent, data):
            inside = isinstance(node, dict) and part in node or isinstance(node, list) and isinstance(part, int)
            node = node[part] if inside else None  # (a union member's tag: no such place in the file)
        if not close or not isinstance(node, dict) or close[0] in node or name not in node:
            return error  # not only typos: the checks would run on a guess
        node[close[0]] = node.pop(name)
    try:
        spec = Mission.model_validate(fixed, strict=True)
        resolve(spec, positions, path, calibration_required=calibration_required)
    except MissionError as later:
        return first_of([error, later])
    except Exception:  # noqa: BLE001 - the typo stays the error reported
        return error
    return error


def _without_typo_echoes(errors: list[Any]) -> list[Any]:
    """A misspelt key (`cruise_sped`) also leaves its field missing: that is one mistake, said once, at the typo."""
    typos = set()
    for error in errors:
        if error["type"] == "extra_forbidden" and error["loc"]:
            parent = tuple(error["loc"][:-1])
            close = difflib.get_close_matches(str(error["loc"][-1]), _allowed_fields(parent), n=1)
            if close:
                typos.add((*parent, close[0]))
    return [e for e in errors if not (e["type"] == "missing" and tuple(e["loc"]) in typos)]


def _place_in_file(path: tuple[Any, ...], data: Any) -> tuple[Any, ...]:
    """The part of ``path`` (at most two deep) that is really in the file: one problem per place."""
    out: list[Any] = []
    node = data
    for part in path[:2]:
        if isinstance(node, dict) and part in node:
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            node = node[part]
        elif out:
            break  # a union member's tag or a missing key: the place is its parent ...
        out.append(part)  # ... unless it is a misspelt top-level key itself
    return tuple(out)


def _position(where: str) -> tuple[int, int]:
    parts = where.rsplit(":", 2)
    try:
        return int(parts[-2]), int(parts[-1])
    except (IndexError, ValueError):
        return (0, 0)


def _first_error(errors: list[Any], data: Any, positions: PositionIndex) -> MissionError:
    # Prefer the most specific problem: unknown keys and missing fields before union noise.
    order = {"extra_forbidden": 0, "missing": 1}
    error = sorted(errors, key=lambda e: order.get(e["type"], 2))[0]
    loc = _data_path(error["loc"], data)
    dotted = ".".join(str(p) for p in loc) or "(top level)"
    kind = error["type"]
    if kind == "extra_forbidden":
        allowed = _allowed_fields(error["loc"][:-1])
        name = str(loc[-1]) if loc else ""
        hint = ""
        close = difflib.get_close_matches(name, allowed, n=1)
        if close:
            hint = f"; did you mean '{close[0]}'?"
        expected = f"expected one of: {', '.join(allowed)}" if allowed else "no fields are allowed here"
        return MissionError(f"unknown field ({expected}){hint}", where=positions.where(loc, key=True), field=dotted)
    if kind == "missing":
        return MissionError("required field is missing", where=positions.where(loc[:-1]), field=dotted)
    got = error.get("input")
    got_text = _short(got)
    msg = error["msg"]
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        ctx = error.get("ctx", {})
        key = str(ctx.get("discriminator", "")).strip("'")
        if key and isinstance(got, dict):
            field_loc = (*loc, key) if key in got else loc
            expected = ctx.get("expected_tags") or ", ".join(repr(t) for t in _tags(error["loc"]))
            if key not in got:
                return MissionError(f"required field '{key}' is missing; expected one of {expected}",
                                    where=positions.where(loc), field=".".join(str(p) for p in (*loc, key)))
            return MissionError(f"expected one of {expected}, got {got.get(key)!r}", where=positions.where(field_loc),
                                field=".".join(str(p) for p in field_loc))
    return MissionError(f"{msg} (got {got_text})", where=positions.where(loc), field=dotted)


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _data_path(loc: tuple[Any, ...], data: Any) -> tuple[Any, ...]:
    """Drop pydantic's union tags and type names from ``loc``: keep only real data keys."""
    out: list[Any] = []
    node = data
    for part in loc:
        if isinstance(node, dict) and part in node:
            out.append(part)
            node = node[part]
        elif isinstance(node, list) and isinstance(part, int) and 0 <= part < len(node):
            out.append(part)
            node = node[part]
        elif isinstance(node, (dict, list)) and part == loc[-1] and not isinstance(part, int):
            out.append(part)  # a missing or unknown key: keep it for the message
        # else: a tag such as 'thresholds' or 'list[...]'; skip
    return tuple(out)


def _allowed_fields(loc: tuple[Any, ...]) -> list[str]:
    """Field names of the model reached by following ``loc`` (with pydantic's tags) from Mission."""
    tp: Any = Mission
    for part in loc:
        tp = _strip(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel):
            field = tp.model_fields.get(str(part))
            if field is None:
                return []
            tp = field.annotation
            continue
        origin = typing.get_origin(tp)
        if origin is typing.Union:
            tp = _union_member(tp, part)
            if tp is None:
                return []
            continue
        if origin in (dict, list):
            tp = typing.get_args(tp)[-1]
            continue
        return []
    tp = _strip(tp)
    if typing.get_origin(tp) is typing.Union:
        return []
    if isinstance(tp, type) and issubclass(tp, BaseModel):
        return list(tp.model_fields)
    return []


def _tags(loc: tuple[Any, ...]) -> list[str]:
    """The discriminator values a union at ``loc`` accepts (for 'field is missing' messages)."""
    tp: Any = Mission
    for part in loc:
        tp = _strip(tp)
        if isinstance(tp, type) and issubclass(tp, BaseModel) and str(part) in tp.model_fields:
            tp = tp.model_fields[str(part)].annotation
        else:
            return []
    tags: list[str] = []
    for member in typing.get_args(_strip(tp)):
        inner = _strip(member)
        if isinstance(inner, type) and issubclass(inner, BaseModel):
            for key in ("method", "kind"):
                if key in inner.model_fields:
                    tags.extend(typing.get_args(inner.model_fields[key].annotation))
    return tags


def _strip(tp: Any) -> Any:
    """Through Annotated, and through an optional section (``SimSpec | None``: pydantic adds no tag for None)."""
    while True:
        if typing.get_origin(tp) is typing.Annotated:
            tp = typing.get_args(tp)[0]
            continue
        members = typing.get_args(tp) if typing.get_origin(tp) in (typing.Union, types.UnionType) else ()
        if len(members) == 2 and type(None) in members:
            tp = next(m for m in members if m is not type(None))
            continue
        return tp


def _union_member(tp: Any, tag: Any) -> Any:
    for member in typing.get_args(tp):
        meta = getattr(member, "__metadata__", ())
        if any(getattr(m, "tag", None) == tag for m in meta):
            return _strip(member)
        inner = _strip(member)
        if isinstance(inner, type) and issubclass(inner, BaseModel):
            for key in ("method", "kind"):
                field = inner.model_fields.get(key)
                if field is not None and tag in typing.get_args(field.annotation):
                    return inner
    return None
