"""A rod on a motorised hinge that should hang still: the env of the test's fifth lesson."""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from ._checks import real_keyword
from .mujoco_base import MujocoLessonEnv

__all__ = ["SwingEnv", "ENV_IDS"]


class SwingEnv(MujocoLessonEnv):
    """Keep a rod hanging still after a random push.

    Observation ``[cos(angle), sin(angle), angular velocity]``; action: the hinge torque in
    ``[-1, 1]`` N m. Reward per step: ``still = -still_weight * velocity**2`` and
    ``control = -control_weight * torque**2`` (``REWARD_TERMS``, summing to the reward). The
    episode never terminates; it is cut at ``MAX_STEPS``.

    Keywords: ``still_weight`` (default ``STILL_WEIGHT``), ``control_weight`` (default
    ``CONTROL_WEIGHT``).
    """

    MODEL_FILE = "swing/scene.xml"
    SAMPLE_TIME = 0.05
    MAX_STEPS = 100
    REWARD_TERMS = ("still", "control")
    REWARD_KEYWORDS = ("still_weight", "control_weight")
    STILL_WEIGHT = 0.1  # per (rad/s)^2
    CONTROL_WEIGHT = 0.01  # per (N m)^2

    def __init__(self, still_weight: float = STILL_WEIGHT, control_weight: float = CONTROL_WEIGHT, **kwargs):
        super().__init__(**kwargs)
        self.still_weight = real_keyword("SwingEnv", "still_weight", still_weight)
        self.control_weight = real_keyword("SwingEnv", "control_weight", control_weight)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self._bind_views()

    def _observation(self) -> np.ndarray:
        angle, velocity = float(self.data.qpos[0]), float(self.data.qvel[0])
        return np.array([np.cos(angle), np.sin(angle), velocity], dtype=np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.data.qpos[:] = 0.0
        self.data.qvel[:] = self.np_random.uniform(-2.0, 2.0, size=1)
        self.data.time = 0.0
        self.data.ctrl[:] = 0.0
        import mujoco

        mujoco.mj_forward(self.model, self.data)
        return self._observation(), {}

    def step(self, action):
        torque = self._checked(action)
        self.data.ctrl[:] = torque
        self._simulate()
        obs = self._observation()
        still = -self.still_weight * float(obs[2]) ** 2
        control = -self.control_weight * float(torque[0]) ** 2
        reward = still + control
        return obs, reward, False, False, {"still": still, "control": control}


#: The ids this module's envs are registered under (course_lib.envs registers every module's on import).
ENV_IDS = {"course_lib/Swing-v0": SwingEnv}
