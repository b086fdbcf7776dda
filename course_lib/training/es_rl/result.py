"""What an evolution-strategy run leaves behind: one record per generation, and the totals."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..results import RunResult
from .options import ES_CRITERIA

__all__ = ["ESResult", "es_criterion_value"]


@dataclass
class ESResult(RunResult):
    """What an ES run leaves behind: one record per generation, and the totals.

    Each entry of ``generations`` has ``generation`` (1-based), ``best_fitness`` (of all actors
    evaluated, the TD3 actor included when it competes), ``mean_fitness`` (of the sampled
    population), ``elite_mean_fitness``, ``rl_actor_fitness``, ``rl_actor_in_elite``,
    ``generation_reward`` (= ``best_fitness``) and ``average_reward`` (its moving average over
    ``window`` generations), ``mean_std`` (mean standard deviation of the updated distribution),
    ``damping`` (the one added), ``critic_loss`` / ``actor_loss`` (means over the generation's
    gradient steps; NaN without any), ``gradient_steps``, ``env_steps``, ``total_steps`` (env
    steps by the end of the generation), ``wall_time_s`` (since the start) and ``fitness``
    (every actor's fitness; the TD3 actor last).

    ``total_steps`` is the environment steps of all generations.
    """

    generations: list[dict] = field(default_factory=list)
    best_fitness: float = -math.inf
    best_generation: int = 0
    total_steps: int = 0
    returned_policy: str = ""
    options: dict = field(default_factory=dict)
    _KIND = "evolution-strategy result"

    def add_generation(self, record: dict) -> dict:
        record = dict(record)
        record.setdefault("generation", len(self.generations) + 1)
        record.setdefault("generation_reward", record["best_fitness"])
        rewards = [g["generation_reward"] for g in self.generations] + [record["generation_reward"]]
        record["average_reward"] = float(np.mean(rewards[-self.window :]))
        self.generations.append(record)
        if record["best_fitness"] > self.best_fitness:
            self.best_fitness, self.best_generation = float(record["best_fitness"]), int(record["generation"])
        self.total_steps = int(record.get("total_steps", self.total_steps))
        return record

    # ------------------------------------------------------------------ columns
    def column(self, key: str) -> list:
        return [g[key] for g in self.generations]

    @property
    def num_generations(self) -> int:
        return len(self.generations)

    @property
    def best_fitnesses(self) -> list[float]:
        return self.column("best_fitness")

    @property
    def mean_fitnesses(self) -> list[float]:
        return self.column("mean_fitness")

    @property
    def elite_mean_fitnesses(self) -> list[float]:
        return self.column("elite_mean_fitness")

    @property
    def average_rewards(self) -> list[float]:
        return self.column("average_reward")

    def criterion_value(self, criterion: str) -> float | None:
        """The current value of an :data:`ES_CRITERIA` criterion (``None`` before any generation)."""
        if criterion not in ES_CRITERIA:
            raise ValueError(f"Unknown evolution-strategy criterion {criterion!r}; use one of {ES_CRITERIA}.")
        if criterion == "None" or not self.generations:
            return None
        if criterion == "GenerationReward":
            return float(self.generations[-1]["generation_reward"])
        return float(self.generations[-1]["average_reward"])

    def summary(self) -> str:
        if not self.generations:
            return "No generation run."
        last = self.generations[-1]
        parts = [
            f"{self.num_generations} generations, {self.total_steps} env steps in {self.wall_time_s:.1f} s",
            f"best fitness {self.best_fitness:.4g} (generation {self.best_generation})",
            f"last mean {last['mean_fitness']:.4g}, elite {last['elite_mean_fitness']:.4g}",
        ]
        if self.stop_reason:
            parts.append(f"stopped: {self.stop_reason}")
        return "; ".join(parts)

    def plot(self, ax=None, title: str | None = None):
        """The training-progress figure (see :func:`course_lib.viz.plots.plot_es_fitness`)."""
        from ...viz.plots import plot_es_fitness

        return plot_es_fitness(self, ax=ax, title=title)


def es_criterion_value(criterion: str, result: ESResult) -> float | None:
    """The current value of an :data:`ES_CRITERIA` criterion (``None`` before any generation)."""
    return result.criterion_value(criterion)
