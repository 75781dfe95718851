"""Turn the benchmark's raw runs into the figures and the Markdown tables README shows."""

from __future__ import annotations

import math
import statistics
from collections import defaultdict
from typing import Any, Iterable

ORDER = ["seed/generated", "lab/generated", "seed/image", "lab/image"]


def _pct(values: list[float], q: float) -> float | None:
    """Nearest-rank percentile; ``inf`` (never) sorts last."""
    if not values:
        return None
    ordered = sorted(values)
    return ordered[max(0, math.ceil(q / 100 * len(ordered)) - 1)]


def _share(flags: Iterable[bool]) -> float | None:
    flags = list(flags)
    return round(sum(flags) / len(flags), 3) if flags else None


def _num(x: float | None, digits: int = 1) -> Any:
    if x is None:
        return None
    return "never" if x == math.inf else round(x, digits)


def missions(runs: list[dict]) -> dict[str, Any]:
    by: dict[str, list[dict]] = defaultdict(list)
    for r in runs:
        by[r["variant"]].append(r)
    out: dict[str, Any] = {}
    for name in [n for n in ORDER if n in by]:
        rs = by[name]
        loc = [math.inf if r["offices_to_localize"] is None else r["offices_to_localize"] for r in rs]
        out[name] = {
            "runs": len(rs), "seeds": sorted({r["seed"] for r in rs}), "start_offices": sorted({r["start"] for r in rs}),
            "localize_median": _num(_pct(loc, 50)), "localize_p90": _num(_pct(loc, 90)),
            "localize_within_3": _share(v <= 3 for v in loc), "localize_within_4": _share(v <= 4 for v in loc),
            "localize_within_6": _share(v <= 6 for v in loc),
            "exact_targets": _share(r["exact"] for r in rs),
            "runs_with_false_delivery": sum(r["false_deliveries"] > 0 for r in rs),
            "false_deliveries": sum(r["false_deliveries"] for r in rs),
            "missed_targets": sum(r["missed_targets"] for r in rs),
            "mission_time_s_median": round(statistics.median(r["sim_time_s"] for r in rs), 1),
            "wall_s_per_run_median": round(statistics.median(r["wall_time_s"] for r in rs), 2),
            "speed_x_realtime_median": round(statistics.median(r["sim_time_s"] / r["wall_time_s"] for r in rs), 1),
            "relocalizations": sum(r["relocalizations"] for r in rs), "searches": sum(r["searches"] for r in rs),
            "stopped_at_end": all(r["stopped_at_end"] for r in rs), "within_limits": all(r["within_limits"] for r in rs),
        }
    for world in ("generated", "image"):
        seed, lab = out.get(f"seed/{world}"), out.get(f"lab/{world}")
        if seed and lab:
            out[f"ratios/{world}"] = {
                "localize_median_seed_over_lab": _ratio(seed["localize_median"], lab["localize_median"]),
                "mission_time_seed_over_lab": _ratio(seed["mission_time_s_median"], lab["mission_time_s_median"]),
            }
    return out


def _ratio(a: Any, b: Any) -> Any:
    if a == "never":
        return "never"
    if not isinstance(a, (int, float)) or not isinstance(b, (int, float)) or not b:
        return None
    return round(a / b, 2)


def laps(rows: list[dict], default_speeds: dict[str, float]) -> dict[str, Any]:
    """The lap at each variant's shipped speed (``default_speeds`` by variant, or by method)."""
    out: dict[str, Any] = {}
    for name in ORDER:
        shipped = default_speeds.get(name, default_speeds.get(name.split("/")[0]))
        rs = [r for r in rows if r["variant"] == name and shipped is not None and math.isclose(r["cruise_speed"], shipped)]
        done = [r for r in rs if r["lap_time_s"] is not None]
        if not rs:
            continue
        out[name] = {
            "runs": len(rs), "completed_laps": len(done),
            "lap_time_s": round(statistics.median(r["lap_time_s"] for r in done), 1) if done else None,
            "limit_s": round(statistics.median(r["limit_s"] for r in rs), 1),
            "ratio_to_limit": round(statistics.median(r["ratio_to_limit"] for r in done), 2) if done else None,
            "pauses_s": round(statistics.median(r["pauses_s"] for r in rs), 1),
            "loop_length_m": round(rs[0]["loop_length_m"], 2), "deliveries": [r["deliveries"] for r in rs],
        }
    return out


def speeds(rows: list[dict]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for name in ORDER:
        rs = [r for r in rows if r["variant"] == name]
        if not rs:
            continue
        table = {}
        for v in sorted({r["cruise_speed"] for r in rs}):
            at = [r for r in rs if r["cruise_speed"] == v]
            table[f"{v:.2f}"] = {"runs": len(at), "line_kept": sum(r["line_kept"] for r in at),
                                 "worst_line_distance_m": round(max(r["worst_line_distance_m"] for r in at), 3),
                                 "searches": sum(r["searches"] for r in at),
                                 "false_deliveries": sum(r["false_deliveries"] for r in at)}
        highest = None
        for v, cell in table.items():  # ascending: the highest speed with every slower one clean too
            if cell["line_kept"] != cell["runs"]:
                break
            highest = float(v)
        out[name] = {"highest_clean_speed": highest, "by_speed": table}
    return out


def faults(rows: list[dict]) -> dict[str, Any]:
    out: dict[str, Any] = defaultdict(dict)
    for label in sorted({r["label"] for r in rows}):
        for fault in sorted({r["fault"] for r in rows if r["label"] == label}):
            rs = [r for r in rows if r["label"] == label and r["fault"] == fault]
            out[label][fault] = {
                "runs": len(rs), "recovered": sum(r["recovered"] for r in rs),
                "failed_cleanly": sum(r["failed_cleanly"] for r in rs),
                "unsafe": sum(not (r["recovered"] or r["failed_cleanly"]) for r in rs),
                "false_deliveries": sum(r["false_deliveries"] for r in rs),
                "relocalizations": sum(r["relocalizations"] for r in rs), "searches": sum(r["searches"] for r in rs),
                "turns_round": sum(r.get("turns_round", 0) for r in rs),  # rows from before localization.direction: 0
            }
    return dict(out)


def cost_ratios(cost: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    per = {r["variant"]: r for r in cost.get("per_tick", [])}
    if "lab/generated" in per and "seed/generated" in per:
        out["tick_lab_over_seed"] = _ratio(per["lab/generated"]["tick_ms_median"], per["seed/generated"]["tick_ms_median"])
        out["speed_lab_over_seed"] = _ratio(per["lab/generated"]["speed_x_realtime"],
                                            per["seed/generated"]["speed_x_realtime"])
    off = {r["offices"]: r for r in cost.get("offices", [])}
    if 12 in off:
        out["tick_over_12_offices"] = {n: _ratio(r["tick_ms_median"], off[12]["tick_ms_median"]) for n, r in off.items()}
        out["patch_tick_over_12_offices"] = {n: _ratio(r["patch_tick_ms_median"], off[12]["patch_tick_ms_median"])
                                             for n, r in off.items()}
    res = {r["width"]: r for r in cost.get("resolution", [])}
    if 640 in res:
        out["tick_over_640"] = {w: _ratio(r["tick_ms_median"], res[640]["tick_ms_median"]) for w, r in res.items()}
        out["render_over_640"] = {w: _ratio(r["render_ms_median"], res[640]["render_ms_median"]) for w, r in res.items()}
    return out


# ------------------------------------------------------------------ Markdown


def issue13(results: dict[str, Any]) -> list[str]:
    """Issue 13's done-when figures, measured in this run: the lap ratio, the simulator, the fault
    soak's count, the sweep's scaling (as ratios)."""
    rows: list[tuple[str, str]] = []
    lr = results.get("lap_ratio")
    if lr:
        n = lr["runs"]
        rows.append((f"lap ratio: lab.yaml's own mission over {n} seeds, time / physical limit, median / max",
                     f"{lr['lap_ratio_median']:.3f} / {lr['lap_ratio_max']:.3f}"))
        kept = f"{lr['false_deliveries']}; {n - lr['line_kept']} of {n}; {lr['exact']} of {n}"
        rows.append(("... false deliveries; runs that lost the line (line_lost, a search or off the tape); exact", kept))
    sim = results.get("sim")
    if sim:
        md = sim["medians"]
        title = (f"simulator, {sim['mission']} at 640x480 with the run log ({sim['runs']} run{'s' * (sim['runs'] != 1)}): "
                 "in process / whole process, x real time")
        figures = (f"{md['in_process_x']:.1f} / {md['whole_process_x']:.1f} "
                   f"({md['cpu_per_wall']:.2f} CPU s per wall s)")
        rows.append((title, figures))
    lab = results.get("faults", {}).get("lab/generated", {})
    if lab:
        per = " / ".join(map(str, sorted({v["runs"] for v in lab.values()})))
        total = sum(v["runs"] for v in lab.values())
        unsafe = sum(v["unsafe"] for v in lab.values())
        rows.append((f"fault soak, lab.yaml: runs per fault ({len(lab)} faults); unsafe runs",
                     f"{per}; {unsafe} of {total}"))
    sc = results.get("scaling")
    if sc:
        sweeps = sc["sweeps"]
        labels = " / ".join(r["label"] for r in sweeps)
        walls = " / ".join(f"{r['wall_s']:.1f}" for r in sweeps)
        ratios = " / ".join(f"{r['speed_up']:.2f}x" for r in sweeps)
        same = "" if sc.get("same_runs", True) else "; the rows differ between sweeps"
        title = (f"`mission sweep {sc['mission']} --seeds {sc['seeds']}`, timed from outside, {labels}: "
                 "wall s (speed-up over the first)")
        rows.append((title, f"{walls} ({ratios}){same}"))
    if not rows:
        return []
    return ["| issue 13, measured in this run | |", "|---|---|", *(f"| {a} | {b} |" for a, b in rows), ""]


def _missions_header(results: dict[str, Any], names: list[str]) -> str:
    n = results.get("counts") or {}
    if "seeds" not in n:
        return "| | " + " | ".join(names) + " |"
    why = (f"runs per world: ours {n['seeds']}, the report's method {n['report_seeds']}, seeds over the 12 start "
           "offices in turn (the runs from one start office agree across seeds, except the report's on the image "
           "world, and each of the report's is ~540 sim s)")
    return f"| {why} | " + " | ".join(names) + " |"


def markdown(results: dict[str, Any]) -> str:
    lines = [f"Measured {results['date']} on {results['machine']['summary']} with `{results['command']}` "
             f"({results['wall_min']:.0f} min wall).", ""]
    lines += issue13(results)
    m = results.get("missions", {})
    if m:
        lines += [_missions_header(results, [n for n in ORDER if n in m]),
                  "|---" * (1 + sum(n in m for n in ORDER)) + "|"]
        rows = [
            ("runs (seeds; start offices)", lambda s: f"{s['runs']} ({len(s['seeds'])}; {len(s['start_offices'])})"),
            ("offices to localize, median / p90", lambda s: f"{s['localize_median']} / {s['localize_p90']}"),
            ("localized within 3 / 4 / 6 offices", lambda s: f"{_pc(s['localize_within_3'])} / "
                                                             f"{_pc(s['localize_within_4'])} / {_pc(s['localize_within_6'])}"),
            ("exactly the targets delivered", lambda s: _pc(s["exact_targets"])),
            ("false deliveries (runs with one)", lambda s: f"{s['false_deliveries']} ({s['runs_with_false_delivery']})"),
            ("missed targets", lambda s: str(s["missed_targets"])),
            ("mission time, median (sim s)", lambda s: str(s["mission_time_s_median"])),
            ("simulator speed, median (x real time)", lambda s: str(s["speed_x_realtime_median"])),
        ]
        for title, cell in rows:
            lines.append(f"| {title} | " + " | ".join(cell(m[n]) for n in ORDER if n in m) + " |")
        lp = results.get("laps", {})
        if lp:
            lines.append("| lap with 3 deliveries / physical limit (s) | " + " | ".join(
                f"{lp[n]['lap_time_s']} / {lp[n]['limit_s']} ({lp[n]['ratio_to_limit']}x)" if n in lp else ""
                for n in ORDER if n in m) + " |")
        sp = results.get("speeds", {})
        if sp:
            lines.append("| highest cruise speed never losing the line (m/s) | " + " | ".join(
                _speed(sp[n]) if n in sp else "" for n in ORDER if n in m) + " |")
        lines.append("")
    c = results.get("cost", {})
    if c.get("per_tick"):
        lines += ["| cost at 640x480 | tick (perception + tree) median / p99 ms | render median ms "
                  "| speed x real time | peak memory MB |", "|---|---|---|---|---|"]
        for r in c["per_tick"]:
            lines.append(f"| {r['variant']} | {_ms(r['tick_ms_median'])} / {_ms(r['tick_ms_p99'])} "
                         f"| {_ms(r['render_ms_median'])} | {r['speed_x_realtime']:.0f} | {r['peak_rss_mb']:.0f} |")
        lines.append("")
    if c.get("offices"):
        lines += ["| offices on the map | " + " | ".join(str(r["offices"]) for r in c["offices"]) + " |",
                  "|---" * (1 + len(c["offices"])) + "|",
                  "| tick median / p99 ms | " + " | ".join(f"{_ms(r['tick_ms_median'])} / {_ms(r['tick_ms_p99'])}"
                                                        for r in c["offices"]) + " |",
                  "| tick with a Bayes update, median ms | " + " | ".join(_ms(r["patch_tick_ms_median"])
                                                                        for r in c["offices"]) + " |", ""]
    if c.get("resolution"):
        lines += ["| camera | " + " | ".join(f"{r['width']}x{r['height']}" for r in c["resolution"]) + " |",
                  "|---" * (1 + len(c["resolution"])) + "|",
                  "| tick median ms | " + " | ".join(_ms(r["tick_ms_median"]) for r in c["resolution"]) + " |",
                  "| render median ms | " + " | ".join(_ms(r["render_ms_median"]) for r in c["resolution"]) + " |",
                  "| speed x real time | " + " | ".join(f"{r['speed_x_realtime']:.0f}" for r in c["resolution"]) + " |",
                  ""]
    f = results.get("faults", {})
    if f:
        faults_seen = sorted({k for v in f.values() for k in v})
        labels = sorted(f)
        lines += ["| fault: recovered / failed cleanly / unsafe | " + " | ".join(labels) + " |",
                  "|---" * (1 + len(labels)) + "|",
                  "| runs per fault | " + " | ".join(
                      " / ".join(map(str, sorted({v["runs"] for v in f[lb].values()}))) for lb in labels) + " |"]
        for fault in faults_seen:
            lines.append(f"| {fault} | " + " | ".join(
                f"{f[lb][fault]['recovered']} / {f[lb][fault]['failed_cleanly']} / {f[lb][fault]['unsafe']}"
                if fault in f[lb] else "" for lb in labels) + " |")
        lines.append("")
    return "\n".join(lines)


def _speed(cell: dict[str, Any]) -> str:
    if cell["highest_clean_speed"] is not None:
        return f"{cell['highest_clean_speed']:.2f}"
    return f"none (lost at {min(cell['by_speed'])})"


def _ms(x: float | None) -> str:
    return "" if x is None else f"{x:.2f}"


def _pc(x: float | None) -> str:
    return "" if x is None else f"{100 * x:.0f}%"
