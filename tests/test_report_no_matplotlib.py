"""Issue 14, item 4: `mission report` without matplotlib still prints the text summary."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest
from logged_runs import lab_run

from missions.commands.cli import mission_main


def test_report_without_matplotlib_prints_the_summary_and_says_why_no_figures(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    log, summary = lab_run()
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    assert mission_main(["report", str(log), "--out", str(tmp_path / "report")]) == 0
    out, err = capsys.readouterr()
    assert "outcome" in out.lower() or "completed" in out
    assert len(out.strip().splitlines()) >= 3  # the whole text summary
    assert "no figures" in err and "matplotlib" in err and "Traceback" not in err
    assert sorted(p.name for p in (tmp_path / "report").iterdir()) == ["summary.txt"]


def test_matplotlib_is_a_regular_dependency() -> None:
    import tomllib

    from logged_runs import ROOT

    deps = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]
    assert any(d.startswith("matplotlib") for d in deps)
