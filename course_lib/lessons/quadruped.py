"""Lesson 2 helpers: greedy rollouts of the walking quadruped and its success bar."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

__all__ = ["ENV_ID", "make_env", "simulate", "evaluate"]

ENV_ID = "course_lib/QuadrupedWalk-v0"
BAR_MEAN_RETURN = 190.0  # the older example's bar, over 10 greedy episodes
BAR_BEST_RETURN = 300.0  # the current example's bar, on the best of them
BAR_TRAVEL = 2.0  # m forward in 10 s


def make_env(**kwargs) -> gym.Env:
    return gym.make(ENV_ID, **kwargs)


def simulate(agent, env: gym.Env | None = None, seed: int | None = 0, record_qpos: bool = False) -> dict:
    """One greedy episode. Arrays over steps: ``t``, ``obs``, ``action``, ``reward``, the reward
    terms, ``torso_position``, ``torso_rpy``; and ``return``, ``steps``, ``fell``,
    ``termination_reason``, ``travel`` (forward distance, m) and, if asked, ``qpos``."""
    env = env or make_env()
    obs, info = env.reset(seed=seed)
    u = env.unwrapped
    rec = {"t": [info["time"]], "obs": [obs], "torso_position": [info["torso_position"]], "torso_rpy": [info["torso_orientation_rpy"]]}
    rec.update({k: [] for k in ("action", "reward", "terms")})
    qpos = [u.data.qpos.copy()] if record_qpos else []
    terminated = truncated = False
    while not (terminated or truncated):
        action, _ = agent.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        rec["t"].append(info["time"]), rec["obs"].append(obs), rec["action"].append(action), rec["reward"].append(reward)
        rec["torso_position"].append(info["torso_position"]), rec["torso_rpy"].append(info["torso_orientation_rpy"])
        rec["terms"].append({k: v for k, v in info.items() if isinstance(v, float) and k != "time"})
        if record_qpos:
            qpos.append(u.data.qpos.copy())
    out = {k: np.asarray(v) for k, v in rec.items() if k != "terms"}
    for name in rec["terms"][0] if rec["terms"] else []:
        out[name] = np.array([row[name] for row in rec["terms"]])
    if record_qpos:
        out["qpos"] = np.array(qpos)
    travel = float(out["torso_position"][-1][0] - out["torso_position"][0][0])
    out.update(
        {
            "return": float(np.sum(rec["reward"])),
            "steps": len(rec["reward"]),
            "fell": bool(terminated),
            "termination_reason": info.get("termination_reason"),
            "travel": travel,
        }
    )
    return out


def evaluate(agent, episodes: int = 10, seed: int = 0) -> dict:
    """The lesson's bar: mean greedy return >= 190 and best >= 300 over ``episodes`` random resets,
    no falls, and at least 2 m forward in every episode."""
    env = make_env()
    try:
        runs = [simulate(agent, env=env, seed=seed + i) for i in range(episodes)]
    finally:
        env.close()
    returns = [r["return"] for r in runs]
    travel = [r["travel"] for r in runs]
    passed = (
        float(np.mean(returns)) >= BAR_MEAN_RETURN
        and max(returns) >= BAR_BEST_RETURN
        and not any(r["fell"] for r in runs)
        and min(travel) >= BAR_TRAVEL
    )
    return {
        "passed": bool(passed),
        "episodes": episodes,
        "mean_return": float(np.mean(returns)),
        "best_return": float(max(returns)),
        "falls": int(sum(r["fell"] for r in runs)),
        "min_travel_m": float(min(travel)),
        "returns": returns,
        "termination_reasons": [r["termination_reason"] for r in runs],
    }
