"""The contract every registered course env keeps, tested on each of them (as Gymnasium tests its own).

Each env is made as learners make it (``gym.make``, with the kwargs the lessons use as well as the
registered defaults) and must: pass Gymnasium's and SB3's env checkers; return observations of
its space's shape and dtype within the space, float rewards and bool flags; be deterministic under
a seed; report its reward terms in ``info`` (``REWARD_TERMS``, each with its sign) summing to the
reward exactly; raise a ``ValueError`` that says what is wrong for a bad action; step ``dt``
seconds (``model.opt.timestep * frame_skip`` for MuJoCo envs); and end episodes by its
termination rules and by the registration's time limit only (the env itself never truncates).
Env-specific behaviour is tested in the per-env files.
"""

import copy
import math
import pickle

import gymnasium as gym
import mujoco
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.env_checker import check_env as sb3_check_env

import course_lib  # noqa: F401  (registers the envs)
from course_lib.envs.mujoco_base import MujocoLessonEnv
from course_lib.lessons import LESSONS, env_specs

ENV_SPECS = env_specs()

ENV_IDS = sorted(k for k in gym.registry if k.startswith("course_lib/"))


def _lesson_cases() -> list[tuple[str, dict]]:
    """What the lessons train on besides the registered defaults, read from their records: each
    record's ``env_kwargs``, and each recipe stage's reward (``original_reward``)."""
    cases = []
    for lesson in LESSONS.values():
        own = dict(lesson.env_kwargs or {})
        for stage in lesson.recipe:
            kwargs = {**own, **(lesson.original_reward if stage.original_reward else {})}
            if kwargs and (lesson.env_id, kwargs) not in cases:
                cases.append((lesson.env_id, kwargs))
    return cases


#: (env id, kwargs): the registered defaults, what the lessons train on besides, and the water
#: tank with a random initial level (its one random reset, off by default)
CASES = [(env_id, {}) for env_id in ENV_IDS] + _lesson_cases() + [("course_lib/WaterTank-v0", {"initial_level_noise": 0.05})]
IDS = [env_id.split("/")[1] + ("" if not kw else "-" + "-".join(kw)) for env_id, kw in CASES]
#: envs whose reset draws nothing at the default kwargs (the seed changes nothing)
NO_RANDOM_RESET = {("course_lib/WaterTank-v0", ())}


@pytest.fixture(params=CASES, ids=IDS)
def case(request):
    return request.param


def _make(case, **more):
    env_id, kwargs = case
    return gym.make(env_id, **kwargs, **more)


def _actions(env, n, seed):
    space = env.action_space
    space.seed(seed)
    return [space.sample() for _ in range(n)]


def _rollout(env, seed, steps=40):
    """Seeded reset, seeded random actions, resets at episode end: every step's results."""
    out = [env.reset(seed=seed)]
    for a in _actions(env, steps, seed):
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc, info))
        if term or trunc:
            out.append(env.reset())
    return out


def _same(a, b) -> bool:
    if isinstance(a, dict):
        return a.keys() == b.keys() and all(_same(a[k], b[k]) for k in a)
    if isinstance(a, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    if isinstance(a, np.ndarray):
        return isinstance(b, np.ndarray) and a.dtype == b.dtype and np.array_equal(a, b)
    return type(a) is type(b) and (a == b or (isinstance(a, float) and math.isnan(a) and math.isnan(b)))


def test_every_env_is_registered_with_its_time_limit():
    assert set(ENV_IDS) == set(ENV_SPECS)  # the lessons' records name every registered env, and only those
    for env_id in ENV_IDS:
        env = gym.make(env_id)
        u = env.unwrapped
        assert env.spec.max_episode_steps == ENV_SPECS[env_id][1] == u.MAX_STEPS
        assert env.spec.entry_point == ENV_SPECS[env_id][0] == f"{type(u).__module__}:{type(u).__qualname__}"
        assert env.spec.kwargs == {}  # the class's defaults
        assert u.MAX_STEPS == round(u.FINAL_TIME / u.SAMPLE_TIME)
        if isinstance(u, MujocoLessonEnv):  # the base derives it: the time limit in seconds
            assert type(u).FINAL_TIME == round(u.MAX_STEPS * u.SAMPLE_TIME, 10)
        env.close()


def test_a_mujoco_env_cannot_contradict_its_final_time():
    class Agreeing(MujocoLessonEnv):
        SAMPLE_TIME, MAX_STEPS, FINAL_TIME = 0.1, 3, 0.3

    class Derived(Agreeing):
        MAX_STEPS = 50  # FINAL_TIME follows, not the parent's

    assert (Agreeing.FINAL_TIME, Derived.FINAL_TIME) == (0.3, 5.0)
    with pytest.raises(TypeError, match=r"Contradicting: FINAL_TIME = 10.0 contradicts MAX_STEPS \* SAMPLE_TIME = 100 \* 0.05"):

        class Contradicting(MujocoLessonEnv):
            SAMPLE_TIME, MAX_STEPS, FINAL_TIME = 0.05, 100, 10.0


def test_gymnasium_and_sb3_env_checkers(case):
    env = _make(case)
    check_env(env.unwrapped, skip_render_check=True)
    sb3_check_env(env.unwrapped, warn=True)
    env.close()


def test_reset_and_step_shapes_dtypes_and_spaces(case):
    env = _make(case)
    space = env.observation_space
    assert isinstance(space, gym.spaces.Box) and space.dtype == np.float32
    assert isinstance(env.action_space, gym.spaces.Box) and env.action_space.dtype == np.float32
    for result in _rollout(env, seed=3, steps=60):
        if len(result) == 2:  # a reset
            obs, info = result
        else:
            obs, reward, terminated, truncated, info = result
            assert type(reward) is float and math.isfinite(reward)
            assert type(terminated) is bool and type(truncated) is bool
        assert isinstance(obs, np.ndarray) and obs.dtype == np.float32 and obs.shape == space.shape
        assert space.contains(obs), obs
        assert isinstance(info, dict)
    env.close()


def test_deterministic_under_a_seed(case):
    first, second = _make(case), _make(case)
    run = _rollout(first, seed=11)
    assert _same(run, _rollout(second, seed=11))
    assert _same(run, _rollout(first, seed=11))  # the same env again, reseeded
    env_id, kwargs = case
    if (env_id, tuple(kwargs)) not in NO_RANDOM_RESET:
        assert not np.array_equal(first.reset(seed=11)[0], first.reset(seed=12)[0])
    first.close(), second.close()


def test_a_copy_steps_like_the_original(case):
    """``copy.deepcopy`` (and, for the MuJoCo envs, pickling) mid-episode gives an env that goes on
    exactly as the original (the envs keep views into MuJoCo's data, which a copy must rebind)."""
    env = _make(case).unwrapped
    env.reset(seed=2)
    actions = _actions(env, 8, seed=2)
    for a in actions[:3]:
        env.step(a)
    copies = [copy.deepcopy(env)] + ([pickle.loads(pickle.dumps(env))] if hasattr(env, "model") else [])
    for a in actions[3:]:
        expected = env.step(a)
        for other in copies:
            assert _same(other.step(a), expected)


def test_reward_terms_in_info_sum_to_the_reward(case):
    env = _make(case)
    terms = env.unwrapped.REWARD_TERMS
    assert terms
    for result in _rollout(env, seed=5, steps=60):
        if len(result) == 5:
            _, reward, _, _, info = result
            assert float(sum(info[k] for k in terms)) == reward  # exactly: the env sums them in this order
    env.close()


@pytest.mark.parametrize(
    "bad, match",
    [
        (lambda space: np.zeros(space.shape[0] + 1, np.float32), "shape"),
        (lambda space: np.zeros(space.shape[0] - 1, np.float32), "shape"),
        (lambda space: np.zeros((1, *space.shape), np.float32), "shape"),
        (lambda space: np.full(space.shape, np.nan, np.float32), "NaN"),
        (lambda space: np.where(np.arange(space.shape[0]) == space.shape[0] - 1, np.nan, space.low), "NaN"),
        (lambda space: np.full(space.shape, np.inf), "NaN or inf"),
        (lambda space: space.high + 0.1 * (space.high - space.low), "outside"),
        (lambda space: space.low - 0.1 * (space.high - space.low), "outside"),
        (lambda space: ["x"] * space.shape[0], "numeric"),
    ],
    ids=["too long", "too short", "batched", "nan", "last nan", "inf", "above", "below", "not numeric"],
)
def test_bad_actions_raise_a_clear_error(case, bad, match):
    env = _make(case)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=match):
        env.step(bad(env.action_space))
    env.close()


def test_float_rounding_at_a_bound_is_accepted(case):
    env = _make(case)
    env.reset(seed=0)
    space = env.action_space
    edge = np.nextafter(space.high.astype(np.float64), np.inf)  # beyond the bound by one float64 rounding
    env.step(edge)
    env.close()


def test_dt_and_time(case):
    env = _make(case)
    u = env.unwrapped
    assert u.dt == u.SAMPLE_TIME and u.frame_skip >= 1
    if hasattr(u, "model"):
        assert u.dt == u.model.opt.timestep * u.frame_skip
    env.reset(seed=0)
    assert u.time == 0.0
    space = env.action_space
    middle = ((space.low + space.high) / 2).astype(np.float32)
    for k in range(1, 4):
        env.step(middle)
        assert u.time == pytest.approx(k * u.dt, abs=1e-12)
    env.close()


def test_the_time_limit_is_the_registrations_only(case):
    # through gym.make with a shorter limit: truncated exactly there, never before
    env = _make(case, max_episode_steps=5)
    u = env.unwrapped
    env.reset(seed=0)
    hold = _holding(u)
    for k in range(1, 6):
        _, _, terminated, truncated, _ = env.step(hold())
        assert not terminated
        assert truncated == (k == 5)
    # the env itself never truncates, also past the registered limit
    u.reset(seed=0)
    hold = _holding(u)
    for _ in range(u.MAX_STEPS + 1):
        _, _, terminated, truncated, _ = u.step(hold())
        assert not truncated and not terminated
    env.close()


def _holding(u):
    """A policy that keeps the episode going: a MuJoCo env is put back, before each step, into
    the state it was reset to (no termination rule holds there); the water tank has none."""
    space = u.action_space
    middle = ((space.low + space.high) / 2).astype(np.float32)
    if not hasattr(u, "data"):
        return lambda: middle
    d = u.data
    qpos, qvel = d.qpos.copy(), d.qvel.copy()

    def policy():
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(u.model, d)
        return middle

    return policy
