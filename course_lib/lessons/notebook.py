"""What every lesson notebook does the same way: say what it will cost, switch to the shipped
agent in short mode, show how the shipped agent was trained, and report the success bar."""

from __future__ import annotations

from ..pretrained import PretrainedError, load_manifest, load_pretrained, pretrained_dir
from ..training import ESResult, TrainingResult, short_mode

__all__ = ["costs", "agent_to_use", "show_shipped_training", "bar_summary", "bar_episodes", "record_and_show", "lesson_blueprint"]

#: Reset episodes the bar cell runs in short mode (a hint of the verdict, within the minute).
SHORT_BAR_EPISODES = 3


def costs(lesson) -> str:
    """The notebook's opening line: whether short mode is on, what its training cells take on
    2 CPU cores (typical and worst case), and how to switch."""
    typical, worst = lesson.training_minutes
    mode = (
        "Short mode is ON (COURSE_SHORT=1): training cells run a token budget and the notebook continues "
        "with the shipped agent; the whole notebook takes about a minute."
        if short_mode()
        else "Short mode is OFF: the training cells train for real."
    )
    cost = f"Training this lesson's agent here takes about {_minutes(typical)} on 2 CPU cores ({_minutes(worst)} at worst)."
    switch = (
        "To train for real, start JupyterLab without COURSE_SHORT (`jupyter lab notebooks/`)."
        if short_mode()
        else "For the quick tour instead, start JupyterLab with `COURSE_SHORT=1 jupyter lab notebooks/`."
    )
    return "\n".join((mode, cost, switch))


def _minutes(m: float) -> str:
    if m >= 90:
        return f"{m / 60:.1f} hours".replace(".0 ", " ")
    return f"{m:g} minutes"


def agent_to_use(lesson, trained):
    """The agent for the rest of the notebook and a few words on which it is: the one just
    ``trained``, or in short mode (where a token budget teaches nothing) the shipped agent."""
    if not short_mode():
        return trained, "the agent trained above"
    try:
        return load_pretrained(lesson.pretrained), f"the shipped agent {lesson.pretrained!r} (short mode)"
    except PretrainedError as exc:
        return trained, f"the agent trained above, barely trained: no shipped agent to load ({exc})"


def show_shipped_training(lesson, plot: bool = True, losses: bool = False) -> dict | None:
    """Print how the shipped agent was trained (command, budget, time) and plot its training
    curves (and, with ``losses``, its actor and critic losses); returns its manifest entry
    (``None`` when no agent ships)."""
    import matplotlib.pyplot as plt

    try:
        entry = load_manifest().get(lesson.pretrained)
    except PretrainedError as exc:  # a missing or broken manifest: say so, and let the notebook go on
        print(exc)
        return None
    if entry is None:
        print(f"No shipped agent for this lesson yet; train one with `python -m course_lib train {lesson.name} --seed 0`.")
        return None
    budget = f"{entry['steps']:,} environment steps"
    if entry.get("generations"):
        budget = f"{entry['generations']} generations, " + budget
    elif entry.get("episodes"):
        budget = f"{entry['episodes']:,} episodes, " + budget
    print(f"trained by: {entry['command']}")
    print(f"budget:     {budget}, {entry['wall_time_s'] / 60:.1f} min on one CPU core")
    if entry.get("warm_start"):
        ws = entry["warm_start"]
        print(f"started from: {ws['description']}")
        if ws.get("command"):
            print(f"  made by:    {ws['command']}")
    if plot:
        history = pretrained_dir() / f"{lesson.pretrained}.result.json"
        if history.is_file():
            by_es = bool(entry.get("generations"))  # the agent's last stage: the ES-RL loop, or one SB3 run
            result = (ESResult if by_es else TrainingResult).load(history)
            result.plot(title=f"Training of the shipped agent {lesson.pretrained}")
            plt.show()
            if losses and not by_es:  # an SB3 run's actor and critic losses
                from ..viz.plots import plot_losses

                plot_losses(result)
                plt.show()
    return entry


def bar_episodes(lesson) -> int:
    """Episodes for the notebook's bar cell: the bar's own, or a few in short mode."""
    return min(SHORT_BAR_EPISODES, lesson.bar.episodes) if short_mode() else lesson.bar.episodes


def bar_summary(lesson, report: dict) -> str:
    """The bar's verdict in a few lines, in the words of the task."""
    lines = [f"success bar: {lesson.bar.description}"]
    n = report.get("episodes", lesson.bar.episodes)
    if "falls" in report and "mean_return" in report:
        line = f"{n} episodes: mean return {report['mean_return']:.1f}"
        if "best_return" in report:
            line += f", best {report['best_return']:.1f}"
        lines.append(line + f", falls {report['falls']}")
        if "noisy" in report:
            lines.append(f"with a 1e-6 relative noise on the actions: falls {report['noisy']['falls']}")
    verdict = "PASSED" if report["passed"] else "FAILED"
    if n < lesson.bar.episodes:
        verdict += f" ({n} episodes only: short mode; the bar counts {lesson.bar.episodes})"
    lines.append("verdict: " + verdict)
    return "\n".join(lines)


def record_and_show(lesson, model, trajectory, path, height: int = 520):
    """Write ``trajectory`` to the ``.rrd`` file ``path`` with the lesson's layout (a large 3-D
    view and its key plots, :attr:`~course_lib.lessons.Lesson.plots`) and show it in the notebook's
    rerun viewer. Returns ``(path, viewer)``; the viewer is ``None`` when it cannot be shown (the
    reason is printed, the file is still written)."""
    from ..viz.rerun_viz import log_episode, show_inline

    rrd = log_episode(model, trajectory, path, app_id=lesson.name, blueprint=lesson_blueprint(lesson, model, trajectory))
    print(f"wrote {rrd} ({rrd.stat().st_size / 1e6:.1f} MB); open it any time with `rerun {rrd}`")
    return rrd, show_inline(rrd, height=height, blueprint=lesson_blueprint(lesson, model, trajectory))


def lesson_blueprint(lesson, model, trajectory):
    """The lesson's rerun layout for a trajectory: the 3-D view framed on the robot at the first
    state (following it when the lesson says so) and the lesson's key plots."""
    from ..viz.rerun_viz import episode_blueprint, eye_on_robot

    return episode_blueprint(lesson.plots, track=lesson.track, eye=eye_on_robot(model, trajectory, lesson.view))
