"""rl-course: continuous-control reinforcement learning lessons on SB3, MuJoCo and Gymnasium.

``import course_lib`` registers every lesson's environment with Gymnasium (``course_lib/...``).
Torch's settings are the caller's: :func:`configure_torch` sets the course's (the CLI, the
notebooks and the tests call it).
"""

from __future__ import annotations

from .lessons import LESSONS, get_lesson, register_envs
from .torch_setup import configure_torch

register_envs()

from .pretrained import PretrainedError, load_pretrained  # noqa: E402
from .training import Evaluator, TrainingOptions, TrainingResult, short_mode, train  # noqa: E402

__version__ = "0.1.0"
__all__ = [
    "LESSONS",
    "Evaluator",
    "PretrainedError",
    "TrainingOptions",
    "TrainingResult",
    "configure_torch",
    "get_lesson",
    "load_pretrained",
    "register_envs",
    "short_mode",
    "train",
]
