"""pytest plugin: the ``sim_rig`` fixture (a factory of :class:`missions.testing.SimRig`).

    def test_my_behaviour(sim_rig):
        rig = sim_rig("missions/lab.yaml", seed=2)
        assert rig.run(MyBehaviour("x"), seconds=3) == py_trees.common.Status.SUCCESS
"""

from __future__ import annotations

from typing import Any, Callable, Iterator

import pytest


@pytest.fixture
def sim_rig() -> Iterator[Callable[..., Any]]:
    from missions.testing import SimRig

    rigs: list[SimRig] = []

    def make(path: str, **kwargs: Any) -> SimRig:
        rig = SimRig.from_mission(path, **kwargs)
        rigs.append(rig)
        return rig

    yield make
    for rig in rigs:
        rig.close()
