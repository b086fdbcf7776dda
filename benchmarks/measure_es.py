"""3. ES-TD3 (:func:`es_timings`, an :class:`ESResult` per case of :func:`es_cases`: every
lesson trained by the ES loop, on its own env, and Pendulum, the ES config's quick
demonstration): a generation's mean wall time, and evaluating a population by one in-process
worker and by two worker processes.

Import it through :mod:`measure`, which first removes short mode (``COURSE_SHORT``) from the environment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from measure_budgets import SEED, log, timed

from course_lib.agents.builders import build_agent, load_config
from course_lib.envs import EnvMaker
from course_lib.lessons import LESSONS

#: The ES config's demonstration env beside the lessons: (env factory, steps per episode).
DEMONSTRATION = (EnvMaker("Pendulum-v1", {}), 200)


def es_cases() -> list[tuple[EnvMaker, int]]:
    """(env factory, steps per episode): each lesson trained by the ES loop, its env as
    ``lesson.env_maker()`` makes it (what its ES stage's workers get) and its episodes of up to
    the registration's time limit, then :data:`DEMONSTRATION`."""
    lessons = [lesson for lesson in LESSONS.values() if lesson.training_kind == "es"]
    return [*((lesson.env_maker(), int(lesson.max_episode_steps)) for lesson in lessons), DEMONSTRATION]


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


def es_generation_seconds(env: EnvMaker, max_steps: int, generations: int) -> tuple[float, int]:
    """Mean wall time of one ES-TD3 generation (population 25, one train epoch, in-process)."""
    from course_lib.training.es_rl import ESTrainingOptions, build_es_agent, train_es

    cfg = load_config("es_td3", env.env_id)
    agent = build_es_agent("td3", env(), config=cfg, seed=SEED)
    es = {**cfg["es"], "population_size": 25, "max_generations": generations, "max_steps_per_episode": max_steps}
    es.update(train_epochs=1, parallel_backend="none", progress_bar=False, verbose=0)
    es.update(stop_training_criteria="None", seed=SEED)
    result = train_es(agent, env, ESTrainingOptions.from_dict(es))
    return result.wall_time_s / generations, result.total_steps // generations


def population_evaluation_seconds(env: EnvMaker, max_steps: int, backend: str, workers: int, repeats: int) -> float:
    """Best wall time of evaluating 25 actors (the initial distribution) with a warm evaluator."""
    from torch.nn.utils import parameters_to_vector

    from course_lib.training.es_rl.workers import make_evaluator

    cfg = load_config("es_td3", env.env_id)
    actor = build_agent("td3", env(), config=cfg, seed=SEED).actor
    mean = parameters_to_vector(actor.parameters()).detach().numpy()
    rng = np.random.default_rng(SEED)
    population = mean + 0.25 * rng.standard_normal((25, mean.size))
    seeds = [[1000 + i] for i in range(25)]
    with make_evaluator(backend, env, actor, max_steps, num_workers=workers) as evaluator:
        evaluator.evaluate(population[:workers], seeds[:workers])  # start the workers
        return min(timed(lambda: evaluator.evaluate(population, seeds)) for _ in range(repeats))


def es_timings(generations: int, repeats: int) -> list[ESResult]:
    """Per case of :func:`es_cases`: a generation's mean wall time over ``generations``, then the
    best over ``repeats`` of evaluating the population by one worker in-process and by two
    worker processes."""
    results = []
    for env, max_steps in es_cases():
        log(f"ES-TD3 on {env.env_id}: generations, then 1 worker vs 2 worker processes ...")
        generation, steps = es_generation_seconds(env, max_steps, generations)
        one = population_evaluation_seconds(env, max_steps, "none", 1, repeats)
        two = population_evaluation_seconds(env, max_steps, "processes", 2, repeats)
        results.append(ESResult(env.env_id, steps, generation, one, two))
    return results
