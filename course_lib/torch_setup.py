"""How the course runs torch: one call, :func:`configure_torch`, made by the CLI, the notebooks,
the test setup and the ES worker processes (importing ``course_lib`` changes nothing in torch)."""

from __future__ import annotations

import os

__all__ = ["configure_torch", "THREADS_VARIABLE"]

#: The environment variable that chooses the torch thread count when ``threads`` is not given.
THREADS_VARIABLE = "COURSE_TORCH_THREADS"


def configure_torch(threads: int | None = None, flush_denormal: bool = True) -> int:
    """Set torch's CPU thread count and its handling of subnormal floats; returns the thread count.

    * ``threads``: torch's intra-op threads; by default ``$COURSE_TORCH_THREADS``, else 1. The
      course's networks are small: one thread trains them faster than several that compete for
      the same cores (see ``benchmarks/README.md``), and leaves the other cores to the envs.
    * ``flush_denormal``: count subnormal floats (below 1.2e-38) as zero. Weight decay (the
      biped's L2 regularisation) drives unused weights into that range, where the CPU's float
      arithmetic is many times slower (a biped critic's forward pass took 83 ms instead of 6 ms).
    """
    import torch

    if threads is None:
        raw = os.environ.get(THREADS_VARIABLE, "1")
        try:
            threads = int(raw)
        except ValueError:
            raise ValueError(f"{THREADS_VARIABLE}={raw!r} is not a number of threads; set it to 1, 2, ...") from None
    if int(threads) < 1:
        raise ValueError(f"torch needs at least one thread, got {threads}.")
    torch.set_num_threads(int(threads))
    torch.set_flush_denormal(bool(flush_denormal))
    return int(threads)
