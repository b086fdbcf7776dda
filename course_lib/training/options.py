"""The training vocabulary of the original toolbox, as small dataclasses.

:class:`CommonOptions` holds what both training loops share; :class:`TrainingOptions` (one SB3
agent, episode by episode) and :class:`~course_lib.training.es_rl.ESTrainingOptions` (the
evolution strategy, generation by generation) extend it.

=============================  ==================================================================
original                       here
=============================  ==================================================================
MaxEpisodes                    ``TrainingOptions.max_episodes``
MaxStepsPerEpisode             ``max_steps_per_episode``
ScoreAveragingWindowLength     ``score_averaging_window_length``
StopTrainingCriteria / Value   ``stop_training_criteria`` / ``stop_training_value``
SaveAgentCriteria / Value      ``save_agent_criteria`` / ``save_agent_value``
SaveAgentDirectory             ``save_agent_directory``
rlEvaluator                    :class:`Evaluator` (``evaluation_frequency`` in episodes,
                               ``num_episodes`` greedy episodes, ``statistic``)
=============================  ==================================================================

``from_dict`` takes either spelling (``MaxEpisodes`` or ``max_episodes``). Criteria of
:class:`TrainingOptions`: ``"AverageSteps"``, ``"AverageReward"``, ``"EpisodeReward"``,
``"GlobalStepCount"``, ``"EpisodeCount"``, ``"EvaluationStatistic"`` and ``"None"``. A
criterion is met when its quantity is greater than or equal to its value. Every option is
given by keyword.
"""

from __future__ import annotations

import math
import numbers
import re
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any, ClassVar

import numpy as np

__all__ = ["CRITERIA", "STATISTICS", "CommonOptions", "TrainingOptions", "Evaluator", "criterion_value"]

CRITERIA = ("None", "AverageSteps", "AverageReward", "EpisodeReward", "GlobalStepCount", "EpisodeCount", "EvaluationStatistic")
STATISTICS = {"mean": np.mean, "median": np.median, "max": np.max, "min": np.min}


def snake_case(name: str) -> str:
    """``"MaxStepsPerEpisode"`` -> ``"max_steps_per_episode"`` (snake-case names are kept)."""
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).lower()


def choice(value, allowed, where: str) -> str:
    """``value`` spelled as in ``allowed`` (matched without regard to case); else ValueError."""
    for a in allowed:
        if str(value).lower() == a.lower():
            return a
    raise ValueError(f"{where} must be one of {allowed}, got {value!r}.")


def integer(value, where: str, minimum: int | None = None) -> int:
    """``value`` as an int (a whole float such as 3.0 is accepted; bools and fractions are not)."""
    whole = isinstance(value, numbers.Integral) or (isinstance(value, numbers.Real) and math.isfinite(value))
    if isinstance(value, bool) or not whole or int(value) != value:
        raise ValueError(f"{where} must be an integer, got {value!r}.")
    value = int(value)
    if minimum is not None and value < minimum:
        kind = "a positive integer" if minimum == 1 else f"an integer >= {minimum}"
        raise ValueError(f"{where} must be {kind}, got {value!r}.")
    return value


def real(value, where: str, minimum: float | None = None, finite: bool = False) -> float:
    """``value`` as a float that is not NaN (and finite, and >= ``minimum``, when asked)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{where} must be a number, got {value!r}.")
    value = float(value)
    if math.isnan(value) or (finite and math.isinf(value)) or (minimum is not None and not value >= minimum):
        bounds = ("finite " if finite else "") + "number" + (f" >= {minimum:g}" if minimum is not None else "")
        raise ValueError(f"{where} must be a {bounds}, not NaN; got {value!r}.")
    return value


@dataclass(kw_only=True)
class CommonOptions:
    """What both training loops share: episode length, the moving average, when to stop, when to
    save the agent, and checkpoints.

    Attributes
    ----------
    max_steps_per_episode : int
        Steps at most in one episode (the env's own time limit still applies).
    score_averaging_window_length : int
        Episodes (generations, for the evolution strategy) in the moving averages.
    stop_training_criteria : str
        One of the class's ``CRITERIA``; ``"None"`` trains for the whole budget.
    stop_training_value : float
        Threshold of the stop criterion.
    save_agent_criteria : str
        One of the class's ``CRITERIA``; when met after an episode (a generation), the agent is
        saved to ``save_agent_directory`` as ``Agent<episode>.zip`` (``Agent<generation>.zip``).
    save_agent_value : float
    save_agent_directory : str
    checkpoint_frequency : int
        Episodes (generations) between checkpoints, when training is given a checkpoint directory.
    checkpoint_min_interval_s : float
        Seconds of training at least between two checkpoints (0: no floor). A checkpoint that
        falls due sooner is skipped, which keeps a replay buffer of hundreds of megabytes from
        being written every few seconds while episodes are short; the checkpoint at the end of
        training is always written. Checkpoints never change what is learnt.
    """

    #: The criteria these options accept (for the stop and the save criterion).
    CRITERIA: ClassVar[tuple[str, ...]] = CRITERIA
    #: The original's names that do not map to ours by CamelCase -> snake_case.
    ALIASES: ClassVar[dict[str, str]] = {}
    #: What the options are called in error messages.
    WHAT: ClassVar[str] = "training options"

    max_steps_per_episode: int = 500
    score_averaging_window_length: int = 5
    stop_training_criteria: str = "AverageSteps"
    stop_training_value: float = 500.0
    save_agent_criteria: str = "None"
    save_agent_value: float = math.inf
    save_agent_directory: str = "savedAgents"
    checkpoint_frequency: int = 10
    checkpoint_min_interval_s: float = 0.0

    def _where(self, name: str) -> str:
        return f"{type(self).__name__}.{name}"

    def __post_init__(self):
        for name in ("max_steps_per_episode", "score_averaging_window_length", "checkpoint_frequency"):
            setattr(self, name, integer(getattr(self, name), self._where(name), minimum=1))
        for name in ("stop_training_criteria", "save_agent_criteria"):
            setattr(self, name, choice(getattr(self, name), self.CRITERIA, self._where(name)))
        for name in ("stop_training_value", "save_agent_value"):
            setattr(self, name, real(getattr(self, name), self._where(name)))
        self.checkpoint_min_interval_s = real(
            self.checkpoint_min_interval_s, self._where("checkpoint_min_interval_s") + " (seconds)", minimum=0.0
        )
        if not isinstance(self.save_agent_directory, str) or not self.save_agent_directory:
            raise ValueError(f"{self._where('save_agent_directory')} must be a folder name, got {self.save_agent_directory!r}.")

    @classmethod
    def _translate(cls, key: str, value) -> Iterator[tuple[str, Any]]:
        """The option name(s) and value(s) that one entry of a dict stands for."""
        name = snake_case(key)
        yield cls.ALIASES.get(name, name), value

    @classmethod
    def from_dict(cls, data: Mapping):
        """Options from a dict (a config block); the original's CamelCase names work too."""
        if not isinstance(data, Mapping):
            raise TypeError(f"{cls.__name__}.from_dict takes a dict of options, got {type(data).__name__}.")
        flat: dict = {}
        for key, value in data.items():
            for name, v in cls._translate(str(key), value):
                if name in flat:
                    raise ValueError(f"The {cls.WHAT} give {name!r} twice (as {key!r} and another spelling).")
                flat[name] = v
        names = {f.name for f in fields(cls)}
        unknown = set(flat) - names
        if unknown:
            raise ValueError(f"Unknown {cls.WHAT} {sorted(unknown)}; known: {sorted(names)}.")
        return cls(**flat)

    def as_dict(self) -> dict:
        return asdict(self)


@dataclass(kw_only=True)
class TrainingOptions(CommonOptions):
    """When to stop, how long episodes are, and when to save the agent (one SB3 agent).

    Attributes
    ----------
    max_episodes : int
        Episodes at most.

    and those of :class:`CommonOptions`, in episodes.
    """

    max_episodes: int = 500

    def __post_init__(self):
        self.max_episodes = integer(self.max_episodes, self._where("max_episodes"), minimum=1)
        super().__post_init__()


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
            setattr(self, name, integer(getattr(self, name), f"Evaluator.{name}", minimum=1))
        if self.statistic not in STATISTICS:
            raise ValueError(f"Evaluator.statistic must be one of {sorted(STATISTICS)}, got {self.statistic!r}.")
        if self.seed is not None:
            self.seed = integer(self.seed, "Evaluator.seed", minimum=0)

    def summarise(self, returns) -> float:
        return float(STATISTICS[self.statistic](np.asarray(returns, dtype=float)))

    @classmethod
    def from_dict(cls, data: dict) -> Evaluator:
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise ValueError(f"Unknown evaluator options {sorted(unknown)}; known: {sorted(names)}.")
        return cls(**data)

    def as_dict(self) -> dict:
        return asdict(self)


def criterion_value(criterion: str, result) -> float | None:
    """The current value of a criterion from a result (see ``result.criterion_value``).

    ``None`` when it cannot be measured yet (no evaluation run, no episode finished).
    """
    return result.criterion_value(criterion)
