"""Lesson 3's figures (:mod:`course_lib.lessons.biped`): the biped's return so far and each reward
term's running sum; the walking lessons' shared figures are in
:mod:`~course_lib.lessons.walking_figures`."""

from __future__ import annotations

from ..envs.biped import BipedWalkEnv
from ..viz.plot_terms import plot_reward_sum

__all__ = ["plot_cumulative_reward"]


def plot_cumulative_reward(run: dict, ax=None, title: str | None = None):
    """The cumulative reward of one biped episode (the return so far) and each reward term's
    running sum, with their signs, over time: which terms earn the return and which cost it.
    The cumulative view of :func:`~course_lib.viz.plot_terms.plot_reward_sum` with
    ``BipedWalkEnv.REWARD_TERMS`` (the original's terms, then the course's ``fall_penalty``,
    ``roll_penalty`` and ``extra_alive_bonus``).

    ``run`` is a recorded episode of the lesson's ``simulate``; ``ax``: axes to draw on.
    """
    return plot_reward_sum(run, BipedWalkEnv.REWARD_TERMS, view="cumulative", ax=ax, title=title)
