"""The test's fifth lesson: keep a rod hanging still with TD3 (what a new lesson declares)."""

from __future__ import annotations

from ..envs.swing import SwingEnv
from .record import Bar, Lesson

__all__ = ["LESSON_RECORDS", "SWING", "SwingLesson"]


class SwingLesson(Lesson):
    """The fifth lesson's record type. Its work is all the course's
    (:class:`~course_lib.lessons.Lesson`'s methods): the default episode recorder, 3-D trajectory
    (of its ``qpos``), mean-return check and reward-terms figure; a method of its own would go
    here."""


#: The fifth lesson's record: its own names, bar and env, and the one-stage recipe; its agent
#: ships (``train swing --publish``) once it passes the bar.
SWING = SwingLesson(
    name="swing",
    title="A still rod",
    env_id="course_lib/Swing-v0",
    env_class=SwingEnv,
    algorithm="td3",
    pretrained="swing_td3",
    notebook="05_swing_td3.ipynb",
    bar=Bar("mean greedy return >= {mean_return} over {episodes} random pushes", episodes=3, thresholds={"mean_return": -0.5}),
    observation_names=("cos_angle", "sin_angle", "angular_velocity"),
    action_names=("torque",),
    training_minutes=(1, 2),
)
LESSON_RECORDS = (SWING,)
