"""The helpers the notebooks call: what a learner sees (pictures, summaries, exercises) must be
right, and bad input must say what is wrong."""

import dataclasses

import gymnasium as gym
import matplotlib
import numpy as np
import pytest

import course_lib  # noqa: F401  (registers the envs)
from course_lib.agents import build_agent
from course_lib.lessons import LESSONS, ball_balance, biped, notebook, quadruped

matplotlib.use("Agg")


# ----------------------------------------------------------------------------- notebook helpers
def test_costs_say_whether_short_mode_is_on_and_how_to_switch(monkeypatch):
    lesson = LESSONS["biped"]
    monkeypatch.setenv("COURSE_SHORT", "1")
    on = notebook.costs(lesson)
    assert "Short mode is ON" in on and "SHORT = False" in on
    monkeypatch.delenv("COURSE_SHORT")
    off = notebook.costs(lesson)
    assert "Short mode is OFF" in off and "SHORT = True" in off
    typical, worst = lesson.training_minutes
    assert f"about {typical} minutes" in off and f"{worst / 60:.1f} hours at worst" in off
    for number, stage in enumerate(lesson.recipe, start=1):  # each training cell, with its measured minutes
        assert f"training cell {number}: {stage.summary} (about {stage.minutes[0]:g} minutes" in off
    tank = notebook.costs(LESSONS["watertank"])
    assert "about 1 minute on 2 CPU cores (5 minutes at worst)" in tank and "1 minutes" not in tank


def test_agent_to_use_switches_to_the_shipped_agent_only_in_short_mode(monkeypatch):
    trained = object()
    monkeypatch.delenv("COURSE_SHORT", raising=False)
    assert notebook.agent_to_use(LESSONS["watertank"], trained)[0] is trained
    monkeypatch.setenv("COURSE_SHORT", "1")
    agent, used = notebook.agent_to_use(LESSONS["watertank"], trained)
    assert agent is not trained and "watertank_td3" in used
    assert notebook.bar_episodes(LESSONS["biped"]) == 3


@pytest.mark.parametrize("name", ["quadruped", "biped", "watertank"])
def test_shipped_training_summarises_each_stage_and_plots_its_history(name, capsys):
    import matplotlib.pyplot as plt

    lesson = LESSONS[name]
    entry = notebook.show_shipped_training(lesson, losses=True)
    out = capsys.readouterr().out
    assert "--publish" not in out and "--until-bar" not in out  # a summary for learners, not our commands
    assert f"{entry['steps']:,} environment steps" in out and f"{entry['wall_time_s'] / 60:.0f} min" in out
    for number, stage in enumerate(lesson.recipe, start=1):
        assert f"stage {number}: {stage.summary}" in out
    if entry.get("warm_start"):  # a staged agent: its first stage's budget too, and both curves
        assert f"{entry['warm_start']['steps']:,} environment steps" in out
    assert len(plt.get_fignums()) >= len(lesson.recipe), "each stage's training history is plotted"
    plt.close("all")


def test_bar_summary_reports_falls_noise_and_a_short_check():
    lesson = LESSONS["quadruped"]
    report = {"passed": False, "episodes": 3, "mean_return": 12.0, "best_return": 20.0, "falls": 1, "noisy": {"falls": 2}}
    text = notebook.bar_summary(lesson, report)
    assert "falls 1" in text and "noise on the actions: falls 2" in text
    assert "FAILED (3 episodes only: short mode; the bar counts 100)" in text


def test_every_lesson_record_can_make_its_env_and_names_real_plots():
    for lesson in LESSONS.values():
        env = lesson.make_env()
        env.reset(seed=0)
        env.close()
        lo, hi = lesson.training_minutes
        assert 0 < lo <= hi
    env = LESSONS["ball_balance_robust"].make_env().unwrapped
    assert env.randomize_ball and env.ball_mass_range == (0.4, 2.5) and env.ball_radius_range == (0.7, 1.3)


def test_the_water_tank_bar_is_the_requirement_its_check_uses():
    from course_lib.envs.water_tank import watertank_requirement

    lesson = LESSONS["watertank"]
    assert lesson.requirement() == watertank_requirement()  # from the bar's thresholds
    assert lesson.requirement(2.0, 1.0) == watertank_requirement(2.0, 1.0)  # another step, the same times and percentages
    agent = course_lib.load_pretrained(lesson.pretrained)  # rises to 80 % of the step in about 1 s
    assert lesson.evaluate(agent)["passed"]
    thresholds = {**lesson.bar.thresholds, "rise_time": 0.5}
    faster = dataclasses.replace(lesson, bar=dataclasses.replace(lesson.bar, thresholds=thresholds))
    assert "of the step by 0.5 s" in faster.bar.description
    report = faster.evaluate(agent)
    assert not report["passed"] and not report["metrics"]["meets_requirement"]


class _StillPlate:
    """Zero torques: the plate stays about where the reset put it, and the ball rolls off its tilt."""

    def predict(self, obs, deterministic=True):
        return np.zeros(2, dtype=np.float32), None


def test_the_robust_lesson_simulates_and_records_the_env_it_trains_on():
    lesson = LESSONS["ball_balance_robust"]  # a new ball at every reset: its radius and mass are observed
    nominal = LESSONS["ball_balance"].make_env()
    for seed in (0, 1, 2):
        env = lesson.make_env()
        first, _ = env.reset(seed=seed)
        env.close()
        assert not np.array_equal(first[-2:], nominal.reset(seed=seed)[0][-2:])  # not the nominal ball
        run = lesson.simulate(_StillPlate(), seed=seed)
        recorded, _ = lesson.recording(_StillPlate(), seed=seed)
        np.testing.assert_array_equal(run["obs"][0], first)
        np.testing.assert_array_equal(recorded["obs"][0], first)
    nominal.close()


def test_robust_evaluation_scores_the_balls_it_is_given():
    from course_lib.lessons import ball_balance

    balls = {"nominal": {}, **ball_balance.HEAVY_BALLS}
    report = ball_balance.evaluate_robust(_StillPlate(), episodes=1, seed=3, balls=balls)
    assert list(report["balls"]) == list(balls) and report["episodes"] == 3
    table = ball_balance.robustness_table({"still plate": report})
    assert table.splitlines()[0].split() == ["ball", "still", "plate"]
    assert [line.split()[0] for line in table.splitlines()[1:]] == ["nominal", "4", "8"]
    default = ball_balance.evaluate_robust(_StillPlate(), episodes=1, seed=3, stop_early=True)
    assert set(default["balls"]) <= set(ball_balance.ROBUST_BALLS)
    with pytest.raises(ValueError, match="at least one ball"):
        ball_balance.evaluate_robust(_StillPlate(), episodes=1, balls={})


# ----------------------------------------------------------------------------- pictures
def test_filmstrip_renders_the_recorded_states():
    from course_lib.viz.filmstrip import plot_filmstrip, render_states

    env = quadruped.make_env()
    run = quadruped.simulate(quadruped.StandingController(env), env=env, seed=0, record_qpos=True)
    model = env.unwrapped.model
    images = render_states(model, run["qpos"][:2], camera="track", width=64, height=48)
    assert images.shape == (2, 48, 64, 3) and images.std() > 5  # a picture, not a blank frame
    fig = plot_filmstrip(model, run, frames=4, camera="track", width=64, height=48)
    assert len(fig.axes) == 4 and fig.axes[-1].get_title() == "t = 10.0 s"
    with pytest.raises(ValueError, match="camera"):
        render_states(model, run["qpos"][:1], camera="nope")
    with pytest.raises(ValueError, match="qpos"):
        plot_filmstrip(model, {"t": run["t"]})


def test_layer_diagram_counts_every_parameter():
    from course_lib.viz.diagrams import network_layers, plot_network

    agent = build_agent("ddpg", quadruped.make_env(), seed=0)
    critic = agent.policy.critic.qf0
    layers = network_layers(critic)
    assert set(layers) == {"observation path", "action path", "joint layers"}
    counted = sum(layer["parameters"] for branch in layers.values() for layer in branch)
    assert counted == sum(p.numel() for p in critic.parameters())
    assert layers["observation path"][0]["inputs"] == 44 and layers["action path"][0]["inputs"] == 8
    fig = plot_network(agent.policy.actor.mu, "actor")
    assert f"{sum(p.numel() for p in agent.policy.actor.mu.parameters()):,} parameters" in fig.axes[0].get_title()


def test_es_loop_diagram_has_the_cem_rl_step_only_when_asked():
    from course_lib.viz.diagrams import plot_es_loop

    texts = lambda fig: " ".join(t.get_text() for t in fig.axes[0].texts)  # noqa: E731
    assert "improve half" not in texts(plot_es_loop())
    assert "improve half" in texts(plot_es_loop(cem_rl=True))


def test_plots_return_figures():
    from course_lib.lessons import ball_balance_figures, walking_figures, watertank_figures
    from course_lib.viz import plots

    assert watertank_figures.plot_tank_schematic().axes
    assert ball_balance_figures.plot_reset_positions(ball_balance.reset_positions(20), 0.125, reset_range=0.1).axes
    assert plots.show_images({"a": np.zeros((4, 6, 3)), "b": np.ones((4, 6, 3))}).axes
    assert plots.plot_noise(np.zeros((10, 3)), 0.025).axes
    assert walking_figures.plot_push_test({"force_N": [0, 10], "recovery_rate": [1.0, 0.5]}).axes


def test_viz_imports_no_env_and_no_lesson_and_the_lessons_import_no_figures():
    """A lesson's own figures are beside it (``lessons/<lesson>_figures.py``); viz draws no lesson's."""
    import ast
    import pathlib
    import subprocess
    import sys

    import course_lib.viz

    below = ("course_lib.envs", "course_lib.lessons")
    for path in sorted(pathlib.Path(course_lib.viz.__file__).parent.glob("*.py")):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                package = ("", "course_lib.viz", "course_lib")[node.level]
                base = ".".join(filter(None, (package, node.module)))
                names = [base] + [f"{base}.{alias.name}" for alias in node.names]
            elif isinstance(node, ast.Import):
                names = [alias.name for alias in node.names]
            else:
                continue
            assert not [n for n in names if n.startswith(below)], f"{path.name}:{node.lineno} imports {names}"
    code = (
        "import sys, course_lib.lessons; "
        "print(sorted(m for m in sys.modules if m.endswith('_figures') or m.startswith(('course_lib.viz', 'matplotlib'))))"
    )
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.strip() == "[]"


def test_reset_positions_lie_in_the_reset_range():
    points = ball_balance.reset_positions(50, seed=3)
    assert points.shape == (50, 2) and np.all(np.abs(points) <= 0.1 + 1e-12)
    assert np.array_equal(points, ball_balance.reset_positions(50, seed=3))


# ----------------------------------------------------------------------------- exercises
def test_push_test_counts_recoveries_and_a_huge_push_fells_the_robot():
    stander = biped.StandingController()
    result = biped.push_test(stander, [0.0, 200.0], episodes=2, seed=0, at=1.0)
    assert result["kept_walking"] == [[True, True], [False, False]]
    assert result["recovery_rate"] == [1.0, 0.0] and result["impulse_N_s"] == [0.0, 20.0]
    with pytest.raises(ValueError, match="finite"):
        biped.push_test(stander, [float("nan")])


def test_reward_comparison_scores_both_rewards_on_the_same_episodes():
    stander = quadruped.StandingController(quadruped.make_env())
    scores = quadruped.reward_comparison({"stander": stander}, episodes=2, seed=0)
    s = scores["stander"]
    assert s["falls"] == 0 and s["episodes"] == 2
    run = quadruped.simulate(stander, seed=0)
    expected = (run["original_return"] + quadruped.simulate(stander, seed=1)["original_return"]) / 2
    assert s["original_return"] == pytest.approx(expected)
    assert s["course_return"] <= s["original_return"]  # the roll term only takes away
    assert 0 < s["original_discounted"] < s["original_return"]
    from course_lib.lessons.common import comparison_table

    assert "stander" in comparison_table(scores)


def test_smoothed_agent_filters_and_restarts_each_episode():
    class Alternating:
        def __init__(self):
            self.sign = 1.0

        def predict(self, obs, state=None, episode_start=None, deterministic=True):
            self.sign = -self.sign
            return np.array([self.sign, -self.sign], dtype=np.float32), None

    agent = ball_balance.SmoothedAgent(Alternating(), smoothing=0.5)
    reset = np.zeros(22, dtype=np.float32)
    moving = reset.copy()
    moving[18] = 0.3  # a previous torque: not a reset
    first, _ = agent.predict(reset)
    second, _ = agent.predict(moving)
    np.testing.assert_allclose(first, [-1.0, 1.0])
    np.testing.assert_allclose(second, [0.0, 0.0])  # half the last action, half the new one
    np.testing.assert_allclose(agent.predict(reset)[0], [-1.0, 1.0])  # a new episode starts afresh
    with pytest.raises(ValueError, match="smoothing"):
        ball_balance.SmoothedAgent(Alternating(), 1.0)


def test_ball_ranges_are_drawn_as_asked_and_checked():
    env = gym.make("course_lib/KinovaBallBalance-v0", randomize_ball=True, ball_mass_range=(0.5, 2.0), ball_radius_range=(1, 1))
    u = env.unwrapped
    masses = []
    for seed in range(30):
        env.reset(seed=seed)
        masses.append(u.ball_mass / u.nominal_mass)
        assert u.ball_radius == u.nominal_radius
    assert 0.5 <= min(masses) < 0.8 and 1.7 < max(masses) <= 2.0
    assert u.observation_space.high[-1] == pytest.approx(2.0 * u.nominal_mass)
    with pytest.raises(ValueError, match="ball_mass_range"):
        gym.make("course_lib/KinovaBallBalance-v0", ball_mass_range=(2.0, 1.0))
