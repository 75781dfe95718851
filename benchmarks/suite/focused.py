"""Focused soaks: the fault soak's own scenarios, a chosen few, on a chosen mission (corner gaps, the
calibrated lab), run as `mission sweep` tasks and written to one results file."""

from __future__ import annotations

import datetime
import json
import platform
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from benchmarks.suite import runs
from missions.commands.sweep import Task, execute
from missions.testing.rig import deep_merge

#: lab.yaml's soak mission length (benchmarks/run.py MISSION_S): faults land at the soak's times.
MISSION_S = 48.5


def seed_range(text: str) -> list[int]:
    """``"A-B"`` as the seeds A to B, both included."""
    a, b = text.split("-")
    return list(range(int(a), int(b) + 1))


def run_faults(mission: Path, planned: list[tuple[str, int, dict[str, Any] | None]], *, workers: int,
               max_time_s: float, label: str) -> list[dict[str, Any]]:
    """One run of ``mission`` per (fault, seed, spec) with that one fault (None: none); the soak's rows."""
    base = yaml.safe_load(mission.read_text())
    tasks = [Task(i, yaml.safe_dump(deep_merge(base, {"sim": {"faults": {fault: [spec]}}} if spec else {}),
                                    sort_keys=False), str(mission), seed, max_time_s, runs.FAULT)
             for i, (fault, seed, spec) in enumerate(planned)]
    t0, done = time.monotonic(), [0]

    def seen(_: dict[str, Any]) -> None:
        done[0] += 1
        print(f"[{time.monotonic() - t0:6.0f} s] {label}: {done[0]}/{len(tasks)}", file=sys.stderr, flush=True)

    results = execute(tasks, workers=workers, on_result=seen)
    return [r.get("row", {"outcome": "error", "reason": r.get("mission_error", "")}) for r in results]


def tally(rows: list[dict[str, Any]], seeds: str) -> dict[str, Any]:
    """How a set of soak rows ended: recovered (every target delivered), unsafe (neither that nor a clean failure)."""
    return {"seeds": seeds, "runs": len(rows), "recovered": sum(bool(r.get("recovered")) for r in rows),
            "unsafe": sum(not (r.get("recovered") or r.get("failed_cleanly")) for r in rows),
            "failed": [r["seed"] for r in rows if not r.get("recovered")]}


def write_results(path: str, script: str, argv: list[str] | None, t0: float, summary: dict[str, Any],
                  rows: list[dict[str, Any]]) -> None:
    args = argv if argv is not None else sys.argv[1:]
    out = {"date": datetime.date.today().isoformat(), "machine": f"{platform.machine()} {platform.processor()}",
           "command": f"python benchmarks/{script} " + " ".join(args), "wall_s": round(time.monotonic() - t0, 1),
           "summary": summary, "rows": rows}
    Path(path).write_text(json.dumps(out, indent=1) + "\n")
