"""Closed-loop runs: what one recorded episode (or test) of each lesson's system did, from its
signals (the tank's step response, the ball's path and the arm's joints, the walkers' gait) and
from its tests (the ball's drop test, the walkers' push test)."""

from __future__ import annotations

import numpy as np

from .plot_axes import _axes, _two_rows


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


def plot_joint_signals(run: dict, torque_limit: float | None = None, title: str | None = None):
    """Joint angles of the two actuated joints (from the observation) and their torques.

    ``run["obs"]`` holds ``sin q6, cos q6, sin q7, cos q7`` in its first four columns and
    ``run["action"]`` the normalised torques, drawn as ``torque_limit * action`` (N m; by default
    the environment's ``TORQUE_LIMIT``).
    """
    if torque_limit is None:
        from ..envs.kinova_ball_balance import KinovaBallBalanceEnv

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
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8)
    top.set_title(title or "Actuated joints: angles and torques (on top of gravity compensation)", fontsize=10)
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


def plot_gait(run: dict, title: str | None = None):
    """Torso height, pitch and forward velocity, and the 8 joint torques, of one quadruped episode.

    Five panels over time: the torso's height with the desired and the fallen heights, its pitch
    with the termination bounds, its forward velocity (the reward's ``v_x``, averaged over each
    step) with the distance walked in the title, and the hip and the knee torques (N m, each
    held over its step) with the torque limit. ``run`` is a recorded episode of the lesson's
    ``simulate`` (``t``, ``torso_position``, ``torso_rpy``, ``forward_velocity``, ``action``).
    """
    import matplotlib.pyplot as plt

    from ..envs.quadruped import JOINTS, LEGS
    from ..envs.quadruped import QuadrupedWalkEnv as Env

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
