"""The requirement-to-bounds conversion, checked against values computed by hand from the
original's generated code (initial 1, final 2, step at 0, 80 % by 2 s, 2 % from 5 s,
10 % overshoot, 5 % undershoot)."""

import math

import numpy as np
import pytest

from course_lib.envs.water_tank import watertank_requirement
from course_lib.rewards import StepResponseSpec, generate_reward_function, load_reward_function

SPEC = watertank_requirement()

# (t, xmin, xmax): levels 0.95 (undershoot), 1.8 (rise), 1.98/2.02 (settling), 2.1 (overshoot)
HAND = [
    (-0.5, -math.inf, math.inf),
    (0.0, 0.95, 2.1),
    (1.0, 0.95, 2.1),
    (2.0, 1.8, 2.1),  # both lower segments apply at 2 s: the larger is kept
    (3.5, 1.8, 2.1),
    (5.0, 1.98, 2.1),  # both upper segments apply at 5 s: the larger (overshoot) is kept
    (5.1, 1.98, 2.02),
    (10.0, 1.98, 2.02),
    (1000.0, 1.98, 2.02),
]


@pytest.mark.parametrize("t,lo,hi", HAND)
def test_step_up_bounds_by_hand(t, lo, hi):
    xmin, xmax = SPEC.bounds(t)
    assert xmin == pytest.approx(lo) and xmax == pytest.approx(hi)


DOWN = StepResponseSpec(2.0, 1.0, 0.0, 2.0, 80.0, 5.0, 2.0, 10.0, 5.0)
# step down 2 -> 1: undershoot limit 2.05, rise level 1.2, settling 1.02/0.98, overshoot 0.9
HAND_DOWN = [
    (0.5, 0.9, 2.05),
    (2.0, 0.9, 2.05),  # upper segments [0,2] 2.05 and [2,5] 1.2 meet: the larger is kept
    (3.0, 0.9, 1.2),
    (5.0, 0.98, 1.2),
    (7.0, 0.98, 1.02),
]


@pytest.mark.parametrize("t,lo,hi", HAND_DOWN)
def test_step_down_bounds_by_hand(t, lo, hi):
    xmin, xmax = DOWN.bounds(t)
    assert xmin == pytest.approx(lo) and xmax == pytest.approx(hi)


def test_step_time_shifts_everything():
    late = StepResponseSpec(1.0, 2.0, 3.0, 2.0, 80.0, 5.0, 2.0, 10.0, 5.0)
    assert late.bounds(2.9) == (-math.inf, math.inf)
    assert late.bounds(4.0) == pytest.approx(SPEC.bounds(1.0))
    assert late.bounds(9.0) == pytest.approx(SPEC.bounds(6.0))


def test_levels_by_hand():
    lv = SPEC.levels()
    assert lv == pytest.approx(
        {"min_rise": 1.8, "max_settling": 2.02, "min_settling": 1.98, "max_overshoot": 2.1, "min_undershoot": 0.95}
    )


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(initial_value=1, final_value=1),
        dict(rise_time=6, settling_time=5),
        dict(percent_rise=0),
        dict(percent_overshoot=-1),
        dict(step_time=math.nan),
    ],
)
def test_bad_specs(kwargs):
    with pytest.raises(ValueError):
        StepResponseSpec(**kwargs)


def test_metrics_of_a_known_response():
    t = np.arange(0, 10.01, 0.1)
    y = 2 - np.exp(-t)  # first-order step response, tau = 1 s
    m = SPEC.metrics(t, y)
    assert m.rise_time == pytest.approx(1.7, abs=0.051)  # 1 - e^-t = 0.8 at t = ln 5 = 1.61
    assert m.settling_time == pytest.approx(4.0, abs=0.051)  # e^-t <= 0.02 from t = 3.91
    assert m.overshoot == 0.0 and m.undershoot == 0.0
    assert m.meets_requirement
    slow = SPEC.metrics(t, 2 - np.exp(-t / 3))
    assert not slow.meets_requirement and slow.rise_time > 2


class TestGeneratedReward:
    @pytest.mark.parametrize(
        "method,params",
        [("step", {}), ("quadratic", {}), ("hyperbolic", {"lam": 2.0, "tau": 0.2}), ("barrier", {"curvature": 0.3})],
    )
    @pytest.mark.parametrize("spec", [SPEC, DOWN], ids=["up", "down"])
    def test_source_agrees_with_callable(self, tmp_path, method, params, spec):
        gen = generate_reward_function(spec, weight=3.0, method=method, **params)
        path = gen.save(tmp_path / "r.py")
        fn = load_reward_function(path)
        rng = np.random.default_rng(0)
        ts = np.r_[rng.uniform(-1, 12, 150), [0, 2, 5]]
        for t in ts:
            for x in rng.uniform(0.5, 2.5, 3):
                assert fn(x, t) == pytest.approx(gen(x, t), rel=1e-12, abs=1e-12)

    def test_default_is_weight_one_step(self):
        gen = generate_reward_function(SPEC)
        assert gen(3.0, 6.0) == -1.0 and gen(2.0, 6.0) == 0.0
        assert "weight = 1.0" in gen.source and '"step"' in gen.source

    def test_the_lesson_edit(self, tmp_path):
        path = generate_reward_function(SPEC).save(tmp_path / "r.py")
        text = path.read_text().replace("weight = 1.0", "weight = 10.0").replace('"step"', '"quadratic"')
        path.write_text(text)
        edited = load_reward_function(path)
        assert edited(2.12, 6.0) == pytest.approx(-10 * 0.1**2)
        assert edited(2.0, 6.0) == 0.0

    def test_bad_arguments(self, tmp_path):
        with pytest.raises(ValueError):
            generate_reward_function(SPEC, method="cubic")
        with pytest.raises(ValueError):
            generate_reward_function(SPEC, weight=-1)
        with pytest.raises(ValueError):
            generate_reward_function(SPEC, method="step", lam=1)
        with pytest.raises(TypeError):
            generate_reward_function({"initial_value": 1})
        with pytest.raises(ValueError):
            generate_reward_function(SPEC).save(tmp_path / "r.txt")
        with pytest.raises(FileNotFoundError):
            load_reward_function(tmp_path / "missing.py")
