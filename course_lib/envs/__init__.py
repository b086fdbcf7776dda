"""The course's environments, one module each; ``register_envs`` registers them with Gymnasium."""

from __future__ import annotations

import gymnasium as gym

from .water_tank import WaterTankEnv

__all__ = ["ENV_SPECS", "WaterTankEnv", "register_envs"]  # MuJoCo envs load lazily, by entry point

#: env id -> (entry point, max_episode_steps). Registration lives in this one place, and so does
#: the time limit: Gymnasium's ``TimeLimit`` truncates after ``max_episode_steps`` (each env's
#: ``MAX_STEPS``); the envs never truncate themselves.
ENV_SPECS: dict[str, tuple[str, int]] = {
    "course_lib/WaterTank-v0": ("course_lib.envs.water_tank:WaterTankEnv", 100),
    "course_lib/KinovaBallBalance-v0": ("course_lib.envs.kinova_ball_balance:KinovaBallBalanceEnv", 1000),
    "course_lib/QuadrupedWalk-v0": ("course_lib.envs.quadruped:QuadrupedWalkEnv", 400),
    "course_lib/BipedWalk-v0": ("course_lib.envs.biped:BipedWalkEnv", 400),
}


def register_envs() -> None:
    """Register every course environment under the ``course_lib/`` namespace (idempotent)."""
    for env_id, (entry_point, max_steps) in ENV_SPECS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)
