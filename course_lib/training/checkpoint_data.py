"""Checkpoint data without pickles: nested numbers, strings, arrays and tensors as one ``.npz``
file (:func:`save_tree`, :func:`load_tree`) and the filled part of an SB3 replay buffer
(:func:`save_replay_buffer`, :func:`load_replay_buffer`), both read with ``allow_pickle=False``."""

from __future__ import annotations

import json

import numpy as np
import torch as th


def _encode(value, arrays: dict):
    if isinstance(value, th.Tensor):
        key = f"a{len(arrays)}"
        arrays[key] = value.detach().cpu().numpy()
        return {"__tensor__": key}
    if isinstance(value, np.ndarray):
        if value.dtype == object:
            raise TypeError("an array of Python objects cannot be stored without pickling")
        key = f"a{len(arrays)}"
        arrays[key] = value
        return {"__ndarray__": key}
    if isinstance(value, np.generic):
        return _encode(value.item(), arrays)
    if isinstance(value, tuple):
        return {"__tuple__": [_encode(v, arrays) for v in value]}
    if isinstance(value, list):
        return [_encode(v, arrays) for v in value]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise TypeError(f"dict keys must be strings to be stored, got {sorted(map(repr, value))}")
        return {"__dict__": {k: _encode(v, arrays) for k, v in value.items()}}
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    raise TypeError(f"{type(value).__name__} cannot be stored in a checkpoint (only numbers, strings, lists, dicts, arrays)")


def _decode(value, arrays):
    if isinstance(value, list):
        return [_decode(v, arrays) for v in value]
    if isinstance(value, dict):
        if "__tensor__" in value:
            return th.from_numpy(np.array(arrays[value["__tensor__"]]))
        if "__ndarray__" in value:
            return np.array(arrays[value["__ndarray__"]])
        if "__tuple__" in value:
            return tuple(_decode(v, arrays) for v in value["__tuple__"])
        if "__dict__" in value:
            return {k: _decode(v, arrays) for k, v in value["__dict__"].items()}
        raise ValueError(f"unknown entry {sorted(value)}")
    return value


def save_tree(path, tree) -> None:
    """Write ``tree`` (nested dicts with string keys, lists, tuples, numbers, strings, None,
    NumPy arrays and torch tensors) to ``path`` as an ``.npz`` file: the arrays as arrays, the
    structure as JSON. :func:`load_tree` reads it back without unpickling anything."""
    arrays: dict[str, np.ndarray] = {}
    structure = json.dumps(_encode(tree, arrays))
    with open(path, "wb") as f:
        np.savez(f, __tree__=np.array(structure), **arrays)


def load_tree(path):
    """What :func:`save_tree` wrote (arrays come back as NumPy arrays, tensors as tensors)."""
    with np.load(path, allow_pickle=False) as data:
        arrays = {k: data[k] for k in data.files}
    return _decode(json.loads(str(arrays.pop("__tree__"))), arrays)


#: The arrays of SB3's ``ReplayBuffer`` that a checkpoint keeps (``next_observations`` only
#: without ``optimize_memory_usage``).
_BUFFER_ARRAYS = ("observations", "next_observations", "actions", "rewards", "dones", "timeouts")


def save_replay_buffer(buffer, path) -> None:
    """Write the filled part of an SB3 ``ReplayBuffer`` (all of it once it has wrapped around)
    to ``path`` as ``.npz``, with its position."""
    from stable_baselines3.common.buffers import ReplayBuffer

    if type(buffer) is not ReplayBuffer:
        raise TypeError(f"Only SB3's ReplayBuffer is checkpointed, not {type(buffer).__name__}.")
    n = buffer.buffer_size if buffer.full else buffer.pos
    arrays = {k: getattr(buffer, k)[:n] for k in _BUFFER_ARRAYS if getattr(buffer, k, None) is not None}
    meta = np.array([buffer.pos, int(buffer.full), buffer.buffer_size, buffer.n_envs], dtype=np.int64)
    with open(path, "wb") as f:
        np.savez(f, meta=meta, **arrays)


def load_replay_buffer(buffer, path) -> None:
    """Put what :func:`save_replay_buffer` wrote back into ``buffer`` (an agent's own buffer,
    built with the same size, spaces and number of envs); ``ValueError`` if it does not fit."""
    with np.load(path, allow_pickle=False) as data:
        pos, full, size, n_envs = (int(v) for v in data["meta"])
        if (size, n_envs) != (buffer.buffer_size, buffer.n_envs):
            raise ValueError(
                f"the saved buffer holds {size} x {n_envs} transitions; this agent's holds {buffer.buffer_size} x {buffer.n_envs}"
            )
        for key in _BUFFER_ARRAYS:
            target = getattr(buffer, key, None)
            if target is None:
                continue
            if key not in data.files:
                raise ValueError(f"the saved buffer has no {key!r}")
            saved = data[key]
            if saved.shape[1:] != target.shape[1:] or saved.dtype != target.dtype:
                raise ValueError(
                    f"the saved {key} are {saved.dtype} {saved.shape[1:]}, this buffer's {target.dtype} {target.shape[1:]}"
                )
            target[: len(saved)] = saved
    buffer.pos, buffer.full = pos, bool(full)
