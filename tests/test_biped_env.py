import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from course_lib.envs.biped import JOINTS, LEGS, TERMINATION_RULES, BipedWalkEnv, leg_angles, stand_pd_action
from course_lib.rendering import RenderingUnavailableError

MODEL = Path(__file__).resolve().parents[1] / "models" / "biped" / "biped.xml"
L, HIP_HEIGHT, FOOT_THICKNESS, HIP_BELOW_TORSO = 0.1, 0.18, 0.01, 0.02
STAND_HEIGHT = FOOT_THICKNESS + HIP_HEIGHT + HIP_BELOW_TORSO  # 0.21 m
HALF = math.acos(HIP_HEIGHT / (2 * L))  # 0.4510 rad: each segment's lean in the standing pose
STAND = np.array([-HALF, 2 * HALF, -HALF] * 2)  # JOINTS order: ankle, knee, hip per leg
KP, KD = 10.0, 0.05  # the standing PD of the docstring


@pytest.fixture(scope="module")
def env():
    e = BipedWalkEnv()
    yield e
    e.close()


def _exact(offset=0.0, velocity=(0.0, 0.0)):
    """Reset options that replace the random draws."""
    return {"foot_offset": offset, "torso_velocity": list(velocity)}


def _rotation(roll, pitch, yaw):
    return (
        np.array([[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]])
        @ np.array([[math.cos(pitch), 0, math.sin(pitch)], [0, 1, 0], [-math.sin(pitch), 0, math.cos(pitch)]])
        @ np.array([[1, 0, 0], [0, math.cos(roll), -math.sin(roll)], [0, math.sin(roll), math.cos(roll)]])
    )


def _place(e, joint_angles=None, rpy=(0.0, 0.0, 0.0), height=None, lateral=0.0):
    """Put the robot in a constructed state at rest: the torso at ``rpy`` (z-y-x), ``lateral`` m to
    the side and, unless ``height`` is given, as high as makes the lowest foot corner touch the floor."""
    e.reset(seed=0, options=_exact())
    d = e.data
    if joint_angles is not None:
        d.qpos[e._qpos] = joint_angles
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, _rotation(*rpy).reshape(-1))
    d.qpos[3:7] = quat
    d.qpos[0:3] = (0.0, lateral, 0.0)
    mujoco.mj_kinematics(e.model, d)
    d.qpos[2] = -np.min(e.foot_heights) if height is None else height
    d.qvel[:] = 0.0
    mujoco.mj_forward(e.model, d)


# ---------------------------------------------------------------------------- the model
def test_model_structure():
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    assert m.joint(0).type == mujoco.mjtJoint.mjJNT_FREE and m.joint(0).name == "root"
    assert sorted(m.joint(i).name for i in range(1, m.njnt)) == sorted(JOINTS) and m.njnt == 7
    for j in JOINTS:
        assert m.joint(j).type == mujoco.mjtJoint.mjJNT_HINGE
        np.testing.assert_allclose(m.joint(j).axis, [0, 1, 0])  # pitch about the lateral axis
        assert m.joint(j).damping[0] > 0 and m.joint(j).armature[0] > 0
    assert [m.actuator(i).name for i in range(m.nu)] == list(JOINTS)  # actuator order = action order
    assert [m.joint(m.actuator(a).trnid[0]).name for a in JOINTS] == list(JOINTS)
    np.testing.assert_allclose(m.actuator_gear[:, 0], 1.0)
    np.testing.assert_allclose(m.actuator_ctrlrange, [[-3, 3]] * 6)
    assert round(0.025 / m.opt.timestep) * m.opt.timestep == pytest.approx(0.025) and m.opt.timestep <= 0.005
    np.testing.assert_allclose(m.geom("torso").size, [0.025, 0.04, 0.04])  # 5 x 8 x 8 cm, the original's
    assert m.body("torso").mass[0] == pytest.approx(1.5) and mujoco.mj_getTotalmass(m) == pytest.approx(2.0)
    for leg in LEGS:
        foot = m.geom(f"{leg}_foot")
        assert foot.type == mujoco.mjtGeom.mjGEOM_BOX
        np.testing.assert_allclose(foot.size, [0.025, 0.02, 0.005])  # 5 x 4 x 1 cm
        assert foot.friction[0] == pytest.approx(1.0)
        for part in ("thigh", "shank"):
            g = m.geom(f"{leg}_{part}")
            assert g.type == mujoco.mjtGeom.mjGEOM_CAPSULE and 2 * g.size[1] == pytest.approx(L)
        assert m.joint(f"{leg}_knee").range[0] == 0.0  # knees do not over-extend
    assert m.camera("track").mode == mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM


def test_only_feet_and_torso_touch_the_floor_and_nothing_self_collides(env):
    m = env.model
    floor = m.geom("floor").id
    collide = lambda a, b: bool(m.geom_contype[a] & m.geom_conaffinity[b] or m.geom_contype[b] & m.geom_conaffinity[a])  # noqa: E731
    robot = [g for g in range(m.ngeom) if g != floor]
    assert {m.geom(g).name for g in robot if collide(g, floor)} == {"torso", "left_foot", "right_foot"}
    assert not any(collide(a, b) for a in robot for b in robot)


def test_stand_keyframe_feet_flat_on_the_floor_under_the_hips():
    m = mujoco.MjModel.from_xml_path(str(MODEL))
    d = mujoco.MjData(m)
    mujoco.mj_resetDataKeyframe(m, d, m.key("stand").id)
    mujoco.mj_forward(m, d)
    for leg in LEGS:
        angles = [d.joint(f"{leg}_{part}").qpos[0] for part in ("ankle", "knee", "hip")]
        np.testing.assert_allclose(angles, [-HALF, 2 * HALF, -HALF], atol=1e-11)
        foot = d.geom(f"{leg}_foot")
        np.testing.assert_allclose(foot.xmat.reshape(3, 3), np.eye(3), atol=1e-11)  # flat
        assert foot.xpos[2] - 0.005 == pytest.approx(0.0, abs=1e-11)  # sole touching, not penetrating
        ankle, hip = d.body(f"{leg}_foot").xpos, d.body(f"{leg}_thigh").xpos
        np.testing.assert_allclose(ankle[:2], hip[:2], atol=1e-11)  # ankle straight under the hip
        assert hip[2] - ankle[2] == pytest.approx(HIP_HEIGHT)
        assert d.body(f"{leg}_shank").xpos[0] > hip[0] + 0.04  # knee forward
    assert d.body("torso").xipos[2] == pytest.approx(STAND_HEIGHT, abs=1e-12)
    assert BipedWalkEnv.DESIRED_HEIGHT == STAND_HEIGHT


@pytest.mark.parametrize("offset", [-0.05, -0.02, 0.0, 0.03, 0.05])
def test_leg_angles_put_the_ankle_where_asked_with_the_foot_flat(offset):
    ankle, knee, hip = leg_angles(offset, HIP_HEIGHT)
    thigh, shank = hip, hip + knee  # absolute segment angles, positive swinging backwards
    x = -L * (math.sin(thigh) + math.sin(shank))
    z = -L * (math.cos(thigh) + math.cos(shank))
    assert (x, z) == pytest.approx((offset, -HIP_HEIGHT), abs=1e-12)
    assert hip + knee + ankle == pytest.approx(0.0, abs=1e-12) and knee > 0  # foot flat, knee forward
    with pytest.raises(ValueError, match="reach"):
        leg_angles(0.1, HIP_HEIGHT)


# ---------------------------------------------------------------------------- spaces, observation
def test_spaces(env):
    assert env.observation_space.shape == (29,) and env.observation_space.dtype == np.float32
    assert env.action_space.shape == (6,)
    np.testing.assert_array_equal(env.action_space.low, -np.ones(6))
    np.testing.assert_array_equal(env.action_space.high, np.ones(6))
    assert env.dt == env.SAMPLE_TIME == 0.025 and env.frame_skip == 5
    assert env.MAX_STEPS == 400 == round(env.FINAL_TIME / env.SAMPLE_TIME) and env.FINAL_TIME == 10.0
    assert env.alive_bonus == pytest.approx(0.0625) and env.TORQUE_LIMIT == 3.0
    assert env.FALLEN_HEIGHT == 0.1 and env.LATERAL_LIMIT == 1.0 and env.ANGLE_LIMIT == 0.7854


def test_observation_at_the_exact_stand(env):
    obs, info = env.reset(seed=0, options=_exact())
    assert env.observation_space.contains(obs)
    assert obs[0] == 0 and obs[1] == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(obs[2:11], 0, atol=1e-7)
    np.testing.assert_allclose(obs[11:17], STAND / math.pi, rtol=1e-6)
    np.testing.assert_allclose(obs[17:29], 0)  # at rest, no previous action
    assert info["termination_reason"] is None
    np.testing.assert_allclose(env.foot_heights, 0, atol=1e-12)
    np.testing.assert_allclose(env.stand_angles, STAND, atol=1e-12)


def test_random_reset_as_the_original(env):
    starts, offsets, speeds = [], [], []
    for seed in range(200):
        obs, _ = env.reset(seed=seed)
        q = env.joint_angles
        # left and right legs mirror each other (left foot ahead by the offset, right behind)
        left, right = q[:3], q[3:]
        offset = -L * (math.sin(left[2]) + math.sin(left[2] + left[1]))
        np.testing.assert_allclose(right, leg_angles(-offset, HIP_HEIGHT), atol=1e-9)
        np.testing.assert_allclose(env.stand_angles, q)
        np.testing.assert_allclose(env.foot_heights, 0, atol=1e-12)  # both soles on the floor, flat
        assert env.data.ncon == 0 or np.all(env.data.contact.dist[: env.data.ncon] >= -1e-12)
        np.testing.assert_allclose(env.torso_orientation_rpy, 0, atol=1e-12)
        np.testing.assert_allclose(env.joint_velocities, 0)
        np.testing.assert_allclose(env.data.qvel[2:6], 0)
        v = env.data.qvel[:2]
        np.testing.assert_allclose(obs[2:4], v, atol=1e-7)
        starts.append(offset != pytest.approx(0.0, abs=1e-12))
        offsets.append(offset)
        speeds.append(v.copy())
    offsets, speeds = np.abs(offsets), np.abs(speeds)
    assert 0.4 < np.mean(starts) < 0.6  # half the episodes start from the standing pose
    assert offsets.max() <= 0.05 + 1e-12 and offsets.max() > 0.045
    moving = speeds.max(axis=1) > 0
    assert 0.15 < moving.mean() < 0.35 and np.all(np.array(starts)[moving])  # a quarter move, only random starts
    assert speeds[:, 0].max() <= 0.05 and speeds[:, 0].max() > 0.04
    assert speeds[:, 1].max() <= 0.025 and speeds[:, 1].max() > 0.02


def test_reset_options_replace_the_draws(env):
    obs, _ = env.reset(seed=5, options=_exact(0.04, (0.03, -0.01)))
    np.testing.assert_allclose(env.joint_angles, [*leg_angles(0.04, HIP_HEIGHT), *leg_angles(-0.04, HIP_HEIGHT)])
    np.testing.assert_allclose(obs[2:4], [0.03, -0.01], rtol=1e-6)
    assert env.data.body("left_foot").xpos[0] - env.data.body("left_thigh").xpos[0] == pytest.approx(0.04)


def test_observation_layout_while_moving(env):
    env.reset(seed=3, options=_exact(0.03, (0.05, 0.02)))
    rng = np.random.default_rng(3)
    for _ in range(8):
        a = np.clip(stand_pd_action(env, kp=KP, kd=KD) + rng.uniform(-0.3, 0.3, 6), -1, 1)
        obs, *_ = env.step(a)
    _, y, z = env.torso_position
    roll, pitch, yaw = env.torso_orientation_rpy
    wx, wy, wz = env.torso_angular_velocity
    np.testing.assert_allclose(obs[0:2], [y, z / 0.21], rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[2:5], env.torso_linear_velocity / 1.0, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[5:8], np.array([yaw, pitch, roll]) / 0.7854, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[8:11], np.array([wz, wy, wx]) / 10.0, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[11:17], env.joint_angles / math.pi, rtol=1e-5)
    np.testing.assert_allclose(obs[17:23], env.joint_velocities / 15.0, rtol=1e-5, atol=1e-7)
    np.testing.assert_allclose(obs[23:29], a, rtol=1e-6)
    assert np.all(np.abs(obs[2:23]) > 0)  # every entry is live
    # the joint readings are in JOINTS order
    d = env.data
    np.testing.assert_allclose(env.joint_angles, [d.joint(j).qpos[0] for j in JOINTS])
    np.testing.assert_allclose(env.joint_velocities, [d.joint(j).qvel[0] for j in JOINTS])


def test_velocity_frames_in_free_flight(env):
    """Linear velocities are in the world frame, angular rates in the torso's (z, y, x order)."""
    _place(env, rpy=(0.0, 0.0, 0.3), height=0.6)  # yawed, in the air: no contact
    d = env.data
    d.qvel[0:3] = (0.3, -0.2, 0.1)  # world frame
    d.qvel[3:6] = (0.4, -0.3, 0.2)  # torso frame (x, y, z)
    mujoco.mj_forward(env.model, d)
    obs0 = env._observation()
    np.testing.assert_allclose(obs0[2:5], [0.3, -0.2, 0.1], atol=1e-6)
    np.testing.assert_allclose(obs0[8:11] * 10.0, [0.2, -0.3, 0.4], atol=1e-6)
    assert obs0[5] * 0.7854 == pytest.approx(0.3)  # yaw
    y0 = env.torso_position[1]
    obs1, _, _, _, info = env.step(np.zeros(6))
    # ballistic torso centre (the damped legs hardly move in 25 ms): x speed kept, z speed loses g Ts
    assert info["forward_velocity"] == pytest.approx(0.3, abs=0.01)
    assert obs1[4] == pytest.approx(0.1 - 9.81 * 0.025, abs=0.01)
    assert (info["torso_position"][1] - y0) / 0.025 == pytest.approx(-0.2, abs=0.01)


def test_observations_stay_about_normalised(env):
    rng = np.random.default_rng(0)
    seen = []
    for seed in range(20):  # random torques: the robot falls within about 15 steps
        obs, _ = env.reset(seed=seed)
        seen.append(obs)
        for _ in range(100):
            obs, _, term, trunc, _ = env.step(rng.uniform(-1, 1, 6))
            assert env.observation_space.contains(obs)
            seen.append(obs)
            if term or trunc:
                break
    for seed in range(4):  # and noise on top of the standing controller
        obs, _ = env.reset(seed=seed)
        for _ in range(100):
            a = np.clip(stand_pd_action(env, kp=KP, kd=KD) + rng.uniform(-0.5, 0.5, 6), -1, 1)
            obs, _, term, trunc, _ = env.step(a)
            seen.append(obs)
            if term or trunc:
                break
    seen = np.abs(np.array(seen))
    assert len(seen) > 300
    assert seen.max() <= 1.6, np.argmax(seen.max(axis=0))
    assert np.percentile(seen, 99) <= 1.05


# ---------------------------------------------------------------------------- reward
def test_reward_terms(env):
    env.reset(seed=2, options=_exact(-0.02, (0.04, 0.02)))
    rng = np.random.default_rng(2)
    x_before = env.torso_position[0]
    keys = ("forward_velocity", "lateral_penalty", "height_penalty", "alive_bonus", "control_penalty")
    for _ in range(40):
        a = np.clip(stand_pd_action(env, kp=KP, kd=KD) + rng.uniform(-0.2, 0.2, 6), -1, 1)
        _, r, term, _, info = env.step(a)
        assert env.REWARD_TERMS == keys + ("fall_penalty", "roll_penalty", "extra_alive_bonus")  # their sum: test_env_contract
        x, y, z = info["torso_position"]
        assert info["forward_velocity"] == pytest.approx((x - x_before) / 0.025, rel=1e-9, abs=1e-12)
        assert info["lateral_penalty"] == pytest.approx(-3 * y**2) and y != 0
        assert info["height_penalty"] == pytest.approx(-50 * ((z - 0.21) / 0.21) ** 2)
        assert info["height_penalty"] == pytest.approx(-50 * env.height_error() ** 2)
        assert info["alive_bonus"] == pytest.approx(25 * 0.025 / 10)
        assert info["control_penalty"] == pytest.approx(-0.02 * np.sum(a.astype(np.float64) ** 2), rel=1e-6)
        assert all(isinstance(info[k], float) for k in keys)
        assert info["lateral_penalty"] <= 0 and info["height_penalty"] <= 0 and info["control_penalty"] <= 0
        x_before = x
        assert not term


# ---------------------------------------------------------------------------- termination
FOLDED = np.array([-1.0, 2.6, -1.5] * 2)  # legs tucked up under the torso, feet about level: a low torso, feet off the floor


@pytest.mark.parametrize(
    "rule,state",
    [
        ("fallen", {"joint_angles": FOLDED, "height": 0.095}),
        ("lateral_out_of_bounds", {"lateral": 1.02}),
        ("lateral_out_of_bounds", {"lateral": -1.02}),
        ("roll_out_of_bounds", {"rpy": (0.8, 0.0, 0.0)}),
        ("roll_out_of_bounds", {"rpy": (-0.8, 0.0, 0.0)}),
        ("pitch_out_of_bounds", {"rpy": (0.0, 0.8, 0.0)}),
        ("pitch_out_of_bounds", {"rpy": (0.0, -0.8, 0.0)}),
        ("yaw_out_of_bounds", {"rpy": (0.0, 0.0, 0.8)}),
        ("yaw_out_of_bounds", {"rpy": (0.0, 0.0, -0.8)}),
    ],
)
def test_each_termination_rule_alone(env, rule, state):
    _place(env, **state)
    assert np.all(env.foot_heights >= -1e-9)  # a state the robot can be in
    checks = env.termination_checks()
    assert [k for k, v in checks.items() if v] == [rule]
    assert env.termination_reason() == rule
    # and the env ends the episode on it
    _, _, terminated, truncated, info = env.step(np.zeros(6))
    assert terminated and not truncated and info["termination_reason"] == rule


def test_no_rule_holds_inside_the_bounds(env):
    _place(env, rpy=(0.78, -0.78, 0.78), lateral=0.99)
    assert env.termination_reason() is None and not any(env.termination_checks().values())
    _place(env, joint_angles=FOLDED, height=0.101)
    assert env.termination_reason() is None
    assert tuple(env.termination_checks()) == TERMINATION_RULES


def test_zero_torque_collapses_but_the_pd_controller_stands():
    e = BipedWalkEnv()
    e.reset(seed=0)
    for _ in range(40):
        _, _, term, _, info = e.step(np.zeros(6))
        if term:
            break
    # the knees fold and the torso tips backwards
    assert term and info["termination_reason"] == "pitch_out_of_bounds" and info["time"] < 0.6
    assert info["torso_orientation_rpy"][1] < 0
    for seed in range(3):
        e.reset(seed=seed, options=_exact(0.05 * (seed - 1), (0.05, 0.0)))  # split stances, moving
        total = 0.0
        for _ in range(400):
            a = stand_pd_action(e, kp=KP, kd=KD)
            assert np.max(np.abs(a)) < 0.3  # under 0.9 N m: a big margin under the 3 N m limit
            _, r, term, _, _ = e.step(a)
            total += r
            assert not term
        assert abs(e.torso_height - 0.21) < 0.004 and total > 20  # standing still earns ~23, to the time limit


def test_stance_feedforward_adds_the_standing_torques():
    plain, held = BipedWalkEnv(), BipedWalkEnv(stance_feedforward=True)
    assert not plain.feedforward.any()
    ff = held.feedforward
    assert ff[[1, 4]] == pytest.approx([-0.38, -0.38], abs=0.03)  # knees: 0.38 N m, as measured with the PD
    assert np.abs(ff[[0, 2, 3, 5]]).max() < 0.05
    lengths = []
    for e in (plain, held):
        e.reset(seed=0, options=_exact(0.0, (0.0, 0.0)))
        steps, term = 0, False
        while not term and steps < 400:
            _, _, term, _, _ = e.step(np.zeros(6))
            steps += 1
        lengths.append(steps)
        np.testing.assert_allclose(e.data.ctrl, e.feedforward, atol=1e-12)  # zero action = the feedforward alone
    assert lengths[1] > lengths[0]  # the knees no longer fold at once (it still tips over: no feedback)


# ---------------------------------------------------------------------------- API


def test_bad_reset_options_and_arguments():
    e = BipedWalkEnv()
    with pytest.raises(ValueError, match="foot_offset"):
        e.reset(options={"foot_offset": [0.0, 0.1]})
    with pytest.raises(ValueError, match="reach"):
        e.reset(options={"foot_offset": 0.09})
    with pytest.raises(ValueError, match="torso_velocity"):
        e.reset(options={"torso_velocity": [math.inf, 0.0]})
    with pytest.raises(ValueError, match="unknown reset options"):
        e.reset(options={"joint_angles": [0.0] * 6})
    with pytest.raises(ValueError, match="render_mode"):
        BipedWalkEnv(render_mode="human")


def test_headless_rgb_render():
    e = BipedWalkEnv(render_mode="rgb_array", width=160, height=120)
    e.reset(seed=0)
    try:
        frame = e.render()
    except RenderingUnavailableError as exc:  # pragma: no cover - depends on the machine's OpenGL
        pytest.skip(str(exc))
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5
    e.close()
