"""Figures a learner would rather look at than read: training progress and closed-loop runs.

Every figure of the course is importable from here; each lives in the module of its kind:

* :mod:`~course_lib.viz.plot_terms`: the reward and its signed terms, and rewards compared;
* :mod:`~course_lib.viz.plot_curves`: training curves (episodes, generations, environment steps);
* :mod:`~course_lib.viz.plot_episodes`: closed-loop runs and tests of each lesson's system;
* :mod:`~course_lib.viz.plot_illustrations`: a lesson's set-up (schematics, resets, frames, noise,
  penalties);
* :mod:`~course_lib.viz.plot_axes`: the axes they draw on.
"""

from __future__ import annotations

from .plot_curves import plot_es_fitness, plot_es_progress, plot_learning_curves, plot_losses, plot_training
from .plot_episodes import plot_ball_path, plot_drop_test, plot_gait, plot_joint_signals, plot_push_test, plot_step_response
from .plot_illustrations import plot_noise, plot_penalties, plot_reset_positions, plot_tank_schematic, show_images
from .plot_terms import (
    REWARD_DESIGN_MEASURES,
    REWARD_SUM_TOLERANCE,
    plot_cumulative_reward,
    plot_reward_breakdown,
    plot_reward_design,
    plot_reward_sum,
    plot_reward_terms,
    plot_two_rewards,
    reward_terms_of,
)

__all__ = [
    "plot_training",
    "plot_step_response",
    "plot_ball_path",
    "plot_reward_sum",
    "plot_reward_terms",
    "reward_terms_of",
    "REWARD_SUM_TOLERANCE",
    "plot_joint_signals",
    "plot_drop_test",
    "plot_losses",
    "plot_reward_breakdown",
    "plot_gait",
    "plot_reward_design",
    "REWARD_DESIGN_MEASURES",
    "plot_es_fitness",
    "plot_es_progress",
    "plot_cumulative_reward",
    "plot_learning_curves",
    "plot_push_test",
    "plot_tank_schematic",
    "plot_reset_positions",
    "show_images",
    "plot_noise",
    "plot_penalties",
    "plot_two_rewards",
]
