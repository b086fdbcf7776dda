"""Lesson 1's figures (:mod:`course_lib.lessons.ball_balance`): where random resets put the ball,
the ball's path on the plate, the reward's terms, the arm's actuated joints and the drop test.

Drawn with matplotlib on the axes of :mod:`course_lib.viz.plot_axes`; the lesson imports this
module when it draws."""

from __future__ import annotations

import numpy as np

from ..envs.kinova_ball_balance import KinovaBallBalanceEnv
from ..viz.plot_axes import _axes, _finish_rows, _two_rows
from ..viz.plot_terms import _draw_reward_view, reward_terms_of

__all__ = ["plot_reset_positions", "plot_ball_path", "plot_reward_terms", "plot_joint_signals", "plot_drop_test"]


def plot_reset_positions(points, plate_half_size: float, reset_range: float | None = None, ax=None, title: str | None = None):
    """Where random resets put the ball, as seen from above: ``points`` ``(n, 2)`` (m) on the
    plate's square, with the square the resets draw from (``reset_range``, half-width, m)."""
    from matplotlib import patches

    fig, ax = _axes(ax)
    pts = 100 * np.asarray(points, dtype=float)
    h = 100 * plate_half_size
    ax.add_patch(patches.Rectangle((-h, -h), 2 * h, 2 * h, fill=False, lw=2, color="black", label="plate edge"))
    if reset_range is not None:
        r = 100 * reset_range
        ax.add_patch(patches.Rectangle((-r, -r), 2 * r, 2 * r, fill=False, ls="--", color="tab:orange", label="reset range"))
    ax.scatter(pts[:, 0], pts[:, 1], s=10, alpha=0.6, color="tab:blue", label=f"{len(pts)} resets")
    ax.plot(0, 0, "k+", ms=12)
    ax.set(xlabel="x on the plate (cm)", ylabel="y on the plate (cm)", xlim=(-1.1 * h, 1.1 * h), ylim=(-1.1 * h, 1.1 * h))
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title or "Where the ball starts after a random reset")
    return fig


def plot_ball_path(runs, plate_half_size: float, ax=None, title: str | None = None, target_radius: float = 0.01):
    """The ball's path on the plate, seen from above (the original's ball-position scope).

    ``runs`` is one recorded episode (a dict with ``ball_xy``, as the lesson's ``simulate``
    returns) or a mapping ``{label: run}`` to compare several. Draws the plate's square
    (half-size ``plate_half_size``, m), a circle of ``target_radius`` (1 cm) around the centre, and
    each path with a circle at its start and a cross at its end (a filled cross: the ball fell off).
    Axes in centimetres.
    """
    from matplotlib.patches import Circle, Rectangle

    if ax is None:
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(7.5, 5.2), constrained_layout=True)
    fig = ax.figure
    runs = {None: runs} if "ball_xy" in runs else dict(runs)
    h = 100.0 * plate_half_size
    ax.add_patch(Rectangle((-h, -h), 2 * h, 2 * h, facecolor="0.93", edgecolor="0.3", lw=1.5, gid="plate", label="plate"))
    ax.add_patch(
        Circle(
            (0, 0), 100 * target_radius, facecolor="none", edgecolor="tab:green", lw=1.5, gid="target", label="1 cm of the centre"
        )
    )
    for i, (label, run) in enumerate(runs.items()):
        xy = 100.0 * np.asarray(run["ball_xy"], dtype=float)
        colour = f"C{i}"
        ax.plot(xy[:, 0], xy[:, 1], color=colour, lw=1.8, gid="path", label=label or "ball path")
        ax.plot(*xy[0], "o", color=colour, ms=8, mfc="white", mew=2, gid="start", label="start" if i == 0 else None)
        fell = bool(run.get("fell", False))
        ax.plot(
            *xy[-1],
            "X" if fell else "x",
            color=colour,
            ms=10,
            mew=2.5,
            gid="end",
            label=(("end (fell off)" if fell else "end") if i == 0 else None),
        )
    margin = 0.08 * h
    ax.set(
        xlim=(-h - margin, h + margin), ylim=(-h - margin, h + margin), xlabel="x on the plate (cm)", ylabel="y on the plate (cm)"
    )
    ax.set_aspect("equal")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), fontsize=8, borderaxespad=0.0)
    if title is None and len(runs) == 1:
        run = next(iter(runs.values()))
        end = 100.0 * float(np.linalg.norm(np.asarray(run["ball_xy"])[-1]))
        title = f"Ball on the plate: ends {end:.2f} cm from the centre" + (" (fell off)" if run.get("fell") else "")
    ax.set_title(title or "Ball on the plate", fontsize=10)
    return fig


def plot_reward_terms(run: dict, title: str | None = None):
    """Lesson 1's reward per step, ``R = R_ball - R_plate - R_control``, as the env's signed terms
    ``ball_reward`` (``R_ball``), ``plate_penalty`` (``-R_plate``) and ``control_penalty``
    (``-R_control``) and the reward, their sum (the per-step view of
    :func:`~course_lib.viz.plot_terms.plot_reward_sum`).

    Top: all of them; bottom: the same lines, the vertical axis zoomed in on the two penalties,
    which are much smaller. ``run`` is a recorded episode of the lesson's ``simulate``.
    """
    series = reward_terms_of(run, KinovaBallBalanceEnv.REWARD_TERMS)
    penalties = [term for term, values in series.items() if np.all(values <= 0.0)]  # never add to the reward
    reward = np.asarray(run["reward"], dtype=float).reshape(-1)
    t = np.asarray(run["t"], dtype=float)[1:]  # the reward of step k arrives at t[k + 1]
    fig, (top, bottom) = _two_rows()
    _draw_reward_view(top, t, series, reward, cumulative=False)
    _draw_reward_view(bottom, t, series, reward, cumulative=False, legend=False)
    low = min(-0.05, *(float(np.min(v, initial=0.0)) - 0.05 for v in (reward, *series.values())))
    top.set(ylim=(low, 1.05))
    deepest = min((float(np.min(series[p], initial=0.0)) for p in penalties), default=0.0)
    span = max(-deepest, 1e-6)
    bottom.set(xlabel="time (s)", ylabel="per step\n(the penalties)", ylim=(deepest - 0.1 * span, 0.1 * span))
    if title is None:
        title = f"Reward terms: return {float(np.sum(reward)):.1f} over {len(t)} steps"
    top.set_title(title, fontsize=10)
    return fig


def plot_joint_signals(run: dict, torque_limit: float | None = None, title: str | None = None):
    """Joint angles of the two actuated joints (from the observation) and their torques.

    ``run["obs"]`` holds ``sin q6, cos q6, sin q7, cos q7`` in its first four columns and
    ``run["action"]`` the normalised torques, drawn as ``torque_limit * action`` (N m; by default
    the environment's ``TORQUE_LIMIT``).
    """
    if torque_limit is None:
        torque_limit = KinovaBallBalanceEnv.TORQUE_LIMIT
    fig, (top, bottom) = _two_rows()
    t = np.asarray(run["t"], dtype=float)
    obs = np.asarray(run["obs"], dtype=float)
    for k, (name, colour) in enumerate(
        (("q6 (wrist, pitches the plate)", "tab:blue"), ("q7 (hand, rolls the plate)", "tab:red"))
    ):
        top.plot(t, np.degrees(np.arctan2(obs[:, 2 * k], obs[:, 2 * k + 1])), color=colour, lw=1.5, label=name)
    top.set(ylabel="joint angle (deg)")
    torque = torque_limit * np.asarray(run["action"], dtype=float).reshape(-1, 2)
    for k, (name, colour) in enumerate((("tau6", "tab:blue"), ("tau7", "tab:red"))):
        held = np.r_[torque[:, k], torque[-1:, k]]  # each torque is held over its step
        bottom.step(t[: len(held)], held, where="post", color=colour, lw=1.2, label=name)
    bottom.set(xlabel="time (s)", ylabel="torque (N m)")
    _finish_rows((top, bottom), title or "Actuated joints: angles and torques (on top of gravity compensation)")
    return fig


def plot_drop_test(result: dict, ax=None, title: str | None = None):
    """The ball's gap above the plate after a drop, with the apex its coefficient of restitution predicts.

    ``result`` is what the lesson's ``drop_test`` returns: ``t``, ``gap`` (m), ``height`` (the drop
    height), ``expected`` (``e**2``) and ``ratio`` (measured first-rebound apex / drop height).
    """
    fig, ax = _axes(ax)
    t, gap = np.asarray(result["t"], dtype=float), 100.0 * np.asarray(result["gap"], dtype=float)
    height, expected = 100.0 * float(result["height"]), float(result["expected"])
    ax.plot(t, gap, color="tab:blue", lw=1.8, label="gap between ball and plate", gid="gap")
    ax.axhline(height, color="0.4", ls=":", lw=1.2, label=f"drop height {height:.0f} cm", gid="height")
    ax.axhline(
        expected * height,
        color="tab:red",
        ls="--",
        lw=1.5,
        label=f"expected apex: {np.sqrt(expected):.2f}^2 x height = {expected * height:.2f} cm",
        gid="expected",
    )
    ratio = result.get("ratio")
    if ratio is not None:
        ax.axhline(
            ratio * height, color="tab:green", lw=1, alpha=0.8, label=f"measured apex {ratio * height:.2f} cm", gid="measured"
        )
    ax.set(xlabel="time (s)", ylabel="gap (cm)", ylim=(-0.05 * height, 1.1 * height))
    ax.grid(True, alpha=0.3)
    ax.legend(loc="upper right", fontsize=8, framealpha=0.9)
    if title is None:
        measured = "no rebound found" if ratio is None else f"rebound ratio {ratio:.3f}"
        title = f"Drop test: {measured}, expected {expected:.3f}"
    ax.set_title(title, fontsize=10)
    return fig
