"""A rounded-rectangle tape loop with the map's patches on its straights, driven CCW.

Patches sit only on straights so that a timed crossing behaves like the lab's; the loop is
described analytically so path, tape mask and patch placement agree exactly.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from hal.errors import ConfigError
from hal.sim.config import GeneratedWorld, SimSpec
from hal.sim.world import Patch, World

PATH_STEP_M = 0.01
CURVE_CLEARANCE_M = 0.05  # extra distance between a patch edge and a curve
MIN_GAP_M = 0.3  # floor between two patches the robot must see


class RoundedLoop:
    """The centreline as eight pieces (4 straights, 4 quarter arcs), arc length from the
    start of the bottom straight, counter-clockwise."""

    def __init__(self, width: float, height: float, radius: float) -> None:
        self.a, self.b, self.r = width / 2 - radius, height / 2 - radius, radius
        straight_x, straight_y, arc = 2 * self.a, 2 * self.b, math.pi * radius / 2
        self.lengths = np.array([straight_x, arc, straight_y, arc, straight_x, arc, straight_y, arc])
        self.starts = np.concatenate([[0.0], np.cumsum(self.lengths)[:-1]])
        self.total = float(self.lengths.sum())

    def straights(self) -> list[tuple[float, float]]:
        """(begin, end) arc length of each straight, in driving order."""
        return [(float(self.starts[i]), float(self.starts[i] + self.lengths[i])) for i in (0, 2, 4, 6)]

    def at(self, s: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
        """Points (..., 2) and headings (...) at arc lengths `s` (wrapped onto the loop)."""
        s = np.mod(np.asarray(s, dtype=float), self.total)
        piece = np.clip(np.searchsorted(self.starts, s, side="right") - 1, 0, 7)
        u = s - self.starts[piece]
        a, b, r = self.a, self.b, self.r
        # straight pieces: start point and heading; arcs: centre and start angle
        sx = np.array([-a, a + r, a, -a - r])
        sy = np.array([-b - r, -b, b + r, b])
        cx = np.array([a, a, -a, -a])
        cy = np.array([-b, b, b, -b])
        q = piece // 2
        heading0 = q * (math.pi / 2)
        is_arc = piece % 2 == 1
        angle = heading0 - math.pi / 2 + np.where(is_arc, u / r, 0.0)
        line_xy = np.stack([sx[q] + u * np.cos(heading0), sy[q] + u * np.sin(heading0)], axis=-1)
        arc_xy = np.stack([cx[q] + r * np.cos(angle), cy[q] + r * np.sin(angle)], axis=-1)
        xy = np.where(is_arc[..., None], arc_xy, line_xy)
        heading = np.where(is_arc, angle + math.pi / 2, heading0)
        return xy, np.mod(heading + math.pi, 2 * math.pi) - math.pi

    def distance(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Unsigned distance from points to the centreline (rounded-box SDF)."""
        qx, qy = np.abs(x) - self.a, np.abs(y) - self.b
        outside = np.hypot(np.maximum(qx, 0.0), np.maximum(qy, 0.0))
        return np.abs(outside + np.minimum(np.maximum(qx, qy), 0.0) - self.r)


#: Side of the square blocks in which the floor is searched for tape.
BLOCK_PX = 64


def _runs(active: np.ndarray) -> list[tuple[int, int, int]]:
    """(block row, first block, end block) of each run of active blocks along the block rows."""
    runs = []
    for i, row in enumerate(active):
        edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(np.int8), [0]])))
        runs.extend((i, int(a), int(b)) for a, b in zip(edges[::2], edges[1::2]))
    return runs


def tape_mask(loop: RoundedLoop, px: np.ndarray, py: np.ndarray, half_width: float) -> np.ndarray:
    """(len(py), len(px)) bool: the floor pixels (centres ``px`` across, ``py`` down) within ``half_width`` of the loop.

    ``loop.distance(x, y) <= half_width`` over the whole grid, evaluated only in the blocks of
    BLOCK_PX pixels that can hold tape: the distance is 1-Lipschitz, so a block whose centre is
    farther than ``half_width`` plus its half-diagonal (and two pixels) holds none. The same
    elementwise arithmetic per pixel as over the whole grid, at a fraction of the cost.
    """
    h, w = len(py), len(px)
    mask = np.zeros((h, w), bool)
    b = BLOCK_PX
    res = max(float(np.max(np.abs(np.diff(px)))) if w > 1 else 0.0, float(np.max(np.abs(np.diff(py)))) if h > 1 else 0.0)
    rows = [(r, min(r + b, h)) for r in range(0, h, b)]
    cols = [(c, min(c + b, w)) for c in range(0, w, b)]
    cy = np.array([(py[r0] + py[r1 - 1]) / 2.0 for r0, r1 in rows])
    cx = np.array([(px[c0] + px[c1 - 1]) / 2.0 for c0, c1 in cols])
    reach = half_width + (math.sqrt(2.0) * b / 2.0 + 2.0) * res
    near = loop.distance(*np.meshgrid(cx, cy)) <= reach
    for i, j0, j1 in _runs(near):
        r0, r1 = rows[i]
        c0, c1 = cols[j0][0], cols[j1 - 1][1]
        gx, gy = np.meshgrid(px[c0:c1], py[r0:r1])
        mask[r0:r1, c0:c1] = loop.distance(gx, gy) <= half_width
    return mask


def place_on_straights(loop: RoundedLoop, count: int, length: float) -> np.ndarray:
    """Patch-centre arc lengths spread evenly over the straights' usable parts."""
    keep = length / 2 + CURVE_CLEARANCE_M
    spans = [(lo + keep, hi - keep) for lo, hi in loop.straights() if hi - lo > 2 * keep]
    widths = np.array([hi - lo for lo, hi in spans])
    if not len(spans):
        return np.array([])
    u = (np.arange(count) + 0.5) * widths.sum() / count
    edges = np.concatenate([[0.0], np.cumsum(widths)])
    k = np.clip(np.searchsorted(edges, u, side="right") - 1, 0, len(spans) - 1)
    return np.array([spans[i][0] for i in k]) + (u - edges[k])


def blur_edges(image: np.ndarray, edge_blur_m: float, metres_per_px: float) -> np.ndarray:
    """Mix colours across edges as a real camera's optics and tape edges would.

    The same bytes as ``clip(rint(GaussianBlur(float32 image)), 0, 255)``, with no float copies
    between: a world is 20 MB of float32, and fresh memory is what a process pays for (0.5 s of
    a lab.yaml run's start-up, page faults mostly). ``convertScaleAbs`` rounds half to even and
    saturates as rint and clip do; the abs is a no-op on the non-negative blur of a floor.
    """
    sigma = edge_blur_m / metres_per_px
    out = np.ascontiguousarray(image, dtype=np.float32)  # a float32 floor as it is: the blur makes the copy
    if sigma > 0:
        out = cv2.GaussianBlur(out, (0, 0), sigma, borderType=cv2.BORDER_REPLICATE)
    if out.size and float(out.min()) < 0.0:  # not a floor's colours: abs would fold them
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)
    return cv2.convertScaleAbs(out)


def patch_rect_mask(
    px: np.ndarray, py: np.ndarray, centre: np.ndarray, heading: float, along: float, across: float
) -> np.ndarray:
    """Pixels (world coords px, py) inside a rectangle oriented along `heading`."""
    dx, dy = px - centre[0], py - centre[1]
    c, s = math.cos(heading), math.sin(heading)
    return (np.abs(dx * c + dy * s) <= along / 2) & (np.abs(-dx * s + dy * c) <= across / 2)


def _min_gap(loop: RoundedLoop, count: int, length: float) -> float:
    centres = place_on_straights(loop, count, length)
    if len(centres) < 2:
        return loop.total
    ahead = np.mod(np.roll(centres, -1) - centres, loop.total)
    return float((np.where(ahead > 0, ahead, loop.total) - length).min())


def fitting_patch_length(loop: RoundedLoop, count: int, length: float) -> float:
    """``length``, or the longest patch (in 1 cm steps, at least 5 cm) that leaves MIN_GAP_M between them."""
    while length > 0.06 and _min_gap(loop, count, length) < MIN_GAP_M:
        length -= 0.01
    return length


def generated_world(offices: list[str], start_before: int, sim: SimSpec, where: str = "") -> World:
    """Paint the loop and patches; path[0] is the start pose, so arc length grows from it."""
    g = sim.world
    assert isinstance(g, GeneratedWorld)
    if 2 * g.corner_radius_m > min(g.width_m, g.height_m) + 1e-9:
        raise ConfigError(
            f"expected corner_radius_m <= {min(g.width_m, g.height_m) / 2:g} (half the loop's smaller side), "
            f"found {g.corner_radius_m:g}",
            where=where,
            field="sim.world.corner_radius_m",
        )
    loop = RoundedLoop(g.width_m, g.height_m, g.corner_radius_m)
    n = len(offices)
    if sim.randomize is not None:  # a random lab's patch length is cut to what fits this loop
        g = g.model_copy(update={"patch_length_m": fitting_patch_length(loop, n, g.patch_length_m)})
    centres = place_on_straights(loop, n, g.patch_length_m)
    if len(centres) == 0:
        gaps = np.array([0.0])
    else:
        ahead = np.mod(np.roll(centres, -1) - centres, loop.total)
        gaps = np.where(ahead > 0, ahead, loop.total) - g.patch_length_m
    if gaps.min() < MIN_GAP_M:
        raise ConfigError(
            f"{n} patches of {g.patch_length_m:g} m do not fit on the straights of a {g.width_m:g} x {g.height_m:g} m "
            f"loop (corner radius {g.corner_radius_m:g} m): expected gaps of at least {MIN_GAP_M} m between patches, "
            f"found {max(gaps.min(), 0.0):.2f} m; enlarge the loop or shorten the patches",
            where=where,
            field="sim.world",
        )

    if sim.start_facing == "against":  # mirrored: start_offset_m past office start_before - 1, the first one it meets
        s0 = centres[(start_before - 1) % n] + g.patch_length_m / 2 + sim.start_offset_m
    else:
        s0 = centres[start_before] - g.patch_length_m / 2 - sim.start_offset_m
    steps = max(int(round(loop.total / PATH_STEP_M)), 8)
    path, _ = loop.at(s0 + np.arange(steps) * (loop.total / steps))
    start_xy, start_heading = loop.at(s0)
    centre_xy, centre_heading = loop.at(centres)

    res = g.resolution_m
    w_px = int(math.ceil((g.width_m + 2 * g.margin_m) / res))
    h_px = int(math.ceil((g.height_m + 2 * g.margin_m) / res))
    px = (np.arange(w_px) - (w_px - 1) / 2.0) * res
    py = ((h_px - 1) / 2.0 - np.arange(h_px)) * res

    palette = {k: np.array(v, dtype=np.float32) for k, v in sim.palette.items()}
    floor = np.empty((h_px, w_px, 3), np.float32)
    floor[:] = palette["floor"]
    floor[tape_mask(loop, px, py, g.line_width_m / 2)] = palette["line"]
    label = np.full((h_px, w_px), -1, np.int16)
    # Each patch is tested only over the pixels of its bounding square (plus 2 pixels): the same
    # arithmetic per pixel as over the whole grid, at ~1/100 of the cost (0.5 s per world before).
    reach = math.hypot(g.patch_length_m, g.patch_width_m) / 2 + 2 * res
    for i, colour in enumerate(offices):
        cx_, cy_ = centre_xy[i]
        c0, c1 = np.searchsorted(px, [cx_ - reach, cx_ + reach])
        r0, r1 = np.searchsorted(-py, [-(cy_ + reach), -(cy_ - reach)])
        win = (slice(r0, r1), slice(c0, c1))
        gx, gy = np.meshgrid(px[win[1]], py[win[0]])
        mask = patch_rect_mask(gx, gy, centre_xy[i], float(centre_heading[i]), g.patch_length_m, g.patch_width_m)
        floor[win][mask] = palette[colour]
        label[win][mask] = i

    patches = [
        Patch(i, colour, float(np.mod(centres[i] - s0, loop.total)), (float(centre_xy[i, 0]), float(centre_xy[i, 1])))
        for i, colour in enumerate(offices)
    ]
    return World(
        floor=blur_edges(floor, sim.edge_blur_m, res),
        metres_per_px=res,
        path=path,
        patches=patches,
        start_pose=(float(start_xy[0]), float(start_xy[1]),
                    float(start_heading) + (math.pi if sim.start_facing == "against" else 0.0)),
        office_label=label,
    )
