"""Lesson 3's helpers: recorded episodes, the success bar, the run options and the figures."""

import math

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import course_lib  # noqa: E402, F401
from course_lib.envs.biped import JOINTS, BipedWalkEnv  # noqa: E402
from course_lib.lessons import biped  # noqa: E402
from course_lib.lessons.biped_figures import plot_cumulative_reward  # noqa: E402
from course_lib.training import ESResult, ESTrainingOptions, TrainingResult  # noqa: E402
from course_lib.viz.plots import plot_es_progress, plot_learning_curves  # noqa: E402


@pytest.fixture(scope="module")
def env():
    env = biped.make_env()
    yield env
    env.close()


@pytest.fixture(scope="module")
def recorded(env):
    return biped.record_episode(biped.StandingController(), env, seed=0)


def test_names_match_the_spaces(env):
    names = biped.OBSERVATION_NAMES
    assert len(names) == len(set(names)) == env.observation_space.shape[0] == 29
    assert names[:2] == ("torso_y", "torso_z") and names[5:8] == ("yaw", "pitch", "roll")
    assert names[11] == "left_ankle_angle" and names[22] == "right_hip_velocity" and names[28] == "right_hip_prev"
    assert biped.ACTION_NAMES == JOINTS and len(JOINTS) == env.action_space.shape[0]


def test_simulate_the_standing_controller(env):
    run = biped.simulate(biped.StandingController(), env, seed=3)
    for key in ("t", "obs", "action", "reward", "torso_position", "torso_rpy", *biped.REWARD_TERMS):
        assert key in run
    assert run["steps"] == 400 and not run["fell"] and run["termination_reason"] is None
    assert run["obs"].shape == (401, 29) and run["action"].shape == (400, 6) and "qpos" not in run
    assert run["return"] == pytest.approx(sum(float(np.sum(run[t])) for t in biped.REWARD_TERMS))
    assert 15 < run["return"] < 30 and abs(run["travel"]) < 0.05  # stands: the alive bonus, no walking


def test_record_episode_names_and_lengths(env, recorded):
    run, traj = recorded
    assert len(traj) == run["steps"] + 1 == len(run["t"]) == len(run["qpos"]) == 401
    assert traj.qpos.shape == (401, env.unwrapped.model.nq)
    for name in biped.OBSERVATION_NAMES:
        assert traj.series[f"obs/{name}"].shape == (401,)
    for name in (*(f"action/{j}" for j in JOINTS), *(f"reward/{t}" for t in biped.REWARD_TERMS), "reward/total"):
        assert np.isnan(traj.series[name][0]) and np.all(np.isfinite(traj.series[name][1:]))
    np.testing.assert_allclose(traj.series["reward/total"][1:], run["reward"])
    path = traj.paths["torso"]
    assert path.shape == (401, 3) and abs(path[-1, 2] - BipedWalkEnv.DESIRED_HEIGHT) < 0.01
    with pytest.raises(ValueError, match="qpos"):
        biped.trajectory_of(biped.simulate(biped.StandingController(), env, seed=0), env.unwrapped.model)


def test_evaluate_fails_the_stander_for_travel_only():
    report = biped.evaluate(biped.StandingController(), episodes=2, seed=0)
    expected = {"passed", "episodes", "mean_return", "best_return", "falls", "min_travel_m", "returns", "termination_reasons"}
    assert expected <= set(report)
    assert report["passed"] is False and report["episodes"] == 2 and len(report["returns"]) == 2
    assert report["falls"] == 0 and report["termination_reasons"] == [None, None]
    bar = biped.BIPED.bar
    assert abs(report["min_travel_m"]) < 0.05 < bar["travel"] and report["mean_return"] < bar["mean_return"]


def test_es_options_for_the_run_and_the_td3_baseline():
    from course_lib.agents import load_config

    options = ESTrainingOptions.from_dict(load_config("es_td3", biped.BIPED.env_id)["es"])
    assert biped.es_options_for_run(options, short=False) is options
    short = biped.es_options_for_run(options, short=True)
    assert (short.population_size, short.max_generations, short.train_epochs) == (4, 2, 1)
    assert short.max_steps_per_episode == 100 and short.parallel_backend == "none" and options.population_size == 25
    config = biped.td3_config()
    assert "es" not in config and config["exploration"] == biped.TD3_EXPLORATION
    td3 = biped.td3_options(1234)
    assert td3.stop_training_criteria == "GlobalStepCount" and td3.stop_training_value == 1234 and td3.max_episodes >= 1234


def _tiny_results():
    es = ESResult(window=2)
    for g, (best, steps) in enumerate(((5.0, 120), (9.0, 260), (12.0, 400)), start=1):
        es.add_generation(
            {
                "best_fitness": best,
                "mean_fitness": best - 4,
                "elite_mean_fitness": best - 2,
                "rl_actor_fitness": best - 1,
                "rl_actor_in_elite": g == 3,
                "mean_std": 0.25 / g,
                "damping": 1e-3,
                "total_steps": steps,
            }
        )
    td3 = TrainingResult(window=2)
    for k, (reward, steps) in enumerate(((2.0, 50), (4.0, 30), (7.0, 200)), start=1):
        td3.add_episode(reward, steps, total_steps=sum((50, 30, 200)[:k]))
    td3.add_evaluation(3, 8.0, [8.0])
    return es, td3


def test_plots_return_figures(recorded):
    run, _ = recorded
    es, td3 = _tiny_results()
    fig = plot_learning_curves({"ES-TD3": es, "TD3": td3})
    assert isinstance(fig, matplotlib.figure.Figure) and fig.axes[0].get_title()
    lines = fig.axes[0].get_lines()
    assert lines[0].get_xdata().tolist() == [120, 260, 400]  # ES: env steps by each generation's end
    assert lines[2].get_xdata().tolist() == [50, 80, 280]  # TD3: env steps by each episode's end
    plt.close(fig)
    for fig in (plot_es_progress(es), plot_cumulative_reward(run)):
        assert isinstance(fig, matplotlib.figure.Figure) and fig.axes[0].get_title()
        plt.close(fig)
    fig = plot_cumulative_reward(run)
    (total,) = [line for line in fig.axes[0].get_lines() if line.get_gid() == "return"]
    assert total.get_ydata()[-1] == pytest.approx(run["return"])
    terms = {line.get_gid(): np.asarray(line.get_ydata()) for line in fig.axes[0].get_lines() if line.get_gid() != "return"}
    assert set(terms) - {None} == set(biped.REWARD_TERMS)  # every term, the course's included
    np.testing.assert_allclose(sum(terms[t] for t in biped.REWARD_TERMS), total.get_ydata(), rtol=0, atol=1e-9)
    plt.close(fig)
    assert biped.BIPED.plot_run == biped.plot_run
    with pytest.raises(TypeError):
        plot_learning_curves({"bad": object()})


def test_compare_at_budget_by_hand():
    es, td3 = _tiny_results()  # ES: best 5, 9, 12 at 120, 260, 400 steps; TD3: 2, 4, 7 at 50, 80, 280
    at = biped.compare_at_budget({"ES-TD3": es, "TD3": td3})
    assert at["budget"] == 280  # the smaller total: both judged on the same budget
    assert at["ES-TD3"] == {"steps": 260, "best": 9.0, "average": 7.0, "count": 2}  # window 2: (5 + 9) / 2
    assert at["TD3"] == {"steps": 280, "best": 7.0, "average": 5.5, "count": 3}
    early = biped.compare_at_budget({"ES-TD3": es, "TD3": td3}, budget=100)
    assert early["ES-TD3"]["count"] == 0 and math.isnan(early["ES-TD3"]["best"])
    assert early["TD3"] == {"steps": 80, "best": 4.0, "average": 3.0, "count": 2}
    with pytest.raises(ValueError, match="positive"):
        biped.compare_at_budget({"ES-TD3": es, "TD3": td3}, budget=0)


def test_saved_learning_curves_name_the_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"biped_es_td3_original_reward.result.json is missing.*course_lib train biped"):
        biped.saved_learning_curves(tmp_path)


def test_shipped_comparison_logs_share_a_budget():
    curves = biped.saved_learning_curves()
    assert curves["ES-TD3"].generations and curves["TD3"].episode_rewards
    at = biped.compare_at_budget(curves)
    td3_total = curves["TD3"].total_steps_at_episode[-1]
    assert at["budget"] == min(td3_total, curves["ES-TD3"].total_steps)
    assert at["budget"] >= 50_000  # a real budget, not a token one
    assert curves["TD3"].info["command"].startswith("python -m course_lib baseline biped --seed 0 --steps ")
