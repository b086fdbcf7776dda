"""What the lessons share: random streams, greedy legged-robot episodes, viewer series, 3-D replay."""

from __future__ import annotations

import numpy as np

__all__ = [
    "after_step",
    "episode_series",
    "evaluate_walking",
    "fix_random_streams",
    "legged_trajectory",
    "restore_random_streams",
    "show_3d",
    "simulate_legged",
]


def after_step(values) -> np.ndarray:
    """Per-step values (one row per step) as per-state rows: NaN first, step ``k`` on row ``k + 1``."""
    values = np.asarray(values, dtype=float)
    return np.concatenate([np.full((1, *values.shape[1:]), np.nan), values])


def episode_series(run: dict, observation_names, action_names, reward_terms) -> dict[str, np.ndarray]:
    """``obs/<name>``, ``action/<name>``, ``reward/<term>`` and ``reward/total`` series of a run,
    one row per state (what step ``k`` did sits on row ``k + 1``; row 0 holds NaN there)."""
    if "qpos" not in run:
        raise ValueError("the run has no qpos: record it with simulate(..., record_qpos=True) or use record_episode().")
    obs = np.asarray(run["obs"], dtype=float)
    if obs.ndim != 2 or obs.shape[1] != len(observation_names):
        raise ValueError(f"expected {len(observation_names)} observations per step, got shape {obs.shape}.")
    series = {f"obs/{name}": obs[:, i] for i, name in enumerate(observation_names)}
    actions = after_step(np.asarray(run["action"], dtype=float).reshape(-1, len(action_names)))
    series.update({f"action/{name}": actions[:, i] for i, name in enumerate(action_names)})
    series.update({f"reward/{term}": after_step(run[term]) for term in reward_terms})
    series["reward/total"] = after_step(run["reward"])
    return series


def simulate_legged(agent, env, seed, record_qpos: bool, reward_terms, action_dim: int) -> dict:
    """One greedy episode of a legged robot (see the lessons' ``simulate``)."""
    obs, info = env.reset(seed=seed)
    u = env.unwrapped
    rec = {"t": [info["time"]], "obs": [obs], "torso_position": [info["torso_position"]]}
    rec.update(torso_rpy=[info["torso_orientation_rpy"]], action=[], reward=[], **{k: [] for k in reward_terms})
    rec["qpos"] = [u.data.qpos.copy()] if record_qpos else []
    terminated = truncated = False
    while not (terminated or truncated):
        action, _ = agent.predict(obs, deterministic=True)
        obs, reward, terminated, truncated, info = env.step(action)
        for key, value in (("t", info["time"]), ("obs", obs), ("action", action), ("reward", reward)):
            rec[key].append(value)
        rec["torso_position"].append(info["torso_position"]), rec["torso_rpy"].append(info["torso_orientation_rpy"])
        for term in reward_terms:
            rec[term].append(info[term])
        if record_qpos:
            rec["qpos"].append(u.data.qpos.copy())
    out = {k: np.asarray(v, dtype=float) for k, v in rec.items() if k != "qpos" or record_qpos}
    out["action"] = out["action"].reshape(-1, action_dim)
    out.update(
        {
            "return": float(np.sum(rec["reward"])),
            "steps": len(rec["reward"]),
            "fell": bool(terminated),
            "termination_reason": info.get("termination_reason"),
            "travel": float(out["torso_position"][-1][0] - out["torso_position"][0][0]),
        }
    )
    return out


def legged_trajectory(run: dict, model, observation_names, action_names, reward_terms):
    """A viewer :class:`~course_lib.viz.recording.Trajectory` of a legged run: the shared series
    plus ``torso/roll|pitch|yaw`` (rad), ``torso/x|y|z`` (m) and the torso's world path."""
    from ..viz.recording import Trajectory

    series = episode_series(run, observation_names, action_names, reward_terms)
    rpy = np.asarray(run["torso_rpy"], dtype=float)
    series.update({f"torso/{name}": rpy[:, i] for i, name in enumerate(("roll", "pitch", "yaw"))})
    xyz = np.asarray(run["torso_position"], dtype=float)
    series.update({f"torso/{name}": xyz[:, i] for i, name in enumerate("xyz")})
    trajectory = Trajectory(times=run["t"], qpos=run["qpos"], series=series)
    trajectory.add_body_path(model, "torso")
    return trajectory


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


def show_3d(model, trajectory, html_path=None, live: bool = False, height: int = 420):
    """Replay ``trajectory`` in a meshcat scene; optionally write it as a self-contained HTML file.

    Returns a display object for a notebook cell: the scene embedded as static HTML (no server, no
    internet), or with ``live=True`` the live viewer (an iframe onto a local meshcat server). Never
    waits for a browser. When meshcat is missing or its server cannot start, prints why and
    returns ``None`` (the HTML file is still written when it can be).
    """
    from ..viz.meshcat_viz import MeshcatScene, ViewerUnavailable, try_show

    try:
        scene = MeshcatScene(model)
        scene.replay(trajectory)
        if html_path is not None:
            print(f"3-D replay written to {scene.to_html(html_path)} (opens offline in any browser)")
    except ViewerUnavailable as exc:
        print(f"3-D view not shown: {exc}")
        return None
    return try_show(scene, height=height, static=not live)


def evaluate_walking(agent, simulate, make_env, episodes: int, seed: int, mean_return: float, best_return: float, travel: float):
    """A walking lesson's bar: mean greedy return >= ``mean_return`` and best >= ``best_return``
    over ``episodes`` random resets (seeds ``seed, seed + 1, ...``), no falls, and at least
    ``travel`` m forward in every episode."""
    env = make_env()
    try:
        runs = [simulate(agent, env=env, seed=seed + i) for i in range(episodes)]
    finally:
        env.close()
    returns = [r["return"] for r in runs]
    distances = [r["travel"] for r in runs]
    falls = int(sum(r["fell"] for r in runs))
    passed = float(np.mean(returns)) >= mean_return and max(returns) >= best_return and falls == 0 and min(distances) >= travel
    return {
        "passed": bool(passed),
        "episodes": episodes,
        "mean_return": float(np.mean(returns)),
        "best_return": float(max(returns)),
        "falls": falls,
        "min_travel_m": float(min(distances)),
        "returns": returns,
        "travel_m": distances,
        "termination_reasons": [r["termination_reason"] for r in runs],
    }
