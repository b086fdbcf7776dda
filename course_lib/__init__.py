"""rl-course: continuous-control reinforcement learning lessons on SB3, MuJoCo and Gymnasium.

``import course_lib`` registers every course environment with Gymnasium (``course_lib/...``).
"""

from __future__ import annotations

import os

import torch

from .envs import register_envs

# The course's networks are small: on a laptop or CI machine, one torch thread trains them faster
# than several threads that compete for the same cores (see benchmarks/README.md).
# COURSE_TORCH_THREADS=N chooses another number.
torch.set_num_threads(int(os.environ.get("COURSE_TORCH_THREADS", "1")))
# Weight decay (the biped's L2 regularisation) drives unused weights towards zero, into the
# subnormal range, where the CPU's float arithmetic is many times slower: a biped critic's forward
# pass took 83 ms instead of 6 ms after 250 generations. Subnormals (< 1.2e-38) count as zero.
torch.set_flush_denormal(True)

register_envs()

from .lessons import LESSONS, get_lesson  # noqa: E402
from .pretrained import PretrainedError, load_pretrained  # noqa: E402
from .training import Evaluator, TrainingOptions, TrainingResult, short_mode, train  # noqa: E402

__version__ = "0.1.0"
__all__ = [
    "LESSONS",
    "Evaluator",
    "PretrainedError",
    "TrainingOptions",
    "TrainingResult",
    "get_lesson",
    "load_pretrained",
    "register_envs",
    "short_mode",
    "train",
]
