"""The course's additions to the legged robots' reward, tested on every legged env.

The original examples' rewards pay for speed and ask nothing for staying up; the course adds a
fall penalty, a roll term and an extra alive bonus (each a keyword argument, each in ``info``
with its sign). With the three at 0 the reward is the original's, exactly.
"""

import importlib

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the envs)
from course_lib.envs.legged import ADDED_REWARD_TERMS, LeggedRobotEnv
from course_lib.lessons import biped, quadruped
from course_lib.lessons.common import walking_report

LEGGED = {
    "course_lib/QuadrupedWalk-v0": quadruped,
    "course_lib/BipedWalk-v0": biped,
}
ZERO = LeggedRobotEnv.ORIGINAL_REWARD_KWARGS  # the course's added weights at 0


def _random_episode(env, seed, steps=400):
    """Small random torques until the episode ends: ``(actions, infos, rewards, terminated)``."""
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    actions, infos, rewards = [], [], []
    for _ in range(steps):
        a = rng.uniform(-0.3, 0.3, env.action_space.shape).astype(np.float32)
        _, r, terminated, truncated, info = env.step(a)
        actions.append(a), infos.append(info), rewards.append(r)
        if terminated or truncated:
            break
    return actions, infos, rewards, terminated


@pytest.mark.parametrize("env_id", LEGGED)
def test_registered_defaults_are_the_env_constants(env_id):
    env = gym.make(env_id).unwrapped
    constants = importlib.import_module(type(env).__module__)
    assert env.fall_penalty == constants.FALL_PENALTY > 0.0
    assert env.roll_weight == constants.ROLL_WEIGHT >= 0.0
    assert env.extra_alive_bonus == constants.EXTRA_ALIVE_BONUS >= 0.0


@pytest.mark.parametrize("env_id", LEGGED)
def test_added_terms_have_their_sign_and_value(env_id):
    env = gym.make(env_id, fall_penalty=123.0, roll_weight=7.0, extra_alive_bonus=0.25)
    _, infos, rewards, terminated = _random_episode(env, seed=3)
    assert terminated, "random torques should make the robot fall within the episode"
    for k, info in enumerate(infos):
        roll = info["torso_orientation_rpy"][0]
        assert info["roll_penalty"] == pytest.approx(-7.0 * roll**2, abs=1e-12) and info["roll_penalty"] <= 0.0
        assert info["extra_alive_bonus"] == 0.25
        last = k == len(infos) - 1
        assert info["fall_penalty"] == (-123.0 if last else 0.0)  # only on the step that terminates
    terms = LEGGED[env_id].REWARD_TERMS
    for info, r in zip(infos, rewards, strict=True):
        assert sum(info[t] for t in terms) == pytest.approx(r, abs=1e-9)


@pytest.mark.parametrize("env_id", LEGGED)
def test_no_fall_penalty_on_the_time_limit(env_id):
    lesson = LEGGED[env_id]
    env = gym.make(env_id, fall_penalty=500.0)
    stander = lesson.StandingController(env) if lesson is quadruped else lesson.StandingController()
    run = lesson.simulate(stander, env=env, seed=0)
    assert not run["fell"] and run["steps"] == 400  # stands to the time limit: truncated
    assert np.all(run["fall_penalty"] == 0.0)
    assert run["return"] < run["original_return"] or env.unwrapped.roll_weight == 0.0


@pytest.mark.parametrize("env_id", LEGGED)
def test_added_terms_at_zero_give_the_original_reward_exactly(env_id):
    lesson = LEGGED[env_id]
    original = gym.make(env_id, **ZERO)
    actions, infos, rewards, _ = _random_episode(original, seed=5)
    for info, r in zip(infos, rewards, strict=True):
        assert all(info[t] == 0.0 for t in ADDED_REWARD_TERMS)
        assert float(sum(info[t] for t in lesson.ORIGINAL_REWARD_TERMS)) == r  # exactly, term by term
    # the same actions in the registered env: the same states and original terms, step by step
    course = gym.make(env_id)
    course.reset(seed=5)
    for a, info0, r0 in zip(actions, infos, rewards, strict=True):
        _, r, _, _, info = course.step(a)
        assert all(info[t] == info0[t] for t in lesson.ORIGINAL_REWARD_TERMS)
        assert r == pytest.approx(r0 + sum(info[t] for t in ADDED_REWARD_TERMS), abs=1e-9)


@pytest.mark.parametrize("env_id", LEGGED)
@pytest.mark.parametrize("name", ["fall_penalty", "roll_weight", "extra_alive_bonus"])
@pytest.mark.parametrize("value", [-1.0, float("nan"), float("inf")])
def test_bad_added_weights_raise(env_id, name, value):
    with pytest.raises(ValueError, match=name):
        gym.make(env_id, **{name: value})


def _run(fell, original_return, travel, reason=None, steps=400):
    return {
        "fell": fell,
        "original_return": original_return,
        "return": original_return - (100.0 if fell else 0.0),
        "travel": travel,
        "steps": steps,
        "t": np.array([0.0, steps * 0.025]),
        "termination_reason": reason if fell else None,
    }


def test_walking_report_counts_falls_returns_and_travel():
    runs = [_run(False, 310.0, 4.0)] * 97 + [_run(True, 50.0, 0.5, "roll_out_of_bounds", 100)] * 2 + [_run(False, 200.0, 2.5)]
    report = walking_report(runs, mean_return=190.0, best_return=300.0, travel=2.0, max_falls=2)
    assert report["passed"] and report["falls"] == 2 and report["fall_reasons"] == {"roll_out_of_bounds": 2}
    assert report["min_travel_m"] == 2.5  # fallen episodes are not held to the distance
    assert report["mean_speed_m_s"] == pytest.approx((97 * 0.4 + 0.25) / 98)
    assert not walking_report(runs + [_run(True, 300.0, 5.0, "fallen")], 190.0, 300.0, 2.0, 2)["passed"]  # 3 falls
    assert not walking_report(runs[:-1] + [_run(False, 300.0, 1.9)], 190.0, 300.0, 2.0, 2)["passed"]  # too short
    assert not walking_report([_run(False, 299.0, 4.0)] * 100, 190.0, 300.0, 2.0, 2)["passed"]  # no best >= 300
    assert not walking_report([_run(False, 188.0, 4.0)] * 99 + [_run(False, 300.0, 4.0)], 190.0, 300.0, 2.0, 2)["passed"]


def test_action_noise_is_relative_seeded_and_inside_the_bounds():
    env = quadruped.make_env()
    agent = quadruped.StandingController(env)
    clean = quadruped.simulate(agent, env=env, seed=1)
    noisy = quadruped.simulate(agent, env=env, seed=1, action_noise=1e-6)
    again = quadruped.simulate(agent, env=env, seed=1, action_noise=1e-6)
    assert np.array_equal(noisy["action"], again["action"])  # the noise is drawn from the reset's seed
    assert not np.array_equal(noisy["action"], clean["action"])
    assert np.all(np.abs(noisy["action"]) <= 1.0)
    first = clean["action"][0]
    assert np.allclose(noisy["action"][0], first, rtol=1e-5, atol=0.0)
