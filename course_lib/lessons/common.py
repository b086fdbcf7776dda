"""What the lessons share: random streams, the 3-D replay, and the walking lessons' bar, views,
push test and reward comparison on :func:`~course_lib.lessons.generic.record_episode`'s episodes."""

from __future__ import annotations

import numpy as np

from ..envs.legged import LeggedRobotEnv
from .generic import record_episode, trajectory_of
from .record import WALKING_BAR, Bar, entry_point_of

__all__ = [
    "BAR_ACTION_NOISE",
    "ORIGINAL_REWARD_KWARGS",
    "comparison_table",
    "evaluate_walking",
    "fix_random_streams",
    "push_test",
    "restore_random_streams",
    "reward_comparison",
    "show_3d",
    "walking_bar",
    "walking_lesson",
    "walking_record_fields",
    "walking_report",
]


def fix_random_streams(seed: int = 0) -> dict:
    """Seed Python's ``random``, NumPy's global generator and PyTorch; return their previous states.

    Pass the returned dict to :func:`restore_random_streams` to continue as if the streams had
    never been fixed (the notebook does this at its end). Environments and SB3 agents keep their
    own generators: they are seeded by ``env.reset(seed=...)`` and ``build_agent(..., seed=...)``.
    """
    import random

    import torch

    state = {"python": random.getstate(), "numpy": np.random.get_state(), "torch": torch.get_rng_state()}
    if torch.cuda.is_available():
        state["cuda"] = torch.cuda.get_rng_state_all()
    random.seed(seed)
    np.random.seed(seed)
    torch.manual_seed(seed)  # also seeds every CUDA device
    return state


def restore_random_streams(state: dict) -> None:
    """Put the streams back where :func:`fix_random_streams` found them."""
    import random

    import torch

    random.setstate(state["python"])
    np.random.set_state(state["numpy"])
    torch.set_rng_state(state["torch"])
    if "cuda" in state and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(state["cuda"])


def show_3d(model, trajectory, html_path=None, live: bool = False, height: int = 420, camera: dict | None = None):
    """Replay ``trajectory`` in a meshcat scene; optionally write it as a self-contained HTML file.

    Returns a display object for a notebook cell: the scene embedded as static HTML (no server, no
    internet), or with ``live=True`` the live viewer (an iframe onto a local meshcat server). The
    view opens at the first frame, framed on the robot (``camera``: keyword arguments of
    :meth:`~course_lib.viz.meshcat_viz.MeshcatScene.frame_camera`, e.g. the lesson's). Never
    waits for a browser. When meshcat is missing or its server cannot start, prints why and
    returns ``None`` (the HTML file is still written when it can be).
    """
    from ..viz.meshcat_viz import MeshcatScene, ViewerUnavailable, try_show

    try:
        scene = MeshcatScene(model)
        scene.replay(trajectory, camera=camera)
        if html_path is not None:
            print(f"3-D replay written to {scene.to_html(html_path)} (opens offline in any browser)")
    except ViewerUnavailable as exc:
        print(f"3-D view not shown: {exc}")
        return None
    return try_show(scene, height=height, static=not live)


#: The relative action noise of the walking bar's second pass (``action_noise`` of
#: :func:`~course_lib.lessons.generic.record_episode`).
BAR_ACTION_NOISE = 1e-6
#: The legged envs' keywords that set the course's added reward terms to 0, the original's
#: reward: the envs' own (:attr:`~course_lib.envs.legged.LeggedRobotEnv.ORIGINAL_REWARD_KWARGS`).
ORIGINAL_REWARD_KWARGS = LeggedRobotEnv.ORIGINAL_REWARD_KWARGS


def walking_report(runs: list[dict], mean_return: float, best_return: float, travel: float, max_falls: int) -> dict:
    """The walking bar over recorded runs: at most ``max_falls`` falls, mean and best
    ``original_return`` at least ``mean_return`` / ``best_return``, and every episode that runs
    to the time limit walks at least ``travel`` m forward."""
    returns = [r["original_return"] for r in runs]
    full = [r for r in runs if not r["fell"]]
    distances = [r["travel"] for r in full]
    falls = len(runs) - len(full)
    speeds = [r["travel"] / (r["t"][-1] - r["t"][0]) for r in full]
    passed = (
        falls <= max_falls
        and float(np.mean(returns)) >= mean_return
        and max(returns) >= best_return
        and (not distances or min(distances) >= travel)
    )
    reasons: dict[str, int] = {}
    for r in runs:
        if r["fell"]:
            reasons[r["termination_reason"]] = reasons.get(r["termination_reason"], 0) + 1
    return {
        "passed": bool(passed),
        "episodes": len(runs),
        "falls": falls,
        "fall_rate": falls / len(runs),
        "fall_reasons": reasons,
        "fall_steps": [r["steps"] for r in runs if r["fell"]],
        "mean_return": float(np.mean(returns)),
        "best_return": float(max(returns)),
        "min_return": float(min(returns)),
        "mean_return_course_reward": float(np.mean([r["return"] for r in runs])),
        "min_travel_m": float(min(distances)) if distances else float("nan"),
        "mean_speed_m_s": float(np.mean(speeds)) if speeds else float("nan"),
        "returns": returns,
        "travel_m": [r["travel"] for r in runs],
        "termination_reasons": [r["termination_reason"] for r in runs],
    }


def evaluate_walking(
    agent,
    simulate,
    make_env,
    episodes: int,
    seed: int,
    mean_return: float,
    best_return: float,
    travel: float,
    max_falls: int,
    action_noise: float = BAR_ACTION_NOISE,
    stop_early: bool = False,
) -> dict:
    """A walking lesson's bar, over ``episodes`` random resets (seeds ``seed, seed + 1, ...``),
    counted with the original's reward terms (:func:`walking_report`), and again on the same
    resets with a relative action noise of ``action_noise`` (``report["noisy"]``; 0 skips it).
    ``passed`` holds when both pass. ``stop_early``: stop at the first fall past ``max_falls``
    (the report then counts the episodes run; for checks during training)."""
    env = make_env()

    def one_pass(noise: float) -> dict:
        runs, falls = [], 0
        for i in range(episodes):
            runs.append(simulate(agent, env=env, seed=seed + i, action_noise=noise))
            falls += runs[-1]["fell"]
            if stop_early and falls > max_falls:
                break
        return walking_report(runs, mean_return, best_return, travel, max_falls)

    try:
        report = {**one_pass(0.0), "seed": seed}
        if action_noise and not (stop_early and not report["passed"]):
            report["noisy"] = {"action_noise": action_noise, **one_pass(action_noise)}
            report["passed"] = report["passed"] and report["noisy"]["passed"]
    finally:
        env.close()
    return report


def push_test(
    agent,
    simulate,
    make_env,
    forces,
    episodes: int = 3,
    seed: int = 0,
    at: float = 3.0,
    duration: float = 0.1,
    body: str = "torso",
) -> dict:
    """Push the walking robot sideways and count how often it keeps walking.

    For each force in ``forces`` (N, along +y, the robot's left), ``episodes`` greedy episodes
    on ``make_env()``'s env, recorded by ``simulate`` (a lesson's, with the per-state hook
    ``on_state`` that pushes; reset seeds ``seed, seed + 1, ...``): ``duration`` s after ``at`` s the force acts on
    ``body``'s centre of mass (MuJoCo's ``data.xfrc_applied``), then stops. Returns
    ``{"force_N": [...], "kept_walking": [[bool, ...], ...], "recovery_rate": [...],
    "termination_reasons": [[...], ...], "impulse_N_s": [...]}``; an episode counts as kept
    walking when it runs to the time limit.
    """
    import mujoco

    forces = [float(f) for f in forces]
    if not forces or not all(np.isfinite(forces)):
        raise ValueError(f"forces must be finite numbers (N), got {forces!r}.")
    if episodes < 1 or duration <= 0.0 or at < 0.0:
        raise ValueError("push_test needs episodes >= 1, duration > 0 and at >= 0.")
    env = make_env()
    u = env.unwrapped
    body_id = mujoco.mj_name2id(u.model, mujoco.mjtObj.mjOBJ_BODY, body)
    if body_id < 0:
        raise ValueError(f"the model has no body {body!r}.")

    def pushing(force):  # the per-state hook: the force for the coming step, from the time now
        def push(step, obs, info):
            u.data.xfrc_applied[body_id, 1] = force if at <= u.data.time < at + duration else 0.0

        return push

    kept, reasons = [], []
    try:
        for force in forces:
            row, why = [], []
            for i in range(episodes):
                run = simulate(agent, env=env, seed=seed + i, on_state=pushing(force))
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


def reward_comparison(agents: dict, simulate, make_env, episodes: int = 10, seed: int = 0, gamma: float = 0.99) -> dict:
    """Score each agent of ``{label: agent}`` under the original's reward and the course's.

    The same ``episodes`` greedy episodes each (reset seeds ``seed, seed + 1, ...``); for each
    agent: ``falls``, ``speed_m_s`` (mean over the episodes that run their full time),
    ``original_return`` and ``course_return`` (means of the two returns), and
    ``original_discounted`` and ``course_discounted``: the rewards summed with the discount
    ``gamma`` from the reset, which is what an agent trained with that discount maximises. A fall
    late in an episode costs the original's discounted return almost nothing (0.99**350 = 0.03).
    """
    env = make_env()
    out = {}
    try:
        for label, agent in agents.items():
            runs = [simulate(agent, env=env, seed=seed + i) for i in range(episodes)]
            full = [r for r in runs if not r["fell"]]
            disc = lambda rewards: float(np.polyval(np.asarray(rewards, dtype=float)[::-1], gamma)) if len(rewards) else 0.0  # noqa: E731
            out[label] = {
                "falls": sum(r["fell"] for r in runs),
                "episodes": episodes,
                "speed_m_s": float(np.mean([r["travel"] / (r["t"][-1] - r["t"][0]) for r in full])) if full else float("nan"),
                "original_return": float(np.mean([r["original_return"] for r in runs])),
                "course_return": float(np.mean([r["return"] for r in runs])),
                "original_discounted": float(np.mean([disc(r["original_rewards"]) for r in runs])),
                "course_discounted": float(np.mean([disc(r["reward"]) for r in runs])),
            }
    finally:
        env.close()
    return out


def comparison_table(scores: dict) -> str:
    """A text table of :func:`reward_comparison`, one row per agent."""
    head = f"{'agent':<28}{'falls':>8}{'speed m/s':>11}{'original':>10}{'course':>9}{'orig. disc.':>13}{'course disc.':>14}"
    rows = [head]
    for label, s in scores.items():
        rows.append(
            f"{label:<28}{s['falls']:>4}/{s['episodes']:<3}{s['speed_m_s']:>11.2f}{s['original_return']:>10.1f}"
            f"{s['course_return']:>9.1f}{s['original_discounted']:>13.1f}{s['course_discounted']:>14.1f}"
        )
    return "\n".join(rows)


def course_reward_stage(summary: str, minutes: tuple[float, float]):
    """A walking lesson's last stage: from the stage before's walker, on the course's reward (the
    fall costs), until the agent passes the bar and the bar again on 300 more resets."""
    from .recipe import Stage

    return Stage("course_reward", summary, warm_start=True, until="bar", confirm=300, minutes=minutes)


def walking_bar(max_falls: int, mean_return: float, best_return: float, travel: float, episodes: int = 100):
    """A walking lesson's :class:`~course_lib.lessons.Bar` (:data:`~course_lib.lessons.WALKING_BAR`),
    with the relative action noise :data:`BAR_ACTION_NOISE` of its second pass."""
    thresholds = {
        "max_falls": max_falls,
        "mean_return": mean_return,
        "best_return": best_return,
        "travel": travel,
        "action_noise": BAR_ACTION_NOISE,
    }
    return Bar(WALKING_BAR, episodes=episodes, thresholds=thresholds)


def walking_record_fields(env_class, simulate, evaluate, trajectory_of, observation_names, side_angle: str) -> dict:
    """The :class:`~course_lib.lessons.Lesson` keywords the walking lessons share: the env's
    registration, the lesson's ``simulate``, ``evaluate`` and ``trajectory_of``, the names
    (actions: the env's joints; reward terms: the env's), the original's reward (the env's
    ``ORIGINAL_REWARD_KWARGS``), and the recording's key plots (height, pitch and ``side_angle``,
    speed) following the torso."""
    return {
        "entry_point": entry_point_of(env_class),
        "max_episode_steps": env_class.MAX_STEPS,
        "check": evaluate,
        "simulate": simulate,
        "trajectory_of": trajectory_of,
        "observation_names": observation_names,
        "action_names": env_class.JOINTS,
        "reward_terms": env_class.REWARD_TERMS,
        "original_reward": env_class.ORIGINAL_REWARD_KWARGS,
        "plots": {
            "torso height (m)": ["torso/z"],
            f"torso pitch and {side_angle} (rad)": ["torso/pitch", f"torso/{side_angle}"],
            "forward velocity (m/s)": ["reward/forward_velocity"],
        },
        "track": "torso",
    }


#: The walking runs' torso series, recorded from ``info`` once per state: ``{key: info key}``.
_TORSO_INFO = {"torso_position": "torso_position", "torso_rpy": "torso_orientation_rpy"}


def walking_lesson(lesson, make_env, env_class):
    """A walking lesson's functions, bound to its env and to its record (``lesson()`` returns
    it; the module defines the record last): ``(simulate, evaluate, trajectory_of, push_test,
    reward_comparison)``.

    * ``simulate(agent, env=None, seed=0, record_qpos=False, action_noise=0.0, on_state=None)``:
      one greedy episode, :func:`~course_lib.lessons.generic.record_episode` of the record (see
      it for the keys and the options), with ``torso_position`` (m) and ``torso_rpy`` (rad) of
      every state, ``original_rewards`` (the sum of ``env_class.ORIGINAL_REWARD_TERMS`` per step),
      ``original_return`` (their sum over the episode: the return the bar counts) and ``travel``
      (the torso's forward distance from the reset's state to the last, m);
    * ``evaluate(agent, episodes=None, seed=0, action_noise=None, stop_early=False)``:
      :func:`evaluate_walking` over the bar's episodes and action noise unless given;
    * ``trajectory_of(run, model)``: :func:`~course_lib.lessons.generic.trajectory_of` of the
      record with ``torso/roll``, ``torso/pitch``, ``torso/yaw`` (rad), ``torso/x``,
      ``torso/y``, ``torso/z`` (m) and the path ``torso`` (the torso's centre in the world);
    * ``push_test(agent, forces, episodes=3, seed=0, at=3.0, duration=0.1)``: :func:`push_test`
      on the lesson's env;
    * ``reward_comparison(agents, episodes=10, seed=0, gamma=0.99)``: :func:`reward_comparison`.
    """
    original = env_class.ORIGINAL_REWARD_TERMS

    def simulate(agent, env=None, seed: int | None = 0, record_qpos: bool = False, action_noise: float = 0.0, on_state=None):
        kwargs = {"record_qpos": record_qpos, "action_noise": action_noise, "on_state": on_state}
        run = record_episode(lesson(), agent, env, seed, state_info=_TORSO_INFO, **kwargs)
        position = run["torso_position"]
        run["original_rewards"] = np.sum([run[t] for t in original], axis=0) if run["steps"] else np.zeros(0)
        run["original_return"] = float(np.sum(run["original_rewards"]))
        run["travel"] = float(position[-1][0] - position[0][0])
        return run

    def evaluate(agent, episodes: int | None = None, seed: int = 0, action_noise: float | None = None, stop_early=False) -> dict:
        bar = lesson().bar
        t = bar.thresholds
        return evaluate_walking(
            agent,
            simulate,
            make_env,
            bar.episodes if episodes is None else episodes,
            seed,
            t["mean_return"],
            t["best_return"],
            t["travel"],
            t["max_falls"],
            t["action_noise"] if action_noise is None else action_noise,
            stop_early,
        )

    def walking_trajectory(run: dict, model):
        rpy, xyz = np.asarray(run["torso_rpy"], dtype=float), np.asarray(run["torso_position"], dtype=float)
        series = {f"torso/{name}": rpy[:, i] for i, name in enumerate(("roll", "pitch", "yaw"))}
        series.update({f"torso/{name}": xyz[:, i] for i, name in enumerate("xyz")})
        return trajectory_of(lesson(), run, model, series=series, paths=("torso",))

    def lesson_push_test(agent, forces, episodes: int = 3, seed: int = 0, at: float = 3.0, duration: float = 0.1) -> dict:
        return push_test(agent, simulate, make_env, forces, episodes=episodes, seed=seed, at=at, duration=duration)

    def lesson_reward_comparison(agents: dict, episodes: int = 10, seed: int = 0, gamma: float = 0.99) -> dict:
        return reward_comparison(agents, simulate, make_env, episodes=episodes, seed=seed, gamma=gamma)

    simulate.__doc__ = "One greedy episode (see course_lib.lessons.common.walking_lesson)."
    evaluate.__doc__ = "The lesson's walking bar (see course_lib.lessons.common.evaluate_walking and the record's bar)."
    walking_trajectory.__name__ = walking_trajectory.__qualname__ = "trajectory_of"
    walking_trajectory.__doc__ = (
        "The 3-D viewers' trajectory of a simulate(..., record_qpos=True) run (see course_lib.lessons.common.walking_lesson)."
    )
    for f, base in ((lesson_push_test, push_test), (lesson_reward_comparison, reward_comparison)):
        f.__name__ = f.__qualname__ = base.__name__
        f.__doc__ = f"{base.__doc__.splitlines()[0]} (the lesson's; see course_lib.lessons.common.{base.__name__})"
    return simulate, evaluate, walking_trajectory, lesson_push_test, lesson_reward_comparison
