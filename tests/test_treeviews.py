"""Tree views: `mission show` as text, dot, SVG and BehaviorTree.CPP XML that BT.CPP itself loads."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import behaviortreepy as bt
import pydot
import pytest

from missions.commands.cli import mission_main
from missions.compiler import compile_mission
from missions.loader import load_mission
from missions.treeviews import flatten, ports, to_btcpp_xml, to_dot, to_svg

ROOT = Path(__file__).resolve().parents[1]
MISSIONS = sorted(p.name for p in (ROOT / "missions").glob("*.yaml") if not p.name.startswith("_"))  # not scratch files


def tree(name: str = "lab.yaml"):
    return compile_mission(load_mission(ROOT / "missions" / name)).root


def _strip_ports(behavior_tree: ET.Element) -> None:
    for el in behavior_tree.iter():
        if el is behavior_tree:
            continue
        for key in [k for k in el.attrib if k != "name"]:
            del el.attrib[key]


@pytest.mark.parametrize("name", MISSIONS)
def test_xml_is_behaviortree_cpp_v4_that_bt_cpp_loads_and_ticks(name: str) -> None:
    root = tree(name)
    doc = ET.fromstring(to_btcpp_xml(root))
    assert doc.tag == "root" and doc.get("BTCPP_format") == "4"
    main = doc.find("BehaviorTree")
    assert main is not None and doc.get("main_tree_to_execute") == main.get("ID")
    model = {m.get("ID"): m for m in doc.find("TreeNodesModel")}
    # every port on a node is declared, with that node's kind, in the TreeNodesModel Groot2 reads
    for el in main.iter():
        if el.tag in model:
            declared = {p.get("name") for p in model[el.tag].findall("input_port")}
            assert set(el.attrib) - {"name"} <= declared, el.tag
    assert {m.tag for m in model.values()} <= {"Action", "Condition", "Decorator"}
    # the same nodes, in the same order, as the py_trees tree
    exported = [el.get("name") for el in main.iter() if el is not main]
    assert exported == [n.name for n in flatten(root)]
    # BehaviorTree.CPP parses the tree (node types, nesting, controls) and ticks it; its Python
    # bindings register leaves without ports, so the port attributes are checked above instead
    factory = bt.BehaviorTreeFactory()
    for node_id, m in model.items():
        if m.tag == "Condition":
            factory.register_simple_condition(node_id, lambda node: bt.NodeStatus.FAILURE)
        else:
            factory.register_simple_action(node_id, lambda node: bt.NodeStatus.SUCCESS)
    _strip_ports(main)
    loaded = factory.create_tree_from_text(ET.tostring(doc, encoding="unicode"))
    assert loaded.tick_once() == bt.NodeStatus.SUCCESS  # Perceive, then Follow line (every condition false)


def test_bt_cpp_refuses_xml_with_an_undeclared_node() -> None:
    # the check above can fail: BT.CPP rejects a tree naming a leaf it does not know
    doc = ET.fromstring(to_btcpp_xml(tree()))
    _strip_ports(doc.find("BehaviorTree"))
    factory = bt.BehaviorTreeFactory()
    with pytest.raises(RuntimeError, match="Perceive"):
        factory.create_tree_from_text(ET.tostring(doc, encoding="unicode"))


def test_xml_maps_memory_onto_bt_cpp_controls_and_carries_the_mission_settings() -> None:
    doc = ET.fromstring(to_btcpp_xml(tree()))
    by_name = {el.get("name"): el for el in doc.find("BehaviorTree").iter()}
    assert by_name["Lab mail round"].tag == "ReactiveSequence"  # memory=False: re-ticked from the start
    assert by_name["Behave"].tag == "ReactiveFallback"
    assert by_name["Deliver"].tag == "Sequence"  # memory=True: resumes the running child
    assert by_name["Camera stale?"].attrib["max_age_s"] == "0.3"
    follow = by_name["Follow line"].attrib
    assert follow["cruise_speed"] == "0.26" and follow["controller_kind"] == "pd"
    # no value looks like a BT.CPP blackboard pointer ({key})
    assert not any(v.startswith("{") and v.endswith("}") for el in by_name.values() for v in el.attrib.values())
    model = {m.get("ID"): m for m in doc.find("TreeNodesModel")}
    described = {p.get("name"): p.text for p in model["FollowLine"].findall("input_port")}
    assert described["cruise_speed"] == "Forward speed, m/s."


@pytest.mark.parametrize("direction", ["down", "right", "auto"])
def test_svg_draws_every_node_without_graphviz_and_no_boxes_overlap(direction: str) -> None:
    root = tree()
    svg = ET.fromstring(to_svg(root, direction))
    ns = {"s": "http://www.w3.org/2000/svg"}
    texts = [t.text for t in svg.findall("s:text", ns)]
    names = [n.name for n in flatten(root)]
    assert all(name in texts for name in names)
    boxes = [(float(b.get("x")), float(b.get("y")), float(b.get("width")), float(b.get("height")))
             for b in svg.findall("s:rect", ns)[1:]]  # the first is the background
    assert len(boxes) == len(names)
    for i, (x, y, w, h) in enumerate(boxes):
        assert x >= 0 and y >= 0 and x + w <= float(svg.get("width")) and y + h <= float(svg.get("height"))
        for (x2, y2, w2, h2) in boxes[i + 1:]:
            assert x + w <= x2 or x2 + w2 <= x or y + h <= y2 or y2 + h2 <= y, "two boxes overlap"
    if direction == "auto":  # the lab tree is too wide top-down for a page: drawn left to right
        assert float(svg.get("width")) <= 1200 < float(ET.fromstring(to_svg(root, "down")).get("width"))


@pytest.mark.filterwarnings("ignore:.*deprecated")  # pydot's own parser uses old pyparsing names
def test_dot_is_graphviz_text_with_every_node_and_edge() -> None:
    root = tree()
    (graph,) = pydot.graph_from_dot_data(to_dot(root))
    nodes = flatten(root)
    assert len(graph.get_edges()) == len(nodes) - 1
    labels = [n.get_label().strip('"') for n in graph.get_nodes() if n.get_label()]
    assert all(any(label.endswith(n.name) for label in labels) for n in nodes)  # memory composites get a prefix


def test_leaf_ports_are_the_leaf_configuration() -> None:
    by_name = {n.name: n.behaviour for n in flatten(tree())}
    turn = {p.name: p.value for p in ports(by_name["Turn to office"])}
    assert float(turn["deg"]) == 90.0 and turn["rate"] == "1.82"  # the node type's settings (behaviours/registry.py)
    assert ports(by_name["New patch?"]) == []


@pytest.mark.parametrize("flag,check", [
    ("--xml", lambda out: out.startswith('<?xml') and 'BTCPP_format="4"' in out),
    ("--svg", lambda out: out.startswith("<svg") and out.rstrip().endswith("</svg>")),
    ("--dot", lambda out: out.startswith("digraph")),
])
def test_mission_show_renders_the_tree(flag: str, check, capsys: pytest.CaptureFixture[str]) -> None:
    assert mission_main(["show", str(ROOT / "missions" / "lab.yaml"), flag]) == 0
    assert check(capsys.readouterr().out)


def test_mission_show_prints_the_unicode_tree(capsys: pytest.CaptureFixture[str]) -> None:
    assert mission_main(["show", str(ROOT / "missions" / "lab.yaml")]) == 0
    out = capsys.readouterr().out
    assert "Lab mail round" in out and "Follow line" in out and "Double-check colour" in out
