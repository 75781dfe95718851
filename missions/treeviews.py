"""Views of a compiled mission tree: unicode text, Graphviz dot, SVG, BehaviorTree.CPP XML.

The SVG is laid out here (a tidy top-down tree), so no Graphviz binary is needed. The XML
is BehaviorTree.CPP v4 (``BTCPP_format="4"``) with a ``TreeNodesModel``, so Groot2 opens it:
py_trees composites map onto BT.CPP's built-in controls (a sequence without memory is BT.CPP's
``ReactiveSequence``, with memory its ``Sequence``; selectors likewise ``ReactiveFallback`` /
``Fallback``); each leaf is its class, its configuration the node's input ports.
"""

from __future__ import annotations

import enum
import json
import re
from dataclasses import dataclass, field
from typing import Any
from xml.sax.saxutils import escape, quoteattr

import py_trees
from pydantic import BaseModel

from behaviours.base import Condition
from behaviours.decorators import HalTimeout

Behaviour = py_trees.behaviour.Behaviour
#: Attributes every py_trees behaviour has; the rest of a leaf's public attributes are its configuration.
_BASE_ATTRS = frozenset(vars(py_trees.behaviours.Success("x"))) | {"current_child", "memory", "policy"}


@dataclass
class TreeNode:
    """One node of the tree, depth-first order (root first); ``id`` is the index in that order."""

    id: int
    name: str
    kind: str  # Sequence | Selector | Parallel | Decorator | Condition | Action
    memory: bool
    parent: int | None
    depth: int
    behaviour: Behaviour
    children: list[int] = field(default_factory=list)

    @property
    def btcpp(self) -> str:
        """The BehaviorTree.CPP node ID this node exports as."""
        if self.kind == "Sequence":
            return "Sequence" if self.memory else "ReactiveSequence"
        if self.kind == "Selector":
            return "Fallback" if self.memory else "ReactiveFallback"
        if self.kind == "Parallel":
            return "Parallel"
        if self.kind == "Decorator" and isinstance(self.behaviour, py_trees.decorators.Inverter):
            return "Inverter"
        if isinstance(self.behaviour, py_trees.decorators.Retry):
            return "RetryUntilSuccessful"
        if isinstance(self.behaviour, py_trees.decorators.Repeat):
            return "Repeat"
        if isinstance(self.behaviour, HalTimeout):
            return "Timeout"
        return getattr(self.behaviour, "node_type", None) or type(self.behaviour).__name__


def _kind(b: Behaviour) -> str:
    if isinstance(b, py_trees.composites.Sequence):
        return "Sequence"
    if isinstance(b, py_trees.composites.Selector):
        return "Selector"
    if isinstance(b, py_trees.composites.Parallel):
        return "Parallel"
    if isinstance(b, py_trees.decorators.Decorator):
        return "Decorator"
    if isinstance(b, Condition):
        return "Condition"
    return "Action"


def flatten(root: Behaviour) -> list[TreeNode]:
    """The tree as a list, depth-first, root first."""
    nodes: list[TreeNode] = []

    def visit(b: Behaviour, parent: int | None, depth: int) -> None:
        node = TreeNode(len(nodes), b.name, _kind(b), bool(getattr(b, "memory", False)), parent, depth, b)
        nodes.append(node)
        if parent is not None:
            nodes[parent].children.append(node.id)
        for child in b.children:
            visit(child, node.id, depth + 1)

    visit(root, None, 0)
    return nodes


# ------------------------------------------------------------------- text, dot


def unicode_text(root: Behaviour) -> str:
    """The tree as ``mission show`` prints it (py_trees' unicode renderer)."""
    return py_trees.display.unicode_tree(root)


def to_dot(root: Behaviour) -> str:
    """Graphviz dot text (py_trees' renderer: boxes for sequences, octagons for selectors)."""
    return py_trees.display.dot_tree(root, with_qualified_names=False).to_string()


# ------------------------------------------------------------------------- svg

_FONT = 12.0
_CHAR_W = 6.8  # average advance of a 12 px sans-serif character, for box widths
_BOX_H = 40.0
_GAP_X = 14.0
_GAP_Y = 46.0
_MARGIN = 16.0
_STYLE = {  # fill, stroke
    "Sequence": ("#fde2c4", "#c46f12"),
    "Selector": ("#cfe6fb", "#2c6eb5"),
    "Parallel": ("#e5d7f7", "#6b3fb0"),
    "Decorator": ("#e6e6e6", "#666666"),
    "Condition": ("#d9f2d9", "#2e8b3c"),
    "Action": ("#ffffff", "#3a4a5c"),
}
_SYMBOL = {"Sequence": "\u2192", "Selector": "?", "Parallel": "\u21c9", "Decorator": "\u25c7"}


def _box_width(node: TreeNode) -> float:
    return max(len(node.name), len(node.btcpp) * 0.85) * _CHAR_W + 24.0


#: Wider than this top-down, a tree is drawn left to right instead (it stays readable in a README).
MAX_DOWN_WIDTH = 1200.0
_GAP_ROW = 8.0  # between siblings, left-to-right layout
_GAP_COL = 44.0  # between depths, left-to-right layout


def _layout_down(nodes: list[TreeNode], widths: list[float]) -> dict[int, tuple[float, float, float]]:
    """(x, y, width) of each box: depth downwards, siblings side by side, parents centred."""
    span: dict[int, float] = {}

    def measure(i: int) -> float:
        kids = nodes[i].children
        inner = sum(measure(k) for k in kids) + _GAP_X * max(0, len(kids) - 1)
        span[i] = max(widths[i], inner)
        return span[i]

    measure(0)
    centre: dict[int, float] = {}

    def place(i: int, left: float) -> None:
        kids = nodes[i].children
        inner = sum(span[k] for k in kids) + _GAP_X * max(0, len(kids) - 1)
        x = left + (span[i] - inner) / 2.0
        for k in kids:
            place(k, x)
            x += span[k] + _GAP_X
        centre[i] = (centre[kids[0]] + centre[kids[-1]]) / 2.0 if kids else left + span[i] / 2.0

    place(0, _MARGIN)
    return {n.id: (centre[n.id] - widths[n.id] / 2.0, _MARGIN + n.depth * (_BOX_H + _GAP_Y), widths[n.id])
            for n in nodes}


def _layout_right(nodes: list[TreeNode], widths: list[float]) -> dict[int, tuple[float, float, float]]:
    """(x, y, width) of each box: depth to the right in columns, siblings stacked, parents centred."""
    depth = max(n.depth for n in nodes)
    column = [max(widths[n.id] for n in nodes if n.depth == d) for d in range(depth + 1)]
    column_x = [_MARGIN + sum(column[:d]) + d * _GAP_COL for d in range(depth + 1)]
    span: dict[int, float] = {}

    def measure(i: int) -> float:
        kids = nodes[i].children
        inner = sum(measure(k) for k in kids) + _GAP_ROW * max(0, len(kids) - 1)
        span[i] = max(_BOX_H, inner)
        return span[i]

    measure(0)
    middle: dict[int, float] = {}

    def place(i: int, top: float) -> None:
        kids = nodes[i].children
        y = top
        for k in kids:
            place(k, y)
            y += span[k] + _GAP_ROW
        middle[i] = (middle[kids[0]] + middle[kids[-1]]) / 2.0 if kids else top + _BOX_H / 2.0

    place(0, _MARGIN)
    return {n.id: (column_x[n.depth], middle[n.id] - _BOX_H / 2.0, column[n.depth]) for n in nodes}


def to_svg(root: Behaviour, direction: str = "auto") -> str:
    """A standalone SVG of the tree, coloured by node kind.

    ``direction``: "down" (root on top), "right" (root on the left), or "auto": down unless
    that would be wider than :data:`MAX_DOWN_WIDTH` pixels.
    """
    nodes = flatten(root)
    widths = [_box_width(n) for n in nodes]
    boxes = _layout_down(nodes, widths)
    if direction == "right" or (direction == "auto" and
                                max(x + w for x, _, w in boxes.values()) + _MARGIN > MAX_DOWN_WIDTH):
        direction, boxes = "right", _layout_right(nodes, widths)
    width = max(x + w for x, _, w in boxes.values()) + _MARGIN
    legend = ["dashed: re-checked from the first child every tick (reactive); solid: resumes the running child "
              "(memory)", "green: condition; white: action"]
    height = max(y for _, y, _ in boxes.values()) + _BOX_H + _MARGIN + 16.0 * len(legend) + 6.0
    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0f}" height="{height:.0f}" '
           f'viewBox="0 0 {width:.0f} {height:.0f}" font-family="DejaVu Sans, Helvetica, Arial, sans-serif">',
           f"<title>{escape(nodes[0].name)}</title>",
           f'<rect width="{width:.0f}" height="{height:.0f}" fill="white"/>']
    for n in nodes[1:]:
        assert n.parent is not None
        px, py, pw = boxes[n.parent]
        cx, cy, cw = boxes[n.id]
        if direction == "right":
            x0, y0, x1, y1 = px + pw, py + _BOX_H / 2.0, cx, cy + _BOX_H / 2.0
            xm = x0 + _GAP_COL / 2.0
            d = f"M{x0:.1f},{y0:.1f} H{xm:.1f} V{y1:.1f} H{x1:.1f}"
        else:
            x0, y0, x1, y1 = px + pw / 2.0, py + _BOX_H, cx + cw / 2.0, cy
            ym = y0 + _GAP_Y / 2.0
            d = f"M{x0:.1f},{y0:.1f} V{ym:.1f} H{x1:.1f} V{y1:.1f}"
        out.append(f'<path d="{d}" fill="none" stroke="#888" stroke-width="1.2"/>')
    for n in nodes:
        fill, stroke = _STYLE[n.kind]
        x, y, w = boxes[n.id]
        radius = 14.0 if n.kind == "Condition" else 4.0
        dash = ' stroke-dasharray="5,3"' if n.kind in ("Sequence", "Selector") and not n.memory else ""
        out.append(f'<rect x="{x:.1f}" y="{y:.1f}" width="{w:.1f}" height="{_BOX_H:.0f}" rx="{radius}" '
                   f'fill="{fill}" stroke="{stroke}" stroke-width="1.5"{dash}/>')
        kind = f"{_SYMBOL.get(n.kind, '')} {n.btcpp}".strip()
        out.append(f'<text x="{x + w / 2.0:.1f}" y="{y + 14:.1f}" font-size="{_FONT * 0.8:.1f}" fill="{stroke}" '
                   f'text-anchor="middle">{escape(kind)}</text>')
        out.append(f'<text x="{x + w / 2.0:.1f}" y="{y + 31:.1f}" font-size="{_FONT:.0f}" fill="#111" '
                   f'text-anchor="middle">{escape(n.name)}</text>')
    for k, line in enumerate(legend):
        y = height - _MARGIN - 16.0 * (len(legend) - 1 - k)
        out.append(f'<text x="{_MARGIN:.0f}" y="{y:.0f}" font-size="10" fill="#555">{escape(line)}</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ BT.CPP xml

@dataclass(frozen=True)
class Port:
    name: str
    value: str
    type: str
    description: str


def _inline(value: Any) -> str:
    """Flow-style text of a mapping or list; a top-level mapping gets no braces, because
    BT.CPP reads a whole port value in braces as a blackboard entry."""
    def text(v: Any) -> str:
        if isinstance(v, dict):
            return "{" + ", ".join(f"{k}: {text(x)}" for k, x in v.items()) + "}"
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(text(x) for x in v) + "]"
        if isinstance(v, bool):
            return "true" if v else "false"
        return "null" if v is None else str(v)

    if isinstance(value, dict):
        return ", ".join(f"{k}: {text(x)}" for k, x in value.items())
    return text(value)


def _scalar(value: Any) -> tuple[str, str] | None:
    """(text, BT.CPP type) of a plain configuration value, or None if it is not one."""
    if isinstance(value, bool):
        return ("true" if value else "false"), "bool"
    if isinstance(value, int):
        return str(value), "int"
    if isinstance(value, float):
        return repr(value), "double"
    if isinstance(value, str):
        return value, "std::string"
    if isinstance(value, enum.Enum):
        return str(value.name), "std::string"
    if isinstance(value, (list, tuple, dict)):
        plain = json.loads(json.dumps(value, default=lambda o: o.model_dump(mode="json")))
        return _inline(plain), "std::string"
    return None


def _config_ports(prefix: str, value: Any, description: str) -> list[Port]:
    """Ports for one configuration value; a pydantic section becomes one port per field."""
    if value is None:
        return []
    if isinstance(value, BaseModel):
        out: list[Port] = []
        for name, info in type(value).model_fields.items():
            out += _config_ports(f"{prefix}_{name}" if prefix else name, getattr(value, name), info.description or "")
        return out
    converted = _scalar(value)
    return [] if converted is None else [Port(prefix, *converted, description)]


def ports(behaviour: Behaviour) -> list[Port]:
    """A leaf's configuration as BT.CPP input ports.

    Public attributes set in ``__init__`` are the configuration. A pydantic section is spread
    into one port per field, named after the attribute (``line_cfg`` -> ``line_method``; the
    section called ``cfg`` adds no prefix) and described by the mission schema.
    """
    out: list[Port] = []
    settings = getattr(behaviour, "node_settings", None)
    if getattr(behaviour, "node_type", None) is not None:  # built by the registry: its settings are its ports
        return _config_ports("", settings, "") if isinstance(settings, BaseModel) else []
    for attr, value in vars(behaviour).items():
        if attr.startswith("_") or attr in _BASE_ATTRS:
            continue
        prefix = "" if attr == "cfg" else re.sub(r"_(cfg|spec)$", "", attr)
        out += _config_ports(prefix, value, "")
    return out


def tree_id(name: str) -> str:
    """A BehaviorTree ID from a mission name: 'Lab mail round' -> 'LabMailRound'."""
    words = re.findall(r"[A-Za-z0-9]+", name)
    ident = "".join(w[:1].upper() + w[1:] for w in words) or "Mission"
    return ident if ident[0].isalpha() else f"Mission{ident}"


_BUILTIN = {"Sequence", "ReactiveSequence", "Fallback", "ReactiveFallback", "Parallel", "Inverter",
            "RetryUntilSuccessful", "Repeat", "Timeout"}
#: BT.CPP's decorator attributes, from the py_trees decorator they are built as (missions/trees.py).
_DECORATOR_PORTS = {
    "RetryUntilSuccessful": lambda b: ("num_attempts", b.num_failures),
    "Repeat": lambda b: ("num_cycles", b.num_success),
    "Timeout": lambda b: ("msec", round(b.duration_s * 1000)),
}


def to_btcpp_xml(root: Behaviour, source: str = "") -> str:
    """BehaviorTree.CPP v4 XML of the tree, with the TreeNodesModel Groot2 needs."""
    nodes = flatten(root)
    main = tree_id(nodes[0].name)
    models: dict[str, tuple[str, dict[str, Port]]] = {}  # ID -> (Action|Condition|Decorator, ports)
    lines = ['<?xml version="1.0" encoding="UTF-8"?>']
    if source:
        lines.append(f"<!-- {escape(source).replace('--', '- -')} -->")
    lines += [f'<root BTCPP_format="4" main_tree_to_execute="{main}">', f'  <BehaviorTree ID="{main}">']

    def attrs(n: TreeNode) -> str:
        parts = [f"name={quoteattr(n.name)}"]
        if n.kind == "Parallel":
            parts += _parallel_ports(n)
        elif n.btcpp in _DECORATOR_PORTS:
            attr, value = _DECORATOR_PORTS[n.btcpp](n.behaviour)
            parts.append(f'{attr}="{value}"')
        elif n.btcpp not in _BUILTIN:
            node_ports = ports(n.behaviour)
            kind = "Condition" if n.kind == "Condition" else ("Decorator" if n.kind == "Decorator" else "Action")
            known = models.setdefault(n.btcpp, (kind, {}))[1]
            for port in node_ports:
                known.setdefault(port.name, port)
                parts.append(f"{port.name}={quoteattr(port.value)}")
        return " ".join(parts)

    def emit(i: int, indent: int) -> None:
        n = nodes[i]
        pad = "  " * indent
        if n.children:
            lines.append(f"{pad}<{n.btcpp} {attrs(n)}>")
            for k in n.children:
                emit(k, indent + 1)
            lines.append(f"{pad}</{n.btcpp}>")
        else:
            lines.append(f"{pad}<{n.btcpp} {attrs(n)}/>")

    emit(0, 2)
    lines += ["  </BehaviorTree>", "  <TreeNodesModel>"]
    for node_id, (kind, node_ports) in models.items():
        if not node_ports:
            lines.append(f'    <{kind} ID="{node_id}"/>')
            continue
        lines.append(f'    <{kind} ID="{node_id}">')
        for port in node_ports.values():
            lines.append(f'      <input_port name="{port.name}" type="{escape(port.type)}">{escape(port.description)}</input_port>')
        lines.append(f"    </{kind}>")
    lines += ["  </TreeNodesModel>", "</root>"]
    return "\n".join(lines) + "\n"


def _parallel_ports(n: TreeNode) -> list[str]:
    """BT.CPP Parallel thresholds for a py_trees Parallel policy (-1 = all children)."""
    policy = getattr(n.behaviour, "policy", None)
    if isinstance(policy, py_trees.common.ParallelPolicy.SuccessOnOne):
        success = "1"
    elif isinstance(policy, py_trees.common.ParallelPolicy.SuccessOnSelected):
        success = str(len(policy.children))
    else:
        success = "-1"
    return [f'success_count="{success}"', 'failure_count="1"']
