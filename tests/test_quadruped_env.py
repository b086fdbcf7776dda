import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from course_lib.envs.quadruped import JOINTS, LEGS, TERMINATION_RULES, QuadrupedWalkEnv, stand_pd_action
from course_lib.rendering import RenderingUnavailableError

MODEL = Path(__file__).resolve().parents[1] / "models" / "quadruped" / "quadruped.xml"
L, FOOT_RADIUS = 0.35, 0.025
STAND_HEIGHT = 2 * L * math.cos(0.8234) + FOOT_RADIUS  # 0.50081 m
HIP_X, HIP_Y = 0.25, 0.25  # hips at (+/-HIP_X, +/-HIP_Y, 0) in the torso frame: a 0.5 m x 0.5 m stance


@pytest.fixture(scope="module")
def env():
    e = QuadrupedWalkEnv(stance_feedforward=False)
    yield e
    e.close()


def _exact(e):
    """Reset options for the stand pose without the random deviations."""
    return {"joint_angles": e.stand_angles, "joint_velocities": np.zeros(8)}


def _place(e, joint_angles=None, rpy=(0.0, 0.0, 0.0), height=None):
    """Put the robot in a constructed state at rest: the torso at ``rpy`` (z-y-x) and, unless
    ``height`` is given, as high as makes the lowest foot touch the floor."""
    e.reset(seed=0, options=_exact(e))
    d = e.data
    if joint_angles is not None:
        d.qpos[e._qpos] = joint_angles
    roll, pitch, yaw = rpy
    quat = np.zeros(4)
    mat = (
        np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        @ np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]])
        @ np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]])
    )
    mujoco.mju_mat2Quat(quat, mat.reshape(-1))
    d.qpos[3:7] = quat
    d.qpos[2] = 0.0
    mujoco.mj_kinematics(e.model, d)
    d.qpos[2] = -np.min(e.foot_heights) if height is None else height
    d.qvel[:] = 0.0
    mujoco.mj_forward(e.model, d)


# ---------------------------------------------------------------------------- the model
def test_model_structure():
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    assert [m.joint(i).name for i in range(1, m.njnt)] == list(JOINTS)
    assert m.joint(0).type == mujoco.mjtJoint.mjJNT_FREE
    for j in JOINTS:
        assert m.joint(j).type == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_allclose(m.joint(j).axis, [0, 1, 0])  # pitch about the lateral axis
        assert m.joint(j).damping[0] == pytest.approx(0.5) and m.joint(j).armature[0] > 0  # motor back-EMF, lumped
    assert [m.actuator(i).name for i in range(m.nu)] == list(JOINTS)
    assert [m.joint(m.actuator(a).trnid[0]).name for a in JOINTS] == list(JOINTS)
    np.testing.assert_allclose(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_allclose(m.actuator_ctrlrange, [[-10, 10]] * 8)
    assert round(0.025 / m.opt.timestep) * m.opt.timestep == pytest.approx(0.025) and m.opt.timestep <= 0.005
    torso = m.geom("torso")
    np.testing.assert_allclose(torso.size, [0.3, HIP_Y - 0.025, 0.05])  # hips just outside its sides
    assert m.body("torso").mass[0] == pytest.approx(6.0) and mujoco.mj_getTotalmass(m) == pytest.approx(8.0)
    for leg in LEGS:
        sx = 1 if leg.startswith("front") else -1
        sy = 1 if leg.endswith("left") else -1
        np.testing.assert_allclose(m.body(f"{leg}_thigh").pos, [sx * HIP_X, sy * HIP_Y, 0])
        foot = m.geom(f"{leg}_foot")
        assert foot.type == mujoco.mjtGeom.mjGEOM_SPHERE and foot.size[0] == pytest.approx(FOOT_RADIUS)
        assert foot.friction[0] == pytest.approx(1.0)
        for part in ("thigh", "shank"):
            g = m.geom(f"{leg}_{part}")
            assert g.type == mujoco.mjtGeom.mjGEOM_CAPSULE and 2 * g.size[1] == pytest.approx(L)
        assert m.site(f"{leg}_knee_site").id >= 0
    assert m.site("head").id >= 0 and m.site("tail").id >= 0 and m.camera("track").id >= 0


def test_only_feet_and_torso_touch_the_floor_and_legs_do_not_collide(env):
    m = env.model
    floor = m.geom("floor").id
    collide = lambda a, b: bool(m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a])  # noqa: E731
    robot = [g for g in range(m.ngeom) if g != floor]
    with_floor = {m.geom(g).name for g in robot if collide(g, floor)}
    assert with_floor == {"torso", *(f"{leg}_foot" for leg in LEGS)}
    assert not any(collide(a, b) for a in robot for b in robot)


def test_stand_keyframe_feet_on_the_ground_under_the_hips():
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    np.testing.assert_allclose(d.qpos[7:], np.tile([-0.8234, 1.6468], 4))
    assert d.body("torso").xipos[2] == pytest.approx(STAND_HEIGHT, abs=1e-6)
    assert abs(STAND_HEIGHT - QuadrupedWalkEnv.DESIRED_HEIGHT) < 0.002  # the documented 0.50 m
    for leg in LEGS:
        foot = d.geom(f"{leg}_foot").xpos
        assert foot[2] - FOOT_RADIUS == pytest.approx(0.0, abs=1e-6)  # touching, not penetrating
        np.testing.assert_allclose(foot[:2], d.body(f"{leg}_thigh").xpos[:2], atol=1e-6)  # under the hip
        knee = d.site(f"{leg}_knee_site").xpos
        assert knee[0] > foot[0] and knee[2] > 0.2  # knees forward, well above the floor


# ---------------------------------------------------------------------------- spaces, observation
def test_spaces(env):
    assert env.observation_space.shape == (44,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (8,)
    np.testing.assert_array_equal(env.action_space.low, -np.ones(8))
    np.testing.assert_array_equal(env.action_space.high, np.ones(8))
    assert env.dt == env.SAMPLE_TIME == 0.025 and env.frame_skip == 5
    assert env.MAX_STEPS == 400 == round(env.FINAL_TIME / env.SAMPLE_TIME) and env.FINAL_TIME == 10.0
    assert env.alive_bonus == pytest.approx(0.0625)
    assert env.FALLEN_HEIGHT == pytest.approx(1 / 3) and env.DESIRED_HEIGHT == 0.5


def test_observation_at_the_exact_stand(env):
    obs, info = env.reset(seed=0, options=_exact(env))
    assert env.observation_space.contains(obs)
    assert obs[0] == pytest.approx(STAND_HEIGHT / 0.5, abs=1e-6) and obs[1] == 0
    np.testing.assert_allclose(obs[2:6], [1, 0, 0, 0], atol=1e-7)
    np.testing.assert_allclose(obs[6:12], 0, atol=1e-7)
    np.testing.assert_allclose(obs[12:20], np.tile([-0.8234, 1.6468], 4) / math.pi, rtol=1e-6)
    np.testing.assert_allclose(obs[20:44], 0)  # at rest, no contact force yet, no previous action
    assert info["termination_reason"] is None
    np.testing.assert_allclose(env.foot_heights, 0, atol=1e-9)


def test_random_reset_ranges_and_no_penetration(env):
    dq, dv = [], []
    for seed in range(30):
        obs, _ = env.reset(seed=seed)
        dq.append(env.joint_angles - env.stand_angles)
        dv.append(env.joint_velocities)
        assert np.min(env.foot_heights) == pytest.approx(0.0, abs=1e-9) and np.all(env.foot_heights >= -1e-9)
        assert env.data.ncon == 0 or np.all(env.data.contact.dist[: env.data.ncon] >= -1e-9)
        np.testing.assert_allclose(env.torso_orientation_rpy, 0, atol=1e-12)
        np.testing.assert_allclose(env.data.qvel[:6], 0)
        np.testing.assert_allclose(obs[20:28] * env.JOINT_VELOCITY_SCALE, env.joint_velocities, rtol=1e-5)
    dq, dv = np.abs(dq), np.abs(dv)
    assert dq.max() <= 0.05 + 1e-12 and dq.max() > 0.045
    assert dv.max() <= 0.1 + 1e-12 and dv.max() > 0.09


def test_observation_layout_while_standing(env):
    obs, _ = env.reset(seed=3)
    ff = env.standing_torques()
    env.reset(seed=3)
    for _ in range(60):
        a = stand_pd_action(env, feedforward=ff)
        obs, *_ = env.step(a)
    x, y, z = env.torso_position
    vx, vy, vz = env.torso_linear_velocity
    np.testing.assert_allclose(obs[0:2], [z / 0.5, y], rtol=1e-5, atol=1e-7)
    q = env.data.qpos[3:7]
    half_limits = np.array([0.1745, 0.1745, 0.3491]) / 2
    np.testing.assert_allclose(obs[2], q[0], atol=1e-7)
    np.testing.assert_allclose(obs[3:6], q[1:] / np.sin(half_limits), rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(obs[6:9], np.array([vx, vz, vy]) / 2.0, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[9:12], env.torso_angular_velocity / 5.0, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[12:20], env.joint_angles / math.pi, rtol=1e-5)
    np.testing.assert_allclose(obs[20:28], env.joint_velocities / 20.0, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[36:44], a, rtol=1e-6)
    # standing still: the feet's normal forces carry the weight, with little friction
    forces = obs[28:36].reshape(4, 2) * env.force_scale
    np.testing.assert_allclose(forces, env.step_foot_forces, rtol=1e-5)
    assert forces[:, 0].sum() == pytest.approx(8.0 * 9.81, rel=0.03)
    assert np.all(forces[:, 0] > 10) and np.all(forces[:, 1] < 0.3 * forces[:, 0])
    assert np.all((obs[28:36:2] > 0.15) & (obs[28:36:2] < 0.35))  # about a quarter of the weight each


def test_velocity_frames_in_free_flight(env):
    """Linear velocities are in the world frame (x, z, y order), angular rates in the torso's."""
    _place(env, rpy=(0.0, 0.0, 0.3), height=1.5)  # yawed, in the air: no contact
    d = env.data
    d.qvel[0:3] = (0.3, -0.2, 0.1)  # world frame
    d.qvel[3:6] = (0.4, -0.3, 0.2)  # torso frame
    mujoco.mj_forward(env.model, d)
    obs0 = env._observation()
    np.testing.assert_allclose(obs0[6:9] * 2.0, [0.3, 0.1, -0.2], atol=1e-6)
    np.testing.assert_allclose(obs0[9:12] * 5.0, [0.4, -0.3, 0.2], atol=1e-6)
    x0, q0 = env.torso_position, env.torso_quaternion
    obs1, _, _, _, info = env.step(np.zeros(8))
    # ballistic torso centre (the legs hardly move in 25 ms): x speed kept, z speed loses g Ts
    assert info["forward_velocity"] == pytest.approx(0.3, abs=0.01)
    assert obs1[7] * 2.0 == pytest.approx(0.1 - 9.81 * 0.025, abs=0.01)
    assert (info["torso_position"] - x0)[1] / 0.025 == pytest.approx(-0.2, abs=0.01)
    # the rotation over the step, expressed in the torso frame, is the mean of the body rates
    rot = np.zeros(3)
    mujoco.mju_subQuat(rot, env.torso_quaternion, q0)
    np.testing.assert_allclose(rot / 0.025, 0.5 * (obs0[9:12] + obs1[9:12]) * 5.0, atol=0.01)


def test_observations_stay_about_normalised_under_random_torques(env):
    """Every entry stays about in [-1, 1] while the rules let the episode go on; the observation
    of the step that ends it may overshoot (a tilt past its limit, the impact of a crash) but stays
    in the space and of order 1."""
    rng = np.random.default_rng(0)
    seen, final = [], []

    def record(obs, term):
        assert env.observation_space.contains(obs)
        (final if term else seen).append(obs)

    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        record(obs, False)
        for _ in range(100):
            obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 8))
            record(obs, term)
            if term or trunc:
                break
    # and longer episodes: random torques on top of the standing controller
    ff = env.standing_torques()
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        for _ in range(150):
            a = np.clip(stand_pd_action(env, feedforward=ff) + rng.uniform(-0.5, 0.5, 8), -1, 1)
            obs, _, term, trunc, _ = env.step(a)
            record(obs, term)
            if term or trunc:
                break
    seen, final = np.abs(np.array(seen)), np.abs(np.array(final))
    assert len(seen) > 250 and len(final) >= 15
    assert seen.max() <= 1.5, np.argmax(seen.max(axis=0))
    assert np.percentile(seen, 99) <= 1.1
    assert final.max() <= 3.0, np.argmax(final.max(axis=0))


def _contact_foot_forces(e, d):
    """Per leg (normal, friction magnitude) summed over ``d``'s contacts, from mj_contactForce."""
    legs = {int(g): leg for leg, g in enumerate(e._feet)}
    out, f = np.zeros((4, 2)), np.zeros(6)
    for i, (g1, g2) in enumerate(d.contact.geom[: d.ncon].tolist()):
        for g in (g1, g2):
            if g in legs:
                mujoco.mj_contactForce(e.model, d, i, f)
                out[legs[g]] += abs(f[0]), math.hypot(f[1], f[2])
    return out


def test_step_foot_forces_average_the_contact_forces_of_the_physics_steps(env):
    """The foot sensors' samples give what mj_contactForce gives after each physics step, exactly:
    standing (four feet down) and falling over (feet lifting, the torso on the floor)."""
    ff = env.standing_torques()
    rng = np.random.default_rng(6)
    for seed, noise in ((1, 0.1), (2, 1.0)):
        env.reset(seed=seed)
        scratch = mujoco.MjData(env.model)
        for _ in range(40):
            a = np.clip(stand_pd_action(env, feedforward=ff) + rng.uniform(-noise, noise, 8), -1, 1)
            mujoco.mj_copyData(scratch, env.model, env.data)
            _, _, terminated, _, _ = env.step(a)
            scratch.ctrl[:] = env.data.ctrl
            total = np.zeros((4, 2))
            for _ in range(env.frame_skip):
                mujoco.mj_step(env.model, scratch)
                total += _contact_foot_forces(env, scratch)
            np.testing.assert_array_equal(env.step_foot_forces, total / env.frame_skip)
            np.testing.assert_array_equal(env.foot_forces, _contact_foot_forces(env, scratch))
            if terminated:
                break


def test_each_foot_has_its_force_sensor(env):
    m = env.model
    for leg in LEGS:
        sensor = m.sensor(f"{leg}_foot_force")
        assert sensor.type[0] == mujoco.mjtSensor.mjSENS_CONTACT and m.geom(sensor.objid[0]).name == f"{leg}_foot"
        assert m.sensor_history[sensor.id][0] == env.frame_skip  # one sample per physics step of an agent step


# ---------------------------------------------------------------------------- reward
def test_reward_terms(env):
    env.reset(seed=2)
    ff = env.standing_torques()
    env.reset(seed=2)
    rng = np.random.default_rng(2)
    x_before = env.torso_position[0]
    for _ in range(40):
        a = np.clip(stand_pd_action(env, feedforward=ff) + rng.uniform(-0.2, 0.2, 8), -1, 1)
        _, r, term, _, info = env.step(a)
        keys = ("forward_velocity", "alive_bonus", "height_penalty", "pitch_penalty", "control_penalty")
        assert env.REWARD_TERMS == keys + ("fall_penalty", "roll_penalty", "extra_alive_bonus")  # their sum: test_env_contract
        assert info["roll_penalty"] == pytest.approx(-env.roll_weight * info["torso_orientation_rpy"][0] ** 2)
        x, _, z = info["torso_position"]
        assert info["forward_velocity"] == pytest.approx((x - x_before) / 0.025, rel=1e-9, abs=1e-12)
        assert info["alive_bonus"] == pytest.approx(25 * 0.025 / 10)
        assert info["height_penalty"] == pytest.approx(-50 * ((z - 0.5) / 0.5) ** 2)
        assert info["pitch_penalty"] == pytest.approx(-20 * info["torso_orientation_rpy"][1] ** 2)
        assert info["control_penalty"] == pytest.approx(-0.02 * np.sum(a.astype(np.float64) ** 2), rel=1e-6)
        assert all(isinstance(info[k], float) for k in keys)
        x_before = x
        assert not term


# ---------------------------------------------------------------------------- termination
FOLDED = np.tile([-1.5, 2.6], 4)  # legs tucked up: feet and knees high under the torso


@pytest.mark.parametrize(
    "rule,state",
    [
        ("fallen", {"joint_angles": FOLDED, "height": 0.30}),
        ("knee_below_ground", {"joint_angles": np.tile([0.0, 2.6], 4), "height": 0.345}),  # shank folded up, knee at -5 mm
        ("roll_out_of_bounds", {"rpy": (0.18, 0.0, 0.0)}),
        ("roll_out_of_bounds", {"rpy": (-0.18, 0.0, 0.0)}),
        ("pitch_out_of_bounds", {"rpy": (0.0, 0.18, 0.0)}),
        ("pitch_out_of_bounds", {"rpy": (0.0, -0.18, 0.0)}),
        ("yaw_out_of_bounds", {"rpy": (0.0, 0.0, 0.36)}),
        ("yaw_out_of_bounds", {"rpy": (0.0, 0.0, -0.36)}),
    ],
)
def test_each_termination_rule_alone(env, rule, state):
    _place(env, **state)
    checks = env.termination_checks()
    assert [k for k, v in checks.items() if v] == [rule]
    assert env.termination_reason() == rule
    # and the env ends the episode on it
    _, _, terminated, truncated, info = env.step(np.zeros(8))
    assert terminated and not truncated and info["termination_reason"] == rule


@pytest.mark.parametrize("rpy", [(0.0, 1.2, 0.0), (0.0, -1.2, 0.0)])
def test_head_or_tail_below_ground(env, rpy):
    # The torso (half-length 0.3 m) can only put an end below the floor from below the fallen
    # height (1/3 m), so this rule never fires alone; it is checked on its own flag.
    _place(env, joint_angles=FOLDED, rpy=rpy, height=0.2)
    end = env.head_height if rpy[1] > 0 else env.tail_height
    assert end < 0
    checks = env.termination_checks()
    assert checks["head_or_tail_below_ground"] and checks["fallen"]
    assert env.termination_reason() == "fallen"  # the first rule, in TERMINATION_RULES order


def test_no_rule_holds_inside_the_bounds(env):
    _place(env, rpy=(0.17, -0.17, 0.34))
    assert env.termination_reason() is None and not any(env.termination_checks().values())
    assert tuple(env.termination_checks()) == TERMINATION_RULES


def test_zero_torque_collapses_but_the_pd_controller_stands():
    e = QuadrupedWalkEnv(stance_feedforward=False)
    e.reset(seed=0)
    for _ in range(40):
        _, _, term, _, info = e.step(np.zeros(8))
        if term:
            break
    assert term and info["termination_reason"] == "fallen" and info["time"] < 0.5
    # the static holding torques leave margin under the 10 N m limit
    ff = e.standing_torques()
    np.testing.assert_allclose(ff, np.tile([-0.567, -5.304], 2).tolist() + np.tile([-0.567, -4.14], 2).tolist(), atol=0.01)
    assert np.max(np.abs(ff)) < 0.6 * e.TORQUE_LIMIT
    for seed in range(3):
        e.reset(seed=seed)
        total = 0.0
        for _ in range(400):
            a = stand_pd_action(e, feedforward=ff)
            assert np.max(np.abs(a)) < 1.0  # never saturates
            _, r, term, _, _ = e.step(a)
            total += r
            assert not term
        assert abs(e.torso_height - 0.5) < 0.005 and total > 15  # standing still earns ~17.5, to the time limit


# ---------------------------------------------------------------------------- API


def test_bad_reset_options_and_arguments():
    e = QuadrupedWalkEnv(stance_feedforward=False)
    with pytest.raises(ValueError, match="joint_angles"):
        e.reset(options={"joint_angles": [0.0] * 7})
    with pytest.raises(ValueError, match="joint ranges"):
        e.reset(options={"joint_angles": [0.0, -1.0] * 4})  # knees cannot bend backwards
    with pytest.raises(ValueError, match="joint_velocities"):
        e.reset(options={"joint_velocities": [math.inf] * 8})
    with pytest.raises(ValueError, match="unknown reset options"):
        e.reset(options={"foot_offset": 0.0})
    with pytest.raises(ValueError, match="render_mode"):
        QuadrupedWalkEnv(render_mode="human", stance_feedforward=False)


def test_headless_rgb_render():
    e = QuadrupedWalkEnv(render_mode="rgb_array", width=160, height=120)
    e.reset(seed=0)
    try:
        frame = e.render()
    except RenderingUnavailableError as exc:  # pragma: no cover - depends on the machine's OpenGL
        pytest.skip(str(exc))
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5
    e.close()


def test_stance_feedforward_is_added_to_the_agents_torques():
    on, off = QuadrupedWalkEnv(), QuadrupedWalkEnv(stance_feedforward=False)
    np.testing.assert_allclose(on.feedforward, on.standing_torques())
    assert not off.feedforward.any()
    a = np.full(8, 0.1, dtype=np.float32)
    for e in (on, off):
        e.reset(seed=0)
        e.step(a)
        np.testing.assert_allclose(e.data.ctrl, e.feedforward + 1.0, atol=1e-6)  # 0.1 x 10 N m on top


def test_zero_action_stands_longer_with_the_feedforward():
    def steps(env):
        lengths = []
        for seed in range(5):
            env.reset(seed=seed)
            terminated, n = False, 0
            while not terminated and n < env.MAX_STEPS:
                *_, terminated, _, _ = env.step(np.zeros(8, dtype=np.float32))
                n += 1
            lengths.append(n)
        return np.mean(lengths)

    assert steps(QuadrupedWalkEnv()) > 2 * steps(QuadrupedWalkEnv(stance_feedforward=False))


@pytest.mark.parametrize("axis, limit", [(0, 0.1745), (1, 0.1745), (2, 0.3491)])
def test_quaternion_reads_one_at_the_termination_limit(env, axis, limit):
    """A tilt to a termination angle about one axis gives +/-1 in that quaternion entry."""
    env.reset(seed=0)
    for sign in (1.0, -1.0):
        half = sign * limit / 2
        q = np.zeros(4)
        q[0], q[1 + axis] = np.cos(half), np.sin(half)
        env.data.qpos[3:7] = q
        mujoco.mj_forward(env.model, env.data)
        obs = env.unwrapped._observation()
        expected = np.zeros(3)
        expected[axis] = sign
        np.testing.assert_allclose(obs[3:6], expected, atol=1e-6)
        assert env.observation_space.contains(obs)
