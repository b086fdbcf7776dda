"""The course's update at two torch threads, for ``updates.py``: its time (:func:`two_threads`)
and whether it computes the same numbers as at one thread (:func:`thread_check`).

Torch runs an update's matrix products in MKL, which may split a product's sums between its
threads where the product's shape favours it (for these networks: a small dimension, such as a
weight gradient of a layer with 6 inputs), and then adds the parts in another order than one
thread does: the last bits of some results change, and with them every update after. Whether a
lesson's update is hit depends on its layer shapes and on MKL's choices for the CPU, so
:func:`thread_check` measures it: the same ``updates`` updates from the same state and the same
random draws, once at each thread count, every parameter compared exactly.
"""

from __future__ import annotations

import copy
import time

import numpy as np
import torch

from course_lib.torch_setup import torch_threads

__all__ = ["ThreadCheck", "snapshot", "restore", "thread_check", "two_threads"]


def snapshot(agent) -> dict:
    """What an update changes in ``agent``: the policy's parameters, the optimisers' states and
    SAC's entropy coefficient. (SB3's update counter, which times TD3's delayed actor steps,
    moves on; :func:`thread_check` runs whole rounds of the delay, so each run starts at the
    same point of it.)"""
    state = {
        "policy": copy.deepcopy(agent.policy.state_dict()),
        "optimizers": [copy.deepcopy(opt.state_dict()) for opt in _optimizers(agent)],
    }
    if getattr(agent, "log_ent_coef", None) is not None:
        state["log_ent_coef"] = agent.log_ent_coef.detach().clone()
    return state


def restore(agent, state: dict) -> None:
    """Put ``agent`` back to a :func:`snapshot`."""
    agent.policy.load_state_dict(state["policy"])
    for opt, saved in zip(_optimizers(agent), state["optimizers"], strict=True):
        opt.load_state_dict(copy.deepcopy(saved))
    if "log_ent_coef" in state:
        with torch.no_grad():
            agent.log_ent_coef.copy_(state["log_ent_coef"])


def _optimizers(agent) -> list[torch.optim.Optimizer]:
    opts = [agent.actor.optimizer, agent.critic.optimizer]
    if getattr(agent, "ent_coef_optimizer", None) is not None:
        opts.append(agent.ent_coef_optimizer)
    return opts


class ThreadCheck:
    """The outcome of :func:`thread_check`: ``same`` (every parameter equal to the bit after
    the updates), ``max_difference`` (the largest absolute difference of a parameter) and
    ``repeatable`` (two runs at one thread agreed, so the comparison is meaningful)."""

    def __init__(self, same: bool, max_difference: float, repeatable: bool, updates: int):
        self.same, self.max_difference, self.repeatable, self.updates = same, max_difference, repeatable, updates

    def __str__(self) -> str:
        if not self.repeatable:
            return "not repeatable"
        return "yes" if self.same else f"no ({self.max_difference:.1e})"


def _updated(agent, state: dict, threads: int, updates: int) -> dict[str, torch.Tensor]:
    restore(agent, state)
    with torch_threads(threads):
        torch.manual_seed(1)  # target-policy noise, SAC's samples
        np.random.seed(1)  # the replay buffer's batches
        agent.train(gradient_steps=updates, batch_size=int(agent.batch_size))
    return {name: value.detach().clone() for name, value in agent.policy.state_dict().items()}


def thread_check(agent, updates: int = 50) -> ThreadCheck:
    """Do ``updates`` updates (rounded up to whole rounds of TD3's ``policy_delay``) compute the
    same parameters at two threads as at one? ``agent``'s networks are left as they were."""
    delay = int(getattr(agent, "policy_delay", 1))
    updates = -(-int(updates) // delay) * delay
    state = snapshot(agent)
    try:
        one = _updated(agent, state, 1, updates)
        again = _updated(agent, state, 1, updates)
        two = _updated(agent, state, 2, updates)
    finally:
        restore(agent, state)
    repeatable = all(torch.equal(one[k], again[k]) for k in one)
    floats = [k for k in one if one[k].is_floating_point()]
    difference = max(float((one[k] - two[k]).abs().max()) for k in floats)
    return ThreadCheck(all(torch.equal(one[k], two[k]) for k in one), difference, repeatable, updates)


def two_threads(fn) -> float:
    """Wall time (s) of ``fn()`` run at two torch threads (the thread count put back after)."""
    with torch_threads(2):
        start = time.perf_counter()
        fn()
        return time.perf_counter() - start
