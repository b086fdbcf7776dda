"""What a training run leaves behind: the history, and how (and whether) it stopped.

:class:`RunResult` holds what both training loops record, under one name each:
``total_steps`` (environment steps), ``wall_time_s``, ``window`` (of the moving averages), the
stop state (``stopped_by`` and ``stop_criterion``, for the code; ``stop_reason``, for people)
and ``info``. :class:`TrainingResult` (episode by episode) and
:class:`~course_lib.training.es_rl.ESResult` (generation by generation) extend it.
"""

from __future__ import annotations

import json
import math
import pathlib
from dataclasses import asdict, dataclass, field, fields

import numpy as np

__all__ = ["JsonRecord", "RunResult", "TrainingResult", "STOP_CAUSES", "moving_average"]

#: Values of ``RunResult.stopped_by``: ``""`` (not stopped: running, or interrupted),
#: ``"criterion"`` (the stop criterion was met), ``"condition"`` (the stop criterion was met and
#: the stop condition held), ``"limit"`` (``max_episodes`` / ``max_generations`` reached) and
#: ``"budget"`` (the step budget was used).
STOP_CAUSES = ("", "criterion", "condition", "limit", "budget")

CONDITION_HOLDS = " and the stop condition holds"  # ends a stop reason when a stop condition was asked


def moving_average(values, window: int) -> list[float]:
    """Trailing mean over the last ``window`` values (fewer at the start)."""
    v = np.asarray(values, dtype=float)
    if v.size == 0:
        return []
    c = np.cumsum(np.insert(v, 0, 0.0))
    idx = np.arange(1, v.size + 1)
    lo = np.maximum(0, idx - window)
    return ((c[idx] - c[lo]) / (idx - lo)).tolist()


def _clean(x):
    """JSON-safe floats (inf/nan become strings that json can round-trip through _restore)."""
    if isinstance(x, float) and not math.isfinite(x):
        return repr(x)
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_clean(v) for v in x]
    return x


def _restore(x):
    if x in ("inf", "-inf", "nan"):
        return float(x)
    if isinstance(x, dict):
        return {k: _restore(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_restore(v) for v in x]
    return x


class JsonRecord:
    """JSON persistence for the result dataclasses (inf and NaN survive the round trip)."""

    _KIND = "result"  # what the file holds, for error messages

    def to_dict(self) -> dict:
        return _clean(asdict(self))

    @classmethod
    def from_dict(cls, data: dict):
        if not isinstance(data, dict):
            raise TypeError(f"A {cls._KIND} is a JSON object, got {type(data).__name__}.")
        names = {f.name for f in fields(cls)}
        unknown = set(data) - names
        if unknown:
            raise TypeError(f"unknown fields {sorted(unknown)} for a {cls._KIND}")
        return cls(**_restore(data))

    def save(self, path) -> pathlib.Path:
        path = pathlib.Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(self.to_dict(), indent=1))
        return path

    @classmethod
    def load(cls, path):
        path = pathlib.Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"No {cls._KIND} at {path}.")
        try:
            return cls.from_dict(json.loads(path.read_text()))
        except (json.JSONDecodeError, TypeError, ValueError) as exc:
            raise ValueError(f"{path} is not a {cls._KIND} file ({exc}).") from exc


@dataclass
class RunResult(JsonRecord):
    """What both training loops record (see the module docstring).

    ``stopped_by`` is one of :data:`STOP_CAUSES`; ``stop_criterion`` names the criterion that
    was met when ``stopped_by`` is ``"criterion"`` or ``"condition"``. A resumed run reads
    these two fields to tell whether there is anything left to train.
    """

    window: int = 5
    wall_time_s: float = 0.0
    stop_reason: str = ""
    stopped_by: str = ""
    stop_criterion: str = ""
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.stopped_by not in STOP_CAUSES:
            raise ValueError(f"stopped_by must be one of {STOP_CAUSES}, got {self.stopped_by!r}.")

    # -------------------------------------------------------------- the stop state
    def criterion_value(self, criterion: str) -> float | None:
        """The current value of a stop or save criterion (``None``: not measurable yet)."""
        raise NotImplementedError

    def record_stop(self, stopped_by: str, reason: str, criterion: str = "") -> None:
        if stopped_by not in STOP_CAUSES[1:]:
            raise ValueError(f"stopped_by must be one of {STOP_CAUSES[1:]}, got {stopped_by!r}.")
        self.stopped_by, self.stop_reason, self.stop_criterion = stopped_by, reason, criterion

    def clear_stop(self) -> None:
        """Training goes on: forget how the last run stopped."""
        self.stopped_by = self.stop_reason = self.stop_criterion = ""

    def stopped_on_criterion(self, criterion: str, with_condition: bool) -> bool:
        """Did the run stop because ``criterion`` was met (and, ``with_condition``, because a stop
        condition held as well)? A run that stopped on the criterion alone goes on when resumed
        with a stop condition."""
        if self.stop_criterion != criterion:
            return False
        return self.stopped_by == "condition" if with_condition else self.stopped_by in ("criterion", "condition")


@dataclass
class TrainingResult(RunResult):
    """Training history, in the words of the original's training statistics.

    Per episode: ``episode_rewards``, ``episode_steps``, ``average_rewards`` and
    ``average_steps`` (moving averages over ``window`` episodes), ``total_steps_at_episode``,
    and the mean actor and critic losses over the episode's updates (``actor_losses``,
    ``critic_losses``; NaN before learning starts). Per evaluation: ``evaluation_episodes``
    (the training episode after which it ran), ``evaluation_statistics`` and
    ``evaluation_returns`` (each greedy episode's return). ``total_steps`` is the environment
    steps by the end of the last episode.
    """

    episode_rewards: list[float] = field(default_factory=list)
    episode_steps: list[int] = field(default_factory=list)
    average_rewards: list[float] = field(default_factory=list)
    average_steps: list[float] = field(default_factory=list)
    total_steps_at_episode: list[int] = field(default_factory=list)
    actor_losses: list[float] = field(default_factory=list)
    critic_losses: list[float] = field(default_factory=list)
    evaluation_episodes: list[int] = field(default_factory=list)
    evaluation_statistics: list[float] = field(default_factory=list)
    evaluation_returns: list[list[float]] = field(default_factory=list)
    _KIND = "training result"

    # -------------------------------------------------------------- recording
    def add_episode(self, reward: float, steps: int, total_steps: int, actor_loss=math.nan, critic_loss=math.nan):
        self.episode_rewards.append(float(reward))
        self.episode_steps.append(int(steps))
        self.total_steps_at_episode.append(int(total_steps))
        self.actor_losses.append(float(actor_loss))
        self.critic_losses.append(float(critic_loss))
        w = self.window
        self.average_rewards.append(float(np.mean(self.episode_rewards[-w:])))
        self.average_steps.append(float(np.mean(self.episode_steps[-w:])))

    def add_evaluation(self, episode: int, statistic: float, returns):
        self.evaluation_episodes.append(int(episode))
        self.evaluation_statistics.append(float(statistic))
        self.evaluation_returns.append([float(r) for r in returns])

    # -------------------------------------------------------------- summaries
    @property
    def episodes(self) -> int:
        return len(self.episode_rewards)

    @property
    def total_steps(self) -> int:
        return self.total_steps_at_episode[-1] if self.total_steps_at_episode else 0

    @property
    def best_evaluation(self) -> float | None:
        return max(self.evaluation_statistics) if self.evaluation_statistics else None

    def criterion_value(self, criterion: str) -> float | None:
        """The current value of a :data:`~course_lib.training.options.CRITERIA` criterion.

        ``None`` when it cannot be measured yet (no evaluation run, no episode finished).
        """
        if criterion == "None" or not self.episode_rewards:
            return None
        if criterion == "AverageReward":
            return self.average_rewards[-1]
        if criterion == "AverageSteps":
            return self.average_steps[-1]
        if criterion == "EpisodeReward":
            return self.episode_rewards[-1]
        if criterion == "GlobalStepCount":
            return float(self.total_steps)
        if criterion == "EpisodeCount":
            return float(self.episodes)
        if criterion == "EvaluationStatistic":
            return self.evaluation_statistics[-1] if self.evaluation_statistics else None
        raise ValueError(f"Unknown criterion {criterion!r}.")

    def summary(self) -> str:
        if not self.episodes:
            return "No episode finished."
        parts = [
            f"{self.episodes} episodes, {self.total_steps} steps in {self.wall_time_s:.1f} s",
            f"last reward {self.episode_rewards[-1]:.3g}, average {self.average_rewards[-1]:.3g}",
        ]
        if self.evaluation_statistics:
            parts.append(f"last evaluation {self.evaluation_statistics[-1]:.3g}")
        if self.stop_reason:
            parts.append(f"stopped: {self.stop_reason}")
        return "; ".join(parts)

    def plot(self, ax=None, title: str | None = None):
        """The training-progress figure (see :func:`course_lib.viz.plots.plot_training`)."""
        from ..viz.plots import plot_training

        return plot_training(self, ax=ax, title=title)
