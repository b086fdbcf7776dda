"""The cross-entropy method over a diagonal Gaussian, as a small ask/tell object.

:class:`DiagonalCEM` knows nothing of agents or envs: ``ask(n, rng)`` draws ``n`` parameter
vectors, ``tell(population, fitness)`` moves the distribution towards the best of them (CEM-RL's
update, with its weights, elite and damping), and ``state_dict`` / ``load_state_dict`` carry it
through a checkpoint. The population update methods are the recombination weights of
:func:`cem_weights`.
"""

from __future__ import annotations

import math

import numpy as np

from ..options import choice, integer, real

__all__ = [
    "UPDATE_METHODS",
    "DiagonalCEM",
    "cem_weights",
    "decay_damping",
    "elite_size",
    "select_elite",
    "update_distribution",
]

#: The population update methods (the original's ``PopulationUpdateOptions.UpdateMethod``).
UPDATE_METHODS = ("WeightedMixing", "UniformMixing")


def elite_size(population_size: int, percentage: int) -> int:
    """Individuals in the elite: ``percentage`` % of the population, rounded down, at least one."""
    return max(1, (int(population_size) * int(percentage)) // 100)


def cem_weights(n: int, method: str = "WeightedMixing") -> np.ndarray:
    """Recombination weights of an elite of ``n``, best first, summing to one.

    ``"WeightedMixing"``: CEM-RL's ``w_i ∝ log((n + 1) / i)``, i = 1..n (the best weighs most);
    ``"UniformMixing"``: ``1 / n`` each.
    """
    method = choice(method, UPDATE_METHODS, "population_update_method")
    if n < 1:
        raise ValueError(f"The elite needs at least one individual, got {n}.")
    if method == "UniformMixing":
        return np.full(n, 1.0 / n)
    w = np.log((n + 1) / np.arange(1, n + 1))
    return w / w.sum()


def select_elite(fitness, n_elite: int) -> np.ndarray:
    """Indices of the ``n_elite`` fittest individuals, best first (ties: the earlier one first)."""
    fitness = np.asarray(fitness, dtype=float)
    if not 1 <= n_elite <= fitness.size:
        raise ValueError(f"Cannot select an elite of {n_elite} from {fitness.size} individuals.")
    if np.isnan(fitness).any():
        raise ValueError("Fitness values must not be NaN.")
    return np.argsort(-fitness, kind="stable")[:n_elite]


def update_distribution(mean, elite, weights, damping: float) -> tuple[np.ndarray, np.ndarray]:
    """CEM-RL's update of a diagonal Gaussian from its elite (rows best first).

    ``new_mean = sum_i w_i x_i``; ``new_var = sum_i w_i (x_i - mean)^2 + damping``, around the
    *old* mean (so a step of the mean also widens the search along it).
    """
    mean = np.asarray(mean, dtype=np.float64)
    elite = np.atleast_2d(np.asarray(elite, dtype=np.float64))
    weights = np.asarray(weights, dtype=np.float64)
    if elite.shape[0] != weights.shape[0] or elite.shape[1] != mean.shape[0]:
        raise ValueError(
            f"Elite of shape {elite.shape} does not match {weights.shape[0]} weights and {mean.shape[0]} parameters."
        )
    new_mean = weights @ elite
    new_var = weights @ (elite - mean) ** 2 + float(damping)
    return new_mean, new_var


def decay_damping(damping: float, limit: float, decay: float = 0.95) -> float:
    """One generation of CEM-RL's damping schedule: ``decay * damping + (1 - decay) * limit``."""
    return decay * damping + (1.0 - decay) * limit


class DiagonalCEM:
    """A diagonal Gaussian ``N(mean, diag(variance))`` searched by the cross-entropy method.

    Parameters
    ----------
    mean, variance : array of shape (d,)
        The starting distribution (``variance >= 0``).
    elite : int
        Individuals of a told population that the update learns from (the fittest).
    method : {"WeightedMixing", "UniformMixing"}
        Their recombination weights (:func:`cem_weights`).
    damping, damping_limit, damping_decay : float
        The variance floor added at each update, and its schedule (:func:`decay_damping`).

    ``ask(n, rng)`` returns ``n`` samples (float32 rows); ``tell(population, fitness)`` updates
    ``mean`` and ``variance`` from the elite of ``population`` and returns the elite's indices,
    best first. ``last_damping`` is the damping the last update added.
    """

    def __init__(
        self,
        mean,
        variance,
        elite: int,
        method: str = "WeightedMixing",
        damping: float = 1e-3,
        damping_limit: float = 1e-5,
        damping_decay: float = 0.95,
    ):
        mean = np.asarray(mean, dtype=np.float64)
        variance = np.asarray(variance, dtype=np.float64)
        if mean.ndim != 1 or variance.shape != mean.shape:
            raise ValueError(f"mean and variance must be vectors of one length, got shapes {mean.shape} and {variance.shape}.")
        if not np.all(np.isfinite(mean)) or not np.all(np.isfinite(variance)) or np.any(variance < 0):
            raise ValueError("The mean must be finite and the variance finite and >= 0.")
        self.mean, self.variance = mean, variance
        self.elite = integer(elite, "DiagonalCEM's elite", minimum=1)
        self.method = choice(method, UPDATE_METHODS, "DiagonalCEM's method")
        self.damping = real(damping, "DiagonalCEM's damping", minimum=0.0, finite=True)
        self.damping_limit = real(damping_limit, "DiagonalCEM's damping_limit", minimum=0.0, finite=True)
        self.damping_decay = real(damping_decay, "DiagonalCEM's damping_decay", minimum=0.0)
        if self.damping_decay > 1:
            raise ValueError(f"DiagonalCEM's damping_decay must be in [0, 1], got {self.damping_decay}.")
        self.weights = cem_weights(self.elite, self.method)
        self.last_damping = math.nan

    @property
    def dimension(self) -> int:
        return int(self.mean.shape[0])

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(self.variance)

    def ask(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` samples of the distribution, as float32 rows, drawn from ``rng``."""
        n = integer(n, "The number of samples", minimum=1)
        eps = rng.standard_normal((n, self.dimension))
        return (self.mean + eps * np.sqrt(self.variance)).astype(np.float32)

    def tell(self, population, fitness) -> np.ndarray:
        """Update from ``population`` (rows) and its ``fitness`` (higher is better); returns the
        elite's row indices, best first."""
        population = np.atleast_2d(np.asarray(population))
        fitness = np.asarray(fitness, dtype=float)
        if population.shape[0] != fitness.shape[0] or population.shape[1] != self.dimension:
            raise ValueError(
                f"A population of shape {population.shape} with {fitness.shape[0]} fitness values does not "
                f"match a distribution over {self.dimension} parameters."
            )
        if population.shape[0] < self.elite:
            raise ValueError(f"An elite of {self.elite} needs a population of at least that many, got {population.shape[0]}.")
        order = select_elite(fitness, self.elite)
        self.last_damping = self.damping
        self.mean, self.variance = update_distribution(self.mean, population[order], self.weights, self.damping)
        self.damping = decay_damping(self.damping, self.damping_limit, self.damping_decay)
        return order

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        return {"mean": self.mean.copy(), "variance": self.variance.copy(), "damping": float(self.damping)}

    def load_state_dict(self, state: dict) -> None:
        mean = np.asarray(state["mean"], dtype=np.float64)
        variance = np.asarray(state["variance"], dtype=np.float64)
        if mean.shape != (self.dimension,) or variance.shape != (self.dimension,):
            raise ValueError(f"A saved distribution over {mean.shape} parameters does not fit one over {self.dimension}.")
        self.mean, self.variance, self.damping = mean, variance, float(state["damping"])
