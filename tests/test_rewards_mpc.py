"""Tests for course_lib.rewards.mpc: rewards generated from an MPC-style specification."""

import math

import numpy as np
import pytest

from course_lib.rewards import load_reward_function
from course_lib.rewards.mpc import (
    TERM_NAMES,
    GeneratedMPCReward,
    MPCSpec,
    generate_mpc_reward_function,
)


def one_by_one(method="step"):
    """1 output, 1 MV; see test_hand_computed_value for the numbers."""
    return MPCSpec(
        output_weights=[2.0],
        mv_rate_weights=[3.0],
        mv_weights=[0.5],
        output_scales=[4.0],
        mv_scales=[2.0],
        output_max=[1.0],
        mv_min=[0.0],
        mv_max=[2.0],
        mv_rate_max=[0.5],
        output_penalty_weight=10.0,
        mv_penalty_weight=7.0,
        mv_rate_penalty_weight=2.0,
        method=method,
    )


def two_by_two(method="step"):
    """2 outputs, 2 MVs, with a mix of finite and infinite bounds."""
    return MPCSpec(
        output_weights=[1.0, 0.5],
        mv_rate_weights=[0.2, 0.1],
        mv_weights=[0.0, 0.3],
        output_scales=[2.0, 0.5],
        mv_scales=[1.0, 10.0],
        output_min=[-1.0, -math.inf],
        output_max=[1.0, 0.8],
        mv_min=[-math.inf, 0.0],
        mv_max=[2.0, math.inf],
        mv_rate_min=[-0.5, -math.inf],
        mv_rate_max=[math.inf, 3.0],
        output_penalty_weight=2.0,
        mv_penalty_weight=3.0,
        mv_rate_penalty_weight=5.0,
        method=method,
    )


# --- Specification ------------------------------------------------------------------------


def test_spec_defaults_and_tuples():
    s = MPCSpec(output_weights=[1, 2], mv_rate_weights=np.array([0.1]))
    assert (s.ny, s.nu) == (2, 1)
    assert s.output_weights == (1.0, 2.0) and all(type(v) is float for v in s.output_weights)
    assert s.mv_rate_weights == (0.1,)
    assert s.mv_weights == (0.0,)
    assert s.output_scales == (1.0, 1.0) and s.mv_scales == (1.0,)
    assert s.output_min == (-math.inf, -math.inf) and s.output_max == (math.inf, math.inf)
    assert s.mv_min == (-math.inf,) and s.mv_max == (math.inf,)
    assert s.mv_rate_min == (-math.inf,) and s.mv_rate_max == (math.inf,)
    assert (s.output_penalty_weight, s.mv_penalty_weight, s.mv_rate_penalty_weight) == (1.0, 1.0, 1.0)
    assert s.method == "step"
    hash(s)  # frozen, tuples only


def test_spec_scalar_is_repeated_per_channel():
    s = MPCSpec(output_weights=[1, 1, 1], mv_rate_weights=[1, 1], output_min=0.0, mv_scales=2.0)
    assert s.output_min == (0.0, 0.0, 0.0)
    assert s.mv_scales == (2.0, 2.0)


ONE_BY_ONE = {"output_weights": [1.0], "mv_rate_weights": [1.0]}


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"output_weights": []}, "output_weights is empty"),
        ({"mv_rate_weights": []}, "mv_rate_weights is empty"),
        ({"output_weights": [[1.0]]}, "1-D"),
        ({"mv_weights": [1.0, 2.0]}, "mv_weights has 2"),
        ({"output_weights": [1.0, 1.0], "output_max": [1.0]}, "output_max has 1"),
        ({"output_weights": [-1.0]}, "non-negative"),
        ({"mv_rate_weights": [math.inf]}, "finite"),
        ({"mv_weights": [math.nan]}, "NaN"),
        ({"output_scales": [0.0]}, "positive"),
        ({"mv_scales": [-2.0]}, "positive"),
        ({"output_min": [2.0], "output_max": [1.0]}, "exceeds"),
        ({"mv_rate_min": [1.0], "mv_rate_max": [-1.0]}, "exceeds"),
        ({"mv_min": [math.inf]}, "no feasible"),
        ({"mv_max": [math.nan]}, "NaN"),
        ({"mv_penalty_weight": -1.0}, "mv_penalty_weight"),
        ({"output_penalty_weight": math.inf}, "finite"),
        ({"mv_rate_penalty_weight": "a lot"}, "a number"),
        ({"method": "hyperbolic"}, "method"),
    ],
)
def test_bad_spec_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        MPCSpec(**{**ONE_BY_ONE, **kwargs})


def test_generate_needs_a_spec():
    with pytest.raises(TypeError):
        generate_mpc_reward_function({"output_weights": [1.0]})
    with pytest.raises(TypeError):
        GeneratedMPCReward("not a spec")


# --- Reward values --------------------------------------------------------------------------


def test_hand_computed_value():
    r = generate_mpc_reward_function(one_by_one("step"))
    # dy = (3.5 - 1.5)/4 = 0.5 -> (2*0.5)^2 = 1;  dmv = (2 - 1)/2 = 0.5 -> (0.5*0.5)^2 = 0.0625
    # dmvrate = (1 - 0)/2 = 0.5 -> (3*0.5)^2 = 2.25;  cost = 3.3125
    # y = 1.5 > 1 (weight 10), mv = 1 in [0, 2], move 1 > 0.5 (weight 2): penalty = 12
    t = r.terms(y=1.5, ref_y=3.5, mv=1.0, last_mv=0.0, ref_mv=2.0)
    assert t == pytest.approx(
        {"tracking": 1.0, "mv": 0.0625, "mv_rate": 2.25, "output_penalty": 10.0, "mv_penalty": 0.0, "mv_rate_penalty": 2.0}
    )
    assert r([1.5], [3.5], [1.0], [0.0], [2.0]) == pytest.approx(-15.3125)
    # quadratic: 10 * 0.5^2 + 2 * 0.5^2 = 3
    rq = generate_mpc_reward_function(one_by_one("quadratic"))
    assert rq(1.5, 3.5, 1.0, 0.0, 2.0) == pytest.approx(-6.3125)
    # ref_mv=None means a zero MV reference: dmv = -1/2 -> (0.5*0.5)^2 = 0.0625 again
    assert r(1.5, 3.5, 1.0, 0.0) == pytest.approx(-15.3125)
    assert r.terms(1.5, 3.5, 1.5, 0.0)["mv"] == pytest.approx((0.5 * 1.5 / 2) ** 2)


def test_terms_sum_to_reward():
    r = generate_mpc_reward_function(two_by_two("quadratic"))
    rng = np.random.default_rng(0)
    for _ in range(20):
        y, ref_y, mv, last_mv, ref_mv = (rng.normal(scale=2.0, size=2) for _ in range(5))
        t = r.terms(y, ref_y, mv, last_mv, ref_mv)
        assert tuple(t) == TERM_NAMES
        assert all(isinstance(v, float) and v >= 0 for v in t.values())
        assert -sum(t.values()) == pytest.approx(r(y, ref_y, mv, last_mv, ref_mv), rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("method", ["step", "quadratic"])
def test_zero_at_perfect_tracking_without_moves(method):
    r = generate_mpc_reward_function(two_by_two(method))
    y, mv = np.array([0.2, -3.0]), np.array([1.0, 4.0])
    assert r(y, y, mv, mv, mv) == 0.0
    assert all(v == 0.0 for v in r.terms(y, y, mv, mv, mv).values())
    # on the bounds counts as inside
    y, mv = np.array([1.0, 0.8]), np.array([2.0, 0.0])
    assert r(y, y, mv, mv, mv) == 0.0


# (bound, index, value outside the bound by DIST, penalty weight in two_by_two)
DIST = 0.3
VIOLATIONS = [
    ("output_min", 0, -1.0 - DIST, 2.0),
    ("output_max", 0, 1.0 + DIST, 2.0),
    ("output_max", 1, 0.8 + DIST, 2.0),
    ("mv_max", 0, 2.0 + DIST, 3.0),
    ("mv_min", 1, 0.0 - DIST, 3.0),
    ("mv_rate_min", 0, -0.5 - DIST, 5.0),
    ("mv_rate_max", 1, 3.0 + DIST, 5.0),
]


@pytest.mark.parametrize("bound, index, value, weight", VIOLATIONS)
@pytest.mark.parametrize("method", ["step", "quadratic"])
def test_each_violation_adds_its_penalty(bound, index, value, weight, method):
    spec = two_by_two(method)
    # no quadratic cost, so only the penalties remain
    spec = MPCSpec(**{**spec.__dict__, "output_weights": [0.0, 0.0], "mv_weights": [0.0, 0.0], "mv_rate_weights": [0.0, 0.0]})
    r = generate_mpc_reward_function(spec)
    y, mv, last_mv = np.array([0.0, 0.0]), np.array([1.0, 1.0]), np.array([1.0, 1.0])
    if bound.startswith("output"):
        y[index] = value
    elif bound.startswith("mv_rate"):
        mv[index] = last_mv[index] + value
    else:
        mv[index] = value
        last_mv[index] = value  # no move, so only the MV bound is violated
    expected = weight * (1.0 if method == "step" else DIST**2)
    assert r(y, y, mv, last_mv) == pytest.approx(-expected, rel=1e-12)
    key = {"output": "output_penalty", "mv": "mv_penalty", "mv_rate": "mv_rate_penalty"}[bound.rsplit("_", 1)[0]]
    t = r.terms(y, y, mv, last_mv)
    assert t[key] == pytest.approx(expected, rel=1e-12)
    assert sum(t.values()) == pytest.approx(expected, rel=1e-12)


def test_infinite_bounds_are_no_constraint():
    r = generate_mpc_reward_function(MPCSpec(output_weights=[0.0], mv_rate_weights=[0.0], method="quadratic"))
    assert r(1e12, 0.0, -1e12, 1e12) == 0.0


@pytest.mark.parametrize(
    "args, match",
    [
        (([0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), "y must hold 2"),
        (([0.0, 0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), "y must hold 2"),
        (([0.0, 0.0], [0.0, 0.0], [0.0], [0.0, 0.0]), "mv must hold 2"),
        (([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [[0.0, 0.0]]), "last_mv must hold 2"),
        (([0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0]), "ref_mv must hold 2"),
        (([0.0, math.nan], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]), "NaN"),
        (([0.0, 0.0], [0.0, 0.0], [math.nan, 0.0], [0.0, 0.0]), "NaN"),
        (([0.0, 0.0], [math.inf, 0.0], [0.0, 0.0], [0.0, 0.0]), "inf"),
    ],
)
def test_bad_inputs_raise(args, match, tmp_path):
    gen = generate_mpc_reward_function(two_by_two())
    loaded = load_reward_function(gen.save(tmp_path / "reward.py"))
    for fn in (gen, gen.terms, loaded):
        with pytest.raises(ValueError, match=match):
            fn(*args)


# --- Generated source --------------------------------------------------------------------


def test_source_is_readable_and_self_contained():
    src = generate_mpc_reward_function(two_by_two()).source
    compile(src, "<generated>", "exec")
    assert src.startswith('"""Reward function generated from a linear MPC-style specification.')
    assert "from course_lib.rewards import exterior_penalty" in src
    assert "import numpy as np" in src
    assert "OUTPUT_MIN = [-1.0, -math.inf]" in src
    assert "MV_RATE_MAX = [math.inf, 3.0]" in src
    assert 'METHOD = "step"' in src
    assert "def reward(y, ref_y, mv, last_mv, ref_mv=None):" in src
    assert "# --- Bounds" in src


@pytest.mark.parametrize("method", ["step", "quadratic"])
def test_saved_source_matches_callable(method, tmp_path):
    gen = generate_mpc_reward_function(two_by_two(method))
    path = gen.save(tmp_path / "mpc_reward.py")
    assert path.read_text() == gen.source
    loaded = load_reward_function(path)
    loaded_terms = load_reward_function(path, "terms")
    rng = np.random.default_rng(1)
    for i in range(200):
        y, ref_y, mv, last_mv, ref_mv = (rng.normal(scale=1.5, size=2) for _ in range(5))
        ref_mv = None if i % 2 else ref_mv
        expected = gen(y, ref_y, mv, last_mv, ref_mv)
        assert loaded(y, ref_y, mv, last_mv, ref_mv) == pytest.approx(expected, rel=1e-12, abs=1e-15)
        assert loaded_terms(y, ref_y, mv, last_mv, ref_mv) == pytest.approx(gen.terms(y, ref_y, mv, last_mv, ref_mv))


def test_edited_source_is_used(tmp_path):
    gen = generate_mpc_reward_function(one_by_one())
    path = tmp_path / "edited.py"
    path.write_text(gen.source.replace("OUTPUT_PENALTY_WEIGHT = 10.0", "OUTPUT_PENALTY_WEIGHT = 0.0"))
    assert load_reward_function(path)(1.5, 3.5, 1.0, 0.0, 2.0) == pytest.approx(-5.3125)


def test_save_needs_py_suffix(tmp_path):
    with pytest.raises(ValueError, match=r"\.py"):
        generate_mpc_reward_function(one_by_one()).save(tmp_path / "reward.txt")
