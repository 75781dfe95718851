"""Draw docs/architecture.svg from the code: which package uses which (the import graph).

    python docs/architecture.py            # rewrite docs/architecture.svg
    python docs/architecture.py --check    # exit 1 if the picture is out of date

Boxes are the packages and sub-packages the import-linter contracts name (pyproject.toml),
in their layers; an arrow is "imports". Drawn from grimp's import graph, without Graphviz.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import grimp

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "architecture.svg"
#: Rows top to bottom, as the layers contract has them; each box is a package (or a few modules).
ROWS: list[list[tuple[str, str, tuple[str, ...]]]] = [
    [("commands", "run-mission, mission, replay, report", ("missions.commands",)),
     ("testing", "the test rig (SimRig)", ("missions.testing",)),
     ("telemetry", "run logs (MCAP)", ("missions.telemetry",))],
    [("mission language", "schema, loader, checks, compiler, runner, backends", (
        "missions.schema", "missions.loader", "missions.checks", "missions.loaded", "missions.compiler", "missions.runner",
        "missions.backends", "missions.calibration_file", "missions.yaml_positions", "missions.errors",
        "missions.treeviews", "missions.json_schema"))],
    [("behaviours", "py_trees nodes, the registry, the run state", ("behaviours",))],
    [("perception", "line, patches, colours (pure)", ("perception",)),
     ("localization", "the Bayes filter (pure)", ("localization",)),
     ("hal", "the backend interface and table", ("hal.base", "hal.backends", "hal.config", "hal.errors")),
     ],
    [("hal.sim", "the simulator", ("hal.sim",)), ("hal.real", "TurtleBot3, XM430, camera", ("hal.real",))],
]
W, H, GAP_X, GAP_Y, MARGIN = 230, 58, 30, 56, 50


def owner(module: str) -> str | None:
    best, length = None, -1
    for row in ROWS:
        for name, _, prefixes in row:
            for p in prefixes:
                if (module == p or module.startswith(p + ".")) and len(p) > length:
                    best, length = name, len(p)
    return best


def edges() -> set[tuple[str, str]]:
    graph = grimp.build_graph("missions", "behaviours", "perception", "localization", "hal")
    out = set()
    for module in graph.modules:
        a = owner(module)
        for imported in graph.find_modules_directly_imported_by(module):
            b = owner(imported)
            if a and b and a != b:
                out.add((a, b))
    return out


def svg(links: set[tuple[str, str]]) -> str:
    width = max(len(r) for r in ROWS) * (W + GAP_X) - GAP_X + 2 * MARGIN
    height = len(ROWS) * (H + GAP_Y) - GAP_Y + 2 * MARGIN
    pos: dict[str, tuple[float, float]] = {}
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{height}" font-family="sans-serif">',
             '<defs><marker id="a" viewBox="0 0 10 10" refX="10" refY="5" markerWidth="7" markerHeight="7" '
             'orient="auto"><path d="M0,0 L10,5 L0,10 z" fill="#555"/></marker></defs>',
             f'<rect width="{width}" height="{height}" fill="white"/>']
    for r, row in enumerate(ROWS):
        row_w = len(row) * (W + GAP_X) - GAP_X
        x0 = (width - row_w) / 2
        for c, (name, _, _) in enumerate(row):
            pos[name] = (x0 + c * (W + GAP_X), MARGIN + r * (H + GAP_Y))
    for a, b in sorted(links):
        (xa, ya), (xb, yb) = pos[a], pos[b]
        if ya == yb:  # same row: an arc over the boxes between
            x1, x2, y = xa + W / 2, xb + W / 2, ya
            path = f"M{x1:.0f},{y:.0f} Q{(x1 + x2) / 2:.0f},{y - 40:.0f} {x2:.0f},{y:.0f}"
        else:
            down = yb > ya
            x1, y1 = xa + W / 2 + (xb - xa) * 0.12, ya + (H if down else 0)
            x2, y2 = xb + W / 2 - (xb - xa) * 0.12, yb + (0 if down else H)
            path = f"M{x1:.0f},{y1:.0f} L{x2:.0f},{y2:.0f}"
        parts.append(f'<path d="{path}" fill="none" stroke="#555" stroke-width="1.2" marker-end="url(#a)" '
                     'opacity="0.6"/>')
    for row in ROWS:
        for name, note, _ in row:
            x, y = pos[name]
            parts.append(f'<rect x="{x:.0f}" y="{y:.0f}" width="{W}" height="{H}" rx="8" fill="#eef3fb" stroke="#36c"/>')
            parts.append(f'<text x="{x + W / 2:.0f}" y="{y + 24:.0f}" text-anchor="middle" font-size="15" '
                         f'font-weight="bold">{name}</text>')
            parts.append(f'<text x="{x + W / 2:.0f}" y="{y + 43:.0f}" text-anchor="middle" font-size="10.5" '
                         f'fill="#333">{note}</text>')
    parts.append("</svg>")
    return "\n".join(parts) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--check", action="store_true", help="exit 1 if docs/architecture.svg is out of date")
    args = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    text = svg(edges())
    if args.check:
        current = OUT.read_text() if OUT.exists() else ""
        if current != text:
            print("docs/architecture.svg is out of date: run python docs/architecture.py", file=sys.stderr)
            return 1
        return 0
    OUT.write_text(text)
    print(f"wrote {OUT.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
