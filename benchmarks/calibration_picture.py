"""What the classifier sees: colour samples per class under each light, before and after normalisation.

    python benchmarks/calibration_picture.py        # writes docs/calibration_colours.png

One simulated calibration lap of missions/lab_calibrated.yaml per lighting preset; from the
middle of every patch a few frames' band means are drawn as swatches: on the left as the
camera saw them (raw RGB), on the right after normalising against the floor and tape seen
at the time, shown in the colours they would have under the palette's neutral light.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from calibration import backend, variant  # noqa: E402

from missions.commands import calibrate as cal  # noqa: E402
from perception.calibration import calibrate_lap, normalised_readings  # noqa: E402
from perception.normalise import denormalise  # noqa: E402

PRESETS = ["neutral", "sunny", "cloudy", "night", "fluorescent"]
SAMPLES = 6  # swatches per colour and light
SW = 22  # swatch size, pixels


def samples(preset: str, seed: int) -> tuple[dict[str, list[np.ndarray]], dict[str, list[np.ndarray]], list[str]]:
    """Raw and normalised band means from the middle of each colour's patches on one lap."""
    mission = variant("generated", {"preset": preset}, "calibrated", Path("/nonexistent.yaml"), required=False)
    frames, _ = cal.drive_lap(mission, backend(mission, seed))
    calibration = calibrate_lap(frames, list(mission.colours), mission.start_before)
    y = normalised_readings(frames)
    raw: dict[str, list[np.ndarray]] = {}
    norm: dict[str, list[np.ndarray]] = {}
    for ep in calibration.episodes:
        idx = list(ep.interior)
        for i in idx[:: max(1, len(idx) // 2)][:2]:
            raw.setdefault(ep.label, []).append(frames[i].rgb)
            norm.setdefault(ep.label, []).append(y[i])
    raw["floor"] = [frames[i].floor for i in range(0, len(frames), len(frames) // SAMPLES)]
    norm["floor"] = [np.ones(3)] * SAMPLES
    raw["tape"] = [frames[i].line for i in range(0, len(frames), len(frames) // SAMPLES)]
    norm["tape"] = [np.zeros(3)] * SAMPLES
    return raw, norm, list(dict.fromkeys(mission.colours))


def draw(data: dict[str, tuple], names: list[str], palette_floor: np.ndarray, palette_tape: np.ndarray) -> np.ndarray:
    rows = [*names, "floor", "tape"]
    label_w, gap, top = 70, 16, 54
    block = SAMPLES * SW
    width = label_w + 2 * (len(PRESETS) * (block + 6)) + gap + 10
    height = top + len(rows) * (SW + 6) + 30
    img = np.full((height, width, 3), 255, np.uint8)
    font = cv2.FONT_HERSHEY_SIMPLEX
    half = len(PRESETS) * (block + 6)
    for side, title in ((0, "as the camera sees it (raw RGB)"), (1, "after normalising by floor and tape")):
        x0 = label_w + side * (half + gap)
        cv2.putText(img, title, (x0, 18), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
        for j, preset in enumerate(PRESETS):
            cv2.putText(img, preset, (x0 + j * (block + 6), top - 10), font, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    for r, name in enumerate(rows):
        y0 = top + r * (SW + 6)
        cv2.putText(img, name, (6, y0 + SW - 6), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
        for side in (0, 1):
            x0 = label_w + side * (half + gap)
            for j, preset in enumerate(PRESETS):
                raw, norm, _ = data[preset]
                values = (raw if side == 0 else norm).get(name, [])
                for k, v in enumerate(values[:SAMPLES]):
                    rgb = v if side == 0 else denormalise(v, palette_floor, palette_tape)
                    colour = tuple(int(c) for c in np.clip(np.rint(rgb), 0, 255)[::-1])  # BGR for OpenCV
                    x = x0 + j * (block + 6) + k * SW
                    cv2.rectangle(img, (x, y0), (x + SW - 2, y0 + SW - 2), colour, -1)
    note = "right: shown in the palette's neutral light; each light's swatches of a colour now match"
    cv2.putText(img, note, (label_w, height - 10), font, 0.4, (60, 60, 60), 1, cv2.LINE_AA)
    return img


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--out", default=str(ROOT / "docs" / "calibration_colours.png"))
    p.add_argument("--seed", type=int, default=7)
    args = p.parse_args()
    data = {preset: samples(preset, args.seed) for preset in PRESETS}
    names = data[PRESETS[0]][2]
    mission = variant("generated", {"preset": "neutral"}, "calibrated", Path("/nonexistent.yaml"), required=False)
    palette = mission.spec.sim.palette
    image = draw(data, names, np.array(palette["floor"], float), np.array(palette["line"], float))
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    cv2.imwrite(str(out), image)
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
