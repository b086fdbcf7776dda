"""Command line: ``python -m course_lib train|simulate|evaluate|list <lesson>``.

Examples::

    python -m course_lib list
    python -m course_lib simulate watertank            # pretrained agent, prints the metrics
    python -m course_lib evaluate watertank            # checks the lesson's success bar
    python -m course_lib train watertank --seed 0      # trains, checkpoints under runs/
    python -m course_lib train watertank --seed 0 --resume
    python -m course_lib train watertank --seed 0 --publish   # and ships it to pretrained/

The environment variables the commands read (``COURSE_SHORT``, ``COURSE_TORCH_THREADS``,
``COURSE_PORTABLE_FLOATS``, ``COURSE_PRETRAINED_DIR``, ``RAY_ADDRESS``) are described in
:mod:`course_lib.settings`; a value the course cannot use is a one-line error, as a bad option is.

This module runs a command (:func:`main`); the parser, the commands and their helpers are in
:mod:`course_lib.cli`.
"""

from __future__ import annotations

import sys
import warnings

from . import settings
from .cli.commands import cmd_baseline as cmd_baseline
from .cli.commands import cmd_evaluate as cmd_evaluate
from .cli.commands import cmd_list as cmd_list
from .cli.commands import cmd_simulate as cmd_simulate
from .cli.commands import cmd_train as cmd_train
from .cli.messages import _interrupted, _one_line, _os_error
from .cli.parser import MAX_SEED as MAX_SEED
from .cli.parser import build_parser

__all__ = ["main"]


#: The exit status of a command stopped by Ctrl-C (128 + SIGINT), as shells report it.
INTERRUPTED = 130


def _run(args) -> int:
    from .torch_setup import configure_torch

    try:
        configure_torch(getattr(args, "threads", None), portable_floats=getattr(args, "portable_floats", None))
    except ValueError as exc:  # a bad $COURSE_TORCH_THREADS or $COURSE_PORTABLE_FLOATS (the options are checked by the parser)
        raise SystemExit(f"error: {_one_line(exc)}") from None
    import course_lib  # noqa: F401  (registers the environments)
    from course_lib.training import CheckpointError
    from course_lib.training.checkpoints import CheckpointWarning

    default_show = warnings.showwarning

    def show(message, category, *rest, **kw):  # the course's own warnings as one line, like its errors
        if issubclass(category, CheckpointWarning):
            print(f"warning: {_one_line(message)}", file=sys.stderr)
        else:
            default_show(message, category, *rest, **kw)

    warnings.showwarning = show
    try:
        return args.func(args)
    except CheckpointError as exc:
        raise SystemExit(f"error: {_one_line(exc)}") from None
    except settings.SettingError as exc:  # an environment variable the command reads (see course_lib.settings)
        raise SystemExit(f"error: {_one_line(exc)}") from None
    except ConnectionError as exc:  # a Ray cluster that went away, or that Ray itself could not join
        raise SystemExit(f"error: {_one_line(exc)}") from None
    except OSError as exc:  # a file the command cannot read or write (a full disk, a folder without permission)
        raise SystemExit(_os_error(exc)) from None


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = build_parser().parse_args(argv)
    args.argv = argv
    try:
        return _run(args)
    except KeyboardInterrupt:
        print(_interrupted(args), file=sys.stderr)
        return INTERRUPTED


if __name__ == "__main__":
    sys.exit(main())
