"""The checkpoint layout and its integrity: which files each loop's checkpoint holds, the errors
and the warning about checkpoints, and the one writer and reader of a checkpoint folder.

:func:`write_checkpoint` writes each file into ``<folder>/tmp`` first and moves it into place,
the *marker* (a JSON file with the loop's state and each file's size and sha256) last, so that a
checkpoint without its marker is never read; :func:`read_checkpoint` reads the marker back and
refuses a checkpoint one of whose files is missing or changed."""

from __future__ import annotations

import json
import pathlib
import shutil
from collections.abc import Callable, Mapping

from ..pretrained import sha256_of

#: Files of a checkpoint of :func:`~course_lib.training.train` (``state.json`` is the marker).
CHECKPOINT_FILES = {
    "agent": "agent.pt",
    "buffer": "replay_buffer.npz",
    "result": "result.json",
    "rng": "rng_state.npz",
    "state": "state.json",
}
#: Files of a checkpoint of the evolution strategy (``es_state.json`` is the marker).
ES_CHECKPOINT_FILES = {
    "agent": "agent.pt",
    "buffer": "replay_buffer.npz",
    "result": "es_result.json",
    "search": "es_search.npz",
    "state": "es_state.json",
}
#: The version of the checkpoint layout that :func:`write_checkpoint` writes and
#: :func:`read_checkpoint` reads (earlier versions wrote pickles, which are not read).
CHECKPOINT_FORMAT = 3
#: Names of checkpoint files of earlier versions (pickles and SB3 zips): a folder holding one
#: holds a run, which is not resumed.
LEGACY_FILES = ("agent.zip", "replay_buffer.pkl", "rng_state.pkl", "es_state.pkl")


class CheckpointError(RuntimeError):
    """A checkpoint to resume from is missing a piece or cannot be read, or a run folder cannot
    be used; the message says what to do."""


class RunExistsError(CheckpointError):
    """A new run was given a folder that holds a run."""


class NothingToResume(CheckpointError, FileNotFoundError):
    """``resume`` was asked of a folder that holds no checkpoint."""


class CheckpointWarning(UserWarning):
    """A checkpoint could not be written; training went on (the previous one is kept)."""


def unreadable(directory, exc: BaseException) -> CheckpointError:
    """The error for a checkpoint that cannot be read, saying what to do about it."""
    return CheckpointError(
        f"The checkpoint in {directory} cannot be read ({type(exc).__name__}: {exc}). Delete the folder to train "
        "afresh, or train without --resume into another --run-dir (or with --overwrite)."
    )


def checkpoint_exists(checkpoint_dir, marker: str = CHECKPOINT_FILES["state"]) -> bool:
    """Does ``checkpoint_dir`` hold a complete checkpoint (its marker file)?"""
    return checkpoint_dir is not None and (pathlib.Path(checkpoint_dir) / marker).is_file()


def write_checkpoint(
    directory, files: Mapping[str, Callable[[pathlib.Path], object]], marker: str, state: Mapping | None = None
) -> pathlib.Path:
    """Write a checkpoint: ``files`` maps each file name to a function that writes that file at
    the path it is given (a function may write nothing: no replay buffer, say); then the marker
    ``marker`` (a name not in ``files``) is written: a JSON object of ``state`` with
    ``"format"`` (:data:`CHECKPOINT_FORMAT`) and ``"files"`` (each written file's ``bytes`` and
    ``sha256``), and moved into place last.

    The marker of the previous checkpoint is removed before any of its files is replaced, so a
    crash while the files are moved leaves no marker (nothing to resume, rather than a mix of two
    checkpoints). A failure while the files are written (a full disk, say) removes ``tmp/`` and
    leaves the previous checkpoint as it was; it raises ``OSError``. Returns ``directory``.
    """
    if marker in files:
        raise ValueError(f"The marker {marker!r} is written by write_checkpoint from `state`, not by one of `files`.")
    d = pathlib.Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    tmp = d / "tmp"
    try:
        if tmp.exists():  # left behind by a write that was interrupted
            shutil.rmtree(tmp)
        tmp.mkdir()
        written = {}
        for name, write in files.items():
            write(tmp / name)
            if (tmp / name).exists():
                written[name] = {"bytes": (tmp / name).stat().st_size, "sha256": sha256_of(tmp / name)}
        record = {**dict(state or {}), "format": CHECKPOINT_FORMAT, "files": written}
        (tmp / marker).write_text(json.dumps(record, indent=1))
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)  # nothing half-written is left to fill a disk
        raise
    (d / marker).unlink(missing_ok=True)
    for name in written:
        (tmp / name).replace(d / name)
    (tmp / marker).replace(d / marker)
    tmp.rmdir()
    return d


def read_checkpoint(directory, marker: str = CHECKPOINT_FILES["state"], files: Mapping[str, str] | None = None) -> dict:
    """The marker of the checkpoint in ``directory``, after checking every file it lists.

    Raises :class:`CheckpointError` (naming the file and what to do) when the folder or the
    marker is missing, the marker is not this version's, a file it lists (or one of ``files``,
    which a checkpoint must hold) is missing, or a file's size or sha256 is not the recorded one.
    """
    d = pathlib.Path(directory)
    if not d.is_dir():
        raise NothingToResume(
            f"Nothing to resume: {d} does not exist. Train without --resume first (or name the run's --run-dir)."
        )
    path = d / marker
    if not path.is_file():
        found = sorted(
            p.name for p in d.iterdir() if p.name in {*CHECKPOINT_FILES.values(), *(files or {}).values(), *LEGACY_FILES}
        )
        if found:
            raise CheckpointError(
                f"The checkpoint in {d} is incomplete: {marker} (written last) is missing beside {', '.join(found)}, so it "
                "cannot be resumed. Train afresh with --overwrite, or into another --run-dir."
            )
        raise NothingToResume(f"Nothing to resume: no checkpoint in {d}. Train without --resume first.")
    try:
        record = json.loads(path.read_text())
        if not isinstance(record, dict):
            raise ValueError("the marker is not a JSON object")
    except (OSError, ValueError) as exc:
        raise unreadable(d, exc) from exc
    if record.get("format") != CHECKPOINT_FORMAT:
        raise CheckpointError(
            f"The checkpoint in {d} was written by an earlier version of the course (format {record.get('format', 1)}, "
            f"with pickled files, which can run code when read); it is not resumed. Train afresh with --overwrite."
        )
    listed = record.get("files", {})
    for name in (files or {}).values():
        if name not in listed:
            raise CheckpointError(f"The checkpoint in {d} does not list {name}, which it needs. Train afresh with --overwrite.")
    for name, meta in listed.items():
        f = d / name
        if not f.is_file():
            raise CheckpointError(
                f"{f} is missing from the checkpoint (its record lists it). Put the file back, or train afresh with --overwrite."
            )
        size = f.stat().st_size
        if size != meta.get("bytes") or sha256_of(f) != meta.get("sha256"):
            raise CheckpointError(
                f"{f} has changed since the checkpoint was written ({size} bytes, recorded {meta.get('bytes')}; sha256 "
                "differs). A damaged checkpoint would resume with other numbers: put the file back, or train afresh with "
                "--overwrite."
            )
    return record
