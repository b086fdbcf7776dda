"""Kinova Gen3 arm balancing a ping-pong ball on a plate (MuJoCo)."""

from __future__ import annotations

import math

import mujoco
import numpy as np
from gymnasium import spaces

from .mujoco_base import MujocoLessonEnv, rpy_from_matrix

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
    it up. Physics runs at the model's timestep; the agent acts every ``Ts = 0.01 s``, for at
    most 1000 steps (10 s).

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
    of the wrong shape or not finite raise ``ValueError``.

    **Reward** ``R = R_ball - R_plate - R_control``, each term in ``info``:

    * ``R_ball = exp(-BALL_REWARD_GAIN * d^2)``, ``d`` the ball's distance from the plate
      centre (m): 1 at the centre, 0.98 at 1 cm, 0.84 at 3 cm, 0.61 at 5 cm, 0.14 at 10 cm;
    * ``R_plate = PLATE_PENALTY * (roll^2 + pitch^2 + yaw^2)``, the plate's angles (rad)
      relative to its level nominal orientation;
    * ``R_control = CONTROL_PENALTY * (tau6^2 + tau7^2)`` in N m.

    A centred ball on a level, quiet plate earns about 1 per step, 1000 per episode.

    **Termination**: the ball leaves the plate (its centre is outside the plate's square, or
    it has fallen below the plate's top surface). Truncation after 1000 steps.

    **Reset**: joints 6 and 7 at -65 deg and -90 deg, each plus a uniform +/- 5 deg; the ball
    at rest on the plate at ``(x0, y0)`` uniform in ``[-0.1, 0.1]`` m from the centre, or at
    ``options["ball_position"]``. With ``randomize_ball=True`` the radius and mass are drawn
    at each reset within ``+/- ball_randomization`` (relative) of their nominal values, or, when
    given, uniformly between ``ball_radius_range`` / ``ball_mass_range`` times them (factors,
    e.g. ``(0.5, 2.0)`` for half to twice the mass).

    **Arguments**: ``ball_radius`` (m), ``ball_mass`` (kg), ``randomize_ball``,
    ``ball_randomization``, ``ball_mass_range``, ``ball_radius_range``, ``render_mode="rgb_array"`` (headless rendering needs
    ``MUJOCO_GL=egl`` on machines without a display).
    """

    MODEL_FILE = "kinova_gen3/ball_balance.xml"
    SAMPLE_TIME = 0.01  # s, agent step
    MAX_STEPS = 1000  # 10 s
    TORQUE_LIMIT = 1.0  # N m at |action| = 1, on top of gravity compensation
    Q6_NOMINAL, Q7_NOMINAL = math.radians(-65.0), math.radians(-90.0)
    JOINT_RESET_RANGE = math.radians(5.0)  # uniform +/- around the nominal angles
    BALL_RESET_RANGE = 0.1  # m, uniform +/- in x and y
    BALL_REWARD_GAIN = 200.0  # 1/m^2: guides the ball in from anywhere on the plate
    PLATE_HALF_SIZE = 0.125  # m: the 0.25 m square plate (read from the model at construction)
    PLATE_PENALTY = 0.1
    CONTROL_PENALTY = 0.05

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
    ):
        super().__init__(render_mode=render_mode, width=width, height=height)
        self._ball_cache = (None, None)
        if not (0.005 <= ball_radius <= 0.06):
            raise ValueError(f"ball_radius must be in [0.005, 0.06] m, got {ball_radius}.")
        if not (0.0005 <= ball_mass <= 0.5):
            raise ValueError(f"ball_mass must be in [0.0005, 0.5] kg, got {ball_mass}.")
        if not (0 <= ball_randomization < 1):
            raise ValueError("ball_randomization is a relative range in [0, 1).")
        s = float(ball_randomization)
        ranges = {}
        for label, given in (("ball_mass_range", ball_mass_range), ("ball_radius_range", ball_radius_range)):
            low, high = (1.0 - s, 1.0 + s) if given is None else (float(given[0]), float(given[1]))
            if not (0.0 < low <= high and np.isfinite(high)):
                raise ValueError(f"{label} must be (low, high) factors of the nominal value with 0 < low <= high; got {given!r}.")
            ranges[label] = (low, high)
        m = self.model
        name = lambda kind, n: mujoco.mj_name2id(m, kind, n)  # noqa: E731
        self._plate = name(mujoco.mjtObj.mjOBJ_BODY, PLATE_BODY)
        self._site = name(mujoco.mjtObj.mjOBJ_SITE, PLATE_SITE)
        self._ball = name(mujoco.mjtObj.mjOBJ_BODY, BALL_BODY)
        self._ball_geom = name(mujoco.mjtObj.mjOBJ_GEOM, BALL_GEOM)
        if self._ball_geom < 0:
            self._ball_geom = int(np.nonzero(m.geom_bodyid == self._ball)[0][0])
        ball_joint = name(mujoco.mjtObj.mjOBJ_JOINT, BALL_JOINT)
        self._ball_qpos = m.jnt_qposadr[ball_joint]
        self._ball_qvel = m.jnt_dofadr[ball_joint]
        joints = [name(mujoco.mjtObj.mjOBJ_JOINT, j) for j in (WRIST_JOINT, HAND_JOINT)]
        self._arm_qpos = np.array([m.jnt_qposadr[j] for j in joints])
        self._arm_qvel = np.array([m.jnt_dofadr[j] for j in joints])
        self._actuators = np.array([name(mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in (WRIST_ACTUATOR, HAND_ACTUATOR)])
        if min(self._plate, self._site, self._ball, *joints, *self._actuators) < 0:
            raise ValueError(f"{self.MODEL_FILE} lacks a named element the env needs (plate, ball, joints 6/7, actuators).")
        self.plate_half_size = float(m.geom_size[np.nonzero(m.geom_bodyid == self._plate)[0][0]][0])
        self.nominal_radius, self.nominal_mass = float(ball_radius), float(ball_mass)
        self.randomize_ball, self.ball_randomization = bool(randomize_ball), float(ball_randomization)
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
        self._key = name(mujoco.mjtObj.mjOBJ_KEY, NOMINAL_KEY)
        self._nominal_plate_rot = self._plate_rotation_at(self.Q6_NOMINAL, self.Q7_NOMINAL)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Box(*self._observation_bounds(), dtype=np.float32)
        self._last_torque = np.zeros(2)
        self._steps = 0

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
        return self.data.qpos[self._arm_qpos].copy()

    @property
    def joint_velocities(self) -> np.ndarray:
        return self.data.qvel[self._arm_qvel].copy()

    def plate_frame(self) -> tuple[np.ndarray, np.ndarray]:
        """Position of the plate's top-surface centre and the plate's rotation matrix."""
        return self.data.site_xpos[self._site].copy(), self.data.xmat[self._plate].reshape(3, 3).copy()

    def ball_on_plate(self) -> tuple[np.ndarray, np.ndarray]:
        """Ball centre (x, y, z) in the plate frame, from the top-surface centre, and its rate."""
        key = self.data.qpos.tobytes() + self.data.qvel.tobytes()
        if self._ball_cache[0] != key:  # computed once per state: observation, reward, termination share it
            self._ball_cache = (key, self._compute_ball_on_plate())
        rel, rate = self._ball_cache[1]
        return rel.copy(), rate.copy()

    def _compute_ball_on_plate(self) -> tuple[np.ndarray, np.ndarray]:
        p_site, rot = self.plate_frame()
        rel = rot.T @ (self.data.xpos[self._ball] - p_site)
        vel6 = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_SITE, self._site, vel6, 0)
        omega_world, v_site = vel6[:3], vel6[3:]
        v_ball = self.data.qvel[self._ball_qvel : self._ball_qvel + 3]
        w = rot.T @ omega_world  # plate's angular velocity in its own frame
        w_cross_rel = np.array([w[1] * rel[2] - w[2] * rel[1], w[2] * rel[0] - w[0] * rel[2], w[0] * rel[1] - w[1] * rel[0]])
        rate = rot.T @ (v_ball - v_site) - w_cross_rel  # d/dt of the plate-frame position
        return rel, rate

    def plate_angles(self) -> np.ndarray:
        """Roll, pitch, yaw (rad) of the plate relative to its level nominal orientation."""
        return rpy_from_matrix(self._nominal_plate_rot.T @ self.data.xmat[self._plate].reshape(3, 3))

    def _plate_quaternion_and_rate(self) -> tuple[np.ndarray, np.ndarray]:
        q = self.data.xquat[self._plate].copy()
        vel6 = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self._plate, vel6, 1)
        omega_local = vel6[:3]
        qdot = np.zeros(4)
        mujoco.mju_mulQuat(qdot, q, np.array([0.0, *omega_local]))
        return q, 0.5 * qdot

    # ------------------------------------------------------------------ gym API pieces
    def _observation(self) -> np.ndarray:
        q6, q7 = self.joint_angles
        rel, rate = self.ball_on_plate()
        quat, quat_rate = self._plate_quaternion_and_rate()
        obs = np.concatenate(
            [
                [math.sin(q6), math.cos(q6), math.sin(q7), math.cos(q7)],
                self.joint_velocities,
                rel[:2],
                rate[:2],
                quat,
                quat_rate,
                self._last_torque,
                [self.ball_radius, self.ball_mass],
            ]
        )
        return obs.astype(np.float32)

    def _reward_terms(self, torque: np.ndarray) -> dict[str, float]:
        rel, _ = self.ball_on_plate()
        d2 = float(rel[0] ** 2 + rel[1] ** 2)
        angles = self.plate_angles()
        return {
            "R_ball": math.exp(-self.BALL_REWARD_GAIN * d2),
            "R_plate": self.PLATE_PENALTY * float(np.sum(angles**2)),
            "R_control": self.CONTROL_PENALTY * float(np.sum(torque**2)),
        }

    def ball_off_plate(self) -> bool:
        rel, _ = self.ball_on_plate()
        h = self.plate_half_size
        return bool(abs(rel[0]) > h or abs(rel[1]) > h or rel[2] < 0.0)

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
        self._steps = 0
        return self._observation(), self._info(None)

    def _info(self, terms: dict | None) -> dict:
        rel, _ = self.ball_on_plate()
        info = {"ball_position": rel[:2].copy(), "plate_angles": self.plate_angles(), "time": self.time}
        if terms:
            info.update(terms)
        return info

    def step(self, action):
        a = self._checked(action)
        torque = self.TORQUE_LIMIT * a
        self.data.ctrl[self._actuators] = torque
        self._simulate()
        self._steps += 1
        self._last_torque = torque
        terms = self._reward_terms(torque)
        reward = terms["R_ball"] - terms["R_plate"] - terms["R_control"]
        terminated = self.ball_off_plate()
        truncated = self._steps >= self.MAX_STEPS and not terminated
        return self._observation(), reward, terminated, truncated, self._info(terms)
