"""Trees in the mission: YAML and BT.CPP XML (the Groot2 round trip), and a check that catches everything."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import py_trees
import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from missions.backends import open_backend
from missions.compiler import compile_mission
from missions.errors import MissionError
from missions.loader import load_mission
from missions.runner import run_mission
from missions.treeviews import to_btcpp_xml

ROOT = Path(__file__).resolve().parents[1]
LAB = ROOT / "missions" / "lab.yaml"


def mission_cli(*args: str, cwd: Path = ROOT) -> subprocess.CompletedProcess[str]:
    code = "import sys; from missions.commands.cli import mission_main; sys.exit(mission_main(sys.argv[1:]))"
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True, text=True, timeout=120)


def lab_copy(tmp_path: Path, **changes: object) -> Path:
    data = yaml.safe_load(LAB.read_text())
    data.update(changes)
    path = tmp_path / "lab_copy.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def summary(path: Path, seed: int) -> dict:
    mission = load_mission(path)
    result = run_mission(compile_mission(mission), open_backend(mission, name="sim", seed=seed))
    return result.summary()


def exported(path: Path) -> str:
    return "\n".join(line for line in to_btcpp_xml(compile_mission(load_mission(path)).root).splitlines()
                     if not line.startswith("<!--"))


def test_mission_show_xml_round_trips_and_delivers_what_lab_yaml_delivers(tmp_path: Path) -> None:
    proc = mission_cli("show", "--xml", str(LAB))
    assert proc.returncode == 0, proc.stderr
    (tmp_path / "t.xml").write_text(proc.stdout)
    copy = lab_copy(tmp_path, tree="t.xml")
    assert exported(copy) == exported(LAB)  # the same tree, every setting included
    ours, theirs = summary(LAB, 1), summary(copy, 1)
    for key in ("outcome", "delivered", "readings", "true_offices"):
        assert ours[key] == theirs[key], key


def test_a_hand_edited_xml_tree_runs_as_edited(tmp_path: Path) -> None:
    xml = mission_cli("show", "--xml", str(LAB)).stdout
    # reorder: the line search before patch crossing; add a retry around the crossing; slower line following
    search = re.search(r'\s*<Sequence name="Search line">.*?</Sequence>', xml, re.S).group(0)
    xml = xml.replace(search, "")
    cross = re.search(r'(\s*)<Sequence name="Cross patch">(.*?)</Sequence>', xml, re.S)
    retried = (f'{search}{cross.group(1)}<RetryUntilSuccessful name="Retry crossing" num_attempts="2">'
               f'{cross.group(1)}<Sequence name="Cross patch">{cross.group(2)}</Sequence>'
               f'{cross.group(1)}</RetryUntilSuccessful>')
    xml = xml.replace(cross.group(0), retried)
    xml = re.sub(r'(<FollowLine name="Follow line"[^>]*?) cruise_speed="[0-9.]+"', r'\1 cruise_speed="0.15"', xml)
    (tmp_path / "edited.xml").write_text(xml)
    copy = lab_copy(tmp_path, tree="edited.xml")
    root = compile_mission(load_mission(copy)).root
    behave = [c.name for c in root.children[1].children]
    assert behave.index("Search line") < behave.index("Retry crossing")
    retry = next(n for n in root.iterate() if n.name == "Retry crossing")
    assert isinstance(retry, py_trees.decorators.Retry) and retry.num_failures == 2
    follow = next(n for n in root.iterate() if n.name == "Follow line")
    assert follow.cfg.cruise_speed == 0.15
    s = summary(copy, 1)
    assert s["outcome"] == "completed" and s["delivered"] == [4, 6, 8] and not s["false_deliveries"]


def test_a_tree_section_composes_registered_nodes(tmp_path: Path) -> None:
    tree = {"ReactiveSequence": {"name": "Mine", "children": [
        "Perceive",
        {"ReactiveFallback": {"name": "Behave", "children": [
            {"ReactiveSequence": {"name": "Finish", "children": [{"MissionDone": {"time_s": 3}},
                                                                 {"Halt": {"status": "success"}}]}},
            {"Timeout": {"msec": 60000, "child": {"FollowLine": {"name": "Follow", "cruise_speed": 0.1}}}},
        ]}}]}}
    copy = lab_copy(tmp_path, tree=tree)
    proc = mission_cli("show", str(copy))
    assert proc.returncode == 0 and "Mine" in proc.stdout and "Follow" in proc.stdout
    s = summary(copy, 1)
    assert s["outcome"] == "failed" and "time limit of 3 s" in s["reason"]  # ran its 3 s, then stopped
    assert 3.0 <= s["sim_time_s"] < 3.2


@pytest.mark.parametrize("tree, expected", [
    ({"ReactiveSequence": {"children": ["Perceive", "FollowTheLine"]}}, "unknown node type 'FollowTheLine'"),
    ({"ReactiveSequence": {"children": [{"FollowLine": {"cruise_speed": 0.9}}]}}, "cruise_speed: Input should be less"),
    ({"ReactiveSequence": {"children": [{"FollowLine": {"cruise_sped": 0.1}}]}}, "unknown setting 'cruise_sped'"),
    ({"Inverter": {"name": "x"}}, "Inverter takes exactly one child"),
    ({"ReactiveSequence": {"children": []}}, "needs at least one child"),
    ({"Repeat": {"num_cycles": "many", "child": "Perceive"}}, "num_cycles: expected a whole number"),
    ([1, 2], "tree"),
])
def test_tree_mistakes_are_located_errors(tmp_path: Path, tree: object, expected: str) -> None:
    copy = lab_copy(tmp_path, tree=tree)
    proc = mission_cli("check", str(copy))
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert expected in proc.stderr and re.search(rf"{re.escape(str(copy))}:\d+:\d+: tree", proc.stderr), proc.stderr


def test_xml_mistakes_name_the_element_line(tmp_path: Path) -> None:
    xml = mission_cli("show", "--xml", str(LAB)).stdout
    lines = xml.splitlines()
    i = next(k for k, line in enumerate(lines) if "<FollowLine " in line)
    lines[i] = lines[i].replace("<FollowLine ", "<FollowTheLine ", 1)
    (tmp_path / "t.xml").write_text("\n".join(lines))
    proc = mission_cli("check", str(lab_copy(tmp_path, tree="t.xml")))
    assert proc.returncode == 2 and f"t.xml:{i + 1}:" in proc.stderr and "FollowTheLine" in proc.stderr
    (tmp_path / "t.xml").write_text('<?xml version="1.0"?>\n<!DOCTYPE r [<!ENTITY a "aaaa">]>\n<root/>')
    proc = mission_cli("check", str(lab_copy(tmp_path, tree="t.xml")))
    assert proc.returncode == 2 and "DOCTYPE" in proc.stderr and "t.xml:2" in proc.stderr


_names = st.sampled_from(["Perceive", "FollowLine", "Sequence", "ReactiveFallback", "Inverter", "Timeout", "Halt",
                          "RetryUntilSuccessful", "Parallel", "Nope", "DriveFor", "TurnBy", "MissionDone"])
_values = st.one_of(st.integers(-5, 5), st.floats(-2, 2, allow_nan=False), st.text(max_size=4), st.booleans(),
                    st.none())
_nodes = st.recursive(
    st.one_of(_names, st.builds(lambda n, a: {n: a}, _names, st.dictionaries(st.sampled_from(
        ["name", "speed", "s", "deg", "msec", "num_attempts", "status", "cruise_speed", "x"]), _values, max_size=3))),
    lambda children: st.builds(lambda n, c, k: {n: {k: c}}, _names, st.lists(children, max_size=3),
                               st.sampled_from(["children", "child"])),
    max_leaves=8)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(tree=_nodes)
def test_fuzzed_tree_sections_give_located_errors_never_a_traceback(tmp_path: Path, tree: object) -> None:
    copy = lab_copy(tmp_path, tree=tree)
    try:
        compile_mission(load_mission(copy))
    except MissionError as exc:
        assert str(copy) in str(exc) and "\n" not in str(exc)


# ---------------------------------------------------------------- mission check


def test_mission_check_builds_the_world_and_reports_every_schema_error(tmp_path: Path) -> None:
    data = yaml.safe_load(LAB.read_text())
    data["line_following"]["cruise_sped"] = 0.1
    data["delivery"]["turn_deg"] = 500
    data["sim"]["world"]["patch_length_m"] = 1.9  # 12 patches of 1.9 m do not fit the loop
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = mission_cli("check", str(path))
    errors = [line for line in proc.stderr.splitlines() if line.startswith("mission: error:")]
    assert proc.returncode == 2 and len(errors) == 2, proc.stderr  # both schema errors, each on its line
    assert "cruise_sped" in errors[0] and "turn_deg" in errors[1]
    del data["line_following"]["cruise_sped"]
    data["delivery"]["turn_deg"] = 90
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = mission_cli("check", str(path))
    assert proc.returncode == 2 and "do not fit on the straights" in proc.stderr
    assert re.search(rf"{re.escape(str(path))}:\d+:\d+: sim.world", proc.stderr)


def test_mission_check_refuses_a_floor_image_that_does_not_match_the_map(tmp_path: Path) -> None:
    data = yaml.safe_load((ROOT / "missions" / "lab_floor.yaml").read_text())
    data["map"]["offices"] = data["map"]["offices"][:11]
    data["targets"] = [4, 6, 8]
    data["sim"]["world"]["image"] = str(ROOT / "missions" / data["sim"]["world"]["image"])
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = mission_cli("check", str(path))
    assert proc.returncode == 2 and "sim.world" in proc.stderr and "Traceback" not in proc.stderr


def test_mission_check_warns_about_a_map_that_can_never_localize(tmp_path: Path) -> None:
    data = yaml.safe_load(LAB.read_text())
    data["map"]["offices"] = ["green", "orange", "blue"] * 4
    data["targets"] = [4]
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = mission_cli("check", str(path))
    assert proc.returncode == 0 and "never localize" in proc.stderr and "never localizes" in proc.stdout
    assert "localizes after 3 readings at best" in mission_cli("check", str(LAB)).stdout


def test_the_localization_limit_is_the_shortest_unique_window() -> None:
    from localization.map_limits import readings_to_localize_at_best

    assert readings_to_localize_at_best(list("GOGYBGOYBBOY")) == 3
    assert readings_to_localize_at_best(list("GOB")) == 1
    assert readings_to_localize_at_best(list("GOGO")) is None
    assert readings_to_localize_at_best(list("GGGO")) == 3


def test_mission_check_refuses_a_missing_floor_image_and_a_capability_the_backend_lacks(tmp_path: Path) -> None:
    data = yaml.safe_load((ROOT / "missions" / "lab_floor.yaml").read_text())
    data["sim"]["world"]["image"] = "worlds/nowhere.png"
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = mission_cli("check", str(path))
    assert proc.returncode == 2 and "sim.world.image" in proc.stderr and "nowhere.png" in proc.stderr
    data = yaml.safe_load(LAB.read_text())
    data["robot"]["backend"] = "dynamixel"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    proc = mission_cli("check", str(path))
    assert proc.returncode == 2 and "safety.lift" in proc.stderr and "'dynamixel' backend" in proc.stderr


def test_the_readme_tree_and_tasks_examples_load(tmp_path: Path) -> None:
    readme = (ROOT / "README.md").read_text()
    tree = yaml.safe_load(re.search(r"### Trees: your own.*?```yaml\n(.*?)```", readme, re.S).group(1))["tree"]
    root = compile_mission(load_mission(lab_copy(tmp_path, tree=tree))).root
    assert root.name == "Patrol"
    tasks = yaml.safe_load(re.search(r"### Tasks: what to do where.*?```yaml\n(.*?)```", readme, re.S).group(1))
    shipped = yaml.safe_load((ROOT / "missions" / "lab_tasks.yaml").read_text())
    assert tasks == {"tasks": shipped["tasks"], "finish": shipped["finish"]}


def test_a_tree_beyond_the_node_limit_is_refused_at_the_node_that_passes_it(tmp_path: Path) -> None:
    from missions.limits import MAX_TREE_NODES

    tree = {"Sequence": {"children": ["Perceive"] * (MAX_TREE_NODES + 5)}}
    with pytest.raises(MissionError, match=f"more than {MAX_TREE_NODES} nodes"):
        compile_mission(load_mission(lab_copy(tmp_path, tree=tree)))


def test_a_timeout_keeps_the_hal_clock_and_stops_its_child(tmp_path: Path) -> None:
    from missions.testing import SimRig

    tree = {"Timeout": {"msec": 1500, "child": {"DriveFor": {"speed": 0.1, "s": 10}}}}
    rig = SimRig.from_mission(lab_copy(tmp_path, tree=tree), seed=1)
    root = compile_mission(rig.mission).root
    assert rig.run(root, seconds=5.0) == py_trees.common.Status.FAILURE
    assert 1.5 <= rig.hal.now() < 1.6 and rig.hal.last_command == (0.0, 0.0)
