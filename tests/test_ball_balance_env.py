import math

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401
from course_lib.envs.kinova_ball_balance import KinovaBallBalanceEnv, hollow_sphere_inertia
from course_lib.lessons.ball_balance import drop_test
from course_lib.rendering import RenderingUnavailableError

ENV_ID = "course_lib/KinovaBallBalance-v0"
CENTRE = {"ball_position": (0.0, 0.0)}


@pytest.fixture(scope="module")
def env():
    e = gym.make(ENV_ID)
    yield e
    e.close()


def test_registration_and_spaces(env):
    assert env.spec.max_episode_steps == 1000
    assert env.observation_space.shape == (22,)
    assert env.action_space.shape == (2,)
    np.testing.assert_array_equal(env.action_space.low, [-1, -1])
    np.testing.assert_array_equal(env.action_space.high, [1, 1])
    u = env.unwrapped
    assert u.dt == u.SAMPLE_TIME == 0.01 and u.frame_skip == 10 and u.FINAL_TIME == 10.0


def test_observation_layout(env):
    u = env.unwrapped
    obs, info = env.reset(seed=1, options={"ball_position": (0.05, -0.03)})
    q6, q7 = u.joint_angles
    np.testing.assert_allclose(obs[0:4], [math.sin(q6), math.cos(q6), math.sin(q7), math.cos(q7)], atol=1e-6)
    np.testing.assert_allclose(obs[4:6], [0, 0], atol=1e-6)  # at rest
    np.testing.assert_allclose(obs[6:8], [0.05, -0.03], atol=1e-6)  # ball on the plate, plate frame
    np.testing.assert_allclose(obs[8:10], [0, 0], atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(obs[10:14]), 1.0, atol=1e-6)  # a unit quaternion
    np.testing.assert_allclose(obs[14:18], 0, atol=1e-6)
    np.testing.assert_allclose(obs[18:20], 0)  # no torque yet
    np.testing.assert_allclose(obs[20:22], [0.02, 0.0027], rtol=1e-6)
    obs, *_ = env.step([0.5, -0.25])
    np.testing.assert_allclose(obs[18:20], [0.5 * u.TORQUE_LIMIT, -0.25 * u.TORQUE_LIMIT], rtol=1e-6)
    assert abs(obs[4]) > 0 and abs(obs[5]) > 0  # the torques moved the joints
    # the quaternion rate agrees with a finite difference of the quaternion
    q_before = obs[10:14].copy()
    obs2, *_ = env.step([0.5, -0.25])
    fd = (obs2[10:14] - q_before) / u.SAMPLE_TIME
    np.testing.assert_allclose(0.5 * (obs[14:18] + obs2[14:18]), fd, atol=0.02)
    # and the ball's rate agrees with a finite difference of its position
    np.testing.assert_allclose(0.5 * (obs[8:10] + obs2[8:10]), (obs2[6:8] - obs[6:8]) / u.SAMPLE_TIME, atol=0.01)


def test_reward_terms_sum_to_reward(env):
    env.reset(seed=2)
    rng = np.random.default_rng(0)
    for _ in range(50):
        _, r, term, trunc, info = env.step(rng.uniform(-0.3, 0.3, 2))
        assert r == pytest.approx(info["R_ball"] - info["R_plate"] - info["R_control"])
        # the same terms with their signs, as every env reports them (their sum: test_env_contract)
        assert (info["ball_reward"], info["plate_penalty"], info["control_penalty"]) == (
            info["R_ball"],
            -info["R_plate"],
            -info["R_control"],
        )
        d2 = float(np.sum(info["ball_position"] ** 2))
        assert info["R_ball"] == pytest.approx(math.exp(-env.unwrapped.BALL_REWARD_GAIN * d2), rel=1e-6)
        assert info["R_plate"] >= 0 and info["R_control"] >= 0
        if term:
            break


def test_centred_ball_on_level_plate_earns_about_one(env):
    u = env.unwrapped
    env.reset(seed=0, options={**CENTRE, "joint_angles": (u.Q6_NOMINAL, u.Q7_NOMINAL)})
    _, r, term, _, info = env.step([0.0, 0.0])
    assert not term and r > 0.99
    np.testing.assert_allclose(info["plate_angles"], 0, atol=1e-3)


def test_reset_ranges(env):
    u = env.unwrapped
    xs, qs = [], []
    for seed in range(60):
        obs, info = env.reset(seed=seed)
        xs.append(info["ball_position"])
        qs.append(u.joint_angles - [u.Q6_NOMINAL, u.Q7_NOMINAL])
    xs, qs = np.array(xs), np.degrees(np.array(qs))
    assert np.all(np.abs(xs) <= 0.1 + 1e-9) and np.abs(xs).max() > 0.08  # uniform in [-0.1, 0.1] m
    assert np.all(np.abs(qs) <= 5 + 1e-9) and np.abs(qs).max() > 4  # +/- 5 deg
    # the ball starts at rest, on the plate's surface
    env.reset(seed=3)
    assert u.ball_on_plate()[0][2] == pytest.approx(u.ball_radius, abs=1e-9) and np.allclose(u.data.qvel, 0)


def test_termination_when_the_ball_leaves_the_plate(env):
    u = env.unwrapped
    env.reset(seed=0, options={"ball_position": (0.11, 0.0), "joint_angles": (u.Q6_NOMINAL, u.Q7_NOMINAL)})
    terminated = False
    for _ in range(300):
        _, _, terminated, truncated, info = env.step([0.0, -0.3])  # roll the plate: the ball runs off
        if terminated:
            break
    assert terminated and not truncated
    assert max(abs(info["ball_position"])) > u.plate_half_size or u.ball_on_plate()[0][2] < 0


def test_bad_arguments():
    with pytest.raises(ValueError, match="ball_radius"):
        KinovaBallBalanceEnv(ball_radius=1.0)
    with pytest.raises(ValueError, match="ball_mass"):
        KinovaBallBalanceEnv(ball_mass=-1)
    with pytest.raises(ValueError, match="render_mode"):
        KinovaBallBalanceEnv(render_mode="human")
    with pytest.raises(ValueError, match="ball_position"):
        KinovaBallBalanceEnv().reset(options={"ball_position": (0.3, 0.0)})


def test_ball_parameters_and_randomisation():
    e = KinovaBallBalanceEnv(ball_radius=0.03, ball_mass=0.01)
    obs, _ = e.reset(seed=0)
    assert obs[20] == pytest.approx(0.03) and obs[21] == pytest.approx(0.01)
    assert e.model.body_inertia[e._ball][0] == pytest.approx(hollow_sphere_inertia(0.03, 0.01))
    r = KinovaBallBalanceEnv(randomize_ball=True, ball_randomization=0.2)
    sizes = {tuple(np.round(r.reset(seed=s)[0][20:22], 6)) for s in range(5)}
    assert len(sizes) == 5
    assert all(0.016 - 1e-9 <= a <= 0.024 + 1e-9 and 0.00216 - 1e-9 <= b <= 0.00324 + 1e-9 for a, b in sizes)


def test_hollow_inertia_limits():
    assert hollow_sphere_inertia(0.02, 1.0, shell=0.02) == pytest.approx(0.4 * 0.02**2)  # solid ball
    assert hollow_sphere_inertia(0.02, 1.0, shell=1e-7) == pytest.approx(2 / 3 * 0.02**2, rel=1e-4)  # thin shell


def test_drop_test_rebound_matches_restitution():
    result = drop_test(0.1)
    assert abs(result["ratio"] - 0.89**2) < 0.08


def test_headless_rgb_render():
    e = KinovaBallBalanceEnv(render_mode="rgb_array", width=160, height=120)
    e.reset(seed=0)
    try:
        frame = e.render()
    except RenderingUnavailableError as exc:  # pragma: no cover - depends on the machine's OpenGL
        pytest.skip(str(exc))
    assert frame.shape == (120, 160, 3) and frame.dtype == np.uint8 and frame.std() > 5
    e.close()
