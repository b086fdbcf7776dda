"""Every lesson's recorded reward terms sum to its recorded reward, and the reward-terms figure
draws terms that sum to the reward it draws; a lesson record without a figure of its own (a plain
:class:`Lesson`, whose ``plot_run`` it is) draws that one. Short episodes (60 steps at most) of
the shipped agent and of an agent whose actions are all zero (which fells the walking robots)."""

import dataclasses

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import course_lib  # noqa: E402, F401
from course_lib import load_pretrained  # noqa: E402
from course_lib.lessons import LESSONS, Lesson  # noqa: E402
from course_lib.viz import plots  # noqa: E402

STEPS = 60


class ZeroAction:
    """An agent whose actions are all zero (untrained and unmoving)."""

    def __init__(self, space):
        self.action = np.zeros(space.shape, dtype=space.dtype)

    def predict(self, obs, deterministic=True):
        return self.action.copy(), None


@pytest.fixture(scope="module", params=list(LESSONS), ids=str)
def lesson(request):
    return LESSONS[request.param]


@pytest.fixture(scope="module")
def runs(lesson):
    """``{"shipped": run, "zero": run}``: one short greedy episode of each agent, and the env."""
    env = lesson.make_env(max_episode_steps=min(STEPS, lesson.max_episode_steps))
    try:
        agents = {"shipped": load_pretrained(lesson.pretrained), "zero": ZeroAction(env.action_space)}
        out = {label: lesson.simulate(agent, env=env, seed=3) for label, agent in agents.items()}
        out["env"] = env.unwrapped
    finally:
        env.close()
    return out


def drawn(ax) -> dict[str, np.ndarray]:
    return {line.get_gid(): np.asarray(line.get_ydata(), dtype=float) for line in ax.get_lines() if line.get_gid()}


def assert_lines_sum(ax, terms, total: str) -> None:
    lines = drawn(ax)
    assert set(terms) <= set(lines) and total in lines, sorted(lines)
    np.testing.assert_allclose(np.sum([lines[t] for t in terms], axis=0), lines[total], rtol=1e-12, atol=1e-9)


def test_the_record_names_the_env_s_signed_terms(lesson, runs):
    assert lesson.reward_terms == type(runs["env"]).REWARD_TERMS


@pytest.mark.parametrize("agent", ["shipped", "zero"])
def test_recorded_terms_sum_to_the_recorded_reward(lesson, runs, agent):
    run = runs[agent]
    reward = np.asarray(run["reward"], dtype=float)
    assert 0 < len(reward) <= STEPS
    for term in lesson.reward_terms:
        assert np.shape(run[term]) == reward.shape, term
    np.testing.assert_allclose(np.sum([run[t] for t in lesson.reward_terms], axis=0), reward, rtol=0, atol=1e-9)
    assert run["return"] == pytest.approx(float(np.sum(reward)), abs=1e-9)
    if "fall_penalty" in lesson.reward_terms and run.get("fell"):
        assert run["fall_penalty"][-1] == -runs["env"].fall_penalty != 0.0  # the course's term, paid on the fall
        assert not np.any(run["fall_penalty"][:-1])


@pytest.mark.parametrize("agent", ["shipped", "zero"])
@pytest.mark.parametrize("view", ["step", "cumulative", "both"])
def test_the_figure_s_terms_sum_to_its_reward(lesson, runs, agent, view):
    run = runs[agent]
    fig = plots.plot_reward_sum(run, lesson.reward_terms, view=view)
    axes = fig.axes
    assert len(axes) == (2 if view == "both" else 1) and axes[0].get_title()
    totals = {"step": ["reward"], "cumulative": ["return"], "both": ["reward", "return"]}[view]
    for ax, total in zip(axes, totals, strict=True):
        assert_lines_sum(ax, lesson.reward_terms, total)
        assert len(drawn(ax)[total]) == len(run["reward"])
    np.testing.assert_allclose(drawn(axes[0])[totals[0]][-1], run["reward"][-1] if view != "cumulative" else run["return"])
    # the labels are the terms' names: no weights written into the figure
    labels = {line.get_gid(): line.get_label() for line in axes[0].get_lines() if line.get_gid() in lesson.reward_terms}
    assert all(labels[t] in (t, f"{t} (0 throughout)") for t in lesson.reward_terms)
    plt.close(fig)


def test_the_lesson_s_own_figure_draws(lesson, runs):
    fig = lesson.plot_run(runs["shipped"])
    assert isinstance(fig, matplotlib.figure.Figure) and fig.axes
    for ax in fig.axes:  # where the figure is the reward-terms one (or holds it), its lines add up
        lines = drawn(ax)
        for total in ("reward", "return"):
            if total in lines and set(lesson.reward_terms) <= set(lines):
                assert_lines_sum(ax, lesson.reward_terms, total)
    plt.close(fig)


def test_a_record_without_its_own_figure_draws_the_reward_sum(lesson, runs):
    record = Lesson(**{f.name: getattr(lesson, f.name) for f in dataclasses.fields(Lesson)})  # the plain class's work
    assert type(record).plot_run is Lesson.plot_run
    fig = record.plot_run(runs["zero"])  # as `simulate --plot` draws it
    top, bottom = fig.axes
    assert "Reward terms" in top.get_title()
    assert_lines_sum(top, lesson.reward_terms, "reward")
    assert_lines_sum(bottom, lesson.reward_terms, "return")
    generic = plots.plot_reward_sum(runs["zero"], lesson.reward_terms)
    for ours, theirs in zip(fig.axes, generic.axes, strict=True):
        assert drawn(ours).keys() == drawn(theirs).keys()
        for gid, values in drawn(theirs).items():
            np.testing.assert_array_equal(drawn(ours)[gid], values)
    plt.close("all")
    fewer = dataclasses.replace(record, reward_terms=lesson.reward_terms[:1])  # the figure follows the record's data
    if len(lesson.reward_terms) > 1:
        with pytest.raises(ValueError, match=f"the terms {lesson.reward_terms[0]} do not sum to the reward"):
            fewer.plot_run(runs["shipped"])


def test_a_record_s_own_figure_stays_its_own(lesson):
    copy = dataclasses.replace(lesson, title="renamed")
    assert type(copy) is type(lesson) and copy.plot_run.__func__ is type(lesson).plot_run
    assert dataclasses.replace(lesson) == lesson and copy != lesson  # equal by class and data
    plain = Lesson(**{f.name: getattr(lesson, f.name) for f in dataclasses.fields(Lesson)})
    assert (plain == lesson) is (type(lesson) is Lesson)
    with pytest.raises(TypeError, match="plot_run"):  # the figure is the class's work, not a field
        dataclasses.replace(lesson, plot_run="plot_gait")


def test_a_term_left_out_is_refused():
    lesson = LESSONS["quadruped"]
    env = lesson.make_env(max_episode_steps=STEPS)
    try:
        run = lesson.simulate(ZeroAction(env.action_space), env=env, seed=0)
    finally:
        env.close()
    assert run["fell"]
    without_fall = tuple(t for t in lesson.reward_terms if t != "fall_penalty")
    with pytest.raises(ValueError, match="do not sum to the reward"):
        plots.plot_reward_sum(run, without_fall)
    with pytest.raises(ValueError, match="no 'fall_penalty'"):
        plots.plot_reward_sum({k: v for k, v in run.items() if k != "fall_penalty"}, lesson.reward_terms)
    with pytest.raises(ValueError, match="view"):
        plots.plot_reward_sum(run, lesson.reward_terms, view="per step")
    _, ax = plt.subplots()
    with pytest.raises(ValueError, match="two axes"):
        plots.plot_reward_sum(run, lesson.reward_terms, view="both", ax=ax)
    plt.close("all")
