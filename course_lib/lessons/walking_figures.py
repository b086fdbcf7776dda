"""The walking lessons' figures (:mod:`course_lib.lessons.walking`, the quadruped's and the
biped's): the push test and the reward-design comparison (the original's reward against the
course's). Each robot's own are in :mod:`~course_lib.lessons.quadruped_figures` and
:mod:`~course_lib.lessons.biped_figures`.

Drawn with matplotlib on the axes of :mod:`course_lib.viz.plot_axes`."""

from __future__ import annotations

import numpy as np

from ..viz.plot_axes import _axes

__all__ = ["plot_push_test", "REWARD_DESIGN_MEASURES", "plot_reward_design"]


def plot_push_test(result: dict, ax=None, title: str | None = None):
    """The share of episodes that kept walking after a sideways push, against the push's force
    (a :func:`~course_lib.lessons.walking.WalkingLesson.push_test` result)."""
    fig, ax = _axes(ax)
    forces = np.asarray(result["force_N"], dtype=float)
    rate = 100.0 * np.asarray(result["recovery_rate"], dtype=float)
    width = 0.8 * (np.min(np.diff(np.sort(forces))) if len(forces) > 1 else 1.0)
    ax.bar(forces, rate, width=width, color="tab:green", alpha=0.8)
    ax.set(xlabel="sideways push (N, for the push's duration)", ylabel="episodes that kept walking (%)", ylim=(0, 105))
    ax.set_title(title or "Pushed sideways: how often the robot recovers")
    ax.grid(True, axis="y", alpha=0.3)
    return fig


#: The measures of :func:`plot_reward_design`: ``(key of the scores, label)``.
REWARD_DESIGN_MEASURES = (
    ("original_return", "original's reward:\nreturn per episode"),
    ("course_return", "course's reward:\nreturn per episode"),
    ("falls", "falls"),
)


def plot_reward_design(scores: dict, axes=None, title: str | None = None):
    """Grouped bars of a reward-design comparison: for each agent, its mean return under the
    original's reward and under the course's (left panel) and its falls (right panel, out of
    the episodes run), one bar per agent per measure, each labelled with its value.

    ``scores`` is :func:`~course_lib.lessons.quadruped.reward_design`'s (or
    :func:`~course_lib.lessons.walking.WalkingLesson.reward_comparison`'s) ``{label: {"original_return",
    "course_return", "falls", "episodes", ...}}``; ``axes``: a pair of axes to draw on. Each bar's
    gid is ``"<measure>/<label>"`` (measures: :data:`REWARD_DESIGN_MEASURES`). Raises
    ``ValueError`` for no agents, a missing measure or agents scored on different numbers of episodes.
    """
    import matplotlib.pyplot as plt

    if not isinstance(scores, dict) or not scores:
        raise ValueError("plot_reward_design needs the scores of at least one agent, {label: {...}}.")
    keys = [k for k, _ in REWARD_DESIGN_MEASURES] + ["episodes"]
    for label, s in scores.items():
        missing = [k for k in keys if k not in s]
        if missing:
            raise ValueError(f"{label!r}: its scores lack {', '.join(missing)} (score it with reward_design).")
    episodes = {int(s["episodes"]) for s in scores.values()}
    if len(episodes) != 1:
        raise ValueError(f"the agents were scored on different numbers of episodes ({sorted(episodes)}): score them together.")
    n = episodes.pop()
    if axes is None:
        fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), width_ratios=(2, 1), constrained_layout=True)
    returns_ax, falls_ax = axes
    fig = returns_ax.figure
    labels = list(scores)
    width = 0.8 / len(labels)
    panels = ((returns_ax, REWARD_DESIGN_MEASURES[:2]), (falls_ax, REWARD_DESIGN_MEASURES[2:]))
    for ax, measures in panels:
        x = np.arange(len(measures))
        for i, label in enumerate(labels):
            values = [float(scores[label][key]) for key, _ in measures]
            bars = ax.bar(x + (i - (len(labels) - 1) / 2) * width, values, width, color=f"C{i}", label=label)
            for bar, (key, _) in zip(bars, measures, strict=True):
                bar.set_gid(f"{key}/{label}")
            ax.bar_label(bars, fmt="%.0f" if measures[0][0] == "falls" else "%.1f", fontsize=8, padding=2)
        ax.set_xticks(x, [name for _, name in measures])
        ax.axhline(0, color="0.3", lw=0.8)
        ax.grid(True, axis="y", alpha=0.3)
        ax.margins(y=0.15)
    returns_ax.set_ylabel("mean return per episode")
    falls_ax.set_ylabel(f"falls in {n} episodes")
    falls_ax.set_ylim(0, max(1.0, 1.15 * max(float(s["falls"]) for s in scores.values())))
    returns_ax.legend(loc="best", fontsize=8)
    returns_ax.set_title(title or f"The same {n} resets under both rewards", fontsize=10)
    return fig
