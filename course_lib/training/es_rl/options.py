"""The evolution strategy's training options: the common vocabulary, extended."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from ..options import CommonOptions, choice, integer, real
from .cem import UPDATE_METHODS, elite_size
from .workers import BACKENDS

__all__ = ["ES_CRITERIA", "RETURNED_POLICIES", "ESTrainingOptions"]

#: ``GenerationReward``: the generation's best fitness; ``AverageReward``: its moving average over
#: ``score_averaging_window_length`` generations. Met when the value is >= the stop value.
ES_CRITERIA = ("None", "GenerationReward", "AverageReward")
RETURNED_POLICIES = ("BestPolicy", "MeanPolicy")


@dataclass(kw_only=True)
class ESTrainingOptions(CommonOptions):
    """The original's evolution-strategy training options, in Python style.

    The options of :class:`~course_lib.training.options.CommonOptions` count generations here:
    ``stop_training_criteria`` and ``save_agent_criteria`` take :data:`ES_CRITERIA`,
    ``score_averaging_window_length`` and ``checkpoint_frequency`` are in generations, and a
    saved agent (``Agent<generation>.zip``) acts with the policy training would return then.

    Attributes
    ----------
    population_size : int
        Actors sampled per generation (the TD3 actor is evaluated beside them).
    percentage_elite_size : int
        Percentage (1-100) of ``population_size`` that survives as the elite (at least one).
    max_generations : int
    max_steps_per_episode : int
        Steps at most in one evaluation episode (the env's own time limit still applies).
    train_epochs : int
        Gradient epochs of the TD3 agent per generation (0: pure CEM, the TD3 agent only acts).
    evaluations_per_individual : int
        Greedy episodes per actor; its fitness is their mean return.
    common_resets : bool
        Every actor of a generation is scored on the same resets (common random numbers: the
        actors are ranked by what they do, not by the luck of their starting states). Off (the
        original's loop, the default): each actor gets resets of its own.
    population_update_method : {"WeightedMixing", "UniformMixing"}
    initial_standard_deviation, initial_standard_deviation_bias : float
        Initial standard deviation of the weights and of the biases.
    stop_training_criteria : {"None", "GenerationReward", "AverageReward"}
    stop_training_value : float
    score_averaging_window_length : int
        Generations in the moving average of the generation reward.
    returned_policy : {"BestPolicy", "MeanPolicy"}
    inject_rl_actor : bool
        Let the TD3 actor compete for the elite (and for ``BestPolicy``). Off: it still
        evaluates and fills the buffer, but the distribution only learns from its own samples.
    gradient_steps_per_epoch : int, optional
        Mini-batches per epoch; by default ``ceil(new transitions / batch size)``.
    population_actor_steps : int
        The CEM-RL paper's variant: before a generation is evaluated, the first half of the
        sampled actors each take this many gradient steps on the shared critic (TD3's actor loss,
        a fresh Adam optimiser at the agent's actor learning rate), and enter the evaluation and
        the distribution update as improved. 0 (the default): the original's loop, in which only
        the one TD3 actor beside the population learns by gradient.
    damping, damping_limit, damping_decay : float
        The variance floor: ``damping`` at first, decaying towards ``damping_limit`` by
        ``damping = decay * damping + (1 - decay) * limit`` after each update.
    parallel_backend : {"none", "processes", "ray"}
        Where the population is evaluated (see :mod:`course_lib.training.es_rl.workers`).
    num_workers : int, optional
        Worker processes / Ray actors, at most the number of actors (default: the CPU count less
        the one the training process keeps for the TD3 update, which overlaps the evaluation, and
        at least one; Ray actors: the CPU count).
    mp_context : {"spawn", "forkserver"}
        Start method of the ``"processes"`` backend.
    ray_address : str, optional
        The Ray cluster that the ``"ray"`` backend joins: ``"<head-ip>:6379"`` (what
        ``ray start --head`` prints), ``"auto"`` (the cluster ``ray start`` started on this
        machine) or ``"local"`` (a local runtime). ``None`` (the default): the ``RAY_ADDRESS``
        environment variable, else a local runtime with ``num_workers`` CPUs. Only with
        ``parallel_backend="ray"``.
    seed : int, optional
        Seeds the sampling, the evaluation episodes' resets and (through
        ``agent.set_random_seed``) the TD3 updates. ``None``: the agent's own ``seed``, if any.
    verbose : int
        1 prints one line per generation (the original's command-line display).
    progress_bar : bool
    checkpoint_frequency : int
        Generations between checkpoints when a checkpoint directory is given.

    ``from_dict`` also takes the original's names (``PopulationSize``, ``MaxGeneration(s)``, a
    nested ``PopulationUpdateOptions`` with ``UpdateMethod``..., ``UseParallel`` as
    ``parallel_backend="processes"``).
    """

    CRITERIA: ClassVar[tuple[str, ...]] = ES_CRITERIA
    ALIASES: ClassVar[dict[str, str]] = {  # the original's names that do not map to ours by CamelCase -> snake_case
        "max_generation": "max_generations",
        "update_method": "population_update_method",
    }
    WHAT: ClassVar[str] = "evolution-strategy options"

    max_steps_per_episode: int = 400
    stop_training_criteria: str = "None"
    stop_training_value: float = math.inf
    population_size: int = 25
    percentage_elite_size: int = 50
    max_generations: int = 100
    train_epochs: int = 10
    evaluations_per_individual: int = 1
    common_resets: bool = False
    population_update_method: str = "WeightedMixing"
    initial_standard_deviation: float = 0.25
    initial_standard_deviation_bias: float = 0.25
    returned_policy: str = "BestPolicy"
    inject_rl_actor: bool = True
    gradient_steps_per_epoch: int | None = None
    population_actor_steps: int = 0
    damping: float = 1e-3
    damping_limit: float = 1e-5
    damping_decay: float = 0.95
    parallel_backend: str = "none"
    num_workers: int | None = None
    mp_context: str = "spawn"
    ray_address: str | None = None
    seed: int | None = None
    verbose: int = 0
    progress_bar: bool = False

    def __post_init__(self):
        super().__post_init__()
        w = self._where
        for name in ("population_size", "max_generations", "evaluations_per_individual"):
            setattr(self, name, integer(getattr(self, name), w(name), minimum=1))
        for name in ("train_epochs", "verbose", "population_actor_steps"):
            setattr(self, name, integer(getattr(self, name), w(name), minimum=0))
        self.percentage_elite_size = integer(self.percentage_elite_size, w("percentage_elite_size"))
        if not 1 <= self.percentage_elite_size <= 100:
            raise ValueError(f"{w('percentage_elite_size')} must be in 1..100, got {self.percentage_elite_size}.")
        for name in ("num_workers", "gradient_steps_per_epoch"):
            if getattr(self, name) is not None:
                setattr(self, name, integer(getattr(self, name), w(name) + " (or None)", minimum=1))
        if self.seed is not None:
            self.seed = integer(self.seed, w("seed") + " (or None)", minimum=0)
            if self.seed >= 2**32:
                raise ValueError(f"{w('seed')} must be an integer in [0, 2**32) or None, got {self.seed!r}.")
        self.population_update_method = choice(self.population_update_method, UPDATE_METHODS, w("population_update_method"))
        self.returned_policy = choice(self.returned_policy, RETURNED_POLICIES, w("returned_policy"))
        self.parallel_backend = choice(self.parallel_backend, BACKENDS, w("parallel_backend"))
        self.mp_context = choice(self.mp_context, ("spawn", "forkserver"), w("mp_context"))
        for name in ("initial_standard_deviation", "initial_standard_deviation_bias", "damping", "damping_limit"):
            setattr(self, name, real(getattr(self, name), w(name), minimum=0.0, finite=True))
        self.damping_decay = real(self.damping_decay, w("damping_decay"), minimum=0.0)
        if self.damping_decay > 1.0:
            raise ValueError(f"{w('damping_decay')} must be in [0, 1], got {self.damping_decay}.")
        if self.ray_address is not None:
            if not isinstance(self.ray_address, str) or not self.ray_address.strip():
                raise ValueError(
                    f"{w('ray_address')} must be a Ray address such as '10.0.0.5:6379', or None; got {self.ray_address!r}."
                )
            if self.parallel_backend != "ray":
                raise ValueError(
                    f"{w('ray_address')} names a Ray cluster: it goes with parallel_backend='ray', not {self.parallel_backend!r}."
                )
        for name in ("inject_rl_actor", "common_resets", "progress_bar"):
            if not isinstance(getattr(self, name), (bool, int)):
                raise ValueError(f"{w(name)} must be True or False, got {getattr(self, name)!r}.")
            setattr(self, name, bool(getattr(self, name)))

    @property
    def elite_size(self) -> int:
        return elite_size(self.population_size, self.percentage_elite_size)

    @classmethod
    def _translate(cls, key: str, value):
        from ..options import snake_case

        name = snake_case(key)
        if name == "population_update_options" and isinstance(value, dict):
            for k, v in value.items():
                yield from super()._translate(k, v)
        elif name == "use_parallel":
            yield "parallel_backend", "processes" if value else "none"
        else:
            yield from super()._translate(key, value)
