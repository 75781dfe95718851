"""`mission schema`: a JSON Schema editors can use; it accepts the shipped missions, rejects
broken ones the way the loader does, and describes every field."""

from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest
import yaml

from missions.commands.cli import mission_main
from missions.errors import MissionError
from missions.json_schema import mission_json_schema
from missions.loader import load_mission_text

ROOT = Path(__file__).resolve().parents[1]
LAB = (ROOT / "missions" / "lab.yaml").read_text()


@pytest.fixture(scope="module")
def validator() -> jsonschema.Draft202012Validator:
    schema = mission_json_schema()
    jsonschema.Draft202012Validator.check_schema(schema)  # a valid 2020-12 schema itself
    return jsonschema.Draft202012Validator(schema)


SHIPPED = sorted(p.name for p in (ROOT / "missions").glob("*.yaml") if not p.name.startswith("_"))  # not scratch files


@pytest.mark.parametrize("name", SHIPPED)
def test_the_schema_accepts_the_shipped_missions(validator: jsonschema.Draft202012Validator, name: str) -> None:
    data = yaml.safe_load((ROOT / "missions" / name).read_text())
    assert [e.message for e in validator.iter_errors(data)] == []


# The broken examples of tests/test_mission_files.py that are about the file's shape; the rest
# (unknown colour, target not on the map, tables not summing to 1) need `mission check`.
BROKEN = [
    ("typo key", LAB.replace("cruise_speed:", "cruise_sped:"), "cruise_sped"),
    ("speed out of range", LAB.replace("cruise_speed: 0.26", "cruise_speed: 0.5"), "0.26"),
    ("negative probability", LAB.replace("[0.01, 0.03, 0.94, 0.02]", "[-0.01, 0.05, 0.94, 0.02]"), "-0.01"),
    ("unknown method", LAB.replace("method: nearest", "method: nearst"), ""),
    ("wrong type", LAB.replace("tick_hz: 20", "tick_hz: fast"), "fast"),
    ("missing required field", LAB.replace("name: Lab mail round", "nom: Lab mail round"), ""),
    ("unknown section", LAB + "\nextras: {colour: pink}\n", "extras"),
    ("unknown log setting", LAB + "\nlog: {frames_hz: 5, frame_rate: 4}\n", "frame_rate"),
]


@pytest.mark.parametrize("label,text,needle", BROKEN, ids=[b[0] for b in BROKEN])
def test_the_schema_rejects_broken_missions_like_the_loader(validator: jsonschema.Draft202012Validator,
                                                             label: str, text: str, needle: str) -> None:
    assert text != LAB, "the example did not change the mission"
    errors = list(validator.iter_errors(yaml.safe_load(text)))
    assert errors, label
    assert needle in " ".join(str(e.message) for e in errors) + " ".join(str(e.instance) for e in errors)
    with pytest.raises(MissionError):
        load_mission_text(text, "broken.yaml")


def _properties(schema: dict[str, Any]):
    yield "Mission", schema
    yield from schema["$defs"].items()


def test_every_field_has_a_description() -> None:
    schema = mission_json_schema()
    missing = [f"{model}.{field}" for model, node in _properties(schema)
               for field, prop in node.get("properties", {}).items() if not prop.get("description")]
    assert missing == []
    assert schema["$schema"].endswith("2020-12/schema") and schema["description"]


def test_mission_schema_prints_it_or_writes_it(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert mission_main(["schema"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed == mission_json_schema()
    out = tmp_path / "mission.schema.json"
    assert mission_main(["schema", "--out", str(out)]) == 0
    assert json.loads(out.read_text()) == printed


def _leaves(node: Any, path: tuple = ()):
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, (*path, key))
    elif isinstance(node, list):
        for i, value in enumerate(node):
            yield from _leaves(value, (*path, i))
    else:
        yield path, node


DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)  # libyaml where installed: the same document, faster


def _loads(text: str) -> bool:
    try:
        load_mission_text(text, "mission.yaml", base_path=ROOT / "missions" / "lab.yaml")
    except MissionError:
        return False
    return True


def test_targets_true_is_refused_by_the_loader_as_by_the_schema(validator: jsonschema.Draft202012Validator) -> None:
    """Issue 14 item 8: `targets: [true]` was office 1 for `mission check` and an error for the schema."""
    text = LAB.replace("targets: [4, 6, 8]", "targets: [true]")
    assert text != LAB and list(validator.iter_errors(yaml.safe_load(text)))
    with pytest.raises(MissionError, match=r"mission\.yaml:\d+:\d+: targets\.0: "):
        load_mission_text(text, "mission.yaml", base_path=ROOT / "missions" / "lab.yaml")


def test_the_loader_and_the_schema_agree_on_every_value_of_the_wrong_type(validator) -> None:
    """One source of truth: each scalar of lab.yaml replaced by `true` and by its number quoted as a string
    (what YAML gives for `"20"`): the loader accepts the file exactly when the JSON Schema does."""
    lab = yaml.safe_load(LAB)
    disagree = []
    for path, value in _leaves(lab):
        wrong = [1] if isinstance(value, bool) else [True, *([str(value)] if isinstance(value, (int, float)) else [])]
        for new in wrong:
            data = copy.deepcopy(lab)  # the parsed file, without parsing it again (YAML in Python is the cost)
            node = data
            for key in path[:-1]:
                node = node[key]
            node[path[-1]] = new
            by_schema = not list(validator.iter_errors(data))
            if by_schema != _loads(yaml.dump(data, Dumper=DUMPER, sort_keys=False)):
                disagree.append((".".join(map(str, path)), new, "schema accepts" if by_schema else "loader accepts"))
    assert disagree == []
