"""What the lessons share: random streams, the 3-D replay, and the walking lessons' bar, its
report and the table of their reward comparison (their record and its work:
:class:`~course_lib.lessons.walking.WalkingLesson`)."""

from __future__ import annotations

import numpy as np

from ..envs.legged import LeggedRobotEnv
from .record import WALKING_BAR, Bar

__all__ = [
    "BAR_ACTION_NOISE",
    "ORIGINAL_REWARD_KWARGS",
    "comparison_table",
    "course_reward_stage",
    "fix_random_streams",
    "restore_random_streams",
    "show_3d",
    "walking_bar",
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


def comparison_table(scores: dict) -> str:
    """A text table of a walking lesson's reward comparison
    (:meth:`~course_lib.lessons.walking.WalkingLesson.reward_comparison`), one row per agent."""
    head = f"{'agent':<28}{'falls':>8}{'speed m/s':>11}{'original':>10}{'course':>9}{'orig. disc.':>13}{'course disc.':>14}"
    rows = [head]
    for label, s in scores.items():
        rows.append(
            f"{label:<28}{s['falls']:>4}/{s['episodes']:<3}{s['speed_m_s']:>11.2f}{s['original_return']:>10.1f}"
            f"{s['course_return']:>9.1f}{s['original_discounted']:>13.1f}{s['course_discounted']:>14.1f}"
        )
    return "\n".join(rows)


def course_reward_stage(summary: str, minutes: tuple[float, float], confirm: int = 300):
    """A walking lesson's last stage: from the stage before's walker, on the course's reward (the
    fall costs), until the agent passes the bar and the bar again on ``confirm`` more resets
    (at most the bar's falls in all of them, with and without the action noise)."""
    from .stages import Stage

    return Stage("course_reward", summary, warm_start=True, until="bar", confirm=confirm, minutes=minutes)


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
