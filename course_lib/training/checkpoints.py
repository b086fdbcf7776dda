"""Checkpoints of both training loops: one atomic writer, one way to put an agent back.

A checkpoint is a folder of files written by :func:`write_checkpoint`: each file is written
into ``<folder>/tmp`` first and then moved into place, the *marker* file (the loop's state)
last, so that a checkpoint without its marker is never read. :func:`restore_agent` loads what
``agent.save`` wrote into an existing agent through SB3's own API, keeping the agent's
optimisers (their learning rates and the course's gradient hooks); :func:`rng_state` and
:func:`set_rng_state` carry the random generators across, and :class:`ReplayableReset` lets a
resumed run start its next episode exactly where the interrupted one would have.
"""

from __future__ import annotations

import copy
import pathlib
import random
import shutil
from collections.abc import Callable, Mapping

import gymnasium as gym
import numpy as np
import torch as th

__all__ = [
    "CHECKPOINT_FILES",
    "CheckpointError",
    "ReplayableReset",
    "checkpoint_exists",
    "restore_agent",
    "rng_state",
    "set_rng_state",
    "write_checkpoint",
]

#: Files of a checkpoint of :func:`~course_lib.training.train` (``state.json`` is the marker).
CHECKPOINT_FILES = {
    "agent": "agent.zip",
    "buffer": "replay_buffer.pkl",
    "result": "result.json",
    "rng": "rng_state.pkl",
    "state": "state.json",
}


class CheckpointError(RuntimeError):
    """A checkpoint to resume from is missing a piece or cannot be read."""


def unreadable(directory, exc: BaseException) -> CheckpointError:
    """The error for a checkpoint that cannot be read, saying what to do about it."""
    return CheckpointError(
        f"The checkpoint in {directory} cannot be read ({type(exc).__name__}: {exc}). It was probably cut short "
        "when training was interrupted while writing it. Delete the folder to train afresh, or train without "
        "--resume into another --run-dir."
    )


def checkpoint_exists(checkpoint_dir, marker: str = CHECKPOINT_FILES["state"]) -> bool:
    """Does ``checkpoint_dir`` hold a complete checkpoint (its marker file)?"""
    return checkpoint_dir is not None and (pathlib.Path(checkpoint_dir) / marker).is_file()


def write_checkpoint(directory, files: Mapping[str, Callable[[pathlib.Path], object]], marker: str) -> pathlib.Path:
    """Write a checkpoint: ``files`` maps each file name to a function that writes that file at
    the path it is given; ``marker`` (one of the names) is moved into place last.

    The marker of the previous checkpoint is removed before any of its files is replaced, so a
    crash while the files are moved leaves no marker (nothing to resume, rather than a mix of two
    checkpoints). Returns ``directory``.
    """
    if marker not in files:
        raise ValueError(f"The marker {marker!r} is not one of the files {sorted(files)}.")
    d = pathlib.Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / "tmp"
    if tmp.exists():  # left behind by a write that was interrupted
        shutil.rmtree(tmp)
    tmp.mkdir()
    written = []
    for name, write in files.items():
        write(tmp / name)
        if (tmp / name).exists():  # a writer may have nothing to write (no replay buffer, say)
            written.append(name)
    if marker not in written:
        raise RuntimeError(f"The checkpoint's marker {marker!r} was not written.")
    (d / marker).unlink(missing_ok=True)
    for name in written:
        if name != marker:
            (tmp / name).replace(d / name)
    (tmp / marker).replace(d / marker)
    tmp.rmdir()
    return d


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


def restore_agent(agent, path, replay_buffer=None):
    """Put the training state that ``agent.save(path)`` wrote back into ``agent`` itself.

    Restored: the policy's networks (actor, critics and their targets), the optimisers' states,
    SAC's entropy coefficient, SB3's counters (``num_timesteps``, the update and episode counts,
    from which ``learn(reset_num_timesteps=False)`` continues) and, given ``replay_buffer`` (a
    file of ``save_replay_buffer``), the replay buffer. Kept: everything the agent was built
    with, its optimisers included, so their learning rates, L2 factors and the course's
    gradient-threshold and learning-rate hooks stay as configured. The agent's env is left as it
    is: ``agent.set_env(env)`` starts a fresh episode.

    Raises :class:`CheckpointError` when the file cannot be read or holds another kind of agent.
    Returns ``agent``.
    """
    from stable_baselines3.common.save_util import load_from_zip_file

    path = pathlib.Path(path)
    if not path.is_file():
        raise CheckpointError(f"No agent file at {path}.")
    try:
        data, params, variables = load_from_zip_file(path, device=agent.device)
    except Exception as exc:  # a truncated zip, a file that is not an SB3 save: several kinds
        raise unreadable(path.parent, exc) from exc
    saved_policy = (data or {}).get("policy_class")
    if saved_policy is not None and saved_policy is not type(agent.policy):
        raise CheckpointError(
            f"{path} holds an agent with a {getattr(saved_policy, '__name__', saved_policy)} policy, "
            f"not this agent's {type(agent.policy).__name__}."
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
        for name, value in (variables or {}).items():
            target = agent
            for part in name.split("."):
                target = getattr(target, part)
            target.copy_(value)
    if data is not None:
        agent.num_timesteps = int(data.get("num_timesteps", 0))
        # SB3 keeps its update and episode counts in private attributes and offers no setter; this
        # is the one place that writes them. The update count decides on which updates TD3 also
        # trains the actor (policy_delay), so a resumed run needs it to continue as it would have.
        agent._n_updates = int(data.get("_n_updates", 0))
        agent._episode_num = int(data.get("_episode_num", 0))
    if replay_buffer is not None:
        replay_buffer = pathlib.Path(replay_buffer)
        try:
            agent.load_replay_buffer(replay_buffer)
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
