"""Discrete Bayes filter over a closed loop of offices (a histogram filter on a ring).

Pure numpy, no I/O. Predict is a circular convolution with the state model's offset
kernel (one ``np.roll`` per offset: O(N) per step), or, with a spacing map, the same kernel
weighted by how well each offset fits the distance driven (:meth:`LoopBayesFilter.predict_distance`,
localization/odometry.py); update multiplies by the column of the measurement model for the
reading and normalises. The belief never collapses to
zeros: if a reading is impossible under every state (a zero in the model) the filter
keeps the predicted belief and counts the event.
"""

from __future__ import annotations

import copy
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from localization.odometry import DistanceStep, SpacingModel, distance_step

CONTROLS = {"backward": -1, "stay": 0, "forward": 1}

#: Belief on the true office that counts as "localized" (offices_to_localize, replay and report).
LOCALIZED = 0.9


def readings_to_localize(belief_on_truth: Iterable[float | None]) -> int | None:
    """How many readings (1-based) until the belief first put at least :data:`LOCALIZED` on the
    true office; None if it never did (or the truth is unknown, None)."""
    for count, p in enumerate(belief_on_truth, start=1):
        if p is not None and p >= LOCALIZED:
            return count
    return None


@dataclass(frozen=True)
class Estimate:
    office: int
    probability: float


class LoopBayesFilter:
    """Belief over N offices on a loop, with reading likelihoods per office colour.

    ``transition[u]`` is a mapping ``offset -> p(x_k+1 = x_k + offset | u)`` for u in
    {-1, 0, +1}; ``likelihood[z]`` is the vector p(z | x = office i) over offices.
    """

    def __init__(
        self,
        office_colours: Sequence[str],
        transition: Mapping[int, Mapping[int, float]],
        measurement: Mapping[str, Mapping[str, float]],
        *,
        prior: np.ndarray | None = None,
        uniform_mix: float = 0.0,
    ) -> None:
        self.n = len(office_colours)
        self.office_colours = tuple(office_colours)
        if self.n < 1:
            raise ValueError("the map needs at least one office")
        self._transition = {u: dict(k) for u, k in transition.items()}
        self._sources: dict[int, np.ndarray] = {}  # offset d -> (x - d) mod N: np.roll(b, d) is b[sources[d]]
        readings = sorted({z for row in measurement.values() for z in row})
        self._likelihood = {
            z: np.array([measurement[c][z] for c in office_colours], dtype=float) for z in readings
        }
        self.uniform_mix = float(uniform_mix)
        self._prior = self._normalised(np.ones(self.n) if prior is None else np.asarray(prior, dtype=float))
        self.belief = self._prior.copy()
        self.updates = 0
        self.impossible_readings = 0
        self.last_evidence = 1.0
        self._before_predict = self.belief.copy()

    # -- the filter -------------------------------------------------------------

    def reset(self) -> None:
        self.belief = self._prior.copy()
        self.updates = 0
        self.impossible_readings = 0

    def predict(self, u: int) -> np.ndarray:
        """p(x_k+1) = sum_d p(d | u) p(x_k = x_k+1 - d): probability mass moves by d offices."""
        kernel = self._transition[u]
        out = np.zeros(self.n)
        for offset, p in kernel.items():
            if p:
                out += p * self.belief[self._source(offset)]  # np.roll(belief, offset), without its overhead
        self.belief = self._normalised(out)
        return self.belief

    def _source(self, offset: int) -> np.ndarray:
        source = self._sources.get(offset)
        if source is None:
            source = self._sources[offset] = (np.arange(self.n) - offset) % self.n
            source.flags.writeable = False
        return source

    def moving_by(self, kernel: Mapping[int, float], *, uniform_mix: float) -> LoopBayesFilter:
        """A filter over the same offices and readings, at a uniform belief, that predicts with ``kernel``
        whatever the control (localization/direction.py: the mission's kernel against its mirror image)."""
        other = copy.copy(self)
        other._transition = {u: dict(kernel) for u in CONTROLS.values()}
        other.uniform_mix = float(uniform_mix)
        other._prior = np.full(self.n, 1.0 / self.n)
        other.reset()
        return other

    def predict_distance(self, u: int, distance: float, model: SpacingModel, reading: str, *,
                         extra_sigma_m: float = 0.0, allow_not_an_office: bool = True,
                         fit_sigmas: float = 3.5) -> DistanceStep:
        """Predict with ``u`` and the distance driven since the last accepted reading
        (:func:`localization.odometry.distance_step`). If the verdict is "not an office" the caller
        should keep the belief it had: call :meth:`undo_predict`. If the distance fits nothing
        (``informative`` False) the belief is unchanged: predict with :meth:`predict` instead."""
        self._before_predict = self.belief.copy()
        predicted, verdict = self._distance_step(self.belief, u, distance, model, reading, extra_sigma_m=extra_sigma_m,
                                                 allow_not_an_office=allow_not_an_office, fit_sigmas=fit_sigmas)
        if verdict.informative:  # else the belief is left as it was: predict with the controls alone
            self.belief = predicted
        return verdict

    def distance_evidence(self, belief: np.ndarray, u: int, distance: float, model: SpacingModel, reading: str, *,
                          extra_sigma_m: float = 0.0, allow_not_an_office: bool = True) -> DistanceStep:
        """:meth:`predict_distance`'s verdict for ``belief`` instead of the filter's own, changing nothing:
        what a reading at ``distance`` would say had the belief been ``belief``."""
        return self._distance_step(belief, u, distance, model, reading, extra_sigma_m=extra_sigma_m,
                                   allow_not_an_office=allow_not_an_office)[1]

    def _distance_step(self, belief: np.ndarray, u: int, distance: float, model: SpacingModel, reading: str,
                       **options: float | bool) -> tuple[np.ndarray, DistanceStep]:
        likelihood = self._likelihood[reading]
        return distance_step(belief, self._transition[u], model, distance, likelihood, float(likelihood.mean()),
                             **options)  # type: ignore[arg-type]

    def before_predict(self) -> np.ndarray:
        """The belief before the last :meth:`predict_distance`."""
        return self._before_predict.copy()

    def undo_predict(self) -> np.ndarray:
        """Back to the belief before the last :meth:`predict_distance` (the reading was not an office)."""
        self.belief = self._before_predict.copy()
        return self.belief

    def shift_mix(self, weights: Mapping[int, float]) -> np.ndarray:
        """Move the mass by a further k offices with probability ``weights[k]`` (k may be negative):
        a displacement the controls do not cover, such as a line search that backed up or drove on."""
        total = float(sum(weights.values()))
        if not total > 0.0:
            raise ValueError(f"shift weights must sum to more than 0, got {dict(weights)}")
        out = np.zeros(self.n)
        for k, w in weights.items():
            out += (w / total) * np.roll(self.belief, int(k))
        self.belief = out
        return self.belief

    def update(self, reading: str) -> np.ndarray:
        """Multiply by p(z | x) and normalise; the result is the posterior."""
        likelihood = self._likelihood[reading]
        posterior = likelihood * self.belief
        evidence = float(posterior.sum())
        self.last_evidence = evidence
        self.updates += 1
        if not evidence > 0.0 or not np.isfinite(evidence):
            self.impossible_readings += 1  # keep the prior belief rather than dividing by zero
            return self.belief
        posterior /= evidence
        if self.uniform_mix:
            posterior = (1.0 - self.uniform_mix) * posterior + self.uniform_mix / self.n
        self.belief = posterior
        return self.belief

    def step(self, u: int, reading: str) -> Estimate:
        """Predict with ``u`` then update with ``reading`` (the report's order at each office)."""
        self.predict(u)
        self.update(reading)
        return self.estimate()

    def estimate(self) -> Estimate:
        i = int(np.argmax(self.belief))
        return Estimate(i, float(self.belief[i]))

    def likelihood(self, reading: str) -> np.ndarray:
        return self._likelihood[reading]

    def likelihoods(self) -> dict[str, np.ndarray]:
        """p(z | x) over offices for every reading z (copies)."""
        return {z: lik.copy() for z, lik in self._likelihood.items()}

    def kernel(self, u: int) -> dict[int, float]:
        """The state model's offset kernel p(d | u) (a copy)."""
        return dict(self._transition[u])

    def predictive(self) -> dict[str, float]:
        """p(z) = sum_x p(z | x) bel(x) for every reading z, under the current belief."""
        return {z: float(lik @ self.belief) for z, lik in self._likelihood.items()}

    def relocalize(self, mix: float) -> np.ndarray:
        """Mix ``mix`` of uniform belief in: the belief was contradicted, so trust it less."""
        self.belief = (1.0 - mix) * self.belief + mix / self.n
        return self.belief

    @staticmethod
    def _normalised(v: np.ndarray) -> np.ndarray:
        total = float(v.sum())
        if not total > 0.0 or not np.isfinite(total):
            return np.full(len(v), 1.0 / len(v))
        return v / total


def transition_from_rows(offsets: Sequence[int], rows: Mapping[str, Sequence[float]]) -> dict[int, dict[int, float]]:
    """Mission state-model rows (forward/stay/backward, one probability per offset) to kernels."""
    return {CONTROLS[name]: dict(zip(offsets, probs)) for name, probs in rows.items()}


def start_prior(n: int, start: int, confidence: float) -> np.ndarray:
    """Belief just before the first office: ``confidence`` on the office before ``start``.

    The first predict (u = +1) then moves it onto ``start``.
    """
    prior = np.full(n, (1.0 - confidence) / max(n - 1, 1))
    prior[(start - 1) % n] = confidence
    return prior / prior.sum()
