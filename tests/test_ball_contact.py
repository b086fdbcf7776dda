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


#: Eighteen actions of one greedy episode under a twice-heavy ball (reset seed 4), the plate almost
#: still: with MuJoCo's ``implicitfast`` integrator, which the model once used, the ball spun up on
#: its own and was thrown off the plate at about 19 m/s (unrounded, the simulation blew up).
ACTIONS = [
    (0.9341, 0.8289),
    (0.4623, -0.4661),
    (-0.4872, 0.1062),
    (-0.0785, 0.0447),
    (-0.0565, -0.1133),
    (-0.0984, -0.0188),
    (-0.0644, -0.007),
    (-0.0556, -0.0138),
    (-0.0473, -0.0078),
    (-0.0095, -0.0068),
    (-0.0306, -0.0056),
    (-0.0365, -0.042),
    (0.0165, 0.0017),
    (0.0549, -0.0417),
    (0.1345, 0.0224),
    (0.159, -0.0737),
    (0.4064, 0.0533),
    (1.0, 0.4186),
]


def ball_speeds(env) -> list[float]:
    env.reset(seed=4)
    speeds = []
    for action in ACTIONS:
        env.step(np.asarray(action, dtype=np.float32))
        speeds.append(float(np.linalg.norm(env.data.qvel[env._ball_qvel : env._ball_qvel + 3])))
    return speeds


@pytest.mark.parametrize("factor", [0.5, 1.0, 2.0])
def test_a_quiet_plate_does_not_throw_the_ball(factor):
    env = KinovaBallBalanceEnv(ball_mass=factor * BallParameters.mass)
    assert max(ball_speeds(env)) < 1.0  # m/s: the ball rolls, it is not thrown


def test_the_throw_was_the_integrators():
    """The same actions under ``implicitfast``: the reason the model integrates with Euler."""
    import mujoco

    env = KinovaBallBalanceEnv(ball_mass=2.0 * BallParameters.mass)
    assert env.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    env.model.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert max(ball_speeds(env)) > 5.0
