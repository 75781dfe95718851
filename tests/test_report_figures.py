"""Issue 14 item 10: the line-error figure shows the error of line-following ticks only (a patch read, a
crossing or a delivery turn is drawn apart), and its legend sits beside the plots, not over the data."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from logged_runs import lab_run  # noqa: E402

from missions.commands.report import line_and_commands, summary_text  # noqa: E402
from missions.telemetry import channels as ch  # noqa: E402
from missions.telemetry.reader import read_log  # noqa: E402


def _active_leaf_at(log, times: np.ndarray) -> list[str]:
    snaps = log.messages(ch.SNAPSHOT)
    out = []
    for t in times:
        before = [s for s in snaps if s["t"] <= t]
        out.append(before[-1]["active"] if before else "")
    return out


def test_the_line_error_is_drawn_for_line_following_ticks_only() -> None:
    log = read_log(lab_run()[0])
    fig = line_and_commands(log, plt)
    try:
        t = log.series(ch.PERCEPTION, "t")
        found = np.array([p["line_found"] for p in log.messages(ch.PERCEPTION)], dtype=bool)
        active = _active_leaf_at(log, t)
        following = np.array([a == "Follow line" for a in active])
        assert (found & ~following).sum() > 50, "the run should have crossings and delivery turns that see the tape"
        assert {"Drive across", "Turn to office", "Double-check colour"} <= set(active)
        (line,) = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "line error (following)"]
        drawn = np.isfinite(np.asarray(line.get_ydata(), dtype=float))
        assert np.array_equal(drawn, found & following)
        (other,) = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "line error, other ticks"]
        assert np.array_equal(np.isfinite(np.asarray(other.get_ydata(), dtype=float)), found & ~following)
    finally:
        plt.close(fig)
    assert "while following the line" in summary_text(log)


def test_the_legend_covers_no_data() -> None:
    log = read_log(lab_run()[0])
    fig = line_and_commands(log, plt)
    try:
        fig.canvas.draw()
        legend = fig.axes[0].get_legend()
        box = legend.get_window_extent()
        for ax in fig.axes:
            assert not box.overlaps(ax.get_window_extent()), "the legend is drawn over a plot"
        figure = fig.bbox
        assert figure.x0 <= box.x0 and box.x1 <= figure.x1 and figure.y0 <= box.y0 and box.y1 <= figure.y1
    finally:
        plt.close(fig)
