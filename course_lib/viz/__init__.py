"""Visualisation: plots (matplotlib), 3-D scenes (meshcat) and recordings (rerun).

meshcat and rerun are imported only when used, and a missing viewer gives a clear message.
"""

from .plots import plot_training
from .recording import Trajectory, TrajectoryRecorder, body_poses, rollout

__all__ = ["Trajectory", "TrajectoryRecorder", "body_poses", "plot_training", "rollout"]
