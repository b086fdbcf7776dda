"""``train(agent, env, options, evaluator)``: the original's training call, on SB3's ``learn``."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib

import gymnasium as gym
from gymnasium.wrappers import TimeLimit
from stable_baselines3.common.vec_env import DummyVecEnv

from .callbacks import CHECKPOINT_FILES, TrainingMonitor
from .options import Evaluator, TrainingOptions
from .results import TrainingResult

__all__ = ["train", "short_mode", "SHORT_MODE_STEPS", "checkpoint_exists"]

#: Environment steps that training runs in short mode (``COURSE_SHORT=1``).
SHORT_MODE_STEPS = 300


def short_mode() -> bool:
    """True when ``COURSE_SHORT=1`` is set: notebooks and ``train`` run tiny budgets."""
    return os.environ.get("COURSE_SHORT", "").strip().lower() in ("1", "true", "yes", "on")


class CheckpointError(RuntimeError):
    """A checkpoint to resume from is missing a piece or cannot be read."""


def checkpoint_exists(checkpoint_dir) -> bool:
    return checkpoint_dir is not None and (pathlib.Path(checkpoint_dir) / CHECKPOINT_FILES["state"]).is_file()


def _base_env(agent) -> gym.Env:
    venv = agent.get_env()
    if venv is None:
        raise ValueError("The agent has no environment; pass env=... to train.")
    if not isinstance(venv, DummyVecEnv) or venv.num_envs != 1:
        raise ValueError("train() drives a single environment (DummyVecEnv with one env).")
    return venv.envs[0]


def _make_eval_env(env: gym.Env) -> gym.Env:
    spec = env.spec or env.unwrapped.spec
    if spec is None:
        raise ValueError("Cannot make an evaluation env for an env without a spec; pass eval_env=...")
    return gym.make(spec.id, **(spec.kwargs or {}))


def _load_checkpoint(agent, checkpoint_dir: pathlib.Path) -> TrainingResult:
    """Restore ``agent`` in place from a checkpoint: weights, optimiser and noise states,
    counters, replay buffer; return the recorded history."""
    from ..agents.builders import configure_loaded

    files = {k: checkpoint_dir / v for k, v in CHECKPOINT_FILES.items()}
    try:
        state = json.loads(files["state"].read_text())
        loaded = type(agent).load(files["agent"], env=agent.get_env(), device=agent.device)
    except Exception as exc:  # a truncated zip, edited JSON, a file of another agent: SB3 raises several kinds
        raise CheckpointError(
            f"The checkpoint in {checkpoint_dir} cannot be read ({type(exc).__name__}: {exc}). It was probably "
            "cut short when training was interrupted while writing it. Delete the folder to train afresh, "
            "or train without --resume into another --run-dir."
        ) from exc
    agent.__dict__.update(loaded.__dict__)
    configure_loaded(
        agent,
        getattr(agent, "gradient_threshold", 1.0),
        getattr(agent, "actor_learning_rate", None),
        getattr(agent, "critic_learning_rate", None),
    )
    if files["buffer"].exists() and hasattr(agent, "load_replay_buffer"):
        agent.load_replay_buffer(files["buffer"])
    agent.num_timesteps = int(state["num_timesteps"])
    agent._episode_num = int(state["episodes"])
    agent._last_obs = None  # start a fresh episode: the interrupted one was never recorded
    return TrainingResult.load(files["result"])


def train(
    agent,
    env: gym.Env | None = None,
    options: TrainingOptions | None = None,
    evaluator: Evaluator | None = None,
    *,
    eval_env: gym.Env | None = None,
    checkpoint_dir=None,
    resume: bool = False,
    progress_bar: bool = True,
    callbacks=(),
    stop_condition=None,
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
        Where checkpoints (agent, replay buffer, history) are written as training goes.
    resume : bool
        Continue from the checkpoint in ``checkpoint_dir``: experience, counters and history
        are restored and the remaining episode budget is trained.
    progress_bar : bool
        Show a progress bar over episodes.
    stop_condition : callable, optional
        ``stop_condition(agent) -> (bool, report)``, asked each time the stop criterion is met:
        training stops only if it returns True (for example "and the lesson's bar holds"), and
        every answer is kept in ``result.info["stop_checks"]``.

    Returns
    -------
    TrainingResult
        The history (see :class:`TrainingResult`); ``result.plot()`` draws the progress figure.

    In short mode (``COURSE_SHORT=1``) the budget is cut to about :data:`SHORT_MODE_STEPS`
    environment steps (episodes of at most that many steps) and one greedy evaluation episode
    at the end; nothing else changes.
    """
    options = options or TrainingOptions()
    if env is not None:
        agent.set_env(env)
    base = _base_env(agent)
    limit = options.max_steps_per_episode
    env_limit = getattr(base.spec, "max_episode_steps", None) if base.spec else None
    if env_limit is None or env_limit > limit:
        agent.set_env(TimeLimit(base, max_episode_steps=limit))
    result = TrainingResult(window=options.score_averaging_window_length)
    checkpoint_dir = pathlib.Path(checkpoint_dir) if checkpoint_dir else None
    if resume:
        if not checkpoint_exists(checkpoint_dir):
            raise FileNotFoundError(f"Nothing to resume: no checkpoint in {checkpoint_dir}. Train without --resume first.")
        result = _load_checkpoint(agent, checkpoint_dir)
    max_episodes = options.max_episodes
    step_budget = None
    if short_mode():
        # about SHORT_MODE_STEPS steps in all (episodes of at most that many), then one greedy episode
        limit = min(limit, env_limit or limit, SHORT_MODE_STEPS)
        agent.set_env(TimeLimit(base, max_episode_steps=limit))
        step_budget = SHORT_MODE_STEPS
        options = dataclasses.replace(options, max_steps_per_episode=limit)
        if evaluator is not None:
            evaluator = dataclasses.replace(evaluator, evaluation_frequency=10**9, num_episodes=1)
    remaining = max_episodes - result.episodes
    stopped = result.stop_reason.startswith(options.stop_training_criteria + " ")
    if stop_condition is not None:  # a run stopped on the criterion alone goes on until the condition holds
        stopped = stopped and result.stop_reason.endswith("and the stop condition holds")
    if remaining <= 0 or stopped:
        return result
    result.stop_reason = ""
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
    )
    agent.learn(
        total_timesteps=remaining * limit if step_budget is None else step_budget + limit,  # the last episode may finish
        callback=[monitor, *callbacks],
        reset_num_timesteps=not resume,
        log_interval=None,
    )
    if not result.stop_reason:
        result.stop_reason = f"step budget used ({agent.num_timesteps} steps)"
    result.info.setdefault("short_mode", short_mode())
    return result
