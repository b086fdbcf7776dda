"""Lesson 2's figures (:mod:`course_lib.lessons.quadruped`): the quadruped's gait and its reward's
terms; the walking lessons' shared figures are in :mod:`~course_lib.lessons.walking_figures`.

Drawn with matplotlib; the lesson imports this module when it draws."""

from __future__ import annotations

import numpy as np

from ..envs.quadruped import JOINTS, LEGS
from ..envs.quadruped import QuadrupedWalkEnv as Env
from ..viz.plot_terms import plot_reward_sum

__all__ = ["plot_gait", "plot_reward_breakdown"]


def plot_gait(run: dict, title: str | None = None):
    """Torso height, pitch and forward velocity, and the 8 joint torques, of one quadruped episode.

    Five panels over time: the torso's height with the desired and the fallen heights, its pitch
    with the termination bounds, its forward velocity (the reward's ``v_x``, averaged over each
    step) with the distance walked in the title, and the hip and the knee torques (N m, each
    held over its step) with the torque limit. ``run`` is a recorded episode of the lesson's
    ``simulate`` (``t``, ``torso_position``, ``torso_rpy``, ``forward_velocity``, ``action``).
    """
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(5, 1, figsize=(9, 10.5), sharex=True, constrained_layout=True)
    t = np.asarray(run["t"], dtype=float)
    position = np.asarray(run["torso_position"], dtype=float).reshape(-1, 3)
    height, pitch, v, hips, knees = axes
    height.plot(t, position[:, 2], color="tab:blue", lw=1.6, label="torso height", gid="height")
    height.axhline(Env.DESIRED_HEIGHT, color="tab:green", ls="--", lw=1, label=f"desired {Env.DESIRED_HEIGHT:.2f} m")
    height.axhline(Env.FALLEN_HEIGHT, color="tab:red", ls=":", lw=1.2, label=f"fallen below {Env.FALLEN_HEIGHT:.2f} m")
    height.set(ylabel="height (m)")
    pitch.plot(t, np.degrees(np.asarray(run["torso_rpy"], dtype=float).reshape(-1, 3)[:, 1]), lw=1.6, gid="pitch", label="pitch")
    for sign in (1, -1):
        pitch.axhline(sign * np.degrees(Env.PITCH_LIMIT), color="tab:red", ls=":", lw=1.2, label="bounds" if sign > 0 else None)
    pitch.set(ylabel="pitch (deg)\n(+: nose down)")
    vx = np.r_[np.asarray(run["forward_velocity"], dtype=float), np.nan]  # each v_x held over its step
    v.step(t[: len(vx)], vx, where="post", color="tab:green", lw=1.4, gid="forward_velocity", label="v_x")
    v.set(ylabel="forward velocity\n(m/s)")
    torques = Env.TORQUE_LIMIT * np.asarray(run["action"], dtype=float).reshape(-1, len(JOINTS))
    held = np.vstack([torques, torques[-1:]]) if len(torques) else np.zeros((1, len(JOINTS)))
    for panel, part in ((hips, "hip"), (knees, "knee")):
        for leg_index, leg in enumerate(LEGS):
            k = JOINTS.index(f"{leg}_{part}")
            panel.step(t[: len(held)], held[:, k], where="post", color=f"C{leg_index}", lw=1.1, label=leg, gid=JOINTS[k])
        for sign in (1, -1):
            panel.axhline(sign * Env.TORQUE_LIMIT, color="0.4", ls=":", lw=1, label="limit" if sign > 0 else None)
        panel.set(ylabel=f"{part} torque (N m)")
    knees.set(xlabel="time (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, borderaxespad=0.0)
    if title is None:
        travel = float(position[-1, 0] - position[0, 0])
        end = run.get("termination_reason") or "time limit"
        title = f"Gait: {travel:.2f} m forward in {t[-1] - t[0]:.2f} s (ended by {end})"
    height.set_title(title, fontsize=10)
    return fig


def plot_reward_breakdown(run: dict, title: str | None = None):
    """The reward terms of one quadruped episode over time, and what each adds to the return:
    :func:`~course_lib.viz.plot_terms.plot_reward_sum` with ``QuadrupedWalkEnv.REWARD_TERMS`` (the
    original's terms, then the course's ``fall_penalty``, ``roll_penalty`` and ``extra_alive_bonus``).

    Top: each term per step (with its sign: the penalties are negative) and the reward, their sum.
    Bottom: the running sum of each term and the return so far, so that one sees which terms earn
    the return and which cost it. ``run`` is a recorded episode of the lesson's ``simulate``.
    """
    return plot_reward_sum(run, Env.REWARD_TERMS, view="both", title=title)
