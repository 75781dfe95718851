"""Trees in the mission: a ``tree:`` section, or a BehaviorTree.CPP v4 XML file (what Groot2 saves).

Both are read into the same :class:`Element` form and built by one function, :func:`build`,
from BT.CPP's controls and decorators and this product's registered node types
(:mod:`behaviours.registry`). A node in YAML is a registered type's name, or a one-key
mapping from a tag to its attributes::

    tree:
      ReactiveSequence:
        name: My mission
        children:
          - Perceive
          - ReactiveFallback:
              children:
                - ReactiveSequence: {children: [MissionDone, {Halt: {status: success}}]}
                - RetryUntilSuccessful: {num_attempts: 2, child: {CrossPatch: {speed: 0.1}}}
                - FollowLine: {name: Follow line, cruise_speed: 0.2}

Controls: ``Sequence`` (resumes its running child), ``ReactiveSequence`` (re-checks from its
first child every tick), ``Fallback`` / ``ReactiveFallback`` likewise, ``Parallel``
(``success_count``: -1 all, 1 one). Decorators: ``Inverter``, ``RetryUntilSuccessful``
(``num_attempts``), ``Repeat`` (``num_cycles``), ``Timeout`` (``msec``, on the HAL clock).
A leaf's attributes override single settings of its node type, which otherwise come from the
mission's sections; in XML a nested setting is spelled with underscores (``controller_kp``),
as ``mission show --xml`` writes it. Every mistake is a located error: YAML file:line:column
and field, or the XML element's line.

Why not py_trees' own XML parser (py_trees.parsers.behaviour_tree_xml): its leaves must be
``PortsMixin`` classes whose ports live on py_trees' process-global blackboard, it knows no
``ReactiveSequence``/``ReactiveFallback`` (it reads BT.CPP's reactive controls as plain ones
with a non-standard ``memory`` attribute), and ElementTree keeps no line numbers, so its
errors cannot point at the element. This reader is small, refuses DOCTYPEs and entities, and
bounds the number of nodes.
"""

from __future__ import annotations

import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args, get_origin
from xml.parsers import expat

import py_trees
import pydantic
import yaml
from pydantic import BaseModel

from behaviours.decorators import HalTimeout
from behaviours.registry import BuildContext, node_type, node_types
from behaviours.registry import build as build_node
from missions.errors import MissionError
from missions.limits import MAX_TREE_FILE_BYTES, MAX_TREE_NODES

Status = py_trees.common.Status

#: BT.CPP control nodes -> (py_trees composite, memory).
CONTROLS = {"Sequence": True, "ReactiveSequence": False, "Fallback": True, "ReactiveFallback": False}
PARALLEL = "Parallel"
#: BT.CPP decorators -> their one attribute (and its meaning).
DECORATORS = {"Inverter": None, "RetryUntilSuccessful": "num_attempts", "Repeat": "num_cycles", "Timeout": "msec"}


@dataclass
class Element:
    """One node as written: its tag, its attributes, its children, and where it was written."""

    tag: str
    attrs: dict[str, Any]
    children: list[Element] = field(default_factory=list)
    where: str = ""
    field: str = ""  # dotted YAML path (tree.children.2), or "" in XML
    from_xml: bool = False  # attribute values are text, to be read by the setting's type


class _Located(Exception):
    def __init__(self, message: str, element: Element, attribute: str = "") -> None:
        super().__init__(message)
        self.element, self.attribute = element, attribute


# ------------------------------------------------------------------------- YAML


def from_yaml(value: Any, where: Any, path: tuple[Any, ...] = ("tree",)) -> Element:
    """The ``tree:`` section as elements; ``where(path)`` gives file:line:column of a YAML path."""
    count = [0]

    def node(v: Any, p: tuple[Any, ...]) -> Element:
        count[0] += 1
        if count[0] > MAX_TREE_NODES:
            raise MissionError(f"the tree has more than {MAX_TREE_NODES} nodes (the limit)", where=where(p),
                               field=_dotted(p))
        if isinstance(v, str):
            return Element(v, {}, [], where(p), _dotted(p))
        if not (isinstance(v, dict) and len(v) == 1):
            raise MissionError("expected a node: a node type's name, or {Type: {attributes}}", where=where(p),
                               field=_dotted(p))
        (tag, attrs), = v.items()
        tag = str(tag)
        attrs = {} if attrs is None else attrs
        if not isinstance(attrs, dict):
            raise MissionError(f"expected the attributes of {tag} as a mapping, got {type(attrs).__name__}",
                               where=where((*p, tag)), field=_dotted((*p, tag)))
        children: list[Element] = []
        plain = {}
        for key, item in attrs.items():
            if key == "children":
                if not isinstance(item, list):
                    raise MissionError("expected a list of nodes", where=where((*p, tag, key)),
                                       field=_dotted((*p, tag, key)))
                children += [node(c, (*p, tag, key, i)) for i, c in enumerate(item)]
            elif key == "child":
                children.append(node(item, (*p, tag, key)))
            else:
                plain[str(key)] = item
        return Element(tag, plain, children, where((*p, tag)), _dotted((*p, tag)))

    return node(value, path)


def _dotted(path: tuple[Any, ...]) -> str:
    return ".".join(str(p) for p in path)


# -------------------------------------------------------------------------- XML


def from_xml(path: Path) -> Element:
    """The main tree of a BT.CPP v4 XML file (``main_tree_to_execute``), SubTrees inlined."""
    file = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise MissionError(f"cannot read the tree file ({exc.strerror or exc})", where=file) from None
    if len(data) > MAX_TREE_FILE_BYTES:
        raise MissionError(f"the tree file is {len(data)} bytes; expected at most {MAX_TREE_FILE_BYTES}", where=file)
    root = _parse_xml(data, file)
    if root.tag != "root":
        raise MissionError(f"expected a <root BTCPP_format=\"4\"> element, found <{root.tag}>", where=root.where)
    trees = {c.attrs.get("ID", ""): c for c in root.children if c.tag == "BehaviorTree"}
    if not trees:
        raise MissionError("expected at least one <BehaviorTree ID=...>", where=root.where)
    main = root.attrs.get("main_tree_to_execute") or next(iter(trees))
    if main not in trees:
        raise MissionError(f"main_tree_to_execute '{main}' is not a BehaviorTree here; expected one of "
                           f"{', '.join(trees)}", where=root.where)

    def inline(e: Element, depth: int) -> Element:
        if e.tag == "SubTree":
            ident = e.attrs.get("ID", "")
            if ident not in trees:
                raise MissionError(f"SubTree ID '{ident}' is not a BehaviorTree here", where=e.where)
            if depth > 20:
                raise MissionError("SubTrees nest more than 20 deep (a SubTree that includes itself?)", where=e.where)
            return inline(_only_child(trees[ident]), depth + 1)
        e.children = [inline(c, depth) for c in e.children]
        return e

    return inline(_only_child(trees[main]), 0)


def _only_child(tree: Element) -> Element:
    if len(tree.children) != 1:
        raise MissionError(f"a BehaviorTree holds exactly one root node, found {len(tree.children)}", where=tree.where)
    return tree.children[0]


def _parse_xml(data: bytes, file: str) -> Element:
    parser = expat.ParserCreate()
    stack: list[Element] = []
    top: list[Element] = []
    count = [0]

    def start(tag: str, attrs: dict[str, str]) -> None:
        count[0] += 1
        if count[0] > MAX_TREE_NODES:
            raise MissionError(f"the tree file has more than {MAX_TREE_NODES} elements (the limit)",
                               where=f"{file}:{parser.CurrentLineNumber}")
        e = Element(tag, dict(attrs), [], f"{file}:{parser.CurrentLineNumber}:{parser.CurrentColumnNumber + 1}",
                    "", from_xml=True)
        (stack[-1].children if stack else top).append(e)
        stack.append(e)

    def end(tag: str) -> None:
        stack.pop()

    def no_doctype(*_: Any) -> None:
        raise MissionError("DOCTYPE and entity declarations are not allowed in a tree file",
                           where=f"{file}:{parser.CurrentLineNumber}")

    parser.StartElementHandler = start
    parser.EndElementHandler = end
    parser.StartDoctypeDeclHandler = no_doctype
    parser.EntityDeclHandler = no_doctype
    try:
        parser.Parse(data, True)
    except expat.ExpatError as exc:
        raise MissionError(f"not well-formed XML: {expat.ErrorString(exc.code)}",
                           where=f"{file}:{exc.lineno}:{exc.offset + 1}") from None
    # TreeNodesModel and other metadata are for Groot2; only the trees are built
    return top[0]


# ------------------------------------------------------------------------ build


def build(element: Element, context: BuildContext) -> py_trees.behaviour.Behaviour:
    """The py_trees tree for ``element``; a located :class:`MissionError` for any mistake."""
    try:
        return _build(element, context)
    except _Located as exc:
        e = exc.element
        at = f"{e.field}.{exc.attribute}" if e.field and exc.attribute else e.field
        if e.from_xml and exc.attribute:
            at = f"<{e.tag}> {exc.attribute}"
        elif e.from_xml:
            at = f"<{e.tag}>"
        raise MissionError(str(exc), where=e.where, field=at) from None


def _build(e: Element, context: BuildContext) -> py_trees.behaviour.Behaviour:
    name = str(e.attrs.get("name") or e.tag)
    if e.tag in CONTROLS or e.tag == PARALLEL:
        _only(e, {"name", "success_count", "failure_count"} if e.tag == PARALLEL else {"name"})
        if not e.children:
            raise _Located(f"{e.tag} needs at least one child", e)
        children = [_build(c, context) for c in e.children]
        if e.tag == PARALLEL:
            count = _int(e, "success_count", -1)
            policy = (py_trees.common.ParallelPolicy.SuccessOnAll() if count in (-1, len(children))
                      else py_trees.common.ParallelPolicy.SuccessOnOne() if count == 1 else None)
            if policy is None:
                raise _Located(f"success_count {count}: expected -1 (all children) or 1", e, "success_count")
            return py_trees.composites.Parallel(name=name, policy=policy, children=children)
        cls = py_trees.composites.Sequence if "Sequence" in e.tag else py_trees.composites.Selector
        return cls(name=name, memory=CONTROLS[e.tag], children=children)
    if e.tag in DECORATORS:
        attribute = DECORATORS[e.tag]
        _only(e, {"name", attribute} if attribute else {"name"})
        if len(e.children) != 1:
            raise _Located(f"{e.tag} takes exactly one child, found {len(e.children)}", e)
        child = _build(e.children[0], context)
        if e.tag == "Inverter":
            return py_trees.decorators.Inverter(name=name, child=child)
        value = _int(e, attribute, None)
        if value is None or value < 1:
            raise _Located(f"{attribute}: expected a whole number of at least 1", e, attribute)
        if e.tag == "RetryUntilSuccessful":
            return py_trees.decorators.Retry(name=name, child=child, num_failures=value)
        if e.tag == "Repeat":
            return py_trees.decorators.Repeat(name=name, child=child, num_success=value)
        return HalTimeout(name, child, value / 1000.0)
    if e.tag not in node_types():
        known = ", ".join([*CONTROLS, PARALLEL, *DECORATORS, *sorted(node_types())])
        raise _Located(f"unknown node type '{e.tag}'; expected one of {known}", e)
    if e.children:
        raise _Located(f"{e.tag} is a leaf: it takes no children", e)
    nt = node_type(e.tag)
    attrs = {k: v for k, v in e.attrs.items() if k != "name"}
    params = _leaf_params(e, nt.Params, attrs) if attrs else None
    try:
        return build_node(e.tag, name, context, params)
    except pydantic.ValidationError as exc:
        err = exc.errors(include_url=False)[0]
        loc = ".".join(str(p) for p in err["loc"])
        flat = "_".join(str(p) for p in err["loc"]) if e.from_xml else loc
        raise _Located(f"{err['msg']} (got {_short(err.get('input'))})", e, flat) from None
    except ValueError as exc:
        raise _Located(str(exc), e) from None


def _only(e: Element, allowed: set[str]) -> None:
    for key in e.attrs:
        if key not in allowed:
            raise _Located(f"unknown attribute '{key}' for {e.tag}; expected {', '.join(sorted(allowed))}", e, key)


def _int(e: Element, key: str, default: int | None) -> int | None:
    raw = e.attrs.get(key, default)
    try:
        return None if raw is None else int(raw)
    except (TypeError, ValueError):
        raise _Located(f"{key}: expected a whole number, got {raw!r}", e, key) from None


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


# ------------------------------------------------------ leaf attributes to settings


def _leaf_params(e: Element, model: type[BaseModel] | None, attrs: dict[str, Any]) -> dict[str, Any]:
    if model is None:
        raise _Located(f"{e.tag} takes no settings (it reads the mission's); got {', '.join(attrs)}", e,
                       next(iter(attrs)))
    if not e.from_xml:
        for key in attrs:
            if key not in model.model_fields:
                raise _Located(f"unknown setting '{key}' for {e.tag}; expected one of "
                               f"{', '.join(model.model_fields)}", e, key)
        return dict(attrs)
    out: dict[str, Any] = {}
    for key, raw in attrs.items():
        _place(e, model, key, key, raw, out)
    return out


def _place(e: Element, model: type[BaseModel], key: str, rest: str, raw: str, out: dict[str, Any]) -> None:
    """Put the flattened XML attribute ``rest`` (``controller_kp``) into ``out`` by ``model``'s fields."""
    fields = model.model_fields
    if rest in fields:
        out[rest] = _read(e, key, raw, fields[rest].annotation)
        return
    for name in sorted(fields, key=len, reverse=True):
        sub = _model_of(fields[name].annotation)
        if sub is not None and rest.startswith(name + "_"):
            _place(e, sub, key, rest[len(name) + 1:], raw, out.setdefault(name, {}))
            return
    raise _Located(f"unknown setting '{key}' for {e.tag}", e, key)


def _model_of(annotation: Any) -> type[BaseModel] | None:
    for t in (annotation, *get_args(annotation)):
        t = _strip(t)
        if isinstance(t, type) and issubclass(t, BaseModel):
            return t
    return None


def _strip(tp: Any) -> Any:
    while get_origin(tp) is typing.Annotated:
        tp = get_args(tp)[0]
    return tp


def _read(e: Element, key: str, raw: str, annotation: Any) -> Any:
    """An XML attribute's text as the setting's type: text stays text, the rest reads as YAML."""
    tp = _strip(annotation)
    members = [_strip(a) for a in get_args(tp)] if get_origin(tp) in (typing.Union, types.UnionType) else [tp]
    if any(m is str or get_origin(m) is Literal for m in members) and not any(
            m in (int, float) or get_origin(m) in (list, dict) for m in members):
        return raw
    text = raw.strip()
    if any(get_origin(m) is dict for m in members) and not text.startswith("{"):
        text = "{" + text + "}"  # mission show writes a mapping without its outer braces (BT.CPP reads {..} as a key)
    try:
        return yaml.safe_load(text) if text else None
    except yaml.YAMLError:
        raise _Located(f"cannot read {raw!r} as a value", e, key) from None
