"""What a map's colour sequence allows: how many readings localize at best, or never.

On a loop of offices read one colour at a time, the robot can know where it is after k
readings only if every run of k consecutive colours occurs at one place only. A map whose
colours repeat under rotation (G O G O) has no such k: no number of readings tells its
offices apart.
"""

from __future__ import annotations

from collections.abc import Sequence


def readings_to_localize_at_best(colours: Sequence[str]) -> int | None:
    """The least k such that every window of k consecutive colours (driving forward, wrapping
    round the loop) is unique; None if the sequence repeats under rotation."""
    n = len(colours)
    for k in range(1, n + 1):
        windows = {tuple(colours[(i + j) % n] for j in range(k)) for i in range(n)}
        if len(windows) == n:
            return k
    return None
