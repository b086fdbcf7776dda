"""How the course runs torch: one call, :func:`configure_torch`, made by the CLI, the notebooks,
the test setup and the ES worker processes (importing ``course_lib`` changes nothing in torch)."""

from __future__ import annotations

import os

__all__ = ["configure_torch", "environment_threads", "MAX_THREADS", "THREADS_VARIABLE"]

#: The environment variable that chooses the torch thread count when ``threads`` is not given.
THREADS_VARIABLE = "COURSE_TORCH_THREADS"
#: The most threads asked of torch (its thread pools crash at some ten thousand).
MAX_THREADS = 1024


def environment_threads() -> int:
    """The thread count that ``$COURSE_TORCH_THREADS`` asks for: 1 where it is unset or empty.

    Raises :class:`ValueError`, naming the variable and what it takes, for anything but a whole
    number from 1 to :data:`MAX_THREADS`.
    """
    raw = os.environ.get(THREADS_VARIABLE, "").strip()
    if not raw:
        return 1
    try:
        threads = int(raw)
    except ValueError:
        threads = 0
    if not 1 <= threads <= MAX_THREADS:
        raise ValueError(
            f"{THREADS_VARIABLE}={raw!r} is not a number of threads: set it to a whole number from 1 to {MAX_THREADS} "
            "(1 is the fastest for the course's networks), or unset it."
        )
    return threads


def configure_torch(threads: int | None = None, flush_denormal: bool = True) -> int:
    """Set torch's CPU thread count and its handling of subnormal floats; returns the thread count.

    * ``threads``: torch's intra-op threads; by default ``$COURSE_TORCH_THREADS``, else 1
      (:func:`environment_threads`, the one place that reads the variable). The
      course's networks are small: one thread trains them faster than several that compete for
      the same cores (see ``benchmarks/README.md``), and leaves the other cores to the envs.
    * ``flush_denormal``: count subnormal floats (below 1.2e-38) as zero. Weight decay (the
      biped's L2 regularisation) drives unused weights into that range, where the CPU's float
      arithmetic is many times slower (a biped critic's forward pass took 83 ms instead of 6 ms).
    """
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
