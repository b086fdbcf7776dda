"""A lesson's training recipe as data: its :class:`Stage` records, the outcome of a stage that
ran (:class:`StageOutcome`) and of a recipe (:class:`RecipeResult`), the command that runs one
stage alone, the folders stages train in, and the one stage that the command line's options
describe (:func:`custom_stage`). :mod:`course_lib.lessons.recipe` runs them.
"""

from __future__ import annotations

import pathlib
import shlex
from dataclasses import dataclass

__all__ = [
    "UNTIL",
    "RecipeResult",
    "Stage",
    "StageOutcome",
    "TrainingRequestError",
    "WarmStartError",
    "custom_stage",
    "default_run_dir",
    "stage_command",
    "stage_dir",
]

#: What ``until`` may be: None (the config's stop criterion), "bar" (and then the lesson's bar),
#: "no_falls" (and then an agent that falls in none of ``check_episodes`` resets).
UNTIL = (None, "bar", "no_falls")


class WarmStartError(ValueError):
    """The agent a warm start was given does not have the lesson's networks."""


class TrainingRequestError(ValueError):
    """A training request that cannot run as asked (options that contradict each other or do not
    apply to the lesson, a Ray address that names no cluster), refused before anything is built: one
    line that says what to do, naming the command line's options (``--workers`` for ``workers``)
    as the checkpoint errors do, which the command line prints as its error."""


@dataclass(frozen=True)
class Stage:
    """One stage of a lesson's recipe: what it trains on, what it starts from, when it stops.

    ``original_reward``: train on the original example's reward (the lesson record's
    ``original_reward`` keywords). ``warm_start``: start from the agent of the stage before
    (its networks; the config's ``warm_start`` options replace the agent's and, where
    ``warm_start.method`` is ``es``, the stage is trained by the evolution-strategy loop with the
    ``warm_start_es`` options). ``until``: ``None`` stops at the config's stop criterion;
    ``"bar"`` keeps training past it until the agent passes the lesson's bar (and, with
    ``confirm``, the bar again on that many fresh resets); ``"no_falls"`` until the agent falls in
    none of ``check_episodes`` resets. ``shipped``: where the stage's agent ships, relative to
    the pretrained folder, for recipes that start later (``from_stage``). ``minutes``: what the
    stage takes, typical and worst case, as measured (the model READMEs say on what).
    """

    name: str
    summary: str
    original_reward: bool = False
    warm_start: bool = False
    until: str | None = None
    confirm: int = 0
    check_episodes: int = 10
    shipped: str | None = None
    minutes: tuple[float, float] | None = None  # measured on 2 CPU cores, one hardware unit: typical, worst case

    def __post_init__(self):
        if self.until not in UNTIL:
            raise ValueError(f"Stage {self.name!r}: until must be one of {UNTIL}, not {self.until!r}.")
        if self.confirm and self.until != "bar":
            raise ValueError(f"Stage {self.name!r}: confirm adds resets to the bar check; set until='bar' as well.")

    def arguments(self, init_from: str | None = None) -> list[str]:
        """The options of ``python -m course_lib train`` that run this stage alone, from
        ``init_from`` where it is a warm start."""
        args = ["--original-reward"] if self.original_reward else []
        if self.warm_start:
            args += ["--init-from", str(init_from or "<the stage before's final.zip>")]
        if self.until == "bar":
            args += ["--until-bar"] + (["--confirm", str(self.confirm)] if self.confirm else [])
        elif self.until == "no_falls":
            args += ["--until-no-falls", str(self.check_episodes)]
        return args


@dataclass
class StageOutcome:
    """What one stage did: its agent and history, the bar's report, where it saved, how long it took."""

    number: int
    stage: Stage
    agent: object
    result: object
    report: dict
    folder: pathlib.Path
    wall_time_s: float
    started_from: str | None = None
    resumed: bool = False
    loaded: bool = False  # finished in an earlier session: loaded from its folder, not trained

    @property
    def passed(self) -> bool:
        return bool(self.report.get("passed"))

    def record(self, lesson, seed: int) -> dict:
        """The stage as the manifest records it: what it ran, its budget, its time and its bar."""
        result = self.result
        return {
            "stage": self.number,
            "name": self.stage.name,
            "summary": self.stage.summary,
            "command": stage_command(lesson, self.stage, seed, self.started_from),
            "episodes": getattr(result, "episodes", None),
            "generations": getattr(result, "num_generations", None),
            "steps": int(result.total_steps),
            "wall_time_s": round(float(result.wall_time_s), 1),
            "stop_reason": result.stop_reason,
            "bar_passed": self.passed,
        }


@dataclass
class RecipeResult:
    """A recipe's stages, in order; ``agent`` is the last stage's."""

    lesson: object
    stages: list[StageOutcome]

    @property
    def agent(self):
        return self.stages[-1].agent

    @property
    def result(self):
        return self.stages[-1].result

    @property
    def passed(self) -> bool:
        return self.stages[-1].passed

    @property
    def total_steps(self) -> int:
        return int(sum(s.result.total_steps for s in self.stages))

    @property
    def wall_time_s(self) -> float:
        return float(sum(s.result.wall_time_s for s in self.stages))

    def summary(self) -> str:
        lines = []
        for s in self.stages:
            how = " (loaded: trained earlier)" if s.loaded else (" (resumed)" if s.resumed else "")
            lines.append(f"stage {s.number}, {s.stage.summary}{how}: {s.result.summary()}")
        verdict = "passes" if self.passed else "does not pass"
        lines.append(f"the agent {verdict} the bar ({self.lesson.bar.description})")
        return "\n".join(lines)


def stage_command(lesson, stage: Stage, seed: int = 0, init_from: str | None = None) -> str:
    """The command that runs ``stage`` of ``lesson`` alone."""
    parts = ["python", "-m", "course_lib", "train", lesson.name, "--seed", str(seed), *stage.arguments(init_from)]
    return " ".join(shlex.quote(p) for p in parts)


def default_run_dir(lesson, seed: int = 0) -> pathlib.Path:
    """Where a run of ``lesson`` with ``seed`` goes unless told: ``runs/<pretrained>_seed<seed>``."""
    return pathlib.Path(f"runs/{lesson.pretrained}_seed{seed}")


def custom_stage(
    lesson,
    *,
    original_reward: bool = False,
    warm_start: bool = False,
    until: str | None = None,
    confirm: int = 0,
    check_episodes: int = 10,
) -> Stage:
    """The one stage of ``lesson`` that the command line's one-stage options describe
    (``--original-reward``, ``--init-from``: ``warm_start``, ``--until-bar [--confirm N]``:
    ``until="bar"``, ``--until-no-falls N``: ``until="no_falls"`` and ``check_episodes=N``),
    checked as they are (:class:`TrainingRequestError`)."""
    if confirm and until != "bar":
        raise TrainingRequestError("--confirm N adds resets to --until-bar's check; give --until-bar as well.")
    if original_reward and lesson.original_reward is None:
        raise TrainingRequestError(f"--original-reward is for the legged lessons; {lesson.name!r} has the original's reward.")
    return Stage(
        "custom",
        "one stage, as the options say",
        original_reward=original_reward,
        warm_start=warm_start,
        until=until,
        confirm=confirm,
        check_episodes=check_episodes,
    )


def stage_dir(run_dir, number: int, stage: Stage, lesson=None) -> pathlib.Path:
    """The folder of stage ``number`` (1-based) in a recipe's run directory: ``stage<N>_<name>``,
    or the run directory itself for the recipe of ``lesson`` where it has one stage."""
    if lesson is not None and len(lesson.recipe) == 1:
        return pathlib.Path(run_dir)
    return pathlib.Path(run_dir) / f"stage{number}_{stage.name}"
