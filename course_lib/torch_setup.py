"""How the course runs torch: one call, :func:`configure_torch`, made by the CLI, the notebooks,
the test setup and the ES worker processes (importing ``course_lib`` changes nothing in torch).

**Portable floats.** Torch's matrix products run in MKL, which picks its code path by the CPU:
the same seed's training then differs between an Intel and an AMD machine in the last digits
from the first updates on (an AMD EPYC gave -126.13943654438481 where an Intel Xeon gave
-126.13943684240803 for the same TD3 episode, of an earlier version of the golden tests' TD3 run),
and the difference grows over a long run. MKL's conditional numerical reproducibility mode
``MKL_CBWR=COMPATIBLE`` takes one code path on every x86 CPU: both machines gave
-126.13943645497784 for that episode. Torch's own kernels pick their instruction set too
(AVX-512 on that Xeon, AVX2 on that EPYC), and that also changes the last digits: with MKL's
path fixed, the golden TD3 run's second episode is -141.43425050153746 with the Xeon's AVX-512
and -141.434245260054 with torch held to its baseline kernels. Portable floats therefore fix
both: ``MKL_CBWR=COMPATIBLE`` and ``ATEN_CPU_CAPABILITY=default``. They cost speed
(``benchmarks/portable_floats.py``), so they are not the default; ``portable_floats=True`` (or
``COURSE_PORTABLE_FLOATS=1``, or the CLI's ``--portable-floats``) turns them on. Both libraries
read their setting at their first use: it must be chosen before the process's first matrix
product, which :func:`configure_torch` (the first thing the CLI and the notebooks do with torch)
is.

The course's own environment variables (``COURSE_TORCH_THREADS``, ``COURSE_PORTABLE_FLOATS``)
are read in :mod:`course_lib.settings`; MKL's and torch's (``MKL_CBWR``, ``ATEN_CPU_CAPABILITY``)
are read and written here.
"""

from __future__ import annotations

import contextlib
import os
import pathlib
import platform

from . import settings
from .settings import MAX_THREADS, PORTABLE_VARIABLE, THREADS_VARIABLE

__all__ = [
    "configure_torch",
    "cpu_model",
    "environment_portable_floats",
    "environment_threads",
    "portable_floats_set",
    "torch_threads",
    "MAX_THREADS",
    "PORTABLE_VARIABLE",
    "THREADS_VARIABLE",
]

#: MKL's setting for one code path on every x86 CPU, and the variable MKL reads it from.
MKL_PORTABLE, MKL_VARIABLE = "COMPATIBLE", "MKL_CBWR"
#: Torch's setting for its baseline kernels (no AVX2 or AVX-512), and the variable it reads.
ATEN_PORTABLE, ATEN_VARIABLE = "default", "ATEN_CPU_CAPABILITY"
#: What portable floats set: variable -> value.
PORTABLE_SETTINGS = {MKL_VARIABLE: MKL_PORTABLE, ATEN_VARIABLE: ATEN_PORTABLE}


def environment_portable_floats() -> bool:
    """Does ``$COURSE_PORTABLE_FLOATS`` ask for portable floats? (``1``/``true``/``yes``/``on``,
    or ``0``/``false``/``no``/``off``/unset); :class:`ValueError` for anything else
    (:func:`course_lib.settings.portable_floats`)."""
    return settings.portable_floats()


def environment_threads() -> int:
    """The thread count that ``$COURSE_TORCH_THREADS`` asks for: 1 where it is unset or empty
    (:func:`course_lib.settings.torch_threads`).

    Raises :class:`ValueError`, naming the variable and what it takes, for anything but a whole
    number from 1 to :data:`MAX_THREADS`.
    """
    return settings.torch_threads()


def portable_floats_set() -> bool:
    """Are portable floats (:data:`PORTABLE_SETTINGS`) set for this process (by
    :func:`configure_torch` or the user), as a published agent's record states?"""
    current = _portable_variables()
    return all((current[k] or "").strip().lower() == v.lower() for k, v in PORTABLE_SETTINGS.items())


def _portable_variables() -> dict[str, str | None]:
    """The values of :data:`PORTABLE_SETTINGS`' variables in this process (``None``: unset)."""
    return {MKL_VARIABLE: os.environ.get(MKL_VARIABLE), ATEN_VARIABLE: os.environ.get(ATEN_VARIABLE)}


def configure_torch(threads: int | None = None, flush_denormal: bool = True, portable_floats: bool | None = None) -> int:
    """Set torch's CPU thread count, its handling of subnormal floats and, if asked, portable
    floats; returns the thread count.

    * ``threads``: torch's intra-op threads; by default ``$COURSE_TORCH_THREADS``, else 1
      (:func:`environment_threads`, read only where ``threads`` is not given). The
      course's networks are small: one thread trains them faster than several that compete for
      the same cores (see ``benchmarks/README.md``), and leaves the other cores to the envs.
    * ``flush_denormal``: count subnormal floats (below 1.2e-38) as zero. Weight decay (the
      biped's L2 regularisation) drives unused weights into that range, where the CPU's float
      arithmetic is many times slower (a biped critic's forward pass took 83 ms instead of 6 ms).
    * ``portable_floats``: the same floats on every x86 CPU, at a cost in speed (see the module
      docstring); by default ``$COURSE_PORTABLE_FLOATS`` (read only where ``portable_floats`` is
      not given). It sets ``MKL_CBWR=COMPATIBLE`` and ``ATEN_CPU_CAPABILITY=default``
      (:data:`PORTABLE_SETTINGS`) for this process and the processes it starts, and has an
      effect only before the process's first matrix product. A setting the user made to the
      same value is kept; one that contradicts ``portable_floats=True`` is a :class:`ValueError`.
    """
    if portable_floats is None:
        portable_floats = environment_portable_floats()
    if portable_floats:
        for variable, current in _portable_variables().items():
            value = PORTABLE_SETTINGS[variable]
            if current is None:
                os.environ[variable] = value
            elif current.strip().lower() != value.lower():
                raise ValueError(f"Portable floats need {variable}={value}, but {variable}={current!r} is set: unset it.")
    if threads is None:
        threads = environment_threads()
    if int(threads) < 1:
        raise ValueError(f"torch needs at least one thread, got {threads}.")
    if int(threads) > MAX_THREADS:
        raise ValueError(f"torch is given at most {MAX_THREADS} threads here, got {threads}.")
    import torch

    torch.set_num_threads(int(threads))
    torch.set_flush_denormal(bool(flush_denormal))
    return int(threads)


@contextlib.contextmanager
def torch_threads(threads: int):
    """Torch at ``threads`` threads inside the ``with`` block, at the count it had before after it."""
    import torch

    before = torch.get_num_threads()
    torch.set_num_threads(int(threads))
    try:
        yield
    finally:
        torch.set_num_threads(before)


def cpu_model() -> str:
    """The CPU's model name, from ``/proc/cpuinfo``, else ``platform.processor()``: what decides
    MKL's code path, so benchmarks and records name it."""
    try:
        for line in pathlib.Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"
