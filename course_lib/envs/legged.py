"""What the legged robots (quadruped, biped) share: a free-floating torso and torque-driven joints.

Subclasses set, in ``__init__``, ``self._torso`` (torso body id), ``self._root_qvel`` (first dof
of the torso's free joint), ``self._qpos`` / ``self._qvel`` (the actuated joints' addresses, in
the env's ``JOINTS`` order), ``self._actuators``, ``self._previous_action`` and ``self._steps``;
as class attributes ``TERMINATION_RULES``, ``TORQUE_LIMIT`` and ``MAX_STEPS``; and implement
``termination_checks()``, ``_reward_terms(forward_velocity, action)`` and ``_observation()``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .mujoco_base import MujocoLessonEnv, rpy_from_matrix

__all__ = ["ADDED_REWARD_TERMS", "LeggedRobotEnv"]


#: The reward terms the course adds to the original's (``info`` keys, each with its sign): a
#: cost for falling and for rolling, and a bonus for staying up beyond the original's.
ADDED_REWARD_TERMS = ("fall_penalty", "roll_penalty", "extra_alive_bonus")


class LeggedRobotEnv(MujocoLessonEnv):
    """Torso and joint readings in the domain's words, for every legged lesson.

    Also the course's additions to the original's reward, set by :meth:`_set_added_reward`:

    * ``fall_penalty``: ``-fall_penalty`` on a step that terminates (any termination rule; never
      on the time limit), 0 on every other step;
    * ``roll_penalty``: ``-roll_weight * roll^2``, ``roll`` the torso's roll angle (rad);
    * ``extra_alive_bonus``: ``extra_alive_bonus`` on every step, on top of the original's
      ``alive_bonus``.

    All three at 0 give the original's reward exactly.
    """

    ORIGINAL_REWARD_TERMS: tuple[str, ...] = ()
    ADDED_REWARD_TERMS = ADDED_REWARD_TERMS

    def _set_added_reward(self, fall_penalty: float, roll_weight: float, extra_alive_bonus: float) -> None:
        for name, value in (
            ("fall_penalty", fall_penalty),
            ("roll_weight", roll_weight),
            ("extra_alive_bonus", extra_alive_bonus),
        ):
            value = float(value)
            if not np.isfinite(value) or value < 0.0:
                raise ValueError(f"{name} must be a finite number >= 0 (0 leaves the original's reward); got {value!r}.")
            setattr(self, name, value)

    def _added_reward_terms(self, terminated: bool) -> dict[str, float]:
        roll = float(self.torso_orientation_rpy[0])
        return {
            "fall_penalty": -self.fall_penalty if terminated else 0.0,
            "roll_penalty": -self.roll_weight * roll**2,
            "extra_alive_bonus": self.extra_alive_bonus,
        }

    @property
    def torso_position(self) -> np.ndarray:
        """Torso centre of mass (x, y, z) in the world, m."""
        return self.data.xipos[self._torso].copy()

    @property
    def torso_height(self) -> float:
        return float(self.data.xipos[self._torso][2])

    @property
    def torso_quaternion(self) -> np.ndarray:
        """Torso orientation (w, x, y, z) in the world frame."""
        return self.data.xquat[self._torso].copy()

    @property
    def torso_orientation_rpy(self) -> np.ndarray:
        """Roll, pitch, yaw (rad): z-y-x Euler angles of the torso (pitch > 0: nose down)."""
        return rpy_from_matrix(self.data.xmat[self._torso].reshape(3, 3))

    @property
    def torso_linear_velocity(self) -> np.ndarray:
        """Velocity of the torso's centre of mass (x, y, z) in the world frame, m/s."""
        vel6 = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self._torso, vel6, 0)
        return vel6[3:].copy()

    @property
    def torso_angular_velocity(self) -> np.ndarray:
        """Roll, pitch and yaw rates: angular velocity about the torso's own x, y, z axes, rad/s."""
        return self.data.qvel[self._root_qvel + 3 : self._root_qvel + 6].copy()

    @property
    def joint_angles(self) -> np.ndarray:
        """Joint angles (rad) in the env's ``JOINTS`` order."""
        return self.data.qpos[self._qpos].copy()

    @property
    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel[self._qvel].copy()

    @property
    def previous_action(self) -> np.ndarray:
        """The normalised torques of the last step (zeros after a reset)."""
        return self._previous_action.copy()

    # ------------------------------------------------------------------ the shared step
    TERMINATION_RULES: tuple[str, ...] = ()

    def termination_reason(self) -> str | None:
        """The first rule of ``TERMINATION_RULES`` that holds, or ``None``."""
        checks = self.termination_checks()
        return next((rule for rule in self.TERMINATION_RULES if checks[rule]), None)

    def _info(self, terms: dict | None, reason: str | None) -> dict:
        info = {
            "termination_reason": reason,
            "torso_position": self.torso_position,
            "torso_orientation_rpy": self.torso_orientation_rpy,
            "time": self.time,
        }
        if terms:
            info.update(terms)
        return info

    def _joint_torques(self, action: np.ndarray) -> np.ndarray:
        """Motor commands (N m) for a checked, normalised action; the motors limit them."""
        return self.TORQUE_LIMIT * action

    def step(self, action):
        a = self._checked(action)
        x_before = float(self.data.xipos[self._torso][0])
        self.data.ctrl[self._actuators] = self._joint_torques(a)
        self._simulate()
        self._steps += 1
        self._previous_action = a
        # forward velocity as the torso's displacement over the step: no credit for shaking
        forward_velocity = (float(self.data.xipos[self._torso][0]) - x_before) / self.SAMPLE_TIME
        terms = self._reward_terms(forward_velocity, a)
        reason = self.termination_reason()
        terminated = reason is not None
        terms.update(self._added_reward_terms(terminated))
        reward = float(sum(terms.values()))
        truncated = self._steps >= self.MAX_STEPS and not terminated
        return self._observation(), reward, terminated, truncated, self._info(terms, reason)
