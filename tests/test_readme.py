"""README keeps the two set-up-and-run commands, and CI runs exactly the test one."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path
from typing import Any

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


# ------------------------------------------------------- every snippet and command (issue 14 item 2)

import json  # noqa: E402
import os  # noqa: E402
import shlex  # noqa: E402
import signal  # noqa: E402
import time  # noqa: E402

import pytest  # noqa: E402

from missions.commands.cli import _parser_run, _parser_tools  # noqa: E402

BIN = Path(sys.executable).parent


def readme_output(command: str) -> str:
    """The plain block after ``<!-- output: COMMAND -->``: what README says COMMAND prints."""
    match = re.search(rf"<!-- output: {re.escape(command)} -->\n```\n(.*?)```", README, re.S)
    assert match, f"README shows no output of '{command}'"
    return match.group(1)


def test_every_output_block_is_tested() -> None:
    tested = {"mission check missions/examples/broken.yaml", "mission show missions/lab.yaml",
              "mission doctor missions/lab.yaml --port /dev/pts/0 --camera run.mp4"}
    assert set(re.findall(r"<!-- output: (.*?) -->", README)) == tested
    assert set(re.findall(r"<!-- example: (.*?) -->", README)) == {"new-behaviour", "new-backend", "sim-rig"}


def test_the_readme_broken_mission_prints_the_readme_lines() -> None:
    proc = subprocess.run([str(BIN / "mission"), "check", "missions/examples/broken.yaml"], cwd=ROOT,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == readme_output("mission check missions/examples/broken.yaml")


def test_the_readme_tree_is_what_mission_show_prints() -> None:
    proc = subprocess.run([str(BIN / "mission"), "show", "missions/lab.yaml"], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 0
    assert proc.stdout.strip() == readme_output("mission show missions/lab.yaml").strip()


def test_the_readme_sim_rig_example_runs_under_pytest(tmp_path: Path) -> None:
    """As a user's own test file: the sim_rig fixture comes from the installed package's pytest plugin."""
    (tmp_path / "test_mine.py").write_text(readme_example("sim-rig"))
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", "--rootdir", str(tmp_path),
                           str(tmp_path / "test_mine.py")], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout[-3000:] + proc.stderr[-2000:]
    assert "1 passed" in proc.stdout


def _video(path: Path) -> Path:
    import cv2
    import numpy as np

    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (640, 480))
    for _ in range(30):
        writer.write(np.full((480, 640, 3), 150, np.uint8))
    writer.release()
    return path


def test_the_readme_doctor_example_runs_against_the_shipped_emulator(tmp_path: Path) -> None:
    """README's emulator command (tests/emulators/serve_opencr.py), then README's doctor command and output."""
    sh = re.search(r"```sh\n(python tests/emulators/serve_opencr\.py[^\n]*)\n(mission doctor [^\n]*)\n```", README)
    assert sh, "README shows how to start the emulator"
    serve = shlex.split(sh.group(1).split("#")[0].rstrip(" &"))
    emulator = subprocess.Popen([sys.executable, *serve[1:]], cwd=ROOT, stdout=subprocess.PIPE, text=True)
    try:
        port = emulator.stdout.readline().strip()
        assert port.startswith("/dev/"), port
        _video(tmp_path / "run.mp4")
        doctor = shlex.split(sh.group(2))
        assert doctor == ["mission", "doctor", "missions/lab.yaml", "--port", "/dev/pts/0", "--camera", "run.mp4"]
        proc = subprocess.run([str(BIN / "mission"), "doctor", str(ROOT / "missions" / "lab.yaml"), "--port", port,
                               "--camera", "run.mp4"], cwd=tmp_path, capture_output=True, text=True, timeout=120)
    finally:
        emulator.send_signal(signal.SIGTERM)
        emulator.wait(timeout=10)
    assert emulator.returncode == 0
    assert proc.returncode == 1, proc.stdout + proc.stderr
    shown = proc.stdout.replace(port, "/dev/pts/0").replace(str(ROOT / "missions" / "lab.yaml"), "missions/lab.yaml")
    shown = re.sub(r"frame after \d+\.\d\d s", "frame after 0.01 s", shown)  # the only timing in it
    assert shown == readme_output("mission doctor missions/lab.yaml --port /dev/pts/0 --camera run.mp4")


def readme_commands() -> list[str]:
    """Every run-mission / mission command line of README's sh blocks (continuations joined, comments kept)."""
    out = []
    for block in re.findall(r"```sh\n(.*?)```", README, re.S):
        for line in block.replace("\\\n", " ").splitlines():
            for part in line.split("&&"):
                part = part.strip()
                if re.match(r"(\.venv/bin/)?(run-mission|mission) ", part):
                    out.append(part)
    return out


#: Files README's commands name that a user brings (or an earlier command makes).
PLACEHOLDERS = {"my_lab.yaml", "run.mp4", "runs/", "/dev/ttyACM1", "/dev/pts/0", "results.csv", "tree.svg", "lab.xml"}


def _argv(line: str) -> tuple[str, list[str], str]:
    """(program, arguments, comment) of a README command line; output redirections and pipes left out."""
    command, _, comment = line.partition("#")
    command = re.split(r"\s[>|]\s", command)[0]
    words = shlex.split(command)
    return Path(words[0]).name, words[1:], comment.strip()


def test_readme_has_the_commands_it_should() -> None:
    commands = readme_commands()
    assert len(commands) >= 20, commands
    programs = {_argv(c)[0] for c in commands}
    assert programs == {"run-mission", "mission"}


@pytest.mark.parametrize("line", readme_commands())
def test_every_readme_command_parses_with_the_real_options(line: str) -> None:
    """A renamed or removed option fails here; so does a mission file README names that is not there."""
    program, args, comment = _argv(line)
    parser = _parser_run() if program == "run-mission" else _parser_tools()
    try:
        parsed = parser.parse_args(args)
    except SystemExit as exc:  # argparse's way of saying no
        pytest.fail(f"README's `{line}`: {program} refuses it (exit {exc.code})")
    for word in args:
        if word.endswith(".yaml") and word not in PLACEHOLDERS:
            assert list(ROOT.glob(word)), f"README's `{line}` names {word}, which is not there"
    real_robot = program == "run-mission" and not parsed.sim and parsed.replay is None
    real_robot |= program == "mission" and parsed.command == "doctor" and "--port" not in args
    if real_robot:  # needs a robot: README says so next to it
        assert "on the robot" in comment, f"README's `{line}` drives a robot without saying so"


def _run(program: str, *args: str, cwd: Path = ROOT, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / program), *args], cwd=cwd, capture_output=True, text=True, timeout=300,
                          env={**os.environ, **(env or {})})


def test_the_readme_commands_that_need_no_robot_run(tmp_path: Path) -> None:
    """Those that take seconds, as README writes them (the others are parsed above): the tools, a simulated
    run with its JSON, then the report and the replays of that run from runs/."""
    ran = set()

    def run_line(line: str, **kwargs: Any) -> subprocess.CompletedProcess:
        program, args, _ = _argv(line)
        args = [x for a in args for x in (sorted(str(p.relative_to(ROOT)) for p in ROOT.glob(a)) if "*" in a else [a])]
        ran.add(line)
        return _run(program, *args, **kwargs)

    commands = readme_commands()
    check = next(c for c in commands if c.startswith("mission check missions/*.yaml"))
    proc = run_line(check)
    assert proc.returncode == 0, proc.stderr
    for show in [c for c in commands if c.startswith("mission show ")]:
        proc = run_line(show)
        assert proc.returncode == 0 and proc.stdout, (show, proc.stderr)
    runs = tmp_path / "runs"
    sim = next(c for c in commands if c.startswith("run-mission missions/lab.yaml --sim --seed 7 --json"))
    proc = run_line(sim, env={"MISSION_RUNNER_LOG_DIR": str(runs)})
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout)["outcome"] == "completed"
    (tmp_path / "missions").symlink_to(ROOT / "missions")  # README's paths, from a folder holding runs/
    for line in [c for c in commands if c.startswith(("mission report runs/", "run-mission --replay runs/"))]:
        if "my_lab.yaml" in line:
            continue  # the user's own mission
        proc = run_line(line, cwd=tmp_path)
        assert proc.returncode == 0, (line, proc.stderr)
    assert len(ran) >= 8, ran


@pytest.mark.parametrize("block", re.findall(r"```yaml\n(.*?)```", README, re.S),
                         ids=lambda b: "+".join(list(yaml.safe_load(b))[:3]))
def test_every_readme_yaml_snippet_is_a_valid_part_of_a_mission(block: str) -> None:
    """Each YAML block is a piece of a mission: on top of lab.yaml it loads (a mistake in it fails here)."""
    from missions.loader import load_mission_text
    from missions.testing.rig import deep_merge

    part = yaml.safe_load(block)
    data = deep_merge(yaml.safe_load((ROOT / "missions" / "lab.yaml").read_text()), part)
    if "tasks" in part:
        data.pop("targets")  # a mission gives one or the other
    load_mission_text(yaml.safe_dump(data, sort_keys=False), "README.md (yaml block)", base_path=ROOT / "missions" / "lab.yaml")
