"""Lesson 2's helpers: recorded episodes, the reward breakdown, the success bar and the figures."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import course_lib  # noqa: E402, F401
from course_lib.envs.quadruped import JOINTS, stand_pd_action  # noqa: E402
from course_lib.lessons import LESSONS, quadruped  # noqa: E402
from course_lib.lessons.quadruped_figures import plot_gait, plot_reward_breakdown  # noqa: E402


class PDStander:
    """``stand_pd_action`` of the env it runs on, as an agent."""

    def __init__(self, env):
        self.env = env.unwrapped
        self.feedforward = self.env.standing_torques() - self.env.feedforward  # the env adds its own part

    def predict(self, obs, deterministic=True):
        return stand_pd_action(self.env, feedforward=self.feedforward), None


@pytest.fixture(scope="module")
def env():
    env = quadruped.make_env()
    yield env
    env.close()


@pytest.fixture(scope="module")
def recorded(env):
    return quadruped.record_episode(PDStander(env), env, seed=0)


def test_names_match_the_spaces(env):
    assert len(quadruped.OBSERVATION_NAMES) == env.observation_space.shape[0] == 44
    assert len(set(quadruped.OBSERVATION_NAMES)) == 44
    assert quadruped.ACTION_NAMES == JOINTS and len(JOINTS) == env.action_space.shape[0]
    names = quadruped.OBSERVATION_NAMES
    assert names[0] == "torso_z" and names[12] == "front_left_hip_angle" and names[28] == "front_left_foot_normal"
    assert names[29] == "front_left_foot_friction" and names[43] == "rear_right_knee_prev"


def test_record_episode_with_the_pd_stander(env, recorded):
    run, traj = recorded
    assert run["steps"] == 400 and not run["fell"] and run["termination_reason"] is None
    assert len(traj) == run["steps"] + 1 == len(run["t"]) == len(run["qpos"])
    assert traj.qpos.shape == (401, env.unwrapped.model.nq)
    for name in quadruped.OBSERVATION_NAMES:
        assert traj.series[f"obs/{name}"].shape == (401,)
    for name in (*(f"action/{j}" for j in JOINTS), *(f"reward/{t}" for t in quadruped.REWARD_TERMS), "reward/total"):
        assert np.isnan(traj.series[name][0]) and np.all(np.isfinite(traj.series[name][1:]))
    np.testing.assert_allclose(traj.series["reward/total"][1:], run["reward"])
    for name in ("torso/roll", "torso/pitch", "torso/yaw", "torso/x", "torso/y", "torso/z"):
        assert traj.series[name].shape == (401,)
    path = traj.paths["torso"]
    assert path.shape == (401, 3)
    assert abs(path[-1, 2] - 0.5) < 0.01  # stands at the desired height
    np.testing.assert_allclose(path[:, 2], run["torso_position"][:, 2], atol=1e-6)  # torso frame = its centre


def test_reward_breakdown_sums_to_the_return(recorded):
    run, _ = recorded
    totals = quadruped.reward_breakdown(run)
    assert set(totals) == {*quadruped.REWARD_TERMS, "return"}
    assert totals["return"] == pytest.approx(sum(totals[t] for t in quadruped.REWARD_TERMS))
    assert totals["alive_bonus"] == pytest.approx(25.0)
    table = quadruped.breakdown_table({"PD": run})
    assert "alive_bonus" in table and "time limit" in table


def test_library_stander_matches_the_env_one(env, recorded):
    run, _ = recorded
    again = quadruped.simulate(quadruped.StandingController(env), env, seed=0)
    assert again["steps"] == 400 and not again["fell"]
    assert again["return"] == pytest.approx(run["return"], abs=0.05)  # from float32 observations


def test_zero_torque_collapses(env):
    run = quadruped.simulate(quadruped.ZeroTorque(), env, seed=0)
    assert run["fell"] and run["steps"] < 40 and run["termination_reason"] is not None


def test_evaluate_fails_the_stander_for_not_walking():
    report = quadruped.evaluate(quadruped.StandingController(), episodes=2, seed=0)
    expected = {"passed", "episodes", "mean_return", "best_return", "falls", "min_travel_m", "returns", "termination_reasons"}
    assert expected <= set(report)
    assert report["passed"] is False and report["episodes"] == 2 and report["falls"] == 0
    assert abs(report["min_travel_m"]) < 0.1 and report["mean_return"] < 190
    assert LESSONS["quadruped"].check == quadruped.evaluate and LESSONS["quadruped"] is quadruped.QUADRUPED


def test_noise_summary_and_sample(env):
    from stable_baselines3.common.noise import OrnsteinUhlenbeckActionNoise

    noise = OrnsteinUhlenbeckActionNoise(np.zeros(8), sigma=np.full(8, 0.1), theta=1.0, dt=0.025)
    s = quadruped.noise_summary(noise)
    assert s["correlation_steps"] == pytest.approx(40.0) and s["correlation_time_s"] == pytest.approx(1.0)
    assert s["stationary_std"] == pytest.approx(0.1 / np.sqrt(2 - 0.025), rel=1e-6)
    before = np.random.get_state()[1].copy()
    x = quadruped.noise_sample(noise, steps=50)
    assert x.shape == (50, 8) and np.array_equal(np.random.get_state()[1], before)
    np.testing.assert_array_equal(noise.noise_prev, 0.0)  # the agent's noise was not advanced


def test_plots_return_figures(recorded, env):
    run, _ = recorded
    zero = quadruped.simulate(quadruped.ZeroTorque(), env, seed=1)
    for r in (run, zero):
        for fig in (plot_reward_breakdown(r), plot_gait(r)):
            assert isinstance(fig, matplotlib.figure.Figure)
            assert fig.axes and fig.axes[0].get_title()
            plt.close(fig)
    fig = plot_reward_breakdown(zero)  # every term, the course's fall penalty among them, adds up to the reward
    for ax, total in zip(fig.axes, ("reward", "return"), strict=True):
        lines = {line.get_gid(): np.asarray(line.get_ydata()) for line in ax.get_lines() if line.get_gid()}
        assert set(lines) == {*quadruped.REWARD_TERMS, total}
        np.testing.assert_allclose(sum(lines[t] for t in quadruped.REWARD_TERMS), lines[total], rtol=0, atol=1e-9)
    assert zero["fell"] and fig.axes[0].get_lines()[quadruped.REWARD_TERMS.index("fall_penalty")].get_ydata()[-1] < 0
    plt.close(fig)
    fig = plot_gait(run)
    assert len(fig.axes) == 5
    hips = [line.get_gid() for line in fig.axes[3].get_lines()]
    assert [g for g in hips if g in JOINTS] == [j for j in JOINTS if j.endswith("hip")]
    plt.close(fig)
