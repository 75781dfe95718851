"""Draw missions/worlds/lab_floor.png: a 5 m x 5 m lab floor with a non-rectangular tape loop.

Deterministic (numpy + cv2 only), so the PNG can be regenerated and reviewed as code.
Origin at the image centre, x right, y up; the loop is driven counter-clockwise.

Start pose (0.3 m before office 0's leading edge, on the tape, heading along it):
    x_m: 1.895  y_m: 0.270  heading_deg: 104.1   (loop length 13.346 m, size_m [5.0, 5.0])
"""

from __future__ import annotations

import pathlib

import cv2
import numpy as np

SIZE_M = 5.0
MPP = 0.005  # metres per pixel -> 1000 x 1000
FLOOR = (225, 222, 215)
TAPE = (25, 25, 30)
TAPE_W = 0.05
PATCH_L, PATCH_W = 0.4, 0.5  # along x across the tape
START_BEFORE_M = 0.3
COLOURS = {"green": (40, 170, 60), "orange": (240, 130, 30), "yellow": (235, 210, 40), "blue": (40, 90, 200)}
OFFICES = [
    "green", "orange", "green", "yellow", "blue", "green", "orange", "yellow", "blue", "blue", "orange", "yellow"
]
# A squircle-ish loop perturbed by low Fourier harmonics: tightest radius ~0.63 m, ~13.3 m long.
A, B, C2, S2, C4, S5 = 2.096, -0.102, -0.032, -0.114, -0.118, -0.012


def centreline(step: float = 0.001) -> tuple[np.ndarray, np.ndarray]:
    """Centreline sampled every `step` metres of arc (CCW), and its signed curvature."""
    t = np.linspace(0.0, 2 * np.pi, 40000, endpoint=False)
    x = A * np.cos(t) + B * np.cos(3 * t) + C2 * np.cos(2 * t) + C4 * np.sin(4 * t)
    y = A * np.sin(t) - B * np.sin(3 * t) + S2 * np.sin(2 * t) + S5 * np.cos(5 * t)
    seg = np.hypot(np.diff(np.r_[x, x[0]]), np.diff(np.r_[y, y[0]]))
    s = np.r_[0.0, np.cumsum(seg)]
    total = s[-1]
    su = np.arange(0.0, total, step)
    xu = np.interp(su, s, np.r_[x, x[0]])
    yu = np.interp(su, s, np.r_[y, y[0]])
    xy = np.stack([xu, yu], axis=1)
    d1 = (np.roll(xy, -1, 0) - np.roll(xy, 1, 0)) / (2 * step)
    d2 = (np.roll(xy, -1, 0) - 2 * xy + np.roll(xy, 1, 0)) / step**2
    kappa = (d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / np.maximum(np.hypot(*d1.T) ** 3, 1e-9)
    kappa = np.convolve(np.r_[kappa[-50:], kappa, kappa[:50]], np.ones(101) / 101, "same")[50:-50]
    return xy, kappa


def place_patches(kappa: np.ndarray, step: float, n: int) -> np.ndarray:
    """Evenly spaced patch centres (indices), each nudged (<= 0.2 m, at a price) off tight curves.

    The phase of the even spacing is chosen so that the nudged layout bends least overall.
    """
    m = len(kappa)
    spacing = m / n
    half = int((PATCH_L / 2 + 0.05) / step)
    shifts = np.arange(-int(0.2 / step), int(0.2 / step) + 1, 10)
    span = np.arange(-half, half)
    peak = np.array([np.abs(kappa[(c + span) % m]).max() for c in range(m)])  # worst bend under a patch at c

    def nudge(c: int) -> tuple[int, float]:
        cost = peak[(c + shifts) % m] + 1.0 * np.abs(shifts) * step
        j = int(np.argmin(cost))
        return c + int(shifts[j]), float(cost[j])

    best, best_cost = None, np.inf
    for phase in range(0, int(spacing), 10):
        layout = [nudge(int(phase + spacing * k)) for k in range(n)]
        cost = sum(c for _, c in layout)
        if cost < best_cost:
            best, best_cost = [i for i, _ in layout], cost
    return np.array(best) % m


SUPER = 4  # draw at 4x and average down: exact widths, soft anti-aliased edges


def to_px(xy: np.ndarray, mpp: float) -> np.ndarray:
    c = (SIZE_M / mpp - 1) / 2.0
    return np.stack([c + xy[..., 0] / mpp, c - xy[..., 1] / mpp], axis=-1)


def draw(xy: np.ndarray, centres: np.ndarray) -> np.ndarray:
    mpp = MPP / SUPER
    n_px = int(round(SIZE_M / mpp))
    img = np.empty((n_px, n_px, 3), np.uint8)
    img[:] = FLOOR
    shift = 4
    fix = lambda p: np.round(to_px(p, mpp) * (1 << shift)).astype(np.int32)  # noqa: E731
    cv2.polylines(img, [fix(xy)], True, TAPE, int(round(TAPE_W / mpp)), cv2.LINE_8, shift)
    m = len(xy)
    for colour, c in zip(OFFICES, centres):
        a, b = xy[(c - 20) % m], xy[(c + 20) % m]
        t = (b - a) / np.linalg.norm(b - a)
        nrm = np.array([-t[1], t[0]])
        signs = ((-1, -1), (1, -1), (1, 1), (-1, 1))
        corners = [xy[c] + sa * PATCH_L / 2 * t + sc * PATCH_W / 2 * nrm for sa, sc in signs]
        cv2.fillConvexPoly(img, fix(np.array(corners)), COLOURS[colour], cv2.LINE_8, shift)
    size = int(round(SIZE_M / MPP))
    return cv2.resize(img, (size, size), interpolation=cv2.INTER_AREA)


def main() -> None:
    step = 0.001
    xy, kappa = centreline(step)
    area = 0.5 * np.sum(xy[:, 0] * np.roll(xy[:, 1], -1) - np.roll(xy[:, 0], -1) * xy[:, 1])
    assert area > 0, "loop must run counter-clockwise"
    centres = place_patches(kappa, step, len(OFFICES))
    img = draw(xy, centres)
    out = pathlib.Path(__file__).with_name("lab_floor.png")
    cv2.imwrite(str(out), cv2.cvtColor(img, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    m = len(xy)
    i0 = int(centres[0] - round((PATCH_L / 2 + START_BEFORE_M) / step)) % m
    d = xy[(i0 + 20) % m] - xy[(i0 - 20) % m]
    heading = np.degrees(np.arctan2(d[1], d[0]))
    print(f"wrote {out} ({img.shape[1]}x{img.shape[0]}), loop length {m * step:.3f} m, "
          f"tightest radius {1 / np.abs(kappa).max():.2f} m")
    radii = [f"{1 / max(abs(kappa[c]), 1e-6):.2f}" for c in centres]
    spacing = [f"{((b - a) % m) * step:.2f}" for a, b in zip(centres, np.roll(centres, -1))]
    print(f"radius at each patch (m): {' '.join(radii)}\ncentre spacing (m): {' '.join(spacing)}")
    gaps = ((np.roll(centres, -1) - centres) % m) * step - PATCH_L
    assert gaps.min() >= 0.4, f"patches too close: {gaps.min():.2f} m"
    print(f"start: x_m: {xy[i0, 0]:.3f}  y_m: {xy[i0, 1]:.3f}  heading_deg: {heading:.1f}")


if __name__ == "__main__":
    main()
