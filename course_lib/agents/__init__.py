"""Agent builders: SB3 algorithms configured with the seeds' networks and options."""

from .algorithms import CourseDDPG, CourseSAC, CourseTD3, SeparateLearningRates
from .builders import ALGORITHMS, build_agent, load_config
from .gradients import clip_each_parameter
from .networks import PathQNetwork, SACPathPolicy, TD3PathPolicy, describe

__all__ = [
    "ALGORITHMS",
    "PathQNetwork",
    "SACPathPolicy",
    "TD3PathPolicy",
    "CourseDDPG",
    "CourseSAC",
    "CourseTD3",
    "SeparateLearningRates",
    "build_agent",
    "clip_each_parameter",
    "describe",
    "load_config",
]
