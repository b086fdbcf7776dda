"""ES-TD3 as an SB3 algorithm: :class:`ESTD3`, a TD3 whose ``learn()`` runs generations.

As in CEM-RL's SB3 implementation (``class CEMRL(TD3)`` overriding ``learn``), SB3 keeps what it
owns: ``learn`` starts with SB3's ``_setup_learn`` (logger, counters, callbacks), counts every
evaluation step in ``num_timesteps``, fills the agent's own replay buffer and trains with
TD3's own ``train``; callbacks see each generation through ``on_rollout_start`` and ``on_step``
(the generation's record is ``locals["record"]``). Where the search stands (the distribution,
its random generator, the best actor) is a :class:`SearchState`, kept apart from the networks.
The private SB3 names this needs are used through :mod:`course_lib.training.sb3_internals`.

An agent that the evolution strategy trains is built as one, as any SB3 algorithm is:
:class:`CourseESTD3` and :class:`CourseESDDPG` are ESTD3 on top of the course's TD3 and DDPG
(their separate learning rates and gradient threshold), and :func:`build_es_agent` builds them
from a config as :func:`course_lib.agents.build_agent` builds the others;
:func:`~course_lib.training.es_rl.train_es` trains such an agent in place.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np
from stable_baselines3 import TD3

from ...agents.algorithms import CourseDDPG, CourseTD3
from ..sb3_internals import count_episodes, excluded_save_params, setup_learn, update_progress_remaining
from .cem import DiagonalCEM
from .options import RETURNED_POLICIES, ESTrainingOptions
from .problem import actor_vector, episode_seeds, improve_half, initial_variance, store_transitions
from .workers import InProcessEvaluator, make_env_fn, make_evaluator

__all__ = ["ES_ALGORITHMS", "CourseESDDPG", "CourseESTD3", "ESTD3", "SearchState", "build_es_agent", "step_budget"]


def step_budget(options: ESTrainingOptions) -> int:
    """Environment steps that ``max_generations`` generations take at most."""
    o = options
    return o.max_generations * (o.population_size + 1) * o.evaluations_per_individual * o.max_steps_per_episode


@dataclass
class SearchState:
    """Where the evolution strategy stands: the distribution (``cem``), the generator it samples
    from (``rng``, from ``base_seed``), the generations run and the fittest actor so far."""

    base_seed: int
    rng: np.random.Generator
    cem: DiagonalCEM
    generation: int = 0
    best_parameters: np.ndarray | None = None
    best_fitness: float = -math.inf
    #: The next generation's population when it was asked ahead (:meth:`ask_ahead`), with the
    #: generator's state from before it was drawn; ``None`` otherwise.
    ahead: tuple[np.ndarray, dict] | None = None

    def ask(self, n: int) -> np.ndarray:
        """This generation's ``n`` actors: the ones asked ahead, else drawn now."""
        if self.ahead is not None:
            population, self.ahead = self.ahead[0], None
            return population
        return self.cem.ask(n, self.rng)

    def ask_ahead(self, n: int) -> np.ndarray:
        """Draw the next generation's ``n`` actors now (the distribution is final once told; the
        TD3 update that follows does not touch it), keeping them for :meth:`ask`."""
        before = copy.deepcopy(self.rng.bit_generator.state)
        self.ahead = (self.cem.ask(n, self.rng), before)
        return self.ahead[0]

    def forget_ahead(self) -> None:
        """Put the generator back to before the actors asked ahead, and drop them."""
        if self.ahead is not None:
            self.rng.bit_generator.state = self.ahead[1]
            self.ahead = None

    @classmethod
    def start(cls, agent, options: ESTrainingOptions) -> SearchState:
        """A fresh search around ``agent``'s actor; seeds the agent (``agent.set_random_seed``)."""
        seed = options.seed if options.seed is not None else getattr(agent, "seed", None)
        if seed is None:
            seed = int(np.random.SeedSequence().entropy % 2**32)
        seed = int(seed)
        # Seed python/numpy/torch (SB3's replay sampling and target noise), as SB3 does at construction.
        agent.set_random_seed(seed)
        rng = np.random.default_rng(np.random.SeedSequence([seed, 1]))
        mean = actor_vector(agent).astype(np.float64)
        variance = initial_variance(agent.actor, options.initial_standard_deviation, options.initial_standard_deviation_bias)
        cem = DiagonalCEM(
            mean,
            variance,
            options.elite_size,
            options.population_update_method,
            options.damping,
            options.damping_limit,
            options.damping_decay,
        )
        return cls(seed, rng, cem, 0, mean.astype(np.float32), -math.inf)

    def policy_parameters(self, which: str) -> np.ndarray:
        """The parameters of ``"BestPolicy"`` or ``"MeanPolicy"`` (float32)."""
        if which not in RETURNED_POLICIES:
            raise ValueError(f"which must be one of {RETURNED_POLICIES}, got {which!r}.")
        return self.best_parameters.copy() if which == "BestPolicy" else self.cem.mean.astype(np.float32)

    # ------------------------------------------------------------------ checkpoints
    def state_dict(self) -> dict:
        """Where the search stands after its last generation: actors asked ahead are not kept
        (the generator's state is the one from before them, so a resumed search draws them again)."""
        return {
            "base_seed": self.base_seed,
            "rng": self.ahead[1] if self.ahead is not None else self.rng.bit_generator.state,
            "cem": self.cem.state_dict(),
            "generation": self.generation,
            "best_parameters": self.best_parameters,
            "best_fitness": self.best_fitness,
        }

    @classmethod
    def from_state_dict(cls, state: dict, agent, options: ESTrainingOptions) -> SearchState:
        """The search saved by :meth:`state_dict`."""
        cem_state = state["cem"]
        mean = np.asarray(cem_state["mean"], dtype=np.float64)
        cem = DiagonalCEM(
            mean,
            np.asarray(cem_state["variance"], dtype=np.float64),
            options.elite_size,
            options.population_update_method,
            float(cem_state["damping"]),
            options.damping_limit,
            options.damping_decay,
        )
        n = int(sum(p.numel() for p in agent.actor.parameters()))
        if cem.dimension != n:
            raise ValueError(f"The saved search is over {cem.dimension} parameters; this agent's actor has {n}.")
        rng = np.random.default_rng()
        rng.bit_generator.state = state["rng"]
        best = np.asarray(state["best_parameters"], dtype=np.float32)
        return cls(int(state["base_seed"]), rng, cem, int(state["generation"]), best, float(state["best_fitness"]))


#: What an ESTD3 adds to a TD3's attributes (none of it goes into ``save``'s zip).
_ES_ATTRIBUTES = ("es_options", "env_fn", "search", "_pending", "_local")


class ESTD3(TD3):
    """TD3 trained by the evolution strategy (ES-RL, after CEM-RL); see :mod:`course_lib.training.es_rl`.

    Parameters
    ----------
    policy, env, **kwargs
        As for SB3's ``TD3``.
    es_options : ESTrainingOptions
        The generations' options (``max_generations`` bounds ``learn``).
    env_fn : str or callable
        A gym env id or a zero-argument callable that makes the env; each evaluation worker
        builds its own.

    ``learn()`` continues the search in ``search`` (a :class:`SearchState`), starting one
    (:meth:`start_search`) when there is none; :meth:`set_search` gives it other options, env
    factory or search between calls. ``agent.save`` saves the TD3 agent alone (a zip that
    ``TD3.load`` reads); the search goes into the evolution strategy's checkpoints.
    """

    def __init__(self, policy, env, *, es_options: ESTrainingOptions | None = None, env_fn=None, **kwargs):
        super().__init__(policy, env, **kwargs)
        self.set_search(es_options, env_fn, None)

    def set_search(self, es_options: ESTrainingOptions | None, env_fn=None, search: SearchState | None = None) -> None:
        """The options (``None``: the defaults), the env factory (a gym env id or a callable) and
        the search (``None``: a fresh one at the next ``learn``) that ``learn`` runs with."""
        es_options = ESTrainingOptions() if es_options is None else es_options
        if not isinstance(es_options, ESTrainingOptions):
            raise TypeError(f"es_options must be an ESTrainingOptions, got {type(es_options).__name__}.")
        self.es_options = es_options
        self.env_fn = make_env_fn(env_fn) if env_fn is not None else None
        self.search = search
        self._pending = None  # the evaluation of the next generation's actors, when sent out ahead
        self._local = None  # in learn(): the evaluator of this process, for the TD3 actor's episodes

    def _excluded_save_params(self) -> list[str]:  # SB3's hook for what save() leaves out
        return excluded_save_params(ESTD3, self, _ES_ATTRIBUTES)

    def start_search(self) -> SearchState:
        """Start the search afresh around the actor's parameters (and seed the agent)."""
        self.search = SearchState.start(self, self.es_options)
        return self.search

    # ------------------------------------------------------------------ the loop
    def learn(
        self,
        total_timesteps: int | None = None,
        callback=None,
        log_interval: int | None = None,
        tb_log_name: str = "ES-TD3",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> ESTD3:
        """Run generations until ``es_options.max_generations``, ``total_timesteps`` environment
        steps (default: what the remaining generations take at most) or a callback's ``on_step``
        returning False. ``log_interval`` is not used: the logger is written once a generation."""
        opts = self.es_options
        if self.env_fn is None:
            raise ValueError("ESTD3 needs env_fn (a gym env id or a callable that makes the env) to evaluate actors.")
        if self.search is None:
            self.start_search()
        if self.env is None:
            self.set_env(self.env_fn())
        if total_timesteps is None:
            total_timesteps = max(1, step_budget(opts) - (0 if reset_num_timesteps else self.num_timesteps))
        total_timesteps, callback = setup_learn(self, total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar)
        callback.on_training_start(locals(), globals())
        evaluator = make_evaluator(
            opts.parallel_backend,
            self.env_fn,
            self.actor,
            opts.max_steps_per_episode,
            opts.num_workers,
            opts.mp_context,
            n_tasks=opts.population_size + 1,
            address=opts.ray_address,
        )
        try:
            with evaluator:  # closed on leaving; on an error or Ctrl-C its queued work is dropped
                # the TD3 actor's episodes run here while the workers evaluate the population
                self._local = evaluator
                if evaluator.backend != "none":
                    self._local = InProcessEvaluator(self.env_fn, self.actor, opts.max_steps_per_episode)
                while self.search.generation < opts.max_generations and self.num_timesteps < total_timesteps:
                    callback.on_rollout_start()
                    record = self.run_generation(evaluator)  # noqa: F841  (callbacks read it from locals)
                    callback.update_locals(locals())
                    go_on = callback.on_step()
                    self.logger.dump(step=self.num_timesteps)
                    if not go_on:
                        break
                if self._pending is not None:  # the next generation was sent out, and will not run here
                    evaluator.close(abort=True)
        finally:
            self._pending = None
            self.search.forget_ahead()  # a later learn() draws those actors again, as a straight run would
            if self._local not in (None, evaluator):
                self._local.close()
            self._local = None
        callback.on_training_end()
        return self

    def run_generation(self, evaluator) -> dict:
        """One generation: sample, evaluate (filling the buffer), update the distribution from
        the elite, train the TD3 agent; returns the generation's record (and logs ``es/*``)."""
        search, opts = self.search, self.es_options
        P = opts.population_size
        seeds = self._seeds(search.generation)
        population = search.ask(P)  # the actors asked ahead, if they were
        if self._pending is not None:  # those were sent out while the TD3 agent trained
            sent, self._pending = self._pending, None
        else:
            if opts.population_actor_steps:
                population = improve_half(self, population, opts.population_actor_steps)
            sent = evaluator.submit(population, seeds[:P])
        rl_actor = actor_vector(self)[None]
        rl_results = self._local.evaluate(rl_actor, seeds[P:])  # here, while the workers run
        results = sent.get() + rl_results
        candidates = np.vstack([population, rl_actor])
        fitness = np.array([np.mean(r) for r, _ in results], dtype=np.float64)
        steps, episodes = store_transitions(self, results)
        self.num_timesteps += steps
        count_episodes(self, episodes)

        pool = len(candidates) if opts.inject_rl_actor else P
        order = search.cem.tell(candidates[:pool], fitness[:pool])
        best = int(np.argmax(fitness[:pool]))
        if fitness[best] > search.best_fitness:
            search.best_fitness = float(fitness[best])
            search.best_parameters = candidates[best].copy()

        if self._ahead_possible(evaluator) and search.generation + 1 < opts.max_generations:
            # the next generation's actors do not depend on the TD3 update: the workers evaluate
            # them while this process trains (the TD3 actor joins them afterwards)
            self._pending = evaluator.submit(search.ask_ahead(P), self._seeds(search.generation + 1)[:P])
        grad_steps, critic_loss, actor_loss = self._train_on_buffer(steps)
        search.generation += 1
        record = {
            "generation": search.generation,
            "best_fitness": float(fitness[best]),
            "mean_fitness": float(fitness[:P].mean()),
            "elite_mean_fitness": float(fitness[order].mean()),
            "rl_actor_fitness": float(fitness[P]),
            "rl_actor_in_elite": bool(opts.inject_rl_actor and P in order),
            "mean_std": float(search.cem.std.mean()),
            "damping": float(search.cem.last_damping),
            "critic_loss": critic_loss,
            "actor_loss": actor_loss,
            "gradient_steps": int(grad_steps),
            "env_steps": int(steps),
            "fitness": [float(f) for f in fitness],
        }
        for key in ("best_fitness", "mean_fitness", "elite_mean_fitness", "rl_actor_fitness", "mean_std"):
            self.logger.record(f"es/{key}", record[key])
        self.logger.record("es/generation", record["generation"])
        return record

    def _seeds(self, generation: int) -> np.ndarray:
        """The reset seeds of ``generation``: a row per actor, the TD3 actor's last."""
        opts = self.es_options
        n = opts.population_size + 1
        return episode_seeds(self.search.base_seed, generation, n, opts.evaluations_per_individual, opts.common_resets)

    def _ahead_possible(self, evaluator) -> bool:
        """Can the next generation be evaluated during this one's TD3 update? Where the
        evaluator has workers of its own, and no sampled actor learns from the critic first
        (``population_actor_steps``)."""
        return evaluator.backend != "none" and not self.es_options.population_actor_steps

    def _train_on_buffer(self, new_steps: int) -> tuple[int, float, float]:
        """TD3's own update (critics, delayed actor, targets) for ``train_epochs`` epochs on the
        shared buffer; returns ``(gradient steps, critic loss, actor loss)``."""
        opts = self.es_options
        batch = int(self.batch_size)
        if opts.train_epochs == 0 or self.replay_buffer.size() < max(batch, int(self.learning_starts)):
            return 0, math.nan, math.nan
        per_epoch = opts.gradient_steps_per_epoch or max(1, math.ceil(new_steps / batch))
        n = opts.train_epochs * per_epoch
        update_progress_remaining(self)  # the learning-rate schedule
        self.train(gradient_steps=n, batch_size=batch)
        self.policy.set_training_mode(False)
        values = self.logger.name_to_value
        critic = float(values["train/critic_loss"]) if "train/critic_loss" in values else math.nan
        actor = float(values["train/actor_loss"]) if "train/actor_loss" in values else math.nan
        return n, critic, actor


class CourseESTD3(ESTD3, CourseTD3):
    """ESTD3 on the course's TD3 (:class:`~course_lib.agents.algorithms.CourseTD3`: separate actor
    and critic learning rates, the gradient threshold): the biped's agent."""


class CourseESDDPG(ESTD3, CourseDDPG):
    """ESTD3 on the course's DDPG (:class:`~course_lib.agents.algorithms.CourseDDPG`): one critic,
    no target smoothing, the actor updated every step; the quadruped's evolution-strategy stage."""


#: The agent that the evolution strategy trains, for each algorithm of ``configs/<algorithm>.yaml``.
ES_ALGORITHMS = {"td3": CourseESTD3, "ddpg": CourseESDDPG}


def build_es_agent(algorithm: str, env, config: dict | None = None, seed: int | None = 0, **kwargs):
    """:func:`course_lib.agents.build_agent`'s agent (same config, same networks, same random
    draws) as the evolution strategy's: a :class:`CourseESTD3` for ``"td3"`` and ``"es_td3"``, a
    :class:`CourseESDDPG` for ``"ddpg"``. Without ``config``, the env's block of
    ``configs/<algorithm>.yaml`` (``es_td3.yaml`` for ``"es_td3"``). ``kwargs`` go to ``build_agent``."""
    from ...agents.builders import agent_algorithm, build_agent, load_config

    name = agent_algorithm(str(algorithm))
    if name not in ES_ALGORITHMS:
        raise ValueError(
            f"The evolution strategy trains a TD3 or DDPG agent; choose one of {sorted(ES_ALGORITHMS)}, got {algorithm!r}."
        )
    if config is None and name != str(algorithm).lower():  # "es_td3": its own config file
        if env.spec is None:
            raise ValueError("Pass config=... or an env made with gym.make, whose spec id names its config.")
        config = load_config(str(algorithm), env.spec.id)
    return build_agent(name, env, config=config, seed=seed, algorithm_class=ES_ALGORITHMS[name], **kwargs)
