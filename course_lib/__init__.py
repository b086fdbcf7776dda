"""rl-course: continuous-control reinforcement learning lessons on SB3, MuJoCo and Gymnasium.

``import course_lib`` first chooses MuJoCo's renderer for this computer (``MUJOCO_GL``, see
:func:`configure_rendering`; before anything here imports mujoco), then imports
:mod:`course_lib.envs`, which registers every course env with Gymnasium (``course_lib/...``).
Nothing else is imported until it is used: the lessons, the training code (and with it torch
and Stable-Baselines3) and the pretrained agents load at the first use of one of their names
here (``course_lib.LESSONS``, ``course_lib.train``, ``course_lib.load_pretrained``, ...), so a
process that only makes envs (an evaluation worker, say) stays light. Torch's settings are the
caller's: :func:`configure_torch` sets the course's (the CLI, the notebooks and the tests call it).
"""

from __future__ import annotations

from ._lazy import lazy_names
from .rendering import RenderingUnavailableError, configure_rendering

configure_rendering()  # MuJoCo reads MUJOCO_GL when it is first imported, by the imports below

from .envs import register_envs  # noqa: E402  (importing course_lib.envs registers the envs)
from .torch_setup import configure_torch  # noqa: E402  (imports torch only when called)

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

#: The names imported at their first use, and the module of each.
_LAZY = {
    "LESSONS": "lessons",
    "get_lesson": "lessons",
    "PretrainedError": "pretrained",
    "load_pretrained": "pretrained",
    "Evaluator": "training",
    "TrainingOptions": "training",
    "TrainingResult": "training",
    "short_mode": "training",
    "train": "training",
}
#: The subpackages and modules that load at their first use as an attribute (``course_lib.lessons``).
_SUBMODULES = ("agents", "envs", "lessons", "pretrained", "rendering", "rewards", "settings", "torch_setup", "training", "viz")


__getattr__, __dir__ = lazy_names(__name__, _LAZY, _SUBMODULES)
