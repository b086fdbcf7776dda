"""Every weight of every course env's reward is a constructor keyword (``REWARD_KEYWORDS``), as
Gymnasium's MuJoCo envs make theirs: its default is the class constant of its name in capitals,
the class docstring documents it, and changing it changes its reward term in ``info`` as
documented (doubling a linear weight doubles its term, exactly) and nothing else, while the
terms still sum to the reward. Bad values are refused in tests/test_env_keywords.py.

The checks run on every env that ``course_lib.envs`` registers: those of any env (its keywords,
defaults and docstring; a real-valued weight changes exactly one of its ``REWARD_TERMS`` and
neither the others nor the states), and, for the shipped envs, those of their formulas
(``LINEAR``: the weights a term is a product with; the ball's gain and the tank's penalty method).
"""

import inspect
import math

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the envs)
from course_lib.envs import ENV_CLASSES
from course_lib.envs.legged import LeggedRobotEnv
from course_lib.envs.quadruped import QuadrupedWalkEnv

QUADRUPED, BIPED, BALL, TANK = (
    "course_lib/QuadrupedWalk-v0",
    "course_lib/BipedWalk-v0",
    "course_lib/KinovaBallBalance-v0",
    "course_lib/WaterTank-v0",
)
#: (env id, keyword, the ``info`` term it multiplies): the weights each term is linear in
LINEAR = [
    (QUADRUPED, "alive_bonus", "alive_bonus"),
    (QUADRUPED, "height_weight", "height_penalty"),
    (QUADRUPED, "pitch_weight", "pitch_penalty"),
    (QUADRUPED, "control_weight", "control_penalty"),
    (QUADRUPED, "fall_penalty", "fall_penalty"),
    (QUADRUPED, "roll_weight", "roll_penalty"),
    (QUADRUPED, "extra_alive_bonus", "extra_alive_bonus"),
    (BIPED, "lateral_weight", "lateral_penalty"),
    (BIPED, "height_weight", "height_penalty"),
    (BIPED, "alive_bonus", "alive_bonus"),
    (BIPED, "control_weight", "control_penalty"),
    (BIPED, "fall_penalty", "fall_penalty"),
    (BIPED, "roll_weight", "roll_penalty"),
    (BIPED, "extra_alive_bonus", "extra_alive_bonus"),
    (BALL, "plate_penalty", "plate_penalty"),
    (BALL, "control_penalty", "control_penalty"),
    (TANK, "penalty_weight", "reward_penalty"),
]
#: (env id, keyword): the shipped envs' weights whose term a test of its own checks (below)
OWN_TESTS = {(BALL, "ball_reward_gain"), (TANK, "penalty_method")}


def _rollout(env_id, steps=120, seed=4, **kwargs):
    """Seeded reset and seeded random actions (the tank's moving the level out of its band, the
    robots' making them fall, so that every term is non-zero somewhere): the observations (the
    reset's of each episode, then each step's), infos and rewards."""
    env = gym.make(env_id, **kwargs)
    observations = [env.reset(seed=seed)[0]]
    rng = np.random.default_rng(seed)
    space = env.action_space
    infos, rewards = [], []
    for _ in range(steps):
        scale = 1.0 if env_id == TANK else 0.5
        action = (space.low + (space.high - space.low) * (0.5 + scale * (rng.random(space.shape) - 0.5))).astype(np.float32)
        obs, reward, terminated, truncated, info = env.step(action)
        observations.append(obs), infos.append(info), rewards.append(reward)
        if terminated or truncated:
            observations.append(env.reset()[0])
    env.close()
    return observations, infos, rewards


def _episode(env_id, steps=120, seed=4, **kwargs):
    """:func:`_rollout`'s infos and rewards."""
    return _rollout(env_id, steps, seed, **kwargs)[1:]


def _default(env_class, name):
    return inspect.signature(env_class.__init__).parameters[name].default


def _is_real(value) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


#: (env id, keyword) of every registered env's real-valued weights that LINEAR does not list:
#: the generic test of what changing a weight changes
GENERIC = [
    (env_id, name)
    for env_id, env_class in sorted(ENV_CLASSES.items())
    for name in env_class.REWARD_KEYWORDS
    if (env_id, name) not in {(e, n) for e, n, _ in LINEAR} and _is_real(_default(env_class, name))
]


def test_the_shipped_envs_are_registered():
    assert {QUADRUPED, BIPED, BALL, TANK} <= set(ENV_CLASSES)
    assert {env_id for env_id, _, _ in LINEAR} | {env_id for env_id, _ in OWN_TESTS} <= set(ENV_CLASSES)


@pytest.mark.parametrize("env_id", sorted(ENV_CLASSES))
def test_every_env_lists_its_reward_keywords(env_id):
    env_class = ENV_CLASSES[env_id]
    keywords = env_class.REWARD_KEYWORDS
    assert keywords and len(set(keywords)) == len(keywords)
    parameters = inspect.signature(env_class.__init__).parameters
    assert set(keywords) <= set(parameters), f"{env_id}: a reward keyword that is not a constructor keyword"
    covered = {name for e, name, _ in LINEAR if e == env_id} | {name for e, name in GENERIC + sorted(OWN_TESTS) if e == env_id}
    assert set(keywords) <= covered, f"{env_id}: a reward keyword without a test of its term"
    terms = env_class.REWARD_TERMS
    assert terms and len(set(terms)) == len(terms)
    assert {term for e, _, term in LINEAR if e == env_id} <= set(terms)
    if issubclass(env_class, LeggedRobotEnv):
        assert env_class.REWARD_KEYWORDS == (*env_class.ORIGINAL_REWARD_KEYWORDS, *LeggedRobotEnv.ORIGINAL_REWARD_KWARGS)


@pytest.mark.parametrize("env_id", sorted(ENV_CLASSES))
def test_defaults_are_the_class_constants_and_documented(env_id):
    env_class = ENV_CLASSES[env_id]
    u = gym.make(env_id).unwrapped
    doc = inspect.getdoc(env_class)
    for name in env_class.REWARD_KEYWORDS:
        default = _default(env_class, name)
        assert default is not inspect.Parameter.empty, name
        assert default == getattr(env_class, name.upper()), name  # the documented constant
        assert getattr(u, name) == default and type(getattr(u, name)) is type(default), name
        assert f"``{name}``" in doc, f"{env_class.__name__}'s docstring does not document {name}"


def test_the_original_defaults():
    """The original examples' weights, as the docstrings give them."""
    quadruped, biped = ENV_CLASSES[QUADRUPED], ENV_CLASSES[BIPED]
    expected = {
        quadruped: {"alive_bonus": 0.0625, "height_weight": 50.0, "pitch_weight": 20.0, "control_weight": 0.02},
        biped: {"lateral_weight": 3.0, "height_weight": 50.0, "alive_bonus": 0.0625, "control_weight": 0.02},
        ENV_CLASSES[BALL]: {"ball_reward_gain": 200.0, "plate_penalty": 0.1, "control_penalty": 0.05},
        ENV_CLASSES[TANK]: {"penalty_weight": 10.0, "penalty_method": "quadratic"},
    }
    for env_class, weights in expected.items():
        assert {name: _default(env_class, name) for name in weights} == weights
    assert {name: _default(quadruped, name) for name in LeggedRobotEnv.ORIGINAL_REWARD_KWARGS} == {
        "fall_penalty": 200.0,
        "roll_weight": 20.0,
        "extra_alive_bonus": 0.0,
    }
    assert {name: _default(biped, name) for name in LeggedRobotEnv.ORIGINAL_REWARD_KWARGS} == {
        "fall_penalty": 200.0,
        "roll_weight": 0.0,
        "extra_alive_bonus": 0.0,
    }


@pytest.mark.parametrize("env_id, name, term", LINEAR, ids=[f"{e.split('/')[1]}-{n}" for e, n, _ in LINEAR])
def test_doubling_a_weight_doubles_its_term_only(env_id, name, term):
    env_class = ENV_CLASSES[env_id]
    weight = _default(env_class, name) or 0.5  # a weight that is 0 by default: from 0.5 to 1
    base_infos, _ = _episode(env_id, **{name: weight})
    infos, rewards = _episode(env_id, **{name: 2 * weight})
    terms = env_class.REWARD_TERMS
    assert any(info[term] != 0.0 for info in infos), f"{term} is 0 throughout: the test shows nothing"
    for info, base, reward in zip(infos, base_infos, rewards, strict=True):
        assert info[term] == 2 * base[term]  # exactly: a product with the weight
        assert all(info[t] == base[t] for t in terms if t != term)  # the rest, and the states, unchanged
        assert float(sum(info[t] for t in terms)) == reward
    zero_infos, _ = _episode(env_id, **{name: 0.0})
    assert all(info[term] == 0.0 for info in zero_infos)  # a weight of 0 removes its term


@pytest.mark.parametrize("env_id, name", GENERIC, ids=[f"{e.split('/')[1]}-{n}" for e, n in GENERIC])
def test_changing_a_weight_changes_one_term_only(env_id, name):
    """Any env's real-valued weight: doubled (from 0.5 to 1 where it is 0 by default), it changes
    one of the reward's terms, on some step, and none of the others nor the states; the terms
    still sum to the reward."""
    env_class = ENV_CLASSES[env_id]
    weight = _default(env_class, name) or 0.5
    base_observations, base_infos, _ = _rollout(env_id, **{name: weight})
    observations, infos, rewards = _rollout(env_id, **{name: 2 * weight})
    terms = env_class.REWARD_TERMS
    changed = {t for info, base in zip(infos, base_infos, strict=True) for t in terms if info[t] != base[t]}
    assert len(changed) == 1, f"{name} changes {sorted(changed) or 'no term'}: it must change its own term, and only it"
    assert all(np.array_equal(a, b) for a, b in zip(observations, base_observations, strict=True))
    for info, reward in zip(infos, rewards, strict=True):
        assert float(sum(info[t] for t in terms)) == reward


def test_the_legged_terms_follow_their_formulas():
    infos, _ = _episode(QUADRUPED, height_weight=7.0, pitch_weight=3.0, roll_weight=2.0)
    for info in infos:
        roll, pitch, _ = info["torso_orientation_rpy"]
        height_error = (info["torso_position"][2] - QuadrupedWalkEnv.DESIRED_HEIGHT) / QuadrupedWalkEnv.DESIRED_HEIGHT
        assert info["height_penalty"] == pytest.approx(-7.0 * height_error**2, rel=1e-12, abs=1e-15)
        assert info["pitch_penalty"] == pytest.approx(-3.0 * pitch**2, rel=1e-12, abs=1e-15)
        assert info["roll_penalty"] == pytest.approx(-2.0 * roll**2, rel=1e-12, abs=1e-15)
    infos, _ = _episode(BIPED, lateral_weight=5.0)
    for info in infos:
        assert info["lateral_penalty"] == pytest.approx(-5.0 * info["torso_position"][1] ** 2, rel=1e-12, abs=1e-15)


@pytest.mark.parametrize("gain", [0.0, 50.0, 400.0])
def test_the_ball_reward_gain_sets_how_fast_the_ball_term_falls_off(gain):
    infos, rewards = _episode(BALL, steps=60, ball_reward_gain=gain)
    for info, reward in zip(infos, rewards, strict=True):
        d2 = float(np.sum(info["ball_position"] ** 2))
        assert info["ball_reward"] == info["R_ball"] == math.exp(-gain * d2)
        assert float(sum(info[t] for t in ENV_CLASSES[BALL].REWARD_TERMS)) == reward
    if gain == 0.0:
        assert all(info["ball_reward"] == 1.0 for info in infos)  # any ball on the plate earns 1


def test_the_penalty_method_is_the_tanks_rewards():
    infos, rewards = _episode(TANK, penalty_method="step", penalty_weight=3.0)
    outside = [info for info in infos if not info["xmin"] <= info["h"] <= info["xmax"]]
    assert outside and len(outside) < len(infos)
    for info, reward in zip(infos, rewards, strict=True):
        inside = info["xmin"] <= info["h"] <= info["xmax"]
        assert info["reward_penalty"] == reward == (0.0 if inside else -3.0)  # the step penalty: the weight, outside


def test_the_original_reward_kwargs_are_the_envs():
    from course_lib.lessons import LESSONS, common

    assert common.ORIGINAL_REWARD_KWARGS is LeggedRobotEnv.ORIGINAL_REWARD_KWARGS
    assert LeggedRobotEnv.ORIGINAL_REWARD_KWARGS == {"fall_penalty": 0.0, "roll_weight": 0.0, "extra_alive_bonus": 0.0}
    for lesson in LESSONS.values():
        if lesson.original_reward is not None:
            assert lesson.original_reward is ENV_CLASSES[lesson.env_id].ORIGINAL_REWARD_KWARGS


def test_reward_weights_must_be_complete():
    class Partial(QuadrupedWalkEnv):
        def __init__(self):
            LeggedRobotEnv.__init__(self, reward_weights={"alive_bonus": 0.1, "wing_weight": 1.0})

    with pytest.raises(TypeError, match=r"missing \['control_weight', .*unknown \['wing_weight'\]"):
        Partial()
