"""Issue 14 item 10: `mission calibrate` rewrote a calibration file git tracks without saying so."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from missions.commands.calibrate import git_tracked

ROOT = Path(__file__).resolve().parents[1]


def _repo_with(tmp_path: Path, name: str) -> Path:
    repo = tmp_path / "repo"
    repo.mkdir()
    git = ["git", "-c", "user.email=t@example.com", "-c", "user.name=t", "-c", "commit.gpgsign=false"]
    subprocess.run([*git, "init", "-q", str(repo)], check=True)
    (repo / name).write_text("# the shipped calibration\n")
    subprocess.run([*git, "-C", str(repo), "add", name], check=True)
    subprocess.run([*git, "-C", str(repo), "commit", "-qm", "shipped"], check=True)
    return repo / name


def test_git_tracked(tmp_path: Path) -> None:
    tracked = _repo_with(tmp_path, "cal.yaml")
    assert git_tracked(tracked)
    (tracked.parent / "new.yaml").write_text("x: 1\n")
    assert not git_tracked(tracked.parent / "new.yaml") and not git_tracked(tracked.parent / "absent.yaml")
    (tmp_path / "loose.yaml").write_text("x: 1\n")
    assert not git_tracked(tmp_path / "loose.yaml")  # not in a repository at all


def test_calibrate_says_it_rewrote_a_tracked_file(tmp_path: Path) -> None:
    tracked = _repo_with(tmp_path, "lab_calibrated.yaml")
    proc = subprocess.run([sys.executable, "-c", "import sys; from missions.commands.cli import mission_main; "
                           "sys.exit(mission_main(sys.argv[1:]))", "calibrate", "missions/lab_calibrated.yaml", "--sim",
                           "--out", str(tracked)], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    assert (f"wrote {tracked}, replacing the file that was there, which git tracks: `git diff {tracked}` shows what "
            f"changed, `git checkout -- {tracked}` puts the committed one back") in proc.stdout
    assert proc.stderr.strip().splitlines()[-1] == (f"mission: warning: {tracked}: rewrote a file git tracks "
                                                    f"(`git checkout -- {tracked}` restores it)")
    assert tracked.read_text() != "# the shipped calibration\n"


def test_the_note_for_an_untracked_file(tmp_path: Path) -> None:
    from missions.commands.calibrate import CalibrateResult, replaced_note

    result = CalibrateResult(None, tmp_path / "c.yaml", {}, False, "c.yaml", replaced=True, tracked=False)  # type: ignore[arg-type]
    assert replaced_note(result) == ", replacing the file that was there"
