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
    training_minutes: tuple[float, float]  # training the agent on 2 CPU cores: typical, worst case
    training_kind: str = "sb3"  # "sb3": one SB3 off-policy agent (train); "es": the ES-RL loop (train_es)
    view: dict | None = None  # how the 3-D view frames the robot (MeshcatScene.frame_camera's keywords); None: the whole robot
    plots: dict | None = None  # the recording's key plots, {title: [series, ...]} (rerun's layout)
    track: str | None = None  # the body the recording's 3-D camera follows (walking robots)
    env_kwargs: dict | None = None  # what the agent trains on, beside the registered defaults
    evaluator: str = "evaluate"  # the helper module's function that checks the bar
    published: bool = True  # a pretrained agent that passes the bar ships in pretrained/

    def result_type(self):
        """The class of this lesson's training history (``TrainingResult`` or ``ESResult``)."""
        from ..training import ESResult, TrainingResult

        return ESResult if self.training_kind == "es" else TrainingResult

    def make_env(self, **kwargs):
        """The env this lesson's agent trains on (the record's ``env_kwargs``, then ``kwargs``)."""
        return self.helpers.make_env(**{**(self.env_kwargs or {}), **kwargs})

    def evaluate(self, agent, episodes: int | None = None, seed: int = 0, **kwargs) -> dict:
        """The lesson's bar for ``agent`` (a dict with a boolean ``passed``)."""
        check = getattr(self.helpers, self.evaluator)
        return check(agent, episodes=self.bar.episodes if episodes is None else episodes, seed=seed, **kwargs)

    @property
    def helpers(self):
        return importlib.import_module(f"course_lib.lessons.{self.module}")


#: Lesson 1's 3-D view (the plate and the arm, from above) and recording plots, for both its agents.
_BALL_VIEW = {"target_body": "plate", "distance": 1.1, "direction": (0.6, -1.0, 0.8)}
_BALL_PLOTS = {"ball on the plate (m)": ["obs/ball_x", "obs/ball_y"], "torques (normalised)": ["action/tau6", "action/tau7"]}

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
            "and from (0.1, -0.1) m, the arm at its nominal pose, the ball ends within 1 cm of the centre",
            episodes=20,
        ),
        module="ball_balance",
        training_minutes=(2.5, 5),
        view=_BALL_VIEW,
        plots=_BALL_PLOTS,
    ),
    "ball_balance_robust": Lesson(
        name="ball_balance_robust",
        title="Kinova Gen3 ball balance, any ball",
        env_id="course_lib/KinovaBallBalance-v0",
        algorithm="sac",
        pretrained="ball_balance_sac_robust",
        notebook="01_ball_balance_sac.ipynb",
        bar=Bar(
            "mean greedy return >= 700 and the ball on the plate in every one of 10 random resets, for each "
            "of five balls: the nominal one, half and twice its mass, and radii of 15 and 25 mm",
            episodes=10,
        ),
        module="ball_balance",
        training_minutes=(7, 14),
        env_kwargs={"randomize_ball": True, "ball_mass_range": (0.5, 2.0), "ball_radius_range": (0.75, 1.25)},
        evaluator="evaluate_robust",
        view=_BALL_VIEW,
        plots=_BALL_PLOTS,
        published=False,  # no agent passes this bar on the tests' resets yet (the heavy ball is dropped)
    ),
    "quadruped": Lesson(
        name="quadruped",
        title="Quadruped locomotion",
        env_id="course_lib/QuadrupedWalk-v0",
        algorithm="ddpg",
        pretrained="quadruped_ddpg",
        notebook="02_quadruped_ddpg.ipynb",
        bar=Bar(
            "over 100 random resets, at most 2 falls, mean greedy return >= 190 and >= 300 on the best "
            "(the original's reward terms), and at least 2 m of forward travel in every episode that "
            "runs the full 10 s; the same with a relative action noise of 1e-6",
            episodes=100,
        ),
        module="quadruped",
        training_minutes=(60, 120),
        plots={
            "torso height (m)": ["torso/z"],
            "torso pitch and roll (rad)": ["torso/pitch", "torso/roll"],
            "forward velocity (m/s)": ["reward/forward_velocity"],
        },
        track="torso",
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
            "over 100 random resets, at most 2 falls, mean greedy return >= 192 and >= 250 on the best "
            "(the original's reward terms), and at least 1.5 m of forward travel in every episode that "
            "runs the full 10 s; the same with a relative action noise of 1e-6",
            episodes=100,
        ),
        module="biped",
        training_minutes=(120, 240),
        plots={
            "torso height (m)": ["torso/z"],
            "torso pitch and yaw (rad)": ["torso/pitch", "torso/yaw"],
            "forward velocity (m/s)": ["reward/forward_velocity"],
        },
        track="torso",
        training_kind="es",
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
        training_minutes=(2, 4),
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
