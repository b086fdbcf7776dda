"""The lesson record: everything that is per lesson, described once.

Each lesson module (``ball_balance``, ``quadruped``, ...) defines its :class:`Lesson` records at
its end and lists them in ``LESSON_RECORDS``; :mod:`course_lib.lessons` collects them. The CLI,
the benchmarks, the tests and the notebooks read the record and call through it
(``lesson.make_env()``, ``lesson.evaluate(agent)``, ``lesson.simulate(agent)``,
``lesson.plot_run(run)``, ``lesson.recording(agent)`` and ``lesson.show_3d(model, trajectory)``),
so a new lesson needs no list edited anywhere else but its row of the README's lesson table
(written by hand, and checked against the record by ``tests/test_readme.py``), and no figure or
view of its own: a record of the plain :class:`Lesson` records its episodes with the course's
one recorder, is judged on its bar's mean return, draws the reward and its terms
(:func:`~course_lib.viz.plots.plot_reward_sum`) and replays the recorded ``qpos`` in 3-D. A
lesson whose work is its own is a subclass of :class:`Lesson` in its module that overrides
those methods.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import gymnasium as gym
import numpy as np

from ..envs import EnvMaker, entry_point_of  # entry_point: how the env's registration names its class
from . import generic

__all__ = ["Bar", "Lesson", "WALKING_BAR"]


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


@dataclass(frozen=True, kw_only=True)
class Lesson:
    """One lesson: its env, agent, shipped weights, bar, names and views (the fields: the record's
    data), and the lesson's work (the methods, done from that data).

    The methods here do every lesson's work the course's way; a lesson whose work is its own is a
    small subclass of :class:`Lesson`, declared in its lesson module, that overrides them
    (:class:`~course_lib.lessons.walking.WalkingLesson` for the walking robots,
    ``ball_balance.BallBalanceLesson``, ``watertank.WaterTankLesson``):

    * :meth:`check` ``(agent, episodes=None, seed=0, stop_early=False, **options) -> dict``: the
      bar, a report with a boolean ``passed`` (``stop_early`` ends it at the first failure, for
      checks during training; a subclass's check may take options of its own); call it as
      :meth:`evaluate`. Here: the bar's ``mean_return`` over its resets, and at most its
      ``max_falls`` episodes ended by the env;
    * :meth:`simulate` ``(agent, env=None, seed=0, **options) -> dict``: one recorded greedy
      episode (a MuJoCo lesson's also takes ``record_qpos=True``: MuJoCo's ``qpos`` of every
      state, for the 3-D views). Here: :func:`~course_lib.lessons.generic.record_episode` of the
      record, whose options it takes; a subclass records its own series with it;
    * :meth:`trajectory_of` ``(run, model)``: the 3-D viewers' trajectory of such an episode
      (recorded with ``record_qpos=True``). Here:
      :func:`~course_lib.lessons.generic.trajectory_of`, the states' ``qpos`` and the series of
      the record's observations, actions and reward terms;
    * :meth:`plot_run` ``(run)``: the figure of such an episode. Here: ``plot_reward_sum(run,
      reward_terms)``, the reward and its signed terms over time;
    * :attr:`baseline`: ``None`` here; an ES-RL lesson's subclass defines the method
      ``baseline(steps) -> (config, TrainingOptions)``, plain TD3 with the same networks for
      ``steps`` env steps (``python -m course_lib baseline``).

    A record names its env by id and by class (``env_class``); where not given (``None``),
    ``entry_point`` (:func:`entry_point_of` the class), ``max_episode_steps`` (its ``MAX_STEPS``)
    and ``reward_terms`` (its ``REWARD_TERMS``) are the class's.

    Records are frozen and equal where their class and data are; ``dataclasses.replace(record,
    ...)`` gives a record of the same class, whose methods work from the new data. A subclass
    that adds no field needs no ``@dataclass`` of its own.
    """

    name: str
    title: str
    env_id: str  # registered by course_lib.envs, which entry_point and max_episode_steps must agree with
    env_class: type  # the env's class, registered under env_id
    entry_point: str | None = None  # the env's class, "module:Class", as Gymnasium registers it; None: env_class's
    max_episode_steps: int | None = None  # the registration's time limit (Gymnasium's TimeLimit); None: env_class.MAX_STEPS
    algorithm: str  # the config file in course_lib/configs and the agent it builds
    pretrained: str  # the shipped agent's name in pretrained/manifest.json
    notebook: str
    bar: Bar
    observation_names: tuple[str, ...]
    action_names: tuple[str, ...]
    reward_terms: tuple[str, ...] | None = None  # the reward terms' keys in ``info`` (they sum to the reward); None: REWARD_TERMS
    training_minutes: tuple[float, float]  # training the agent on 2 CPU cores: typical, worst case
    training_kind: str = "sb3"  # "sb3": one SB3 off-policy agent (train); "es": the ES-RL loop (train_es)
    original_reward: dict | None = None  # env keywords that give the original example's reward, where the course adds terms
    view: dict | None = None  # how the 3-D view frames the robot (MeshcatScene.frame_camera's keywords); None: the whole robot
    plots: dict | None = None  # the recording's key plots, {title: [series, ...]} (rerun's layout)
    track: str | None = None  # the body the recording's 3-D camera follows (walking robots)
    env_kwargs: dict | None = None  # what the agent trains on, beside the registered defaults
    published: bool = True  # a pretrained agent that passes the bar ships in pretrained/
    config: str | None = None  # its block in configs/<algorithm>.yaml, where not the env id's
    stages: tuple | None = None  # the training recipe (Stage, ...); None: one stage, from scratch to the config's stop

    #: The plain-TD3 baseline of an ES-RL lesson, a method ``baseline(steps) -> (config,
    #: TrainingOptions)`` in its subclass; ``None``: the lesson has none.
    baseline = None

    def __post_init__(self):
        self._derive_from_env(
            entry_point=entry_point_of(self.env_class),
            max_episode_steps=self.env_class.MAX_STEPS,
            reward_terms=self.env_class.REWARD_TERMS,
        )

    def _derive_from_env(self, **from_env) -> None:
        """Each field of ``from_env`` that the record leaves ``None`` takes that value (a field given wins)."""
        for name, value in from_env.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, value)

    @property
    def recipe(self) -> tuple:
        """The stages that make the shipped agent, in order (:class:`~course_lib.lessons.stages.Stage`)."""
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
        """Train this lesson's agent by its recipe, every stage in order (or ``stages=[...]``, or
        ``from_stage=N``), or one stage of your own (``stage=dict(original_reward=..., until=...,
        confirm=..., check_episodes=...)``, a warm start from ``init_from`` where given: what
        ``python -m course_lib train`` runs with its one-stage options); returns a
        :class:`~course_lib.lessons.recipe.RecipeResult` (``.agent``, ``.passed``, per-stage
        ``.stages``). Keywords: :func:`~course_lib.lessons.recipe.train_recipe`'s; a request it
        cannot run is a :class:`~course_lib.lessons.recipe.TrainingRequestError`, before anything is built."""
        from .recipe import train_recipe

        return train_recipe(self, seed=seed, run_dir=run_dir, **kwargs)

    def train_baseline(self, steps: int, seed: int = 0, run_dir=None, **kwargs):
        """Train the plain-TD3 baseline of an ES-RL lesson (:attr:`baseline`) for about ``steps``
        env steps: ``(TrainingResult, agent, folder saved in or None)``, as ``python -m
        course_lib baseline`` does. Keywords: :func:`~course_lib.lessons.recipe.train_baseline`'s."""
        from .recipe import train_baseline

        return train_baseline(self, steps, seed=seed, run_dir=run_dir, **kwargs)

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

    def env_maker(self, **kwargs) -> EnvMaker:
        """:meth:`make_env`'s env as a picklable zero-argument factory (the record's ``env_kwargs``,
        then ``kwargs``): what the ES workers build their envs with, importing only :mod:`course_lib.envs`."""
        return EnvMaker(self.env_id, {**(self.env_kwargs or {}), **kwargs})

    def make_env(self, **kwargs) -> gym.Env:
        """The env this lesson's agent trains on (the record's ``env_kwargs``, then ``kwargs``): :meth:`env_maker`'s."""
        return self.env_maker(**kwargs)()

    def evaluate(self, agent, episodes: int | None = None, seed: int = 0, **kwargs) -> dict:
        """The lesson's bar for ``agent`` (a dict with a boolean ``passed``), over the bar's episodes
        unless ``episodes`` is given: :meth:`check` (``kwargs``: its options)."""
        return self.check(agent, episodes=self.bar.episodes if episodes is None else episodes, seed=seed, **kwargs)

    def check(self, agent, episodes: int | None = None, seed: int = 0, stop_early: bool = False) -> dict:
        """The bar of a lesson with a mean-return threshold: over ``episodes`` greedy episodes (the
        bar's unless given; resets ``seed, seed + 1, ...`` of one :meth:`make_env` env, recorded by
        :meth:`simulate`) the mean return is at least ``bar["mean_return"]`` and at most
        ``bar["max_falls"]`` (0 where the bar has none) episodes end by the env's termination.
        ``stop_early``: stop at the first fall past that number. The report: ``passed``,
        ``episodes`` (those run), ``falls``, ``mean_return``, ``min_return`` and ``returns``. A bar
        without ``mean_return`` is a ``ValueError``: such a lesson overrides this method."""
        thresholds = self.bar.thresholds
        if "mean_return" not in thresholds:
            raise ValueError(f"Lesson {self.name!r}: a bar without a check of its own needs a 'mean_return' threshold.")
        episodes = self.bar.episodes if episodes is None else episodes
        return self.score(agent, self.make_env(), episodes, seed, int(thresholds.get("max_falls", 0)), stop_early)

    def score(self, agent, env: gym.Env, episodes: int, seed: int = 0, max_falls: int = 0, stop_early: bool = False) -> dict:
        """The mean-return rule on ``env`` (closed after): ``episodes`` greedy episodes
        (:meth:`simulate`, resets ``seed, seed + 1, ...``) pass when their mean return is at least
        ``bar["mean_return"]`` and at most ``max_falls`` end by the env's termination.
        ``stop_early``: stop at the first fall past ``max_falls``. The report: ``passed``,
        ``episodes`` (those run), ``falls``, ``mean_return``, ``min_return`` and ``returns``."""
        try:
            runs = self.runs(agent, env, episodes, seed, max_falls if stop_early else None)
        finally:
            env.close()
        returns = [r["return"] for r in runs]
        falls = sum(r["fell"] for r in runs)
        return {
            "passed": bool(float(np.mean(returns)) >= float(self.bar["mean_return"]) and falls <= max_falls),
            "episodes": len(runs),
            "falls": int(falls),
            "mean_return": float(np.mean(returns)),
            "min_return": float(min(returns)),
            "returns": returns,
        }

    def runs(self, agent, env: gym.Env, episodes: int, seed: int = 0, max_falls: int | None = None, **options) -> list:
        """:meth:`simulate`'s runs of ``agent`` on ``env`` (left open) from resets ``seed, seed + 1,
        ...``: ``episodes`` of them, or, with ``max_falls``, fewer where the episodes that the env
        ended pass ``max_falls`` (the last run is the fall past it). ``options``: simulate's."""
        runs, falls = [], 0
        for i in range(episodes):
            runs.append(self.simulate(agent, env=env, seed=seed + i, **options))
            falls += bool(runs[-1]["fell"])
            if max_falls is not None and falls > max_falls:
                break
        return runs

    def simulate(self, agent, env: gym.Env | None = None, seed: int | None = 0, **options) -> dict:
        """One greedy episode of ``agent``, reset by ``seed``, on ``env`` (or on a :meth:`make_env`
        env, closed after): :func:`~course_lib.lessons.generic.record_episode` of the record (see
        it for the keys and the ``options``: ``record_qpos``, ``action_noise``, ``on_state``,
        ``options``, ``state_info``, ``step_info``)."""
        return generic.record_episode(self, agent, env, seed, **options)

    def trajectory_of(self, run: dict, model):
        """The 3-D viewers' trajectory of a ``simulate(..., record_qpos=True)`` run on the MuJoCo
        ``model``: :func:`~course_lib.lessons.generic.trajectory_of` of the record (the states'
        ``qpos`` and the series of the record's observations, actions and reward terms)."""
        return generic.trajectory_of(self, run, model)

    def plot_run(self, run: dict):
        """The figure of a recorded episode: the reward of the episode and its signed terms (the
        record's ``reward_terms``) per step and summed (:func:`course_lib.viz.plots.plot_reward_sum`)."""
        from ..viz.plots import plot_reward_sum

        return plot_reward_sum(run, self.reward_terms)

    def recording(self, agent, env: gym.Env | None = None, seed: int | None = 0, **kwargs) -> tuple:
        """One greedy episode for the 3-D viewers: ``(run, trajectory)``, the :meth:`simulate` run
        with its ``qpos`` (``record_qpos=True``; ``kwargs``: the simulate's other options) and
        :meth:`trajectory_of` it, ready for :meth:`show_3d` and ``log_episode(model, trajectory,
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
