"""Small synthetic worlds drawn in a few lines: for tests and benchmarks, not missions.

A mission's world comes from :mod:`hal.sim.worlds` (generated loop or floor image). Tests and
benchmarks often want something simpler and exactly known: a straight tape, a rectangular
loop, a patch between two x positions. :class:`SyntheticFloor` draws those on a floor image
in world metres (x right, y up, origin at the image centre, as :class:`~hal.sim.world.World`)
and :meth:`SyntheticFloor.world` wraps the result::

    floor = SyntheticFloor(3.0, 1.2, mpp=0.002, colour=(200, 200, 200))
    floor.tape_along_x(0.0, (30, 30, 30))
    floor.patch(0, "blue", (40, 70, 200), x=(0.05, 0.25))
    world = floor.world(path=[[-1.4, 0.0], [1.4, 0.0]], start_pose=(-0.5, 0.0, 0.0))

Bounds are inclusive (a pixel whose centre lies on a bound is drawn).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np

from hal.sim.world import Patch, World

RGB = Sequence[int]
#: Half the width of the lab's tape (1.5 cm), metres.
TAPE_HALF_WIDTH_M = 0.0075
_ALL = (-np.inf, np.inf)


class SyntheticFloor:
    """A ``width_m`` x ``height_m`` floor of one colour, ``mpp`` metres per pixel, to draw on."""

    def __init__(self, width_m: float, height_m: float, *, mpp: float = 0.002, colour: RGB = (200, 200, 200)) -> None:
        self.mpp = mpp
        w, h = round(width_m / mpp), round(height_m / mpp)
        self.image = np.empty((h, w, 3), np.uint8)
        self.image[:] = colour
        #: World x of each pixel column and world y of each pixel row (pixel centres).
        self.xs = (np.arange(w) - (w - 1) / 2.0) * mpp
        self.ys = ((h - 1) / 2.0 - np.arange(h)) * mpp
        self.label = np.full((h, w), -1, np.int16)
        self.patches: list[Patch] = []

    def mask(self, x: tuple[float, float] = _ALL, y: tuple[float, float] = _ALL) -> np.ndarray:
        """(H, W) bool: the pixels with x[0] <= x <= x[1] and y[0] <= y <= y[1]."""
        in_x = (self.xs >= x[0]) & (self.xs <= x[1])
        in_y = (self.ys >= y[0]) & (self.ys <= y[1])
        return in_y[:, None] & in_x[None, :]

    def fill(self, colour: RGB, x: tuple[float, float] = _ALL, y: tuple[float, float] = _ALL) -> "SyntheticFloor":
        """Paint a rectangle (default: the whole width or height)."""
        self.image[self.mask(x, y)] = colour
        return self

    def tape_along_x(self, y: float, colour: RGB, half_width: float = TAPE_HALF_WIDTH_M) -> "SyntheticFloor":
        """A straight tape across the whole floor, parallel to x, centred on ``y``."""
        return self.fill(colour, y=(y - half_width, y + half_width))

    def rectangle_loop(self, half_x: float, half_y: float, colour: RGB, half_width: float) -> "SyntheticFloor":
        """A rectangular tape loop centred on the origin, its centreline at x = +-half_x, y = +-half_y."""
        ax, ay = np.abs(self.xs), np.abs(self.ys)
        on_x = (np.abs(ax - half_x) <= half_width)[None, :] & (ay <= half_y + half_width)[:, None]
        on_y = (np.abs(ay - half_y) <= half_width)[:, None] & (ax <= half_x + half_width)[None, :]
        self.image[on_x | on_y] = colour
        return self

    def patch(self, office: int, name: str, colour: RGB, x: tuple[float, float] = _ALL,
              y: tuple[float, float] = _ALL, *, centre_s: float | None = None) -> "SyntheticFloor":
        """An office patch: painted, labelled for the ground truth, and listed in :attr:`patches`.

        Its centre is the middle of the finite bounds (an open side counts from the finite one);
        ``centre_s`` (its place along the path) defaults to the centre's x.
        """
        where = self.mask(x, y)
        self.image[where] = colour
        self.label[where] = office
        cx, cy = (_middle(x), _middle(y))
        self.patches.append(Patch(office, name, cx if centre_s is None else centre_s, (cx, cy)))
        return self

    def world(self, path: Sequence[Sequence[float]], start_pose: tuple[float, float, float]) -> World:
        """The floor as a :class:`World` with this tape centreline and start pose."""
        return World(self.image, self.mpp, np.asarray(path, dtype=float), list(self.patches), start_pose, self.label)


def _middle(bounds: tuple[float, float]) -> float:
    lo, hi = bounds
    if np.isfinite(lo) and np.isfinite(hi):
        return (lo + hi) / 2.0
    if np.isfinite(lo):
        return float(lo)
    return float(hi) if np.isfinite(hi) else 0.0


def straight_world(*, size_m: tuple[float, float] = (3.0, 1.2), mpp: float = 0.002, floor: RGB = (200, 200, 200),
                   line: RGB = (30, 30, 30), tapes_y: Sequence[float] = (0.0,),
                   patch: tuple[str, RGB, tuple[float, float]] | None = None,
                   path_x: tuple[float, float] | None = None,
                   start_pose: tuple[float, float, float] = (-0.5, 0.0, 0.0)) -> World:
    """Straight tapes along x (the path follows the first one) and at most one patch, office 0.

    ``patch`` is (colour name, RGB, (x from, x to)) over the floor's whole height; ``path_x`` the
    path's ends (default: 0.1 m inside the floor's edges).
    """
    sf = SyntheticFloor(*size_m, mpp=mpp, colour=floor)
    for y in tapes_y:
        sf.tape_along_x(y, line)
    if patch is not None:
        name, rgb, x = patch
        sf.patch(0, name, rgb, x=x)
    x0, x1 = path_x if path_x is not None else (-size_m[0] / 2 + 0.1, size_m[0] / 2 - 0.1)
    return sf.world([[x0, tapes_y[0]], [x1, tapes_y[0]]], start_pose)
