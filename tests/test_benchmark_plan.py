"""The benchmark's plan (benchmarks/run.py): a held-out soak runs seeds the tuning soak never did."""

from __future__ import annotations

import argparse

from benchmarks import run as bench


def soak_plan(**given: object) -> list[tuple[str, int]]:
    args = argparse.Namespace(**{**{k: None for k in bench.COUNTS}, "quick": False, "sections": ["faults"],
                                 "faults": ["line_gaps", "kidnaps"], "ablations": None, **given})
    return [(p.meta["fault"], p.seed) for p in bench.plan(args)]


def test_the_soak_runs_seeds_1_to_n_by_default_and_from_soak_first_when_held_out() -> None:
    assert soak_plan(soak=3) == [("line_gaps", 1), ("line_gaps", 2), ("line_gaps", 3),
                                 ("kidnaps", 1), ("kidnaps", 2), ("kidnaps", 3)]
    assert soak_plan(soak=2, soak_first=51) == [("line_gaps", 51), ("line_gaps", 52), ("kidnaps", 51), ("kidnaps", 52)]


def test_a_held_out_soak_draws_other_faults_than_the_tuning_soak() -> None:
    tuning = [bench.scenario("line_gaps", s, 60.0) for s in range(1, 51)]
    held_out = [bench.scenario("line_gaps", s, 60.0) for s in range(51, 101)]
    assert not any(h in tuning for h in held_out)
