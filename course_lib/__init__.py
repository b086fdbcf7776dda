"""rl-course: continuous-control reinforcement learning lessons on SB3, MuJoCo and Gymnasium.

``import course_lib`` first chooses MuJoCo's renderer for this computer (``MUJOCO_GL``, see
:func:`configure_rendering`; before anything here imports mujoco), then registers every lesson's
environment with Gymnasium (``course_lib/...``). Torch's settings are the caller's:
:func:`configure_torch` sets the course's (the CLI, the notebooks and the tests call it).
"""

from __future__ import annotations

from .rendering import RenderingUnavailableError, configure_rendering

configure_rendering()  # MuJoCo reads MUJOCO_GL when it is first imported, by the imports below

from .lessons import LESSONS, get_lesson, register_envs  # noqa: E402
from .torch_setup import configure_torch  # noqa: E402

register_envs()

from .pretrained import PretrainedError, load_pretrained  # noqa: E402
from .training import Evaluator, TrainingOptions, TrainingResult, short_mode, train  # noqa: E402

__version__ = "0.1.0"
__all__ = [
    "LESSONS",
    "Evaluator",
    "PretrainedError",
    "RenderingUnavailableError",
    "TrainingOptions",
    "TrainingResult",
    "configure_rendering",
    "configure_torch",
    "get_lesson",
    "load_pretrained",
    "register_envs",
    "short_mode",
    "train",
]
