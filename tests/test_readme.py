"""README keeps the two set-up-and-run commands, and CI runs exactly the test one."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def ci_test_command() -> str:
    lines = [line for line in (ROOT / ".ci" / "run").read_text().splitlines()
             if line.strip() and not line.startswith("#") and not line.startswith(("set ", "cd ", "rm "))]
    assert len(lines) == 1, lines
    return lines[0].strip()


def test_ci_runs_the_readme_test_command() -> None:
    assert ci_test_command() in README


def test_readme_has_the_simulator_command() -> None:
    assert re.search(r"python3 -m venv \.venv && .*pip install .* && \.venv/bin/run-mission missions/lab\.yaml --sim", README)


def test_readme_errors_are_what_the_tool_prints(tmp_path: Path) -> None:
    text = (ROOT / "missions" / "lab.yaml").read_text().replace("cruise_speed:", "cruise_sped:")
    broken = tmp_path / "broken.yaml"
    broken.write_text(text)
    proc = subprocess.run([sys.executable, "-m", "missions.commands.cli", str(broken), "--sim"], cwd=ROOT, capture_output=True, text=True)
    message = proc.stderr.strip().split(": error: ", 1)[1].replace(str(broken), "missions/broken.yaml")
    assert message.split(": ", 1)[1] in README
