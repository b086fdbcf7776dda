"""The problem the evolution strategy searches: the actor parameters of an SB3 TD3 agent.

An individual is one flat float32 vector of the actor's parameters, in the order of
``torch.nn.utils.parameters_to_vector(agent.actor.parameters())``. Here: moving vectors in and
out of the actor, the initial variance (weights and biases apart), the reset seeds of each
generation's episodes, the evaluation transitions into the shared replay buffer, and CEM-RL's
gradient steps on half of a population. The workers that run the episodes are in
:mod:`course_lib.training.es_rl.workers`.
"""

from __future__ import annotations

import contextlib

import numpy as np
import torch as th
from torch.nn.utils import parameters_to_vector, vector_to_parameters

__all__ = [
    "actor_vector",
    "bias_mask",
    "episode_seeds",
    "improve_half",
    "initial_variance",
    "load_actor_vector",
    "num_parameters",
    "store_transitions",
    "acting_with",
]


def num_parameters(module: th.nn.Module) -> int:
    return int(sum(p.numel() for p in module.parameters()))


def actor_vector(agent) -> np.ndarray:
    """The agent's actor parameters as one float32 vector."""
    return parameters_to_vector(agent.actor.parameters()).detach().cpu().numpy().astype(np.float32)


def load_actor_vector(agent, vector) -> None:
    """Write a parameter vector into ``agent.actor`` (what ``agent.predict`` uses)."""
    vector = np.asarray(vector, dtype=np.float32)
    n = num_parameters(agent.actor)
    if vector.shape != (n,):
        raise ValueError(f"Expected {n} actor parameters, got shape {vector.shape}.")
    with th.no_grad():
        vector_to_parameters(th.tensor(vector, device=agent.device), agent.actor.parameters())


@contextlib.contextmanager
def acting_with(agent, vector):
    """Inside the block ``agent.actor`` holds ``vector`` (in evaluation mode); its own
    parameters are put back afterwards."""
    own = actor_vector(agent)
    load_actor_vector(agent, vector)
    agent.policy.set_training_mode(False)
    try:
        yield agent
    finally:
        load_actor_vector(agent, own)


def bias_mask(module: th.nn.Module) -> np.ndarray:
    """For each entry of ``parameters_to_vector(module.parameters())``: is it a bias?"""
    parts = [np.full(p.numel(), name.rsplit(".", 1)[-1] == "bias") for name, p in module.named_parameters()]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=bool)


def initial_variance(module: th.nn.Module, std: float, std_bias: float) -> np.ndarray:
    """The initial diagonal variance: ``std**2`` for weights, ``std_bias**2`` for biases."""
    return np.where(bias_mask(module), float(std_bias) ** 2, float(std) ** 2)


def episode_seeds(base_seed: int, generation: int, n: int, episodes: int, common: bool = False) -> np.ndarray:
    """Reset seeds of generation ``generation`` (0-based): row ``i`` for individual ``i``, one
    per episode. ``common``: every row is the first row (all individuals on the same resets)."""
    ss = np.random.SeedSequence([int(base_seed), 2, int(generation)])
    seeds = ss.generate_state(n * episodes, dtype=np.uint32).astype(np.int64).reshape(n, episodes)
    return np.repeat(seeds[:1], n, axis=0) if common else seeds


def store_transitions(agent, results) -> tuple[int, int]:
    """Every evaluation transition into the agent's replay buffer, as SB3 stores its own steps;
    returns ``(steps, episodes)``.

    ``results`` is what an evaluator returns: one ``(returns, Transitions)`` per individual.
    """
    rb = agent.replay_buffer
    steps = episodes = 0
    for returns, tr in results:
        episodes += len(returns)
        # the buffer holds actions on the policy's [-1, 1] scale (SB3 stores scale_action(action))
        actions = agent.policy.scale_action(tr.actions)
        dones = tr.terminated | tr.truncated
        for t in range(tr.steps):
            # a time-limit cut is stored as done with TimeLimit.truncated, so that TD3 bootstraps it
            rb.add(
                tr.observations[t : t + 1],
                tr.next_observations[t : t + 1],
                actions[t : t + 1],
                tr.rewards[t : t + 1],
                dones[t : t + 1],
                [{"TimeLimit.truncated": bool(tr.truncated[t])}],
            )
        steps += tr.steps
    return steps, episodes


def improve_half(agent, population: np.ndarray, steps: int) -> np.ndarray:
    """CEM-RL's step: the first half of ``population`` (rows: actor parameter vectors), each
    after ``steps`` gradient steps of TD3's actor loss ``-Q1(s, actor(s))`` on mini-batches of
    the shared buffer, with a fresh Adam optimiser each. The agent's own actor parameters are
    put back. Returns the population unchanged while the buffer holds too little to learn."""
    batch = int(agent.batch_size)
    if agent.replay_buffer.size() < max(batch, int(agent.learning_starts)):
        return population
    own = actor_vector(agent)
    lr = float(agent.actor.optimizer.param_groups[0]["lr"])
    out = population.copy()
    agent.policy.set_training_mode(True)
    try:
        for i in range(len(population) // 2):
            load_actor_vector(agent, population[i])
            optimiser = th.optim.Adam(agent.actor.parameters(), lr=lr)
            for _ in range(int(steps)):
                data = agent.replay_buffer.sample(batch)
                loss = -agent.critic.q1_forward(data.observations, agent.actor(data.observations)).mean()
                optimiser.zero_grad()
                loss.backward()
                optimiser.step()
            out[i] = actor_vector(agent)
    finally:
        agent.critic.optimizer.zero_grad()  # the actor loss left gradients on the critic
        agent.policy.set_training_mode(False)
        load_actor_vector(agent, own)
    return out
