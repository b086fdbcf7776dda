"""What every lesson notebook does the same way: say what its training cells cost, switch short
mode on or off, train the lesson's recipe stage by stage (resuming where a cell was interrupted),
go on with the shipped agent where the quick tour or a missed bar asks for it, show how the
shipped agent was trained, and report the success bar."""

from __future__ import annotations

from ..pretrained import PretrainedError, load_manifest, load_pretrained, pretrained_dir
from ..training import ESResult, TrainingResult, short_mode
from .recipe import SHORT_BAR_EPISODES  # the bar cell's resets in short mode: a hint of the verdict

__all__ = [
    "agent_to_use",
    "bar_episodes",
    "bar_summary",
    "costs",
    "lesson_blueprint",
    "record_and_show",
    "run_dir",
    "set_short_mode",
    "show_shipped_training",
    "train_stage",
]


def set_short_mode(short: bool | None = None) -> bool:
    """The notebook's short-mode switch: ``True`` (the quick tour: token budgets and the shipped
    agents), ``False`` (train for real), or ``None`` (as ``COURSE_SHORT`` says). Sets
    ``COURSE_SHORT`` for this kernel, so every later cell sees it; returns the mode now on."""
    import os

    from .. import settings

    if short is not None:
        if not isinstance(short, bool):
            raise TypeError(f"SHORT must be True, False or None, not {short!r}.")
        os.environ[settings.SHORT_VARIABLE] = "1" if short else "0"
    return short_mode()


def costs(lesson) -> str:
    """The notebook's opening lines: whether short mode is on, what each of its training cells
    takes on 2 CPU cores (typical and worst case, measured), and how to switch."""
    typical, worst = lesson.training_minutes
    mode = (
        "Short mode is ON: training cells run a token budget and the notebook continues with the shipped agent; "
        "the whole notebook takes a few minutes."
        if short_mode()
        else "Short mode is OFF: the training cells train for real."
    )
    lines = [
        mode,
        f"Training this lesson's agent here takes about {_minutes(typical)} on 2 CPU cores ({_minutes(worst)} at worst):",
    ]
    for number, stage in enumerate(lesson.recipe, start=1):
        when = f"about {_minutes(stage.minutes[0])}, {_minutes(stage.minutes[1])} at worst" if stage.minutes else "minutes"
        lines.append(f"  training cell {number}: {stage.summary} ({when})")
    lines.append(
        "To train for real, set SHORT = False in the short-mode cell and run the notebook again (or start JupyterLab "
        "without COURSE_SHORT)."
        if short_mode()
        else "For the quick tour instead, set SHORT = True in the short-mode cell and run the notebook again (or start "
        "JupyterLab with COURSE_SHORT=1)."
    )
    return "\n".join(lines)


def _minutes(m: float) -> str:
    if m >= 90:
        return f"{m / 60:.1f} hours".replace(".0 ", " ")
    return "1 minute" if m == 1 else f"{m:g} minutes"


def run_dir(lesson, seed: int = 0):
    """Where the notebook trains ``lesson``'s agent: ``runs/<agent>_seed<seed>`` beside the
    notebook (``runs/short/...`` in short mode, so that a quick tour never mixes with a real run)."""
    import pathlib

    base = pathlib.Path("runs") / ("short" if short_mode() else "")
    return base / f"{lesson.pretrained}_seed{seed}"


def train_stage(lesson, number: int, seed: int = 0, init_from=None):
    """Train stage ``number`` of ``lesson``'s recipe here, as ``python -m course_lib train`` does.

    A stage that finished earlier (a cell run again, a restarted kernel) is loaded; one that was
    interrupted goes on from its last checkpoint; either way the cell says so. A stage that
    starts from the stage before takes that stage's agent from this notebook's run (in short
    mode, where that agent is barely trained, the shipped one) unless ``init_from`` is given.
    Returns the stage's :class:`~course_lib.lessons.stages.StageOutcome` (``.agent``, ``.result``,
    ``.report``: the bar's, ``.passed``).
    """
    stage = lesson.recipe[number - 1]
    if stage.warm_start and init_from is None and short_mode() and number > 1:
        shipped = lesson.recipe[number - 2].shipped
        init_from = pretrained_dir() / shipped if shipped else None
    result = lesson.train(seed=seed, run_dir=run_dir(lesson, seed), stages=[number], init_from=init_from, resume="auto", log=_say)
    outcome = result.stages[-1]
    verdict = "passes" if outcome.passed else "does not pass"
    print(f"stage {number}: {outcome.result.summary()}")
    print(f"the agent of stage {number} {verdict} the lesson's bar")
    return outcome


def _say(message: str) -> None:
    """What a training cell prints as it goes: the stage it starts, resumes or loads (the checks
    during training are left to the progress bar)."""
    if not message.startswith("stop criterion met"):
        print(message)


def agent_to_use(lesson, trained):
    """The agent for the rest of the notebook and a few words on which it is: the one just
    ``trained`` (an agent, or a stage's outcome) where it passes the bar, else, and in short mode
    (where a token budget teaches nothing), the shipped agent."""
    outcome = trained if hasattr(trained, "report") and hasattr(trained, "agent") else None
    agent = outcome.agent if outcome is not None else trained
    if not short_mode() and (outcome is None or outcome.passed):
        return agent, "the agent trained above"
    try:
        shipped = load_pretrained(lesson.pretrained)
    except PretrainedError as exc:
        return agent, f"the agent trained above, barely trained: no shipped agent to load ({exc})"
    if short_mode():
        return shipped, f"the shipped agent {lesson.pretrained!r} (short mode)"
    print(
        "The agent trained here misses the bar on this machine (another CPU's floats, or another seed, take another "
        "path); both are shown where it matters, and the notebook goes on with the shipped agent."
    )
    return shipped, f"the shipped agent {lesson.pretrained!r} (the one trained here missed the bar)"


def show_shipped_training(lesson, plot: bool = True, losses: bool = False) -> dict | None:
    """Say how the shipped agent was trained, stage by stage (what each trained, its budget, its
    time, what it reached), and plot each stage's training curve (with ``losses``, an SB3
    stage's actor and critic losses too); returns its manifest entry (``None`` when no agent ships)."""
    import matplotlib.pyplot as plt

    try:
        entry = load_manifest().get(lesson.pretrained)
    except PretrainedError as exc:  # a missing or broken manifest: say so, and let the notebook go on
        print(exc)
        return None
    if entry is None:
        print(f"No shipped agent for this lesson yet; train one with `python -m course_lib train {lesson.name} --seed 0`.")
        return None
    stages = _shipped_stages(lesson, entry)
    for number, (stage, record, _) in enumerate(stages, start=1):
        print(f"stage {number}: {stage.summary}")
        print(f"  {_budget(record)}, {record['wall_time_s'] / 60:.0f} min on one CPU core; stopped: {_stopped(record)}")
    if plot:
        for number, (stage, record, history) in enumerate(stages, start=1):
            if history is None or not history.is_file():
                continue
            by_es = bool(record.get("generations"))
            result = (ESResult if by_es else TrainingResult).load(history)
            scale = _SCALES["es" if by_es else "sb3"]
            result.plot(title=f"The shipped agent, stage {number}: {stage.name.replace('_', ' ')} ({scale})")
            plt.show()
            if losses and not by_es:  # an SB3 run's actor and critic losses
                from ..viz.plots import plot_losses

                plot_losses(result)
                plt.show()
    return entry


#: What a stage's training curve counts.
_SCALES = {
    "sb3": "return of each training episode",
    "es": "fitness of the population: mean return of each actor's episodes",
}


def _shipped_stages(lesson, entry: dict) -> list:
    """``(stage, record, history path)`` for each stage of the shipped agent: the warm start's
    record for the stages before the last, the manifest entry for the last."""
    recipe = lesson.recipe
    records = [entry.get("warm_start")] * (len(recipe) - 1) + [entry]
    out = []
    for stage, record in zip(recipe, records, strict=True):
        if record is None:
            continue
        if record is entry:
            history = pretrained_dir() / f"{lesson.pretrained}.result.json"
        else:
            history = pretrained_dir() / stage.shipped.rsplit("/", 1)[0] / record["history"] if record.get("history") else None
        out.append((stage, record, history))
    return out


def _budget(record: dict) -> str:
    budget = f"{record['steps']:,} environment steps"
    if record.get("generations"):
        return f"{record['generations']} generations, " + budget
    if record.get("episodes"):
        return f"{record['episodes']:,} episodes, " + budget
    return budget


def _stopped(record: dict) -> str:
    reason = str(record.get("stop_reason", "?"))
    reason = reason.replace("and the stop condition holds", "and the agent passed the check")
    return reason.replace("EvaluationStatistic", "evaluation return").replace("GenerationReward", "generation reward")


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
