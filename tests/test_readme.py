"""README keeps the two set-up-and-run commands, and CI runs exactly the test one."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import yaml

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


def readme_example(name: str) -> str:
    """The python block after ``<!-- example: NAME -->`` in README.md."""
    match = re.search(rf"<!-- example: {name} -->\n```python\n(.*?)```", README, re.S)
    assert match, f"README has no example '{name}'"
    return match.group(1)


def test_the_readme_new_behaviour_example_runs() -> None:
    proc = subprocess.run([sys.executable, "-c", readme_example("new-behaviour")], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr


def test_the_readme_new_backend_example_registers_through_an_entry_point(tmp_path: Path) -> None:
    (tmp_path / "bench_robot.py").write_text(readme_example("new-backend"))
    info = tmp_path / "bench_robot-0.1.dist-info"  # what `pip install` of a plug-in package leaves behind
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: bench-robot\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[mission_runner.backends]\nbench = bench_robot:ENTRY\n")
    lab = yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text())
    lab["robot"]["backend"] = "bench"
    (tmp_path / "bench.yaml").write_text(yaml.safe_dump(lab, sort_keys=False))
    plain = dict(lab, safety={"stale_frame_s": 0.3}, delivery={**lab["delivery"], "turn_control": "timed"},
                 crossing={**lab["crossing"], "hold_heading": False},
                 line_following={**lab["line_following"], "lost_line": {"speed": 0.05, "timeout_s": 1.0}})
    (tmp_path / "plain.yaml").write_text(yaml.safe_dump(plain, sort_keys=False))
    script = f"""
import sys
sys.path.insert(0, {str(tmp_path)!r})
from hal.backends import backend_names
from missions.backends import open_backend
from missions.compiler import compile_mission
from missions.errors import MissionError
from missions.loader import load_mission
from missions.runner import run_mission
assert "bench" in backend_names(), backend_names()
try:
    open_backend(load_mission({str(tmp_path / "bench.yaml")!r}))
    raise SystemExit("lab.yaml's lift guard was accepted on a backend without an IMU")
except MissionError as exc:
    print(exc)
mission = load_mission({str(tmp_path / "plain.yaml")!r})
robot = open_backend(mission)
result = run_mission(compile_mission(mission), robot, max_time_s=3.0)
print(result.outcome, result.reason, robot.sent[-1])
"""
    proc = subprocess.run([sys.executable, "-c", script], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    refused, ran = proc.stdout.strip().splitlines()
    assert "bench.yaml:" in refused and "safety.lift" in refused and "'bench' backend" in refused
    assert ran.startswith("failed line lost for more than 1 s") and ran.endswith("(0.0, 0.0)")  # a grey image: no tape
