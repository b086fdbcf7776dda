"""Lesson 1: greedy rollouts of the ball-balancing arm, its two records and their bars."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from ..envs.kinova_ball_balance import BallParameters, KinovaBallBalanceEnv
from . import generic
from .record import Bar, Lesson
from .stages import Stage

__all__ = [
    "ACTION_NAMES",
    "BALL_BALANCE",
    "BALL_BALANCE_ROBUST",
    "BallBalanceLesson",
    "bar_checks",
    "corner_drops",
    "drop_test",
    "evaluate",
    "evaluate_robust",
    "HEAVY_BALLS",
    "LESSON_RECORDS",
    "make_env",
    "OBSERVATION_NAMES",
    "plate_closeup",
    "plot_run",
    "record_episode",
    "reset_positions",
    "REWARD_MAGNITUDES",
    "REWARD_TERMS",
    "ROBUST_BALLS",
    "RobustBallBalanceLesson",
    "robustness_table",
    "show_3d",
    "simulate",
    "SmoothedAgent",
    "torque_chatter",
    "torque_table",
    "trajectory_of",
]

#: One name per entry of the 22-element observation (the table of ``KinovaBallBalanceEnv``).
OBSERVATION_NAMES = (
    "sin_q6", "cos_q6", "sin_q7", "cos_q7",
    "dq6", "dq7",
    "ball_x", "ball_y", "ball_dx", "ball_dy",
    "plate_qw", "plate_qx", "plate_qy", "plate_qz",
    "plate_dqw", "plate_dqx", "plate_dqy", "plate_dqz",
    "tau6_prev", "tau7_prev",
    "ball_radius", "ball_mass",
)  # fmt: skip
_PREVIOUS_TORQUES = slice(18, 20)  # tau6_prev, tau7_prev in the observation
ACTION_NAMES = ("tau6", "tau7")  # normalised torques of joints 6 (wrist) and 7 (hand)
#: The reward's terms in ``info``, with their signs (they sum to the reward): ``ball_reward``
#: (``R_ball``), ``plate_penalty`` (``-R_plate``) and ``control_penalty`` (``-R_control``).
REWARD_TERMS = KinovaBallBalanceEnv.REWARD_TERMS
#: The magnitudes of the env's formula ``R = R_ball - R_plate - R_control`` (all >= 0), also in
#: ``info``: :func:`simulate` records them beside the terms, to read, not to add up.
REWARD_MAGNITUDES = ("R_ball", "R_plate", "R_control")


#: The ball runs' own series from ``info``: ``{key: info key}`` once per state, and the reward's
#: magnitudes once per step.
_STATE_INFO = {"ball_xy": "ball_position", "plate_angles": "plate_angles"}
_STEP_INFO = {magnitude: magnitude for magnitude in REWARD_MAGNITUDES}


def corner_drops(agent, resets: int = 200, seed: int = 0) -> dict:
    """From the bar's start, (0.1, -0.1) m, after ``resets`` random arm resets (the joints up to
    5 degrees off): how often the ball is lost. A few tilts roll it over the near edge within a
    quarter of a second."""
    lesson = BALL_BALANCE
    env = lesson.make_env()
    try:
        runs = [lesson.simulate(agent, env=env, seed=seed + i, ball_position=lesson.bar["start"]) for i in range(resets)]
    finally:
        env.close()
    drops = int(sum(r["fell"] for r in runs))
    return {"resets": resets, "drops": drops, "drop_rate": drops / resets}


#: The balls of :data:`BALL_BALANCE_ROBUST`'s bar (its ``balls``), as env keywords: the nominal
#: one, half and twice its mass, and radii of 15 and 25 mm.
ROBUST_BALLS = {
    "nominal": {},
    "half the mass": {"ball_mass": 0.5 * BallParameters.mass},
    "twice the mass": {"ball_mass": 2.0 * BallParameters.mass},
    "radius 15 mm": {"ball_radius": 0.015},
    "radius 25 mm": {"ball_radius": 0.025},
}


#: Balls beyond the robust agent's training range (0.4 to 2.5 times the mass), for comparisons.
HEAVY_BALLS = {
    "4 x the mass": {"ball_mass": 4.0 * BallParameters.mass},
    "8 x the mass": {"ball_mass": 8.0 * BallParameters.mass},
}


def drop_test(height: float = 0.1, duration: float = 1.0) -> dict:
    """Drop the ball from ``height`` (m, gap above the level plate) and measure the rebound.

    The arm is held at the nominal pose (gravity compensation plus a stiff PD on joints 6 and
    7). Returns ``t`` and ``gap`` (ball bottom above the plate, m) sampled at the physics
    step, and ``ratio``: the first rebound's apex over the drop height. A coefficient of
    restitution ``e`` predicts ``e**2`` (0.89**2 = 0.79 for the original's ball).
    """
    import mujoco

    from ..envs.kinova_ball_balance import KinovaBallBalanceEnv

    env = KinovaBallBalanceEnv()
    m, d = env.model, env.data
    env.reset(seed=0, options={"joint_angles": (env.Q6_NOMINAL, env.Q7_NOMINAL), "ball_position": (0.0, 0.0)})
    q0 = env.joint_angles
    top, _ = env.plate_frame()
    d.qpos[env._ball_qpos : env._ball_qpos + 3] = top + [0.0, 0.0, env.ball_radius + height]
    mujoco.mj_forward(m, d)
    t, gap, ratio, touched = [], [], None, False
    for _ in range(round(duration / m.opt.timestep)):
        d.qfrc_applied[env._arm_qvel] = 200.0 * (q0 - env.joint_angles) - 5.0 * env.joint_velocities
        mujoco.mj_step(m, d)
        g = d.xpos[env._ball][2] - env.ball_radius - env.plate_frame()[0][2]
        t.append(d.time), gap.append(g)
        touched |= d.ncon > 0
        if ratio is None and touched and d.ncon == 0 and d.qvel[env._ball_qvel + 2] <= 0:
            ratio = g / height  # first apex after the bounce
    return {"t": np.array(t), "gap": np.array(gap), "ratio": ratio, "height": height, "expected": 0.89**2}


# ----------------------------------------------------------------------------------------------
# A picture of the plate
# ----------------------------------------------------------------------------------------------


def plate_closeup(
    env: gym.Env, width: int = 640, height: int = 480, distance: float = 0.55, azimuth: float = 135.0, elevation: float = -35.0
):
    """An RGB image (``height x width x 3``) of the plate and ball seen from close by, in the env's current state.

    Renders offscreen, with the OpenGL backend ``import course_lib`` chose for this computer
    (:mod:`course_lib.rendering`); where MuJoCo cannot render it raises
    :class:`~course_lib.rendering.RenderingUnavailableError`, one line that says what to install.
    """
    import mujoco

    from ..rendering import make_renderer

    u = env.unwrapped
    camera = mujoco.MjvCamera()
    camera.lookat[:], _ = u.plate_frame()
    camera.distance, camera.azimuth, camera.elevation = distance, azimuth, elevation
    with make_renderer(u.model, height=height, width=width) as renderer:
        renderer.update_scene(u.data, camera=camera)
        return renderer.render()


# ----------------------------------------------------------------------------------------------
# Random streams
# ----------------------------------------------------------------------------------------------


class SmoothedAgent:
    """An agent whose actions pass through a first-order low-pass filter:
    ``a_t = smoothing * a_(t-1) + (1 - smoothing) * agent(obs_t)``, restarted at each reset (an
    observation whose previous torques are zero). ``smoothing`` in [0, 1): 0 is the agent as it is."""

    def __init__(self, agent, smoothing: float):
        if not 0.0 <= float(smoothing) < 1.0:
            raise ValueError(f"smoothing must be in [0, 1), got {smoothing!r}.")
        self.agent, self.smoothing = agent, float(smoothing)
        self._last = None

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        action, _ = self.agent.predict(observation, deterministic=deterministic)
        obs = np.asarray(observation, dtype=float).reshape(-1)
        if self._last is None or not np.any(obs[_PREVIOUS_TORQUES]):  # a new episode
            self._last = np.asarray(action, dtype=np.float32)
        else:
            self._last = (self.smoothing * self._last + (1.0 - self.smoothing) * action).astype(np.float32)
        return self._last.copy(), None


def torque_chatter(run: dict, after: float = 2.5) -> dict:
    """How calm the torques of a :func:`simulate` episode are once the ball should be in: for each
    joint (:data:`ACTION_NAMES`), the spread (standard deviation) of its normalised torque over
    the steps from ``after`` seconds on and the share of those steps at which it flips sign (a
    chatter flips at nearly every step); and the episode's control penalty, the sum of
    ``R_control`` (>= 0). Spreads and flips are NaN where the episode ended before ``after``."""
    t = np.asarray(run["t"], dtype=float)[1:]  # the time at the end of each step
    action = np.asarray(run["action"], dtype=float).reshape(len(t), -1)
    late = action[t >= after]
    out = {"steps_after": len(late), "control_penalty": float(-np.sum(run["control_penalty"]))}
    for j, name in enumerate(ACTION_NAMES):
        signs = np.sign(late[:, j])
        out[name] = {
            "spread": float(late[:, j].std()) if len(late) else float("nan"),
            "flips": float(np.mean(signs[1:] != signs[:-1])) if len(late) > 1 else float("nan"),
        }
    return out


def torque_table(runs: dict, after: float = 2.5) -> str:
    """A text table of :func:`simulate` episodes ``{label: run}``: the return, whether the ball
    dropped, the control penalty and, from ``after`` seconds on, each joint's torque spread and
    share of sign flips (:func:`torque_chatter`)."""
    width = max(12, *(len(label) for label in runs))
    head = f"{'':<{width}} {'return':>7} {'dropped':>8} {'control':>8}"
    head += "".join(f" {name + ' spread':>12} {name + ' flips':>11}" for name in ACTION_NAMES)
    lines = [head + f"   (spread and flips from {after:g} s on)"]
    for label, run in runs.items():
        c = torque_chatter(run, after)
        line = f"{label:<{width}} {run['return']:7.1f} {'yes' if run['fell'] else 'no':>8} {c['control_penalty']:8.2f}"
        cells = [(_number(c[name]["spread"], "{:.3f}"), _number(c[name]["flips"], "{:.0%}")) for name in ACTION_NAMES]
        lines.append(line + "".join(f" {spread:>12} {flips:>11}" for spread, flips in cells))
    return "\n".join(lines)


def _number(value: float, form: str) -> str:
    """``value`` in ``form``, or ``-`` where it is NaN (no step to measure)."""
    return "-" if np.isnan(value) else form.format(value)


def bar_checks(result=None) -> str:
    """The bar checks made while an agent trained, one line each: the recipe of
    :data:`BALL_BALANCE` checks the bar each time the evaluation statistic reaches the original's
    stop value (``result.info["stop_checks"]``). Each line: the episode, the mean return and drops
    over the bar's resets (a check stops at the first drop), how far from the centre the ball
    ended from the bar's start, and the verdict (with the extra resets where the bar asks for
    them). ``result``: a :class:`~course_lib.training.TrainingResult`; ``None``: the shipped
    agent's training history."""
    if result is None:
        from ..pretrained import pretrained_dir
        from ..training import TrainingResult

        result = TrainingResult.load(pretrained_dir() / f"{BALL_BALANCE.pretrained}.result.json")
    checks = (getattr(result, "info", None) or {}).get("stop_checks", [])
    if not checks:
        return "No bar check ran: the evaluation statistic never reached its stop value in this training."
    bar = BALL_BALANCE.bar
    start = ", ".join(f"{v:g}" for v in bar["start"])
    lines = []
    for check in checks:
        report = check["report"]
        line = f"episode {check.get('episode', '?')}: mean return {report['mean_return']:.0f}, {report['falls']} drops"
        line += f" in {report['episodes']} resets"
        distance = report.get("final_distance_from_0.1_-0.1")
        if distance is not None:
            line += f"; from ({start}) m the ball ends {100 * distance:.2f} cm from the centre"
        extra = report.get("confirmation")
        if extra is not None:
            line += f"; {extra['episodes']} more resets: {extra['falls']} drops"
        lines.append(line + (": passes" if check["passed"] else ": misses the bar"))
    return "\n".join(lines)


def robustness_table(reports: dict) -> str:
    """A text table of :func:`evaluate_robust` reports ``{agent label: report}``: mean return and
    drops for each ball."""
    labels = list(reports)
    balls = list(next(iter(reports.values()))["balls"])
    lines = [f"{'ball':<16}" + "".join(f"{label:>28}" for label in labels)]
    for ball in balls:
        cells = []
        for label in labels:
            b = reports[label]["balls"][ball]
            cells.append(f"{b['mean_return']:>16.0f} ({b['falls']} drops)")
        lines.append(f"{ball:<16}" + "".join(f"{c:>28}" for c in cells))
    return "\n".join(lines)


def reset_positions(resets: int = 200, seed: int = 0) -> np.ndarray:
    """The ball's starting ``(x, y)`` on the plate (m) after ``resets`` random resets (seeds
    ``seed, seed + 1, ...``), ``(resets, 2)``, on :data:`BALL_BALANCE`'s env (the nominal ball)."""
    env = BALL_BALANCE.make_env()
    try:
        return np.array([env.reset(seed=seed + i)[1]["ball_position"][:2] for i in range(resets)])
    finally:
        env.close()


# ----------------------------------------------------------------------------------------------
# The records
# ----------------------------------------------------------------------------------------------


class BallBalanceLesson(Lesson):
    """Lesson 1's record, :data:`BALL_BALANCE`: a :class:`~course_lib.lessons.Lesson` whose
    episode records the ball's options and series (:meth:`simulate`), whose bar adds the
    original's start of the ball (:meth:`check`), whose 3-D trajectory holds the plate's angles
    and the ball's path (:meth:`trajectory_of`) and whose figure is the ball's path on the plate
    (:meth:`plot_run`)."""

    def simulate(
        self,
        agent,
        env: gym.Env | None = None,
        seed: int | None = 0,
        ball_position=None,
        record_qpos: bool = False,
        joint_angles=None,
    ) -> dict:
        """One greedy episode: :func:`~course_lib.lessons.generic.record_episode` of the record
        (``t``, ``obs``, ``action`` and their columns by name, ``reward``, each of
        :data:`REWARD_TERMS`, signed: they sum to ``reward``, step by step; ``return``, ``steps``,
        ``fell``: the ball left the plate; with ``record_qpos``, ``qpos``), with each of
        :data:`REWARD_MAGNITUDES` (the formula's ``R_ball``, ``R_plate``, ``R_control``, all >= 0)
        per step, and ``ball_xy`` (ball position on the plate, m) and ``plate_angles`` (rad) per
        state. On ``env``, or on a new :meth:`make_env` env (the record's: the nominal ball for
        :data:`BALL_BALANCE`, a new ball at every reset for :data:`BALL_BALANCE_ROBUST`), closed
        after. ``ball_position`` and ``joint_angles`` (joints 6 and 7, rad) replace the reset's
        draws."""
        options = {k: v for k, v in (("ball_position", ball_position), ("joint_angles", joint_angles)) if v is not None} or None
        kwargs = {"options": options, "record_qpos": record_qpos, "state_info": _STATE_INFO, "step_info": _STEP_INFO}
        return generic.record_episode(self, agent, env, seed, **kwargs)

    def check(self, agent, episodes: int | None = None, seed: int = 0, stop_early: bool = False) -> dict:
        """The bar of :data:`BALL_BALANCE`: a mean greedy return of at least ``mean_return`` over
        ``episodes`` random resets (the bar's unless given) of the nominal ball, the ball on the
        plate in every one, and from ``start`` (m), with the arm at its nominal pose (the
        original's simulation), the ball within ``final_distance`` (m) of the centre at the end;
        all on one :meth:`make_env` env. ``stop_early``: stop at the first drop."""
        bar = self.bar
        episodes = bar.episodes if episodes is None else episodes
        env = self.make_env()
        u = env.unwrapped
        try:
            runs = self.runs(agent, env, episodes, seed, 0 if stop_early else None)
            nominal = (u.Q6_NOMINAL, u.Q7_NOMINAL)
            start = self.simulate(agent, env=env, seed=seed, ball_position=bar["start"], joint_angles=nominal)
        finally:
            env.close()
        returns = [r["return"] for r in runs]
        final_distance = float(np.linalg.norm(start["ball_xy"][-1]))
        passed = float(np.mean(returns)) >= bar["mean_return"] and not any(r["fell"] for r in runs) and not start["fell"]
        passed = passed and final_distance <= bar["final_distance"]
        return {
            "passed": bool(passed),
            "episodes": len(runs),
            "mean_return": float(np.mean(returns)),
            "min_return": float(np.min(returns)),
            "falls": int(sum(r["fell"] for r in runs)),
            "returns": returns,
            "final_distance_from_0.1_-0.1": final_distance,
        }

    def trajectory_of(self, run: dict, model):
        """A :class:`~course_lib.viz.recording.Trajectory` of a :meth:`simulate` run (with
        ``record_qpos=True``).

        Row 0 is the state after the reset, row ``k + 1`` the state after step ``k``. Series:
        ``obs/<name>`` for each of the 22 observations (:data:`OBSERVATION_NAMES`),
        ``action/tau6``, ``action/tau7`` (normalised), ``reward/<term>`` for each of
        :data:`REWARD_TERMS` (``reward/ball_reward``, ``reward/plate_penalty``,
        ``reward/control_penalty``, signed: they sum to ``reward/total``), ``reward/total``
        (:func:`~course_lib.lessons.generic.trajectory_of`), and the lesson's own ``plate/roll``,
        ``plate/pitch``, ``plate/yaw`` (rad), ``ball/x``, ``ball/y`` (m, on the plate). What step
        ``k`` did (its action, its reward) is stored on row ``k + 1``, with the state it led to;
        row 0 holds NaN there. Path ``ball``: the ball's centre in the world frame, one point per
        row.
        """
        angles = np.asarray(run["plate_angles"], dtype=float)
        series = {f"plate/{name}": angles[:, i] for i, name in enumerate(("roll", "pitch", "yaw"))}
        xy = np.asarray(run["ball_xy"], dtype=float)
        series.update({"ball/x": xy[:, 0], "ball/y": xy[:, 1]})
        return generic.trajectory_of(self, run, model, series=series, paths=("ball",))

    def plot_run(self, run: dict):
        """The lesson's figure of one :meth:`simulate` episode: the ball's path on the plate."""
        from .ball_balance_figures import plot_ball_path

        return plot_ball_path(run, KinovaBallBalanceEnv.PLATE_HALF_SIZE)


class RobustBallBalanceLesson(BallBalanceLesson):
    """Lesson 1's second record, :data:`BALL_BALANCE_ROBUST`: the ball lesson whose bar is
    passed on each of several balls (:meth:`check`)."""

    def check(
        self, agent, episodes: int | None = None, seed: int = 0, stop_early: bool = False, balls: dict | None = None
    ) -> dict:
        """The bar of :data:`BALL_BALANCE_ROBUST`: for each of its balls (:data:`ROBUST_BALLS`), a
        mean greedy return of at least ``mean_return`` over ``episodes`` random resets (the bar's
        unless given) and the ball on the plate in every one. Each ball is that ball at every
        reset: a :meth:`make_env` env with ``randomize_ball=False`` and the ball's keywords (the
        record's ranges of training balls then play no part). ``stop_early``: stop at the first
        ball that fails. ``balls``: other balls, ``{label: env keywords}`` (e.g. ``{**ROBUST_BALLS,
        **HEAVY_BALLS}``), scored the same way."""
        bar = self.bar
        episodes = bar.episodes if episodes is None else episodes
        balls = {label: ROBUST_BALLS[label] for label in bar["balls"]} if balls is None else dict(balls)
        if not balls:
            raise ValueError("balls: give at least one ball, {label: env keywords}.")
        per_ball = {}
        for label, kwargs in balls.items():
            env = self.make_env(randomize_ball=False, **kwargs)  # this ball, not a training draw
            report = self.score(agent, env, episodes, seed, max_falls=0)
            per_ball[label] = {key: report[key] for key in ("passed", "mean_return", "min_return", "falls")}
            if stop_early and not report["passed"]:
                break
        passed = all(b["passed"] for b in per_ball.values())
        return {
            "passed": bool(passed),
            "episodes": episodes * len(per_ball),
            "balls": per_ball,
            "mean_return": float(np.mean([b["mean_return"] for b in per_ball.values()])),
            "falls": int(sum(b["falls"] for b in per_ball.values())),
        }


#: Lesson 1's 3-D view (the plate and the arm, from above) and recording plots, for both its agents.
_BALL_VIEW = {"target_body": "plate", "distance": 1.1, "direction": (0.6, -1.0, 0.8)}
_BALL_PLOTS = {"ball on the plate (m)": ["obs/ball_x", "obs/ball_y"], "torques (normalised)": ["action/tau6", "action/tau7"]}
_BALL_LESSON = {
    "env_id": "course_lib/KinovaBallBalance-v0",
    "env_class": KinovaBallBalanceEnv,
    "algorithm": "sac",
    "notebook": "01_ball_balance_sac.ipynb",
    "observation_names": OBSERVATION_NAMES,
    "action_names": ACTION_NAMES,
    "view": _BALL_VIEW,
    "plots": _BALL_PLOTS,
}

#: Lesson 1's record: the nominal ping-pong ball.
BALL_BALANCE = BallBalanceLesson(
    name="ball_balance",
    title="Kinova Gen3 ball balance",
    pretrained="ball_balance_sac",
    bar=Bar(
        "mean greedy return >= {mean_return} over {episodes} random resets, the ball on the plate in every one, "
        "and from {start} m, the arm at its nominal pose, the ball ends within {final_distance} m of the centre",
        episodes=20,
        thresholds={
            "mean_return": 700.0,
            "start": (0.1, -0.1),  # the original's user-specified start of the ball (m)
            "final_distance": 0.01,  # m from the centre at the end, from that start
        },
    ),
    training_minutes=(15, 30),
    stages=(
        Stage(
            "sac",
            "SAC from scratch until the agent passes the bar, and again on 20 more resets",
            until="bar",
            confirm=20,
            minutes=(15, 30),
        ),
    ),
    **_BALL_LESSON,
)
#: Lesson 1's second record: any ball, a new one at every reset.
BALL_BALANCE_ROBUST = RobustBallBalanceLesson(
    name="ball_balance_robust",
    title="Kinova Gen3 ball balance, any ball",
    pretrained="ball_balance_sac_robust",
    bar=Bar(
        "mean greedy return >= {mean_return} and the ball on the plate in every one of {episodes} random resets, "
        "for each of these balls: {balls}",
        episodes=10,
        thresholds={"mean_return": 700.0, "balls": tuple(ROBUST_BALLS)},
    ),
    training_minutes=(7, 15),
    stages=(
        Stage(
            "sac",
            "SAC from scratch on a new ball at every reset until it passes the bar, and on 30 more",
            until="bar",
            confirm=30,
            minutes=(7, 15),
        ),
    ),
    # balls a little beyond the bar's on both sides, so that its extremes are not the edge of training
    env_kwargs={"randomize_ball": True, "ball_mass_range": (0.4, 2.5), "ball_radius_range": (0.7, 1.3)},
    config="ball_balance_robust",
    **_BALL_LESSON,
)
LESSON_RECORDS = (BALL_BALANCE, BALL_BALANCE_ROBUST)
#: The records' work, bound to them: ``simulate`` (one recorded greedy episode, on the nominal
#: ball unless given an env), ``evaluate`` (the bar of :data:`BALL_BALANCE`), ``evaluate_robust``
#: (that of :data:`BALL_BALANCE_ROBUST`), ``trajectory_of`` and ``plot_run`` (the ball's path on
#: the plate); and one greedy episode of the nominal ball and its viewer trajectory, ``(run,
#: trajectory)`` (keywords: :meth:`BallBalanceLesson.simulate`'s, e.g. ``ball_position``), and its
#: 3-D replay framed on the plate: :meth:`~course_lib.lessons.Lesson.recording` and
#: :meth:`~course_lib.lessons.Lesson.show_3d` of :data:`BALL_BALANCE`.
simulate, evaluate, evaluate_robust = BALL_BALANCE.simulate, BALL_BALANCE.check, BALL_BALANCE_ROBUST.check
trajectory_of, plot_run = BALL_BALANCE.trajectory_of, BALL_BALANCE.plot_run
record_episode, show_3d = BALL_BALANCE.recording, BALL_BALANCE.show_3d
#: The nominal ball's env, :meth:`~course_lib.lessons.Lesson.make_env` of :data:`BALL_BALANCE`.
make_env = BALL_BALANCE.make_env
