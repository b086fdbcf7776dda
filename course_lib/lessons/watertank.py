"""Lesson 4: closed-loop step responses of the water tank, its record and the requirement check."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np

from ..envs.water_tank import TankParameters, WaterTankEnv, watertank_requirement
from . import generic
from .record import Bar, Lesson
from .stages import Stage

__all__ = [
    "WATERTANK",
    "WaterTankLesson",
    "LESSON_RECORDS",
    "OBSERVATION_NAMES",
    "make_env",
    "simulate",
    "evaluate",
    "plot_run",
    "steady_state_voltage",
    "mpc_reward_along",
    "format_metrics",
]

#: One name per entry of the 6-element observation (the table of ``WaterTankEnv``): the
#: reference now and one to four steps ago (m), and the level error (m).
OBSERVATION_NAMES = ("ref", "ref_prev1", "ref_prev2", "ref_prev3", "ref_prev4", "level_error")


def steady_state_voltage(h: float, p=TankParameters) -> float:
    """Pump voltage (V) that holds the level at ``h`` (m): inflow ``b V`` equals outflow ``a sqrt(h)``."""
    if h < 0:
        raise ValueError(f"A tank level is >= 0 m, got {h}.")
    return p.a * float(np.sqrt(h)) / p.b


def mpc_reward_along(reward, run: dict, ref: float, v_before: float) -> dict[str, np.ndarray]:
    """Score a recorded episode with an MPC-style reward, one value per step.

    Step ``k`` applied ``run["v"][k]`` and reached ``run["h"][k + 1]``, so it is scored as
    ``reward(y=h[k+1], ref_y=ref, mv=v[k], last_mv=v[k-1])``; the first step's previous voltage
    is ``v_before`` (e.g. :func:`steady_state_voltage` of the starting level).

    ``reward`` is a :class:`~course_lib.rewards.GeneratedMPCReward` (anything with
    ``terms(y, ref_y, mv, last_mv)`` returning a dict). Returns one array per term, plus
    ``"reward"`` (minus the sum of the terms) per step.
    """
    v = np.asarray(run["v"], dtype=float)
    h = np.asarray(run["h"], dtype=float)[1:]
    last = np.r_[v_before, v[:-1]]
    rows = [reward.terms(hk, ref, vk, lk) for hk, vk, lk in zip(h, v, last, strict=True)]
    out = {name: np.array([row[name] for row in rows]) for name in rows[0]}
    out["reward"] = -np.sum([out[name] for name in rows[0]], axis=0)
    return out


def format_metrics(metrics: dict) -> str:
    """One printable line from a run's requirement ``metrics`` (as :func:`simulate` returns them)."""
    m = metrics
    verdict = "meets the requirement" if m["meets_requirement"] else "violates the requirement"
    return (
        f"rise time {m['rise_time']:.2f} s, settling time {m['settling_time']:.2f} s, "
        f"overshoot {m['overshoot']:.1f} %, undershoot {m['undershoot']:.1f} %, "
        f"final level {m['final_value']:.3f} m: {verdict}"
    )


class WaterTankLesson(Lesson):
    """Lesson 4's record, :data:`WATERTANK`: a :class:`~course_lib.lessons.Lesson` whose episode
    is a step response with its requirement metrics (:meth:`simulate`), whose bar is that
    requirement (:meth:`requirement`, :meth:`check`) and whose figure is the response in its band
    (:meth:`plot_run`)."""

    def requirement(self, h0: float | None = None, hf: float | None = None):
        """The requirement the bar states, built from the bar's thresholds (the fields of a
        :class:`~course_lib.rewards.StepResponseSpec`); ``h0`` and ``hf``: the step from ``h0`` to
        ``hf`` m in place of the bar's ``initial_value`` and ``final_value``, with the same times
        and percentages."""
        from ..rewards import StepResponseSpec

        t = self.bar.thresholds
        h0, hf = t["initial_value"] if h0 is None else h0, t["final_value"] if hf is None else hf
        return StepResponseSpec(**{**t, "initial_value": h0, "final_value": hf})

    def simulate(self, agent, env: gym.Env | None = None, seed: int | None = 0) -> dict:
        """One greedy closed-loop episode, recorded by the course's one recorder
        (:func:`~course_lib.lessons.generic.record_episode`: ``t``, ``obs``, ``action``, each
        observation and action by name, ``reward``, each of the env's ``REWARD_TERMS``, its one
        term ``reward_penalty`` being the reward itself, ``return``, ...), with ``h`` (level, m,
        one per state: the reset's first), ``v`` (the pump voltage, one per step), ``xmin`` and
        ``xmax`` (the reward's band around the reference, one per step: -inf and inf for a
        reward without one) and the ``metrics`` (a dict) of the bar's requirement for the env's
        step (:meth:`requirement` from its ``h0`` to its ``hf``). On ``env``, or on a new
        :meth:`make_env` env, closed after.

        ``agent`` is anything with SB3's ``predict(obs, deterministic=...)``.
        """
        own = env is None
        env = self.make_env() if own else env
        try:
            u = env.unwrapped
            band = hasattr(u.reward_fn, "bounds")
            step_info = {"v": "voltage", **({"xmin": "xmin", "xmax": "xmax"} if band else {})}
            run = generic.record_episode(self, agent, env, seed, state_info={"h": "h"}, step_info=step_info, time_info="t")
        finally:
            if own:
                env.close()
        if not band:
            run["xmin"], run["xmax"] = np.full(run["steps"], -np.inf), np.full(run["steps"], np.inf)
        run["metrics"] = self.requirement(u.h0, u.hf).metrics(run["t"][1:], run["h"][1:]).as_dict()  # samples after each step
        return run

    def check(self, agent, episodes: int | None = None, seed: int = 0, stop_early: bool = False) -> dict:
        """The bar of :data:`WATERTANK`: in each of ``episodes`` greedy episodes (the bar's unless
        given; resets ``seed, seed + 1, ...``, each on a :meth:`make_env` env) the step response
        meets the bar's requirement (:meth:`requirement`, its ``metrics`` in :meth:`simulate`).
        ``stop_early``: stop at the first that does not."""
        episodes = self.bar.episodes if episodes is None else episodes
        runs = []
        for i in range(episodes):
            runs.append(self.simulate(agent, seed=seed + i))
            if stop_early and not runs[-1]["metrics"]["meets_requirement"]:
                break
        passed = all(run["metrics"]["meets_requirement"] for run in runs)
        return {
            "passed": bool(passed),
            "episodes": len(runs),
            "returns": [run["return"] for run in runs],
            "metrics": runs[0]["metrics"],
        }

    def plot_run(self, run: dict):
        """The lesson's figure of one :meth:`simulate` episode: the step response in the band of
        the bar's requirement (:meth:`requirement`)."""
        from .watertank_figures import plot_step_response

        return plot_step_response(run, self.requirement())


#: Lesson 4's record. The bar is the requirement itself: its thresholds are the fields of
#: :func:`watertank_requirement` (the requirement the env's reward is generated from), from which
#: :meth:`WaterTankLesson.requirement` builds the requirement that the check and the figure use.
WATERTANK = WaterTankLesson(
    name="watertank",
    title="Reward generation for a water tank",
    env_id="course_lib/WaterTank-v0",
    env_class=WaterTankEnv,  # its one reward term, reward_penalty: the generated reward (<= 0), outside the requirement's band
    algorithm="td3",
    pretrained="watertank_td3",
    notebook="04_watertank_reward_generation.ipynb",
    bar=Bar(
        "greedy step response meets the requirement: >= {percent_rise} % of the step by {rise_time} s, within "
        "{percent_settling} % of the step around {final_value} m from {settling_time} s on, overshoot <= "
        "{percent_overshoot} %, undershoot <= {percent_undershoot} %",
        episodes=1,
        thresholds=dataclasses.asdict(watertank_requirement()),
    ),
    observation_names=OBSERVATION_NAMES,
    action_names=("voltage",),
    training_minutes=(1, 5),
    stages=(Stage("td3", "TD3 from scratch on the generated reward, to the config's stop value", minutes=(1, 5)),),
)
LESSON_RECORDS = (WATERTANK,)
#: The record's work, bound to :data:`WATERTANK`: ``simulate`` (one closed-loop step response with
#: its metrics), ``evaluate`` (the record's ``check``: the requirement) and ``plot_run`` (the
#: response in its band).
simulate, evaluate, plot_run = WATERTANK.simulate, WATERTANK.check, WATERTANK.plot_run
#: The lesson's env, :meth:`~course_lib.lessons.Lesson.make_env` of :data:`WATERTANK`.
make_env = WATERTANK.make_env
