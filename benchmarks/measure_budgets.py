"""The budgets of a benchmark run (:class:`Budget`: :data:`FULL`, :data:`QUICK`, :data:`ENV_ONLY`),
its seed, and what every measurement of :mod:`measure` shares: progress on stderr and a timer."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

SEED = 0


# ---------------------------------------------------------------------------------- budgets
@dataclass(frozen=True)
class Budget:
    """How many steps each measurement runs; rates are the best over ``*_repeats`` timings."""

    name: str
    env_steps: int  # timed environment steps per repeat
    env_warmup: int  # untimed steps before the first timing
    env_repeats: int
    train_steps: int  # timed training steps, every one with a gradient update
    learning_starts: int  # random-action steps of the untimed warm-up ...
    warmup_updates: int  # ... followed by this many steps with updates
    train_repeats: int


FULL = Budget(
    "full", env_steps=20_000, env_warmup=1_000, env_repeats=3,
    train_steps=1_500, learning_starts=100, warmup_updates=100, train_repeats=2,
)  # fmt: skip
QUICK = Budget(
    "quick", env_steps=2_000, env_warmup=200, env_repeats=1,
    train_steps=300, learning_starts=100, warmup_updates=100, train_repeats=1,
)  # fmt: skip
ENV_ONLY = Budget(
    "environment-only", env_steps=5_000, env_warmup=500, env_repeats=5,
    train_steps=0, learning_starts=0, warmup_updates=0, train_repeats=0,
)  # fmt: skip


def log(message: str) -> None:
    """Progress on stderr, so that stdout carries only the report."""
    print(message, file=sys.stderr, flush=True)


def timed(fn: Callable[[], object]) -> float:
    """Seconds ``fn()`` takes (``time.perf_counter``)."""
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start
