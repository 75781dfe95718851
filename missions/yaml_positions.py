"""Load YAML keeping where every value came from, so errors can say file:line:column.

PyYAML's composer already knows each node's position; we walk the node tree once and
record, for every path of keys/indices, the position of the key and of the value.
Duplicate keys are rejected (PyYAML would silently keep the last one).

A hostile file must not take the machine down: the text is at most ``max_bytes`` long, and
while composing, :class:`_BoundedLoader` counts every node, each alias (``*name``) and merge
(``<<: *name``) as all the nodes it repeats, and refuses the file at the alias or node that
goes past :data:`~missions.limits.MAX_YAML_NODES`, nests deeper than
:data:`~missions.limits.MAX_YAML_DEPTH`, or refers to itself. So constructing the data, the
position index and validation never walk more nodes than that budget (README, Limits).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import yaml

from missions.errors import MissionError
from missions.limits import MAX_MISSION_BYTES, MAX_YAML_DEPTH, MAX_YAML_NODES, too_large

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


def load_with_positions(text: str, file: str, *, max_bytes: int = MAX_MISSION_BYTES) -> tuple[Any, PositionIndex]:
    """Parse ``text``; return the plain data and its position index.

    Raises MissionError with the file, line and column for syntax errors, duplicate keys,
    and files past the limits (size, nodes after aliases, nesting depth).
    """
    if len(text) > max_bytes:
        raise MissionError(too_large("characters", len(text), max_bytes), where=file)
    _reject_unprintable(text, file)
    loader = _BoundedLoader(text)
    index = PositionIndex(file, {}, {})
    try:
        node = loader.get_single_node()
        if node is None:
            raise MissionError("the file is empty; expected a mission mapping", where=f"{file}:1:1")
        _walk(node, (), index)  # before constructing: that flattens merge keys in place
        data = loader.construct_document(node)
    except _LimitError as exc:
        raise MissionError(exc.message, where=f"{file}:{exc.mark.line + 1}:{exc.mark.column + 1}") from None
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        where = f"{file}:{mark.line + 1}:{mark.column + 1}" if mark else file
        problem = (exc.problem or exc.context or "invalid YAML").strip()
        raise MissionError(f"YAML syntax error: {problem}", where=where) from None
    except yaml.YAMLError as exc:
        raise MissionError(f"YAML error: {exc}", where=file) from None
    finally:
        loader.dispose()
    return data, index


class _LimitError(Exception):
    def __init__(self, message: str, mark: Any) -> None:
        super().__init__(message)
        self.message, self.mark = message, mark


class _BoundedLoader(yaml.SafeLoader):
    """SafeLoader that counts nodes as it composes them, aliases as the nodes they repeat.

    Also: a value PyYAML cannot convert (a 5000-digit integer, the 13th month) is a located
    ConstructorError, not a bare ValueError.
    """

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self.nodes = 0
        self.depth = 0
        self._extents: dict[int, tuple[int, int]] = {}  # id(node) -> (nodes, depth) with aliases expanded

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent):
            target = self.anchors.get(event.anchor)
            if target is not None:
                if target.end_mark is None:  # still being composed: *a inside &a
                    raise _LimitError(f"the alias *{event.anchor} is inside the node it repeats, which would "
                                      "never end; write the value out", event.start_mark)
                nodes, depth = self._extent(target)
                self._count(nodes, self.depth + depth, event.start_mark, f" (the alias *{event.anchor} repeats {nodes})")
            return super().compose_node(parent, index)
        self._count(1, self.depth + 1, event.start_mark, "")
        self.depth += 1
        try:
            return super().compose_node(parent, index)
        finally:
            self.depth -= 1

    def _count(self, nodes: int, depth: int, mark: Any, why: str) -> None:
        self.nodes += nodes
        if self.nodes > MAX_YAML_NODES:
            limit = f"{MAX_YAML_NODES:,}".replace(",", " ")
            raise _LimitError(f"the YAML holds more than {limit} nodes{why}, counting each alias and merge key "
                              f"as the nodes it repeats; at most {limit} are allowed (README, Limits)", mark)
        if depth > MAX_YAML_DEPTH:
            raise _LimitError(f"the YAML nests {depth} levels deep{' (through an alias)' if why else ''}; at most "
                              f"{MAX_YAML_DEPTH} are allowed (README, Limits)", mark)

    def _extent(self, node: yaml.Node) -> tuple[int, int]:
        known = self._extents.get(id(node))
        if known is not None:
            return known
        children: list[yaml.Node] = []
        if isinstance(node, yaml.SequenceNode):
            children = list(node.value)
        elif isinstance(node, yaml.MappingNode):
            children = [n for pair in node.value for n in pair]
        nodes, depth = 1, 1
        for child in children:
            n, d = self._extent(child)
            nodes += n
            depth = max(depth, d + 1)
            if nodes > MAX_YAML_NODES:
                break  # already too many: no need to count on
        self._extents[id(node)] = (nodes, depth)
        return nodes, depth

    def construct_object(self, node: yaml.Node, deep: bool = False) -> Any:
        try:
            return super().construct_object(node, deep)
        except (ValueError, OverflowError) as exc:
            raise yaml.constructor.ConstructorError(None, None, f"cannot read this value ({exc})",
                                                    node.start_mark) from None


def _reject_unprintable(text: str, file: str) -> None:
    """YAML forbids most control characters; PyYAML says so without a line, so we find it."""
    match = yaml.reader.Reader.NON_PRINTABLE.search(text)
    if match:
        line = text.count("\n", 0, match.start()) + 1
        column = match.start() - (text.rfind("\n", 0, match.start()) + 1) + 1
        raise MissionError(f"YAML syntax error: character {match.group()!r} is not allowed in a YAML file",
                           where=f"{file}:{line}:{column}")


MERGE = "tag:yaml.org,2002:merge"


def _merged(value_node: yaml.Node) -> list[tuple[yaml.Node, yaml.Node]]:
    """The (key, value) pairs a merge key brings in, first-wins order (YAML merge semantics).

    Anything but a mapping or a list of mappings is left for the constructor to refuse, located.
    """
    mappings = value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
    pairs: list[tuple[yaml.Node, yaml.Node]] = []
    for mapping in mappings:
        if isinstance(mapping, yaml.MappingNode):
            own = [(k, v) for k, v in mapping.value if k.tag != MERGE]
            pairs += own + [p for k, v in mapping.value if k.tag == MERGE for p in _merged(v)]
    return pairs


def _walk(node: yaml.Node, path: Path, index: PositionIndex) -> None:
    index.values[path] = _mark(node)
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, Position] = {}
        merges = [v for k, v in node.value if k.tag == MERGE]
        for key_node, value_node in node.value:
            if key_node.tag == MERGE:
                continue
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
        for key_node, value_node in (pair for merge in merges for pair in _merged(merge)):
            key = _construct(key_node)
            if key not in seen:  # the mapping's own keys, then earlier merges, win
                seen[key] = _mark(key_node)
                index.keys[(*path, key)] = _mark(key_node)
                _walk(value_node, (*path, key), index)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _walk(item, (*path, i), index)


def _construct(node: yaml.Node) -> Any:
    loader = _BoundedLoader("")
    try:
        value = loader.construct_object(node, deep=True)
        return value if isinstance(value, (str, int, float, bool, type(None))) else repr(value)
    finally:
        loader.dispose()
