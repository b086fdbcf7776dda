"""Run folders: checked before training (:func:`prepare_run_dir`: a new run refuses a folder
that holds a run unless asked to overwrite it, and a folder that cannot be written is found then,
not after training), and a finished run's agent saved where it can be (:func:`save_final`)."""

from __future__ import annotations

import errno
import pathlib
import shutil
import tempfile
import time
import warnings

from .checkpoint_files import (
    CHECKPOINT_FILES,
    ES_CHECKPOINT_FILES,
    LEGACY_FILES,
    CheckpointError,
    CheckpointWarning,
    RunExistsError,
    read_checkpoint,
)

#: What a finished run leaves beside its checkpoint (the CLI's ``final.zip`` and history, the
#: agents ``--until-bar`` asked about).
RUN_OUTPUTS = ("final.zip", "final.result.json", "checks", "stage.json")  # stage.json: a recipe stage's record


def prepare_run_dir(directory, marker: str, resume: bool, overwrite: bool = False, seed=None) -> dict | None:
    """Check a run folder before training; returns the checkpoint's marker when resuming.

    * ``resume``: the checkpoint must be complete and undamaged (:func:`read_checkpoint`), and of
      the same ``seed`` when one is given and the checkpoint records one.
    * a new run: a folder holding a run (a checkpoint, one of an earlier version, or a finished
      run's outputs) is refused with :class:`RunExistsError`, unless ``overwrite``, which removes
      those files (and nothing else).
    * either way the folder is created if need be and written to once, so that a folder that
      cannot be written is found before training, not after it.
    """
    d = pathlib.Path(directory)
    record = None
    if resume:
        record = read_checkpoint(d, marker)
        recorded = record.get("seed")
        if seed is not None and recorded is not None and int(recorded) != int(seed):
            raise CheckpointError(
                f"{d} holds the run of seed {recorded}; resuming it with seed {seed} would go on as seed {recorded}. "
                f"Resume with --seed {recorded}, or train seed {seed} into another --run-dir."
            )
    elif d.is_dir():
        known = {*CHECKPOINT_FILES.values(), *ES_CHECKPOINT_FILES.values(), marker, *LEGACY_FILES, *RUN_OUTPUTS}
        held = sorted(p.name for p in d.iterdir() if p.name in known)
        if held and not overwrite:
            raise RunExistsError(
                f"{d} already holds a run ({', '.join(held)}). Continue it with --resume, or start afresh with --overwrite "
                "(which deletes it) or another --run-dir."
            )
        for name in held:
            target = d / name
            shutil.rmtree(target) if target.is_dir() else target.unlink()
        shutil.rmtree(d / "tmp", ignore_errors=True)
    check_writable(d)
    return record


def check_writable(directory) -> None:
    """Create ``directory`` if need be and write a file into it; :class:`CheckpointError` if either fails."""
    d = pathlib.Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=d, prefix=".write-check-"):
            pass
    except OSError as exc:
        raise CheckpointError(
            f"Cannot write to the run folder {d} ({exc.strerror or exc}). Choose a --run-dir you can write to."
        ) from None


def save_final(agent, result, directory, name: str = "final") -> pathlib.Path:
    """Save a finished run's agent (``<name>.zip``, SB3's format) and history
    (``<name>.result.json``) into ``directory``; where that fails (a full disk, a folder that
    became read-only), into a new folder under the system's temporary folder, then the home
    folder, with a :class:`CheckpointWarning` that says where and why. Returns the folder used."""
    folders = [pathlib.Path(directory)]
    stamp = time.strftime("%Y%m%d-%H%M%S")
    for base in (pathlib.Path(tempfile.gettempdir()), pathlib.Path.home()):
        folders.append(base / f"course_lib-rescued-{pathlib.Path(directory).name}-{stamp}")
    first_error = None
    for folder in folders:
        zip_path, json_path = folder / f"{name}.zip", folder / f"{name}.result.json"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            agent.save(zip_path)
            result.save(json_path)
        except OSError as exc:
            for p in (zip_path, json_path):
                try:
                    p.unlink(missing_ok=True)  # nothing half-written
                except OSError:
                    pass
            first_error = first_error or exc
            continue
        if folder != folders[0]:
            warnings.warn(
                f"Could not save the agent into {folders[0]} ({first_error.strerror or first_error}); "
                f"it was saved to {folder} instead.",
                CheckpointWarning,
                stacklevel=2,
            )
        return folder
    raise CheckpointError(f"Could not save the agent anywhere ({first_error}); free some disk space and train again.")


def is_disk_full(exc: BaseException) -> bool:
    return isinstance(exc, OSError) and exc.errno in (errno.ENOSPC, errno.EDQUOT)
