"""What every evaluation worker runs, whatever the backend: the env factory it builds its env
from (:func:`make_env_fn`: a lesson's :class:`~course_lib.envs.EnvMaker`, ``lesson.env_maker(...)``,
the one an env id names, or a callable, sent by value where needed), the actor copy it acts with
(:func:`actor_copy`, as bytes on the way), and :class:`PolicyRunner`, which runs the greedy
episodes of a parameter vector and returns their returns and :class:`Transitions`.

A worker imports this module, :mod:`~course_lib.training.es_rl.evaluators` (or
:mod:`~course_lib.training.es_rl.ray_backend`), :mod:`course_lib.envs` and
:mod:`course_lib.episodes`, and what its actor is made of (torch, the actor's SB3 and course
classes); nothing of the lessons, and nothing of the training code beside them
(``tests/test_es_rl.py`` checks a worker of the process pool)."""

from __future__ import annotations

import copy
import io
from collections.abc import Callable, Sequence
from typing import NamedTuple

import gymnasium as gym
import numpy as np
import torch as th
from torch.nn.utils import vector_to_parameters

from ...envs import EnvMaker
from ...episodes import greedy, run_episode

__all__ = ["EnvMaker", "Transitions", "PolicyRunner", "make_env_fn", "actor_copy"]


# ----------------------------------------------------------------------------- environments
def make_env_fn(env_fn: str | Callable[[], gym.Env], env_kwargs: dict | None = None) -> Callable[[], gym.Env]:
    """A zero-argument env factory from a gym env id and its kwargs (an :class:`EnvMaker`), an
    :class:`EnvMaker` (a lesson's ``env_maker(...)``; ``env_kwargs`` go on top of its own), or a
    callable, which is returned as it is."""
    if isinstance(env_fn, str):
        return EnvMaker(env_fn, dict(env_kwargs or {}))
    if isinstance(env_fn, EnvMaker):
        return EnvMaker(env_fn.env_id, {**env_fn.kwargs, **(env_kwargs or {})}) if env_kwargs else env_fn
    if isinstance(env_fn, gym.Env):
        raise TypeError(
            "Pass a zero-argument callable that makes the env (or its gym id), not an env instance: "
            "each evaluation worker builds its own env."
        )
    if not callable(env_fn):
        raise TypeError(f"env_fn must be a gym env id or a zero-argument callable, got {type(env_fn).__name__}.")
    if env_kwargs:
        raise ValueError("env_kwargs go with an env id or an EnvMaker; bind them into your callable instead (functools.partial).")
    return env_fn


def _serialise_env_fn(env_fn, backend: str) -> bytes:
    """``env_fn`` as bytes for the workers, by value where needed (cloudpickle, a gymnasium
    dependency): lambdas and functions defined in a notebook or script travel too."""
    import cloudpickle

    try:
        return cloudpickle.dumps(env_fn)
    except Exception as exc:  # open handles, locks, ...
        raise ValueError(
            f"The {backend!r} backend sends the env factory to its workers, but it cannot be pickled ({exc}). "
            "Pass a gym env id string (with env_kwargs), functools.partial(gym.make, 'Id-v0', ...), or a "
            "function that builds everything it needs when called; or use parallel_backend='none'."
        ) from exc


# ----------------------------------------------------------------------------- episodes
class Transitions(NamedTuple):
    """The transitions of one individual's episodes, stacked over steps (T of them).

    ``actions`` are in env units, as the env received them (the trainer rescales them to the
    policy's [-1, 1] scale for the replay buffer, as SB3 does). ``truncated`` is true on the last
    step of an episode cut by a time limit (the env's or ``max_steps``) without terminating.
    """

    observations: np.ndarray  # (T, *obs_shape)
    actions: np.ndarray  # (T, *action_shape)
    rewards: np.ndarray  # (T,)
    next_observations: np.ndarray  # (T, *obs_shape)
    terminated: np.ndarray  # (T,) bool
    truncated: np.ndarray  # (T,) bool

    @property
    def steps(self) -> int:
        return int(self.rewards.shape[0])


def actor_copy(actor: th.nn.Module) -> th.nn.Module:
    """A CPU copy of an SB3 actor for evaluation, without its optimiser.

    The optimiser carries the course's gradient-threshold hooks (local functions that cannot be
    pickled) and is not needed to act.
    """
    optimizer = actor.__dict__.pop("optimizer", None)
    try:
        clone = copy.deepcopy(actor)
    finally:
        if optimizer is not None:
            actor.optimizer = optimizer
    clone = clone.to("cpu")
    clone.set_training_mode(False)
    for p in clone.parameters():
        p.requires_grad_(False)
    return clone


def _actor_bytes(actor: th.nn.Module) -> bytes:
    buf = io.BytesIO()
    th.save(actor, buf)
    return buf.getvalue()


def _actor_from_bytes(blob: bytes) -> th.nn.Module:
    return th.load(io.BytesIO(blob), weights_only=False)


class PolicyRunner:
    """One env and one actor copy: runs greedy episodes of given parameter vectors."""

    def __init__(self, env_fn: Callable[[], gym.Env], actor: th.nn.Module, max_steps: int):
        self.env = env_fn()
        self.actor = actor
        self.max_steps = int(max_steps)

    @th.no_grad()
    def run(self, params: np.ndarray, seeds: Sequence[int]) -> tuple[list[float], Transitions]:
        vector_to_parameters(th.as_tensor(np.asarray(params), dtype=th.float32), self.actor.parameters())
        # BasePolicy.predict: the same path (and numbers) as agent.predict(obs, deterministic=True)
        act = greedy(self.actor)
        obs_l, act_l, rew_l, next_l, term_l, trunc_l, returns = [], [], [], [], [], [], []
        for seed in seeds:
            ep = run_episode(act, self.env, seed=int(seed), max_steps=self.max_steps, record=("obs", "action", "reward"))
            obs_l += [np.array(o) for o in ep.observations[:-1]]
            next_l += [np.array(o) for o in ep.observations[1:]]
            act_l += [np.array(a) for a in ep.actions]
            rew_l += [float(r) for r in ep.rewards]
            # only an episode's last step can end it: terminated, or truncated (by the env or max_steps)
            term_l += [False] * (ep.steps - 1) + [ep.terminated] if ep.steps else []
            trunc_l += [False] * (ep.steps - 1) + [ep.truncated] if ep.steps else []
            returns.append(ep.total_reward)
        obs_shape = self.env.observation_space.shape
        act_shape = self.env.action_space.shape
        transitions = Transitions(
            np.asarray(obs_l, dtype=np.float32).reshape(-1, *obs_shape),
            np.asarray(act_l, dtype=np.float32).reshape(-1, *act_shape),
            np.asarray(rew_l, dtype=np.float64),
            np.asarray(next_l, dtype=np.float32).reshape(-1, *obs_shape),
            np.asarray(term_l, dtype=bool),
            np.asarray(trunc_l, dtype=bool),
        )
        return returns, transitions

    def close(self):
        self.env.close()
