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
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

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

    def __init__(self, likelihood: Mapping[str, np.ndarray], kernel: Mapping[int, float], *, window: int,
                 bayes_factor: float) -> None:
        if window < 2:
            raise ValueError(f"window must be at least 2 readings, got {window}")
        if not bayes_factor > 1.0:
            raise ValueError(f"bayes_factor must be above 1, got {bayes_factor}")
        self._likelihood = {z: np.asarray(v, dtype=float) for z, v in likelihood.items()}
        self.n = len(next(iter(self._likelihood.values())))
        self._kernel = {int(k): float(p) for k, p in kernel.items() if p > 0.0}
        self._mirrored = {-k: p for k, p in self._kernel.items()}
        self._moves = (_Move(self._kernel, self.n), _Move(self._mirrored, self.n))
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
        if reading in self._likelihood and self._likelihood[reading].any():  # a reading no office gives says nothing
            self._readings.append(reading)
        ours, _ = self._log_likelihood(self._moves[0])
        theirs, belief = self._log_likelihood(self._moves[1])
        log_factor = theirs - ours
        full = len(self._readings) == self.window
        return DirectionVerdict(len(self._readings), log_factor,
                                self.observable and full and log_factor >= self.log_threshold, belief)

    def _log_likelihood(self, move: _Move) -> tuple[float, np.ndarray]:
        belief = np.full(self.n, 1.0 / self.n)
        total = 0.0
        for z in self._readings:
            posterior = self._likelihood[z] * move.predict(belief)
            evidence = float(posterior.sum())
            if not evidence > 0.0:
                return -math.inf, belief
            total += math.log(evidence)
            belief = (1.0 - MIX) * posterior / evidence + MIX / self.n
        return total, belief



class _Move:
    """The prediction ``sum_d p(d) roll(belief, d)`` on the ring as one gather and one small product:
    O(N K) for K offsets (a dense (N, N) matrix would cost O(N^2): 1000 offices, 1000x more)."""

    def __init__(self, kernel: Mapping[int, float], n: int) -> None:
        offsets = list(kernel)
        self.weights = np.array([kernel[k] for k in offsets])
        self.sources = (np.arange(n)[None, :] - np.array(offsets)[:, None]) % n  # roll(b, d)[x] = b[x - d]

    def predict(self, belief: np.ndarray) -> np.ndarray:
        return self.weights @ belief[self.sources]
