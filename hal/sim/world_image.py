"""A world read from a top-down floor image (a photo or drawing of a real lab floor).

The image is segmented into floor, tape and patches, the tape centreline is traced from the
start pose, the patches are matched to the map, and the floor is repainted in the palette
colours so the simulated camera sees exactly what the colour model was tuned for.
"""

from __future__ import annotations

import itertools
import math
import pathlib
from dataclasses import dataclass

import cv2
import numpy as np

from hal.errors import ConfigError
from hal.sim.config import ImageWorld, SimSpec, StartPose
from hal.sim.world import Patch, World
from hal.sim.world_generated import blur_edges

MIN_PATCH_M2 = 0.02  # saturated blobs smaller than this are specks, not patches
MIN_TAPE_M2 = 0.002  # dark bits smaller than this are dirt, not tape
STEP_M = 0.01
START_SEARCH_M = 0.10  # how far across the start heading we look for the tape
MAX_HIDDEN_M = 1.0  # longest stretch of tape we bridge (under a patch)
CLOSE_M = 0.03
HEADING_POINTS = 6
ENTRY_CHORD_M = 0.10  # chord length for the heading and curvature carried under a patch
ENTRY_SKIP = 3  # centres just before a patch edge that are not trusted
RUN_LEVEL = 0.25  # coverage above which a sample across the tape belongs to a run
MAX_MPP = 0.005  # coarser floor images are resampled to this: smooth tape edges for the camera
MAX_PIXEL_ASPECT = 4.0  # a texture stretched more than this one way is a mistake in size_m


@dataclass
class Segmentation:
    tape: np.ndarray  # (H, W) bool
    blobs: np.ndarray  # (H, W) int32 component label, 0 = none
    blob_ids: list[int]  # labels of blobs big enough to be patches
    centroids: np.ndarray  # (n_labels, 2) pixel (u, v)
    coverage: np.ndarray  # (H, W) float32: share of each pixel the tape covers (anti-aliased edges)


def read_rgb(path: pathlib.Path, where: str, field: str = "sim.world.image") -> np.ndarray:
    """The floor image as RGB; a missing or unreadable file is the user's mistake."""
    from hal.image_limits import MAX_IMAGE_PIXELS, read_image  # refused from the header above the budget

    image = read_image(path, MAX_IMAGE_PIXELS, where=where, field=field) if path.is_file() else None
    if image is None:
        found = "a file that is not a readable image" if path.exists() else "no such file"
        raise ConfigError(f"expected a floor image at {path}, found {found}", where=where, field=field)
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


def scale(shape: tuple[int, ...], size_m: list[float], where: str, field: str = "sim.world.size_m") -> tuple[float, float]:
    """Metres per pixel across and down the image.

    Pixels need not be square: a Gazebo ground texture is stretched over its plane whatever its
    pixel count (the course's 583 x 653 px over 5 x 5 m). Only an absurd stretch is refused.
    """
    h, w = shape[:2]
    mx, my = size_m[0] / w, size_m[1] / h
    if max(mx / my, my / mx) > MAX_PIXEL_ASPECT:
        raise ConfigError(
            f"expected [width, height] of the whole {w}x{h} px image in metres, found {size_m[0]:g} x "
            f"{size_m[1]:g} m: pixels would be {mx * 1000:.2f} x {my * 1000:.2f} mm (more than "
            f"{MAX_PIXEL_ASPECT:g}:1; width and height swapped?)",
            where=where,
            field=field,
        )
    return mx, my


def square_pixels(rgb: np.ndarray, mx: float, my: float) -> tuple[np.ndarray, float]:
    """The image resampled to square pixels no coarser than MAX_MPP, and its metres per pixel.

    An image that already has square pixels of MAX_MPP or finer is returned as it is.
    """
    mpp = min(mx, my, MAX_MPP)
    if abs(mx / mpp - 1.0) < 1e-6 and abs(my / mpp - 1.0) < 1e-6:
        return rgb, mpp
    h, w = rgb.shape[:2]
    size = (max(1, int(round(w * mx / mpp))), max(1, int(round(h * my / mpp))))
    return cv2.resize(rgb, size, interpolation=cv2.INTER_LINEAR), mpp


def segment(rgb: np.ndarray, mpp: float) -> Segmentation:
    """Tape = dark and unsaturated, patches = big saturated blobs, floor = the rest."""
    f = rgb.astype(np.float32)
    value, low = f.max(axis=2), f.min(axis=2)
    chroma = value - low
    coloured = ((chroma / np.maximum(value, 1.0) > 0.35) & (chroma > 50)).astype(np.uint8)
    coloured = cv2.morphologyEx(coloured, cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    neutral = (coloured == 0) & (chroma < 50)
    grey = value[neutral].astype(np.uint8).reshape(1, -1)
    limit = 0.0
    if grey.size:  # between tape and floor, and well below the typical (floor) brightness
        otsu = cv2.threshold(grey, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)[0]
        limit = min(float(otsu), 0.6 * float(np.median(grey)))
    dark = neutral & (value < limit)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(dark.astype(np.uint8), connectivity=8)
    big = np.zeros(n, bool)
    big[1:] = stats[1:, cv2.CC_STAT_AREA] * mpp**2 >= MIN_TAPE_M2
    tape = big[lab]
    coverage = tape.astype(np.float32)
    if tape.any() and grey.size:  # edge pixels partly covered: from their brightness between floor and tape
        floor_v, tape_v = float(np.median(grey)), float(np.median(value[tape]))
        if floor_v - tape_v > 1.0:
            near = cv2.dilate(tape.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & neutral
            share = np.clip((floor_v - value) / (floor_v - tape_v), 0.0, 1.0)
            coverage = np.where(near, share, 0.0).astype(np.float32)
    n, blobs, stats, centroids = cv2.connectedComponentsWithStats(coloured, connectivity=8)
    ids = [i for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] * mpp**2 >= MIN_PATCH_M2]
    return Segmentation(tape, blobs, ids, centroids, coverage)


class TapeTracer:
    """Marches along the tape in ~1 cm steps, re-centring across it at every step."""

    def __init__(self, tape: np.ndarray, mpp: float) -> None:
        """`tape`: a mask, or better the tape's coverage of each pixel (0..1)."""
        self.soft = cv2.GaussianBlur(tape.astype(np.float32), (0, 0), 0.7)
        self.mpp = mpp
        h, w = tape.shape
        self.cx, self.cy = (w - 1) / 2.0, (h - 1) / 2.0
        self.width = 0.05

    def sample(self, xy: np.ndarray) -> np.ndarray:
        """Bilinear tape-ness at world points (N, 2); 0 outside the image."""
        h, w = self.soft.shape
        u, v = self.cx + xy[:, 0] / self.mpp, self.cy - xy[:, 1] / self.mpp
        inside = (u >= 0) & (u <= w - 1) & (v >= 0) & (v <= h - 1)
        u, v = np.clip(u, 0, w - 1.001), np.clip(v, 0, h - 1.001)
        i, j = u.astype(int), v.astype(int)
        fu, fv = u - i, v - j
        s = self.soft
        val = (s[j, i] * (1 - fu) + s[j, i + 1] * fu) * (1 - fv) + (s[j + 1, i] * (1 - fu) + s[j + 1, i + 1] * fu) * fv
        return np.where(inside, val, 0.0)

    def centre(
        self, q: np.ndarray, normal: np.ndarray, half: float, any_width: bool = False
    ) -> tuple[float, float] | None:
        """(offset along `normal`, width) of the tape run nearest to q, or None if no tape.

        A run's width is the integral of the tape's coverage across it and its centre the
        coverage-weighted mean: sub-pixel, so a tape only 2 px wide still gives a steady centre.
        Runs much narrower or wider than the tape (slivers at patch edges, dirt) do not count.
        """
        d = self.mpp / 2
        off = np.arange(-half, half + d / 2, d)
        val = self.sample(q[None, :] + off[:, None] * normal[None, :])
        on = np.concatenate([[False], val > RUN_LEVEL, [False]])
        edges = np.flatnonzero(np.diff(on.astype(np.int8)))
        if not len(edges):
            return None
        runs = []
        for a, b in zip(edges[::2], edges[1::2] - 1):
            lo, hi = max(a - 1, 0), min(b + 2, len(val))  # with the faint samples either side
            weight = val[lo:hi]
            width = float(weight.sum()) * d
            if any_width or 0.5 * self.width <= width <= 2.0 * self.width:
                runs.append((float(off[lo:hi] @ weight) / float(weight.sum()), width))
        return min(runs, key=lambda r: abs(r[0])) if runs else None

    def trace(self, start: np.ndarray, heading: float, max_len: float, where: str) -> np.ndarray:
        """The closed centreline from the start, in driving order; path[0] is on the tape at the start."""
        normal = np.array([-math.sin(heading), math.cos(heading)])
        hit = self.centre(start, normal, START_SEARCH_M, any_width=True)
        if hit is None:
            raise ConfigError(
                f"expected the start ({start[0]:.3f}, {start[1]:.3f}) m on the tape, found no tape within "
                f"{START_SEARCH_M * 100:.0f} cm across heading {math.degrees(heading):.0f} deg",
                where=where,
                field="sim.world.start",
            )
        self.width = max(hit[1], 2 * self.mpp)
        p0 = start + hit[0] * normal
        pts = [p0]
        bridges: list[tuple[int, int]] = []  # (last point seen, first point seen again)
        theta, kappa, hidden, travelled = heading, 0.0, 0.0, 0.0
        narrow, wide = max(2 * self.width, 0.03), max(3 * self.width, 0.08)
        while travelled < max_len:
            if hidden:
                theta += kappa * STEP_M
            ahead = np.array([math.cos(theta), math.sin(theta)])
            normal = np.array([-ahead[1], ahead[0]])
            q = pts[-1] + STEP_M * ahead
            hit = self.centre(q, normal, wide if hidden else narrow)
            if hit is not None:
                if hidden:
                    bridges.append((len(pts) - 1 - int(round(hidden / STEP_M)), len(pts)))
                q, hidden = q + hit[0] * normal, 0.0
            else:
                if not hidden:
                    theta, kappa = _entry_heading(pts, theta)
                hidden += STEP_M
                if hidden > MAX_HIDDEN_M:
                    raise ConfigError(
                        f"lost the tape at ({q[0]:.2f}, {q[1]:.2f}) m, {travelled:.2f} m from the start: expected "
                        "a closed tape loop through the start",
                        where=where,
                        field="sim.world.start",
                    )
            travelled += float(np.linalg.norm(q - pts[-1]))
            pts.append(q)
            if not hidden:
                k = min(len(pts) - 1, HEADING_POINTS)
                chord = pts[-1] - pts[-1 - k]
                theta = math.atan2(chord[1], chord[0])
            back = p0 - q
            if travelled >= 1.0 and np.linalg.norm(back) < CLOSE_M and float(back @ ahead) < 0.75 * STEP_M:
                path = np.array(pts[:-1] if np.linalg.norm(back) < 0.3 * STEP_M else pts)
                for i0, i1 in bridges:
                    _bridge(path, i0, i1)
                return _smooth(path)
        raise ConfigError(
            f"expected the tape traced from the start to close into a loop, found no return to the start within "
            f"{max_len:.0f} m",
            where=where,
            field="sim.world.start",
        )


def _end_heading(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray) -> tuple[float, float]:
    """Heading at p2 and curvature, from two equal chords p0->p1->p2 (exact on a circle)."""
    c0, c1 = p1 - p0, p2 - p1
    t0, t1 = math.atan2(c0[1], c0[0]), math.atan2(c1[1], c1[0])
    half_turn = _wrap(t1 - t0) / 2
    length = float(np.linalg.norm(c0) + np.linalg.norm(c1)) / 2
    return t1 + half_turn, 2 * half_turn / max(length, 1e-9)


def _entry_heading(pts: list[np.ndarray], theta: float) -> tuple[float, float]:
    """Heading and curvature to carry under a patch, from the tape seen before it.

    Skips the last few centres (the patch edge biases them) and uses 10 cm chords, so
    pixel jitter does not swing the extrapolation.
    """
    n = int(round(ENTRY_CHORD_M / STEP_M))
    if len(pts) < 2 * n + ENTRY_SKIP + 1:
        return theta, 0.0
    end = len(pts) - 1 - ENTRY_SKIP
    heading, kappa = _end_heading(pts[end - 2 * n], pts[end - n], pts[end])
    return heading + kappa * ENTRY_SKIP * STEP_M, kappa


def _bridge(path: np.ndarray, i0: int, i1: int) -> None:
    """Replace the points under a patch (and the untrusted ones at its edges) by a cubic
    Hermite curve joining the tape on both sides with its tangents there (in place)."""
    n, m = int(round(ENTRY_CHORD_M / STEP_M)), len(path)
    i0, i1 = i0 - ENTRY_SKIP, i1 + ENTRY_SKIP
    if i1 - i0 + 4 * n >= m:
        return
    at = lambda i: path[i % m]  # noqa: E731
    a, b = at(i0), at(i1)
    ha, _ = _end_heading(at(i0 - 2 * n), at(i0 - n), a)
    hb, _ = _end_heading(at(i1 + 2 * n), at(i1 + n), b)  # walking backwards: points against the travel
    chord = float(np.linalg.norm(b - a))
    ta = chord * np.array([math.cos(ha), math.sin(ha)])
    tb = -chord * np.array([math.cos(hb), math.sin(hb)])
    t = np.linspace(0.0, 1.0, i1 - i0 + 1)[1:-1, None]
    h00, h10, h01, h11 = 2 * t**3 - 3 * t**2 + 1, t**3 - 2 * t**2 + t, -2 * t**3 + 3 * t**2, t**3 - t**2
    path[np.arange(i0 + 1, i1) % m] = h00 * a + h10 * ta + h01 * b + h11 * tb


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2 * math.pi) - math.pi


def _smooth(path: np.ndarray, window: int = 5) -> np.ndarray:
    """Circular moving average: removes pixel jitter, keeps curves (window 5 cm)."""
    pad = window // 2
    ext = np.vstack([path[-pad:], path, path[:pad]])
    kernel = np.ones(window) / window
    return np.stack([np.convolve(ext[:, i], kernel, "valid") for i in range(2)], axis=1)


def hue_deg(rgb: np.ndarray) -> np.ndarray:
    """HSV hue in degrees of RGB rows (..., 3), 0-255."""
    px = np.asarray(rgb, np.float32).reshape(1, -1, 3) / 255.0
    return cv2.cvtColor(px, cv2.COLOR_RGB2HSV)[0, :, 0]


def blob_hue(rgb: np.ndarray, mask: np.ndarray) -> float:
    """Circular mean hue of a blob's pixels."""
    h = np.radians(hue_deg(rgb[mask]))
    return float(np.degrees(math.atan2(np.sin(h).mean(), np.cos(h).mean())) % 360.0)


USUAL_HUE_DEG = {"red": 0, "brown": 25, "orange": 30, "yellow": 55, "green": 120, "cyan": 180, "blue": 220,
                 "purple": 275, "violet": 275, "magenta": 300, "pink": 330}  # only breaks ties


def _hue_gap(a: np.ndarray | float, b: np.ndarray | float) -> np.ndarray:
    return np.abs((np.asarray(a) - b + 180.0) % 360.0 - 180.0)


def _circular_mean(hues: list[float]) -> float:
    h = np.radians(hues)
    return float(np.degrees(math.atan2(np.sin(h).mean(), np.cos(h).mean())) % 360.0)


def drawing_colours(hues: list[float], expected: list[str]) -> tuple[list[str], dict[str, float]]:
    """The map colour each blob is drawn in, judged by the drawing's own hues, and each colour's hue there.

    The blobs are grouped by hue into as many groups as the map has colours (cut at the widest
    gaps round the hue circle); the groups take the map's colours one-to-one so that as many blobs
    as possible get the colour the map expects of them (ties: the group nearer the colour name's
    usual hue). The sim palette plays no part: it only decides what the camera sees.
    """
    names = list(dict.fromkeys(expected))
    m, n = len(names), len(hues)
    if m <= 1 or n == 0:
        return list(expected), {c: _circular_mean(list(hues)) for c in names}
    order = np.argsort(hues, kind="stable")
    sorted_h = np.asarray(hues, float)[order]
    gaps = (np.roll(sorted_h, -1) - sorted_h) % 360.0  # gap after each sorted hue, the last one wraps
    cuts = set(np.argsort(-gaps, kind="stable")[: min(m, n)].tolist())
    first = (max(cuts) + 1) % n  # a group starts after each cut
    group = np.empty(n, int)
    g = 0
    for step in range(n):
        i = (first + step) % n
        group[order[i]] = g
        if i in cuts:
            g += 1
    k = int(group.max()) + 1
    agree = np.zeros((k, m))
    for j, name in enumerate(expected):
        agree[group[j], names.index(name)] += 1
    mean = [_circular_mean([h for h, gr in zip(hues, group) if gr == q]) for q in range(k)]
    usual = np.array([[_hue_gap(mean[q], USUAL_HUE_DEG[c]) / (181.0 * m) if c in USUAL_HUE_DEG else 0.0 for c in names]
                      for q in range(k)])
    score = agree - usual  # agreement first; usual-hue distances (< 1 in all) only break ties
    if k <= 7:
        best = max(itertools.permutations(range(m), k), key=lambda p: sum(score[q, p[q]] for q in range(k)))
    else:  # greedy on big maps
        best, free = [0] * k, set(range(m))
        for q in np.argsort(-score.max(axis=1)):
            best[q] = max(free, key=lambda c: score[q, c])
            free.discard(best[q])
    named = {q: names[best[q]] for q in range(k)}
    group_hue = {c: mean[q] for q, c in named.items()}
    for c in names:  # a map colour no group took (fewer distinct hues than colours)
        group_hue.setdefault(c, float("nan"))
    return [named[group[j]] for j in range(n)], group_hue


def image_world(offices: list[str], start_before: int, sim: SimSpec, base_dir: pathlib.Path, where: str = "") -> World:
    """Segment, trace, match patches to the map and repaint the floor in palette colours."""
    spec = sim.world
    assert isinstance(spec, ImageWorld)
    path_img = (base_dir / spec.image).resolve()
    rgb = read_rgb(path_img, where)
    return floor_world(offices, start_before, sim, rgb, scale(rgb.shape, spec.size_m, where), spec.start, path_img, where)


def floor_world(
    offices: list[str],
    start_before: int,
    sim: SimSpec,
    rgb: np.ndarray,
    pixel_m: tuple[float, float],
    start_pose: StartPose,
    source: pathlib.Path,
    where: str = "",
    field: str = "sim.world.image",
) -> World:
    """The world drawn in `rgb` (pixels `pixel_m` metres wide and high; origin at its centre).

    `field` names the setting that chose the drawing, for errors about its contents.
    """
    rgb, mpp = square_pixels(rgb, *pixel_m)
    h, w = rgb.shape[:2]
    seg = segment(rgb, mpp)

    start = np.array([start_pose.x_m, start_pose.y_m])
    half_w, half_h = w * mpp / 2, h * mpp / 2
    if abs(start[0]) > half_w or abs(start[1]) > half_h:
        raise ConfigError(
            f"expected a start inside the {2 * half_w:g} x {2 * half_h:g} m image (origin at its centre), "
            f"found ({start[0]:g}, {start[1]:g})",
            where=where,
            field="sim.world.start",
        )
    heading = math.radians(start_pose.heading_deg)
    path = TapeTracer(seg.coverage, mpp).trace(start, heading, 3 * 2 * (w + h) * mpp, where)
    world_s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])

    cx, cy = (w - 1) / 2.0, (h - 1) / 2.0
    pu = np.clip(np.rint(cx + path[:, 0] / mpp).astype(int), 0, w - 1)
    pv = np.clip(np.rint(cy - path[:, 1] / mpp).astype(int), 0, h - 1)
    crossed = set(np.unique(seg.blobs[pv, pu]).tolist())
    along = []
    for b in seg.blob_ids:
        if b not in crossed:
            continue
        u, v = seg.centroids[b]
        xy = np.array([(u - cx) * mpp, (cy - v) * mpp])
        i = int(np.argmin(np.linalg.norm(path - xy, axis=1)))
        along.append((float(world_s[i]), b, xy))
    along.sort(key=lambda a: a[0])
    n = len(offices)
    if len(along) != n:
        raise ConfigError(
            f"found {len(along)} patches along the line, the map has {n} offices ({source})",
            where=where,
            field=field,
        )

    names = list(dict.fromkeys(offices))
    floor = np.empty((h, w, 3), np.float32)
    floor[:] = sim.palette["floor"]
    floor[seg.tape] = sim.palette["line"]
    label = np.full((h, w), -1, np.int16)
    patches: list[Patch] = []
    masks = [seg.blobs == b for _, b, _ in along]
    hues = [blob_hue(rgb, mask) for mask in masks]
    expected = [offices[(start_before + k) % n] for k in range(n)]
    drawn, group_hue = drawing_colours(hues, expected)
    for k, ((s, b, xy), mask, hue, seen) in enumerate(zip(along, masks, hues, drawn)):
        office = (start_before + k) % n
        if seen != offices[office]:
            alike = ", ".join(str(j + 1) for j, d in enumerate(drawn) if d == seen and j != k) or "none"
            drawing = ", ".join(f"'{c}' {group_hue[c]:.0f}" for c in names)
            raise ConfigError(
                f"patch {k + 1} along the line from the start (office {office}) at ({xy[0]:.2f}, {xy[1]:.2f}) m "
                f"looks '{seen}' (hue {hue:.0f} deg, drawn like patches {alike}; the drawing's hues: {drawing} deg), "
                f"expected the map's '{offices[office]}' ({source})",
                where=where,
                field=field,
            )
        floor[mask] = sim.palette[offices[office]]
        label[mask] = office
        patches.append(Patch(office, offices[office], s, (float(xy[0]), float(xy[1]))))
    patches.sort(key=lambda p: p.office)
    return World(
        floor=blur_edges(floor, sim.edge_blur_m, mpp),
        metres_per_px=mpp,
        path=path,
        patches=patches,
        start_pose=(float(path[0, 0]), float(path[0, 1]), heading),
        office_label=label,
    )
