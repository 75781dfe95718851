"""The architecture holds: imports point down, no circles, the sim and the robots apart.

The contracts are in pyproject.toml ([tool.importlinter]); this runs them as part of the
README test command, and shows that a single upward import breaks them.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("missions", "behaviours", "perception", "localization", "hal")
LINT = [sys.executable, "-c", "import sys; from importlinter.cli import lint_imports_command; sys.exit(lint_imports_command())"]


def lint(cwd: Path) -> subprocess.CompletedProcess[str]:
    env = {"PYTHONPATH": str(cwd), "PATH": "/usr/bin:/bin"}
    return subprocess.run([*LINT, "--no-cache"], cwd=cwd, capture_output=True, text=True, timeout=120, env=env)


def copy_tree(tmp_path: Path) -> Path:
    for pkg in PACKAGES:
        shutil.copytree(ROOT / pkg, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__", "*.png", "*.yaml"))
    shutil.copy(ROOT / "pyproject.toml", tmp_path / "pyproject.toml")
    return tmp_path


def test_the_import_contracts_hold() -> None:
    proc = lint(ROOT)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "4 kept, 0 broken" in proc.stdout


def test_an_upward_import_breaks_the_layers(tmp_path: Path) -> None:
    tree = copy_tree(tmp_path)
    base = tree / "hal" / "base.py"
    base.write_text(base.read_text() + "\nfrom missions.errors import MissionError  # noqa: E402,F401\n")
    proc = lint(tree)
    assert proc.returncode != 0
    assert "BROKEN" in proc.stdout and "hal.base -> missions.errors" in proc.stdout


def test_a_circle_between_modules_breaks_the_no_circles_contract(tmp_path: Path) -> None:
    tree = copy_tree(tmp_path)
    colour = tree / "perception" / "colour.py"
    colour.write_text(colour.read_text() + "\nfrom perception import normalise  # noqa: E402,F401\n")
    proc = lint(tree)
    assert proc.returncode != 0 and "no import circles" in proc.stdout


def test_the_readme_picture_is_drawn_from_the_code_as_it_is() -> None:
    proc = subprocess.run([sys.executable, str(ROOT / "docs" / "architecture.py"), "--check"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
