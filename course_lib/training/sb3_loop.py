"""``train(agent, env, options, evaluator)``: the original's training call, on SB3's ``learn``."""

from __future__ import annotations

import dataclasses
import pathlib

import gymnasium as gym
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.vec_env import DummyVecEnv

from .. import settings
from .callbacks import TrainingMonitor
from .checkpoints import (
    CHECKPOINT_FILES,
    CheckpointError,
    ReplayableReset,
    checkpoint_exists,
    load_tree,
    prepare_run_dir,
    restore_agent,
    set_rng_state,
    unreadable,
)
from .options import Evaluator, TrainingOptions
from .results import TrainingResult

__all__ = ["train", "is_short_mode", "short_mode", "resolve_short", "SHORT_MODE_STEPS", "CheckpointError", "checkpoint_exists"]

#: Environment steps that training runs in short mode.
SHORT_MODE_STEPS = 300


def is_short_mode() -> bool:
    """True when ``COURSE_SHORT=1`` is set: notebooks and the training calls run tiny budgets
    (:func:`course_lib.settings.short_mode`: ``1``/``true``/``yes``/``on``, or
    ``0``/``false``/``no``/``off``/unset; a :class:`ValueError` for anything else).

    Read at the edges (notebooks, the command line, the training calls' ``short=None``); the
    library's internals are given the answer.
    """
    return settings.short_mode()


#: The same as :func:`is_short_mode` (the name the lessons and notebooks use).
short_mode = is_short_mode


def resolve_short(short: bool | None) -> bool:
    """``short`` as given, or :func:`is_short_mode` for ``None``."""
    if short is None:
        return is_short_mode()
    if not isinstance(short, bool):
        raise TypeError(f"short must be True, False or None (read COURSE_SHORT), got {short!r}.")
    return short


def _base_env(agent) -> gym.Env:
    venv = agent.get_env()
    if venv is None:
        raise ValueError("The agent has no environment; pass env=... to train.")
    if not isinstance(venv, DummyVecEnv) or venv.num_envs != 1:
        raise ValueError("train() drives a single environment (DummyVecEnv with one env).")
    env = venv.envs[0]
    return env.env if isinstance(env, ReplayableReset) else env  # from an earlier train() call


def _make_eval_env(env: gym.Env) -> gym.Env:
    spec = env.spec or env.unwrapped.spec
    if spec is None:
        raise ValueError("Cannot make an evaluation env for an env without a spec; pass eval_env=...")
    return gym.make(spec.id, **(spec.kwargs or {}))


def _restore_checkpoint(agent, checkpoint_dir: pathlib.Path) -> tuple[TrainingResult, dict]:
    """Restore ``agent`` in place from a checkpoint checked by :func:`prepare_run_dir`
    (networks, optimiser states, counters, replay buffer, random generators and how the next
    episode begins); return the history and the losses the monitor is to read first."""
    files = {k: checkpoint_dir / v for k, v in CHECKPOINT_FILES.items()}
    try:
        result = TrainingResult.load(files["result"])
        extra = load_tree(files["rng"])
    except (OSError, ValueError, KeyError, TypeError) as exc:
        raise unreadable(checkpoint_dir, exc) from exc
    has_buffer = getattr(agent, "replay_buffer", None) is not None
    if has_buffer and not files["buffer"].is_file():
        raise CheckpointError(f"The checkpoint in {checkpoint_dir} has no replay buffer. Train afresh with --overwrite.")
    restore_agent(agent, files["agent"], files["buffer"] if has_buffer else None)
    set_rng_state(agent, extra["rng"])
    env = agent.get_env()
    if extra.get("episode_start") is not None and env.has_attr("replay_start"):
        env.env_method("replay_start", extra["episode_start"])
    return result, extra.get("logged_losses", {})


def train(
    agent,
    env: gym.Env | None = None,
    options: TrainingOptions | None = None,
    evaluator: Evaluator | None = None,
    *,
    eval_env: gym.Env | None = None,
    checkpoint_dir=None,
    resume: bool = False,
    overwrite: bool = False,
    expect_seed: int | None = None,
    progress_bar: bool = True,
    callbacks=(),
    stop_condition=None,
    short: bool | None = None,
) -> TrainingResult:
    """Train an SB3 off-policy agent in place with the original's options.

    Parameters
    ----------
    agent : stable_baselines3 TD3 / DDPG / SAC
        Trained in place.
    env : gymnasium.Env, optional
        Training environment (default: the agent's own).
    options : TrainingOptions
    evaluator : Evaluator, optional
        Greedy evaluation during training, on ``eval_env`` (default: a fresh copy of ``env``).
    checkpoint_dir : path, optional
        Where checkpoints (agent, replay buffer, history, random generators) are written as
        training goes (see :class:`~course_lib.training.callbacks.RunMonitor`).
    resume : bool
        Continue from the checkpoint in ``checkpoint_dir``: experience, counters, history and
        random generators are restored and the remaining episode budget is trained. A run that
        was interrupted continues from its last checkpoint as the uninterrupted run did (the
        same numbers), when the env's reset depends only on its random generator, seed and
        options (checkpoints are written between two episodes, after the agent's update). A run
        that had *finished* and is resumed with a larger budget goes on from where it stopped:
        a run given that budget from the start would have made one more update after the last
        step of the first part, so its numbers differ from there on. A checkpoint with a file
        missing or changed is refused (:class:`CheckpointError`).
    overwrite : bool
        A new run (``resume=False``) refuses a ``checkpoint_dir`` that holds a run
        (:class:`~course_lib.training.checkpoints.RunExistsError`); ``overwrite=True`` deletes
        that run's files first. The folder is checked for writing before training starts.
    expect_seed : int, optional
        With ``resume``: refuse a checkpoint that records another seed (the CLI's ``--seed``).
    progress_bar : bool
        Show a progress bar over episodes.
    callbacks : sequence of SB3 callbacks
        Run beside the training monitor.
    stop_condition : callable, optional
        ``stop_condition(agent) -> (bool, report)``, asked each time the stop criterion is met:
        training stops only if it returns True (for example "and the lesson's bar holds"), and
        every answer is kept in ``result.info["stop_checks"]``.
    short : bool, optional
        Short mode: the budget is cut to about :data:`SHORT_MODE_STEPS` environment steps
        (episodes of at most that many steps) and one greedy evaluation episode at the end;
        nothing else changes. ``None`` (the default) reads ``COURSE_SHORT`` (:func:`is_short_mode`).

    Returns
    -------
    TrainingResult
        The history (see :class:`TrainingResult`); ``result.plot()`` draws the progress figure.

    A fresh agent (no step taken yet) starts its first episode from the agent's seed, as SB3
    does for the env the agent was built on.
    """
    short = resolve_short(short)
    options = TrainingOptions() if options is None else options
    if not isinstance(options, TrainingOptions):
        raise TypeError(f"options must be a TrainingOptions, got {type(options).__name__}.")
    if evaluator is not None and not isinstance(evaluator, Evaluator):
        raise TypeError(f"evaluator must be an Evaluator or None, got {type(evaluator).__name__}.")
    if resume and not checkpoint_dir:
        raise ValueError("resume=True needs the checkpoint_dir to resume from.")
    if checkpoint_dir:
        prepare_run_dir(checkpoint_dir, CHECKPOINT_FILES["state"], resume, overwrite, seed=expect_seed)
    if env is not None:
        agent.set_env(env)
    base = _base_env(agent)
    limit = options.max_steps_per_episode
    env_limit = getattr(base.spec, "max_episode_steps", None) if base.spec else None
    max_episodes = options.max_episodes
    step_budget = None
    if short:
        # about SHORT_MODE_STEPS steps in all (episodes of at most that many), then one greedy episode
        limit = min(limit, env_limit or limit, SHORT_MODE_STEPS)
        step_budget = SHORT_MODE_STEPS
        options = dataclasses.replace(options, max_steps_per_episode=limit)
        if evaluator is not None:
            evaluator = dataclasses.replace(evaluator, evaluation_frequency=10**9, num_episodes=1)
    checkpoint_dir = pathlib.Path(checkpoint_dir) if checkpoint_dir else None
    wrapped = base
    if env_limit is None or env_limit > limit:
        wrapped = TimeLimit(wrapped, max_episode_steps=limit)
    if checkpoint_dir is not None:
        wrapped = ReplayableReset(wrapped)
    if wrapped is not base:
        agent.set_env(wrapped)
        if not resume and agent.num_timesteps == 0 and agent.seed is not None:
            agent.get_env().seed(agent.seed)  # as SB3 seeds the env an agent is built on
    result, logged_losses = TrainingResult(window=options.score_averaging_window_length), {}
    if resume:
        result, logged_losses = _restore_checkpoint(agent, checkpoint_dir)
    remaining = max_episodes - result.episodes
    if remaining <= 0 or result.stopped_on_criterion(options.stop_training_criteria, stop_condition is not None):
        return result
    result.clear_stop()
    if evaluator is not None and eval_env is None:
        eval_env = _make_eval_env(base)
    monitor = TrainingMonitor(
        options,
        result,
        evaluator,
        eval_env,
        checkpoint_dir,
        progress_bar,
        max_episodes,
        max_total_steps=step_budget,
        stop_condition=stop_condition,
        logged_losses=logged_losses,
    )
    agent.learn(
        total_timesteps=remaining * limit if step_budget is None else step_budget + limit,  # the last episode may finish
        callback=[monitor, *callbacks],
        reset_num_timesteps=not resume,
        log_interval=None,
    )
    if not result.stopped_by:
        result.record_stop("budget", f"step budget used ({agent.num_timesteps} steps)")
    result.info.setdefault("short_mode", short)
    return result
