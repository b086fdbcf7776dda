"""The reward and its signed terms: one episode's reward and every term it is the sum of
(:func:`plot_reward_sum`, checked to add up), and rewards of one episode compared
(:func:`plot_two_rewards`). Each lesson's own view of its terms is beside the lesson
(``course_lib/lessons/<lesson>_figures.py``)."""

from __future__ import annotations

import numpy as np

from .plot_axes import _axes, _two_rows

#: The terms' colours, in the order of the env's ``REWARD_TERMS`` (the reward itself is black).
_TERM_COLOURS = (
    "tab:green",
    "tab:blue",
    "tab:orange",
    "tab:red",
    "tab:purple",
    "tab:brown",
    "tab:pink",
    "tab:olive",
    "tab:cyan",
    "tab:gray",
)
#: How far (relative to the largest reward, at least 1) the drawn terms may sum off the drawn reward.
REWARD_SUM_TOLERANCE = 1e-9


def _check_sum(parts: dict, total, what: str) -> None:
    """``ValueError`` unless the arrays of ``parts`` add up to ``total``, element by element, within
    :data:`REWARD_SUM_TOLERANCE` of the largest ``|total|`` (at least 1); ``what`` names them."""
    total = np.asarray(total, dtype=float)
    summed = np.zeros_like(total)
    for values in parts.values():
        summed = summed + np.asarray(values, dtype=float)  # in the terms' order, as the envs add them
    gap = np.abs(summed - total)
    scale = max(1.0, float(np.max(np.abs(total), initial=0.0)))
    if gap.size and not np.all(gap <= REWARD_SUM_TOLERANCE * scale):
        k = int(np.argmax(gap))
        raise ValueError(
            f"{what}: the terms {', '.join(parts)} do not sum to the reward (off by {gap[k]:.3g} at step {k}): "
            "a term of the reward is missing; pass all of the env's REWARD_TERMS."
        )


def reward_terms_of(run: dict, terms) -> dict[str, np.ndarray]:
    """Each of ``terms`` in a recorded episode, one float per step, checked to sum to its reward.

    ``run`` holds ``reward`` and each of ``terms`` per step (a lesson's ``simulate`` records the
    terms of its record, ``lesson.reward_terms``: the env's ``REWARD_TERMS``, each with its sign).
    Returns ``{term: array}`` in the order of ``terms``. Raises ``ValueError`` for no terms, a term
    the run lacks or of another length than its reward, or terms that do not add up to the reward
    step by step (within :data:`REWARD_SUM_TOLERANCE`): a term left out.
    """
    terms = tuple(terms)
    if not terms:
        raise ValueError("terms: name the reward's terms (the env's REWARD_TERMS).")
    reward = np.asarray(run["reward"], dtype=float).reshape(-1)
    missing = [term for term in terms if term not in run]
    if missing:
        raise ValueError(f"the run has no {', '.join(map(repr, missing))}: record every term of the reward (its REWARD_TERMS).")
    series = {term: np.asarray(run[term], dtype=float).reshape(-1) for term in terms}
    for term, values in series.items():
        if values.shape != reward.shape:
            raise ValueError(f"the run's {term!r} has {values.size} values for {reward.size} rewards: one per step is needed.")
    _check_sum(series, reward, "the run")
    return series


def _ended_by(run: dict) -> str:
    """What ended a recorded episode, for a title: its termination reason, else the time limit."""
    return run.get("termination_reason") or ("a termination" if run.get("fell") else "time limit")


def _draw_reward_view(ax, t, series: dict, reward, cumulative: bool, legend: bool = True) -> None:
    """One axes of :func:`plot_reward_sum`: each term (per step, or its running sum) and the
    reward (or the return so far), then the check that the drawn terms add up to the drawn reward."""
    total_gid = "return" if cumulative else "reward"
    for k, (term, values) in enumerate(series.items()):
        zero = not np.any(values)
        ax.plot(
            t,
            np.cumsum(values) if cumulative else values,
            color=_TERM_COLOURS[k % len(_TERM_COLOURS)],
            lw=1.0 if zero else (1.5 if cumulative else 1.3),
            ls=":" if zero else "-",
            label=f"{term} (0 throughout)" if zero else term,
            gid=term,
        )
    label = "return so far (the sum)" if cumulative else "reward (the sum)"
    ax.plot(
        t,
        np.cumsum(reward) if cumulative else reward,
        color="k",
        lw=1.8 if cumulative else 1.2,
        ls="--",
        label=label,
        gid=total_gid,
    )
    ax.axhline(0.0, color="0.5", lw=0.8)
    ax.set(ylabel="sum so far" if cumulative else "per step")
    ax.grid(True, alpha=0.3)
    if legend:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    drawn = {line.get_gid(): line.get_ydata() for line in ax.get_lines() if line.get_gid() is not None}
    _check_sum({term: drawn[term] for term in series}, drawn[total_gid], "the figure's lines")


def plot_reward_sum(run: dict, terms, view: str = "both", ax=None, title: str | None = None):
    """The reward of one episode and every signed term it is the sum of, over time.

    ``terms``: the reward's terms, the ``info`` keys the env declares in ``REWARD_TERMS`` (a
    lesson's ``reward_terms``); ``run``: a recorded episode of the lesson's ``simulate`` (``t``,
    one more entry than there are steps, ``reward`` and each term per step; checked by
    :func:`reward_terms_of`). Each term is drawn with its sign and labelled with its name (a term
    that stays 0 is dotted, ``(0 throughout)`` added), the reward black and dashed; step ``k``'s
    values are drawn at ``t[k + 1]``, when they arrive. The term lines of each axes add up to its
    reward line: this is checked on the drawn data (``ValueError`` otherwise).

    ``view``: ``"step"`` (each term per step and the reward), ``"cumulative"`` (each term's running
    sum and the return so far) or ``"both"`` (two rows: per step on top, running sums below).
    ``ax``: the axes to draw a single view on (``"step"`` or ``"cumulative"``); by default a new
    figure. Each line's gid is its term's name, ``"reward"`` (per step) or ``"return"`` (running
    sums). Returns the figure.
    """
    if view not in ("step", "cumulative", "both"):
        raise ValueError(f"view must be 'step', 'cumulative' or 'both', got {view!r}.")
    if view == "both" and ax is not None:
        raise ValueError("view='both' draws two axes of its own: pass ax only with view='step' or 'cumulative'.")
    series = reward_terms_of(run, terms)
    reward = np.asarray(run["reward"], dtype=float).reshape(-1)
    t = np.asarray(run["t"], dtype=float)[1:]  # the reward of step k arrives at t[k + 1]
    if t.shape != reward.shape:
        raise ValueError(f"the run has {t.size + 1} times for {reward.size} rewards: t needs one more entry than the steps.")
    if title is None:
        what = "Cumulative reward" if view == "cumulative" else "Reward terms: return"
        title = f"{what} {float(np.sum(reward)):.2f} over {len(t)} steps (ended by {_ended_by(run)})"
    if view == "both":
        fig, (top, bottom) = _two_rows()
        _draw_reward_view(top, t, series, reward, cumulative=False)
        _draw_reward_view(bottom, t, series, reward, cumulative=True, legend=False)
        bottom.set(xlabel="time (s)")
        top.set_title(title, fontsize=10)
        return fig
    own = ax is None
    fig, ax = _axes(ax)
    _draw_reward_view(ax, t, series, reward, cumulative=view == "cumulative")
    ax.set(xlabel="time (s)")
    ax.set_title(title, fontsize=10)
    if own:
        fig.set_layout_engine("constrained")  # room for the legend outside the axes
    return fig


def plot_two_rewards(t, rewards: dict, ax=None, title: str | None = None):
    """Several per-step rewards of one episode, ``{label: values}``, against the times ``t`` of
    the steps."""
    fig, ax = _axes(ax)
    for k, (label, values) in enumerate(rewards.items()):
        ax.plot(t, values, lw=2, ls="-" if k == 0 else "--", label=label)
    ax.set(xlabel="time (s)", ylabel="reward of the step")
    ax.set_title(title or "Rewards along one episode")
    ax.grid(alpha=0.3)
    ax.legend()
    return fig
