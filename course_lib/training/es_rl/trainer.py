"""The evolution strategy's trainer: options, history, checkpoints and resume around :class:`ESTD3`.

:func:`train_es` (and :class:`ESTrainer` behind it) trains an
:class:`~course_lib.training.es_rl.algorithm.ESTD3` in place (an agent of
:func:`~course_lib.training.es_rl.algorithm.build_es_agent`): its ``learn`` is watched by a
:class:`GenerationMonitor`, the generation-by-generation kind of the training monitor that the
SB3 path uses (same stop and save criteria, stop condition, checkpoints and progress bar).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
from collections.abc import Callable

import gymnasium as gym
import numpy as np

from ..callbacks import RunMonitor
from ..checkpoints import (
    ES_CHECKPOINT_FILES,
    load_tree,
    prepare_run_dir,
    restore_agent,
    rng_state,
    save_agent_state,
    save_replay_buffer,
    save_tree,
    set_rng_state,
    unreadable,
    write_checkpoint,
)
from ..sb3_loop import SHORT_MODE_STEPS, resolve_short
from .algorithm import ESTD3, SearchState, step_budget
from .options import RETURNED_POLICIES, ESTrainingOptions
from .problem import acting_with, actor_vector, episode_seeds, improve_half, load_actor_vector, num_parameters
from .result import ESResult
from .runner import EnvMaker, make_env_fn

__all__ = ["ES_CHECKPOINT_FILES", "ESTrainer", "GenerationMonitor", "effective_options", "train_es"]


def effective_options(options: ESTrainingOptions, short: bool) -> ESTrainingOptions:
    """``options`` as a run uses them: in short mode at most two generations of short episodes
    (a few hundred env steps in all) and two epochs of TD3 updates each, with a checkpoint after
    each generation (so that a quick tour interrupted in its second generation resumes, as a long
    run does)."""
    if not short:
        return options
    o = options
    gens = min(o.max_generations, 2)
    per_episode = max(10, SHORT_MODE_STEPS // (gens * (o.population_size + 1) * o.evaluations_per_individual))
    return dataclasses.replace(
        o,
        max_generations=gens,
        max_steps_per_episode=min(o.max_steps_per_episode, per_episode),
        train_epochs=min(o.train_epochs, 2),
        checkpoint_frequency=1,
    )


def es_checkpoint_files(agent, search: SearchState, result: ESResult) -> dict:
    """What an ES checkpoint holds beside its marker: the agent (with the TD3 actor), the replay
    buffer, the history, and the search with the random generators (``es_search.npz``)."""
    names = ES_CHECKPOINT_FILES
    return {
        names["agent"]: lambda path: save_agent_state(agent, path),
        names["buffer"]: lambda path: save_replay_buffer(agent.replay_buffer, path),
        names["result"]: result.save,
        names["search"]: lambda path: save_tree(path, {"search": search.state_dict(), "rng": rng_state(agent)}),
    }


def es_checkpoint_state(agent, search: SearchState, options: ESTrainingOptions) -> dict:
    """What the marker ``es_state.json`` records: counters, the search's seed and the options."""
    return {
        "num_timesteps": int(agent.num_timesteps),
        "generation": int(search.generation),
        "seed": int(search.base_seed),
        "options": options.as_dict(),
    }


class GenerationMonitor(RunMonitor):
    """The training monitor of the evolution strategy: one unit is one generation.

    It records each generation of :class:`ESTD3`'s ``learn`` (``locals["record"]``) in the
    :class:`ESResult`, and then, as for episodes: save criterion, stop criterion and stop
    condition (asked about the policy training would return then), progress bar, one line per
    generation with ``verbose``, checkpoints.
    """

    unit = "generation"
    progress_desc = "evolution strategy"
    marker = ES_CHECKPOINT_FILES["state"]

    def __init__(
        self, options: ESTrainingOptions, result: ESResult, checkpoint_dir=None, stop_condition=None, saved_options=None
    ):
        super().__init__(
            options,
            result,
            checkpoint_dir=checkpoint_dir,
            progress_bar=options.progress_bar,
            max_units=options.max_generations,
            stop_condition=stop_condition,
            verbose=options.verbose,
        )
        self.saved_options = saved_options or options  # what the checkpoint records as the run's options
        self._asked_about = None

    def units_done(self) -> int:
        return self.result.num_generations

    def _on_step(self) -> bool:
        record = dict(self.locals["record"])
        r = self.result
        record["total_steps"] = r.total_steps + record["env_steps"]
        record["wall_time_s"] = self.wall_time()
        record = r.add_generation(record)
        self.model.logger.record("es/average_reward", record["average_reward"])
        r.wall_time_s = record["wall_time_s"]
        return self.end_of_unit()

    def _returned(self) -> np.ndarray:
        return self.model.search.policy_parameters(self.options.returned_policy)

    def ask_stop_condition(self) -> bool:
        """Asked about the policy training would return now (the TD3 actor's own parameters are
        put back afterwards): the best policy once (it changes only when a better actor turns
        up), the distribution mean every time."""
        if self.options.returned_policy == "BestPolicy":
            best = self.model.search.best_fitness
            if self._asked_about == best:
                return False
            self._asked_about = best
        with acting_with(self.model, self._returned()):
            return super().ask_stop_condition()

    def save_agent(self, path: pathlib.Path) -> None:
        with acting_with(self.model, self._returned()):
            self.model.save(path)

    def progress_postfix(self) -> dict:
        last = self.result.generations[-1]
        return {"best": f"{last['best_fitness']:.4g}", "avg": f"{last['average_reward']:.4g}"}

    def report_unit(self) -> None:
        if not self.verbose:
            return
        g = self.result.generations[-1]
        print(
            f"Generation {g['generation']:>4d}/{self.options.max_generations}: best {g['best_fitness']:10.4g}  "
            f"mean {g['mean_fitness']:10.4g}  elite {g['elite_mean_fitness']:10.4g}  "
            f"average {g['average_reward']:10.4g}  TD3 actor {g['rl_actor_fitness']:10.4g}  "
            f"std {g['mean_std']:.3g}  steps {g['total_steps']}",
            flush=True,
        )

    def checkpoint_files(self) -> dict:
        return es_checkpoint_files(self.model, self.model.search, self.result)

    def checkpoint_state(self) -> dict:
        return es_checkpoint_state(self.model, self.model.search, self.saved_options)


class ESTrainer:
    """Evolution-strategy training of an SB3 TD3 agent (see :mod:`course_lib.training.es_rl`).

    Parameters
    ----------
    agent : ESTD3
        Built by :func:`~course_lib.training.es_rl.algorithm.build_es_agent` (or as an
        :class:`~course_lib.training.es_rl.algorithm.ESTD3`); trained in place. Its actor is the
        template of every individual and its replay buffer is the shared buffer.
    env_fn : str, EnvMaker or callable
        A lesson's env factory (``lesson.env_maker(**kwargs)``, a
        :class:`~course_lib.envs.EnvMaker`: the env of its ``make_env(**kwargs)``), a gym env id
        (with ``env_kwargs``) or a zero-argument callable that makes the env; each evaluation
        worker builds its own. Must pickle for the parallel backends. For an id or an
        :class:`~course_lib.envs.EnvMaker` whose registered time limit is shorter than
        ``options.max_steps_per_episode`` (and whose keywords set none), the search's envs get
        that many steps (``max_episode_steps``), so actors can be scored over longer episodes than
        the registration's.
    options : ESTrainingOptions
    checkpoint_dir : path, optional
        Where checkpoints (agent, replay buffer, distribution, history) go every
        ``checkpoint_frequency`` generations and at the end; ``train(resume=True)`` continues.
    stop_condition : callable, optional
        See :func:`train_es`.
    short : bool, optional
        Short mode (see :func:`effective_options`); ``None`` reads ``COURSE_SHORT``.
    callbacks : sequence of SB3 callbacks
        Run beside the generation monitor (called once per generation).

    After :meth:`train`: ``mean`` / ``variance`` (the distribution), ``best_parameters`` /
    ``best_fitness``, ``rl_actor_parameters`` (the gradient-trained actor, which
    ``agent.actor`` no longer holds once the returned policy is loaded), ``search`` (the
    :class:`~course_lib.training.es_rl.algorithm.SearchState`) and ``result``.
    """

    def __init__(
        self,
        agent,
        env_fn,
        options: ESTrainingOptions | None = None,
        *,
        env_kwargs=None,
        checkpoint_dir=None,
        stop_condition=None,
        short: bool | None = None,
        callbacks=(),
    ):
        if not isinstance(agent, ESTD3):
            raise TypeError(
                f"The evolution strategy trains an ESTD3 (a TD3 or DDPG agent whose learn() runs generations), got "
                f"{type(agent).__name__}: build it with course_lib.training.build_es_agent(algorithm, env, config, seed), "
                f"or load a saved agent as one with course_lib.training.es_rl.ES_ALGORITHMS[algorithm].load(path)."
            )
        if agent.replay_buffer.n_envs != 1:
            raise ValueError("ESTrainer fills the replay buffer one transition at a time: build the agent on a single env.")
        options = ESTrainingOptions() if options is None else options
        if not isinstance(options, ESTrainingOptions):
            raise TypeError(f"options must be an ESTrainingOptions, got {type(options).__name__}.")
        if stop_condition is not None and not callable(stop_condition):
            raise TypeError("stop_condition must be a callable stop_condition(agent) -> (passed, report), or None.")
        self.agent = agent
        env_fn = make_env_fn(env_fn, env_kwargs)
        if isinstance(env_fn, EnvMaker):  # an env id or a lesson's env_maker(...): its registered time limit
            limit = gym.spec(env_fn.env_id).max_episode_steps
            if limit is not None and options.max_steps_per_episode > limit and "max_episode_steps" not in env_fn.kwargs:
                env_fn = EnvMaker(env_fn.env_id, {"max_episode_steps": options.max_steps_per_episode, **env_fn.kwargs})
        self.env_fn = env_fn
        self.options = options
        self.checkpoint_dir = pathlib.Path(checkpoint_dir) if checkpoint_dir else None
        self.stop_condition = stop_condition
        self.short = resolve_short(short)
        self.callbacks = list(callbacks)
        self.num_parameters = num_parameters(agent.actor)
        self.search: SearchState | None = None
        self.rl_actor_parameters: np.ndarray | None = None
        self.result: ESResult | None = None

    # ------------------------------------------------------------------ the search's state
    def _started(self) -> SearchState:
        if self.search is None:
            raise RuntimeError("Nothing trained yet: call train() or initialise() first.")
        return self.search

    @property
    def mean(self) -> np.ndarray | None:
        return None if self.search is None else self.search.cem.mean

    @property
    def variance(self) -> np.ndarray | None:
        return None if self.search is None else self.search.cem.variance

    @property
    def damping(self) -> float:
        return self._started().cem.damping

    @property
    def best_parameters(self) -> np.ndarray | None:
        return None if self.search is None else self.search.best_parameters

    @property
    def best_fitness(self) -> float:
        return -math.inf if self.search is None else self.search.best_fitness

    @property
    def generation(self) -> int:
        return 0 if self.search is None else self.search.generation

    @property
    def base_seed(self) -> int:
        return self._started().base_seed

    @property
    def rng(self) -> np.random.Generator:
        return self._started().rng

    # ------------------------------------------------------------------ actor <-> vectors
    def actor_vector(self) -> np.ndarray:
        """The TD3 actor's parameters as one float32 vector."""
        return actor_vector(self.agent)

    def load_actor_vector(self, vector) -> None:
        """Write a parameter vector into ``agent.actor`` (what ``agent.predict`` uses)."""
        load_actor_vector(self.agent, vector)

    def policy_parameters(self, which: str) -> np.ndarray:
        """Parameters of ``"BestPolicy"``, ``"MeanPolicy"`` (float32) or ``"RLActor"``."""
        if which == "RLActor":
            return self.rl_actor_parameters.copy() if self.rl_actor_parameters is not None else self.actor_vector()
        from ..options import choice

        return self._started().policy_parameters(choice(which, RETURNED_POLICIES, "returned_policy"))

    # ------------------------------------------------------------------ state
    def effective_options(self) -> ESTrainingOptions:
        return effective_options(self.options, self.short)

    def initialise(self, opts: ESTrainingOptions | None = None) -> None:
        """Start afresh: seed, distribution at the TD3 actor's parameters, empty history."""
        opts = opts or self.effective_options()
        self.search = SearchState.start(self.agent, opts)
        self.rl_actor_parameters = None
        self.result = ESResult(window=opts.score_averaging_window_length, options=self.options.as_dict())
        self.result.info.update(num_parameters=self.num_parameters, elite_size=opts.elite_size, seed=self.search.base_seed)

    def sample_population(self, n: int | None = None) -> np.ndarray:
        """``n`` (default ``population_size``) actors from the current distribution, float32."""
        search = self._started()
        return search.cem.ask(self.options.population_size if n is None else n, search.rng)

    def improve_half(self, population: np.ndarray, steps: int) -> np.ndarray:
        """CEM-RL's step on the first half of ``population`` (see
        :func:`~course_lib.training.es_rl.problem.improve_half`)."""
        return improve_half(self.agent, population, steps)

    def episode_seeds(self, generation: int, n: int, episodes: int) -> np.ndarray:
        """Reset seeds of generation ``generation``: row ``i`` for individual ``i``, one per
        episode (the same row for all with ``common_resets``)."""
        return episode_seeds(self.base_seed, generation, n, episodes, self.options.common_resets)

    # ------------------------------------------------------------------ training
    def train(self, resume: bool = False, overwrite: bool = False, expect_seed: int | None = None) -> ESResult:
        """Run generations until the stop criterion or ``max_generations``; return the history.

        ``resume=True`` continues from the checkpoint in ``checkpoint_dir`` (distribution, RNG
        states, agent, replay buffer, history) up to ``max_generations``, exactly as the
        uninterrupted run would have; a checkpoint with a file missing or changed is refused
        (:class:`~course_lib.training.checkpoints.CheckpointError`). A new run refuses a
        ``checkpoint_dir`` that holds a run unless ``overwrite=True``, which deletes that run's
        files; the folder is checked for writing before training starts. ``expect_seed``: a
        checkpoint of another seed is refused (the CLI's ``--seed`` with ``--resume``).
        """
        opts = self.effective_options()
        if self.checkpoint_dir is not None:
            prepare_run_dir(self.checkpoint_dir, ES_CHECKPOINT_FILES["state"], resume, overwrite, seed=expect_seed)
        elif resume:
            raise ValueError("resume=True needs the checkpoint_dir to resume from.")
        if resume:
            self._load_checkpoint(opts)
            self.result.window = opts.score_averaging_window_length
            stopped = self.result.stopped_on_criterion(opts.stop_training_criteria, self.stop_condition is not None)
            if stopped or self.search.generation >= opts.max_generations:
                self._finish(opts)
                return self.result
            self.result.clear_stop()
        else:
            self.initialise(opts)
        self.result.info["short_mode"] = self.short
        remaining = max(1, step_budget(opts) - (self.agent.num_timesteps if resume else 0))
        monitor = GenerationMonitor(opts, self.result, self.checkpoint_dir, self.stop_condition, saved_options=self.options)
        self.agent.set_search(opts, self.env_fn, self.search)
        self.agent.learn(total_timesteps=remaining, callback=[monitor, *self.callbacks], reset_num_timesteps=not resume)
        self._finish(opts)
        return self.result

    def _finish(self, opts: ESTrainingOptions) -> None:
        """Keep the TD3 actor's parameters, then load the returned policy into ``agent.actor``."""
        self.rl_actor_parameters = self.actor_vector()
        self.load_actor_vector(self.search.policy_parameters(opts.returned_policy))
        self.agent.policy.set_training_mode(False)
        self.result.returned_policy = opts.returned_policy

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self) -> pathlib.Path:
        """Agent (with the agent's actor as it is now), replay buffer, distribution, RNG states
        and history."""
        if self.checkpoint_dir is None:
            raise ValueError("No checkpoint_dir was given.")
        search = self._started()
        files = es_checkpoint_files(self.agent, search, self.result)
        state = es_checkpoint_state(self.agent, search, self.options)
        return write_checkpoint(self.checkpoint_dir, files, ES_CHECKPOINT_FILES["state"], state)

    def _load_checkpoint(self, opts: ESTrainingOptions) -> None:
        """Restore from the checkpoint that :meth:`train` checked (:func:`prepare_run_dir`)."""
        d = self.checkpoint_dir
        files = {k: d / v for k, v in ES_CHECKPOINT_FILES.items()}
        try:
            saved = load_tree(files["search"])
            result = ESResult.load(files["result"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise unreadable(d, exc) from exc
        restore_agent(self.agent, files["agent"], files["buffer"])
        try:
            self.search = SearchState.from_state_dict(saved["search"], self.agent, opts)
            set_rng_state(self.agent, saved["rng"])
        except (KeyError, ValueError, TypeError) as exc:
            raise unreadable(d, exc) from exc
        self.rl_actor_parameters = None
        self.result = result


def train_es(
    agent,
    env_fn: str | Callable,
    options: ESTrainingOptions | None = None,
    *,
    env_kwargs: dict | None = None,
    checkpoint_dir=None,
    resume: bool = False,
    overwrite: bool = False,
    expect_seed: int | None = None,
    stop_condition=None,
    short: bool | None = None,
    callbacks=(),
) -> ESResult:
    """Train ``agent`` (an :class:`~course_lib.training.es_rl.algorithm.ESTD3`, from
    :func:`~course_lib.training.es_rl.algorithm.build_es_agent`) with the evolution strategy; see
    :class:`ESTrainer`.

    ``stop_condition(agent) -> (bool, report)``, if given, is asked each time the stop criterion
    is met, with ``agent.actor`` holding the policy that would be returned: training stops only
    if it says True. Its answers are kept in ``result.info["stop_checks"]``.

    Returns the :class:`ESResult`; ``agent.actor`` then holds ``options.returned_policy``.
    In short mode (``short=True``; ``None``, the default, reads ``COURSE_SHORT``) at most two
    generations of short episodes run (a few hundred env steps in all).
    """
    trainer = ESTrainer(
        agent,
        env_fn,
        options,
        env_kwargs=env_kwargs,
        checkpoint_dir=checkpoint_dir,
        stop_condition=stop_condition,
        short=short,
        callbacks=callbacks,
    )
    return trainer.train(resume=resume, overwrite=overwrite, expect_seed=expect_seed)
