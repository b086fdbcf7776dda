"""What a training run leaves behind: the episode history, evaluations and losses."""

from __future__ import annotations

import json
import math
import pathlib
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["JsonRecord", "TrainingResult", "moving_average"]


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
        except (json.JSONDecodeError, TypeError) as exc:
            raise ValueError(f"{path} is not a {cls._KIND} file ({exc}).") from exc


@dataclass
class TrainingResult(JsonRecord):
    """Training history, in the words of the original's training statistics.

    Per episode: ``episode_rewards``, ``episode_steps``, ``average_rewards`` and
    ``average_steps`` (moving averages over ``window`` episodes), ``total_steps_at_episode``,
    and the mean actor and critic losses over the episode's updates (``actor_losses``,
    ``critic_losses``; NaN before learning starts). Per evaluation: ``evaluation_episodes``
    (the training episode after which it ran), ``evaluation_statistics`` and
    ``evaluation_returns`` (each greedy episode's return).
    """

    window: int = 5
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
    wall_time_s: float = 0.0
    stop_reason: str = ""
    info: dict = field(default_factory=dict)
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
