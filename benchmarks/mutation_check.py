"""Small plausible bugs, one at a time: does the test named for each catch it? (A script, not a test.)

    python benchmarks/mutation_check.py              # every mutation
    python benchmarks/mutation_check.py -k clamp     # those whose label contains "clamp"

Each mutation is (label, file, old text, new text, the tests that must catch it). The tree as
it is now (tracked and untracked files git does not ignore, so work in progress counts) is
copied to a temporary folder once; each mutation is applied there, the named tests run, and
the file is restored from the pristine copy. The working tree is never written to. The named
tests are first run unmutated: a mutation only counts when its tests pass without it.

Prints caught/survived per mutation and the score; exits 1 if any survived, is stale (its
old text is no longer in the file exactly once) or broke the test run (exit code other than 0/1).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAFETY = "tests/test_safety_net.py"
CONTRACT = "tests/test_backend_contract.py"
EXTENSION = "tests/test_extension.py"


@dataclass(frozen=True)
class Mutation:
    label: str
    file: str
    old: str
    new: str
    tests: tuple[str, ...]


def forbid_goes(file: str, test_id: str) -> Mutation:
    return Mutation(f"extra='forbid' goes in {file}", file, 'extra="forbid"', 'extra="ignore"',
                    (f"{SAFETY}::test_a_typo_in_an_optional_key_is_an_error[{test_id}]",))


MUTATIONS = [
    # issue 10's survivors
    Mutation("a delivered target can be queued again", "behaviours/localize.py",
             "state.task_here(estimate.office) is not None", "estimate.office in state.targets",
             (f"{SAFETY}::test_an_office_already_delivered_is_never_queued_again",)),
    Mutation("deliver_confidence: >= instead of >", "behaviours/localize.py",
             "estimate.probability > self.cfg.deliver_confidence", "estimate.probability >= self.cfg.deliver_confidence",
             (f"{SAFETY}::test_deliver_confidence_is_a_strict_threshold_as_in_the_report",)),
    Mutation("min_updates ignored", "behaviours/localize.py",
             "and self._agreeing_readings() >= self.cfg.min_updates", "and True",
             (f"{SAFETY}::test_a_confident_belief_waits_for_min_updates_readings",)),
    Mutation("limit_wheels scales v only", "hal/real/diffdrive.py",
             "return linear * scale, angular * scale", "return linear * scale, angular",
             (f"{SAFETY}::test_a_clamped_sharp_turn_keeps_its_curvature_on_the_xm430_backend",
              f"{SAFETY}::test_a_clamped_sharp_turn_keeps_its_curvature_on_the_turtlebot_backend")),
    Mutation("located column off by one", "missions/yaml_positions.py",
             "node.start_mark.column + 1)", "node.start_mark.column)",
             (f"{SAFETY}::test_a_mission_check_error_points_at_the_line_and_column",)),
    forbid_goes("behaviours/config.py", "behaviours/config.py"),
    forbid_goes("localization/config.py", "localization/config.py"),
    forbid_goes("perception/config.py", "perception/config.py"),
    forbid_goes("hal/config.py", "hal/config.py"),
    forbid_goes("hal/sim/config.py", "hal/sim/config.py"),
    forbid_goes("missions/schema.py", "missions/schema.py"),
    Mutation("a pre-empted motion leaf keeps the wheels turning", "behaviours/base.py",
             "self._hal.stop()  # pre-empted", "pass  # pre-empted",
             (f"{SAFETY}::test_pre_empting_a_motion_node_leaves_a_zero_command",)),
    # the backend contract
    Mutation("no platform clamp on linear", "hal/base.py",
             "max(-self.max_linear, min(self.max_linear, linear))", "linear",
             (f"{CONTRACT}::test_commands_are_clamped_to_the_platform_limits",)),
    Mutation("NaN angular passes", "hal/base.py",
             "ang = 0.0 if angular != angular else", "ang =",
             (f"{CONTRACT}::test_commands_are_clamped_to_the_platform_limits",)),
    Mutation("stop() does nothing", "hal/base.py",
             '"""Command zero velocity."""\n        self.command(0.0, 0.0)', '"""Command zero velocity."""',
             (f"{CONTRACT}::test_stop_gives_zero",)),
    Mutation("the simulator's close leaves the wheels turning", "hal/sim/backend.py",
             "        self.command(0.0, 0.0)\n        self._running = False", "        self._running = False",
             (f"{CONTRACT}::test_close_leaves_the_wheels_at_zero[sim]",)),
    Mutation("a real robot's close sends no zero", "hal/real/robot.py",
             "steps = [lambda: self._write_velocity(0.0, 0.0)]", "steps = []",
             (f"{CONTRACT}::test_close_leaves_the_wheels_at_zero[turtlebot]",)),
    Mutation("the TurtleBot clamps no wheel", "hal/real/turtlebot.py",
             "v, w = limit_wheels(v, w, self.max_wheel_mps)", "pass",
             (f"{SAFETY}::test_a_clamped_sharp_turn_keeps_its_curvature_on_the_turtlebot_backend",
              "tests/test_turtlebot_backend.py::test_bad_gains_never_reach_the_wheels_beyond_their_limits")),
    Mutation("the simulator has no IMU", "hal/sim/backend.py",
             "        return Imu(tilt, accel, self._t)", "        return None",
             (f"{CONTRACT}::test_imu_presence_matches_the_table[sim]",)),
    # the backend table and the node registry
    Mutation("plug-in backends ignored", "hal/backends.py",
             "if isinstance(entry, BackendEntry) and", "if False and",
             (f"{EXTENSION}::test_an_installed_backend_joins_the_table_without_editing_ours",)),
    # (Dropping `if ep.name in table: continue` is an equivalent mutant: the entry's own name is
    # checked after loading too; the early check only spares importing the plug-in.)
    Mutation("a plug-in may replace ours under another name", "hal/backends.py",
             "isinstance(entry, BackendEntry) and entry.name not in table:", "isinstance(entry, BackendEntry):",
             (f"{EXTENSION}::test_a_plug_in_cannot_replace_a_backend_of_ours",)),
    Mutation("capabilities not checked", "missions/checks.py",
             "        if not entry.has(capability):", "        if False:",
             (f"{EXTENSION}::test_a_mission_needing_what_the_new_backend_lacks_is_refused_where_it_asks",)),
    Mutation("node params ignored", "behaviours/registry.py",
             "_deep_merge(base.model_dump(), params)", "base.model_dump()",
             (f"{SAFETY}::test_pre_empting_a_motion_node_leaves_a_zero_command[CrossPatch]",)),
]


def pytest_run(tree: Path, tests: tuple[str, ...]) -> tuple[int, str]:
    """pytest's exit code (0 passed, 1 some failed, other: could not run them) and its summary line."""
    env = {**os.environ, "PYTHONPATH": str(tree), "PYTHONDONTWRITEBYTECODE": "1"}
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests],
                          cwd=tree, env=env, capture_output=True, text=True, timeout=900)
    lines = proc.stdout.strip().splitlines()
    summary = [line for line in lines if line.startswith("FAILED ") or " passed" in line or " failed" in line]
    return proc.returncode, (summary[0] if summary else (lines or [""])[-1])[:160]


def copy_tree(dest: Path) -> None:
    files = subprocess.run(["git", "ls-files", "-co", "--exclude-standard", "-z"], cwd=ROOT, capture_output=True,
                           check=True).stdout.decode().split("\0")
    for name in filter(None, files):
        src = ROOT / name
        if src.is_file():
            (dest / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dest / name)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-k", default="", help="only mutations whose label contains this")
    args = parser.parse_args()
    chosen = [m for m in MUTATIONS if args.k in m.label]
    caught = survived = stale = 0
    with tempfile.TemporaryDirectory(prefix="mutation-check-") as tmp:
        tree = Path(tmp)
        copy_tree(tree)
        named = tuple(dict.fromkeys(t for m in chosen for t in m.tests))
        code, tail = pytest_run(tree, named)
        if code != 0:
            print(f"the named tests fail without any mutation ({tail}): fix that first")
            return 2
        for m in chosen:
            path = tree / m.file
            original = path.read_text()
            if original.count(m.old) != 1:
                print(f"STALE     {m.label}: the old text is in {m.file} {original.count(m.old)} times, not once")
                stale += 1
                continue
            t0 = time.monotonic()
            path.write_text(original.replace(m.old, m.new))
            try:
                code, tail = pytest_run(tree, m.tests)
            finally:
                path.write_text(original)
            if code not in (0, 1):  # the tests could not even run (a syntax error, say): not a catch
                print(f"BROKEN    {m.label}: pytest exit code {code} ({tail})")
                stale += 1
                continue
            verdict = "SURVIVED" if code == 0 else "caught"
            caught += code == 1
            survived += code == 0
            print(f"{verdict:9s} {m.label} ({m.file}; {time.monotonic() - t0:.0f} s: {tail})", flush=True)
    total = caught + survived + stale
    print(f"score: {caught}/{total} caught, {survived} survived, {stale} stale or broken")
    return 0 if caught == total else 1


if __name__ == "__main__":
    sys.exit(main())
