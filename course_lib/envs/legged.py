"""What the legged robots (quadruped, biped) share: a free-floating torso, torque-driven joints,
the reset onto the floor, the step, the reward's additions and the standing PD controller."""

from __future__ import annotations

import mujoco
import numpy as np
from gymnasium import spaces

from ._checks import bool_keyword, real_keyword
from .mujoco_base import MujocoLessonEnv, _rpy, index_of

__all__ = ["ADDED_REWARD_TERMS", "LeggedRobotEnv", "stand_pd_action"]


#: The reward terms the course adds to the original's (``info`` keys, each with its sign): a
#: cost for falling and for rolling, and a bonus for staying up beyond the original's.
ADDED_REWARD_TERMS = ("fall_penalty", "roll_penalty", "extra_alive_bonus")

_BODY, _JOINT, _ACTUATOR, _GEOM, _KEY = (
    mujoco.mjtObj.mjOBJ_BODY,
    mujoco.mjtObj.mjOBJ_JOINT,
    mujoco.mjtObj.mjOBJ_ACTUATOR,
    mujoco.mjtObj.mjOBJ_GEOM,
    mujoco.mjtObj.mjOBJ_KEY,
)


def stand_pd_action(env, kp: float = 40.0, kd: float = 1.0, feedforward: np.ndarray | None = None) -> np.ndarray:
    """A PD controller that holds the joints at ``env.stand_angles``, as a normalised action.

    Torque ``feedforward + kp (q* - q) - kd dq`` (N m, ``kp`` in N m/rad, ``kd`` in N m s/rad)
    from ``env.joint_angles`` and ``env.joint_velocities``, divided by ``env.TORQUE_LIMIT`` and
    clipped to ``[-1, 1]`` (float32). ``env`` is a legged env or anything with those four
    attributes (the lessons' standing controllers). The gains each robot stands with are its
    env's ``STAND_GAINS`` (:meth:`LeggedRobotEnv.stand_pd_action` uses them).
    """
    ff = 0.0 if feedforward is None else np.asarray(feedforward, dtype=float)
    tau = ff + kp * (env.stand_angles - env.joint_angles) - kd * env.joint_velocities
    return np.clip(tau / env.TORQUE_LIMIT, -1.0, 1.0).astype(np.float32)


class LeggedRobotEnv(MujocoLessonEnv):
    """A legged robot on a floor: a free torso, hinge joints driven by torque motors.

    A subclass names the model's elements (``JOINTS``, also the actuators' names and the
    action's order; ``FOOT_GEOMS``; ``TORSO_BODY``, ``ROOT_JOINT``, ``FLOOR_GEOM``,
    ``STAND_KEY``) and sets ``TORQUE_LIMIT`` (N m at ``|action| = 1``), ``TERMINATION_RULES``,
    ``ORIGINAL_REWARD_TERMS`` (``REWARD_TERMS`` follows: they and the added terms),
    ``ORIGINAL_REWARD_KEYWORDS`` (the weights of the original's reward: ``alive_bonus`` and the
    robot's own; ``REWARD_KEYWORDS`` follows: they and the added terms' weights),
    ``RESET_OPTIONS`` and ``STAND_GAINS`` (``SAMPLE_TIME`` and ``MAX_STEPS`` are the originals'
    0.025 s and 400 steps unless it sets them; ``FINAL_TIME``, their product, 10 s); it implements

    * ``__init__``: the keywords of this class and one for each of ``REWARD_KEYWORDS``, passed on
      as ``reward_weights``;
    * ``_setup()``: its own element ids and constants, at construction (``stand_angles`` among
      them); ``standing_torques()``, ``foot_heights`` and ``_observation_bounds()``;
    * ``_reset_pose(rng, options) -> (joint_angles, joint_velocities, torso_velocity_xy)``: the
      reset's draws (``options`` replace them); ``_after_reset(joint_angles)`` (optional);
    * ``_observation(rpy=None)`` (``rpy``: the torso's roll, pitch and yaw, when known),
      ``_reward_terms(forward_velocity, action, position, rpy)`` (the
      original's terms, each with its sign, weighted by the attributes of ``ORIGINAL_REWARD_KEYWORDS``)
      and ``_termination_checks(position, rpy)`` (each of ``TERMINATION_RULES`` and whether it
      holds), from the torso's position ``(x, y, z)`` and its roll, pitch and yaw, given as floats.

    The step: the action (checked) times ``TORQUE_LIMIT``, plus ``feedforward`` (the robot's
    ``standing_torques()`` with ``stance_feedforward=True``, else zeros), goes to the motors, which
    limit it; the physics runs ``frame_skip`` steps; the reward is the sum of the terms in
    ``info``, the original's (among them ``alive_bonus``: ``+alive_bonus`` on every step) and the
    course's additions, each with its sign:

    * ``fall_penalty``: ``-fall_penalty`` on a step that terminates (any termination rule; never
      on the time limit), 0 on every other step: a cost for falling;
    * ``roll_penalty``: ``-roll_weight * roll^2``, ``roll`` the torso's roll angle (rad): a cost
      for rolling;
    * ``extra_alive_bonus``: ``+extra_alive_bonus`` on every step, on top of the original's
      ``alive_bonus``: a bonus for staying up.

    Every weight of the reward is a constructor keyword (``REWARD_KEYWORDS``), a finite real
    number >= 0 (the term carries the sign), whose default is the robot's class constant of the
    same name in capitals (``ALIVE_BONUS``: the originals' ``25 Ts/Tf = 0.0625``;
    ``FALL_PENALTY``, ``ROLL_WEIGHT``, ``EXTRA_ALIVE_BONUS``, ...); the env keeps each as the
    attribute of its name. :attr:`ORIGINAL_REWARD_KWARGS`, the three added weights at 0, gives
    the original's reward exactly (``gym.make(env_id, **LeggedRobotEnv.ORIGINAL_REWARD_KWARGS)``).
    ``info`` also holds ``termination_reason`` (the first rule of ``TERMINATION_RULES`` that
    holds, or ``None``), ``torso_position``, ``torso_orientation_rpy`` and ``time``.

    The keywords, checked at construction, each with one line that names it and what it accepts
    (:mod:`course_lib.envs._checks`): those of :class:`MujocoLessonEnv`; ``stance_feedforward``,
    ``True`` or ``False`` (a ``bool`` or ``np.bool_``; ``None``: the robot's
    ``STANCE_FEEDFORWARD``); ``reward_weights``, ``{keyword: value}`` for every name of
    ``REWARD_KEYWORDS`` and no other (``TypeError`` otherwise), each value as above.

    The reset: the ``STAND_KEY`` keyframe, the joints at the drawn angles and velocities, the
    torso level, at rest but for the drawn horizontal velocity, above the origin at the height at
    which the lowest foot touches the floor.
    """

    JOINTS: tuple[str, ...] = ()
    FOOT_GEOMS: tuple[str, ...] = ()
    TORSO_BODY, ROOT_JOINT, FLOOR_GEOM, STAND_KEY = "torso", "root", "floor", "stand"
    TORQUE_LIMIT: float = 1.0
    DESIRED_HEIGHT: float = 0.0  # m, the torso's height in the standing pose
    SAMPLE_TIME = 0.025  # s, agent step Ts (dt), as in both original examples
    MAX_STEPS = 400  # Tf / Ts: the registration's time limit (FINAL_TIME, Tf = 10 s, follows)
    TERMINATION_RULES: tuple[str, ...] = ()
    ORIGINAL_REWARD_TERMS: tuple[str, ...] = ()
    ADDED_REWARD_TERMS = ADDED_REWARD_TERMS
    REWARD_TERMS: tuple[str, ...] = ()  # the original's terms, then the added ones (set per subclass)
    #: The course's added terms' weights at 0: the keywords that give the original's reward exactly.
    ORIGINAL_REWARD_KWARGS: dict[str, float] = {"fall_penalty": 0.0, "roll_weight": 0.0, "extra_alive_bonus": 0.0}
    ORIGINAL_REWARD_KEYWORDS: tuple[str, ...] = ("alive_bonus",)  # the original's weights (the robot adds its own)
    REWARD_KEYWORDS: tuple[str, ...] = ()  # the original's weights, then the added terms' (set per subclass)

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.REWARD_TERMS = (*cls.ORIGINAL_REWARD_TERMS, *cls.ADDED_REWARD_TERMS)
        cls.REWARD_KEYWORDS = (*cls.ORIGINAL_REWARD_KEYWORDS, *cls.ORIGINAL_REWARD_KWARGS)

    RESET_OPTIONS: tuple[str, ...] = ()
    STAND_GAINS: tuple[float, float] = (40.0, 1.0)  # kp (N m/rad), kd (N m s/rad) of stand_pd_action
    STANCE_FEEDFORWARD = False  # add standing_torques() to the agent's torques by default
    ALIVE_BONUS = 25.0 / MAX_STEPS  # per step, the originals' 25 Ts/Tf (Tf = MAX_STEPS Ts): 25 for a full episode
    FALL_PENALTY = ROLL_WEIGHT = EXTRA_ALIVE_BONUS = 0.0  # the course's added terms' defaults (the robot sets its own)

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str | int | None = "track",
        stance_feedforward: bool | None = None,
        *,
        reward_weights: dict[str, float],
    ):
        name = type(self).__name__
        if stance_feedforward is None:  # the robot's own default
            stance_feedforward = self.STANCE_FEEDFORWARD
        stance_feedforward = bool_keyword(name, "stance_feedforward", stance_feedforward)
        self._set_reward_weights(reward_weights)  # checked before the model is loaded
        super().__init__(render_mode=render_mode, width=width, height=height, camera=camera)
        self.stance_feedforward = stance_feedforward
        m, d = self.model, self.data
        self._torso = self._id(_BODY, self.TORSO_BODY)
        root = self._id(_JOINT, self.ROOT_JOINT)
        joints = [self._id(_JOINT, j) for j in self.JOINTS]
        self._actuators = np.array([self._id(_ACTUATOR, a) for a in self.JOINTS])
        self._feet = np.array([self._id(_GEOM, g) for g in self.FOOT_GEOMS])
        self._floor = self._id(_GEOM, self.FLOOR_GEOM)
        self._key = self._id(_KEY, self.STAND_KEY)
        self._root_qpos, self._root_qvel = int(m.jnt_qposadr[root]), int(m.jnt_dofadr[root])
        self._qpos = np.array([m.jnt_qposadr[j] for j in joints])
        self._qvel = np.array([m.jnt_dofadr[j] for j in joints])
        self.joint_ranges = m.jnt_range[joints].copy()
        self.total_mass = float(mujoco.mj_getTotalmass(m))
        self._dt = self.dt
        n = len(self.JOINTS)
        self._previous_action = np.zeros(n)
        self._joint_index = (index_of(self._qpos), index_of(self._qvel))  # slices where the addresses are consecutive
        self._velocity, self._torque = np.zeros(6), np.zeros(n)
        LeggedRobotEnv._bind_views(self)
        self._setup()
        self.action_space = spaces.Box(-1.0, 1.0, shape=(n,), dtype=np.float32)
        self.observation_space = spaces.Box(*self._observation_bounds(), dtype=np.float32)
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        mujoco.mj_forward(m, d)
        # constant torques that hold the stand pose, added to the agent's when stance_feedforward is on
        self.feedforward = self.standing_torques() if self.stance_feedforward else np.zeros(n)

    def _setup(self) -> None:
        """The robot's own element ids and constants (``stand_angles`` at least); called by ``__init__``."""
        raise NotImplementedError

    def _bind_views(self) -> None:
        super()._bind_views()
        d = self.data
        self._torso_xipos = d.xipos[self._torso]
        self._torso_xmat = d.xmat[self._torso]
        self._torso_rates = d.qvel[self._root_qvel + 3 : self._root_qvel + 6]
        actuators = index_of(self._actuators)
        self._ctrl = d.ctrl[actuators] if isinstance(actuators, slice) else None  # where consecutive

    # ------------------------------------------------------------------ the reward's weights
    def _set_reward_weights(self, weights: dict[str, float]) -> None:
        """Set each weight of the reward (every name of ``REWARD_KEYWORDS``, no other) as the attribute
        of its name: a finite real number >= 0 (``TypeError`` or ``ValueError`` naming the keyword
        otherwise)."""
        name = type(self).__name__
        given, expected = set(weights), set(self.REWARD_KEYWORDS)
        if given != expected:
            raise TypeError(
                f"{name}: reward_weights must name each of {', '.join(self.REWARD_KEYWORDS)} and no other; "
                f"missing {sorted(expected - given)}, unknown {sorted(given - expected)}."
            )
        for key in self.REWARD_KEYWORDS:
            note = "0 leaves the original's reward" if key in self.ORIGINAL_REWARD_KWARGS else ""
            setattr(self, key, real_keyword(name, key, weights[key], 0, note=note))

    # ------------------------------------------------------------------ torso and joint readings
    @property
    def torso_position(self) -> np.ndarray:
        """Torso centre of mass (x, y, z) in the world, m."""
        return self._torso_xipos.copy()

    @property
    def torso_height(self) -> float:
        return float(self._torso_xipos[2])

    @property
    def torso_quaternion(self) -> np.ndarray:
        """Torso orientation (w, x, y, z) in the world frame."""
        return self.data.xquat[self._torso].copy()

    def _rpy(self) -> tuple[float, float, float]:
        return _rpy(self._torso_xmat.tolist())

    @property
    def torso_orientation_rpy(self) -> np.ndarray:
        """Roll, pitch, yaw (rad): z-y-x Euler angles of the torso (pitch > 0: nose down)."""
        return np.array(self._rpy())

    def _torso_velocity(self) -> np.ndarray:
        """The torso's 6-D velocity at its centre of mass, world frame (angular, then linear); a buffer."""
        mujoco.mj_objectVelocity(self.model, self.data, _BODY, self._torso, self._velocity, 0)
        return self._velocity

    @property
    def torso_linear_velocity(self) -> np.ndarray:
        """Velocity of the torso's centre of mass (x, y, z) in the world frame, m/s."""
        return self._torso_velocity()[3:].copy()

    @property
    def torso_angular_velocity(self) -> np.ndarray:
        """Roll, pitch and yaw rates: angular velocity about the torso's own x, y, z axes, rad/s."""
        return self._torso_rates.copy()

    @property
    def joint_angles(self) -> np.ndarray:
        """Joint angles (rad) in the env's ``JOINTS`` order."""
        return self.data.qpos[self._joint_index[0]].copy()

    @property
    def joint_velocities(self) -> np.ndarray:
        """Joint velocities (rad/s) in the env's ``JOINTS`` order."""
        return self.data.qvel[self._joint_index[1]].copy()

    @property
    def previous_action(self) -> np.ndarray:
        """The normalised torques of the last step (zeros after a reset)."""
        return self._previous_action.copy()

    def height_error(self) -> float:
        """``(z - DESIRED_HEIGHT) / DESIRED_HEIGHT``: the torso's height error as a fraction of its standing height."""
        return (self.torso_height - self.DESIRED_HEIGHT) / self.DESIRED_HEIGHT

    def stand_pd_action(self, kp: float | None = None, kd: float | None = None, feedforward=None) -> np.ndarray:
        """:func:`stand_pd_action` of this env, with the robot's ``STAND_GAINS`` unless given."""
        gains = self.STAND_GAINS
        return stand_pd_action(self, gains[0] if kp is None else kp, gains[1] if kd is None else kd, feedforward)

    # ------------------------------------------------------------------ termination
    def termination_checks(self) -> dict[str, bool]:
        """Each termination rule (``TERMINATION_RULES``, in order) and whether it holds now."""
        return self._termination_checks(tuple(self._torso_xipos.tolist()), self._rpy())

    def termination_reason(self) -> str | None:
        """The first rule of ``TERMINATION_RULES`` that holds, or ``None``."""
        return self._first_rule(self.termination_checks())

    def _first_rule(self, checks: dict[str, bool]) -> str | None:
        for rule in self.TERMINATION_RULES:
            if checks[rule]:
                return rule
        return None

    # ------------------------------------------------------------------ Gymnasium's API
    def _joint_torques(self, action: np.ndarray) -> np.ndarray:
        """Motor commands (N m) for a checked, normalised action; the motors limit them."""
        return self.feedforward + self.TORQUE_LIMIT * action

    def step(self, action):
        a = self._checked(action)
        xi = self._torso_xipos
        x_before = float(xi[0])
        if self._ctrl is None:
            self.data.ctrl[self._actuators] = self._joint_torques(a)
        else:  # _joint_torques, written in place
            np.add(self.feedforward, np.multiply(self.TORQUE_LIMIT, a, out=self._torque), out=self._ctrl)
        self._simulate()
        self._previous_action = a
        position = tuple(xi.tolist())
        rpy = self._rpy()
        # forward velocity as the torso's displacement over the step: no credit for shaking
        terms = self._reward_terms((position[0] - x_before) / self._dt, a, position, rpy)
        checks = self._termination_checks(position, rpy)
        reason = self._first_rule(checks)
        terminated = reason is not None
        terms["fall_penalty"] = -self.fall_penalty if terminated else 0.0  # the course's terms
        terms["roll_penalty"] = -self.roll_weight * rpy[0] ** 2
        terms["extra_alive_bonus"] = self.extra_alive_bonus
        reward = float(sum(terms.values()))
        info = {
            "termination_reason": reason,
            "torso_position": xi.copy(),
            "torso_orientation_rpy": np.array(rpy),
            "time": float(self.data.time),
            **terms,
        }
        return self._observation(rpy), reward, terminated, False, info

    def _option(self, options: dict, key: str, size: int) -> np.ndarray | None:
        """``options[key]`` as ``size`` finite floats, ``None`` when absent; ``ValueError`` otherwise."""
        if key not in options:
            return None
        value = np.asarray(options[key], dtype=float).reshape(-1)
        if value.shape != (size,) or not np.all(np.isfinite(value)):
            raise ValueError(f"options[{key!r}] must be {size} finite value(s); got {options[key]!r}.")
        return value

    def _after_reset(self, joint_angles: np.ndarray) -> None:
        """Anything the robot keeps per episode; default: nothing."""

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        unknown = set(options) - set(self.RESET_OPTIONS)
        if unknown:
            raise ValueError(
                f"unknown reset options {sorted(unknown)}; the options are {', '.join(map(repr, self.RESET_OPTIONS))}."
            )
        q, qd, velocity = self._reset_pose(self.np_random, options)
        if (q < self.joint_ranges[:, 0]).any() or (q > self.joint_ranges[:, 1]).any():
            raise ValueError(
                f"the reset options {options} put a joint outside the joint ranges {self.joint_ranges.tolist()}: "
                f"angles {q.tolist()} in the order {self.JOINTS}."
            )
        m, d, r = self.model, self.data, self._root_qpos
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        qpos, qvel = self._joint_index
        d.qpos[qpos] = q
        d.qpos[r : r + 3] = 0.0
        d.qpos[r + 3 : r + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(m, d)
        d.qpos[r + 2] = -float(self.foot_heights.min())  # the lowest foot on the floor
        d.qvel[:] = 0.0
        d.qvel[qvel] = qd
        d.qvel[self._root_qvel : self._root_qvel + 2] = velocity  # the whole robot moves with the torso
        d.ctrl[:] = 0.0
        mujoco.mj_forward(m, d)
        self._previous_action = np.zeros(len(self.JOINTS))
        self._after_reset(q)
        return self._observation(), self._info()

    def _info(self) -> dict:
        """``info`` of a reset: no termination reason, no reward terms."""
        return {
            "termination_reason": None,
            "torso_position": self.torso_position,
            "torso_orientation_rpy": self.torso_orientation_rpy,
            "time": self.time,
        }
