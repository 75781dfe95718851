"""Base class for behaviours that use the HAL and the shared mission state.

Lifecycle (py_trees): ``__init__`` holds configuration only, so a tree can be built and
rendered with no robot; ``setup(hal=..., state=...)`` takes the resources;
``initialise`` resets per-run state; ``update`` never blocks; ``terminate`` cleans up.
"""

from __future__ import annotations

import abc
from typing import Any

import py_trees

from behaviours.state import MissionState
from hal.base import Backend


class MissionBehaviour(py_trees.behaviour.Behaviour):
    """A leaf with ``self.hal`` and ``self.state`` after setup."""

    #: Motion leaves command the wheels; when pre-empted or finished they stop them.
    moves: bool = False

    def __init__(self, name: str) -> None:
        super().__init__(name=name)
        self._hal: Backend | None = None
        self._state: MissionState | None = None

    def setup(self, **kwargs: Any) -> None:
        try:
            self._hal = kwargs["hal"]
            self._state = kwargs["state"]
        except KeyError as missing:
            raise KeyError(f"{self.name}: setup() needs hal= and state= (missing {missing})") from None

    @property
    def hal(self) -> Backend:
        if self._hal is None:
            raise RuntimeError(f"{self.name}: setup(hal=..., state=...) was not called")
        return self._hal

    @property
    def state(self) -> MissionState:
        if self._state is None:
            raise RuntimeError(f"{self.name}: setup(hal=..., state=...) was not called")
        return self._state

    def terminate(self, new_status: py_trees.common.Status) -> None:
        if self.moves and self._hal is not None and new_status == py_trees.common.Status.INVALID:
            self._hal.stop()  # pre-empted mid-manoeuvre: never leave the wheels turning


class Condition(MissionBehaviour):
    """SUCCESS when ``check()`` holds, FAILURE otherwise."""

    @abc.abstractmethod
    def check(self) -> bool:
        """Whether the condition holds now."""

    def update(self) -> py_trees.common.Status:
        return py_trees.common.Status.SUCCESS if self.check() else py_trees.common.Status.FAILURE
