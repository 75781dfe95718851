"""Issue 14 item 10: the line-error figure shows the error of line-following ticks only (a patch read, a
crossing or a delivery turn is drawn apart), and its legend sits beside the plots, not over the data."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
import yaml  # noqa: E402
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
        assert (found & ~following).sum() > 25, "the run should have crossings and delivery turns that see the tape"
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


def test_the_speed_profile_covers_the_run_and_tells_straights_curves_patches_and_deliveries_apart() -> None:
    """Issue 13 item 1: the speed over a lap, from the logged poses, with a table of mean speeds."""
    from missions.commands.report import speed_profile, speed_profile_of, speed_table

    path, summary = lab_run()
    log = read_log(path)
    profile = speed_profile_of(log)
    assert profile.source == "true"
    assert float(np.sum(profile.speed * profile.dt)) == pytest.approx(summary["true_distance_m"], abs=0.01)
    assert float(np.sum(profile.dt)) == pytest.approx(summary["sim_time_s"], abs=0.06)
    table = {name: (v, sec, m) for name, v, sec, m in speed_table(profile)}
    assert {"straight", "curve", "patch", "delivery"} <= set(table)
    # a straight is driven at the logged mission's line_following.cruise_speed, a delivery turns in place
    cruise = yaml.safe_load(log.start["mission_yaml"])["line_following"]["cruise_speed"]
    assert table["straight"][0] == pytest.approx(cruise, abs=0.015)
    # in place but for the braking from the cruise speed (a few centimetres each)
    assert table["delivery"][2] < 0.1 * 3 and table["delivery"][1] > 3 * 2 * math.radians(90) / 1.82
    # the delivery ticks are the Deliver branch's: each delivery decided starts one
    starts = [e["t"] for e in log.events("delivery_started")]
    parts = [profile.part[np.searchsorted(profile.t, t) + 1] for t in starts]
    assert parts == ["delivery"] * len(starts)
    fig = speed_profile(log, plt)
    try:
        drawn = {ln.get_label() for ln in fig.axes[0].get_lines()}
        assert {"straight", "curve", "patch", "delivery", "top speed 0.26 m/s"} <= drawn
    finally:
        plt.close(fig)
    text = summary_text(log)
    assert "speed:     " in text and "mean m/s straight" in text
    assert f"this run took {summary['lap_ratio']:.2f}x" in text


def test_a_real_robots_speed_profile_comes_from_odometry() -> None:
    """No simulator truth in the log: the distance and the curvature are odometry's."""
    from pathlib import Path

    from missions.commands.report import speed_profile_of, speed_table
    from missions.telemetry.reader import LoggedRun

    poses, t, x, y, th = [], 0.0, 0.0, 0.0, 0.0
    for k in range(200):  # 5 s straight at 0.2 m/s, then 5 s on a 0.5 m radius at 0.2 m/s (0.4 rad/s)
        poses.append({"t": t, "odom": {"x": x, "y": y, "theta": th}, "true": None})
        w = 0.0 if k < 100 else 0.4
        x, y, th, t = x + 0.2 * 0.05 * math.cos(th), y + 0.2 * 0.05 * math.sin(th), th + w * 0.05, t + 0.05
    profile = speed_profile_of(LoggedRun(Path("robot.mcap"), {ch.POSE.topic: poses}))
    assert profile.source == "odometry"
    table = {name: (v, sec) for name, v, sec, _ in speed_table(profile)}
    assert set(table) == {"straight", "curve"}
    assert table["straight"][0] == pytest.approx(0.2, abs=1e-3) and table["curve"][0] == pytest.approx(0.2, abs=2e-3)
    # the curvature is taken over 0.1 m of path: the bend starts to show 0.05 m (0.25 s) early
    assert table["straight"][1] == pytest.approx(5.0, abs=0.3) and table["curve"][1] == pytest.approx(4.95, abs=0.3)
