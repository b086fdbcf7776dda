"""One record per lesson: the CLI, README table, benchmarks, tests and notebooks all read it."""

from __future__ import annotations

import importlib
from dataclasses import dataclass

__all__ = ["Bar", "Lesson", "LESSONS", "get_lesson", "published_lessons"]


@dataclass(frozen=True)
class Bar:
    """A lesson's success bar, as a person would state it."""

    description: str
    episodes: int  # evaluation episodes the bar is measured over


@dataclass(frozen=True)
class Lesson:
    """Everything that is per lesson.

    ``module`` is the lesson's helper module in :mod:`course_lib.lessons`; it provides
    ``make_env(**kwargs)``, ``evaluate(agent, episodes, seed) -> dict`` (with a boolean
    ``passed``) and ``simulate(agent) -> dict`` (a recorded episode).
    """

    name: str
    title: str
    env_id: str
    algorithm: str
    pretrained: str
    notebook: str
    bar: Bar
    module: str
    published: bool = True  # a pretrained agent that passes the bar ships in pretrained/

    @property
    def helpers(self):
        return importlib.import_module(f"course_lib.lessons.{self.module}")


LESSONS: dict[str, Lesson] = {
    "ball_balance": Lesson(
        name="ball_balance",
        title="Kinova Gen3 ball balance",
        env_id="course_lib/KinovaBallBalance-v0",
        algorithm="sac",
        pretrained="ball_balance_sac",
        notebook="01_ball_balance_sac.ipynb",
        bar=Bar(
            "mean greedy return >= 700 over 20 random resets, the ball on the plate in every one, "
            "and from (0.1, -0.1) m the ball ends within 1 cm of the centre",
            episodes=20,
        ),
        module="ball_balance",
    ),
    "quadruped": Lesson(
        name="quadruped",
        title="Quadruped locomotion",
        env_id="course_lib/QuadrupedWalk-v0",
        algorithm="ddpg",
        pretrained="quadruped_ddpg",
        notebook="02_quadruped_ddpg.ipynb",
        bar=Bar(
            "mean greedy return >= 190 over 10 random resets, >= 300 on the best, no falls, "
            "and at least 2 m of forward travel in 10 s",
            episodes=10,
        ),
        module="quadruped",
        published=False,  # no agent passes the bar yet: the notebook trains its own
    ),
    "biped": Lesson(
        name="biped",
        title="Biped walking with an evolution strategy",
        env_id="course_lib/BipedWalk-v0",
        algorithm="es_td3",  # the ES loop over TD3 actors; the agent is an SB3 TD3
        pretrained="biped_es_td3",
        notebook="03_biped_es_td3.ipynb",
        bar=Bar(
            "mean greedy return >= 192 over 10 random resets, >= 250 on the best, no falls, "
            "and at least 1.5 m of forward travel in every episode",
            episodes=10,
        ),
        module="biped",
    ),
    "watertank": Lesson(
        name="watertank",
        title="Reward generation for a water tank",
        env_id="course_lib/WaterTank-v0",
        algorithm="td3",
        pretrained="watertank_td3",
        notebook="04_watertank_reward_generation.ipynb",
        bar=Bar(
            "greedy step response meets the requirement: >= 80 % of the step by 2 s, within 2 % "
            "of the step around 2 m from 5 s on, overshoot <= 10 %, undershoot <= 5 %",
            episodes=1,
        ),
        module="watertank",
    ),
}


def published_lessons() -> dict[str, Lesson]:
    """The lessons whose pretrained agent ships (and is tested against its bar)."""
    return {name: lesson for name, lesson in LESSONS.items() if lesson.published}


def get_lesson(name: str) -> Lesson:
    """The lesson called ``name``, or a ``KeyError`` listing the lessons there are."""
    if name not in LESSONS:
        raise KeyError(f"Unknown lesson {name!r}. Lessons: {', '.join(LESSONS)}.")
    return LESSONS[name]
