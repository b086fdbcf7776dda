"""The walking lessons' record, :class:`WalkingLesson`: a :class:`~course_lib.lessons.Lesson` of a
legged robot (a :class:`~course_lib.envs.legged.LeggedRobotEnv`) whose methods are the lessons'
work, done from the record's own data (its env class, bar and names): the recorded episode, the
bar, the 3-D trajectory, the push test and the comparison of rewards."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import generic
from .common import walking_report
from .record import Lesson

__all__ = ["WalkingLesson"]

#: The body the walking lessons follow, plot and push: the robot's torso.
_TORSO = "torso"
#: The walking runs' torso series, recorded from ``info`` once per state: ``{key: info key}``.
_TORSO_INFO = {"torso_position": "torso_position", "torso_rpy": "torso_orientation_rpy"}


@dataclass(frozen=True, kw_only=True)
class WalkingLesson(Lesson):
    """A walking robot's lesson: a :class:`~course_lib.lessons.Lesson` whose env class is a legged
    robot's, that declares the torso angle its recording plots beside the pitch, and takes the
    rest from the env.

    From ``env_class`` where they are not given (``None``), besides what every
    :class:`~course_lib.lessons.Lesson` takes from it (``entry_point``, ``max_episode_steps``,
    ``reward_terms``): ``action_names`` (its ``JOINTS``), ``original_reward`` (its
    ``ORIGINAL_REWARD_KWARGS``) and ``plots``: the torso's height, its pitch and ``side_angle``,
    and the forward velocity. ``track`` is the torso.

    Its work, done from the record's data: :meth:`simulate` (the recorded episode with the
    torso's series, the original's rewards and the travel), :meth:`check` (the walking bar, with
    and without the action noise) and :meth:`trajectory_of` (with the torso's series and path),
    which override :class:`~course_lib.lessons.Lesson`'s, and the walking lessons' own
    :meth:`push_test` and :meth:`reward_comparison`. A walking lesson with a figure or a
    baseline of its own is a subclass of this one, in its lesson module.
    """

    side_angle: str  # the torso angle plotted beside the pitch: "roll" or "yaw"
    action_names: tuple[str, ...] | None = None  # None: env_class.JOINTS (env_class: a LeggedRobotEnv subclass)
    track: str | None = _TORSO

    def __post_init__(self):
        super().__post_init__()
        env = self.env_class
        self._derive_from_env(
            action_names=env.JOINTS,
            original_reward=env.ORIGINAL_REWARD_KWARGS,
            plots={
                "torso height (m)": [f"{_TORSO}/z"],
                f"torso pitch and {self.side_angle} (rad)": [f"{_TORSO}/pitch", f"{_TORSO}/{self.side_angle}"],
                "forward velocity (m/s)": ["reward/forward_velocity"],
            },
        )

    def simulate(
        self, agent, env=None, seed: int | None = 0, record_qpos: bool = False, action_noise: float = 0.0, on_state=None
    ) -> dict:
        """One greedy episode: :func:`~course_lib.lessons.generic.record_episode` of the record
        (see it for the keys and the options), with ``torso_position`` (m) and ``torso_rpy``
        (rad) of every state, ``original_rewards`` (the sum of the env class's
        ``ORIGINAL_REWARD_TERMS`` per step), ``original_return`` (their sum over the episode: the
        return the bar counts) and ``travel`` (the torso's forward distance from the reset's
        state to the last, m)."""
        kwargs = {"record_qpos": record_qpos, "action_noise": action_noise, "on_state": on_state}
        run = generic.record_episode(self, agent, env, seed, state_info=_TORSO_INFO, **kwargs)
        position = run["torso_position"]
        original = self.env_class.ORIGINAL_REWARD_TERMS
        run["original_rewards"] = np.sum([run[t] for t in original], axis=0) if run["steps"] else np.zeros(0)
        run["original_return"] = float(np.sum(run["original_rewards"]))
        run["travel"] = float(position[-1][0] - position[0][0])
        return run

    def check(
        self, agent, episodes: int | None = None, seed: int = 0, stop_early: bool = False, action_noise: float | None = None
    ) -> dict:
        """The walking bar (:data:`~course_lib.lessons.WALKING_BAR`, the thresholds of the
        record's ``bar``; call it as ``lesson.evaluate``) over ``episodes`` random resets (the
        bar's unless given; seeds ``seed, seed + 1, ...``) of :meth:`simulate`'s episodes on one
        :meth:`make_env` env, counted with the original's reward terms
        (:func:`~course_lib.lessons.common.walking_report`), and again on the same resets with a
        relative action noise of ``action_noise`` (the bar's unless given; ``report["noisy"]``; 0
        skips it). ``passed`` holds when both pass; ``report["seed"]`` is ``seed``.
        ``stop_early``: stop at the first fall past ``max_falls``, and skip the noisy pass where
        the first fails (the report then counts the episodes run; for checks during training)."""
        t = self.bar.thresholds
        episodes = self.bar.episodes if episodes is None else episodes
        action_noise = t["action_noise"] if action_noise is None else action_noise
        env = self.make_env()

        def one_pass(noise: float) -> dict:
            runs = self.runs(agent, env, episodes, seed, t["max_falls"] if stop_early else None, action_noise=noise)
            return walking_report(runs, t["mean_return"], t["best_return"], t["travel"], t["max_falls"])

        try:
            report = {**one_pass(0.0), "seed": seed}
            if action_noise and not (stop_early and not report["passed"]):
                report["noisy"] = {"action_noise": action_noise, **one_pass(action_noise)}
                report["passed"] = report["passed"] and report["noisy"]["passed"]
        finally:
            env.close()
        return report

    def trajectory_of(self, run: dict, model):
        """The 3-D viewers' trajectory of a ``simulate(..., record_qpos=True)`` run:
        :func:`~course_lib.lessons.generic.trajectory_of` of the record with ``torso/roll``,
        ``torso/pitch``, ``torso/yaw`` (rad), ``torso/x``, ``torso/y``, ``torso/z`` (m) and the
        path ``torso`` (the torso's centre in the world)."""
        rpy, xyz = np.asarray(run["torso_rpy"], dtype=float), np.asarray(run["torso_position"], dtype=float)
        series = {f"{_TORSO}/{name}": rpy[:, i] for i, name in enumerate(("roll", "pitch", "yaw"))}
        series.update({f"{_TORSO}/{name}": xyz[:, i] for i, name in enumerate("xyz")})
        return generic.trajectory_of(self, run, model, series=series, paths=(_TORSO,))

    def push_test(self, agent, forces, episodes: int = 3, seed: int = 0, at: float = 3.0, duration: float = 0.1) -> dict:
        """Push the walking robot sideways and count how often it keeps walking.

        For each force in ``forces`` (N, along +y, the robot's left), ``episodes`` greedy
        episodes on one :meth:`make_env` env, recorded by :meth:`simulate` with the per-state
        hook ``on_state`` that pushes (reset seeds ``seed, seed + 1, ...``): ``duration`` s after
        ``at`` s the force acts on the torso's centre of mass (MuJoCo's ``data.xfrc_applied``),
        then stops. Returns ``{"force_N": [...], "kept_walking": [[bool, ...], ...],
        "recovery_rate": [...], "termination_reasons": [[...], ...], "impulse_N_s": [...]}``; an
        episode counts as kept walking when it runs to the time limit. Forces that are not
        finite numbers, ``episodes < 1``, ``duration <= 0`` or ``at < 0`` are a ``ValueError``.
        """
        import mujoco

        forces = [float(f) for f in forces]
        if not forces or not all(np.isfinite(forces)):
            raise ValueError(f"forces must be finite numbers (N), got {forces!r}.")
        if episodes < 1 or duration <= 0.0 or at < 0.0:
            raise ValueError("push_test needs episodes >= 1, duration > 0 and at >= 0.")
        env = self.make_env()
        u = env.unwrapped
        body_id = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_BODY, _TORSO)
        if body_id < 0:
            raise ValueError(f"the model has no body {_TORSO!r}.")

        def pushing(force):  # the per-state hook: the force for the coming step, from the time now
            def push(step, obs, info):
                u.data.xfrc_applied[body_id, 1] = force if at <= u.data.time < at + duration else 0.0

            return push

        kept, reasons = [], []
        try:
            for force in forces:
                row, why = [], []
                for i in range(episodes):
                    run = self.simulate(agent, env=env, seed=seed + i, on_state=pushing(force))
                    u.data.xfrc_applied[body_id] = 0.0
                    row.append(not run["fell"])
                    why.append(run["termination_reason"])
                kept.append(row)
                reasons.append(why)
        finally:
            env.close()
        return {
            "force_N": forces,
            "impulse_N_s": [f * duration for f in forces],
            "kept_walking": kept,
            "recovery_rate": [float(np.mean(r)) for r in kept],
            "termination_reasons": reasons,
        }

    def reward_comparison(self, agents: dict, episodes: int = 10, seed: int = 0, gamma: float = 0.99) -> dict:
        """Score each agent of ``{label: agent}`` under the original's reward and the course's.

        The same ``episodes`` greedy episodes each (:meth:`simulate` on one :meth:`make_env` env,
        reset seeds ``seed, seed + 1, ...``); for each agent: ``falls``, ``episodes``,
        ``speed_m_s`` (mean over the episodes that run their full time, NaN where none does),
        ``original_return`` and ``course_return`` (means of the two returns), and
        ``original_discounted`` and ``course_discounted``: the rewards summed with the discount
        ``gamma`` from the reset, which is what an agent trained with that discount maximises. A
        fall late in an episode costs the original's discounted return almost nothing
        (0.99**350 = 0.03). :func:`~course_lib.lessons.common.comparison_table` prints it.
        """

        def discounted(rewards) -> float:
            return float(np.polyval(np.asarray(rewards, dtype=float)[::-1], gamma)) if len(rewards) else 0.0

        env = self.make_env()
        out = {}
        try:
            for label, agent in agents.items():
                runs = [self.simulate(agent, env=env, seed=seed + i) for i in range(episodes)]
                full = [r for r in runs if not r["fell"]]
                out[label] = {
                    "falls": sum(r["fell"] for r in runs),
                    "episodes": episodes,
                    "speed_m_s": float(np.mean([r["travel"] / (r["t"][-1] - r["t"][0]) for r in full])) if full else float("nan"),
                    "original_return": float(np.mean([r["original_return"] for r in runs])),
                    "course_return": float(np.mean([r["return"] for r in runs])),
                    "original_discounted": float(np.mean([discounted(r["original_rewards"]) for r in runs])),
                    "course_discounted": float(np.mean([discounted(r["reward"]) for r in runs])),
                }
        finally:
            env.close()
        return out
