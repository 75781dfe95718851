"""A small test API: tick a behaviour on a simulated world in a few lines.

    from missions.testing import SimRig

    rig = SimRig.from_mission("missions/lab.yaml", seed=3,
                              overrides={"sim": {"world": {"width_m": 4.2, "height_m": 2.6, "patch_length_m": 0.25}}})
    status = rig.run(MyBehaviour("mine"), seconds=5.0)
    assert rig.state.failure is None

Every tick runs the mission's own Perceive first (so ``rig.state.line`` and
``rig.state.colour`` are fresh), then your behaviour, then advances simulated time.
With pytest, the ``sim_rig`` fixture (registered by this package) builds one.
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any, Callable

import py_trees
import yaml

from behaviours.perceive import Perceive
from behaviours.registry import BuildContext
from behaviours.state import MissionState
from missions.backends import open_backend
from missions.compiler import build_context, new_state, node
from missions.loader import LoadedMission, load_mission, load_mission_text

Status = py_trees.common.Status


def deep_merge(base: Any, overrides: Any) -> Any:
    """``base`` with ``overrides`` applied recursively (mappings merge, anything else replaces)."""
    if isinstance(base, dict) and isinstance(overrides, dict):
        out = dict(base)
        for key, value in overrides.items():
            out[key] = deep_merge(base.get(key), value) if key in base else copy.deepcopy(value)
        return out
    return copy.deepcopy(overrides)


class SimRig:
    """A simulated robot, its world and a fresh mission state, ready to tick behaviours on."""

    def __init__(self, mission: LoadedMission, *, seed: int = 1) -> None:
        self.mission = mission
        self.hal = open_backend(mission, name="sim", seed=seed)
        self.state: MissionState = new_state(mission)
        self.period = 1.0 / mission.spec.runner.tick_hz
        self.perceive = node(mission, "Perceive", "Perceive")  # the compiler's own, safety checks included
        self.ticks = 0
        self.hal.start()
        self.perceive.setup(hal=self.hal, state=self.state)

    @classmethod
    def from_mission(cls, path: str | Path, *, seed: int = 1, overrides: dict[str, Any] | None = None) -> "SimRig":
        path = Path(path)
        if not overrides:
            return cls(load_mission(path), seed=seed)
        data = deep_merge(yaml.safe_load(path.read_text()), overrides)
        return cls(load_mission_text(yaml.safe_dump(data, sort_keys=False), f"{path} (with overrides)", base_path=path),
                   seed=seed)

    @property
    def context(self) -> BuildContext:
        """What registered node types are configured from (``behaviours.registry.build(..., rig.context)``)."""
        return build_context(self.mission)

    @property
    def world(self) -> Any:
        return self.hal.world

    def setup(self, behaviour: py_trees.behaviour.Behaviour) -> py_trees.behaviour.Behaviour:
        for each in behaviour.iterate():
            each.setup(hal=self.hal, state=self.state)
        return behaviour

    def tick(self, behaviour: py_trees.behaviour.Behaviour) -> Status:
        """One tick: perceive (unless the tree has its own Perceive), tick, advance one period."""
        if not any(isinstance(n, Perceive) for n in behaviour.iterate()):
            self.perceive.tick_once()
        behaviour.tick_once()
        self.ticks += 1
        self.hal.advance(self.period)
        return behaviour.status

    def run(
        self,
        behaviour: py_trees.behaviour.Behaviour,
        *,
        seconds: float,
        until: Callable[["SimRig"], bool] | None = None,
        stop_on_completion: bool = True,
    ) -> Status:
        """Tick for up to ``seconds`` of simulated time, or until ``until(rig)`` holds.

        Returns the behaviour's last status. With ``stop_on_completion``, a SUCCESS or
        FAILURE ends the run early.
        """
        if not any(getattr(n, "_hal", None) is self.hal for n in behaviour.iterate()):
            self.setup(behaviour)
        end = self.hal.now() + seconds
        status = behaviour.status
        while self.hal.now() < end - 1e-9:
            status = self.tick(behaviour)
            if until is not None and until(self):
                break
            if stop_on_completion and status in (Status.SUCCESS, Status.FAILURE):
                break
        return status

    def close(self) -> None:
        self.hal.close()
