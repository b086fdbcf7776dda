"""Notebook 02's helpers for the recipe's stage 1: the reward-design table (the stage-1 walker, the
shipped agent and the PD stander under both rewards, on the same resets) and its bar chart."""

import types

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from course_lib.lessons import quadruped  # noqa: E402
from course_lib.lessons.common import comparison_table  # noqa: E402
from course_lib.lessons.walking_figures import REWARD_DESIGN_MEASURES, plot_reward_design  # noqa: E402
from course_lib.viz.plots import plot_training  # noqa: E402

SCORE_KEYS = {
    "falls",
    "episodes",
    "speed_m_s",
    "original_return",
    "course_return",
    "original_discounted",
    "course_discounted",
    "fall_rate",
    "seeds",
}


class Recorder:
    """An agent that remembers every observation it was asked about."""

    def __init__(self, agent):
        self.agent, self.observations = agent, []

    def predict(self, observation, state=None, episode_start=None, deterministic=True):
        self.observations.append(np.array(observation, dtype=float))
        return self.agent.predict(observation, deterministic=deterministic)


@pytest.fixture(scope="module")
def env():
    env = quadruped.make_env()
    yield env
    env.close()


def test_reward_design_scores_every_agent_on_both_rewards(env):
    agents = {"stander": quadruped.StandingController(env), "soft stander": quadruped.StandingController(env, kp=30.0)}
    scores = quadruped.reward_design(agents, episodes=2, seed=3)
    assert list(scores) == ["stander", "soft stander"]
    for s in scores.values():
        assert set(s) == SCORE_KEYS
        assert s["episodes"] == 2 and s["seeds"] == [3, 4] and s["falls"] == 0 and s["fall_rate"] == 0.0
        assert 20.0 < s["course_return"] <= s["original_return"] < 27.0  # standing: about the alive bonus of 25
        assert 0.0 < s["original_discounted"] < s["original_return"]
    same = quadruped.reward_comparison({"stander": agents["stander"]}, episodes=2, seed=3)["stander"]
    assert scores["stander"]["original_return"] == pytest.approx(same["original_return"])
    assert scores["stander"]["course_return"] == pytest.approx(same["course_return"])


def test_reward_design_runs_every_agent_on_the_same_resets(env):
    first, second = Recorder(quadruped.StandingController(env)), Recorder(quadruped.StandingController(env, kd=2.0))
    scores = quadruped.reward_design({"first": first, "second": second}, episodes=3, seed=7)
    assert scores["first"]["falls"] == scores["second"]["falls"] == 0  # every episode runs its 400 steps
    steps = env.unwrapped.MAX_STEPS
    for agent in (first, second):
        assert len(agent.observations) == 3 * steps
        starts = [agent.observations[k * steps] for k in range(3)]
        for k, obs in enumerate(starts):  # episode k starts from reset seed 7 + k
            np.testing.assert_array_equal(obs, env.reset(seed=7 + k)[0])
    assert not np.array_equal(first.observations[0], first.observations[steps])  # the resets differ


@pytest.mark.parametrize(
    ("agents", "episodes", "seed", "error"),
    [
        ({}, 2, 0, ValueError),
        ([("stander", None)], 2, 0, ValueError),
        ({"not an agent": object()}, 2, 0, TypeError),
        ("stander", 0, 0, ValueError),
        ("stander", 2.5, 0, ValueError),
        ("stander", True, 0, ValueError),
        ("stander", 2, -1, ValueError),
    ],
)
def test_reward_design_refuses_bad_input(env, agents, episodes, seed, error):
    if agents == "stander":
        agents = {"stander": quadruped.StandingController(env)}
    with pytest.raises(error):
        quadruped.reward_design(agents, episodes=episodes, seed=seed)


def test_reward_design_episodes_follow_short_mode():
    assert quadruped.reward_design_episodes(short=False) == quadruped.REWARD_DESIGN_EPISODES == 100
    assert quadruped.reward_design_episodes(short=True) == 3
    with pytest.raises(TypeError):
        quadruped.reward_design_episodes(short="yes")


def test_reward_design_agents_in_short_mode_score_the_shipped_walker(env):
    mine = quadruped.StandingController(env)
    outcome = types.SimpleNamespace(agent=mine, report={"passed": False})  # what notebook.train_stage returns
    labels = quadruped.DESIGN_LABELS
    short = quadruped.reward_design_agents(outcome, env, short=True)
    assert list(short) == [labels["walker"], labels["shipped"], labels["stander"]]
    assert mine not in short.values()  # a token-budget agent teaches nothing
    full = quadruped.reward_design_agents(outcome, env, short=False)
    assert list(full) == [labels["trained"], labels["walker"], labels["shipped"], labels["stander"]]
    assert full[labels["trained"]] is mine
    assert quadruped.reward_design_agents(mine, env, short=False)[labels["trained"]] is mine  # an agent as it is
    assert labels["trained"] not in quadruped.reward_design_agents(None, env, short=False)
    for agent in full.values():
        action, _ = agent.predict(env.reset(seed=0)[0], deterministic=True)
        assert np.asarray(action).shape == (8,)


def test_reward_design_table_names_the_resets_and_every_agent(env):
    scores = quadruped.reward_design({"stander": quadruped.StandingController(env)}, episodes=2, seed=5)
    table = quadruped.reward_design_table(scores)
    head, rest = table.split("\n", 1)
    assert "2 resets" in head and "5 to 6" in head
    assert rest == comparison_table(scores) and "stander" in rest


def _scores(falls=(29, 1, 0), episodes=100):
    labels = ("stage 1, shipped", "shipped agent (2 stages)", "PD stander")
    returns = ((339.5, 248.7), (276.5, 263.3), (24.8, 24.7))
    return {
        label: {"falls": f, "episodes": episodes, "original_return": o, "course_return": c}
        for label, f, (o, c) in zip(labels, falls, returns, strict=True)
    }


def test_plot_reward_design_draws_one_bar_per_agent_per_measure():
    scores = _scores()
    fig = plot_reward_design(scores)
    bars = {p.get_gid(): p for ax in fig.axes for p in ax.patches if p.get_gid()}
    measures = [key for key, _ in REWARD_DESIGN_MEASURES]
    assert set(bars) == {f"{m}/{label}" for m in measures for label in scores}
    assert len(bars) == len(scores) * len(measures) == sum(len(ax.patches) for ax in fig.axes)
    for label, s in scores.items():
        for m in measures:
            assert bars[f"{m}/{label}"].get_height() == pytest.approx(s[m])
    returns_ax, falls_ax = fig.axes
    assert "100" in falls_ax.get_ylabel() and returns_ax.get_title()
    assert [t.get_text() for t in returns_ax.get_legend().get_texts()] == list(scores)
    plt.close(fig)


def test_plot_reward_design_draws_on_given_axes_and_without_falls():
    fig, axes = plt.subplots(1, 2)
    assert plot_reward_design(_scores(falls=(0, 0, 0), episodes=3), axes=axes, title="three resets") is fig
    assert axes[0].get_title() == "three resets" and axes[1].get_ylim()[1] >= 1.0
    plt.close(fig)


def test_plot_reward_design_refuses_bad_scores():
    with pytest.raises(ValueError, match="at least one agent"):
        plot_reward_design({})
    broken = _scores()
    del broken["PD stander"]["course_return"]
    with pytest.raises(ValueError, match="course_return"):
        plot_reward_design(broken)
    mixed = _scores()
    mixed["PD stander"]["episodes"] = 3
    with pytest.raises(ValueError, match="different numbers of episodes"):
        plot_reward_design(mixed)


def test_a_long_training_title_is_wrapped():
    result = types.SimpleNamespace(
        episodes=2, episode_rewards=[1.0, 2.0], average_rewards=[1.0, 1.5], evaluation_statistics=[], window=250
    )
    long = "Stage 1: DDPG on the original's reward (return of each training episode), a title too long for one line"
    fig = plot_training(result, title=long)
    assert "\n" in fig.axes[0].get_title() and fig.axes[0].get_title().replace("\n", " ") == long
    fig = plot_training(result, title="short")
    assert fig.axes[0].get_title() == "short"
    plt.close("all")
