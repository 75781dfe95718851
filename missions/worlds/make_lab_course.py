"""Draw missions/worlds/lab_course/: the lab floor as a Gazebo course model has it.

The course's own ground models are a texture of a few hundred pixels stretched over a
5 m x 5 m plane, with the tape drawn 2 px wide. This draws the loop and patches of
make_lab_floor.py that way: a 583 x 653 px texture (pixels 8.58 x 7.66 mm, not square),
tape 2 px wide (about 17 x 15 mm), in a Gazebo model folder:

    lab_course/model.config
    lab_course/model.sdf                          (a static link, a <plane> visual of 5 x 5 m)
    lab_course/materials/scripts/lab_course.material   (an OGRE material with the texture)
    lab_course/materials/textures/lab_course.png

Same layout as turtlebot3_simulations' turtlebot3_autorace/course model (kinetic-devel).
Deterministic (numpy + cv2 only). Origin at the texture centre, x right, y up (image top).
Start pose (as lab_floor.png): x_m 1.895, y_m 0.270, heading_deg 104.1.
"""

from __future__ import annotations

import importlib.util
import pathlib
import sys

import cv2
import numpy as np

HERE = pathlib.Path(__file__).resolve().parent
NAME = "lab_course"
WIDTH_PX, HEIGHT_PX = 583, 653
SIZE_M = (5.0, 5.0)
TAPE_PX = 2
SUPER = 4  # draw at 4x and average down: soft anti-aliased edges, as a painted texture has


def _lab_floor():  # the sibling script, loaded by path (missions/worlds is not a package)
    if "make_lab_floor" not in sys.modules:
        spec = importlib.util.spec_from_file_location("make_lab_floor", HERE / "make_lab_floor.py")
        module = importlib.util.module_from_spec(spec)
        assert spec.loader is not None
        spec.loader.exec_module(module)
        sys.modules["make_lab_floor"] = module
    return sys.modules["make_lab_floor"]


def layout() -> tuple[np.ndarray, np.ndarray]:
    """make_lab_floor's centreline (1 mm steps) and patch centre indices."""
    lf = _lab_floor()
    xy, kappa = lf.centreline()
    return xy, lf.place_patches(kappa, 0.001, len(lf.OFFICES))


def draw(
    xy: np.ndarray,
    centres: np.ndarray,
    width_px: int = WIDTH_PX,
    height_px: int = HEIGHT_PX,
    tape_px: float = TAPE_PX,
    size_m: tuple[float, float] = SIZE_M,
    colours: dict[str, tuple[int, int, int]] | None = None,
    offices: list[str] | None = None,
) -> np.ndarray:
    """The texture (RGB): the image spans size_m, so its pixels are size_m / (width, height) each."""
    lf = _lab_floor()
    colours = colours or lf.COLOURS
    offices = offices or lf.OFFICES
    W, H = width_px * SUPER, height_px * SUPER
    img = np.empty((H, W, 3), np.uint8)
    img[:] = lf.FLOOR
    shift = 4

    def fix(p: np.ndarray) -> np.ndarray:
        u = (p[..., 0] / size_m[0] + 0.5) * W - 0.5
        v = (0.5 - p[..., 1] / size_m[1]) * H - 0.5
        return np.round(np.stack([u, v], axis=-1) * (1 << shift)).astype(np.int32)

    cv2.polylines(img, [fix(xy)], True, lf.TAPE, int(round(tape_px * SUPER)), cv2.LINE_8, shift)
    m = len(xy)
    for colour, c in zip(offices, centres):
        a, b = xy[(c - 20) % m], xy[(c + 20) % m]
        t = (b - a) / np.linalg.norm(b - a)
        nrm = np.array([-t[1], t[0]])
        signs = ((-1, -1), (1, -1), (1, 1), (-1, 1))
        corners = [xy[c] + sa * lf.PATCH_L / 2 * t + sc * lf.PATCH_W / 2 * nrm for sa, sc in signs]
        cv2.fillConvexPoly(img, fix(np.array(corners)), colours[colour], cv2.LINE_8, shift)
    return cv2.resize(img, (width_px, height_px), interpolation=cv2.INTER_AREA)


MODEL_CONFIG = """<?xml version="1.0"?>
<model>
  <name>{name}</name>
  <version>1.0</version>
  <sdf version="1.6">model.sdf</sdf>
  <description>A textured ground plane: a mail-delivery tape loop with office patches.</description>
</model>
"""

MODEL_SDF = """<?xml version="1.0" ?>
<sdf version="1.6">
  <model name="{name}">
    <static>true</static>
    <link name="{name}_link">
      <collision name="{name}_collision">
        <geometry>
          <plane>
            <normal>0 0 1</normal>
            <size>{w:g} {h:g}</size>
          </plane>
        </geometry>
      </collision>
      <visual name="{name}_visual">
        <cast_shadows>false</cast_shadows>
        <geometry>
          <plane>
            <normal>0 0 1</normal>
            <size>{w:g} {h:g}</size>
          </plane>
        </geometry>
        <material>
          <script>
            <uri>model://{name}/materials/scripts</uri>
            <uri>model://{name}/materials/textures</uri>
            <name>{name}</name>
          </script>
        </material>
      </visual>
    </link>
  </model>
</sdf>
"""

MATERIAL = """// OGRE material: the floor texture, as Gazebo classic loads it
material {name}
{{
  technique
  {{
    pass
    {{
      texture_unit
      {{
        texture {name}.png
      }}
    }}
  }}
}}
"""


def write_model(folder: pathlib.Path, texture: np.ndarray, size_m: tuple[float, float] = SIZE_M,
                name: str = NAME) -> pathlib.Path:
    """Write a Gazebo model folder (model.config, model.sdf, material script, texture PNG)."""
    (folder / "materials" / "scripts").mkdir(parents=True, exist_ok=True)
    (folder / "materials" / "textures").mkdir(parents=True, exist_ok=True)
    (folder / "model.config").write_text(MODEL_CONFIG.format(name=name))
    (folder / "model.sdf").write_text(MODEL_SDF.format(name=name, w=size_m[0], h=size_m[1]))
    (folder / "materials" / "scripts" / f"{name}.material").write_text(MATERIAL.format(name=name))
    png = folder / "materials" / "textures" / f"{name}.png"
    cv2.imwrite(str(png), cv2.cvtColor(texture, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 9])
    return folder


def main() -> None:
    xy, centres = layout()
    folder = write_model(HERE / NAME, draw(xy, centres))
    print(f"wrote {folder} ({WIDTH_PX}x{HEIGHT_PX} px over {SIZE_M[0]:g} x {SIZE_M[1]:g} m, tape {TAPE_PX} px)")


if __name__ == "__main__":
    main()
