"""Load YAML keeping where every value came from, so errors can say file:line:column.

PyYAML's composer already knows each node's position; we walk the node tree once and
record, for every path of keys/indices, the position of the key and of the value.
Duplicate keys are rejected (PyYAML would silently keep the last one).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml

from missions.errors import MissionError

Path = tuple[Any, ...]


@dataclass(frozen=True)
class Position:
    line: int  # 1-based
    column: int  # 1-based


@dataclass
class PositionIndex:
    """Where each path of a loaded document lies in its file."""

    file: str
    keys: dict[Path, Position]
    values: dict[Path, Position]

    def where(self, path: Path, *, key: bool = False) -> str:
        """``file:line:column`` of the deepest known prefix of ``path``."""
        table = self.keys if key else self.values
        for cut in range(len(path), -1, -1):
            prefix = tuple(path[:cut])
            pos = table.get(prefix) or self.values.get(prefix)
            if pos is not None:
                return f"{self.file}:{pos.line}:{pos.column}"
        return self.file


def _mark(node: yaml.Node) -> Position:
    return Position(node.start_mark.line + 1, node.start_mark.column + 1)


def load_with_positions(text: str, file: str) -> tuple[Any, PositionIndex]:
    """Parse ``text``; return the plain data and its position index.

    Raises MissionError with the file, line and column for syntax errors and duplicate keys.
    """
    _reject_unprintable(text, file)
    loader = yaml.SafeLoader(text)
    try:
        node = loader.get_single_node()
        if node is None:
            raise MissionError("the file is empty; expected a mission mapping", where=f"{file}:1:1")
        data = loader.construct_document(node)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{file}:{mark.line + 1}:{mark.column + 1}" if mark else file
        problem = (exc.problem or exc.context or "invalid YAML").strip()
        raise MissionError(f"YAML syntax error: {problem}", where=where) from None
    except yaml.YAMLError as exc:
        raise MissionError(f"YAML error: {exc}", where=file) from None
    finally:
        loader.dispose()
    index = PositionIndex(file, {}, {})
    _walk(node, (), index)
    return data, index


def _reject_unprintable(text: str, file: str) -> None:
    """YAML forbids most control characters; PyYAML says so without a line, so we find it."""
    match = yaml.reader.Reader.NON_PRINTABLE.search(text)
    if match:
        line = text.count("\n", 0, match.start()) + 1
        column = match.start() - (text.rfind("\n", 0, match.start()) + 1) + 1
        raise MissionError(f"YAML syntax error: character {match.group()!r} is not allowed in a YAML file",
                           where=f"{file}:{line}:{column}")


def _walk(node: yaml.Node, path: Path, index: PositionIndex) -> None:
    index.values[path] = _mark(node)
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, Position] = {}
        for key_node, value_node in node.value:
            key = _construct(key_node)
            if key in seen:
                first = seen[key]
                dotted = ".".join(str(p) for p in (*path, key))
                raise MissionError(
                    f"duplicate key (first defined at line {first.line}); remove one of them",
                    where=f"{index.file}:{_mark(key_node).line}:{_mark(key_node).column}",
                    field=dotted,
                )
            seen[key] = _mark(key_node)
            index.keys[(*path, key)] = _mark(key_node)
            _walk(value_node, (*path, key), index)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, (*path, i), index)


def _construct(node: yaml.Node) -> Any:
    loader = yaml.SafeLoader("")
    try:
        value = loader.construct_object(node, deep=True)
        return value if isinstance(value, (str, int, float, bool, type(None))) else repr(value)
    finally:
        loader.dispose()
