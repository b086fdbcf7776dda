"""Checkpoints of both training loops: one atomic writer, formats that cannot run code when
read, a record that says when a file is damaged, and run folders that are never overwritten
without being asked.

A checkpoint is a folder of files written by :func:`write_checkpoint`: each file is written
into ``<folder>/tmp`` first and then moved into place, the *marker* (a JSON file with the loop's
state and each file's size and sha256) last, so that a checkpoint without its marker is never
read. :func:`read_checkpoint` reads the marker back and refuses a checkpoint one of whose files is
missing or changed. Nothing in a checkpoint is a pickle: the agent's networks and optimisers are
torch tensors read with ``weights_only=True`` (:func:`save_agent_state`, :func:`restore_agent`),
the replay buffer's filled part and the random generators are ``.npz`` arrays read with
``allow_pickle=False`` (:func:`save_replay_buffer`, :func:`save_tree`), the history is JSON.
:func:`prepare_run_dir` is asked before training: a new run refuses a folder that holds a run,
and a folder that cannot be written is found then, not after training. :func:`save_final`
writes a finished run's agent where it can when its folder cannot be written.
:class:`ReplayableReset` lets a resumed run start its next episode exactly where the
interrupted one would have.

The parts live in :mod:`~course_lib.training.checkpoint_files` (the layout, its writer and
reader, the errors), :mod:`~course_lib.training.checkpoint_data` (the pickle-free formats),
:mod:`~course_lib.training.resume_state` (the agent, the generators, the episode's start) and
:mod:`~course_lib.training.run_folders` (run folders, the final agent); all are importable from
here.
"""

from __future__ import annotations

from .checkpoint_data import load_replay_buffer, load_tree, save_replay_buffer, save_tree
from .checkpoint_files import (
    CHECKPOINT_FILES,
    CHECKPOINT_FORMAT,
    ES_CHECKPOINT_FILES,
    CheckpointError,
    CheckpointWarning,
    NothingToResume,
    RunExistsError,
    checkpoint_exists,
    read_checkpoint,
    write_checkpoint,
)
from .checkpoint_files import LEGACY_FILES as LEGACY_FILES
from .checkpoint_files import unreadable as unreadable
from .resume_state import ReplayableReset, restore_agent, rng_state, save_agent_state, set_rng_state
from .run_folders import RUN_OUTPUTS as RUN_OUTPUTS
from .run_folders import check_writable as check_writable
from .run_folders import is_disk_full as is_disk_full
from .run_folders import prepare_run_dir, save_final

__all__ = [
    "CHECKPOINT_FILES",
    "CHECKPOINT_FORMAT",
    "CheckpointError",
    "CheckpointWarning",
    "ES_CHECKPOINT_FILES",
    "NothingToResume",
    "ReplayableReset",
    "RunExistsError",
    "checkpoint_exists",
    "load_replay_buffer",
    "load_tree",
    "prepare_run_dir",
    "read_checkpoint",
    "restore_agent",
    "rng_state",
    "save_agent_state",
    "save_final",
    "save_replay_buffer",
    "save_tree",
    "set_rng_state",
    "write_checkpoint",
]
