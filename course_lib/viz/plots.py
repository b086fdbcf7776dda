"""Figures a learner would rather look at than read: training progress, rewards and set-ups.

Every generic figure of the course is importable from here; each lives in the module of its kind:

* :mod:`~course_lib.viz.plot_terms`: the reward and its signed terms, and rewards compared;
* :mod:`~course_lib.viz.plot_curves`: training curves (episodes, generations, environment steps);
* :mod:`~course_lib.viz.plot_illustrations`: set-ups (rendered frames, noise, penalties);
* :mod:`~course_lib.viz.plot_axes`: the axes they draw on.

A lesson's own figures (its system's runs and tests, its schematic, its view of its reward's
terms) are beside the lesson, in ``course_lib/lessons/<lesson>_figures.py`` (the walking lessons'
shared ones in :mod:`course_lib.lessons.walking_figures`), drawn on these axes.
"""

from __future__ import annotations

from .plot_curves import plot_es_fitness, plot_es_progress, plot_learning_curves, plot_losses, plot_training
from .plot_illustrations import plot_noise, plot_penalties, show_images
from .plot_terms import REWARD_SUM_TOLERANCE, plot_reward_sum, plot_two_rewards, reward_terms_of

__all__ = [
    "plot_training",
    "plot_reward_sum",
    "reward_terms_of",
    "REWARD_SUM_TOLERANCE",
    "plot_losses",
    "plot_es_fitness",
    "plot_es_progress",
    "plot_learning_curves",
    "show_images",
    "plot_noise",
    "plot_penalties",
    "plot_two_rewards",
]
