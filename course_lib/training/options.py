"""The training vocabulary of the original toolbox, as small dataclasses.

=============================  ==================================================================
original                       here
=============================  ==================================================================
MaxEpisodes                    ``TrainingOptions.max_episodes``
MaxStepsPerEpisode             ``TrainingOptions.max_steps_per_episode``
ScoreAveragingWindowLength     ``TrainingOptions.score_averaging_window_length``
StopTrainingCriteria / Value   ``TrainingOptions.stop_training_criteria`` / ``stop_training_value``
SaveAgentCriteria / Value      ``TrainingOptions.save_agent_criteria`` / ``save_agent_value``
SaveAgentDirectory             ``TrainingOptions.save_agent_directory``
rlEvaluator                    :class:`Evaluator` (``evaluation_frequency`` in episodes,
                               ``num_episodes`` greedy episodes, ``statistic``)
=============================  ==================================================================

Criteria: ``"AverageSteps"``, ``"AverageReward"``, ``"EpisodeReward"``, ``"GlobalStepCount"``,
``"EpisodeCount"``, ``"EvaluationStatistic"`` and ``"None"``. A criterion is met when its
quantity is greater than or equal to its value.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

__all__ = ["CRITERIA", "STATISTICS", "TrainingOptions", "Evaluator", "criterion_value"]

CRITERIA = ("None", "AverageSteps", "AverageReward", "EpisodeReward", "GlobalStepCount", "EpisodeCount", "EvaluationStatistic")
STATISTICS = {"mean": np.mean, "median": np.median, "max": np.max, "min": np.min}


def _check_criterion(name: str, field_name: str) -> str:
    for c in CRITERIA:
        if name.lower() == c.lower():
            return c
    raise ValueError(f"{field_name} must be one of {CRITERIA}, got {name!r}.")


@dataclass
class TrainingOptions:
    """When to stop, how long episodes are, and when to save the agent.

    Attributes
    ----------
    max_episodes : int
        Episodes at most.
    max_steps_per_episode : int
        Steps at most in one episode (the env's own time limit still applies).
    score_averaging_window_length : int
        Episodes in the moving average of rewards and steps.
    stop_training_criteria : str
        One of :data:`CRITERIA`; ``"None"`` trains for ``max_episodes``.
    stop_training_value : float
        Threshold of the stop criterion.
    save_agent_criteria : str
        One of :data:`CRITERIA`; when met after an episode, the agent is saved to
        ``save_agent_directory`` as ``Agent<episode>.zip``.
    save_agent_value : float
    save_agent_directory : str
    checkpoint_frequency : int
        Episodes between checkpoints (agent, replay buffer, history) when ``train`` is given a
        checkpoint directory.
    checkpoint_min_interval_s : float
        Seconds of training at least between two checkpoints (0: no floor). A checkpoint that
        falls due sooner is skipped, which keeps a replay buffer of hundreds of megabytes from
        being written every few seconds while episodes are short; the checkpoint at the end of
        training is always written. Checkpoints never change what is learnt.
    """

    max_episodes: int = 500
    max_steps_per_episode: int = 500
    score_averaging_window_length: int = 5
    stop_training_criteria: str = "AverageSteps"
    stop_training_value: float = 500.0
    save_agent_criteria: str = "None"
    save_agent_value: float = math.inf
    save_agent_directory: str = "savedAgents"
    checkpoint_frequency: int = 10
    checkpoint_min_interval_s: float = 0.0

    def __post_init__(self):
        self.stop_training_criteria = _check_criterion(self.stop_training_criteria, "stop_training_criteria")
        self.save_agent_criteria = _check_criterion(self.save_agent_criteria, "save_agent_criteria")
        for name in ("max_episodes", "max_steps_per_episode", "score_averaging_window_length", "checkpoint_frequency"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"TrainingOptions.{name} must be a positive integer, got {value!r}.")
            setattr(self, name, int(value))
        interval = float(self.checkpoint_min_interval_s)
        if not interval >= 0:
            got = self.checkpoint_min_interval_s
            raise ValueError(f"TrainingOptions.checkpoint_min_interval_s must be >= 0 seconds, got {got!r}.")
        self.checkpoint_min_interval_s = interval
        for name in ("stop_training_value", "save_agent_value"):
            value = float(getattr(self, name))
            if math.isnan(value):
                raise ValueError(f"TrainingOptions.{name} must not be NaN.")
            setattr(self, name, value)

    @classmethod
    def from_dict(cls, data: dict) -> TrainingOptions:
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"Unknown training options {sorted(unknown)}; known: {sorted(names)}.")
        return cls(**data)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass
class Evaluator:
    """Greedy-policy evaluation during training.

    Attributes
    ----------
    evaluation_frequency : int
        Evaluate after every this many training episodes.
    num_episodes : int
        Greedy (``deterministic=True``) episodes per evaluation.
    statistic : {"mean", "median", "max", "min"}
        How the episodes' returns are summarised into the evaluation statistic.
    seed : int, optional
        Base seed of the evaluation episodes' resets (evaluation ``j``, episode ``i`` uses
        ``seed + 1000 * j + i``), so that evaluations are reproducible.
    """

    evaluation_frequency: int = 100
    num_episodes: int = 3
    statistic: str = "mean"
    seed: int | None = 10_000

    def __post_init__(self):
        for name in ("evaluation_frequency", "num_episodes"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"Evaluator.{name} must be a positive integer, got {value!r}.")
            setattr(self, name, int(value))
        if self.statistic not in STATISTICS:
            raise ValueError(f"Evaluator.statistic must be one of {sorted(STATISTICS)}, got {self.statistic!r}.")

    def summarise(self, returns) -> float:
        return float(STATISTICS[self.statistic](np.asarray(returns, dtype=float)))

    @classmethod
    def from_dict(cls, data: dict) -> Evaluator:
        return cls(**data)

    def as_dict(self) -> dict:
        return asdict(self)


def criterion_value(criterion: str, result) -> float | None:
    """The current value of a criterion from a :class:`~course_lib.training.results.TrainingResult`.

    ``None`` when it cannot be measured yet (no evaluation run, no episode finished).
    """
    if criterion == "None" or not result.episode_rewards:
        return None
    if criterion == "AverageReward":
        return result.average_rewards[-1]
    if criterion == "AverageSteps":
        return result.average_steps[-1]
    if criterion == "EpisodeReward":
        return result.episode_rewards[-1]
    if criterion == "GlobalStepCount":
        return float(result.total_steps)
    if criterion == "EpisodeCount":
        return float(result.episodes)
    if criterion == "EvaluationStatistic":
        return result.evaluation_statistics[-1] if result.evaluation_statistics else None
    raise ValueError(f"Unknown criterion {criterion!r}.")
