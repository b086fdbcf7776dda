"""The course's settings read from the environment: its own variables (``COURSE_*``) and
``RAY_ADDRESS`` are read in this module and nowhere else. The libraries' variables that the
course sets (the last rows) are read and set where it configures that library, not here.

===========================  ==========================================================  ====================================
Variable                     Meaning                                                     Default
===========================  ==========================================================  ====================================
``COURSE_SHORT``             short mode: the notebooks and the training calls run token  off
                             budgets (:func:`short_mode`)
``COURSE_PRETRAINED_DIR``    the folder of the pretrained agents and their manifest      the repository's ``pretrained/``
                             (:func:`pretrained_dir`)                                    (:data:`REPOSITORY_PRETRAINED_DIR`)
``COURSE_TORCH_THREADS``     torch's CPU threads where ``configure_torch`` or the CLI's  1
                             ``--threads`` is given no number (:func:`torch_threads`)
``COURSE_PORTABLE_FLOATS``   the same floats on every x86 CPU (``MKL_CBWR=COMPATIBLE``,  off
                             ``ATEN_CPU_CAPABILITY=default``, updates 1.7-3x
                             slower) where ``configure_torch`` or the CLI's
                             ``--portable-floats`` does not choose
                             (:func:`portable_floats`)
``RAY_ADDRESS``              the Ray cluster that the evolution strategy's ``"ray"``     none: a local Ray runtime (the CLI
                             backend joins where it is given no address, as for Ray's    evaluates as the config says)
                             own tools; the default of the CLI's ``--ray-address`` for
                             the ES lessons (:func:`ray_address`)
``MUJOCO_GL``                MuJoCo's OpenGL backend: chosen for the machine by          a user's value is kept, else chosen
                             :mod:`course_lib.rendering`, not here                       there
``MKL_CBWR``                 MKL's code path: written (and a user's value checked) by    MKL's own (the CPU's fastest)
                             ``configure_torch`` for portable floats, not here
``ATEN_CPU_CAPABILITY``      torch's kernels' instruction set: written (and a user's     torch's own (the CPU's widest)
                             value checked) by ``configure_torch`` for portable
                             floats, not here
``RERUN_NOTEBOOK_ASSET``     where rerun's notebook viewer loads its assets from: set    ``serve-local`` (served from this
                             by :mod:`course_lib.viz.rerun_viz` before it imports        machine); a user's value is kept
                             rerun, not here
===========================  ==========================================================  ====================================

Each function reads its variable when it is called (a test or a notebook may change it) and
returns the parsed value; an empty value counts as unset. A value it cannot use is a
:class:`SettingError` (a :class:`ValueError`) in one line that names the variable, the value
and what the variable takes. Switches take ``1``/``true``/``yes``/``on`` and
``0``/``false``/``no``/``off`` in any case.

This module imports nothing but the standard library: it can be read before torch, SB3 or
MuJoCo are imported (and without them).
"""

from __future__ import annotations

import os
import pathlib

__all__ = [
    "MAX_THREADS",
    "PORTABLE_VARIABLE",
    "PRETRAINED_VARIABLE",
    "RAY_ADDRESS_VARIABLE",
    "REPOSITORY_PRETRAINED_DIR",
    "SHORT_VARIABLE",
    "SettingError",
    "THREADS_VARIABLE",
    "is_ray_address",
    "portable_floats",
    "pretrained_dir",
    "ray_address",
    "short_mode",
    "torch_threads",
]

SHORT_VARIABLE = "COURSE_SHORT"
PRETRAINED_VARIABLE = "COURSE_PRETRAINED_DIR"
THREADS_VARIABLE = "COURSE_TORCH_THREADS"
PORTABLE_VARIABLE = "COURSE_PORTABLE_FLOATS"
RAY_ADDRESS_VARIABLE = "RAY_ADDRESS"
#: The most threads asked of torch (its thread pools crash at some ten thousand).
MAX_THREADS = 1024
#: The pretrained agents shipped with the repository: the folder where ``$COURSE_PRETRAINED_DIR`` names none.
REPOSITORY_PRETRAINED_DIR = pathlib.Path(__file__).resolve().parent.parent / "pretrained"

_ON = ("1", "true", "yes", "on")
_OFF = ("0", "false", "no", "off")


class SettingError(ValueError):
    """An environment variable of the course holds a value it cannot use. The message is one
    line: the variable, its value and what it takes."""


def _raw(variable: str) -> str:
    """The variable's value, stripped; ``""`` where it is unset."""
    return os.environ.get(variable, "").strip()


def _switch(variable: str) -> bool:
    """An on/off variable: off where unset or empty."""
    raw = _raw(variable)
    if not raw or raw.lower() in _OFF:
        return False
    if raw.lower() in _ON:
        return True
    raise SettingError(f"{variable}={raw!r} is neither on nor off: set it to 1 or 0, or unset it.")


def short_mode() -> bool:
    """Does ``$COURSE_SHORT`` turn short mode on? Off where it is unset or empty;
    :class:`SettingError` for anything but on or off."""
    return _switch(SHORT_VARIABLE)


def portable_floats() -> bool:
    """Does ``$COURSE_PORTABLE_FLOATS`` ask for portable floats? Off where it is unset or empty;
    :class:`SettingError` for anything but on or off."""
    return _switch(PORTABLE_VARIABLE)


def torch_threads() -> int:
    """The torch thread count that ``$COURSE_TORCH_THREADS`` asks for: 1 where it is unset or
    empty; :class:`SettingError` for anything but a whole number from 1 to :data:`MAX_THREADS`."""
    raw = _raw(THREADS_VARIABLE)
    if not raw:
        return 1
    try:
        threads = int(raw)
    except ValueError:
        threads = 0
    if not 1 <= threads <= MAX_THREADS:
        raise SettingError(
            f"{THREADS_VARIABLE}={raw!r} is not a number of threads: set it to a whole number from 1 to {MAX_THREADS} "
            "(1 is the fastest for the course's networks), or unset it."
        )
    return threads


def pretrained_dir() -> pathlib.Path:
    """The folder of the pretrained agents: the one ``$COURSE_PRETRAINED_DIR`` names, else
    :data:`REPOSITORY_PRETRAINED_DIR`. The folder need not exist yet (publishing an agent makes
    it); :class:`SettingError` where the variable names an existing file."""
    raw = _raw(PRETRAINED_VARIABLE)
    if not raw:
        return REPOSITORY_PRETRAINED_DIR
    path = pathlib.Path(raw)
    if path.exists() and not path.is_dir():
        raise SettingError(
            f"{PRETRAINED_VARIABLE}={raw!r} is a file, not a folder: set it to the folder of the pretrained agents "
            "and their manifest.json, or unset it for the repository's pretrained/."
        )
    return path


def is_ray_address(text: str) -> bool:
    """Is ``text`` a form of Ray cluster address the course takes: ``HOST:PORT`` (a port from 1
    to 65535, also as ``ray://HOST:PORT``), ``"auto"`` (the cluster ``ray start`` started on this
    machine) or ``"local"`` (a local Ray runtime)? Whether a cluster answers there is not checked."""
    text = text.strip()
    if text in ("auto", "local"):
        return True
    host, sep, port = text.split("://", 1)[-1].rpartition(":")
    return bool(sep and host.strip() and port.isascii() and port.isdigit() and 0 < int(port) < 65536)


def ray_address() -> str | None:
    """The Ray cluster address that ``$RAY_ADDRESS`` names (stripped), or ``None`` where it is
    unset or empty; :class:`SettingError` for a value that is not one :func:`is_ray_address`
    takes."""
    raw = _raw(RAY_ADDRESS_VARIABLE)
    if not raw:
        return None
    if not is_ray_address(raw):
        raise SettingError(
            f"{RAY_ADDRESS_VARIABLE}={raw!r} is not a Ray cluster address: set it to HOST:PORT (what `ray start --head` "
            "prints, a port from 1 to 65535), 'auto' for the cluster `ray start` started on this machine or 'local' "
            "for a local Ray runtime, or unset it."
        )
    return raw
