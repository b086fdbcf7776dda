"""Kinova Gen3 arm balancing a ping-pong ball on a plate (MuJoCo)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
from gymnasium import spaces

from ._checks import bool_keyword, real_keyword, real_pair_keyword
from .mujoco_base import MujocoLessonEnv, _rpy, index_of

__all__ = ["KinovaBallBalanceEnv", "BallParameters", "hollow_sphere_inertia"]

# Model element names (models/kinova_gen3/ball_balance.xml)
PLATE_BODY = "plate"
PLATE_SITE = "plate_center"  # centre of the plate's top surface
BALL_BODY = "ball"
BALL_JOINT = "ball_free"
BALL_GEOM = "ball"
WRIST_JOINT, HAND_JOINT = "joint_6", "joint_7"
WRIST_ACTUATOR, HAND_ACTUATOR = "wrist_torque", "hand_torque"
NOMINAL_KEY = "nominal"

_BODY, _SITE = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_SITE


class BallParameters:
    """The ping-pong ball of the original."""

    radius = 0.02  # m
    mass = 0.0027  # kg
    shell = 0.0002  # m, wall thickness of the hollow ball


def hollow_sphere_inertia(radius: float, mass: float, shell: float = BallParameters.shell) -> float:
    """Moment of inertia (kg m^2) of a spherical shell of outer ``radius`` and wall ``shell``."""
    ro, ri = radius, max(radius - shell, 0.0)
    return 0.4 * mass * (ro**5 - ri**5) / (ro**3 - ri**3)


class KinovaBallBalanceEnv(MujocoLessonEnv):
    """Balance a ping-pong ball at the centre of a plate held by a Kinova Gen3 arm.

    Joints 1-5 of the arm are fixed; the agent drives joint 6 (wrist: pitches the plate) and
    joint 7 (hand: rolls the plate) with torques. The arm and plate are gravity-compensated by
    MuJoCo (``gravcomp``), so the agent's torques accelerate the plate and do not have to hold
    it up. Physics runs at the model's timestep (1 ms); the agent acts every ``Ts = 0.01 s``
    (``dt``, ``frame_skip = 10`` physics steps), for at most 1000 steps (10 s, ``MAX_STEPS``: the
    registration's time limit truncates the episode there).

    **Observation** (``Box(22,)``, float32)

    =====  ============================================================  ===========
    index  observation                                                   unit
    =====  ============================================================  ===========
    0, 1   sin, cos of the wrist joint angle q6                          -
    2, 3   sin, cos of the hand joint angle q7                           -
    4, 5   joint velocities dq6, dq7                                     rad/s
    6, 7   ball x, y from the plate centre, in the plate's frame          m
    8, 9   their rates dx, dy                                            m/s
    10-13  plate orientation quaternion (w, x, y, z), world frame        -
    14-17  its time derivative                                           1/s
    18, 19 torques of the previous step, tau6, tau7                      N m
    20     ball radius                                                   m
    21     ball mass                                                     kg
    =====  ============================================================  ===========

    **Action** (``Box(2,)`` in ``[-1, 1]``): normalised torques of joints 6 and 7, scaled by
    ``TORQUE_LIMIT`` (N m) on top of the gravity compensation. Actions outside ``[-1, 1]``,
    of the wrong shape, not real (complex, say) or not finite raise ``ValueError``.

    **Reward** ``R = R_ball - R_plate - R_control``. Every weight of it is a constructor keyword,
    ``gym.make("course_lib/KinovaBallBalance-v0", plate_penalty=1.0)``, a finite real number >= 0
    (the term carries the sign) whose default, given here, is the class constant of its name in
    capitals (``BALL_REWARD_GAIN``, ``PLATE_PENALTY``, ``CONTROL_PENALTY``); the env keeps each
    as the attribute of its name (``REWARD_KEYWORDS``):

    * ``R_ball = exp(-ball_reward_gain * d^2)``, ``d`` the ball's distance from the plate centre
      (m): a bonus for a centred ball, 1 at the centre (``ball_reward_gain``, 1/m^2, default 200:
      0.98 at 1 cm, 0.84 at 3 cm, 0.61 at 5 cm, 0.14 at 10 cm; a smaller gain rewards a ball
      merely near the centre, 0 rewards any ball on the plate);
    * ``R_plate = plate_penalty * (roll^2 + pitch^2 + yaw^2)``, the plate's angles (rad)
      relative to its level nominal orientation: a cost for tilting the plate
      (``plate_penalty``, default 0.1);
    * ``R_control = control_penalty * (tau6^2 + tau7^2)``, the torques in N m: a cost for effort
      (``control_penalty``, default 0.05).

    ``info`` holds each term with its sign, as every course env does (``REWARD_TERMS``; they
    sum to the reward): ``ball_reward = R_ball``, ``plate_penalty = -R_plate``,
    ``control_penalty = -R_control``; and the three magnitudes ``R_ball``, ``R_plate``,
    ``R_control`` of the formula. A centred ball on a level, quiet plate earns about 1 per
    step, 1000 per episode.

    **Termination**: the ball leaves the plate (its centre is outside the plate's square, or
    it has fallen below the plate's top surface). Truncation after 1000 steps, by the
    registration's ``TimeLimit``. ``info`` also holds ``ball_position`` (the ball's x, y on the
    plate, m), ``plate_angles`` (roll, pitch, yaw, rad) and ``time``.

    **Reset**: joints 6 and 7 at -65 deg and -90 deg, each plus a uniform +/- 5 deg; the ball
    at rest on the plate at ``(x0, y0)`` uniform in ``[-0.1, 0.1]`` m from the centre, or at
    ``options["ball_position"]``. With ``randomize_ball=True`` the radius and mass are drawn
    at each reset within ``+/- ball_randomization`` (relative) of their nominal values, or, when
    given, uniformly between ``ball_radius_range`` / ``ball_mass_range`` times them (factors,
    e.g. ``(0.5, 2.0)`` for half to twice the mass).

    **Arguments**, checked at construction (a ``TypeError`` or ``ValueError`` of one line that
    names the keyword and what it accepts): ``ball_radius`` (m, a finite real number in
    ``[0.005, 0.06]``), ``ball_mass`` (kg, in ``[0.0005, 0.5]``), ``randomize_ball`` (``True`` or
    ``False``), ``ball_randomization`` (in ``[0, 1)``), ``ball_mass_range`` and
    ``ball_radius_range`` (``None`` or two finite factors ``0 < low <= high``),
    ``ball_reward_gain``, ``plate_penalty`` and ``control_penalty`` (the reward's weights, see
    **Reward**), ``render_mode="rgb_array"`` (offscreen rendering with the OpenGL backend
    ``import course_lib`` chose for this computer, see :mod:`course_lib.rendering`), ``width``
    and ``height`` (pixels).
    """

    MODEL_FILE = "kinova_gen3/ball_balance.xml"
    SAMPLE_TIME = 0.01  # s, agent step Ts (dt)
    MAX_STEPS = 1000  # the registration's time limit (FINAL_TIME = 10 s follows)
    REWARD_TERMS = ("ball_reward", "plate_penalty", "control_penalty")
    TORQUE_LIMIT = 1.0  # N m at |action| = 1, on top of gravity compensation
    Q6_NOMINAL, Q7_NOMINAL = math.radians(-65.0), math.radians(-90.0)
    JOINT_RESET_RANGE = math.radians(5.0)  # uniform +/- around the nominal angles
    BALL_RESET_RANGE = 0.1  # m, uniform +/- in x and y
    PLATE_HALF_SIZE = 0.125  # m: the 0.25 m square plate (read from the model at construction)
    # the reward's weights: the defaults of the keywords of the same names
    REWARD_KEYWORDS = ("ball_reward_gain", "plate_penalty", "control_penalty")
    BALL_REWARD_GAIN = 200.0  # 1/m^2: guides the ball in from anywhere on the plate
    PLATE_PENALTY = 0.1  # 1/rad^2
    CONTROL_PENALTY = 0.05  # 1/(N m)^2

    def __init__(
        self,
        ball_radius: float = BallParameters.radius,
        ball_mass: float = BallParameters.mass,
        randomize_ball: bool = False,
        ball_randomization: float = 0.2,
        ball_mass_range: tuple[float, float] | None = None,
        ball_radius_range: tuple[float, float] | None = None,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        ball_reward_gain: float = BALL_REWARD_GAIN,
        plate_penalty: float = PLATE_PENALTY,
        control_penalty: float = CONTROL_PENALTY,
    ):
        name = type(self).__name__
        self.ball_reward_gain = real_keyword(name, "ball_reward_gain", ball_reward_gain, 0, unit="1/m^2")
        self.plate_penalty = real_keyword(name, "plate_penalty", plate_penalty, 0)
        self.control_penalty = real_keyword(name, "control_penalty", control_penalty, 0)
        ball_radius = real_keyword(name, "ball_radius", ball_radius, 0.005, 0.06, unit="m")
        ball_mass = real_keyword(name, "ball_mass", ball_mass, 0.0005, 0.5, unit="kg")
        randomize_ball = bool_keyword(name, "randomize_ball", randomize_ball)
        s = real_keyword(name, "ball_randomization", ball_randomization, 0, 1, high_open=True, note="a relative range")
        ranges = {}
        for label, given in (("ball_mass_range", ball_mass_range), ("ball_radius_range", ball_radius_range)):
            if given is None:
                ranges[label] = (1.0 - s, 1.0 + s)
            else:
                ranges[label] = real_pair_keyword(
                    name, label, given, 0, low_open=True, note="factors of the nominal value, or None"
                )
        super().__init__(render_mode=render_mode, width=width, height=height)
        m, obj = self.model, mujoco.mjtObj
        self._plate = self._id(obj.mjOBJ_BODY, PLATE_BODY)
        self._site = self._id(obj.mjOBJ_SITE, PLATE_SITE)
        self._ball = self._id(obj.mjOBJ_BODY, BALL_BODY)
        self._ball_geom = mujoco.mj_name2id(m, obj.mjOBJ_GEOM, BALL_GEOM)
        if self._ball_geom < 0:  # an unnamed ball geom: the ball body's first
            self._ball_geom = int(np.nonzero(m.geom_bodyid == self._ball)[0][0])
        ball_joint = self._id(obj.mjOBJ_JOINT, BALL_JOINT)
        self._ball_qpos = m.jnt_qposadr[ball_joint]
        self._ball_qvel = m.jnt_dofadr[ball_joint]
        joints = [self._id(obj.mjOBJ_JOINT, j) for j in (WRIST_JOINT, HAND_JOINT)]
        self._arm_qpos = np.array([m.jnt_qposadr[j] for j in joints])
        self._arm_qvel = np.array([m.jnt_dofadr[j] for j in joints])
        self._actuators = np.array([self._id(obj.mjOBJ_ACTUATOR, a) for a in (WRIST_ACTUATOR, HAND_ACTUATOR)])
        self.plate_half_size = float(m.geom_size[np.nonzero(m.geom_bodyid == self._plate)[0][0]][0])
        self.nominal_radius, self.nominal_mass = ball_radius, ball_mass
        self.randomize_ball, self.ball_randomization = randomize_ball, s
        self.ball_mass_range, self.ball_radius_range = ranges["ball_mass_range"], ranges["ball_radius_range"]
        self._ball_dofs = slice(self._ball_qvel, self._ball_qvel + 6)
        b = self._ball
        compiled_mass, compiled_radius = float(m.body_mass[b]), float(m.geom_size[self._ball_geom][0])
        self._compiled_ball = (
            compiled_mass,
            hollow_sphere_inertia(compiled_radius, compiled_mass),
            m.body_invweight0[b].copy(),
            m.dof_invweight0[self._ball_dofs].copy(),
        )
        self._set_ball(self.nominal_radius, self.nominal_mass)
        self._key = mujoco.mj_name2id(m, obj.mjOBJ_KEY, NOMINAL_KEY)  # optional: else the model's reference pose
        self._nominal_plate_rot = self._plate_rotation_at(self.Q6_NOMINAL, self.Q7_NOMINAL)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(*self._observation_bounds(), dtype=np.float32)
        self._last_torque = np.zeros(2)
        self._arm_index = (index_of(self._arm_qpos), index_of(self._arm_qvel))
        self._vel6, self._omega, self._qdot = np.zeros(6), np.zeros(4), np.zeros(4)
        # the columns that one product takes into the plate's frame (see _plate_state): the nominal
        # plate rotation's (constant), then the ball's offset, the plate's angular velocity and the
        # ball's velocity relative to the plate centre's
        self._frame_columns = np.zeros((3, 6))
        self._frame_columns[:, :3] = self._nominal_plate_rot
        self._bind_views()

    def _bind_views(self) -> None:
        super()._bind_views()
        d = self.data
        self._plate_quat = d.xquat[self._plate]
        self._plate_rot = d.xmat[self._plate].reshape(3, 3)  # a view: the plate's rotation matrix
        self._site_xpos = d.site_xpos[self._site]
        self._ball_xpos = d.xpos[self._ball]
        self._ball_velocity = d.qvel[self._ball_qvel : self._ball_qvel + 3]
        qpos, qvel = self._arm_index
        if not (isinstance(qpos, slice) and isinstance(qvel, slice)):
            raise ValueError(f"{self.MODEL_FILE}: joints 6 and 7 must have consecutive qpos and qvel addresses.")
        self._arm_angles, self._arm_rates = d.qpos[qpos], d.qvel[qvel]  # views
        actuators = index_of(self._actuators)
        self._ctrl = d.ctrl[actuators] if isinstance(actuators, slice) else None  # where consecutive

    def _edit_spec(self, spec: mujoco.MjSpec) -> None:
        # Gravity compensation of the arm and plate, not of the ball: MuJoCo applies it at every
        # physics step (it must be set before compiling, which is why it is done here).
        for body in spec.bodies:
            if body.name not in ("world", BALL_BODY):
                body.gravcomp = 1.0

    def _observation_bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """Bounds that hold by construction; rates and ball offsets are unbounded."""
        inf = np.inf
        tau = self.TORQUE_LIMIT
        radius = self.ball_radius_range[1] if self.randomize_ball else 1.0
        mass = self.ball_mass_range[1] if self.randomize_ball else 1.0
        low = [-1] * 4 + [-inf] * 2 + [-inf] * 4 + [-1] * 4 + [-inf] * 4 + [-tau] * 2 + [0, 0]
        ball = [self.nominal_radius * radius, self.nominal_mass * mass]
        high = [1] * 4 + [inf] * 2 + [inf] * 4 + [1] * 4 + [inf] * 4 + [tau] * 2 + ball
        return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)

    # ------------------------------------------------------------------ model accessors
    def _set_ball(self, radius: float, mass: float) -> None:
        m, b, g = self.model, self._ball, self._ball_geom
        inertia = hollow_sphere_inertia(radius, mass)
        m.geom_size[g][0] = radius
        m.geom_rbound[g] = radius
        m.geom_aabb[g][3:] = radius  # the collision bounding box's half-sizes
        m.body_mass[b] = mass
        m.body_inertia[b] = inertia
        # MuJoCo sizes each contact's softness by the bodies' inverse weights, computed once at
        # compile time (mj_setConst). Left at the compiled ball's, another ball's contact would be
        # solved as if it had the compiled mass (too stiff for a heavier ball, which can then be
        # kicked off the plate). For a free body they are 1/mass and 1/inertia, so the compiled
        # ball's are scaled here (mj_setConst would also recompute the arm's, changing them by
        # float rounding; scaling keeps the nominal ball's bit-exact).
        mass0, inertia0, body_w0, dof_w0 = self._compiled_ball
        scale = (mass0 / mass, inertia0 / inertia)
        m.body_invweight0[b] = body_w0 * scale
        m.dof_invweight0[self._ball_dofs] = dof_w0 * np.repeat(scale, 3)
        self.ball_radius, self.ball_mass = radius, mass

    def _reset_to_key(self):
        if self._key >= 0:
            mujoco.mj_resetDataKeyframe(self.model, self.data, self._key)
        else:
            mujoco.mj_resetData(self.model, self.data)

    def _plate_rotation_at(self, q6: float, q7: float) -> np.ndarray:
        self._reset_to_key()
        self.data.qpos[self._arm_qpos] = (q6, q7)
        mujoco.mj_kinematics(self.model, self.data)
        return self.data.xmat[self._plate].reshape(3, 3).copy()

    @property
    def joint_angles(self) -> np.ndarray:
        """Angles of joints 6 and 7, rad."""
        return self.data.qpos[self._arm_index[0]].copy()

    @property
    def joint_velocities(self) -> np.ndarray:
        """Velocities of joints 6 and 7, rad/s."""
        return self.data.qvel[self._arm_index[1]].copy()

    def plate_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Position of the plate's top-surface centre and the plate's rotation matrix."""
        return self.data.site_xpos[self._site].copy(), self.data.xmat[self._plate].reshape(3, 3).copy()

    def ball_on_plate(self) -> tuple[np.ndarray, np.ndarray]:
        """Ball centre (x, y, z) in the plate frame, from the top-surface centre, and its rate."""
        return self._plate_state()[:2]

    def plate_angles(self) -> np.ndarray:
        """Roll, pitch, yaw (rad) of the plate relative to its level nominal orientation."""
        return np.array(self._plate_state()[3])

    def _plate_state(self):
        """:meth:`ball_on_plate`, the ball centre's (x, y, z) as floats and :meth:`plate_angles` as
        floats: ``(position, rate, (x, y, z), (roll, pitch, yaw))``.

        One product ``R^T [N | r | w | v]`` (``R`` the plate's rotation, ``N`` its nominal one)
        gives ``R^T N``, the transpose of the rotation relative to the nominal ``N^T R``, and the
        ball's offset ``r``, the plate's angular velocity ``w`` and the ball's velocity relative to
        the plate centre's ``v`` in the plate's frame.
        """
        cols, vel6 = self._frame_columns, self._vel6
        mujoco.mj_objectVelocity(self.model, self.data, _SITE, self._site, vel6, 0)  # angular, linear
        np.subtract(self._ball_xpos, self._site_xpos, out=cols[:, 3])
        cols[:, 4] = vel6[:3]
        np.subtract(self._ball_velocity, vel6[3:], out=cols[:, 5])
        local = self._plate_rot.T @ cols
        rows = local.tolist()
        rpy = _rpy([row[j] for j in range(3) for row in rows])  # of N^T R, row j of which is column j of R^T N
        # r: the ball's offset, w: the plate's angular velocity (own frame), v: the relative velocity
        (r0, w0, v0), (r1, w1, v1), (r2, w2, v2) = (row[3:] for row in rows)
        rate = np.array([v0 - (w1 * r2 - w2 * r1), v1 - (w2 * r0 - w0 * r2), v2 - (w0 * r1 - w1 * r0)])  # d/dt of r
        return local[:, 3], rate, (r0, r1, r2), rpy

    def _plate_quaternion_rate(self) -> np.ndarray:
        """The time derivative of the plate's quaternion (``xquat``), 1/s."""
        vel6, omega, qdot = self._vel6, self._omega, self._qdot
        mujoco.mj_objectVelocity(self.model, self.data, _BODY, self._plate, vel6, 1)  # local frame
        omega[1:] = vel6[:3]  # (0, w): the angular velocity as a quaternion
        mujoco.mju_mulQuat(qdot, self._plate_quat, omega)
        return 0.5 * qdot

    # ------------------------------------------------------------------ gym API pieces
    def _observation(self, ball: tuple[np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """The observation; ``ball``: :meth:`ball_on_plate` of the current state, when known."""
        q6, q7 = self._arm_angles.tolist()
        rel, rate = self.ball_on_plate() if ball is None else ball
        parts = (
            (math.sin(q6), math.cos(q6), math.sin(q7), math.cos(q7)),
            self._arm_rates,
            rel[:2],
            rate[:2],
            self._plate_quat,
            self._plate_quaternion_rate(),
            self._last_torque,
            (self.ball_radius, self.ball_mass),
        )
        return np.concatenate(parts, dtype=np.float32)  # each value rounded once, from float64

    def _reward_terms(self, torque: tuple, ball: tuple, angles: tuple) -> dict[str, float]:
        """``R_ball``, ``R_plate``, ``R_control`` (the formula's magnitudes), from the two torques
        (N m), the ball's position on the plate (x, y, z, m) and the plate's angles (rad), as floats."""
        t6, t7 = torque
        x, y = ball[0], ball[1]
        roll, pitch, yaw = angles
        return {
            "R_ball": math.exp(-self.ball_reward_gain * (x**2 + y**2)),
            "R_plate": self.plate_penalty * (roll * roll + pitch * pitch + yaw * yaw),
            "R_control": self.control_penalty * (t6 * t6 + t7 * t7),
        }

    def _off_plate(self, rel) -> bool:
        """Whether a ball at ``rel`` (x, y, z in the plate frame, m) is off the plate."""
        h = self.plate_half_size
        return bool(abs(rel[0]) > h or abs(rel[1]) > h or rel[2] < 0.0)

    def ball_off_plate(self) -> bool:
        """Whether the ball has left the plate: its centre outside the plate's square or below its top."""
        return self._off_plate(self._plate_state()[2])

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        options = options or {}
        if self.randomize_ball:
            self._set_ball(
                self.nominal_radius * rng.uniform(*self.ball_radius_range), self.nominal_mass * rng.uniform(*self.ball_mass_range)
            )
        self._reset_to_key()
        q = np.array([self.Q6_NOMINAL, self.Q7_NOMINAL]) + rng.uniform(-self.JOINT_RESET_RANGE, self.JOINT_RESET_RANGE, 2)
        if "joint_angles" in options:
            q = np.asarray(options["joint_angles"], dtype=float).reshape(2)
        self.data.qpos[self._arm_qpos] = q
        self.data.qvel[:] = 0.0
        if "ball_position" in options:
            xy = np.asarray(options["ball_position"], dtype=float).reshape(-1)
            if xy.shape != (2,) or not np.all(np.isfinite(xy)) or np.any(np.abs(xy) >= self.plate_half_size):
                raise ValueError(
                    f"ball_position must be (x, y) on the plate, |x|, |y| < {self.plate_half_size} m; "
                    f"got {options['ball_position']!r}."
                )
        else:
            xy = rng.uniform(-self.BALL_RESET_RANGE, self.BALL_RESET_RANGE, 2)
        mujoco.mj_kinematics(self.model, self.data)
        p_site, rot = self.plate_frame()
        ball_pos = p_site + rot @ np.array([xy[0], xy[1], self.ball_radius])
        self.data.qpos[self._ball_qpos : self._ball_qpos + 3] = ball_pos
        self.data.qpos[self._ball_qpos + 3 : self._ball_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)
        self._last_torque = np.zeros(2)
        rel, rate, _, rpy = self._plate_state()
        info = {"ball_position": rel[:2].copy(), "plate_angles": np.array(rpy), "time": self.time}
        return self._observation((rel, rate)), info

    def step(self, action):
        a = self._checked(action)
        torque = self.TORQUE_LIMIT * a
        if self._ctrl is None:
            self.data.ctrl[self._actuators] = torque
        else:
            self._ctrl[:] = torque
        self._simulate()
        self._last_torque = torque
        rel, rate, position, rpy = self._plate_state()
        terms = self._reward_terms(torque.tolist(), position, rpy)
        r_ball, r_plate, r_control = terms["R_ball"], terms["R_plate"], terms["R_control"]
        signed = {"ball_reward": r_ball, "plate_penalty": -r_plate, "control_penalty": -r_control}
        reward = float(sum(signed.values()))  # = R_ball - R_plate - R_control, exactly
        info = {"ball_position": rel[:2].copy(), "plate_angles": np.array(rpy), "time": float(self.data.time), **terms, **signed}
        return self._observation((rel, rate)), reward, self._off_plate(position), False, info


#: The ids this module's envs are registered under (course_lib.envs registers every module's on import).
ENV_IDS = {"course_lib/KinovaBallBalance-v0": KinovaBallBalanceEnv}
