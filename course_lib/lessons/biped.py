"""Lesson 3: greedy rollouts of the walking biped, its record and bar, and the ES-vs-TD3 runs."""

from __future__ import annotations

import dataclasses
import math
import pathlib

import numpy as np

from ..envs.biped import JOINTS, BipedWalkEnv, leg_angles, stand_pd_action
from .common import course_reward_stage, walking_bar
from .stages import Stage
from .walking import WalkingLesson

__all__ = [
    "plot_run",
    "reward_comparison",
    "push_test",
    "BIPED",
    "BipedLesson",
    "LESSON_RECORDS",
    "OBSERVATION_NAMES",
    "ACTION_NAMES",
    "REWARD_TERMS",
    "SHORT_ES_OVERRIDES",
    "TD3_EXPLORATION",
    "make_env",
    "simulate",
    "evaluate",
    "StandingController",
    "trajectory_of",
    "record_episode",
    "es_options_for_run",
    "stage_changes",
    "td3_baseline",
    "td3_config",
    "td3_options",
    "COMPARISON_LOGS",
    "saved_learning_curves",
    "compare_at_budget",
    "show_3d",
]

#: One name per entry of the 29-element observation (the table of ``BipedWalkEnv``), in order.
OBSERVATION_NAMES = (
    "torso_y", "torso_z",
    "torso_vx", "torso_vy", "torso_vz",
    "yaw", "pitch", "roll",
    "yaw_rate", "pitch_rate", "roll_rate",
    *(f"{joint}_angle" for joint in JOINTS),
    *(f"{joint}_velocity" for joint in JOINTS),
    *(f"{joint}_prev" for joint in JOINTS),
)  # fmt: skip
ACTION_NAMES = JOINTS  # normalised torques: left_ankle, left_knee, left_hip, right_ankle, ...
#: The original example's reward terms (the bar counts the return they sum to), and all the terms
#: the env reports in ``info`` (with their signs: they sum to the reward).
ORIGINAL_REWARD_TERMS = BipedWalkEnv.ORIGINAL_REWARD_TERMS
REWARD_TERMS = BipedWalkEnv.REWARD_TERMS  # the original's, then the course's added terms
_ANGLES = slice(11, 17)  # joint angles in the observation
_VELOCITIES = slice(17, 23)  # joint velocities in the observation
_PREVIOUS_ACTION = slice(23, 29)

#: What the notebook's short mode (``COURSE_SHORT=1``) changes in the config's ES options: two
#: tiny generations in this process. ``train_es`` then also shortens the episodes itself.
SHORT_ES_OVERRIDES = {
    "population_size": 4,
    "max_generations": 2,
    "train_epochs": 1,
    "max_steps_per_episode": 100,
    "parallel_backend": "none",
}
#: Exploration noise of the plain TD3 baseline (the ES run needs none: its population explores):
#: the original TD3 agent's Ornstein-Uhlenbeck noise (standard deviation 0.1 action units, mean
#: attraction 1), the ``exploration`` block of ``configs/es_td3.yaml``.
TD3_EXPLORATION = {"type": "ou", "std": 0.1, "mean_attraction": 1.0}


class StandingController:
    """The env's ``stand_pd_action(env, kp=10, kd=0.05)`` as an agent: holds the episode's standing
    pose, walks nowhere.

    It works from the observation alone (joint angles and velocities times their normalisation
    constants), so it runs on any copy of the env, e.g. inside :func:`evaluate`. The pose to hold
    is the one the episode starts in (the env's ``stand_angles``, which a random reset changes):
    the controller takes it from the first observation of each episode, the one whose previous
    action is all zeros. Before it has seen one it holds the feet-together pose.
    """

    TORQUE_LIMIT = BipedWalkEnv.TORQUE_LIMIT  # stand_pd_action reads this and the three below

    def __init__(self, kp: float = 10.0, kd: float = 0.05):
        self.kp, self.kd = float(kp), float(kd)
        one_leg = leg_angles(0.0, BipedWalkEnv.HIP_HEIGHT, BipedWalkEnv.THIGH_LENGTH, BipedWalkEnv.SHANK_LENGTH)
        self.stand_angles = np.array([*one_leg, *one_leg])
        self.joint_angles = self.joint_velocities = np.zeros(len(JOINTS))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=float).reshape(-1)
        self.joint_angles = obs[_ANGLES] * BipedWalkEnv.JOINT_ANGLE_SCALE
        self.joint_velocities = obs[_VELOCITIES] * BipedWalkEnv.JOINT_VELOCITY_SCALE
        if not np.any(obs[_PREVIOUS_ACTION]):  # a reset: the robot rests in this episode's pose
            self.stand_angles = self.joint_angles.copy()
        return stand_pd_action(self, kp=self.kp, kd=self.kd), None


# ----------------------------------------------------------------------------------------------
# Training runs: the ES options of this run, and the plain TD3 baseline
# ----------------------------------------------------------------------------------------------


def es_options_for_run(options, short: bool | None = None):
    """``options`` as this run uses them: with :data:`SHORT_ES_OVERRIDES` in short mode
    (``COURSE_SHORT=1``, or ``short=True``), unchanged otherwise."""
    from ..training import short_mode

    if short is None:
        short = short_mode()
    return dataclasses.replace(options, **SHORT_ES_OVERRIDES) if short else options


def stage_changes(config: dict | None = None) -> dict:
    """What the recipe's second stage changes in the evolution strategy: ``{option: (stage 1's
    value, stage 2's value)}`` for every option of the config's ``warm_start_es`` block (which
    replaces those of its ``es`` block in a warm start), from ``config`` (default: the lesson's).
    An option the ``es`` block leaves at its default shows that default."""
    from ..agents import load_config
    from ..training import ESTrainingOptions

    config = load_config(BIPED.algorithm, BIPED.env_id) if config is None else config
    first = ESTrainingOptions.from_dict(config["es"]).as_dict()
    second = config.get("warm_start_es", {})
    return {name: (first.get(name), value) for name, value in second.items()}


def td3_config() -> dict:
    """The agent config of the plain TD3 baseline: the ES-TD3 entry of ``configs/es_td3.yaml``
    (same networks and TD3 settings) with the original's exploration noise (:data:`TD3_EXPLORATION`)."""
    from ..agents import load_config

    config = load_config(BIPED.algorithm, BIPED.env_id)
    config.pop("es", None)
    config["exploration"] = dict(TD3_EXPLORATION)
    return config


def td3_options(env_steps: int, max_steps_per_episode: int = BipedWalkEnv.MAX_STEPS, window: int = 10):
    """``TrainingOptions`` that train the TD3 baseline for about ``env_steps`` environment steps
    (stop criterion ``GlobalStepCount``: it stops at the first episode end past the budget)."""
    from ..training import TrainingOptions

    env_steps = max(1, int(env_steps))
    return TrainingOptions(
        max_episodes=env_steps,  # never the limit: every episode takes at least one step
        max_steps_per_episode=int(max_steps_per_episode),
        score_averaging_window_length=int(window),
        stop_training_criteria="GlobalStepCount",
        stop_training_value=float(env_steps),
    )


#: The saved runs of the ES-TD3 vs TD3 comparison, seed 0, under ``pretrained/``: the published
#: agent's own ES history, and the plain-TD3 baseline's (``pretrained/logs/README.md`` says how
#: each was made).
COMPARISON_LOGS = {"ES-TD3": "stages/biped_es_td3_original_reward.result.json", "TD3": "logs/biped_td3_baseline.result.json"}
_COMPARISON_COMMANDS = {
    "ES-TD3": "python -m course_lib train biped --seed 0 --original-reward --until-no-falls 10 --no-progress --workers 0",
    "TD3": "python -m course_lib baseline biped --seed 0 --steps 74120",
}
#: Seconds per environment step of the plain-TD3 baseline on one CPU core (the saved run: 74,120
#: steps in 2,816 s), for the notebook's time estimate.
TD3_SECONDS_PER_STEP = 2816 / 74120


def td3_baseline(es_steps: int, train_now: bool = False, seed: int = 0, progress_bar: bool = True):
    """Plain TD3 on this env, to set beside an ES-TD3 run of ``es_steps`` environment steps.

    By default (``train_now=False``) the saved baseline run is loaded (its first ``es_steps``
    steps are what a run of that budget gives). With ``train_now=True`` a TD3 agent with the same
    networks and TD3 settings trains for ``min(es_steps, saved budget)`` steps, with a progress
    bar, after printing what that will take. Either way on the original's reward (no fall
    penalty), as the ES-TD3 run it is compared with (the recipe's first stage) and the saved
    baseline run were: :meth:`BipedLesson.train_baseline`, as ``python -m course_lib baseline
    biped`` trains it (here without checkpoints). Returns ``(TrainingResult, agent or None)``."""
    saved = saved_learning_curves()["TD3"]
    budget = max(1, min(int(es_steps), int(saved.total_steps_at_episode[-1])))
    if not train_now:
        return saved, None
    print(f"training plain TD3 for {budget:,} steps: about {budget * TD3_SECONDS_PER_STEP / 60:.0f} min on one CPU core")
    result, agent, _ = BIPED.train_baseline(budget, seed=seed, progress=progress_bar)
    return result, agent


def saved_learning_curves(directory=None) -> dict:
    """The shipped comparison runs as ``{"ES-TD3": ESResult, "TD3": TrainingResult}``, ready for
    ``plot_learning_curves`` and :func:`compare_at_budget`. Raises ``FileNotFoundError`` naming
    the missing file and the command that writes it."""
    from ..pretrained import pretrained_dir
    from ..training import ESResult, TrainingResult

    folder = pathlib.Path(directory) if directory is not None else pretrained_dir()
    curves = {}
    for (label, name), kind in zip(COMPARISON_LOGS.items(), (ESResult, TrainingResult), strict=True):
        path = folder / name
        if not path.is_file():
            raise FileNotFoundError(
                f"{path} is missing: it is written by `{_COMPARISON_COMMANDS[label]}` (see {folder / 'logs' / 'README.md'})."
            )
        curves[label] = kind.load(path)
    return curves


def compare_at_budget(curves: dict, budget: int | None = None) -> dict:
    """What each run had reached within ``budget`` environment steps (default: the smaller of the
    runs' totals, so that both are judged on the same budget).

    For an ES run: the best generation reward so far and the last moving average; for a gradient
    run: the best episode return so far and the last moving average (episodes with exploration
    noise). Returns ``{"budget": steps, label: {"steps", "best", "average", "count"}}`` where
    ``count`` is the number of generations or episodes within the budget."""

    from ..training import ESResult

    def series(r):  # env steps by the end of each generation or episode, its reward, the moving average
        if isinstance(r, ESResult):
            return r.column("total_steps"), r.best_fitnesses, r.average_rewards
        return r.total_steps_at_episode, r.episode_rewards, r.average_rewards

    runs = {label: series(r) for label, r in curves.items()}
    budget = int(min((steps or [0])[-1] for steps, _, _ in runs.values()) if budget is None else budget)
    if budget < 1:
        raise ValueError(f"budget must be a positive number of environment steps, got {budget}.")
    out: dict = {"budget": budget}
    for label, (steps, best, avg) in runs.items():
        n = int(np.searchsorted(np.asarray(steps), budget, side="right"))
        if n == 0:
            out[label] = {"steps": 0, "best": math.nan, "average": math.nan, "count": 0}
        else:
            out[label] = {"steps": int(steps[n - 1]), "best": float(np.max(best[:n])), "average": float(avg[n - 1]), "count": n}
    return out


class BipedLesson(WalkingLesson):
    """Lesson 3's record: a :class:`~course_lib.lessons.walking.WalkingLesson` with the running
    sum of the reward terms as its figure and a plain-TD3 baseline."""

    def plot_run(self, run: dict):
        """The lesson's figure of one :meth:`simulate` episode: the return so far and the running
        sum of every signed reward term, the course's included, which add up to it
        (:func:`~course_lib.viz.plots.plot_reward_sum`'s cumulative view of the record's
        ``reward_terms``, :data:`REWARD_TERMS`)."""
        from ..viz.plots import plot_reward_sum

        return plot_reward_sum(run, self.reward_terms, view="cumulative")

    def baseline(self, env_steps: int):
        """The plain-TD3 baseline of ``python -m course_lib baseline biped``: ``(td3_config(),
        td3_options(env_steps))``."""
        return td3_config(), td3_options(env_steps)


#: Lesson 3's record.
BIPED = BipedLesson(
    name="biped",
    title="Biped walking with an evolution strategy",
    env_id="course_lib/BipedWalk-v0",
    env_class=BipedWalkEnv,
    algorithm="es_td3",  # the ES loop over TD3 actors; the agent is an SB3 TD3
    pretrained="biped_es_td3",
    notebook="03_biped_es_td3.ipynb",
    bar=walking_bar(
        max_falls=2,
        mean_return=192.0,  # the original's simulated parallel-trained agent earns 192.8 in one episode
        best_return=250.0,  # the original's stop value (a generation reward of 250)
        travel=1.5,  # m forward in 10 s, in every full episode: the reward must come from walking
    ),
    observation_names=OBSERVATION_NAMES,
    side_angle="yaw",
    training_minutes=(85, 210),
    training_kind="es",
    stages=(
        Stage(
            "walker",
            "ES-TD3 on the original's reward until its best actor walks ten resets without a fall",
            original_reward=True,
            until="no_falls",
            check_episodes=10,
            shipped="stages/biped_es_td3_original_reward.zip",
            minutes=(70, 140),
        ),
        course_reward_stage(
            "the evolution strategy around that walker on the course's reward (the fall costs), until it passes the bar",
            (25, 70),
            confirm=500,  # <= 2 falls in 500, with and without the noise: a 1 % faller passes 1 time in 60 (in 300: 1 in 6)
        ),
    ),
)
LESSON_RECORDS = (BIPED,)
#: The record's work, bound to :data:`BIPED` (:class:`BipedLesson`): ``make_env`` (the lesson's
#: env), ``simulate`` (one recorded greedy episode), ``evaluate`` (the record's ``check``: its
#: bar), ``trajectory_of``, ``plot_run`` (the running sums of the reward terms), ``push_test`` and
#: ``reward_comparison``; and one greedy episode with its viewer trajectory, ``(run,
#: trajectory)``, and its 3-D replay framed as the record says: ``record_episode`` and
#: ``show_3d``, the record's ``recording`` and ``show_3d``.
make_env, simulate, evaluate, trajectory_of = BIPED.make_env, BIPED.simulate, BIPED.check, BIPED.trajectory_of
plot_run, push_test, reward_comparison = BIPED.plot_run, BIPED.push_test, BIPED.reward_comparison
record_episode, show_3d = BIPED.recording, BIPED.show_3d
