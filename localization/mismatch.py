"""Noticing that a reading contradicts the belief: a likelihood test per reading.

Why: a Bayes filter that is confident and wrong (the robot was lifted and put down elsewhere,
a patch was missed, a stain was read as one) keeps most of its mass on the wrong office for
several readings, and a delivery gate on the belief alone then delivers with false confidence.

The test compares the predicted probability of the reading, p(z) = sum_x p(z | x) bel(x) over
the predicted belief (the filter's normaliser), with the probability readings have on average
under that same belief, E[p(z)] = sum_z p(z)^2. A confident belief expects its own colour
(E ~ 0.8); reading a colour it says is absent gives p(z) ~ 0.03: a ratio far below 1. An
unsure belief expects little (E ~ 0.25), so nothing read then is a surprise.

On a mismatch the caller mixes uniform belief in (re-localizes) and deliveries wait until
enough readings agree again: ``consistent`` counts the readings since the last mismatch.
Pure: no I/O, no clock. (Augmented MCL's w_fast/w_slow averages answer the same question for
particle filters; with one reading per office they react several offices too late here.)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping


@dataclass(frozen=True)
class Verdict:
    """One reading's test: its predicted probability, the expected one, and the outcome."""

    evidence: float
    expected: float
    mismatch: bool

    @property
    def ratio(self) -> float:
        return self.evidence / self.expected if self.expected > 0 else 1.0


class MismatchDetector:
    """Flags readings whose predicted probability is below ``min_ratio`` of the expected one."""

    def __init__(self, min_ratio: float) -> None:
        if not 0.0 < min_ratio < 1.0:
            raise ValueError(f"min_ratio must be in (0, 1), got {min_ratio}")
        self.min_ratio = min_ratio
        self.consistent = 0  # readings since the last mismatch (all readings if none yet)
        self.mismatches = 0

    def flag(self) -> None:
        """Count a contradiction found by other evidence (the distance driven, localization/odometry.py)."""
        self.mismatches += 1
        self.consistent = 0

    def check(self, predictive: Mapping[str, float], reading: str) -> Verdict:
        """Test ``reading`` against ``predictive`` (p(z) for every reading z, before the update)."""
        evidence = float(predictive.get(reading, 0.0))
        expected = sum(p * p for p in predictive.values())
        mismatch = expected > 0.0 and evidence < self.min_ratio * expected
        if mismatch:
            self.mismatches += 1
            self.consistent = 0
        else:
            self.consistent += 1
        return Verdict(evidence, expected, mismatch)
