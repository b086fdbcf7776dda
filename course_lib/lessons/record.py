"""The lesson record: everything that is per lesson, described once.

Each lesson module (``ball_balance``, ``quadruped``, ...) defines its :class:`Lesson` records at
its end and lists them in ``LESSON_RECORDS``; :mod:`course_lib.lessons` collects them. The CLI,
the README table, the benchmarks, the tests and the notebooks read the record and call through
it (``lesson.make_env()``, ``lesson.evaluate(agent)``, ``lesson.simulate(agent)``,
``lesson.plot_run(run)``, ``lesson.recording(agent)`` and ``lesson.show_3d(model, trajectory)``),
so a new lesson needs no list edited anywhere else, and no figure or view of its own: a record
without ``plot_run`` draws the reward and its terms (:func:`~course_lib.viz.plots.plot_reward_sum`),
and one without ``trajectory_of`` replays the recorded ``qpos`` in 3-D.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym

from ..envs import entry_point_of  # a record's entry_point: how the env's registration names its class

__all__ = ["Bar", "Lesson", "RewardSumFigure", "WALKING_BAR", "entry_point_of"]


def _words(value):
    """A threshold as the bar's sentence writes it: a tuple of strings as a list, ``1e-06`` as ``1e-6``."""
    if isinstance(value, tuple) and all(isinstance(v, str) for v in value):
        return value[0] if len(value) == 1 else ", ".join(value[:-1]) + " and " + value[-1]
    if isinstance(value, float):
        return format(value, "g").replace("e-0", "e-")
    return value


@dataclass(frozen=True)
class Bar:
    """A lesson's success bar: the thresholds its check reads, and the sentence that states them.

    ``template`` has a ``{name}`` field for ``episodes`` and for each entry of ``thresholds``;
    :attr:`description` fills them in, so the words and the check cannot disagree.
    """

    template: str
    episodes: int  # evaluation episodes the bar is measured over
    thresholds: dict = field(default_factory=dict)

    @property
    def description(self) -> str:
        return self.template.format(episodes=self.episodes, **{k: _words(v) for k, v in self.thresholds.items()})

    def __getitem__(self, name: str):
        return self.thresholds[name]


#: The walking lessons' bar: thresholds ``max_falls``, ``mean_return``, ``best_return`` (with the
#: original's reward terms), ``travel`` (m, every full episode) and ``action_noise`` (relative).
WALKING_BAR = (
    "over {episodes} random resets, at most {max_falls} falls, mean greedy return >= {mean_return} and "
    ">= {best_return} on the best (the original's reward terms), and at least {travel} m of forward travel "
    "in every episode that runs the full 10 s; the same with a relative action noise of {action_noise}"
)


class RewardSumFigure:
    """The figure of a record that has none of its own: ``plot_reward_sum(run, terms)``, the reward
    of the episode and its signed terms per step and summed (:func:`course_lib.viz.plots.plot_reward_sum`)."""

    def __init__(self, terms: tuple[str, ...]):
        self.terms = tuple(terms)

    def __call__(self, run: dict):
        from ..viz.plots import plot_reward_sum

        return plot_reward_sum(run, self.terms)

    def __eq__(self, other) -> bool:
        return isinstance(other, RewardSumFigure) and other.terms == self.terms

    def __hash__(self) -> int:
        return hash(self.terms)

    def __repr__(self) -> str:
        return f"RewardSumFigure({self.terms!r})"


class _PlotRun:
    """The record's ``plot_run`` field: the function the record was given, or, where it was given
    none (``None``, the default), a :class:`RewardSumFigure` of the record's ``reward_terms``.

    Either way ``lesson.plot_run(run)`` draws the figure of a recorded episode. A
    :class:`RewardSumFigure` given back (as ``dataclasses.replace`` does) is stored as ``None``,
    so that the fallback always follows the record's own ``reward_terms``; a value that is
    neither ``None`` nor callable raises ``TypeError``.
    """

    def __set_name__(self, owner, name: str):
        self._slot = f"_{name}"

    def __get__(self, record, owner=None):
        if record is None:
            return None  # the dataclass field's default
        own = record.__dict__.get(self._slot)
        return own if own is not None else RewardSumFigure(record.reward_terms)

    def __set__(self, record, value):
        if value is not None and not callable(value):
            raise TypeError(f"plot_run must be a function of a recorded episode, or None, not {type(value).__name__}.")
        record.__dict__[self._slot] = None if isinstance(value, RewardSumFigure) else value


@dataclass(frozen=True, kw_only=True)
class Lesson:
    """One lesson: its env, agent, shipped weights, bar, names and views.

    The functions are the lesson module's own, where it has them (a walking lesson's are its
    record's methods: :class:`~course_lib.lessons.walking.WalkingLesson`):

    * ``check(agent, episodes, seed, stop_early=False, **kwargs) -> dict``: the bar (a report
      with a boolean ``passed``; ``stop_early`` ends it at the first failure, for checks during
      training); call it as :meth:`evaluate`. A record given none is judged on its bar's
      ``mean_return`` (and ``max_falls``) by :func:`~course_lib.lessons.generic.return_check`;
    * ``simulate(agent, env=None, seed=0, ...) -> dict``: one recorded greedy episode (a MuJoCo
      lesson's also takes ``record_qpos=True``: MuJoCo's ``qpos`` of every state, for the 3-D
      views); a record given none records it with
      :func:`~course_lib.lessons.generic.record_episode`, whose options it then takes;
    * ``trajectory_of(run, model)``: the 3-D viewers' trajectory of such an episode (recorded with
      ``record_qpos=True``); a record given none builds it with
      :func:`~course_lib.lessons.generic.trajectory_of`, the states' ``qpos`` and the series of
      the record's observations, actions and reward terms;
    * ``plot_run(run)``: the figure of such an episode; optional: a record given none (``None``)
      draws ``plot_reward_sum(run, reward_terms)``, the reward and its signed terms over time
      (:class:`RewardSumFigure`), and ``lesson.plot_run(run)`` works for every record;
    * ``baseline(steps) -> (config, TrainingOptions)``: ES-RL lessons, plain TD3 with the same
      networks for ``steps`` env steps (``python -m course_lib baseline``).
    """

    name: str
    title: str
    env_id: str  # registered by course_lib.envs, which the next two must agree with
    entry_point: str  # the env's class, "module:Class", as Gymnasium registers it
    max_episode_steps: int  # the registration's time limit (Gymnasium's TimeLimit)
    algorithm: str  # the config file in course_lib/configs and the agent it builds
    pretrained: str  # the shipped agent's name in pretrained/manifest.json
    notebook: str
    bar: Bar
    check: Callable | None = None  # None: the mean-return bar (lessons.generic.return_check)
    simulate: Callable | None = None  # None: one recorded greedy episode (lessons.generic.record_episode)
    trajectory_of: Callable | None = None  # None: the run's qpos and series (lessons.generic.trajectory_of)
    observation_names: tuple[str, ...]
    action_names: tuple[str, ...]
    reward_terms: tuple[str, ...]  # the keys of the reward terms in ``info`` (they sum to the reward)
    training_minutes: tuple[float, float]  # training the agent on 2 CPU cores: typical, worst case
    plot_run: Callable | None = _PlotRun()  # the figure of a run; None (the default): RewardSumFigure(reward_terms)
    training_kind: str = "sb3"  # "sb3": one SB3 off-policy agent (train); "es": the ES-RL loop (train_es)
    original_reward: dict | None = None  # env keywords that give the original example's reward, where the course adds terms
    baseline: Callable | None = None
    view: dict | None = None  # how the 3-D view frames the robot (MeshcatScene.frame_camera's keywords); None: the whole robot
    plots: dict | None = None  # the recording's key plots, {title: [series, ...]} (rerun's layout)
    track: str | None = None  # the body the recording's 3-D camera follows (walking robots)
    env_kwargs: dict | None = None  # what the agent trains on, beside the registered defaults
    published: bool = True  # a pretrained agent that passes the bar ships in pretrained/
    config: str | None = None  # its block in configs/<algorithm>.yaml, where not the env id's
    stages: tuple | None = None  # the training recipe (Stage, ...); None: one stage, from scratch to the config's stop

    @property
    def recipe(self) -> tuple:
        """The stages that make the shipped agent, in order (:class:`~course_lib.lessons.recipe.Stage`)."""
        from .recipe import Stage

        return tuple(self.stages) if self.stages else (Stage("agent", f"{self.algorithm.upper()} from scratch"),)

    def stage_command(self, number: int, seed: int = 0) -> str:
        """The command that runs stage ``number`` (1-based) of the recipe alone, from the shipped
        agent of the stage before where it is a warm start."""
        from .recipe import stage_command

        stage = self.recipe[number - 1]
        before = self.recipe[number - 2] if number > 1 else None
        init = f"pretrained/{before.shipped}" if stage.warm_start and before is not None and before.shipped else None
        return stage_command(self, stage, seed, init)

    def train(self, seed: int = 0, run_dir=None, **kwargs):
        """Train this lesson's agent by its recipe, every stage in order (or ``stages=[...]``);
        returns a :class:`~course_lib.lessons.recipe.RecipeResult` (``.agent``, ``.passed``,
        per-stage ``.stages``). Keywords: :func:`~course_lib.lessons.recipe.train_recipe`'s."""
        from .recipe import train_recipe

        return train_recipe(self, seed=seed, run_dir=run_dir, **kwargs)

    def __post_init__(self):
        from .generic import LessonDefault, record_episode, return_check, trajectory_of

        for name, default in (("check", return_check), ("simulate", record_episode), ("trajectory_of", trajectory_of)):
            own = getattr(self, name)
            if own is None or isinstance(own, LessonDefault):  # a default, bound to this record (also after replace)
                object.__setattr__(self, name, LessonDefault(default if own is None else own.function, self))

    @property
    def config_key(self) -> str:
        """The key of this lesson's block in ``configs/<algorithm>.yaml``: ``config``, else the env id."""
        return self.config or self.env_id

    def load_config(self) -> dict:
        """This lesson's agent config: its block of ``configs/<algorithm>.yaml``, a fresh copy to change."""
        from ..agents.builders import load_config

        return load_config(self.algorithm, self.config_key)

    @property
    def env_spec(self) -> gym.envs.registration.EnvSpec:
        """The env's Gymnasium registration, which :mod:`course_lib.envs` makes on import."""
        return gym.spec(self.env_id)

    def make_env(self, **kwargs) -> gym.Env:
        """The env this lesson's agent trains on (the record's ``env_kwargs``, then ``kwargs``)."""
        return gym.make(self.env_id, **{**(self.env_kwargs or {}), **kwargs})

    def evaluate(self, agent, episodes: int | None = None, seed: int = 0, **kwargs) -> dict:
        """The lesson's bar for ``agent`` (a dict with a boolean ``passed``), over the bar's episodes
        unless ``episodes`` is given."""
        return self.check(agent, episodes=self.bar.episodes if episodes is None else episodes, seed=seed, **kwargs)

    def recording(self, agent, env: gym.Env | None = None, seed: int | None = 0, **kwargs) -> tuple:
        """One greedy episode for the 3-D viewers: ``(run, trajectory)``, the :attr:`simulate` run
        with its ``qpos`` (``record_qpos=True``; ``kwargs``: the simulate's other options) and
        :attr:`trajectory_of` it, ready for :meth:`show_3d` and ``log_episode(model, trajectory,
        path)``. Runs on ``env``, or on :meth:`make_env`'s, closed after."""
        own = env is None
        env = self.make_env() if own else env
        try:
            run = self.simulate(agent, env=env, seed=seed, record_qpos=True, **kwargs)
            return run, self.trajectory_of(run, env.unwrapped.model)
        finally:
            if own:
                env.close()

    def show_3d(self, model, trajectory, html_path=None, live: bool = False, height: int = 420):
        """A 3-D replay of ``trajectory`` on ``model``, framed as :attr:`view` says
        (:func:`~course_lib.lessons.common.show_3d`: a notebook display object; ``html_path``:
        also a self-contained HTML file)."""
        from .common import show_3d

        return show_3d(model, trajectory, html_path=html_path, live=live, height=height, camera=self.view)
