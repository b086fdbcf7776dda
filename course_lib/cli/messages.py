"""The command line's messages: text on one line (:func:`_one_line`, :func:`_brief`), a
file-system error that names the file, and what to do after Ctrl-C."""

from __future__ import annotations

import pathlib
import shlex


def _one_line(text) -> str:
    """``text`` on one line (exception messages may span several)."""
    return " ".join(str(text).split())


def _brief(exc: BaseException, limit: int = 300) -> str:
    """An exception as one line of at most about ``limit`` characters."""
    text = _one_line(f"{type(exc).__name__}: {exc}")
    return text if len(text) <= limit else text[:limit] + "..."


def _interrupted(args) -> str:
    """What to do after Ctrl-C: for a training run, how to go on from its last checkpoint."""
    run_dir = getattr(args, "checkpoint_dir", None)
    if run_dir is None:
        return "interrupted: nothing was saved; run the command again to start over."
    from ..training.checkpoints import checkpoint_exists
    from ..training.es_rl.trainer import ES_CHECKPOINT_FILES

    command = "python -m course_lib " + shlex.join(a for a in args.argv if a not in ("--resume", "--overwrite"))
    folders = [run_dir, *sorted(pathlib.Path(run_dir).glob("stage*_*"))]  # one stage's folder, or a recipe's stages
    if any(checkpoint_exists(d) or checkpoint_exists(d, ES_CHECKPOINT_FILES["state"]) for d in folders):
        return f"interrupted; the last checkpoint is in {run_dir}: continue with `{command} --resume`"
    return f"interrupted before the first checkpoint (none in {run_dir}): start again with `{command}`"


def _os_error(exc: OSError) -> str:
    """A file-system error as one line that names the file."""
    if exc.filename is not None and exc.strerror:
        return f"error: cannot use {exc.filename}: {exc.strerror}; check the path and its permissions."
    return f"error: {_one_line(exc)}"
