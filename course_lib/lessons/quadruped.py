"""Lesson 2: greedy rollouts of the walking quadruped, its record and its bar."""

from __future__ import annotations

import copy
from collections.abc import Mapping

import gymnasium as gym
import numpy as np

from ..envs.quadruped import JOINTS, LEGS, QuadrupedWalkEnv, stand_pd_action
from .common import course_reward_stage, walking_bar
from .stages import Stage
from .walking import WalkingLesson

__all__ = [
    "plot_run",
    "reward_comparison",
    "REWARD_DESIGN_EPISODES",
    "reward_design",
    "reward_design_agents",
    "reward_design_episodes",
    "reward_design_table",
    "push_test",
    "QUADRUPED",
    "QuadrupedLesson",
    "LESSON_RECORDS",
    "OBSERVATION_NAMES",
    "ACTION_NAMES",
    "REWARD_TERMS",
    "make_env",
    "simulate",
    "evaluate",
    "StandingController",
    "ZeroTorque",
    "STAGE_ONE_WALKER",
    "stage_one_walker",
    "trajectory_of",
    "record_episode",
    "reward_breakdown",
    "breakdown_table",
    "noise_summary",
    "noise_sample",
    "show_3d",
]

#: One name per entry of the 44-element observation (the table of ``QuadrupedWalkEnv``), in order.
OBSERVATION_NAMES = (
    "torso_z", "torso_y",
    "torso_qw", "torso_qx", "torso_qy", "torso_qz",
    "torso_vx", "torso_vz", "torso_vy",
    "roll_rate", "pitch_rate", "yaw_rate",
    *(f"{joint}_angle" for joint in JOINTS),
    *(f"{joint}_velocity" for joint in JOINTS),
    *(f"{leg}_foot_{force}" for leg in LEGS for force in ("normal", "friction")),
    *(f"{joint}_prev" for joint in JOINTS),
)  # fmt: skip
ACTION_NAMES = JOINTS  # normalised torques, front_left_hip, front_left_knee, front_right_hip, ...
#: The original example's reward terms (the bar counts the return they sum to), and all the terms
#: the env reports in ``info`` (with their signs: they sum to the reward).
ORIGINAL_REWARD_TERMS = QuadrupedWalkEnv.ORIGINAL_REWARD_TERMS
REWARD_TERMS = QuadrupedWalkEnv.REWARD_TERMS  # the original's, then the course's added terms
_ANGLES = slice(12, 20)  # joint angles in the observation
_VELOCITIES = slice(20, 28)  # joint velocities in the observation


# ----------------------------------------------------------------------------------------------
# Baseline controllers (agent-like: predict(obs, deterministic=True) -> (action, None))
# ----------------------------------------------------------------------------------------------


class StandingController:
    """The env's ``stand_pd_action`` as an agent: holds the standing angles, walks nowhere.

    Works from the observation alone (the joint angles and velocities it carries, times their
    normalisation constants), so it runs on any copy of the env, e.g. inside :func:`evaluate`.
    The feedforward is ``standing_torques()`` of ``env`` (a scratch env when not given), less
    what the env already adds (its stance feed-forward).
    """

    def __init__(self, env: gym.Env | None = None, kp: float = 40.0, kd: float = 1.0):
        base = env.unwrapped if env is not None else QuadrupedWalkEnv()
        self.kp, self.kd = kp, kd
        self.feedforward = base.standing_torques() - base.feedforward  # the part the env does not add itself
        self.stand_angles = base.stand_angles.copy()
        self.TORQUE_LIMIT = base.TORQUE_LIMIT  # stand_pd_action reads these four attributes
        self.joint_angles = self.joint_velocities = np.zeros(len(JOINTS))

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        obs = np.asarray(observation, dtype=float).reshape(-1)
        self.joint_angles = obs[_ANGLES] * QuadrupedWalkEnv.JOINT_ANGLE_SCALE
        self.joint_velocities = obs[_VELOCITIES] * QuadrupedWalkEnv.JOINT_VELOCITY_SCALE
        return stand_pd_action(self, kp=self.kp, kd=self.kd, feedforward=self.feedforward), None


class ZeroTorque:
    """An agent whose actions are all zero: the motors apply only the env's stance feed-forward
    (nothing at all with ``stance_feedforward=False``, and then the robot collapses)."""

    def predict(self, observation, state=None, episode_start=None, deterministic: bool = True):
        return np.zeros(len(JOINTS), dtype=np.float32), None


#: The first-stage walker the shipped ``quadruped_ddpg`` grew from, under the pretrained folder
#: (``pretrained/stages/README.md`` says how it was made).
STAGE_ONE_WALKER = "stages/quadruped_ddpg_original_reward.zip"
_STAGE_ONE_RUN = "runs/quadruped_ddpg_original_seed0"
_STAGE_ONE_COMMAND = f"python -m course_lib train quadruped --seed 0 --original-reward --run-dir {_STAGE_ONE_RUN} --no-progress"


def stage_one_walker(env: gym.Env | None = None):
    """The first-stage walker that the shipped agent grew from: DDPG trained on the original's
    reward (no fall penalty, no roll term) to the original's stop value; it walks at about 1 m/s
    and falls in about 3 of 10 resets. Loaded on the CPU from :data:`STAGE_ONE_WALKER` in
    ``pretrained_dir()``, as :func:`~course_lib.pretrained.load_pretrained` loads the shipped
    agents (``env``: to train it further). A missing file raises ``FileNotFoundError`` with one
    line: restore it from the repository, or train it again with the command given and copy the
    run's ``final.zip`` there."""
    from ..agents.builders import ALGORITHMS
    from ..pretrained import pretrained_dir

    path = pretrained_dir() / STAGE_ONE_WALKER
    if not path.is_file():
        raise FileNotFoundError(
            f"{path} is missing: restore it from the repository (pretrained/{STAGE_ONE_WALKER}), "
            f"or train it again with `{_STAGE_ONE_COMMAND}` and copy {_STAGE_ONE_RUN}/final.zip there "
            "(pretrained/stages/README.md)."
        )
    return ALGORITHMS[QUADRUPED.algorithm].load(path, env=env, device="cpu")  # with its saved rates and threshold


# ----------------------------------------------------------------------------------------------
# Reward design: the stage-1 walker, the shipped agent and the stander under both rewards
# ----------------------------------------------------------------------------------------------

#: Resets the reward-design table scores every agent on (:data:`SHORT_REWARD_DESIGN_EPISODES` in short mode).
REWARD_DESIGN_EPISODES = 100
SHORT_REWARD_DESIGN_EPISODES = 3
#: The labels of the reward-design table's agents.
DESIGN_LABELS = {
    "trained": "stage 1, trained here",
    "walker": "stage 1, shipped",
    "shipped": "shipped agent (2 stages)",
    "stander": "PD stander",
}


def reward_design_episodes(short: bool | None = None) -> int:
    """Resets for the reward-design table: :data:`REWARD_DESIGN_EPISODES`, or
    :data:`SHORT_REWARD_DESIGN_EPISODES` in short mode (``short``; ``None``: as ``COURSE_SHORT`` says)."""
    from ..training.sb3_loop import resolve_short

    return SHORT_REWARD_DESIGN_EPISODES if resolve_short(short) else REWARD_DESIGN_EPISODES


def reward_design_agents(stage_one=None, env: gym.Env | None = None, short: bool | None = None) -> dict:
    """The agents of the reward-design table, ``{label: agent}`` (labels: :data:`DESIGN_LABELS`).

    ``stage_one``: the learner's stage-1 walker (an agent, or the stage's outcome that
    ``notebook.train_stage`` returns), listed first where given and not in short mode; then the
    shipped stage-1 walker (:func:`stage_one_walker`), the shipped agent (both stages) and the
    PD stander (:class:`StandingController` of ``env``). In short mode (``short``; ``None``: as
    ``COURSE_SHORT`` says) the learner's walker is left out: a token budget teaches nothing, and
    the shipped stage-1 walker stands in for it."""
    from ..pretrained import load_pretrained
    from ..training.sb3_loop import resolve_short

    agents = {}
    if stage_one is not None and not resolve_short(short):
        agent = stage_one.agent if hasattr(stage_one, "report") and hasattr(stage_one, "agent") else stage_one
        agents[DESIGN_LABELS["trained"]] = agent
    agents[DESIGN_LABELS["walker"]] = stage_one_walker()
    agents[DESIGN_LABELS["shipped"]] = load_pretrained(QUADRUPED.pretrained)
    agents[DESIGN_LABELS["stander"]] = StandingController(env)
    return agents


def reward_design(
    agents: Mapping[str, object], episodes: int = REWARD_DESIGN_EPISODES, seed: int = 0, gamma: float = 0.99
) -> dict:
    """Score every agent of ``{label: agent}`` under the original's reward and the course's, on
    the same ``episodes`` greedy episodes (reset seeds ``seed, seed + 1, ...`` for every agent).

    Returns :func:`reward_comparison`'s scores, ``{label: {"falls", "episodes", "speed_m_s",
    "original_return", "course_return", "original_discounted", "course_discounted"}}``, each
    with ``fall_rate`` and ``seeds`` (the resets, the same for all) added. Raises ``ValueError``
    for no agents or fewer than one episode, ``TypeError`` for an agent without ``predict``.
    """
    if not isinstance(agents, Mapping) or not agents:
        raise ValueError("reward_design needs a non-empty dict {label: agent}.")
    for label, agent in agents.items():
        if not callable(getattr(agent, "predict", None)):
            raise TypeError(f"{label!r} is not an agent: it has no predict(observation, deterministic=True) method.")
    if isinstance(episodes, bool) or not isinstance(episodes, (int, np.integer)) or episodes < 1:
        raise ValueError(f"episodes must be a whole number >= 1, not {episodes!r}.")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed must be a whole number >= 0, not {seed!r}.")
    scores = reward_comparison(dict(agents), episodes=int(episodes), seed=int(seed), gamma=gamma)
    seeds = list(range(int(seed), int(seed) + int(episodes)))
    return {label: {**s, "fall_rate": s["falls"] / s["episodes"], "seeds": seeds} for label, s in scores.items()}


def reward_design_table(scores: dict) -> str:
    """:func:`reward_design`'s scores as a text table (:func:`~course_lib.lessons.common.comparison_table`),
    under a line that says on which resets."""
    from .common import comparison_table

    seeds = next(iter(scores.values()))["seeds"]
    head = f"the same {len(seeds)} resets for every agent (reset seeds {seeds[0]} to {seeds[-1]}); returns are means per episode"
    return head + "\n" + comparison_table(scores)


# ----------------------------------------------------------------------------------------------
# The reward's breakdown
# ----------------------------------------------------------------------------------------------


def reward_breakdown(run: dict) -> dict[str, float]:
    """Each reward term summed over the episode (:data:`REWARD_TERMS`, with their signs), and
    ``return``, their sum. A run of zero steps gives zeros."""
    totals = {term: float(np.sum(run.get(term, 0.0))) for term in REWARD_TERMS}
    totals["return"] = float(np.sum(run["reward"]))
    return totals


def breakdown_table(runs: Mapping[str, dict]) -> str:
    """A text table of :func:`reward_breakdown` for several runs ``{label: run}``, one column
    each, with the episode's steps and how it ended."""
    labels = list(runs)
    rows = [("steps", [str(runs[k]["steps"]) for k in labels])]
    rows += [("ended by", [str(runs[k].get("termination_reason") or "time limit") for k in labels])]
    sums = {k: reward_breakdown(runs[k]) for k in labels}
    rows += [(term, [f"{sums[k][term]:.3f}" for k in labels]) for term in (*REWARD_TERMS, "return")]
    width = max(12, *(len(str(k)) for k in labels), *(len(c) for _, cells in rows for c in cells))
    lines = [f"{'':<18}" + "".join(f"{str(k):>{width + 2}}" for k in labels)]
    lines += [f"{name:<18}" + "".join(f"{c:>{width + 2}}" for c in cells) for name, cells in rows]
    return "\n".join(lines)


# ----------------------------------------------------------------------------------------------
# Exploration noise
# ----------------------------------------------------------------------------------------------


def noise_summary(noise, sample_time: float = QuadrupedWalkEnv.SAMPLE_TIME) -> dict[str, float]:
    """What an SB3 Ornstein-Uhlenbeck action noise does at the agent's sample time.

    SB3 steps the noise as ``x += theta (mu - x) dt + sigma sqrt(dt) N(0, 1)``, once per agent
    step. Returns ``theta`` (mean attraction, 1/s), ``sigma``, ``dt`` (the noise's own time
    step), ``stationary_std`` (the spread it settles to, in normalised action units),
    ``correlation_steps`` (agent steps for a deviation to decay by ``e``: ``1 / (theta dt)``)
    and ``correlation_time_s`` (the same in seconds of the episode, ``sample_time`` per step).
    """
    theta, dt = float(noise._theta), float(noise._dt)
    sigma = float(np.mean(noise._sigma))
    steps = 1.0 / (theta * dt)
    return {
        "theta": theta,
        "sigma": sigma,
        "dt": dt,
        "stationary_std": sigma * float(np.sqrt(dt / (1.0 - (1.0 - theta * dt) ** 2))),
        "correlation_steps": steps,
        "correlation_time_s": steps * sample_time,
    }


def noise_sample(noise, steps: int = QuadrupedWalkEnv.MAX_STEPS, seed: int = 0) -> np.ndarray:
    """``(steps, n)`` successive draws of a copy of ``noise`` (the agent's own noise is left
    alone), started from its mean, with NumPy's global generator seeded by ``seed`` and then
    put back where it was."""
    noise = copy.deepcopy(noise)
    noise.reset()
    state = np.random.get_state()
    np.random.seed(seed)  # SB3's noises draw from NumPy's global generator
    try:
        return np.array([noise() for _ in range(steps)])
    finally:
        np.random.set_state(state)


class QuadrupedLesson(WalkingLesson):
    """Lesson 2's record: a :class:`~course_lib.lessons.walking.WalkingLesson` with the gait as
    its figure."""

    def plot_run(self, run: dict):
        """The lesson's figure of one :meth:`simulate` episode: the gait (height, pitch, speed,
        torques; :func:`~course_lib.lessons.quadruped_figures.plot_gait`)."""
        from .quadruped_figures import plot_gait

        return plot_gait(run)


#: Lesson 2's record.
QUADRUPED = QuadrupedLesson(
    name="quadruped",
    title="Quadruped locomotion",
    env_id="course_lib/QuadrupedWalk-v0",
    env_class=QuadrupedWalkEnv,
    algorithm="ddpg",
    pretrained="quadruped_ddpg",
    notebook="02_quadruped_ddpg.ipynb",
    bar=walking_bar(
        max_falls=2,
        mean_return=190.0,  # the older example's bar, over 10 greedy episodes
        best_return=300.0,  # the current example's bar, on the best of them
        travel=2.0,  # m forward in 10 s, in every full episode
    ),
    observation_names=OBSERVATION_NAMES,
    side_angle="roll",
    training_minutes=(46, 121),
    stages=(
        Stage(
            "walker",
            "DDPG with the original's options and reward, to the original's stop value",
            original_reward=True,
            shipped=STAGE_ONE_WALKER,
            minutes=(31, 60),
        ),
        course_reward_stage(
            "the evolution strategy of lesson 3 around that walker on the course's reward, until it passes the bar", (15, 61)
        ),
    ),
)
LESSON_RECORDS = (QUADRUPED,)
#: The record's work, bound to :data:`QUADRUPED` (:class:`QuadrupedLesson`): ``make_env`` (the
#: lesson's env), ``simulate`` (one recorded greedy episode), ``evaluate`` (the record's
#: ``check``: its bar), ``trajectory_of``, ``plot_run`` (the gait), ``push_test`` and
#: ``reward_comparison``; and one greedy episode with its viewer trajectory, ``(run,
#: trajectory)``, and its 3-D replay framed as the record says: ``record_episode`` and
#: ``show_3d``, the record's ``recording`` and ``show_3d``.
make_env, simulate, evaluate, trajectory_of = QUADRUPED.make_env, QUADRUPED.simulate, QUADRUPED.check, QUADRUPED.trajectory_of
plot_run, push_test, reward_comparison = QUADRUPED.plot_run, QUADRUPED.push_test, QUADRUPED.reward_comparison
record_episode, show_3d = QUADRUPED.recording, QUADRUPED.show_3d
