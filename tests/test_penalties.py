import math

import numpy as np
import pytest

from course_lib.rewards import barrier_penalty, exterior_penalty, hyperbolic_penalty


class TestExterior:
    def test_step_counts_violations(self):
        x = np.array([-2.0, -1.0, 0.0, 1.0, 2.0])
        np.testing.assert_array_equal(exterior_penalty(x, -1, 1, "step"), [1, 0, 0, 0, 1])

    def test_quadratic_is_squared_distance(self):
        x = np.array([-3.0, -1.0, 0.5, 1.0, 1.5])
        np.testing.assert_allclose(exterior_penalty(x, -1, 1, "quadratic"), [4.0, 0, 0, 0, 0.25])

    def test_default_method_is_step(self):
        assert exterior_penalty(5.0, 0.0, 1.0) == 1.0

    def test_scalar_in_scalar_out(self):
        assert isinstance(exterior_penalty(0.5, 0, 1, "quadratic"), float)

    def test_infinite_bounds_mean_no_constraint(self):
        assert exterior_penalty(1e9, -math.inf, math.inf, "quadratic") == 0.0
        assert exterior_penalty(-1e9, -math.inf, math.inf, "step") == 0.0
        assert exterior_penalty(-2.0, -1.0, math.inf, "quadratic") == pytest.approx(1.0)

    def test_elementwise_bounds_broadcast(self):
        out = exterior_penalty([0.0, 0.0], [1.0, -1.0], [2.0, 1.0], "quadratic")
        np.testing.assert_allclose(out, [1.0, 0.0])

    def test_bad_method(self):
        with pytest.raises(ValueError, match="method"):
            exterior_penalty(0.0, -1, 1, "cubic")

    @pytest.mark.parametrize("args", [(math.nan, 0, 1), (0.5, math.nan, 1), (0.5, 2, 1)])
    def test_bad_values(self, args):
        with pytest.raises(ValueError):
            exterior_penalty(*args)


class TestHyperbolic:
    def test_matches_formula_inside_and_outside(self):
        x = np.linspace(-3, 3, 13)
        lam, tau = 2.0, 0.3
        g1, g2 = x + 1, 1 - x
        expect = -lam * g1 + np.sqrt(lam**2 * g1**2 + tau**2) - lam * g2 + np.sqrt(lam**2 * g2**2 + tau**2)
        np.testing.assert_allclose(hyperbolic_penalty(x, -1, 1, lam, tau), expect, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(hyperbolic_penalty(x, xmin=-1, xmax=1, lam=lam, tau=tau), expect, rtol=1e-9, atol=1e-12)

    def test_small_inside_linear_outside(self):
        inside = hyperbolic_penalty(0.0, -1, 1)
        assert 0 < inside < 0.01
        far = hyperbolic_penalty(11.0, -1, 1)  # 10 beyond the bound: about 2 * lam * 10
        assert far == pytest.approx(20.0, rel=1e-3)

    def test_infinite_bounds_finite_result(self):
        assert hyperbolic_penalty(5.0, -math.inf, math.inf) == 0.0
        assert math.isinf(hyperbolic_penalty(5.0, math.inf, math.inf))  # g = -inf: infinitely outside

    def test_parameters_must_be_positive(self):
        with pytest.raises(ValueError):
            hyperbolic_penalty(0.0, -1, 1, lam=0)


class TestBarrier:
    def test_zero_at_centre_and_formula_inside(self):
        assert barrier_penalty(0.0, -1, 1) == pytest.approx(0.0)
        x = 0.5
        expect = -0.1 * math.log((x + 1) * (1 - x) / 1.0)
        assert barrier_penalty(x, -1, 1) == pytest.approx(expect)

    def test_capped_and_max_on_or_outside(self):
        np.testing.assert_allclose(barrier_penalty([-1.0, 1.0, 2.0, -5.0], -1, 1, max_value=3.0), [3.0] * 4)
        assert barrier_penalty(0.999999999, -1, 1, max_value=1.0, curvature=0.1) == 1.0  # cap inside

    def test_rises_towards_the_bound(self):
        x = np.linspace(0, 0.99, 50)
        assert np.all(np.diff(barrier_penalty(x, -1, 1)) > 0)

    def test_one_sided_and_unbounded(self):
        assert barrier_penalty(3.0, -math.inf, math.inf) == 0.0
        assert barrier_penalty(0.5, 0.0, math.inf) == pytest.approx(-0.1 * math.log(0.5))
        assert barrier_penalty(-0.5, 0.0, math.inf) == 1.0

    def test_parameters_must_be_positive(self):
        with pytest.raises(ValueError):
            barrier_penalty(0.0, -1, 1, curvature=-1)
