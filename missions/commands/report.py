"""`mission report RUN`: figures and a short text summary from a run log.

Figures (PNG): the belief over offices after each patch reading (the report's bar charts,
as one figure), the belief over time as a heat map, the line error and the commands over
time with what the robot was doing, and in the simulator the trajectory over the floor
with the patches and deliveries marked. matplotlib is an optional extra
(``pip install 'mission-runner[report]'``); the summary needs nothing beyond the log.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from localization.bayes import LOCALIZED, readings_to_localize
from missions.errors import MissingExtra
from missions.telemetry import channels as ch
from missions.telemetry.reader import LoggedRun, read_log
from missions.telemetry.world import floor_image

#: Colour names on a map as matplotlib draws them (the names matplotlib lacks fall back to grey).
_COLOUR_FALLBACK = "#9e9e9e"
#: Behaviours shaded behind the time plots, by the branch that was running.
_ACTIVITIES = (("Deliver", "#f4c27a"), ("Read patch", "#a8d5a2"), ("Cross patch", "#c9c3ee"),
               ("Search line", "#f7e07a"), ("Stale camera guard", "#f29b9b"))
FIGURES = ("belief_at_patches.png", "belief_heatmap.png", "line_and_commands.png", "trajectory.png",
           "speed_profile.png")
#: The platform's top speed (TurtleBot3 Waffle Pi), drawn on the speed profile.
TOP_SPEED = 0.26
#: Curvature (1/m, heading change per metre driven, over STRAIGHT_WINDOW_M) below which the path is straight.
STRAIGHT_CURVATURE = 0.5
STRAIGHT_WINDOW_M = 0.1


@dataclass
class Report:
    summary: str
    files: list[Path]
    warning: str | None = None  # figures not drawn (matplotlib missing): the summary is still whole


def default_out_dir(log_path: Path) -> Path:
    """``runs/X.mcap`` -> ``runs/X-report/``."""
    return log_path.with_name(log_path.stem + "-report")


def make_report(run: str | Path, out_dir: str | Path | None = None) -> Report:
    """Write the figures and ``summary.txt`` for the log ``run``; return the summary and the files."""
    log = read_log(run, frames=False)  # the report counts frames; their images stay on disk
    out = Path(out_dir) if out_dir is not None else default_out_dir(log.path)
    text = summary_text(log)  # needs no plotting library
    try:
        plt = _pyplot()
    except MissingExtra as exc:
        out.mkdir(parents=True, exist_ok=True)
        (out / "summary.txt").write_text(text + "\n", encoding="utf-8")
        return Report(text, [out / "summary.txt"], warning=f"no figures: {exc}")
    out.mkdir(parents=True, exist_ok=True)
    files = []
    for name, draw in (("belief_at_patches.png", belief_at_patches), ("belief_heatmap.png", belief_heatmap),
                       ("line_and_commands.png", line_and_commands), ("trajectory.png", trajectory),
                       ("speed_profile.png", speed_profile)):
        fig = draw(log, plt)
        if fig is None:
            continue
        path = out / name
        fig.savefig(path, dpi=100)
        plt.close(fig)
        files.append(path)
    (out / "summary.txt").write_text(text + "\n", encoding="utf-8")
    files.append(out / "summary.txt")
    return Report(text, files)


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise MissingExtra("mission report draws its figures with matplotlib, which is not installed; "
                           "install it with: pip install 'mission-runner[report]'") from None
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _office_colour(name: str) -> str:
    from matplotlib.colors import is_color_like

    return name if is_color_like(name) else _COLOUR_FALLBACK


# --------------------------------------------------------------------- figures


def belief_at_patches(log: LoggedRun, plt: Any) -> Any:
    """One small bar chart per patch reading: p(office) after the update, true office marked."""
    start = log.start
    labels, colours, targets = start["labels"], start["colours"], set(start["targets"])
    updates = log.events("bayes_update")
    deliveries = {round(e["t"], 6): e["data"]["office"] for e in log.events("delivery_started")}
    n = max(1, len(updates))
    cols = min(n, 5)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols + 0.6, 2.1 * rows + 0.9), sharey=True, squeeze=False)
    x = np.arange(len(labels))
    bar_colours = [_office_colour(c) for c in colours]
    for k, ax in enumerate(axes.flat):
        if k >= len(updates):
            ax.axis("off")
            continue
        e = updates[k]
        d = e["data"]
        belief = np.array(d.get("belief") or [], dtype=float)
        if belief.size:
            ax.bar(x, belief, color=bar_colours, edgecolor="#333", linewidth=0.4)
        truth = d.get("true_office")
        if truth is not None:
            ax.annotate("true", (truth, 1.0), xytext=(truth, 1.12), ha="center", fontsize=7,
                        arrowprops={"arrowstyle": "-|>", "color": "black", "lw": 0.8})
        delivered = deliveries.get(round(e["t"], 6))
        title = f"#{k + 1} {e['t']:.0f} s: read {d['reading']}\n-> {labels[d['office']]} (p={d['probability']:.2f})"
        ax.set_title(title + ("  DELIVER" if delivered is not None else ""), fontsize=8,
                     color="#b00020" if delivered is not None else "black")
        ax.set_ylim(0, 1.25)
        ax.set_yticks([0, 0.5, 1.0])
        ax.set_xticks(x)
        ax.set_xticklabels([f"{lab}*" if i in targets else lab for i, lab in enumerate(labels)], fontsize=6)
        ax.tick_params(axis="y", labelsize=7)
    fig.suptitle(f"{start['mission']}: belief over offices after each patch reading (bars in the office colour; "
                 "* target)", fontsize=9)
    fig.supxlabel("office", fontsize=8)
    fig.supylabel("p(office)", fontsize=8)
    fig.tight_layout()
    return fig


def belief_heatmap(log: LoggedRun, plt: Any) -> Any:
    """p(office) over time as a heat map, with the true office and the deliveries."""
    start = log.start
    beliefs = log.messages(ch.BELIEF)
    if not beliefs:
        return None
    t = np.array([b["t"] for b in beliefs])
    grid = np.array([b["belief"] for b in beliefs]).T
    labels = start["labels"]
    fig, ax = plt.subplots(figsize=(10, 3.8))
    edges = np.concatenate([t, [t[-1] + (t[-1] - t[-2] if len(t) > 1 else 0.05)]])
    mesh = ax.pcolormesh(edges, np.arange(len(labels) + 1) - 0.5, grid, cmap="viridis", vmin=0, vmax=1, shading="flat")
    fig.colorbar(mesh, ax=ax, label="p(office)", pad=0.01)
    poses = log.messages(ch.POSE)
    true = [((p.get("true") or {}).get("office_under_camera")) for p in poses]
    if any(v is not None for v in true):
        tt = np.array([p["t"] for p, v in zip(poses, true) if v is not None])
        ax.scatter(tt, [v for v in true if v is not None], s=4, color="white", marker="s", label="office under the camera (truth)")
    for i, e in enumerate(log.events("bayes_update")):
        ax.axvline(e["t"], color="white", lw=0.5, alpha=0.5, label="patch reading" if i == 0 else None)
    for i, e in enumerate(log.events("delivery_started")):
        ax.plot(e["t"], e["data"]["office"], marker="*", ms=14, color="#ff4d6d", mec="black",
                ls="none", label="delivery" if i == 0 else None)
    ax.set_yticks(range(len(labels)))
    ax.set_yticklabels(labels)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("office")
    ax.set_title(f"{start['mission']}: belief over time")
    ax.legend(loc="upper left", fontsize=7, framealpha=0.8)
    fig.tight_layout()
    return fig


def _activity_spans(log: LoggedRun) -> dict[str, list[tuple[float, float]]]:
    """For each shaded branch, the time spans in which it was running."""
    spans: dict[str, list[tuple[float, float]]] = {name: [] for name, _ in _ACTIVITIES}
    snaps = log.messages(ch.SNAPSHOT)
    open_at: dict[str, float] = {}
    for s in snaps:
        running = set(s["running"])
        for name, _ in _ACTIVITIES:
            if name in running and name not in open_at:
                open_at[name] = s["t"]
            elif name not in running and name in open_at:
                spans[name].append((open_at.pop(name), s["t"]))
    end = log.duration_s
    for name, t0 in open_at.items():
        spans[name].append((t0, end))
    return spans


#: The leaf that follows the tape (missions/compiler.py): the line error means something only on its ticks.
FOLLOWING = "Follow line"


def following_line(log: LoggedRun, t: np.ndarray) -> np.ndarray:
    """For each time in ``t``: was the line follower the active behaviour (not a patch read, crossing, delivery
    turn or search)? From the tree snapshots, each holding until the next."""
    snaps = log.messages(ch.SNAPSHOT)
    if not snaps:
        return np.ones(len(t), dtype=bool)  # no snapshots logged: nothing to tell the ticks apart by
    times = np.array([s["t"] for s in snaps], dtype=float)
    active = np.array([s.get("active") == FOLLOWING for s in snaps], dtype=bool)
    idx = np.searchsorted(times, np.asarray(t, dtype=float), side="right") - 1
    return np.where(idx >= 0, active[np.clip(idx, 0, None)], False)


def line_and_commands(log: LoggedRun, plt: Any) -> Any:
    """Line error (pixels), forward and turn commands over time, shaded by activity."""
    start = log.start
    per = log.messages(ch.PERCEPTION)
    cmd = log.messages(ch.CMD)
    if not per or not cmd:
        return None
    t = log.series(ch.PERCEPTION, "t")
    err = log.series(ch.PERCEPTION, "line_error_px")
    found = np.array([p["line_found"] for p in per])
    tc = log.series(ch.CMD, "t")
    following = following_line(log, t)
    fig, axes = plt.subplots(3, 1, figsize=(12, 6.2), sharex=True)
    spans = _activity_spans(log)
    for ax in axes:
        for name, colour in _ACTIVITIES:
            for i, (a, b) in enumerate(spans[name]):
                ax.axvspan(a, b, color=colour, alpha=0.45, lw=0, label=name if (i == 0 and ax is axes[0]) else None)
    # the error the controller steered by: line-following ticks only; a patch read, a crossing or a delivery
    # turn sees the tape at odd angles (or not at all) and steers by something else, drawn apart in grey
    axes[0].plot(t, np.where(found & following, err, np.nan), lw=0.8, color="#1f4e79", label="line error (following)")
    if (found & ~following).any():
        axes[0].plot(t, np.where(found & ~following, err, np.nan), lw=0.6, color="#9e9e9e", alpha=0.8,
                     label="line error, other ticks")
    lost = ~found & following
    if lost.any():
        axes[0].plot(t[lost], np.zeros(lost.sum()), "|", color="#b00020", ms=6, label="line not seen")
    axes[0].axhline(0, color="black", lw=0.5)
    axes[0].set_ylabel("line error (px)")
    axes[1].plot(tc, log.series(ch.CMD, "linear"), lw=0.9, color="#2e7d32")
    axes[1].set_ylabel("forward (m/s)")
    axes[2].plot(tc, log.series(ch.CMD, "angular"), lw=0.9, color="#6a1b9a")
    axes[2].axhline(0, color="black", lw=0.5)
    axes[2].set_ylabel("turn (rad/s)")
    axes[2].set_xlabel("time (s)")
    axes[0].set_title(f"{start['mission']}: line error and commands (set-point {start['setpoint_px']:g} px)")
    # beside the plots, never over the data
    axes[0].legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=7, framealpha=0.85)
    fig.tight_layout()
    return fig


def trajectory(log: LoggedRun, plt: Any) -> Any:
    """Simulator only: the true path (and odometry) over the floor; patches and deliveries marked."""
    world = log.world
    poses = [p for p in log.messages(ch.POSE) if p.get("true")]
    if world is None or not poses:
        return None
    start = log.start
    labels = start["labels"]
    ex = world["extent_m"]
    aspect = (ex[3] - ex[2]) / max(ex[1] - ex[0], 1e-9)
    fig, ax = plt.subplots(figsize=(9, max(3.5, 9 * aspect)))
    ax.imshow(floor_image(world), extent=ex, origin="upper", interpolation="bilinear")
    true_xy = np.array([[p["true"]["x"], p["true"]["y"]] for p in poses])
    ax.plot(true_xy[:, 0], true_xy[:, 1], color="#d62728", lw=1.6, label="true path")
    odom = [p["odom"] for p in log.messages(ch.POSE) if p.get("odom")]
    if odom and world.get("start_pose"):
        sx, sy, th0 = world["start_pose"]
        o = np.array([[q["x"], q["y"]] for q in odom])
        # the simulator's odometry counts from (0, 0, 0) in the start pose's frame: put it on the floor
        c, s = math.cos(th0), math.sin(th0)
        o = np.column_stack([sx + c * o[:, 0] - s * o[:, 1], sy + s * o[:, 0] + c * o[:, 1]])
        ax.plot(o[:, 0], o[:, 1], color="#1f77b4", lw=1.0, ls="--", label="odometry (drifts)")
    for patch in world["patches"]:
        cx, cy = patch["centre_xy"]
        ax.annotate(labels[patch["office"]], (cx, cy), ha="center", va="center", fontsize=8, fontweight="bold",
                    bbox={"boxstyle": "round,pad=0.2", "fc": "white", "ec": "#333", "alpha": 0.85})
    pose_at = {round(p["t"], 6): p["true"] for p in poses}
    for i, e in enumerate(log.events("delivery_started")):
        p = pose_at.get(round(e["t"], 6))
        if p is None:
            continue
        ax.plot(p["x"], p["y"], marker="*", ms=18, color="#ffd700", mec="black", ls="none",
                label="delivery" if i == 0 else None)
        ax.annotate(f"to {labels[e['data']['office']]}", (p["x"], p["y"]), xytext=(8, 8), textcoords="offset points",
                    fontsize=8, color="black")
    ax.plot(true_xy[0, 0], true_xy[0, 1], marker="o", ms=8, color="white", mec="black", ls="none", label="start")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(f"{start['mission']}: trajectory (office labels at the patches)")
    ax.legend(loc="upper right", fontsize=7, framealpha=0.85)
    fig.tight_layout()
    return fig


@dataclass
class SpeedProfile:
    """Speed over the run, one value per tick interval, from the logged poses.

    The distance is the simulator's true path when logged, else odometry's; the heading is the
    same source's. ``part`` names what the robot was doing: "straight" and "curve" (following the
    line, by the path's curvature), "patch" (reading or crossing a patch), "delivery", "search".
    """

    t: np.ndarray  # interval start times, s
    dt: np.ndarray  # interval lengths, s
    s: np.ndarray  # distance driven at the interval start, m
    speed: np.ndarray  # m/s over the interval
    part: np.ndarray  # str per interval
    source: str  # "true" or "odometry"

    def mean_speed(self, part: str) -> float | None:
        """Distance over time in the intervals of ``part`` (None if there are none)."""
        seconds = self.seconds(part)
        return self.distance(part) / seconds if seconds > 0 else None

    def seconds(self, part: str) -> float:
        return float(np.sum(self.dt[self.part == part]))

    def distance(self, part: str) -> float:
        sel = self.part == part
        return float(np.sum(self.speed[sel] * self.dt[sel]))


#: Profile parts in the order the table gives them, with their colours.
SPEED_PARTS = (("straight", "#1f77b4"), ("curve", "#ff7f0e"), ("patch", "#2ca02c"), ("delivery", "#d62728"),
               ("search", "#bcbd22"))


def speed_profile_of(log: LoggedRun) -> SpeedProfile | None:
    """The run's speed per tick interval, or None when the log has fewer than two poses."""
    poses = log.messages(ch.POSE)
    truth = [p for p in poses if p.get("true") and p["true"].get("distance_m") is not None]
    if len(truth) >= 2:
        t = np.array([p["t"] for p in truth], dtype=float)
        dist = np.array([p["true"]["distance_m"] for p in truth], dtype=float)
        theta = np.array([p["true"]["theta"] for p in truth], dtype=float)
        source = "true"
    else:
        odo = [p for p in poses if p.get("odom")]
        if len(odo) < 2:
            return None
        t = np.array([p["t"] for p in odo], dtype=float)
        xy = np.array([[p["odom"]["x"], p["odom"]["y"]] for p in odo], dtype=float)
        dist = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(xy, axis=0).T))])
        theta = np.array([p["odom"]["theta"] for p in odo], dtype=float)
        source = "odometry"
    dt = np.diff(t)
    ok = dt > 0
    ds = np.diff(dist)
    speed = np.where(ok, ds / np.where(ok, dt, 1.0), 0.0)
    turn = np.abs((np.diff(theta) + np.pi) % (2 * np.pi) - np.pi)
    # curvature over a window of STRAIGHT_WINDOW_M of path around each interval
    cs = np.concatenate([[0.0], np.cumsum(ds)])
    ct = np.concatenate([[0.0], np.cumsum(turn)])
    mid = (cs[:-1] + cs[1:]) / 2.0
    lo = np.searchsorted(cs, mid - STRAIGHT_WINDOW_M / 2.0, side="left")
    hi = np.clip(np.searchsorted(cs, mid + STRAIGHT_WINDOW_M / 2.0, side="right"), 0, len(cs) - 1)
    lo = np.clip(np.minimum(lo, hi - 1), 0, None)
    curvature = (ct[hi] - ct[lo]) / np.maximum(cs[hi] - cs[lo], 1e-6)
    branch = _branch_at(log, t[:-1])
    part = np.where(curvature < STRAIGHT_CURVATURE, "straight", "curve").astype(object)
    for name, label in (("Read patch", "patch"), ("Cross patch", "patch"), ("Deliver", "delivery"),
                        ("Search line", "search")):
        part[branch == name] = label
    return SpeedProfile(t[:-1], dt, dist[:-1] - dist[0], speed, part.astype(str), source)


def _branch_at(log: LoggedRun, t: np.ndarray) -> np.ndarray:
    """For each time: the shaded branch (``_ACTIVITIES``) running then, or "" (from the tree snapshots)."""
    snaps = log.messages(ch.SNAPSHOT)
    names = [name for name, _ in _ACTIVITIES]
    out = np.array([""] * len(t), dtype=object)
    if not snaps:
        return out
    times = np.array([x["t"] for x in snaps], dtype=float)
    branch = []
    for x in snaps:
        running = set(x["running"])
        branch.append(next((n for n in names if n in running), ""))
    idx = np.searchsorted(times, np.asarray(t, dtype=float), side="right") - 1
    values = np.array(branch, dtype=object)
    return np.where(idx >= 0, values[np.clip(idx, 0, None)], "")


def speed_table(profile: SpeedProfile) -> list[tuple[str, float | None, float, float]]:
    """(part, mean speed m/s, seconds, metres) for each part the run had."""
    return [(name, profile.mean_speed(name), profile.seconds(name), profile.distance(name))
            for name, _ in SPEED_PARTS if profile.seconds(name) > 0]


def speed_profile(log: LoggedRun, plt: Any) -> Any:
    """Speed over the distance driven, coloured by what the robot was doing, with the top speed and a table."""
    profile = speed_profile_of(log)
    if profile is None:
        return None
    start = log.start
    fig, (ax, tab) = plt.subplots(1, 2, figsize=(13, 4.2), gridspec_kw={"width_ratios": [3.2, 1.0]})
    for name, colour in SPEED_PARTS:
        sel = profile.part == name
        if not sel.any():
            continue
        # intervals of one part joined, the others left out (a turn in place is a point at its distance)
        ax.plot(profile.s, np.where(sel, profile.speed, np.nan), color=colour, lw=1.4, label=name)
    ax.axhline(TOP_SPEED, color="black", lw=0.8, ls="--", label=f"top speed {TOP_SPEED:g} m/s")
    for i, e in enumerate(log.events("delivery_started")):
        k = np.searchsorted(profile.t, e["t"], side="right") - 1
        if 0 <= k < len(profile.s):
            ax.axvline(profile.s[k], color="#d62728", lw=0.6, alpha=0.6, label="delivery decided" if i == 0 else None)
    ax.set_xlabel("distance driven (m" + (", simulator truth)" if profile.source == "true" else ", odometry)"))
    ax.set_ylabel("speed (m/s)")
    ax.set_ylim(0, max(TOP_SPEED, float(np.nanmax(profile.speed)) if profile.speed.size else 0.0) * 1.15)
    ax.set_title(f"{start['mission']}: speed over the run")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0, fontsize=7, framealpha=0.85)
    tab.axis("off")
    rows = [[name, "-" if v is None else f"{v:.3f}", f"{sec:.1f}", f"{m:.2f}"] for name, v, sec, m in speed_table(profile)]
    total_t, total_s = float(np.sum(profile.dt)), float(np.sum(profile.speed * profile.dt))
    rows.append(["whole run", f"{total_s / total_t:.3f}" if total_t > 0 else "-", f"{total_t:.1f}", f"{total_s:.2f}"])
    table = tab.table(cellText=rows, colLabels=["part", "mean m/s", "s", "m"], loc="center", cellLoc="right")
    table.auto_set_font_size(False)
    table.set_fontsize(8)
    table.scale(1.0, 1.4)
    fig.tight_layout()
    return fig


# --------------------------------------------------------------------- summary


def summary_text(log: LoggedRun) -> str:
    """A short, plain-text account of the run."""
    start = log.start
    labels = start["labels"]
    end = log.end
    lines = [f"run log:   {log.path}",
             f"mission:   {start['mission']} ({start['mission_file']}), backend {start['backend']}"
             + (f", seed {start['seed']}" if start.get("seed") is not None else "") + f", started {start['started_at']}"]
    if end is not None:
        lines.append(f"outcome:   {end['outcome']}: {end['reason']}")
    else:
        lines.append(f"outcome:   unknown: the log stops at {log.duration_s:.1f} s without an end "
                     f"(the run was killed or crashed; {log.cut_off or 'no end record'})")
    ticks = len(log.messages(ch.CMD))
    lines.append(f"duration:  {log.duration_s:.1f} s on the robot's clock, {ticks} ticks"
                 + (f", {end['summary'].get('wall_time_s', 0):.1f} s wall" if end and end.get("summary") else ""))
    updates = log.events("bayes_update")
    readings = " ".join(e["data"]["reading"] for e in updates) or "none"
    lines.append(f"readings:  {len(updates)} patches: {readings}")
    truth = [e["data"].get("true_office") for e in updates]
    if updates and all(v is not None for v in truth):
        colours = start["colours"]
        right = sum(e["data"]["reading"] == colours[v] for e, v in zip(updates, truth))
        beliefs = [e["data"].get("belief") or [0.0] * len(labels) for e in updates]
        loc = readings_to_localize(b[v] for b, v in zip(beliefs, truth))
        lines.append(f"           {right} of {len(updates)} of the true colour; localized (p >= {LOCALIZED:g} on the true office) "
                     + (f"after {loc} patches" if loc else "never"))
    for e in log.events("delivery_started"):
        d = e["data"]
        true = d.get("true_office")
        verdict = "" if true is None else (" (correct)" if true == d["office"] else f" (WRONG: truly at {labels[true]})")
        lines.append(f"delivery:  office {labels[d['office']]} at {e['t']:.1f} s, confidence {d['confidence']:.2f}{verdict}")
    finished = {e["data"]["office"] for e in log.events("delivery_finished")}
    missing = [labels[t] for t in start["targets"] if t not in finished]
    if missing:
        lines.append(f"not delivered: {', '.join(missing)}")
    err = log.series(ch.PERCEPTION, "line_error_px")
    found = np.array([p["line_found"] for p in log.messages(ch.PERCEPTION)], dtype=bool)
    following = following_line(log, log.series(ch.PERCEPTION, "t"))
    if (found & following).any():
        e = np.abs(err[found & following])
        lines.append(f"line:      |error| median {np.nanmedian(e):.1f} px, 95th percentile {np.nanpercentile(e, 95):.1f} px "
                     f"while following the line ({100 * following.mean():.0f}% of ticks); not seen in "
                     f"{100 * (1 - found[following].mean()):.0f}% of those")
    profile = speed_profile_of(log)
    if profile is not None and profile.dt.sum() > 0:
        parts = ", ".join(f"{name} {v:.3f}" for name, v, _, _ in speed_table(profile) if v is not None
                          and name != "delivery")
        total = float(np.sum(profile.speed * profile.dt))
        lines.append(f"speed:     {total:.2f} m driven ({'simulator truth' if profile.source == 'true' else 'odometry'}), "
                     f"mean {total / profile.dt.sum():.3f} m/s; mean m/s {parts}")
    summary = (end or {}).get("summary") or {}
    if summary.get("lap_ratio") is not None:
        lines.append(f"limit:     {summary['physical_limit_s']:.1f} s physical limit for {summary['true_distance_m']:.2f} m "
                     f"and {len(summary.get('deliveries', []))} deliveries; this run took {summary['lap_ratio']:.2f}x")
    counts = {k: len(log.events(k)) for k in ("line_lost", "guard_triggered", "turn_timeout", "error")}
    notable = ", ".join(f"{v} {k}" for k, v in counts.items() if v)
    lines.append(f"events:    {len(log.events())} logged" + (f"; {notable}" if notable else ""))
    for e in log.events("error"):
        lines.append(f"error:     at {e['t']:.1f} s: {e['data'].get('message', '')}")
    frames = len(log.messages(ch.CAMERA))
    lines.append(f"frames:    {frames} camera frames logged" + ("" if log.complete else "; the log was cut off (no MCAP footer)"))
    return "\n".join(lines)
