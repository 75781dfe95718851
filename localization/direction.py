"""Which way round the loop is the robot driving? The colours' order says.

Why: the map lists the offices in driving order. A robot put down facing the other way (or
turned round by a slip, a kidnap, a search that crept onto the loop behind it) follows the
tape just as well, but reads the colours in reverse order. The filter's motion model then
contradicts almost every reading: it re-localizes again and again, never delivers, and the
robot circles until the battery dies (lab.yaml reversed: 33 re-localizations in 300 s).

The test is a Bayes factor between two motion models over the last ``window`` readings: the
mission's kernel for its control (``forward``: mostly +1 office per patch) and the same
kernel mirrored (mostly -1). Each sequence likelihood is the product of the filter's
normalisers p(z_t | z_<t), run from a uniform belief over the window only, so the verdict
follows a robot turned round mid-run within a few patches and what it read before does not
hold it back. On a map whose reversed colour order is a rotation of itself the two models
explain every sequence equally well and the factor stays near 1: the test never fires there.

Pure numpy, no I/O, no clock.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass

import numpy as np

from localization.bayes import LoopBayesFilter

#: Uniform belief mixed in after each update of the two window filters, so that one reading no
#: colour model expects (a zero in the measurement model) cannot zero a sequence's likelihood.
MIX = 0.01


@dataclass(frozen=True)
class DirectionVerdict:
    """The test after one reading: the log Bayes factor for "reversed" and the belief it implies."""

    readings: int  # readings in the window
    log_factor: float  # ln p(window | mirrored kernel) - ln p(window | the mission's kernel)
    reversed: bool  # the factor passed the threshold with a full window
    belief: np.ndarray  # (N,) where the robot is under the mirrored kernel (its belief after the last reading)


class DirectionCheck:
    """Compares the mission's motion kernel with its mirror image on the latest readings."""

    def __init__(self, filt: LoopBayesFilter, u: int, *, window: int, bayes_factor: float) -> None:
        """``filt``: the mission's filter (its offices, readings and state model); ``u``: its control."""
        if window < 2:
            raise ValueError(f"window must be at least 2 readings, got {window}")
        if not bayes_factor > 1.0:
            raise ValueError(f"bayes_factor must be above 1, got {bayes_factor}")
        self._kernel = {int(k): float(p) for k, p in filt.kernel(u).items() if p > 0.0}
        self._mirrored = {-k: p for k, p in self._kernel.items()}
        self._filters = (filt.moving_by(self._kernel, uniform_mix=MIX), filt.moving_by(self._mirrored, uniform_mix=MIX))
        self._readable = {z for z, lik in filt.likelihoods().items() if lik.any()}  # a reading no office gives says nothing
        self.window = window
        self.log_threshold = math.log(bayes_factor)
        self._readings: deque[str] = deque(maxlen=window)

    @property
    def observable(self) -> bool:
        """False when the kernel is its own mirror image (``stay``): direction cannot show in the readings."""
        return self._kernel != self._mirrored

    def reset(self) -> None:
        """Forget the window (after turning round: the readings before were driven the other way)."""
        self._readings.clear()

    def observe(self, reading: str) -> DirectionVerdict:
        """Add ``reading`` (a colour the filter was updated with) and test the window."""
        if reading in self._readable:
            self._readings.append(reading)
        ours, _ = self._log_likelihood(self._filters[0])
        theirs, belief = self._log_likelihood(self._filters[1])
        log_factor = theirs - ours
        full = len(self._readings) == self.window
        return DirectionVerdict(len(self._readings), log_factor,
                                self.observable and full and log_factor >= self.log_threshold, belief)

    def _log_likelihood(self, filt: LoopBayesFilter) -> tuple[float, np.ndarray]:
        """ln p(window) under ``filt``'s kernel, from a uniform belief, and the belief after the window."""
        filt.reset()
        total = 0.0
        for z in self._readings:
            filt.predict(+1)  # ``filt`` predicts with its one kernel whatever the control
            filt.update(z)
            if not filt.last_evidence > 0.0:
                return -math.inf, filt.belief.copy()
            total += math.log(filt.last_evidence)
        return total, filt.belief.copy()
