"""A ball of another size or mass gets the contact the model was tuned for."""

import numpy as np
import pytest

from course_lib.envs.kinova_ball_balance import BallParameters, KinovaBallBalanceEnv, hollow_sphere_inertia


@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_inverse_weights_follow_the_ball(factor):
    env = KinovaBallBalanceEnv(ball_mass=factor * BallParameters.mass, ball_radius=0.025)
    m = env.model
    b, dofs = env._ball, slice(env._ball_qvel, env._ball_qvel + 6)
    inertia = hollow_sphere_inertia(0.025, factor * BallParameters.mass)
    np.testing.assert_allclose(m.body_invweight0[b], [1 / (factor * BallParameters.mass), 1 / inertia], rtol=1e-6)
    np.testing.assert_allclose(m.dof_invweight0[dofs], [1 / (factor * BallParameters.mass)] * 3 + [1 / inertia] * 3, rtol=1e-6)
    assert m.geom_aabb[env._ball_geom][3:].tolist() == [0.025] * 3
    # the arm's own weights are untouched
    arm = np.arange(m.nbody) != b
    fresh = KinovaBallBalanceEnv().model
    np.testing.assert_array_equal(m.body_invweight0[arm], fresh.body_invweight0[arm])


def test_nominal_ball_is_the_compiled_one():
    env = KinovaBallBalanceEnv()
    m = env.model
    env._set_ball(0.03, 0.01)
    env._set_ball(BallParameters.radius, BallParameters.mass)  # and back: bit for bit
    fresh = KinovaBallBalanceEnv().model
    for field in ("body_invweight0", "dof_invweight0", "body_mass", "body_inertia", "geom_size", "geom_aabb", "geom_rbound"):
        np.testing.assert_array_equal(getattr(m, field), getattr(fresh, field), err_msg=field)
