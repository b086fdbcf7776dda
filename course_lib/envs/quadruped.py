"""A four-legged robot learning to walk straight ahead (MuJoCo), after MATLAB's DDPG quadruped."""

from __future__ import annotations

import math

import mujoco
import numpy as np
from gymnasium import spaces

from .legged import LeggedRobotEnv

__all__ = ["QuadrupedWalkEnv", "LEGS", "JOINTS", "TERMINATION_RULES", "stand_pd_action"]

# Model element names (models/quadruped/quadruped.xml, included by scene.xml)
LEGS = ("front_left", "front_right", "rear_left", "rear_right")
JOINTS = tuple(f"{leg}_{part}" for leg in LEGS for part in ("hip", "knee"))  # also the actuator names
FOOT_GEOMS = tuple(f"{leg}_foot" for leg in LEGS)
KNEE_SITES = tuple(f"{leg}_knee_site" for leg in LEGS)
TORSO_BODY = "torso"
ROOT_JOINT = "root"
HEAD_SITE, TAIL_SITE = "head", "tail"
FLOOR_GEOM = "floor"
STAND_KEY = "stand"
TRACK_CAMERA = "track"

#: The course's additions to the original's reward (see ``LeggedRobotEnv``), as registered:
FALL_PENALTY = 100.0  # paid once, on a step that ends the episode by a termination rule
ROLL_WEIGHT = 20.0  # -ROLL_WEIGHT * roll^2 per step
EXTRA_ALIVE_BONUS = 0.0  # per step, beside the original's alive bonus

#: Termination rules, in the order ``info["termination_reason"]`` reports the first that holds.
TERMINATION_RULES = (
    "fallen",
    "head_or_tail_below_ground",
    "knee_below_ground",
    "roll_out_of_bounds",
    "pitch_out_of_bounds",
    "yaw_out_of_bounds",
)


class QuadrupedWalkEnv(LeggedRobotEnv):
    """Make a quadruped walk forward (+x) in a straight line with little torque.

    The robot (``models/quadruped/``): a 0.6 x 0.45 x 0.1 m torso of 6 kg and four legs, each a
    thigh and a shank of ``L = 0.35`` m with a hip and a knee joint pitching about the lateral
    axis; 8 kg in all. 0 rad is a straight leg pointing down; a positive angle swings the part
    below the joint backwards. In the standing pose of the original (hip -0.8234 rad, knee
    1.6468 rad, knees forward) each foot is under its hip and the torso centre is
    ``2 L cos(0.8234) + 0.025 = 0.5008`` m above the floor. The original's robot stands at
    0.75 m; this one is scaled by 2/3, and so are the desired height (0.50 m) and the fallen
    height (1/3 m, the original's 0.5 m). The agent acts every ``Ts = 0.025`` s (5 physics
    steps of 5 ms) for at most ``Tf = 10`` s, 400 steps: the env truncates itself at 400.

    Axes: MuJoCo's world is z-up (x forward, y to the left); the original's is y-up (x forward,
    y vertical, z lateral). The observation keeps the original's order with z and y swapped
    back: "vertical" is MuJoCo z, "lateral" is MuJoCo y.

    **Observation** (``Box(44,)``, float32), each entry divided by the constant given, so that
    it stays within about [-1, 1] (under random torques the largest seen is 1.4, a knee
    velocity):

    ======  =====================================================  =====  =====================
    index   quantity                                               unit   normalised by
    ======  =====================================================  =====  =====================
    0       torso height z (vertical), torso centre of mass        m      ``DESIRED_HEIGHT``
    1       torso lateral position y                               m      ``LATERAL_SCALE``
    2-5     torso orientation quaternion (w, x, y, z), world       -      w: 1; x, y, z:
                                                                                 ``QUATERNION_SCALE``
    6       torso velocity x (forward), world frame                m/s    ``LINEAR_VELOCITY_SCALE``
    7       torso velocity z (vertical), world frame               m/s    ``LINEAR_VELOCITY_SCALE``
    8       torso velocity y (lateral), world frame                m/s    ``LINEAR_VELOCITY_SCALE``
    9-11    roll, pitch, yaw rates: angular velocity about the     rad/s  ``ANGULAR_VELOCITY_SCALE``
            torso's own x, y, z axes
    12-19   joint angles, per leg (hip, knee), legs in ``LEGS``     rad    ``JOINT_ANGLE_SCALE``
            order: front_left, front_right, rear_left, rear_right
    20-27   joint velocities, same order                           rad/s  ``JOINT_VELOCITY_SCALE``
    28-35   per leg (same order): the foot's normal contact        N      ``force_scale``: the
            force, then the magnitude of its friction force,               robot's weight m g
            each averaged over the agent step (impulse / Ts)               (78.5 N)
    36-43   the previous action (normalised torques), joint order  -      1
    ======  =====================================================  =====  =====================

    The quaternion's vector part is divided by the sines of half the termination angles
    (``QUATERNION_SCALE``: roll, pitch, yaw limits), so that a tilt to a termination limit about
    one axis reads +/-1. Fed raw, a roll to the +/-10 deg limit is an input of only 0.087: DDPG
    learned a fast gait that kept tipping over sideways, since the quantity that ends the episode
    was nearly invisible to its networks next to inputs of order 1. ``w`` stays as it is (1
    level, above 0.98 in every state the rules let through).

    At the standing pose the height entry is 1.0016, the quaternion (1, 0, 0, 0), the hip and
    knee entries -0.262 and 0.524, and, once the robot stands on its feet, each foot's normal
    force about 0.25 (0.28 front, 0.22 rear: the legs' mass sits forward of the hips). Forces
    are zero right after a reset (the feet just touch). Angles, rates and forces come from the
    state at the end of the step.

    **Action** (``Box(8,)`` in ``[-1, 1]``): normalised joint torques in ``JOINTS`` order
    (front_left hip, front_left knee, front_right hip, ...), times ``TORQUE_LIMIT = 10`` N m,
    plus (``stance_feedforward=True``, the default) the constant torques that hold the stand pose
    (:meth:`standing_torques`), like lesson 1's gravity compensation; the motors limit the sum to
    +/-10 N m. Without the feed-forward a zero action collapses the robot in 0.2 s and DDPG stayed
    at ~9-step episodes for its first 1000 episodes; with it a zero action holds for about 1 s.
    Actions outside ``[-1, 1]``, of the wrong shape or not finite raise ``ValueError``.

    **Reward** ``r = v_x + 25 Ts/Tf - 50 h_err^2 - 20 theta^2 - 0.02 sum_i u_i(t-1)^2``; each
    term is in ``info`` with its sign, and the terms sum to the reward:

    * ``forward_velocity``: ``v_x``, the torso's forward velocity averaged over the step
      (distance walked along x / Ts, m/s: a policy cannot score by shaking the torso);
    * ``alive_bonus``: ``25 Ts/Tf = 0.0625`` per step, 25 for a full episode;
    * ``height_penalty``: ``-50 h_err^2``, ``h_err = (z - DESIRED_HEIGHT) / DESIRED_HEIGHT``, the
      scaled height error of the torso's centre of mass;
    * ``pitch_penalty``: ``-20 theta^2``, ``theta`` the torso's pitch angle (rad);
    * ``control_penalty``: ``-0.02 sum u^2`` over the 8 normalised torques of the step just
      taken, the "previous action" ``u(t-1)`` of the observation that comes with the reward.

    **Termination** (the original's rules; ``info["termination_reason"]`` names the first
    that holds, in this order, or is ``None``):

    * ``fallen``: torso height below ``FALLEN_HEIGHT = 1/3`` m;
    * ``head_or_tail_below_ground``: the ``head`` or ``tail`` site (front and rear end of the
      torso, on its mid-plane) below the floor, z < 0;
    * ``knee_below_ground``: any knee site below the floor;
    * ``roll_out_of_bounds``, ``pitch_out_of_bounds``, ``yaw_out_of_bounds``: ``|roll| > 0.1745``,
      ``|pitch| > 0.1745``, ``|yaw| > 0.3491`` rad. Angles are z-y-x (yaw-pitch-roll) Euler
      angles of the torso: roll about x, pitch about y (positive: nose down), yaw about z.

    Truncation after 400 steps (10 s).

    **Reset**: the ``stand`` keyframe with every joint angle moved by a uniform
    ``+/- JOINT_ANGLE_NOISE = 0.05`` rad and every joint velocity drawn uniform in
    ``+/- JOINT_VELOCITY_NOISE = 0.1`` rad/s (from ``self.np_random``); the torso level, at rest,
    above the origin, at the height at which the lowest foot just touches the floor (nothing
    penetrates). ``options``: ``joint_angles`` and ``joint_velocities`` (8 values each, joint
    order) replace the random draws.

    **Torque authority**: holding the stand pose statically takes 5.30 N m at the front knees,
    4.14 N m at the rear knees and 0.57 N m at the hips (``standing_torques()``), about half the
    10 N m limit. With zero torques the robot collapses (``fallen`` after about 0.2 s);
    ``stand_pd_action`` with those torques as feedforward holds it at 0.500 m for the whole
    episode from every random reset tried (50 of 50, peak 7.9 N m, return about 17.4).

    **Arguments**: ``render_mode="rgb_array"`` (headless rendering needs ``MUJOCO_GL=egl`` on
    machines without a display), ``width``, ``height``, ``camera`` (default: the model's
    ``track`` camera, which follows the torso from the side).
    """

    MODEL_FILE = "quadruped/scene.xml"
    SAMPLE_TIME = 0.025  # s, agent step Ts
    TERMINATION_RULES = TERMINATION_RULES  # checked in this order
    FINAL_TIME = 10.0  # s, episode length Tf
    MAX_STEPS = 400  # Tf / Ts
    TORQUE_LIMIT = 10.0  # N m at |action| = 1
    STAND_HIP, STAND_KNEE = -0.8234, 1.6468  # rad, the original's initial angles
    DESIRED_HEIGHT = 0.50  # m, 2/3 of the original's 0.75 m
    FALLEN_HEIGHT = DESIRED_HEIGHT * 0.5 / 0.75  # m, the original's 0.5 m at the same scale
    ROLL_LIMIT, PITCH_LIMIT, YAW_LIMIT = 0.1745, 0.1745, 0.3491  # rad
    JOINT_ANGLE_NOISE = 0.05  # rad, uniform +/- at reset
    JOINT_VELOCITY_NOISE = 0.1  # rad/s, uniform +/- at reset
    HEIGHT_WEIGHT, PITCH_WEIGHT, CONTROL_WEIGHT = 50.0, 20.0, 0.02
    # observation normalisation (see the table)
    LATERAL_SCALE = 1.0  # m
    LINEAR_VELOCITY_SCALE = 2.0  # m/s
    ANGULAR_VELOCITY_SCALE = 5.0  # rad/s
    JOINT_ANGLE_SCALE = math.pi  # rad
    JOINT_VELOCITY_SCALE = 20.0  # rad/s
    # quaternion x, y, z at a tilt to the roll, pitch or yaw termination limit (about one axis)
    QUATERNION_SCALE = np.sin(np.array([ROLL_LIMIT, PITCH_LIMIT, YAW_LIMIT]) / 2.0)

    def __init__(
        self,
        render_mode: str | None = None,
        width: int = 640,
        height: int = 480,
        camera: str | int | None = TRACK_CAMERA,
        stance_feedforward: bool = True,
        fall_penalty: float = FALL_PENALTY,
        roll_weight: float = ROLL_WEIGHT,
        extra_alive_bonus: float = EXTRA_ALIVE_BONUS,
    ):
        super().__init__(render_mode=render_mode, width=width, height=height, camera=camera)
        self.stance_feedforward = bool(stance_feedforward)
        self._set_added_reward(fall_penalty, roll_weight, extra_alive_bonus)
        m = self.model
        name = lambda kind, n: mujoco.mj_name2id(m, kind, n)  # noqa: E731
        self._torso = name(mujoco.mjtObj.mjOBJ_BODY, TORSO_BODY)
        root = name(mujoco.mjtObj.mjOBJ_JOINT, ROOT_JOINT)
        joints = [name(mujoco.mjtObj.mjOBJ_JOINT, j) for j in JOINTS]
        self._actuators = np.array([name(mujoco.mjtObj.mjOBJ_ACTUATOR, a) for a in JOINTS])
        self._feet = np.array([name(mujoco.mjtObj.mjOBJ_GEOM, g) for g in FOOT_GEOMS])
        self._knees = np.array([name(mujoco.mjtObj.mjOBJ_SITE, s) for s in KNEE_SITES])
        self._head = name(mujoco.mjtObj.mjOBJ_SITE, HEAD_SITE)
        self._tail = name(mujoco.mjtObj.mjOBJ_SITE, TAIL_SITE)
        self._floor = name(mujoco.mjtObj.mjOBJ_GEOM, FLOOR_GEOM)
        self._key = name(mujoco.mjtObj.mjOBJ_KEY, STAND_KEY)
        sites = [*self._knees, self._head, self._tail]
        if min(self._torso, root, *joints, *self._actuators, *self._feet, *sites, self._floor, self._key) < 0:
            raise ValueError(
                f"{self.MODEL_FILE} lacks an element the env needs (torso, root, joints, actuators, feet, sites, floor, key)."
            )
        self._root_qpos, self._root_qvel = int(m.jnt_qposadr[root]), int(m.jnt_dofadr[root])
        self._qpos = np.array([m.jnt_qposadr[j] for j in joints])
        self._qvel = np.array([m.jnt_dofadr[j] for j in joints])
        self.joint_ranges = m.jnt_range[joints].copy()
        self.foot_radius = float(m.geom_size[self._feet[0]][0])
        self.total_mass = float(mujoco.mj_getTotalmass(m))
        self.force_scale = self.total_mass * float(np.linalg.norm(m.opt.gravity))  # N, the robot's weight
        self.alive_bonus = 25.0 * self.SAMPLE_TIME / self.FINAL_TIME
        self.stand_angles = np.tile([self.STAND_HIP, self.STAND_KNEE], len(LEGS))
        self.action_space = spaces.Box(-1.0, 1.0, shape=(8,), dtype=np.float32)
        self.observation_space = spaces.Box(*self._observation_bounds(), dtype=np.float32)
        self._contact_force = np.zeros(6)
        self._leg_of_geom = {int(g): leg for leg, g in enumerate(self._feet)}  # foot geom id -> leg index
        self._step_foot_forces = np.zeros((len(LEGS), 2))
        self._previous_action = np.zeros(8)
        self._steps = 0
        self._reset_to_key()
        mujoco.mj_forward(m, self.data)
        # constant torques that hold the stand pose, added to the agent's when stance_feedforward is on
        self.feedforward = self.standing_torques() if self.stance_feedforward else np.zeros(8)

    @classmethod
    def _observation_bounds(cls) -> tuple[np.ndarray, np.ndarray]:
        """Bounds that hold by construction: unit quaternion (scaled), non-negative forces, actions."""
        inf = np.inf
        q = list(1.0 / cls.QUATERNION_SCALE)
        low = [-inf] * 2 + [-1.0] + [-v for v in q] + [-inf] * 22 + [0.0] * 8 + [-1.0] * 8
        high = [inf] * 2 + [1.0] + q + [inf] * 22 + [inf] * 8 + [1.0] * 8
        return np.array(low, dtype=np.float32), np.array(high, dtype=np.float32)

    def scaled_quaternion(self) -> np.ndarray:
        """The torso quaternion as the observation holds it: ``(w, x/s_roll, y/s_pitch, z/s_yaw)``."""
        q = self.torso_quaternion.copy()
        q[1:] /= self.QUATERNION_SCALE
        return q

    # ------------------------------------------------------------------ the robot's state
    def _reset_to_key(self) -> None:
        mujoco.mj_resetDataKeyframe(self.model, self.data, self._key)

    @property
    def foot_forces(self) -> np.ndarray:
        """Contact force on each foot now, ``(4, 2)``: normal force and friction force magnitude, N.

        Summed over the foot's contacts, from ``mj_contactForce`` (the contact frame's first axis
        is the normal), at the current state.
        """
        out = np.zeros((len(LEGS), 2))
        d = self.data
        if d.ncon == 0:
            return out
        f = self._contact_force
        for i, (g1, g2) in enumerate(d.contact.geom[: d.ncon].tolist()):  # plain Python: few contacts
            legs = [self._leg_of_geom[g] for g in (g1, g2) if g in self._leg_of_geom]
            if legs:
                mujoco.mj_contactForce(self.model, d, i, f)
                normal, friction = abs(f[0]), math.hypot(f[1], f[2])
                for leg in legs:
                    out[leg, 0] += normal
                    out[leg, 1] += friction
        return out

    @property
    def step_foot_forces(self) -> np.ndarray:
        """The foot forces (as ``foot_forces``) averaged over the physics steps of the last agent
        step: the contact impulse divided by Ts, what the observation reports. Zero after a reset
        (the feet just touch)."""
        return self._step_foot_forces.copy()

    @property
    def head_height(self) -> float:
        return float(self.data.site_xpos[self._head][2])

    @property
    def tail_height(self) -> float:
        return float(self.data.site_xpos[self._tail][2])

    @property
    def knee_heights(self) -> np.ndarray:
        """Height of each knee site above the floor, m, in ``LEGS`` order."""
        return self.data.site_xpos[self._knees, 2].copy()

    @property
    def foot_heights(self) -> np.ndarray:
        """Height of the lowest point of each foot sphere above the floor, m."""
        return self.data.geom_xpos[self._feet, 2] - self.foot_radius

    def standing_torques(self, joint_angles: np.ndarray | None = None) -> np.ndarray:
        """Joint torques (N m, ``JOINTS`` order) that hold the robot still in a pose.

        Static equilibrium of the floating robot, torso level, feet on the floor carrying vertical
        forces only (the minimum-norm split of the weight among the four feet, which also
        balances the pitch and roll moments). At the stand pose: knees -5.30 N m (front) and
        -4.14 N m (rear), hips -0.57 N m (negative: towards straightening the legs, against
        gravity); the front feet carry 21.9 N each, the rear 17.4 N.
        Computed on a scratch copy: the episode's state is left alone.
        """
        m = self.model
        d = mujoco.MjData(m)
        mujoco.mj_resetDataKeyframe(m, d, self._key)
        d.qpos[self._qpos] = self.stand_angles if joint_angles is None else np.asarray(joint_angles, dtype=float).reshape(8)
        mujoco.mj_kinematics(m, d)
        d.qpos[self._root_qpos + 2] -= float(np.min(d.geom_xpos[self._feet, 2])) - self.foot_radius
        mujoco.mj_forward(m, d)
        jac = np.zeros((len(LEGS), m.nv))
        jacp = np.zeros((3, m.nv))
        for leg, foot in enumerate(self._feet):
            point = d.geom_xpos[foot] - np.array([0.0, 0.0, self.foot_radius])
            mujoco.mj_jac(m, d, jacp, None, point, m.geom_bodyid[foot])
            jac[leg] = jacp[2]
        base = slice(self._root_qvel, self._root_qvel + 6)
        forces = np.linalg.lstsq(jac[:, base].T, d.qfrc_bias[base], rcond=None)[0]
        return d.qfrc_bias[self._qvel] - jac[:, self._qvel].T @ forces

    def height_error(self) -> float:
        """Scaled height error ``(z - DESIRED_HEIGHT) / DESIRED_HEIGHT``."""
        return (self.torso_height - self.DESIRED_HEIGHT) / self.DESIRED_HEIGHT

    def termination_checks(self) -> dict[str, bool]:
        """Each termination rule (``TERMINATION_RULES``) and whether it holds now."""
        roll, pitch, yaw = self.torso_orientation_rpy
        return {
            "fallen": self.torso_height < self.FALLEN_HEIGHT,
            "head_or_tail_below_ground": self.head_height < 0.0 or self.tail_height < 0.0,
            "knee_below_ground": bool(np.any(self.knee_heights < 0.0)),
            "roll_out_of_bounds": abs(roll) > self.ROLL_LIMIT,
            "pitch_out_of_bounds": abs(pitch) > self.PITCH_LIMIT,
            "yaw_out_of_bounds": abs(yaw) > self.YAW_LIMIT,
        }

    # ------------------------------------------------------------------ gym API pieces
    def _joint_torques(self, action: np.ndarray) -> np.ndarray:
        return self.feedforward + self.TORQUE_LIMIT * action  # the motors limit the sum to +/-10 N m

    def _simulate(self) -> None:
        """The base class's agent step, one physics step at a time to average the foot forces."""
        total = np.zeros((len(LEGS), 2))
        for _ in range(self.frame_skip):
            mujoco.mj_step(self.model, self.data)
            total += self.foot_forces
        self._step_foot_forces = total / self.frame_skip
        # mj_step leaves positions, frames and velocities derived from the state *before* its
        # last integration; recompute them so the observation and the checks see the new state.
        mujoco.mj_forward(self.model, self.data)
        if not np.all(np.isfinite(self.data.qpos)) or self.data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number:
            raise RuntimeError(f"{type(self).__name__}: the simulation became unstable (NaN or bad acceleration). Reset the env.")

    def _observation(self) -> np.ndarray:
        x, y, z = self.torso_position
        vx, vy, vz = self.torso_linear_velocity
        obs = np.concatenate(
            [
                [z / self.DESIRED_HEIGHT, y / self.LATERAL_SCALE],
                self.scaled_quaternion(),
                np.array([vx, vz, vy]) / self.LINEAR_VELOCITY_SCALE,
                self.torso_angular_velocity / self.ANGULAR_VELOCITY_SCALE,
                self.joint_angles / self.JOINT_ANGLE_SCALE,
                self.joint_velocities / self.JOINT_VELOCITY_SCALE,
                self._step_foot_forces.reshape(-1) / self.force_scale,
                self._previous_action,
            ]
        )
        return obs.astype(np.float32)

    def _reward_terms(self, forward_velocity: float, action: np.ndarray) -> dict[str, float]:
        pitch = self.torso_orientation_rpy[1]
        return {
            "forward_velocity": float(forward_velocity),
            "alive_bonus": self.alive_bonus,
            "height_penalty": -self.HEIGHT_WEIGHT * self.height_error() ** 2,
            "pitch_penalty": -self.PITCH_WEIGHT * float(pitch) ** 2,
            "control_penalty": -self.CONTROL_WEIGHT * float(np.sum(action**2)),
        }

    def _joint_option(self, options: dict, key: str) -> np.ndarray | None:
        if key not in options:
            return None
        value = np.asarray(options[key], dtype=float).reshape(-1)
        if value.shape != (8,) or not np.all(np.isfinite(value)):
            raise ValueError(f"options[{key!r}] must be 8 finite values in joint order {JOINTS}; got {options[key]!r}.")
        return value

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        rng = self.np_random
        options = options or {}
        q = self._joint_option(options, "joint_angles")
        qd = self._joint_option(options, "joint_velocities")
        if q is None:
            q = self.stand_angles + rng.uniform(-self.JOINT_ANGLE_NOISE, self.JOINT_ANGLE_NOISE, 8)
        elif np.any(q < self.joint_ranges[:, 0]) or np.any(q > self.joint_ranges[:, 1]):
            raise ValueError(f"options['joint_angles'] must lie within the joint ranges {self.joint_ranges.tolist()}; got {q}.")
        if qd is None:
            qd = rng.uniform(-self.JOINT_VELOCITY_NOISE, self.JOINT_VELOCITY_NOISE, 8)
        self._reset_to_key()
        d, r = self.data, self._root_qpos
        d.qpos[self._qpos] = q
        d.qpos[r : r + 3] = 0.0
        d.qpos[r + 3 : r + 7] = (1.0, 0.0, 0.0, 0.0)
        mujoco.mj_kinematics(self.model, d)
        d.qpos[r + 2] = -float(np.min(self.foot_heights))  # lowest foot on the floor
        d.qvel[:] = 0.0
        d.qvel[self._qvel] = qd
        d.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, d)
        self._previous_action = np.zeros(8)
        self._step_foot_forces = np.zeros((len(LEGS), 2))
        self._steps = 0
        return self._observation(), self._info(None, None)


def stand_pd_action(
    env: QuadrupedWalkEnv, kp: float = 40.0, kd: float = 1.0, feedforward: np.ndarray | None = None
) -> np.ndarray:
    """A PD controller that holds the joints at the standing angles.

    Torque ``feedforward + kp (q* - q) - kd dq`` (N m, with ``kp`` in N m/rad and ``kd`` in
    N m s/rad), saturated at the torque limit and returned as a normalised action. Pass
    ``env.standing_torques()`` (compute it once) as ``feedforward``: the robot
    then stands at 0.500 m without saturating. Without it the PD alone must make the holding
    torque from an angle error: at ``kp=40`` the robot sags until the knees saturate and it
    falls in most episodes; at ``kp=60, kd=1.5`` it stands, 2.6 cm low (which the height
    penalty makes cost about 0.13 per step, more than the alive bonus). Stiffer gains
    (``kp >= 100``) oscillate at the agent's 40 Hz and tip the torso over.
    """
    ff = 0.0 if feedforward is None else np.asarray(feedforward, dtype=float)
    tau = ff + kp * (env.stand_angles - env.joint_angles) - kd * env.joint_velocities
    return np.clip(tau / env.TORQUE_LIMIT, -1.0, 1.0).astype(np.float32)
