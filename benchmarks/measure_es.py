"""3. ES-TD3 (:func:`es_timings`, an :class:`ESResult` per case of :func:`es_cases`: every
lesson with a stage trained by the ES loop, on its own env with that stage's config, and
Pendulum, the ES config's quick demonstration): a generation's mean wall time, and evaluating a
population by one in-process worker and by two worker processes.

Import it through :mod:`measure`, which first removes short mode (``COURSE_SHORT``) from the environment.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from measure_budgets import SEED, log, timed

from course_lib.agents.builders import agent_algorithm, load_config
from course_lib.envs import EnvMaker
from course_lib.lessons import LESSONS
from course_lib.lessons.recipe import stage_config, trained_by_es


@dataclass(frozen=True)
class ESCase:
    """What one ES timing runs: the env (what the stage's workers get), the agent's algorithm
    (``"td3"`` or ``"ddpg"``), the config block it is built and searched with, and the steps of
    an episode."""

    env: EnvMaker
    algorithm: str
    config: dict
    max_steps: int


#: The ES config's demonstration env beside the lessons.
DEMONSTRATION = ESCase(EnvMaker("Pendulum-v1", {}), "td3", load_config("es_td3", "Pendulum-v1"), 200)


def es_cases() -> list[ESCase]:
    """The first stage of each lesson's recipe that the ES loop trains (the biped's from scratch,
    the quadruped's warm start): its env as the stage makes it (``lesson.env_maker``, with the
    original's reward where the stage trains on it), its config (:func:`stage_config`), episodes
    of up to the registration's time limit; then :data:`DEMONSTRATION`."""
    cases = []
    for lesson in LESSONS.values():
        stage = next((s for s in lesson.recipe if trained_by_es(lesson, s)), None)
        if stage is None:
            continue
        reward = dict(lesson.original_reward) if stage.original_reward else {}
        algorithm = agent_algorithm(lesson.algorithm)
        cases.append(ESCase(lesson.env_maker(**reward), algorithm, stage_config(lesson, stage), int(lesson.max_episode_steps)))
    return [*cases, DEMONSTRATION]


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


def es_generation_seconds(case: ESCase, generations: int) -> tuple[float, int]:
    """Mean wall time of one generation of ``case`` (population 25, one train epoch, in-process)."""
    from course_lib.training.es_rl import ESTrainingOptions, build_es_agent, train_es

    agent = build_es_agent(case.algorithm, case.env(), config=case.config, seed=SEED)
    es = {**case.config["es"], "population_size": 25, "max_generations": generations, "max_steps_per_episode": case.max_steps}
    es.update(train_epochs=1, parallel_backend="none", progress_bar=False, verbose=0)
    es.update(stop_training_criteria="None", seed=SEED)
    result = train_es(agent, case.env, ESTrainingOptions.from_dict(es))
    return result.wall_time_s / generations, result.total_steps // generations


def population_evaluation_seconds(case: ESCase, backend: str, workers: int, repeats: int) -> float:
    """Best wall time of evaluating 25 actors (the initial distribution) with a warm evaluator."""
    from torch.nn.utils import parameters_to_vector

    from course_lib.training.es_rl import build_es_agent
    from course_lib.training.es_rl.workers import make_evaluator

    actor = build_es_agent(case.algorithm, case.env(), config=case.config, seed=SEED).actor
    mean = parameters_to_vector(actor.parameters()).detach().numpy()
    rng = np.random.default_rng(SEED)
    population = mean + 0.25 * rng.standard_normal((25, mean.size))
    seeds = [[1000 + i] for i in range(25)]
    with make_evaluator(backend, case.env, actor, case.max_steps, num_workers=workers) as evaluator:
        evaluator.evaluate(population[:workers], seeds[:workers])  # start the workers
        return min(timed(lambda: evaluator.evaluate(population, seeds)) for _ in range(repeats))


def es_timings(generations: int, repeats: int) -> list[ESResult]:
    """Per case of :func:`es_cases`: a generation's mean wall time over ``generations``, then the
    best over ``repeats`` of evaluating the population by one worker in-process and by two
    worker processes."""
    results = []
    for case in es_cases():
        log(f"ES-TD3 on {case.env.env_id}: generations, then 1 worker vs 2 worker processes ...")
        generation, steps = es_generation_seconds(case, generations)
        one = population_evaluation_seconds(case, "none", 1, repeats)
        two = population_evaluation_seconds(case, "processes", 2, repeats)
        results.append(ESResult(case.env.env_id, steps, generation, one, two))
    return results
