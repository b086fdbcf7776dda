"""What ``benchmarks/bench.py`` measures, and how: every function here returns numbers.

For each lesson in :data:`course_lib.lessons.LESSONS`, with the step counts of a :class:`Budget`
(:data:`FULL`, :data:`QUICK` or :data:`ENV_ONLY`), each rate the best over the budget's repeats:

1. **Environment steps per second** (:func:`environment_rates`, an :class:`EnvResult`) of the
   lesson's environment (``gym.make(env_id)`` through the lesson's ``make_env``, and its
   ``env.unwrapped``) under seeded random valid actions, resetting at episode end, beside the raw
   simulation of the same model (:func:`raw_reference`) replaying the env's controls from the
   env's episode starts (``mujoco.mj_step(model, data, nstep=frame_skip)`` per env step for MuJoCo
   lessons, ``integrate_tank`` for the water tank). The steps are timed in pieces of
   :data:`ENV_CHUNK`, each through the made env, the unwrapped env and the raw simulation in turn.
2. **Training steps per second** (:func:`training_rates`, a :class:`TrainResult`) of the course's
   agent (``course_lib.training.train`` on ``build_agent``) beside stock SB3 (``"MlpPolicy"``, the
   hyperparameters read back from the built course agent, ``model.learn`` without callbacks),
   after an untimed warm-up, so that every timed step has its gradient update; at one torch
   thread, the course's agent also at two; the rounds interleaved, so a busy moment hits all.
3. **ES-TD3** (:func:`es_timings`, an :class:`ESResult` per case of :func:`es_cases`): a
   generation's mean wall time (population 25, in-process), and the best wall time of evaluating
   25 actors of the initial distribution by one in-process worker and by two worker processes.

Importing this module removes short mode (``COURSE_SHORT``) from the environment before
``course_lib`` is imported: a benchmark that sets its own budgets must not inherit the course's
cut ones (e.g. from a shell that ran the notebook tests). Nothing is asserted about the speeds.

The budgets are in ``measure_budgets.py``, the three measurements in ``measure_env.py``,
``measure_training.py`` and ``measure_es.py`` (beside this file); everything is importable from here.
"""

from __future__ import annotations

import os

os.environ.pop("COURSE_SHORT", None)  # short mode cuts the course's budgets: see above

from measure_budgets import ENV_ONLY, FULL, QUICK, SEED, Budget, log, timed  # noqa: E402
from measure_env import (  # noqa: E402
    ENV_CHUNK,
    EPISODE_MODEL_FIELDS,
    EnvResult,
    RawReference,
    Recording,
    environment_rates,
    mujoco_reference,
    random_actions,
    raw_reference,
    run_env,
    water_tank_reference,
)
from measure_es import (  # noqa: E402
    DEMONSTRATION,
    ESCase,
    ESResult,
    es_cases,
    es_generation_seconds,
    es_timings,
    population_evaluation_seconds,
)
from measure_training import (  # noqa: E402
    TrainResult,
    course_agent,
    course_rate,
    critic_parameters,
    episode_limit,
    stock_model,
    stock_net_arch,
    stock_rate,
    stock_settings,
    timed_learning,
    training_rates,
    with_threads,
)

__all__ = [
    "SEED",
    "Budget",
    "FULL",
    "QUICK",
    "ENV_ONLY",
    "log",
    "timed",
    "Recording",
    "EPISODE_MODEL_FIELDS",
    "RawReference",
    "water_tank_reference",
    "mujoco_reference",
    "raw_reference",
    "EnvResult",
    "random_actions",
    "run_env",
    "ENV_CHUNK",
    "environment_rates",
    "TrainResult",
    "episode_limit",
    "stock_net_arch",
    "course_agent",
    "stock_settings",
    "stock_model",
    "critic_parameters",
    "timed_learning",
    "course_rate",
    "stock_rate",
    "with_threads",
    "training_rates",
    "DEMONSTRATION",
    "ESCase",
    "es_cases",
    "ESResult",
    "es_generation_seconds",
    "population_evaluation_seconds",
    "es_timings",
]
