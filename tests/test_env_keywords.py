"""Every constructor keyword of every course env is checked by type and range (course_lib.envs._checks),
with one line that names it; and actions must be real numbers (complex ones are refused)."""

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the envs)
from course_lib.envs import ENV_CLASSES

TANK, BALL, QUADRUPED, BIPED = (
    "course_lib/WaterTank-v0",
    "course_lib/KinovaBallBalance-v0",
    "course_lib/QuadrupedWalk-v0",
    "course_lib/BipedWalk-v0",
)
ENV_IDS = sorted(k for k in gym.registry if k.startswith("course_lib/"))
MUJOCO = (BALL, QUADRUPED, BIPED)
LEGGED = (QUADRUPED, BIPED)
RANGES = ("ball_mass_range", "ball_radius_range")
#: (env id, keyword): every weight of every env's reward, each a finite real number >= 0
REWARD_WEIGHTS = [
    (env_id, name) for env_id, cls in ENV_CLASSES.items() for name in cls.REWARD_KEYWORDS if name != "penalty_method"
]

#: (env id, keyword): the float keywords, each a finite real number
FLOAT_KEYWORDS = [
    (TANK, "h0"),
    (TANK, "hf"),
    (TANK, "initial_level_noise"),
    (BALL, "ball_radius"),
    (BALL, "ball_mass"),
    (BALL, "ball_randomization"),
    *REWARD_WEIGHTS,
]
#: (env id, keyword, value): values of the right type outside the keyword's range
OUT_OF_RANGE = [
    (TANK, "h0", -1.0),
    (TANK, "hf", -0.5),
    (TANK, "initial_level_noise", -0.1),
    (BALL, "ball_radius", 0.1),
    (BALL, "ball_radius", 0.001),
    (BALL, "ball_mass", 0),
    (BALL, "ball_mass", 1.0),
    (BALL, "ball_randomization", 1.0),
    (BALL, "ball_randomization", -0.1),
    *[(env_id, name, -1.0) for env_id, name in REWARD_WEIGHTS],
    *[(env_id, name, -1e-9) for env_id, name in REWARD_WEIGHTS],
    (TANK, "penalty_method", "cubic"),
    (TANK, "penalty_method", "Quadratic"),
    *[(BALL, name, pair) for name in RANGES for pair in ((2.0, 1.0), (0.0, 1.0), (0.5, math.inf))],
    *[(env_id, "width", 0) for env_id in MUJOCO],
    *[(env_id, "height", -480) for env_id in MUJOCO],
    *[(env_id, "camera", "no_such_camera") for env_id in LEGGED],
    *[(env_id, "camera", 99) for env_id in LEGGED],
    *[(env_id, "camera", -2) for env_id in LEGGED],
    *[(env_id, "render_mode", "ansi") for env_id in ENV_IDS],  # "human": gym.make wraps an rgb_array env for it
]
#: (env id, keyword, value): values of the wrong type
WRONG_TYPE = [
    *[(env_id, "stance_feedforward", value) for env_id in LEGGED for value in ("no", "yes", "False", 1, 0, 1.0)],
    (BALL, "randomize_ball", "yes"),
    (BALL, "randomize_ball", 1),
    *[(BALL, name, pair) for name in RANGES for pair in (0.5, (0.5,), (0.5, 1.0, 2.0), ("a", 1.0))],
    *[(env_id, name, value) for env_id in MUJOCO for name in ("width", "height") for value in (64.0, "480", True, None)],
    *[(env_id, "camera", value) for env_id in LEGGED for value in (1.5, True)],
    (TANK, "reward_fn", 3.0),
    *[(TANK, "penalty_method", value) for value in (None, 2, b"quadratic", ("quadratic",))],
]


def _one_line(exc) -> str:
    message = str(exc.value)
    assert "\n" not in message, message
    return message


@pytest.mark.parametrize("env_id, name", FLOAT_KEYWORDS)
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, np.float32("nan")], ids=["nan", "inf", "-inf", "f32 nan"])
def test_float_keywords_must_be_finite(env_id, name, value):
    with pytest.raises(ValueError, match=f"{name} must be a finite real number") as exc:
        gym.make(env_id, **{name: value})
    _one_line(exc)


NOT_REAL = {"str": "0.1", "bool": True, "complex": 0.1 + 0j, "None": None, "list": [0.1]}


@pytest.mark.parametrize(
    "env_id, name, value",
    [
        pytest.param(env_id, name, value, id=f"{env_id}-{name}-{label}")
        for env_id, name in FLOAT_KEYWORDS
        for label, value in NOT_REAL.items()
    ],
)
def test_float_keywords_must_be_real_numbers(env_id, name, value):
    with pytest.raises(TypeError, match=f"{name} must be a finite real number") as exc:
        gym.make(env_id, **{name: value})
    assert type(value).__name__ in _one_line(exc)


def test_the_water_tank_refuses_a_nan_noise():
    with pytest.raises(ValueError, match="initial_level_noise must be a finite real number >= 0 m"):
        gym.make(TANK, initial_level_noise=float("nan"))


@pytest.mark.parametrize("env_id, name, value", OUT_OF_RANGE)
def test_values_out_of_range_name_the_keyword(env_id, name, value):
    with pytest.raises(ValueError) as exc:
        gym.make(env_id, **{name: value})
    message = _one_line(exc)
    assert name in message, message


@pytest.mark.parametrize("env_id, name, value", WRONG_TYPE)
def test_values_of_the_wrong_type_name_the_keyword(env_id, name, value):
    with pytest.raises(TypeError) as exc:
        gym.make(env_id, **{name: value})
    assert name in _one_line(exc)


@pytest.mark.parametrize("env_id", LEGGED)
def test_stance_feedforward_no_is_refused_not_read_as_true(env_id):
    with pytest.raises(TypeError, match=r"stance_feedforward must be True or False, got 'no' \(str\)"):
        gym.make(env_id, stance_feedforward="no")


@pytest.mark.parametrize("env_id", LEGGED)
@pytest.mark.parametrize("value", [False, np.bool_(False), True, np.bool_(True), None])
def test_stance_feedforward_takes_real_booleans(env_id, value):
    u = gym.make(env_id, stance_feedforward=value).unwrapped
    expected = u.STANCE_FEEDFORWARD if value is None else bool(value)
    assert u.stance_feedforward is expected
    assert bool(u.feedforward.any()) is expected


def test_numpy_numbers_and_ints_are_real_numbers():
    tank = gym.make(TANK, h0=np.int64(1), hf=2, initial_level_noise=np.float32(0.5)).unwrapped
    assert (tank.h0, tank.hf, tank.initial_level_noise) == (1.0, 2.0, float(np.float32(0.5)))
    assert all(type(v) is float for v in (tank.h0, tank.hf, tank.initial_level_noise))
    ball = gym.make(BALL, ball_mass=np.float64(0.003), randomize_ball=np.bool_(True), ball_mass_range=np.array([0.5, 2.0]))
    ball = ball.unwrapped
    assert ball.randomize_ball is True and ball.ball_mass_range == (0.5, 2.0) and ball.nominal_mass == 0.003
    legged = gym.make(QUADRUPED, fall_penalty=np.int32(100), width=np.int64(64), camera=-1).unwrapped
    assert legged.fall_penalty == 100.0 and type(legged.fall_penalty) is float


def test_the_tank_takes_each_penalty_method():
    for method in ("step", "quadratic", "hyperbolic", "barrier"):
        tank = gym.make(TANK, penalty_method=method).unwrapped
        assert tank.penalty_method == method == tank.reward_fn.method


def test_the_default_rewards_keywords_go_without_reward_fn():
    with pytest.raises(ValueError, match="give reward_fn or them, not both") as exc:
        gym.make(TANK, reward_fn=lambda h, t: 0.0, penalty_weight=1.0)
    _one_line(exc)
    with pytest.raises(ValueError, match="penalty_weight and penalty_method"):
        gym.make(TANK, reward_fn=lambda h, t: 0.0, penalty_method="step")
    gym.make(TANK, reward_fn=lambda h, t: 0.0, penalty_weight=10, penalty_method="quadratic")  # the defaults: nothing ignored


def test_reward_fn_must_be_a_function():
    with pytest.raises(TypeError, match="reward_fn must be a function"):
        gym.make(TANK, reward_fn="quadratic")
    env = gym.make(TANK, reward_fn=lambda h, t: -abs(h - 2.0))
    env.reset(seed=0)
    assert env.step(np.array([1.0], dtype=np.float32))[1] < 0


# ------------------------------------------------------------------ actions
def _complex(space):
    return np.full(space.shape, 0.5 + 0.5j)


def _complex_zero_imaginary(space):
    return np.zeros(space.shape, dtype=np.complex128)


def _complex_list(space):
    return [0.1] * (space.shape[0] - 1) + [0.1 + 1j]


def _complex_scalar_list(space):
    return [complex(0.0, 1.0)] * space.shape[0]


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize("bad", [_complex, _complex_zero_imaginary, _complex_list, _complex_scalar_list])
def test_complex_actions_are_refused(env_id, bad):
    env = gym.make(env_id)
    env.reset(seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's ComplexWarning would fail the test: refused before any conversion
        with pytest.raises(ValueError, match="must be real numbers, got complex values") as exc:
            env.step(bad(env.action_space))
    _one_line(exc)
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
@pytest.mark.parametrize(
    "bad",
    [
        lambda space: np.zeros(space.shape, dtype=bool),
        lambda space: ["0.5"] * space.shape[0],
        lambda space: [None] * space.shape[0],
    ],
    ids=["bool", "strings", "None"],
)
def test_actions_that_are_not_numbers_are_refused(env_id, bad):
    env = gym.make(env_id)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="must be numeric"):
        env.step(bad(env.action_space))
    env.close()


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_real_actions_of_any_numeric_type_are_accepted(env_id):
    env = gym.make(env_id)
    env.reset(seed=0)
    space = env.action_space
    middle = (space.low + space.high) / 2
    for action in (middle.astype(np.float32), middle.astype(np.float64), middle.tolist(), np.zeros(space.shape, dtype=np.int64)):
        env.step(action)
    env.close()
