"""Figures a learner would rather look at than read: training progress and closed-loop runs."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_training", "plot_step_response", "plot_lesson_run"]


def _axes(ax, **subplot_kw):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax.figure, ax
    fig, ax = plt.subplots(figsize=(8, 4), **subplot_kw)
    return fig, ax


def plot_training(result, ax=None, title: str | None = None):
    """Episode reward, its moving average and the evaluation statistic against episodes."""
    fig, ax = _axes(ax)
    episodes = np.arange(1, result.episodes + 1)
    ax.plot(episodes, result.episode_rewards, color="tab:blue", alpha=0.45, lw=1, label="episode reward")
    ax.plot(episodes, result.average_rewards, color="tab:blue", lw=2, label=f"average reward ({result.window} episodes)")
    if result.evaluation_statistics:
        ax.plot(
            result.evaluation_episodes, result.evaluation_statistics, "o-", color="tab:orange", ms=5, label="evaluation statistic"
        )
    ax.set_xlabel("episode")
    ax.set_ylabel("reward")
    rewards = np.asarray(result.episode_rewards + result.evaluation_statistics, dtype=float)
    if rewards.size and np.nanmin(rewards) < 0 and np.nanmax(rewards) <= 0 and np.nanmin(rewards) < -100:
        ax.set_yscale("symlog", linthresh=1.0)  # penalty-only rewards span decades
    ax.grid(True, alpha=0.3)
    ax.legend(loc="lower right")
    ax.set_title(title or f"Training progress: {result.summary().split(';')[0]}")
    return fig


def plot_step_response(run: dict, spec=None, ax=None, title: str | None = None, label: str = "water level H"):
    """A closed-loop step response inside the requirement's bound envelope.

    ``run`` has arrays ``t`` and ``h`` (as returned by the lesson's ``simulate``) and optionally
    ``v`` (the control signal, drawn on a second axis).
    """
    fig, ax = _axes(ax)
    t, y = np.asarray(run["t"]), np.asarray(run["h"])
    if spec is not None:
        tt = np.linspace(spec.step_time, max(t[-1], spec.step_time + spec.settling_time + 1), 600)
        lo, hi = spec.envelope(tt)
        top = np.nanmax(np.r_[y, hi[np.isfinite(hi)]]) + 0.3
        bottom = np.nanmin(np.r_[y, lo[np.isfinite(lo)]]) - 0.3
        ax.fill_between(tt, hi, top, step="post", color="tab:red", alpha=0.12, lw=0, label="requirement violated")
        ax.fill_between(tt, bottom, lo, step="post", color="tab:red", alpha=0.12, lw=0)
        ax.plot(tt, hi, color="tab:red", lw=1)
        ax.plot(tt, lo, color="tab:red", lw=1)
        ax.axhline(spec.final_value, color="k", ls=":", lw=1, label="reference")
        ax.set_ylim(bottom, top)
    ax.plot(t, y, color="tab:blue", lw=2, label=label)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("level (m)")
    ax.grid(True, alpha=0.3)
    if "v" in run and len(run["v"]):
        ax2 = ax.twinx()
        ax2.step(t[1:], run["v"], where="pre", color="tab:green", alpha=0.6, lw=1)
        ax2.set_ylabel("pump voltage (V)", color="tab:green")
        ax2.tick_params(axis="y", colors="tab:green")
    ax.legend(loc="center right", fontsize=9, framealpha=0.9)
    m = run.get("metrics")
    if title is None and m:
        verdict = "meets" if m["meets_requirement"] else "violates"
        title = (
            f"{verdict} the requirement: rise {m['rise_time']:.2f} s, settling {m['settling_time']:.2f} s, "
            f"overshoot {m['overshoot']:.1f} %, undershoot {m['undershoot']:.1f} %"
        )
    if title:
        ax.set_title(title, fontsize=10)
    return fig


def plot_lesson_run(lesson: str, run: dict):
    """The standard figure of one recorded episode of a lesson."""
    if lesson == "watertank":
        from ..envs.water_tank import watertank_requirement

        return plot_step_response(run, watertank_requirement())
    raise ValueError(f"No standard figure for lesson {lesson!r}.")
