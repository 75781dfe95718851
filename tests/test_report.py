"""`mission report RUN`: the figures and the summary a user gets from a run log."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from logged_runs import ROOT, lab_run
from matplotlib.image import imread

from missions.commands.cli import mission_main
from missions.commands.report import FIGURES


def _looks_like_a_figure(path: Path) -> None:
    assert 15_000 < path.stat().st_size < 1_500_000, (path.name, path.stat().st_size)
    image = imread(path)
    h, w = image.shape[:2]
    assert w >= 700 and h >= 300, (path.name, image.shape)
    assert float(np.std(image[..., :3])) > 0.05, f"{path.name} is (nearly) blank"


def test_report_turns_a_simulated_lab_log_into_figures_and_a_summary(tmp_path: Path,
                                                                     capsys: pytest.CaptureFixture[str]) -> None:
    log, summary = lab_run()
    assert mission_main(["report", str(log), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    for name in FIGURES:
        _looks_like_a_figure(tmp_path / name)
    text = (tmp_path / "summary.txt").read_text()
    assert out == text
    assert "outcome:   completed: all targets delivered" in text
    assert "delivery:  office 4 at" in text and "(correct)" in text and "WRONG" not in text
    assert f"{summary['ticks']} ticks" in text
    assert "localized (p >= 0.9 on the true office) after" in text


def test_report_of_a_run_cut_off_by_a_crash_still_draws_what_was_logged(tmp_path: Path,
                                                                        capsys: pytest.CaptureFixture[str]) -> None:
    log, _ = lab_run()
    data = log.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: int(len(data) * 0.6)])  # what a kill leaves: no summary, no footer, a torn last record
    assert mission_main(["report", str(cut)]) == 0
    assert "outcome:   unknown: the log stops at" in capsys.readouterr().out
    out = tmp_path / "cut-report"
    for name in ("belief_at_patches.png", "belief_heatmap.png", "line_and_commands.png", "trajectory.png"):
        assert (out / name).stat().st_size > 15_000


def test_report_on_a_file_that_is_not_a_run_log_is_one_clear_error(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    bogus = tmp_path / "notes.mcap"
    bogus.write_text("shopping list\n")
    assert mission_main(["report", str(bogus)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("mission: error: ") and "not an MCAP run log" in err and "\n" not in err
    assert mission_main(["report", str(tmp_path / "nope.mcap")]) == 2
    assert "no such run log" in capsys.readouterr().err


def test_report_without_matplotlib_says_which_extra_to_install(tmp_path: Path) -> None:
    log, _ = lab_run()
    code = ("import sys; sys.modules['matplotlib'] = None\n"  # as if the optional extra were not installed
            "from missions.commands.cli import mission_main; sys.exit(mission_main(sys.argv[1:]))")
    proc = subprocess.run([sys.executable, "-c", code, "report", str(log), "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert proc.returncode == 0  # the text summary is whole without it (issue 14 item 4), with a warning why
    assert "pip install 'mission-runner[report]'" in proc.stderr and "Traceback" not in proc.stderr
