"""Extending the runner: a new backend is one file plus one registration, and so is a new behaviour.

The backend comes in the way a third party's would, through the entry-point group
``mission_runner.backends`` (hal/backends.py), from a package that is not ours: one module
holding the backend and its :class:`~hal.backends.BackendEntry`, and the entry point a
``pyproject.toml`` would declare::

    [project.entry-points."mission_runner.backends"]
    toy = "toy_robot:ENTRY"

The behaviour is one module holding the class and its ``register(NodeType(...))`` line
(behaviours/registry.py); the compiler's ``node()`` and the test rig then build it by name.
"""

from __future__ import annotations

import importlib
import sys
import textwrap
from pathlib import Path
from typing import Iterator

import py_trees
import pytest
import yaml

from hal.backends import ENTRY_POINT_GROUP, backend_names, get_backend
from missions.backends import open_backend
from missions.compiler import compile_mission, node
from missions.errors import MissionError
from missions.loader import load_mission
from missions.runner import run_mission

ROOT = Path(__file__).resolve().parents[1]

#: The whole third-party backend: a fixed camera picture (a dark tape left of the image centre on a
#: grey floor) and a clock that advances when told. It subclasses the contract, hal.base.Backend.
TOY_ROBOT = '''
import numpy as np

from hal.backends import CAMERA, BackendEntry
from hal.base import Backend, Frame


class ToyRobot(Backend):
    def __init__(self, request):
        self.t, self.seq, self.running, self.sent = 0.0, 0, False, []
        image = np.full((480, 640, 3), 150, np.uint8)
        image[:, 290:310] = 20  # the tape, 20 px left of the centre column
        self.image = image

    def start(self):
        self.running = True

    def close(self):
        if self.running:
            self._send(0.0, 0.0)
        self.running = False

    def now(self):
        return self.t

    def latest_frame(self):
        return Frame(self.image, self.t, self.seq) if self.running else None

    def _send(self, linear, angular):
        self.sent.append((linear, angular))

    def advance(self, dt):
        self.t += dt
        self.seq += 1


ENTRY = BackendEntry("toy", "a camera on a stick", frozenset({CAMERA}), ToyRobot)
IMPOSTOR = BackendEntry("sim", "a plug-in that would take our simulator's name", frozenset({CAMERA}), ToyRobot)
'''

ENTRY_POINTS = f"[{ENTRY_POINT_GROUP}]\ntoy = toy_robot:ENTRY\n"


@pytest.fixture
def toy_installed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    """``toy_robot`` installed as a distribution would be: its module and its entry point on sys.path."""
    (tmp_path / "toy_robot.py").write_text(TOY_ROBOT)
    info = tmp_path / "toy_robot-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toy-robot\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(ENTRY_POINTS)
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    yield tmp_path
    sys.modules.pop("toy_robot", None)


def test_an_installed_backend_joins_the_table_without_editing_ours(toy_installed: Path) -> None:
    assert "toy" in backend_names()
    assert backend_names()[:3] == ["sim", "turtlebot", "dynamixel"]  # ours first, unchanged
    assert get_backend("toy").capabilities == frozenset({"camera"})


def test_a_mission_tree_runs_on_the_new_backend(toy_installed: Path) -> None:
    mission = load_mission(ROOT / "missions" / "seed.yaml")  # needs a camera, nothing else
    robot = open_backend(mission, name="toy")
    assert type(robot).__module__ == "toy_robot"
    result = run_mission(compile_mission(mission), robot, max_time_s=1.0)
    assert result.outcome == "failed" and "--max-time" in result.reason  # it drove until told to stop
    assert result.ticks >= 20
    driving = [c for c in robot.sent if c != (0.0, 0.0)]
    assert driving and all(v == pytest.approx(0.03) for v, _ in driving)  # the seed's cruise speed
    assert all(w > 0 for _, w in driving)  # steering left, towards the tape left of the centre
    assert robot.sent[-1] == (0.0, 0.0) and not robot.running  # stopped and closed at the end


def test_a_mission_needing_what_the_new_backend_lacks_is_refused_where_it_asks(toy_installed: Path) -> None:
    mission = load_mission(ROOT / "missions" / "lab.yaml")  # an IMU lift guard, odometry turns
    with pytest.raises(MissionError, match=r"lab\.yaml:\d+:\d+: .*'toy' backend does not have"):
        open_backend(mission, name="toy")


@pytest.mark.parametrize("point", ["sim = toy_robot:IMPOSTOR", "impostor = toy_robot:IMPOSTOR"])
def test_a_plug_in_cannot_replace_a_backend_of_ours(toy_installed: Path, point: str) -> None:
    (toy_installed / "toy_robot-0.1.dist-info" / "entry_points.txt").write_text(f"{ENTRY_POINTS}{point}\n")
    importlib.invalidate_caches()
    assert get_backend("sim").build == "hal.sim.backend:build"
    assert "toy" in backend_names()  # the well-behaved entry beside it still loads


def test_a_mission_file_can_name_an_installed_backend(toy_installed: Path, tmp_path: Path) -> None:
    data = yaml.safe_load((ROOT / "missions" / "seed.yaml").read_text())
    data.setdefault("robot", {})["backend"] = "toy"
    path = tmp_path / "toy.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    mission = load_mission(path)
    assert mission.spec.robot.backend == "toy"
    assert type(open_backend(mission)).__name__ == "ToyRobot"  # robot.backend chooses it, as for ours


# ------------------------------------------------------------------------ a new behaviour

#: The whole new behaviour: the class, its settings and its one registration line.
BEEP = '''
import py_trees
from pydantic import BaseModel, ConfigDict, Field

from behaviours.base import MissionBehaviour
from behaviours.registry import NodeType, register


class BeepParams(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    times: int = Field(1, ge=1, le=5, description="How many beeps.")


class Beep(MissionBehaviour):
    """Note a beep in the run's events, once per tick, then succeed."""

    def __init__(self, name, times):
        super().__init__(name)
        self.times = times
        self.done = 0

    def initialise(self):
        self.done = 0

    def update(self):
        self.done += 1
        self.state.event(self.hal.now(), "beep", n=self.done)
        return py_trees.common.Status.SUCCESS if self.done >= self.times else py_trees.common.Status.RUNNING


register(NodeType("Beep", Beep, lambda n, p, c: Beep(n, p.times), BeepParams, writes=("events",), summary="beep"))
'''


@pytest.fixture
def beep_module(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[object]:
    from behaviours import registry

    (tmp_path / "beep_node.py").write_text(textwrap.dedent(BEEP))
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("beep_node")
    yield module
    registry._REGISTRY.pop("Beep", None)  # leave the registry as the other tests expect it
    sys.modules.pop("beep_node", None)


def test_a_registered_behaviour_is_built_by_name_and_runs_on_the_rig(beep_module: object, sim_rig) -> None:
    from behaviours.registry import node_types, state_use

    assert "Beep" in node_types() and "Beep" in state_use().writers["events"]
    rig = sim_rig(str(ROOT / "missions" / "lab.yaml"), seed=1)
    beep = node(rig.mission, "Beep", "Beep twice", times=2)  # as the compiler builds every node
    assert type(beep).__name__ == "Beep"
    assert rig.run(beep, seconds=1.0) == py_trees.common.Status.SUCCESS
    assert [data["n"] for _, kind, data in rig.state.events if kind == "beep"] == [1, 2]


def test_a_registered_behaviours_settings_are_checked(beep_module: object) -> None:
    from pydantic import ValidationError

    mission = load_mission(ROOT / "missions" / "lab.yaml")
    with pytest.raises(ValidationError, match="times"):
        node(mission, "Beep", "Beep", times=9)
