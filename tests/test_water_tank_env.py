import math

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the envs)
from course_lib.envs.water_tank import TankParameters, WaterTankEnv, integrate_tank, watertank_reward

ENV_ID = "course_lib/WaterTank-v0"


@pytest.fixture
def env():
    e = gym.make(ENV_ID)
    yield e
    e.close()


def test_spaces(env):
    assert env.observation_space.shape == (6,)
    assert env.action_space.shape == (1,)
    assert env.action_space.low[0] == 0.0 and env.action_space.high[0] == 5.0


def test_observation_layout(env):
    obs, info = env.reset(seed=0)
    # at t = 0 the reference has just stepped from 1 to 2: ref(k), then four samples before the step
    np.testing.assert_allclose(obs, [2, 1, 1, 1, 1, 1.0])
    assert info["h"] == 1.0
    for _ in range(4):
        obs, *_, info = env.step([0.0])
    np.testing.assert_allclose(obs[:5], [2, 2, 2, 2, 2])
    assert obs[5] == pytest.approx(2 - info["h"], abs=1e-6)


def test_episode_is_100_steps_of_0_1_s(env):
    env.reset(seed=0)
    for k in range(1, 101):
        _, _, terminated, truncated, info = env.step([0.566])
        assert info["t"] == pytest.approx(0.1 * k)
        assert not terminated
        assert truncated == (k == 100)


def test_dynamics_match_the_ode():
    # equilibrium: b V = a sqrt(H)  ->  V = a sqrt(2) / b keeps H = 2
    v_eq = TankParameters.a * math.sqrt(2.0) / TankParameters.b
    assert integrate_tank(2.0, v_eq, 1.0) == pytest.approx(2.0, abs=1e-12)
    # a short step agrees with the explicit derivative
    h, v, dt = 1.0, 3.0, 1e-3
    dh = (TankParameters.b * v - TankParameters.a * math.sqrt(h)) / TankParameters.A
    assert (integrate_tank(h, v, dt) - h) / dt == pytest.approx(dh, rel=1e-3)
    # draining an empty tank keeps it at zero, never below
    assert integrate_tank(0.0, 0.0, 5.0) == 0.0


def test_level_never_negative(env):
    env.reset(seed=0, options={"h": 0.01})
    for _ in range(100):
        *_, info = env.step([0.0])
        assert info["h"] >= 0.0


def test_reward_is_generated_requirement(env):
    env.reset(seed=0)
    reward_fn = watertank_reward()
    for _ in range(100):
        _, r, _, _, info = env.step([5.0])  # full pump: overshoots the envelope
        assert r == pytest.approx(reward_fn(info["h"], info["t"]))
        assert info["xmin"] <= info["xmax"]
        inside = info["xmin"] <= info["h"] <= info["xmax"]
        assert (r == 0.0) == inside
        if not inside:
            d = max(info["h"] - info["xmax"], info["xmin"] - info["h"])
            assert r == pytest.approx(-10 * d**2)


def test_custom_reward_fn():
    env = WaterTankEnv(reward_fn=lambda h, t: h + t)
    env.reset(seed=0)
    _, r, *_, info = env.step([1.0])
    assert r == pytest.approx(info["h"] + 0.1)


def test_bad_constructor_arguments():
    with pytest.raises(ValueError):
        WaterTankEnv(h0=-1)
    with pytest.raises(ValueError):
        WaterTankEnv(initial_level_noise=-0.1)
    with pytest.raises(ValueError):
        WaterTankEnv(render_mode="human")
    with pytest.raises(ValueError):
        WaterTankEnv().reset(options={"h": -1.0})


def test_step_down_variant():
    env = gym.make(ENV_ID, h0=2.0, hf=1.0)
    obs, _ = env.reset(seed=0)
    np.testing.assert_allclose(obs, [1, 2, 2, 2, 2, -1.0])
    _, _, _, _, info = env.step([0.0])
    assert info["xmin"] == pytest.approx(0.9) and info["xmax"] == pytest.approx(2.05)
