"""What a resumed run puts back to continue as the uninterrupted run would have: an SB3 agent's
training state (:func:`save_agent_state`, :func:`restore_agent`: networks, optimisers, extra
tensors and counters, in a file ``torch.load(weights_only=True)`` reads), the random generators
training draws from (:func:`rng_state`, :func:`set_rng_state`) and how the env's current episode
began (:class:`ReplayableReset`)."""

from __future__ import annotations

import copy
import pathlib
import random

import gymnasium as gym
import numpy as np
import torch as th

from .checkpoint_data import load_replay_buffer
from .checkpoint_files import CheckpointError, unreadable
from .sb3_internals import extra_torch_variables, set_update_counters, update_counters


# ----------------------------------------------------------------------------- the agent
def _optimizers(agent) -> dict[str, th.optim.Optimizer]:
    found = {}
    for name in ("actor", "critic"):
        opt = getattr(getattr(agent, name, None), "optimizer", None)
        if opt is not None:
            found[f"{name}.optimizer"] = opt
    if getattr(agent, "ent_coef_optimizer", None) is not None:  # SAC with a learnt entropy coefficient
        found["ent_coef_optimizer"] = agent.ent_coef_optimizer
    return found


def save_agent_state(agent, path) -> None:
    """Write what training needs of ``agent`` to ``path`` with ``torch.save``: the state dicts
    SB3 saves (policy, optimisers: ``agent.get_parameters()``), its extra tensors (SAC's
    entropy coefficient), its counters and its policy's class name; nothing that
    ``torch.load(weights_only=True)`` cannot read."""
    record = {
        "policy_class": type(agent.policy).__name__,
        "parameters": agent.get_parameters(),
        "variables": {name: _getattr_path(agent, name).detach().clone() for name in extra_torch_variables(agent)},
        "counters": {"num_timesteps": int(agent.num_timesteps), **update_counters(agent)},
    }
    th.save(record, path)


def _getattr_path(obj, dotted: str):
    for part in dotted.split("."):
        obj = getattr(obj, part)
    return obj


def restore_agent(agent, path, replay_buffer=None):
    """Put the training state that :func:`save_agent_state` wrote at ``path`` back into
    ``agent`` itself.

    Restored: the policy's networks (actor, critics and their targets), the optimisers' states,
    SAC's entropy coefficient, SB3's counters (``num_timesteps``, the update and episode counts,
    from which ``learn(reset_num_timesteps=False)`` continues) and, given ``replay_buffer`` (a
    file of :func:`save_replay_buffer`), the replay buffer. Kept: everything the agent was built
    with, its optimisers included, so their learning rates, L2 factors and the course's
    gradient-threshold and learning-rate hooks stay as configured. The agent's env is left as it
    is: ``agent.set_env(env)`` starts a fresh episode.

    The file is read with ``torch.load(weights_only=True)``, which runs no code. Raises
    :class:`CheckpointError` when the file cannot be read or holds another kind of agent.
    Returns ``agent``.
    """
    path = pathlib.Path(path)
    if not path.is_file():
        raise CheckpointError(f"No agent file at {path}.")
    try:
        record = th.load(path, map_location=agent.device, weights_only=True)
        params, variables, counters = record["parameters"], record["variables"], record["counters"]
    except Exception as exc:  # a truncated file, a file of another kind: several kinds of error
        raise unreadable(path.parent, exc) from exc
    if record.get("policy_class") != type(agent.policy).__name__:
        raise CheckpointError(
            f"{path} holds an agent with a {record.get('policy_class')} policy, not this agent's {type(agent.policy).__name__}."
        )
    optimizers = _optimizers(agent)
    kept = {name: [{k: v for k, v in g.items() if k != "params"} for g in opt.param_groups] for name, opt in optimizers.items()}
    try:
        agent.set_parameters(params, exact_match=True, device=agent.device)
    except (ValueError, RuntimeError, KeyError) as exc:
        raise CheckpointError(f"{path} holds another agent than this one ({exc}).") from exc
    for name, opt in optimizers.items():  # the agent's own rates, not the saved ones
        for group, settings in zip(opt.param_groups, kept[name], strict=True):
            group.update(settings)
    with th.no_grad():  # tensors that are no module's parameters (SAC's log_ent_coef): set_parameters leaves them
        for name, value in variables.items():
            _getattr_path(agent, name).copy_(value)
    agent.num_timesteps = int(counters["num_timesteps"])
    # SB3's update and episode counts, which it offers no setter for (see sb3_internals): the
    # update count decides on which updates TD3 also trains the actor (policy_delay)
    set_update_counters(agent, counters["n_updates"], counters["episode_num"])
    if replay_buffer is not None:
        replay_buffer = pathlib.Path(replay_buffer)
        if getattr(agent, "replay_buffer", None) is None:
            raise CheckpointError(f"{replay_buffer} is a replay buffer, and this agent has none.")
        try:
            load_replay_buffer(agent.replay_buffer, replay_buffer)
        except Exception as exc:
            raise unreadable(replay_buffer.parent, exc) from exc
    return agent


# ----------------------------------------------------------------------------- random generators
def rng_state(agent) -> dict:
    """The random generators training draws from: Python's, NumPy's and torch's global ones
    (replay sampling, exploration and target noise) and the agent's action space (the random
    actions before ``learning_starts``)."""
    state = {
        "python": random.getstate(),
        "numpy": np.random.get_state(),
        "torch": th.get_rng_state(),
        "action_space": copy.deepcopy(agent.action_space.np_random.bit_generator.state),
    }
    if th.cuda.is_available() and agent.device.type == "cuda":
        state["cuda"] = th.cuda.get_rng_state_all()
    return state


def set_rng_state(agent, state: dict) -> None:
    """Put back generators saved by :func:`rng_state` (a key that is missing is left alone)."""
    if "python" in state:
        random.setstate(state["python"])
    if "numpy" in state:
        np.random.set_state(state["numpy"])
    if "torch" in state:
        th.set_rng_state(state["torch"])
    if "action_space" in state:
        agent.action_space.np_random.bit_generator.state = state["action_space"]
    if "cuda" in state and th.cuda.is_available():
        th.cuda.set_rng_state_all(state["cuda"])


# ----------------------------------------------------------------------------- the env
class ReplayableReset(gym.Wrapper):
    """Remembers how the current episode began, so that a resumed run can begin it again.

    Before each reset it keeps the env's random generator state (``np_random``), the seed and
    the options; :meth:`episode_start` returns them and :meth:`replay_start` makes the next
    reset start from them. An env whose reset depends only on its generator, its seed and its
    options (Gymnasium's and the course's envs) then starts the same episode: a run resumed from
    a checkpoint taken between two episodes continues as the uninterrupted run did.
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        self._start: dict | None = None
        self._pending: dict | None = None

    def reset(self, *, seed=None, options=None):
        if self._pending is not None:
            start, self._pending = self._pending, None
            seed, options = start["seed"], start["options"]
            if start["rng"] is not None:
                self.np_random.bit_generator.state = start["rng"]
        rng = None if seed is not None else copy.deepcopy(self.np_random.bit_generator.state)
        self._start = {"rng": rng, "seed": seed, "options": copy.deepcopy(options)}
        return self.env.reset(seed=seed, options=options)

    def episode_start(self) -> dict | None:
        """How the current episode began (``None`` before the first reset)."""
        return copy.deepcopy(self._start)

    def replay_start(self, start: dict | None) -> None:
        """Begin the next episode as ``start`` (from :meth:`episode_start`) says."""
        self._pending = copy.deepcopy(start) if start is not None else None
