"""The course's one episode loop: reset an env, act until the episode ends, record what is asked.

:func:`run_episode` is what the lessons' ``simulate`` functions, the walking push test, the
training Evaluator's greedy returns and the evolution strategy's population workers run. It
imports nothing of the lessons or the training code (and no torch): an agent enters as a
function ``act(obs) -> action``, e.g. :func:`greedy` of an SB3 agent or policy.
"""

from __future__ import annotations

from collections.abc import Callable, Collection
from dataclasses import dataclass, field
from typing import Any

__all__ = ["Episode", "RECORDABLE", "greedy", "run_episode"]

#: What :func:`run_episode` can record: ``obs`` and ``info`` once per state (the reset's first),
#: ``action`` and ``reward`` once per step.
RECORDABLE = ("obs", "action", "reward", "info")


def greedy(agent) -> Callable[[Any], Any]:
    """``act(obs)``: the greedy action of ``agent`` (anything with SB3's ``predict``: an SB3 model,
    its policy or actor), ``agent.predict(obs, deterministic=True)[0]``."""
    return lambda obs: agent.predict(obs, deterministic=True)[0]


@dataclass
class Episode:
    """What :func:`run_episode` returns.

    ``total_reward``: the rewards summed in step order, ``total += float(reward)`` from ``0.0``;
    ``steps``: the number of ``env.step`` calls; ``terminated``: the env ended the episode;
    ``truncated``: it was cut without terminating, by the env (its time limit) or by
    ``max_steps``; ``obs`` and ``info``: the last state's (the reset's if no step ran).

    The lists hold what ``record`` asked for, as the env returned it (no copies), and are empty
    otherwise: ``observations`` and ``infos`` one entry per state (``steps + 1``, the reset's
    first), ``actions`` (as passed to ``env.step``) and ``rewards`` one entry per step.
    """

    total_reward: float
    steps: int
    terminated: bool
    truncated: bool
    obs: Any
    info: dict
    observations: list = field(default_factory=list)
    actions: list = field(default_factory=list)
    rewards: list = field(default_factory=list)
    infos: list = field(default_factory=list)


def run_episode(
    act: Callable[[Any], Any],
    env,
    seed: int | None = None,
    max_steps: int | None = None,
    options: dict | None = None,
    on_step: Callable[[int, Any, dict], None] | None = None,
    record: Collection[str] = (),
) -> Episode:
    """Run one episode of ``env`` with the actions of ``act(obs)``.

    The env is reset once, ``env.reset(seed=seed)`` (``env.reset(seed=seed, options=options)``
    when ``options`` is given), then stepped with ``act``'s action for the current observation
    until it terminates or truncates, or ``max_steps`` steps have run (no limit when ``None``;
    ``0`` or less runs no step and counts as truncated). ``act`` is called exactly once before each step;
    any randomness it draws (an action noise) is drawn in step order.

    ``on_step(step, obs, info)`` is called once per state: after the reset (``step`` 0) and
    after each step (``step`` 1, 2, ...), before the next action is chosen; it is where per-step
    work goes that is not acting (applying a push force for the next step, recording the
    simulator's state). ``record``: names from :data:`RECORDABLE` (see :class:`Episode`).
    """
    unknown = set(record) - set(RECORDABLE)
    if unknown:
        raise ValueError(f"cannot record {sorted(unknown)}; choose from {RECORDABLE}.")
    keep_obs, keep_action, keep_reward, keep_info = (name in record for name in RECORDABLE)
    obs, info = env.reset(seed=seed) if options is None else env.reset(seed=seed, options=options)
    episode = Episode(0.0, 0, False, False, obs, info)
    if keep_obs:
        episode.observations.append(obs)
    if keep_info:
        episode.infos.append(info)
    if on_step is not None:
        on_step(0, obs, info)
    total = 0.0
    terminated = truncated = False
    steps = 0
    while not (terminated or truncated):
        if max_steps is not None and steps >= max_steps:
            truncated = True
            break
        action = act(obs)
        obs, reward, terminated, truncated, info = env.step(action)
        steps += 1
        total += float(reward)
        if keep_obs:
            episode.observations.append(obs)
        if keep_action:
            episode.actions.append(action)
        if keep_reward:
            episode.rewards.append(reward)
        if keep_info:
            episode.infos.append(info)
        if on_step is not None:
            on_step(steps, obs, info)
    episode.total_reward, episode.steps, episode.obs, episode.info = total, steps, obs, info
    episode.terminated = bool(terminated)
    episode.truncated = bool(truncated) and not episode.terminated
    return episode
