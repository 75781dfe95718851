"""A world from a Gazebo model's textured ground plane (the course's floor models).

A Gazebo course floor is a model folder::

    course/model.config                      <sdf version="1.6">model.sdf</sdf>
    course/model.sdf                         <visual><geometry><plane><size>4 4</size>...
                                             <material><script><uri>model://.../materials/scripts</uri>
                                                                <name>course</name>
    course/materials/scripts/course.material material course { technique { pass { texture_unit {
                                                                   texture course.png } } } }
    course/materials/textures/course.png

(turtlebot3_simulations, kinetic-devel: turtlebot3_gazebo/models/turtlebot3_autorace/course). Newer
Gazebo (gz-sim) models name the texture directly: <material><pbr><metal><albedo_map>URI</albedo_map>
(the same repository's turtlebot3_autorace_2025/ground). Either way the texture is stretched once
over the plane's <size>, whatever its pixel count: pixels need not be square. The texture's top
edge is the plane's +y side, its left edge the -x side; the world origin is the plane's centre.

Only the standard library's XML parser is used; OGRE material scripts are read by a small tokenizer
(comments, braces, ``material NAME [: PARENT]``, the first ``texture`` of a ``texture_unit``).
"""

from __future__ import annotations

import pathlib
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from hal.errors import ConfigError
from hal.sim.config import GazeboWorld, SimSpec
from hal.sim.world import World
from hal.sim.world_image import floor_world, read_rgb, scale

FIELD = "sim.world.gazebo_model"


@dataclass(frozen=True)
class GroundPlane:
    sdf: pathlib.Path  # the model's SDF file
    visual: str  # name of the plane visual
    size_m: tuple[float, float]  # the plane's <size>: the texture's width and height in metres
    texture: pathlib.Path  # the image stretched over it


def _fail(message: str, where: str) -> ConfigError:
    return ConfigError(message, where=where, field=FIELD)


def model_sdf(path: pathlib.Path, where: str = "") -> pathlib.Path:
    """The SDF file of a model folder (the newest version model.config lists, else model.sdf), or `path` itself."""
    if path.is_file():
        return path
    if not path.is_dir():
        raise _fail(f"expected a Gazebo model folder or its .sdf file at {path}, found no such file", where)
    config = path / "model.config"
    if config.is_file():
        try:
            root = ET.parse(config).getroot()
        except ET.ParseError as exc:
            raise _fail(f"expected XML in {config}, found a parse error: {exc}", where) from None
        listed = []
        for element in root.iter("sdf"):
            version = tuple(int(p) for p in re.findall(r"\d+", element.get("version", "0")))
            listed.append((version, (element.text or "").strip()))
        for _, name in sorted(listed, reverse=True):
            if name and (path / name).is_file():
                return path / name
        if listed:
            names = ", ".join(name for _, name in listed)
            raise _fail(f"expected the SDF file {config} names ({names}) in {path}, found none of them", where)
    if (path / "model.sdf").is_file():
        return path / "model.sdf"
    raise _fail(f"expected model.sdf (or a model.config naming the SDF file) in {path}, found neither", where)


def resolve_uri(uri: str, model_dir: pathlib.Path) -> pathlib.Path:
    """A model://, file:// or relative URI as a path, looked up from the model's own folder.

    ``model://NAME/rest`` names a model on GAZEBO_MODEL_PATH; here the model is the folder we were
    given, so the URI's leading components that name it (its folder and parents) are dropped.
    """
    uri = uri.strip()
    if uri.startswith("file://"):
        rest = uri[len("file://"):]
        return pathlib.Path(rest) if pathlib.Path(rest).is_absolute() else model_dir / rest
    if not uri.startswith("model://"):
        return pathlib.Path(uri) if pathlib.Path(uri).is_absolute() else model_dir / uri
    parts = [p for p in uri[len("model://"):].split("/") if p]
    own = model_dir.resolve().parts
    for k in range(min(len(parts), len(own)), 0, -1):  # model://parent/model/rest with .../parent/model
        if tuple(parts[:k]) == own[-k:]:
            return model_dir.joinpath(*parts[k:])
    for k in range(1, len(parts) + 1):  # a model renamed on disk: the shortest tail that exists
        if model_dir.joinpath(*parts[k:]).exists():
            return model_dir.joinpath(*parts[k:])
    return model_dir.joinpath(*parts[1:])


def _tokens(text: str) -> list[str]:
    text = re.sub(r"/\*.*?\*/", " ", text, flags=re.S)
    text = re.sub(r"//[^\n]*", " ", text)
    return re.findall(r'"[^"]*"|[{}:]|[^\s{}:"]+', text)


def parse_materials(text: str) -> dict[str, tuple[str | None, str | None]]:
    """OGRE material script: material name -> (parent, first texture of a texture_unit)."""
    toks = _tokens(text)
    found: dict[str, tuple[str | None, str | None]] = {}
    i = 0
    while i < len(toks):
        if toks[i] != "material" or i + 1 >= len(toks):
            i += 1
            continue
        name, parent, i = toks[i + 1].strip('"'), None, i + 2
        if i + 1 < len(toks) and toks[i] == ":":
            parent, i = toks[i + 1].strip('"'), i + 2
        if i >= len(toks) or toks[i] != "{":
            continue
        depth, texture, unit_depth = 0, None, None
        while i < len(toks):
            tok = toks[i]
            if tok == "{":
                depth += 1
            elif tok == "}":
                depth -= 1
                if unit_depth is not None and depth < unit_depth:
                    unit_depth = None
                if depth == 0:
                    break
            elif tok == "texture_unit" and texture is None:
                unit_depth = depth + 1
            elif tok == "texture" and unit_depth is not None and texture is None and i + 1 < len(toks):
                texture = toks[i + 1].strip('"')
            i += 1
        found[name] = (parent, texture)
        i += 1
    return found


def _floats(element: ET.Element | None, count: int, default: list[float]) -> list[float] | None:
    if element is None or not (element.text or "").strip():
        return default
    try:
        values = [float(v) for v in (element.text or "").split()]
    except ValueError:
        return None
    return values if len(values) == count else None


def _script_texture(script: ET.Element, model_dir: pathlib.Path, sdf: pathlib.Path, where: str) -> pathlib.Path:
    name = (script.findtext("name") or "").strip()
    dirs = [resolve_uri(u.text or "", model_dir) for u in script.findall("uri")]
    files: list[pathlib.Path] = []
    for d in dirs:
        if d.is_dir():
            files += sorted(d.glob("*.material"))
        elif d.suffix == ".material" and d.is_file():
            files.append(d)
    materials: dict[str, tuple[str | None, str | None, pathlib.Path]] = {}
    for f in files:
        for mat, (parent, texture) in parse_materials(f.read_text(errors="replace")).items():
            materials.setdefault(mat, (parent, texture, f))
    seen: list[str] = []
    current: str | None = name
    while current and current not in seen and current in materials:
        seen.append(current)
        parent, texture, f = materials[current]
        if texture:
            places = [*(d for d in dirs if d.is_dir()), f.parent, f.parent.parent / "textures", model_dir]
            for place in places:
                if (place / texture).is_file():
                    return place / texture
            raise _fail(
                f"expected the texture '{texture}' of material '{current}' ({f}) in "
                f"{', '.join(str(p) for p in dict.fromkeys(places))}, found no such file",
                where,
            )
        current = parent
    if seen:
        raise _fail(f"expected a texture_unit with a texture in material '{name}' ({materials[name][2]}), found none",
                    where)
    looked = ", ".join(str(f) for f in files) or "no .material files in " + ", ".join(str(d) for d in dirs)
    builtin = " (a Gazebo built-in material has no floor texture)" if name.startswith("Gazebo/") else ""
    raise _fail(f"expected material '{name}' of {sdf} in {looked}, found no such material{builtin}", where)


def read_ground_plane(path: pathlib.Path, where: str = "") -> GroundPlane:
    """The first textured <plane> visual of a Gazebo model (folder or .sdf file)."""
    sdf = model_sdf(path, where)
    model_dir = sdf.parent
    try:
        root = ET.parse(sdf).getroot()
    except ET.ParseError as exc:
        raise _fail(f"expected SDF (XML) in {sdf}, found a parse error: {exc}", where) from None
    planes, untextured = 0, []
    for visual in root.iter("visual"):
        plane = visual.find("geometry/plane")
        if plane is None:
            continue
        planes += 1
        label = visual.get("name", "?")
        size = _floats(plane.find("size"), 2, [1.0, 1.0])  # SDF's default plane size is 1 x 1
        normal = _floats(plane.find("normal"), 3, [0.0, 0.0, 1.0])
        if size is None or min(size) <= 0.0:
            raise _fail(f"expected <size> of two positive metres in visual '{label}' of {sdf}, "
                        f"found '{plane.findtext('size')}'", where)
        if normal is None or abs(normal[0]) > 1e-6 or abs(normal[1]) > 1e-6 or normal[2] <= 0.0:
            raise _fail(f"expected a floor plane (<normal>0 0 1</normal>) in visual '{label}' of {sdf}, "
                        f"found '{plane.findtext('normal')}'", where)
        script = visual.find("material/script")
        albedo = visual.find("material/pbr/metal/albedo_map")
        if albedo is None:
            albedo = visual.find("material/pbr/specular/albedo_map")
        if script is not None and script.find("name") is not None:
            texture = _script_texture(script, model_dir, sdf, where)
        elif albedo is not None and (albedo.text or "").strip():
            texture = resolve_uri(albedo.text or "", model_dir)
        else:
            untextured.append(label)
            continue
        return GroundPlane(sdf, label, (size[0], size[1]), texture)
    if not planes:
        raise _fail(f"expected a <visual> with <geometry><plane> (the ground) in {sdf}, found none", where)
    raise _fail(f"expected a textured ground plane in {sdf} (<material><script> or <pbr> albedo_map), found only "
                f"untextured plane visuals: {', '.join(untextured)}", where)


def gazebo_world(offices: list[str], start_before: int, sim: SimSpec, base_dir: pathlib.Path, where: str = "") -> World:
    """The world drawn on a Gazebo model's ground plane: its texture stretched over its <size>."""
    spec = sim.world
    assert isinstance(spec, GazeboWorld)
    ground = read_ground_plane((base_dir / spec.gazebo_model).resolve(), where)
    rgb = read_rgb(ground.texture, where, field=FIELD)
    pixel_m = scale(rgb.shape, list(ground.size_m), where, field=FIELD)
    return floor_world(offices, start_before, sim, rgb, pixel_m, spec.start, ground.texture, where, field=FIELD)
