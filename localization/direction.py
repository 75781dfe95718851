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

With a spacing map (localization.odometry) each reading also comes with the distance driven since
the one before, and both models weigh it: the mission's against the spacing driven forward, the
mirror image against the spacing driven the other way round (office x to x - 1). Where the spacing
is uneven this tells the direction in far fewer readings than the colours can; a distance that
fits neither (a slip, a search) counts as an outlier, uniform over one loop, with probability MIX.

Beside the window, Page's test: the same two filters run on all readings since the robot was put down
(or turned), and the running sum of each reading's log factor, never below 0, also turns the robot
at the threshold. On a loop that reads nearly the same both ways round two readings a lap may be all
that tell, which no window of 10 adds up to; driven the right way each reading takes the sum down.

Pure numpy, no I/O, no clock.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from localization.bayes import LoopBayesFilter
from localization.odometry import SpacingModel, distance_step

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

    def __init__(self, filt: LoopBayesFilter, u: int, *, window: int, bayes_factor: float,
                 put_down_along: float = 0.5) -> None:
        """``filt``: the mission's filter (its offices, readings and state model); ``u``: its control;
        ``put_down_along``: the prior that the robot was put down facing the map's way round."""
        if not 0.0 < put_down_along <= 1.0:
            raise ValueError(f"put_down_along must be in (0, 1], got {put_down_along}")
        if window < 2:
            raise ValueError(f"window must be at least 2 readings, got {window}")
        if not bayes_factor > 1.0:
            raise ValueError(f"bayes_factor must be above 1, got {bayes_factor}")
        self._kernel = {int(k): float(p) for k, p in filt.kernel(u).items() if p > 0.0}
        self._mirrored = {-k: p for k, p in self._kernel.items()}
        self._filters = (filt.moving_by(self._kernel, uniform_mix=MIX), filt.moving_by(self._mirrored, uniform_mix=MIX))
        #: the same two filters run on since the last reset, for the running test (``_running_step``)
        self._running = (filt.moving_by(self._kernel, uniform_mix=MIX), filt.moving_by(self._mirrored, uniform_mix=MIX))
        self._cusum = 0.0  # ln of the largest factor for "reversed" over the readings up to now (Page's test)
        self._running_seen = 0
        self._undo: tuple[np.ndarray, np.ndarray, float, int] | None = None
        self._readable = {z for z, lik in filt.likelihoods().items() if lik.any()}  # a reading no office gives says nothing
        self.window = window
        self.log_threshold = math.log(bayes_factor)
        #: (reading, metres driven since the window's reading before it, or None: not known)
        self._readings: deque[tuple[str, float | None]] = deque(maxlen=window)
        self._spacing: tuple[SpacingModel, SpacingModel] | None = None  # (forward, mirrored), once given
        self._colours = filt.office_colours
        self._symmetric = mirror_symmetric(self._colours)  # again once a spacing map is given
        #: ln of the prior odds for "reversed": as put down (0: either way), -ln(bayes_factor) after a turn
        #: round, which the window showed that many times likelier
        self._put_down_log_odds = -math.inf if put_down_along == 1.0 else math.log((1.0 - put_down_along) / put_down_along)
        self._prior_log_odds = self._put_down_log_odds

    @property
    def observable(self) -> bool:
        """False when the kernel is its own mirror image (``stay``): direction cannot show in the readings."""
        return self._kernel != self._mirrored

    def reset(self) -> None:
        """Forget the window and which way the robot faces (put down again: either way round)."""
        self._forget()
        self._prior_log_odds = self._put_down_log_odds

    def turned(self) -> None:
        """The robot turned round on the test's verdict: it now drives the map's way, as sure as the verdict
        was; the window's readings were driven the other way, so they go."""
        self._forget()
        self._prior_log_odds = min(self._put_down_log_odds, -self.log_threshold)

    def _forget(self) -> None:
        self._readings.clear()
        for f in self._running:
            f.reset()
        self._cusum, self._running_seen, self._undo = 0.0, 0, None

    def forward_probability(self, verdict: DirectionVerdict) -> float:
        """p(driving the map's way round | the window), from the put-down prior (or a turn round's): what a
        delivery is also sure of. 1 where the readings cannot tell (a kernel its own mirror, a map its own
        mirror)."""
        if not self.observable or self._symmetric:
            return 1.0
        if self._prior_log_odds == -math.inf:
            return 1.0  # put_down_along 1: trusted as put down
        log_odds = verdict.log_factor + self._prior_log_odds
        if not log_odds < 700.0:  # reversed by far (or nothing but reversed explains the window)
            return 0.0
        return 1.0 / (1.0 + math.exp(log_odds))

    def observe(self, reading: str, distance: float | None = None,
                spacing: SpacingModel | None = None) -> DirectionVerdict:
        """Add ``reading`` (a colour the filter was updated with), with the distance driven since the
        reading before it on ``spacing`` if known, and test the window."""
        if spacing is not None and (self._spacing is None or self._spacing[0] is not spacing):
            self._spacing = (spacing, spacing.mirrored())
            self._symmetric = mirror_symmetric(self._colours, spacing)
        if reading in self._readable:
            known = distance if spacing is not None else None
            self._readings.append((reading, known))
            self._running_step(reading, known)
        ours, _ = self._log_likelihood(0)
        theirs, belief = self._log_likelihood(1)
        log_factor = theirs - ours
        full = len(self._readings) == self.window
        beyond = max(log_factor, self._cusum)
        return DirectionVerdict(len(self._readings), log_factor,
                                self.observable and full and beyond >= self.log_threshold, belief)

    def forget_last(self) -> None:
        """Take the newest reading out of the window (the filter took it back: not an office after all)."""
        if self._readings:
            self._readings.pop()
        if self._undo is not None:
            ours, theirs, self._cusum, self._running_seen = self._undo
            self._running[0].belief, self._running[1].belief = ours, theirs
            self._undo = None

    def _running_step(self, reading: str, distance: float | None) -> None:
        """Page's test on the readings since the last reset: the running sum of each reading's ln factor for
        "reversed", never below 0. Where the loop reads nearly the same both ways round, two readings a lap
        may be all that tell: no 10-reading window then reaches the threshold, but the sum does, in a lap or
        two (random drawn labs 910167, 910176, 910184 circled against the map to the time limit). Driven the
        right way, each reading the map explains takes the sum back down."""
        self._undo = (self._running[0].belief.copy(), self._running[1].belief.copy(), self._cusum, self._running_seen)
        first = self._running_seen == 0
        evidence = [self._step(filt, which, reading, None if first else distance)
                    for which, filt in enumerate(self._running)]
        self._running_seen += 1
        if evidence[0] > 0.0 and evidence[1] > 0.0:
            self._cusum = max(0.0, self._cusum + math.log(evidence[1]) - math.log(evidence[0]))

    def _log_likelihood(self, which: int) -> tuple[float, np.ndarray]:
        """ln p(window) under the mission's kernel (0) or its mirror (1), from a uniform belief, and the
        belief after the window. The first reading's distance is from a reading outside the window: unused."""
        filt = self._filters[which]
        filt.reset()
        total = 0.0
        for i, (z, d) in enumerate(self._readings):
            evidence = self._step(filt, which, z, None if i == 0 else d)
            if not evidence > 0.0:
                return -math.inf, filt.belief.copy()
            total += math.log(evidence)
        return total, filt.belief.copy()

    def _step(self, filt: LoopBayesFilter, which: int, reading: str, distance: float | None) -> float:
        """Predict and update ``filt`` (model ``which``) with one reading: its evidence, per metre when the
        distance driven since the reading before is known (and a spacing map given), else the colours'."""
        if distance is None or self._spacing is None:
            filt.predict(+1)  # ``filt`` predicts with its one kernel whatever the control
            filt.update(reading)
            return filt.last_evidence
        return self._distance_update(filt, which, reading, distance)

    def _distance_update(self, filt: LoopBayesFilter, which: int, reading: str, distance: float) -> float:
        """One reading ``distance`` metres on: p(distance, reading | belief) (per metre), the belief updated.

        Three explanations, as the mission's filter weighs them (localization/odometry.py): an office some
        offsets on, a stain before the next office (the belief stays), or, with probability MIX, a distance
        that says nothing (uniform over one loop) and the colours alone."""
        assert self._spacing is not None
        model = self._spacing[which]
        kernel = self._kernel if which == 0 else self._mirrored
        lik = filt.likelihood(reading)
        before = filt.belief
        predicted, step = distance_step(before, kernel, model, distance, lik, float(lik.mean()))
        filt.predict(+1)
        colours = filt.belief * lik
        e_colours = float(colours.sum()) / model.loop_m
        e_step = step.evidence if step.informative else 0.0
        e_office, e_stain = (1.0 - MIX) * e_step * (1.0 - step.not_an_office), (1.0 - MIX) * e_step * step.not_an_office
        e_outlier = MIX * e_colours
        total = e_office + e_stain + e_outlier
        if not total > 0.0:
            return 0.0
        office = predicted * lik
        posterior = e_stain * before
        if office.sum() > 0.0:
            posterior = posterior + e_office * office / office.sum()
        if colours.sum() > 0.0:
            posterior = posterior + e_outlier * colours / colours.sum()
        filt.belief = (1.0 - MIX) * posterior / posterior.sum() + MIX / filt.n
        return total


def mirror_symmetric(colours: Sequence[str], spacing: SpacingModel | None = None) -> bool:
    """Whether the loop driven the other way round reads like the loop itself: the colours reversed are
    a rotation of them (and, given a spacing map, so are the gaps, within 10%)."""
    n = len(colours)
    shifts = [r for r in range(n) if all(colours[(r + j) % n] == colours[-j % n] for j in range(n))]
    if not shifts or spacing is None:
        return bool(shifts)
    s = spacing.spacing
    # forward from office r the gaps are s[r], s[r+1], ...; backward from office 0 they are s[-1], s[-2], ...
    return any(all(abs(s[(r + j) % n] - s[(-j - 1) % n]) <= 0.1 * max(s[(r + j) % n], s[(-j - 1) % n])
                   for j in range(n)) for r in shifts)
