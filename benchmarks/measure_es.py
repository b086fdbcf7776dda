"""3. ES-TD3 (:func:`es_timings`, an :class:`ESResult` per env of :data:`ES_CASES`): a
generation's mean wall time, and evaluating a population by one in-process worker and by two
worker processes.

Import it through :mod:`measure`, which first removes short mode (``COURSE_SHORT``) from the environment.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from measure_budgets import SEED, log, timed

from course_lib.agents.builders import build_agent, load_config

ES_CASES = (("course_lib/BipedWalk-v0", 400), ("Pendulum-v1", 200))  # (env id, steps per episode)


@dataclass
class ESResult:
    env_id: str
    steps_per_generation: int  # env steps of one generation
    generation_seconds: float  # mean wall time of a generation, in-process
    one_worker_seconds: float  # evaluating the population in-process
    two_processes_seconds: float  # evaluating it with two worker processes

    @property
    def speedup(self) -> float:
        return self.one_worker_seconds / self.two_processes_seconds


def es_generation_seconds(env_id: str, max_steps: int, generations: int) -> tuple[float, int]:
    """Mean wall time of one ES-TD3 generation (population 25, one train epoch, in-process)."""
    from course_lib.training.es_rl import ESTrainingOptions, train_es

    cfg = load_config("es_td3", env_id)
    agent = build_agent("td3", gym.make(env_id), config=cfg, seed=SEED)
    es = {**cfg["es"], "population_size": 25, "max_generations": generations, "max_steps_per_episode": max_steps}
    es.update(train_epochs=1, parallel_backend="none", progress_bar=False, verbose=0)
    es.update(stop_training_criteria="None", seed=SEED)
    result = train_es(agent, env_id, ESTrainingOptions.from_dict(es))
    return result.wall_time_s / generations, result.total_steps // generations


def population_evaluation_seconds(env_id: str, max_steps: int, backend: str, workers: int, repeats: int) -> float:
    """Best wall time of evaluating 25 actors (the initial distribution) with a warm evaluator."""
    from torch.nn.utils import parameters_to_vector

    from course_lib.training.es_rl.workers import make_evaluator

    cfg = load_config("es_td3", env_id)
    actor = build_agent("td3", gym.make(env_id), config=cfg, seed=SEED).actor
    mean = parameters_to_vector(actor.parameters()).detach().numpy()
    rng = np.random.default_rng(SEED)
    population = mean + 0.25 * rng.standard_normal((25, mean.size))
    seeds = [[1000 + i] for i in range(25)]
    with make_evaluator(backend, env_id, actor, max_steps, num_workers=workers) as evaluator:
        evaluator.evaluate(population[:workers], seeds[:workers])  # start the workers
        return min(timed(lambda: evaluator.evaluate(population, seeds)) for _ in range(repeats))


def es_timings(generations: int, repeats: int) -> list[ESResult]:
    """Per env of :data:`ES_CASES`: a generation's mean wall time over ``generations``, then the
    best over ``repeats`` of evaluating the population by one worker in-process and by two
    worker processes."""
    results = []
    for env_id, max_steps in ES_CASES:
        log(f"ES-TD3 on {env_id}: generations, then 1 worker vs 2 worker processes ...")
        generation, steps = es_generation_seconds(env_id, max_steps, generations)
        one = population_evaluation_seconds(env_id, max_steps, "none", 1, repeats)
        two = population_evaluation_seconds(env_id, max_steps, "processes", 2, repeats)
        results.append(ESResult(env_id, steps, generation, one, two))
    return results
