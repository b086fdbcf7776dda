"""2. Training steps per second (:func:`training_rates`, a :class:`TrainResult`): the course's
agent (``train`` on ``build_agent``) beside stock SB3 with the same hyperparameters, after an
untimed warm-up so that every timed step has its gradient update; the course's agent at one and
at two torch threads.

Import it through :mod:`measure`, which first removes short mode (``COURSE_SHORT``) from the environment.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import gymnasium as gym
import torch
from measure_budgets import SEED, Budget, timed

from course_lib.agents.builders import ALGORITHMS, build_agent
from course_lib.lessons import Lesson
from course_lib.training import TrainingOptions, train


@dataclass
class TrainResult:
    lesson: str
    algorithm: str
    steps: int
    course_rate: float  # one torch thread
    stock_rate: float  # one torch thread
    course_rate_2_threads: float
    course_critic_parameters: int
    stock_critic_parameters: int
    settings: dict = field(default_factory=dict)  # shared hyperparameters, for the report

    @property
    def ratio(self) -> float:
        return self.course_rate / self.stock_rate

    @property
    def thread_ratio(self) -> float:
        return self.course_rate_2_threads / self.course_rate


def episode_limit(lesson: Lesson) -> int:
    """Steps per episode: the env's registered time limit (what stock SB3 sees), else the config's."""
    config = lesson.load_config()
    return int(gym.spec(lesson.env_id).max_episode_steps or config.get("training", {}).get("max_steps_per_episode", 1000))


def stock_net_arch(config: dict) -> dict[str, list[int]]:
    """SB3's ``net_arch``: the actor's sizes and the critic's joint (trunk) sizes."""
    nets = config.get("networks", {})
    critic = nets.get("critic", {})
    joint = critic.get("joint", [256, 256]) if isinstance(critic, dict) else critic
    return {"pi": list(nets.get("actor", [256, 256])), "qf": list(joint)}


def course_agent(lesson: Lesson, budget: Budget):
    """The course's agent for the lesson, as the CLI builds it: from the lesson's config block
    (:meth:`~course_lib.lessons.Lesson.load_config`, e.g. ``ball_balance_robust``'s own) on its
    env, with the budget's learning_starts."""
    config = lesson.load_config()
    return build_agent(lesson.algorithm, lesson.make_env(), config=config, seed=SEED, learning_starts=budget.learning_starts)


def stock_settings(lesson: Lesson, budget: Budget) -> dict:
    """The course agent's hyperparameters as SB3 constructor arguments.

    They are read back from a built course agent, so stock SB3 gets exactly the values the
    builder derived from the config (noise scales converted to SB3's [-1, 1] actions).
    """
    agent = course_agent(lesson, budget)
    keys = set(lesson.load_config().get("agent", {})) | {"learning_rate", "learning_starts"}
    keys -= {"policy_kwargs", "actor_learning_rate", "critic_learning_rate"}  # set otherwise, or not by stock SB3
    settings = {key: getattr(agent, key) for key in sorted(keys) if hasattr(agent, key)}
    if getattr(agent, "action_noise", None) is not None:
        settings["action_noise"] = agent.action_noise
    return settings


def stock_model(lesson: Lesson, settings: dict):
    """Stock SB3: the same algorithm class with ``"MlpPolicy"`` and the shared settings."""
    return ALGORITHMS[lesson.algorithm](
        "MlpPolicy",
        lesson.make_env(),
        policy_kwargs={"net_arch": stock_net_arch(lesson.load_config())},
        seed=SEED,
        device="cpu",
        **copy.deepcopy(settings),  # each model its own action noise
    )


def critic_parameters(model) -> int:
    """Learnable parameters of the model's (twin) critic."""
    return sum(p.numel() for p in model.policy.critic.parameters())


def timed_learning(agent, learn: Callable[[int], object], budget: Budget) -> float:
    """Training steps per second of ``learn(steps)`` on ``agent``, after an untimed warm-up.

    The warm-up takes ``learning_starts`` random steps and then ``warmup_updates`` steps with
    updates; learning having started, ``learning_starts`` is set to 0 so that every timed
    step includes its gradient update.
    """
    learn(agent.learning_starts + budget.warmup_updates)
    agent.learning_starts = 0
    elapsed = timed(lambda: learn(budget.train_steps))
    return agent.num_timesteps / elapsed  # learn resets num_timesteps: steps of the timed call


def course_rate(lesson: Lesson, budget: Budget) -> float:
    """The course's way: ``train(build_agent(...))`` (two-path critic, gradient hooks, monitor)."""
    agent = course_agent(lesson, budget)
    limit = episode_limit(lesson)

    def learn(steps: int):
        episodes = math.ceil(steps / limit)
        options = TrainingOptions(max_episodes=episodes, max_steps_per_episode=limit, stop_training_criteria="None")
        train(agent, options=options, evaluator=None, progress_bar=False)

    return timed_learning(agent, learn, budget)


def stock_rate(lesson: Lesson, budget: Budget, settings: dict) -> float:
    """Stock SB3's way: ``model.learn(total_timesteps=N)`` without callbacks."""
    model = stock_model(lesson, settings)
    return timed_learning(model, lambda steps: model.learn(total_timesteps=steps), budget)


def with_threads(n: int, fn: Callable[[], float]) -> float:
    """``fn()`` with ``n`` torch threads, then back to one."""
    torch.set_num_threads(n)
    try:
        return fn()
    finally:
        torch.set_num_threads(1)


def training_rates(lesson: Lesson, budget: Budget) -> TrainResult:
    """Best rates over ``train_repeats`` rounds, each round course, stock, course at 2 threads."""
    settings = stock_settings(lesson, budget)
    course, stock, course_2 = [], [], []
    for _ in range(budget.train_repeats):  # interleaved, so that a busy moment hits all three
        course.append(course_rate(lesson, budget))
        stock.append(stock_rate(lesson, budget, settings))
        course_2.append(with_threads(2, lambda: course_rate(lesson, budget)))
    return TrainResult(
        lesson=lesson.name,
        algorithm=lesson.algorithm,
        steps=budget.train_steps,
        course_rate=max(course),
        stock_rate=max(stock),
        course_rate_2_threads=max(course_2),
        course_critic_parameters=critic_parameters(course_agent(lesson, budget)),
        stock_critic_parameters=critic_parameters(stock_model(lesson, settings)),
        settings=settings,
    )
