"""Evolution-strategy training of a TD3 agent (ES-RL, after CEM-RL), in the original's vocabulary.

The algorithm (one *generation*), as the lesson's example runs it on top of SB3's TD3:

1. **Sample** ``population_size`` actors from a diagonal Gaussian over the actor's flattened
   parameters (``parameters_to_vector(agent.actor.parameters())``). It starts at the TD3 actor's
   own parameters with standard deviation ``initial_standard_deviation`` for weights and
   ``initial_standard_deviation_bias`` for biases.
   With ``population_actor_steps > 0`` (the CEM-RL paper's variant) the first half of them
   then take that many actor gradient steps on the shared critic before they are evaluated;
   by default (the original's loop) only the one TD3 actor learns by gradient.
2. **Evaluate** each actor, and the gradient-trained TD3 actor beside them, for
   ``evaluations_per_individual`` greedy episodes (fitness: mean return). Every transition of
   these episodes goes into the agent's one shared replay buffer.
3. **Select** the elite: the best ``percentage_elite_size`` % of the population size. The TD3
   actor competes with the population (the original adds it as an individual; CEM-RL's
   injection of the gradient-trained actor), so when it is good it pulls the distribution.
4. **Update** the distribution from the elite, best first, with weights ``w_i``
   (``"WeightedMixing"``: CEM-RL's ``w_i ∝ log((mu + 1) / i)``; ``"UniformMixing"``: ``1 / mu``)::

       mean     = sum_i w_i x_i
       variance = sum_i w_i (x_i - mean_old)**2 + damping

   then ``damping = damping_decay * damping + (1 - damping_decay) * damping_limit``
   (1e-3 towards 1e-5 with factor 0.95: the noise floor that keeps the search from collapsing).
5. **Train** the TD3 agent (actor and twin critics) for ``train_epochs`` epochs on the shared
   buffer with SB3's own ``agent.train``; one epoch is as many mini-batches as this generation's
   new transitions fill (``gradient_steps_per_epoch`` overrides it).
6. **Record** the generation and check the stop criterion.

At the end the returned policy is loaded into ``agent.actor``: ``"BestPolicy"`` (the fittest
actor ever evaluated) or ``"MeanPolicy"`` (the distribution mean), so that
``agent.predict(obs, deterministic=True)`` acts with it.

=============================================  ===================================================
original (rlEvolutionStrategyTrainingOptions)  here (:class:`ESTrainingOptions`)
=============================================  ===================================================
PopulationSize                                 ``population_size``
PercentageEliteSize                            ``percentage_elite_size``
MaxGenerations                                 ``max_generations``
MaxStepsPerEpisode                             ``max_steps_per_episode``
TrainEpochs                                    ``train_epochs``
EvaluationsPerIndividual                       ``evaluations_per_individual``
PopulationUpdateOptions.UpdateMethod           ``population_update_method``
PopulationUpdateOptions.InitialStandardDev...  ``initial_standard_deviation`` / ``..._bias``
StopTrainingCriteria / StopTrainingValue       ``stop_training_criteria`` / ``stop_training_value``
ScoreAveragingWindowLength                     ``score_averaging_window_length`` (generations)
ReturnedPolicy                                 ``returned_policy``
UseParallel                                    ``parallel_backend`` (+ ``num_workers``)
Verbose / Plots                                ``verbose`` / ``progress_bar``, :meth:`ESResult.plot`
=============================================  ===================================================
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import pickle
import re
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field, fields

import numpy as np
import torch as th
from torch.nn.utils import parameters_to_vector, vector_to_parameters

from .parallel import BACKENDS, make_env_fn, make_evaluator
from .results import JsonRecord
from .train import SHORT_MODE_STEPS, CheckpointError, short_mode

__all__ = [
    "UPDATE_METHODS",
    "ES_CRITERIA",
    "RETURNED_POLICIES",
    "ES_CHECKPOINT_FILES",
    "ESTrainingOptions",
    "ESResult",
    "ESTrainer",
    "train_es",
    "cem_weights",
    "elite_size",
    "select_elite",
    "update_distribution",
    "decay_damping",
    "initial_variance",
    "bias_mask",
    "es_criterion_value",
]

UPDATE_METHODS = ("WeightedMixing", "UniformMixing")
#: ``GenerationReward``: the generation's best fitness; ``AverageReward``: its moving average over
#: ``score_averaging_window_length`` generations. Met when the value is >= the stop value.
ES_CRITERIA = ("None", "GenerationReward", "AverageReward")
RETURNED_POLICIES = ("BestPolicy", "MeanPolicy")
#: Files of an ES checkpoint directory (``es_state.pkl`` is written last and marks completion).
ES_CHECKPOINT_FILES = {"agent": "agent.zip", "buffer": "replay_buffer.pkl", "result": "es_result.json", "state": "es_state.pkl"}

_ALIASES = {  # the original's names that do not map to ours by CamelCase -> snake_case
    "max_generation": "max_generations",
    "update_method": "population_update_method",
}


def _choice(value, allowed, name: str) -> str:
    for a in allowed:
        if str(value).lower() == a.lower():
            return a
    raise ValueError(f"ESTrainingOptions.{name} must be one of {allowed}, got {value!r}.")


def _snake(name: str) -> str:
    return re.sub(r"(?<=[a-z0-9])(?=[A-Z])", "_", name).lower()


# ============================================================================= options
@dataclass
class ESTrainingOptions:
    """The original's evolution-strategy training options, in Python style.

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
        Where the population is evaluated (see :mod:`course_lib.training.parallel`).
    num_workers : int, optional
        Worker processes / Ray actors (default: CPU count, at most the number of actors).
    mp_context : {"spawn", "forkserver"}
        Start method of the ``"processes"`` backend.
    seed : int, optional
        Seeds the sampling, the evaluation episodes' resets and (through
        ``agent.set_random_seed``) the TD3 updates. ``None``: the agent's own ``seed``, if any.
    verbose : int
        1 prints one line per generation (the original's command-line display).
    progress_bar : bool
    checkpoint_frequency : int
        Generations between checkpoints when a checkpoint directory is given.
    """

    population_size: int = 25
    percentage_elite_size: int = 50
    max_generations: int = 100
    max_steps_per_episode: int = 400
    train_epochs: int = 10
    evaluations_per_individual: int = 1
    population_update_method: str = "WeightedMixing"
    initial_standard_deviation: float = 0.25
    initial_standard_deviation_bias: float = 0.25
    stop_training_criteria: str = "None"
    stop_training_value: float = math.inf
    score_averaging_window_length: int = 5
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
    seed: int | None = None
    verbose: int = 0
    progress_bar: bool = False
    checkpoint_frequency: int = 10

    def __post_init__(self):
        positive = ("population_size", "max_generations", "max_steps_per_episode", "evaluations_per_individual")
        positive += ("score_averaging_window_length", "checkpoint_frequency")
        for name in (*positive, "train_epochs", "percentage_elite_size", "verbose", "population_actor_steps"):
            value = getattr(self, name)
            if isinstance(value, bool) or int(value) != value:
                raise ValueError(f"ESTrainingOptions.{name} must be an integer, got {value!r}.")
            value = int(value)
            if name in positive and value < 1:
                raise ValueError(f"ESTrainingOptions.{name} must be a positive integer, got {value!r}.")
            setattr(self, name, value)
        for name in ("train_epochs", "population_actor_steps"):
            if getattr(self, name) < 0:
                raise ValueError(f"ESTrainingOptions.{name} must be >= 0, got {getattr(self, name)}.")
        if not 1 <= self.percentage_elite_size <= 100:
            raise ValueError(f"ESTrainingOptions.percentage_elite_size must be in 1..100, got {self.percentage_elite_size}.")
        for name in ("num_workers", "gradient_steps_per_epoch"):
            value = getattr(self, name)
            if value is not None:
                if isinstance(value, bool) or int(value) != value or value < 1:
                    raise ValueError(f"ESTrainingOptions.{name} must be a positive integer or None, got {value!r}.")
                setattr(self, name, int(value))
        if self.seed is not None:
            if isinstance(self.seed, bool) or int(self.seed) != self.seed or not 0 <= self.seed < 2**32:
                raise ValueError(f"ESTrainingOptions.seed must be an integer in [0, 2**32) or None, got {self.seed!r}.")
            self.seed = int(self.seed)
        self.population_update_method = _choice(self.population_update_method, UPDATE_METHODS, "population_update_method")
        self.stop_training_criteria = _choice(self.stop_training_criteria, ES_CRITERIA, "stop_training_criteria")
        self.returned_policy = _choice(self.returned_policy, RETURNED_POLICIES, "returned_policy")
        self.parallel_backend = _choice(self.parallel_backend, BACKENDS, "parallel_backend")
        self.mp_context = _choice(self.mp_context, ("spawn", "forkserver"), "mp_context")
        for name in ("initial_standard_deviation", "initial_standard_deviation_bias"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"ESTrainingOptions.{name} must be a finite number >= 0, got {value!r}.")
            setattr(self, name, value)
        for name in ("damping", "damping_limit"):
            value = float(getattr(self, name))
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"ESTrainingOptions.{name} must be a finite number >= 0, got {value!r}.")
            setattr(self, name, value)
        self.damping_decay = float(self.damping_decay)
        if not 0.0 <= self.damping_decay <= 1.0:
            raise ValueError(f"ESTrainingOptions.damping_decay must be in [0, 1], got {self.damping_decay}.")
        self.stop_training_value = float(self.stop_training_value)
        if math.isnan(self.stop_training_value):
            raise ValueError("ESTrainingOptions.stop_training_value must not be NaN.")
        self.inject_rl_actor = bool(self.inject_rl_actor)
        self.progress_bar = bool(self.progress_bar)

    @property
    def elite_size(self) -> int:
        return elite_size(self.population_size, self.percentage_elite_size)

    @classmethod
    def from_dict(cls, data: dict) -> ESTrainingOptions:
        """Options from a dict (a config's ``es`` block). The original's CamelCase names work too
        (``PopulationSize``, ``MaxGeneration(s)``, a nested ``PopulationUpdateOptions`` with
        ``UpdateMethod``..., ``UseParallel`` as ``parallel_backend="processes"``)."""
        flat: dict = {}
        for key, value in data.items():
            name = _snake(key)
            if name == "population_update_options" and isinstance(value, dict):
                for k, v in value.items():
                    n = _snake(k)
                    flat[_ALIASES.get(n, n)] = v
            elif name == "use_parallel":
                flat["parallel_backend"] = "processes" if value else "none"
            else:
                flat[_ALIASES.get(name, name)] = value
        names = {f.name for f in fields(cls)}
        unknown = set(flat) - names
        if unknown:
            raise ValueError(f"Unknown evolution-strategy options {sorted(unknown)}; known: {sorted(names)}.")
        return cls(**flat)

    def as_dict(self) -> dict:
        return asdict(self)


# ============================================================================= the algorithm's parts
def elite_size(population_size: int, percentage: int) -> int:
    """Individuals in the elite: ``percentage`` % of the population, rounded down, at least one."""
    return max(1, (int(population_size) * int(percentage)) // 100)


def cem_weights(n: int, method: str = "WeightedMixing") -> np.ndarray:
    """Recombination weights of an elite of ``n``, best first, summing to one.

    ``"WeightedMixing"``: CEM-RL's ``w_i ∝ log((n + 1) / i)``, i = 1..n (the best weighs most);
    ``"UniformMixing"``: ``1 / n`` each.
    """
    method = _choice(method, UPDATE_METHODS, "population_update_method")
    if n < 1:
        raise ValueError(f"The elite needs at least one individual, got {n}.")
    if method == "UniformMixing":
        return np.full(n, 1.0 / n)
    w = np.log((n + 1) / np.arange(1, n + 1))
    return w / w.sum()


def select_elite(fitness, n_elite: int) -> np.ndarray:
    """Indices of the ``n_elite`` fittest individuals, best first (ties: the earlier one first)."""
    fitness = np.asarray(fitness, dtype=float)
    if not 1 <= n_elite <= fitness.size:
        raise ValueError(f"Cannot select an elite of {n_elite} from {fitness.size} individuals.")
    if np.isnan(fitness).any():
        raise ValueError("Fitness values must not be NaN.")
    return np.argsort(-fitness, kind="stable")[:n_elite]


def update_distribution(mean, elite, weights, damping: float) -> tuple[np.ndarray, np.ndarray]:
    """CEM-RL's update of a diagonal Gaussian from its elite (rows best first).

    ``new_mean = sum_i w_i x_i``; ``new_var = sum_i w_i (x_i - mean)^2 + damping``, around the
    *old* mean (so a step of the mean also widens the search along it).
    """
    mean = np.asarray(mean, dtype=np.float64)
    elite = np.atleast_2d(np.asarray(elite, dtype=np.float64))
    weights = np.asarray(weights, dtype=np.float64)
    if elite.shape[0] != weights.shape[0] or elite.shape[1] != mean.shape[0]:
        raise ValueError(
            f"Elite of shape {elite.shape} does not match {weights.shape[0]} weights and {mean.shape[0]} parameters."
        )
    new_mean = weights @ elite
    new_var = weights @ (elite - mean) ** 2 + float(damping)
    return new_mean, new_var


def decay_damping(damping: float, limit: float, decay: float = 0.95) -> float:
    """One generation of CEM-RL's damping schedule: ``decay * damping + (1 - decay) * limit``."""
    return decay * damping + (1.0 - decay) * limit


def bias_mask(module: th.nn.Module) -> np.ndarray:
    """For each entry of ``parameters_to_vector(module.parameters())``: is it a bias?"""
    parts = [np.full(p.numel(), name.rsplit(".", 1)[-1] == "bias") for name, p in module.named_parameters()]
    return np.concatenate(parts) if parts else np.zeros(0, dtype=bool)


def initial_variance(module: th.nn.Module, std: float, std_bias: float) -> np.ndarray:
    """The initial diagonal variance: ``std**2`` for weights, ``std_bias**2`` for biases."""
    return np.where(bias_mask(module), float(std_bias) ** 2, float(std) ** 2)


def es_criterion_value(criterion: str, result: ESResult) -> float | None:
    """The current value of an :data:`ES_CRITERIA` criterion (``None`` before any generation)."""
    if criterion == "None" or not result.generations:
        return None
    if criterion == "GenerationReward":
        return float(result.generations[-1]["generation_reward"])
    if criterion == "AverageReward":
        return float(result.generations[-1]["average_reward"])
    raise ValueError(f"Unknown evolution-strategy criterion {criterion!r}; use one of {ES_CRITERIA}.")


CONDITION_HOLDS = " and the stop condition holds"  # ends a stop reason when a stop condition was asked


# ============================================================================= result
@dataclass
class ESResult(JsonRecord):
    """What an ES run leaves behind: one record per generation, and the totals.

    Each entry of ``generations`` has ``generation`` (1-based), ``best_fitness`` (of all actors
    evaluated, the TD3 actor included when it competes), ``mean_fitness`` (of the sampled
    population), ``elite_mean_fitness``, ``rl_actor_fitness``, ``rl_actor_in_elite``,
    ``generation_reward`` (= ``best_fitness``) and ``average_reward`` (its moving average over
    ``window`` generations), ``mean_std`` (mean standard deviation of the updated distribution),
    ``damping`` (the one added), ``critic_loss`` / ``actor_loss`` (means over the generation's
    gradient steps; NaN without any), ``gradient_steps``, ``env_steps``, ``total_env_steps``,
    ``wall_time_s`` (since the start) and ``fitness`` (every actor's fitness; the TD3 actor last).
    """

    window: int = 5
    generations: list[dict] = field(default_factory=list)
    best_fitness: float = -math.inf
    best_generation: int = 0
    total_env_steps: int = 0
    wall_time_s: float = 0.0
    stop_reason: str = ""
    returned_policy: str = ""
    options: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)
    _KIND = "evolution-strategy result"

    def add_generation(self, record: dict) -> dict:
        record = dict(record)
        record.setdefault("generation", len(self.generations) + 1)
        record.setdefault("generation_reward", record["best_fitness"])
        rewards = [g["generation_reward"] for g in self.generations] + [record["generation_reward"]]
        record["average_reward"] = float(np.mean(rewards[-self.window :]))
        self.generations.append(record)
        if record["best_fitness"] > self.best_fitness:
            self.best_fitness, self.best_generation = float(record["best_fitness"]), int(record["generation"])
        self.total_env_steps = int(record.get("total_env_steps", self.total_env_steps))
        return record

    # ------------------------------------------------------------------ columns
    def column(self, key: str) -> list:
        return [g[key] for g in self.generations]

    @property
    def num_generations(self) -> int:
        return len(self.generations)

    @property
    def best_fitnesses(self) -> list[float]:
        return self.column("best_fitness")

    @property
    def mean_fitnesses(self) -> list[float]:
        return self.column("mean_fitness")

    @property
    def elite_mean_fitnesses(self) -> list[float]:
        return self.column("elite_mean_fitness")

    @property
    def average_rewards(self) -> list[float]:
        return self.column("average_reward")

    def summary(self) -> str:
        if not self.generations:
            return "No generation run."
        last = self.generations[-1]
        parts = [
            f"{self.num_generations} generations, {self.total_env_steps} env steps in {self.wall_time_s:.1f} s",
            f"best fitness {self.best_fitness:.4g} (generation {self.best_generation})",
            f"last mean {last['mean_fitness']:.4g}, elite {last['elite_mean_fitness']:.4g}",
        ]
        if self.stop_reason:
            parts.append(f"stopped: {self.stop_reason}")
        return "; ".join(parts)

    def plot(self, ax=None, title: str | None = None):
        """The training-progress figure: best, mean and elite-mean fitness per generation, the
        moving average of the generation reward, and the TD3 actor's fitness."""
        import matplotlib.pyplot as plt

        if ax is None:
            fig, ax = plt.subplots(figsize=(8, 4))
        else:
            fig = ax.figure
        x = np.arange(1, self.num_generations + 1)
        if self.generations:
            ax.plot(x, self.mean_fitnesses, color="tab:blue", alpha=0.5, lw=1, label="population mean")
            ax.plot(x, self.elite_mean_fitnesses, color="tab:green", lw=1.2, label="elite mean")
            ax.plot(x, self.best_fitnesses, "o-", color="tab:blue", ms=3, lw=1, label="generation reward (best)")
            ax.plot(x, self.average_rewards, color="tab:orange", lw=2, label=f"average reward ({self.window} generations)")
            ax.plot(x, self.column("rl_actor_fitness"), "x", color="tab:red", ms=4, label="TD3 actor")
        ax.set_xlabel("generation")
        ax.set_ylabel("fitness (episode reward)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize="small")
        ax.set_title(title or f"Evolution strategy: {self.summary().split(';')[0]}")
        return fig


# ============================================================================= trainer
class ESTrainer:
    """Evolution-strategy training of an SB3 TD3 agent (see the module docstring).

    Parameters
    ----------
    agent : stable_baselines3.TD3
        Built by :func:`course_lib.agents.build_agent`; trained in place. Its actor is the
        template of every individual and its replay buffer is the shared buffer.
    env_fn : str or callable
        A gym env id (with ``env_kwargs``) or a zero-argument callable that makes the env;
        each evaluation worker builds its own. Must pickle for the parallel backends.
    options : ESTrainingOptions
    checkpoint_dir : path, optional
        Where checkpoints (agent, replay buffer, distribution, history) go every
        ``checkpoint_frequency`` generations and at the end; ``train(resume=True)`` continues.

    After :meth:`train`: ``mean`` / ``variance`` (the distribution), ``best_parameters`` /
    ``best_fitness``, ``rl_actor_parameters`` (the gradient-trained actor, which
    ``agent.actor`` no longer holds once the returned policy is loaded) and ``result``.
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
    ):
        for attr in ("actor", "replay_buffer", "train", "policy"):
            if getattr(agent, attr, None) is None:
                raise TypeError(f"ESTrainer needs an SB3 TD3/DDPG agent (with .{attr}), got {type(agent).__name__}.")
        if agent.replay_buffer.n_envs != 1:
            raise ValueError("ESTrainer fills the replay buffer one transition at a time: build the agent on a single env.")
        self.agent = agent
        self.env_fn = make_env_fn(env_fn, env_kwargs)
        self.options = options or ESTrainingOptions()
        self.checkpoint_dir = pathlib.Path(checkpoint_dir) if checkpoint_dir else None
        self.stop_condition = stop_condition  # asked when the stop criterion is met (see train_es)
        self.num_parameters = int(sum(p.numel() for p in agent.actor.parameters()))
        self.mean: np.ndarray | None = None
        self.variance: np.ndarray | None = None
        self.rl_actor_parameters: np.ndarray | None = None
        self.result: ESResult | None = None

    # ------------------------------------------------------------------ actor <-> vectors
    def actor_vector(self) -> np.ndarray:
        """The TD3 actor's parameters as one float32 vector."""
        return parameters_to_vector(self.agent.actor.parameters()).detach().cpu().numpy().astype(np.float32)

    def load_actor_vector(self, vector) -> None:
        """Write a parameter vector into ``agent.actor`` (what ``agent.predict`` uses)."""
        vector = np.asarray(vector, dtype=np.float32)
        if vector.shape != (self.num_parameters,):
            raise ValueError(f"Expected {self.num_parameters} actor parameters, got shape {vector.shape}.")
        with th.no_grad():
            vector_to_parameters(th.tensor(vector, device=self.agent.device), self.agent.actor.parameters())

    def policy_parameters(self, which: str) -> np.ndarray:
        """Parameters of ``"BestPolicy"``, ``"MeanPolicy"`` (float32) or ``"RLActor"``."""
        if which == "RLActor":
            return self.rl_actor_parameters.copy() if self.rl_actor_parameters is not None else self.actor_vector()
        which = _choice(which, RETURNED_POLICIES, "returned_policy")
        if self.mean is None:
            raise RuntimeError("Nothing trained yet.")
        return self.best_parameters.copy() if which == "BestPolicy" else self.mean.astype(np.float32)

    # ------------------------------------------------------------------ state
    def _effective_options(self) -> ESTrainingOptions:
        o = self.options
        if not short_mode():
            return o
        # a few hundred env steps in all: two generations of short episodes
        gens = min(o.max_generations, 2)
        per_episode = max(10, SHORT_MODE_STEPS // (gens * (o.population_size + 1) * o.evaluations_per_individual))
        return dataclasses.replace(o, max_generations=gens, max_steps_per_episode=min(o.max_steps_per_episode, per_episode))

    def initialise(self, opts: ESTrainingOptions | None = None) -> None:
        """Start afresh: seed, distribution at the TD3 actor's parameters, empty history."""
        opts = opts or self._effective_options()
        agent = self.agent
        seed = opts.seed if opts.seed is not None else getattr(agent, "seed", None)
        if seed is None:
            seed = int(np.random.SeedSequence().entropy % 2**32)
        self.base_seed = int(seed)
        # Seed python/numpy/torch (SB3's replay sampling and target noise), as SB3 does at construction.
        agent.set_random_seed(self.base_seed)
        self.rng = np.random.default_rng(np.random.SeedSequence([self.base_seed, 1]))
        self.mean = self.actor_vector().astype(np.float64)
        self.variance = initial_variance(agent.actor, opts.initial_standard_deviation, opts.initial_standard_deviation_bias)
        self.damping = opts.damping
        self.best_parameters = self.mean.astype(np.float32)
        self.best_fitness = -math.inf
        self.generation = 0
        self.result = ESResult(window=opts.score_averaging_window_length, options=self.options.as_dict())
        self.result.info.update(num_parameters=self.num_parameters, elite_size=opts.elite_size, seed=self.base_seed)

    def sample_population(self, n: int | None = None) -> np.ndarray:
        """``n`` (default ``population_size``) actors from the current distribution, float32."""
        n = self.options.population_size if n is None else int(n)
        eps = self.rng.standard_normal((n, self.num_parameters))
        return (self.mean + eps * np.sqrt(self.variance)).astype(np.float32)

    def improve_half(self, population: np.ndarray, steps: int) -> np.ndarray:
        """CEM-RL's step: the first half of ``population`` (rows: actor parameter vectors), each
        after ``steps`` gradient steps of TD3's actor loss ``-Q1(s, actor(s))`` on mini-batches of
        the shared buffer, with a fresh Adam optimiser each. The TD3 actor's own parameters are
        put back. Returns the population unchanged while the buffer holds too little to learn."""
        agent = self.agent
        batch = int(agent.batch_size)
        if agent.replay_buffer.size() < max(batch, int(agent.learning_starts)):
            return population
        own = self.actor_vector()
        lr = float(agent.actor.optimizer.param_groups[0]["lr"])
        out = population.copy()
        agent.policy.set_training_mode(True)
        try:
            for i in range(len(population) // 2):
                self.load_actor_vector(population[i])
                optimiser = th.optim.Adam(agent.actor.parameters(), lr=lr)
                for _ in range(int(steps)):
                    data = agent.replay_buffer.sample(batch)
                    loss = -agent.critic.q1_forward(data.observations, agent.actor(data.observations)).mean()
                    optimiser.zero_grad()
                    loss.backward()
                    optimiser.step()
                out[i] = self.actor_vector()
        finally:
            agent.critic.optimizer.zero_grad()  # the actor loss left gradients on the critic
            agent.policy.set_training_mode(False)
            self.load_actor_vector(own)
        return out

    def episode_seeds(self, generation: int, n: int, episodes: int) -> np.ndarray:
        """Reset seeds of generation ``generation``: row ``i`` for individual ``i``, one per episode."""
        ss = np.random.SeedSequence([self.base_seed, 2, int(generation)])
        return ss.generate_state(n * episodes, dtype=np.uint32).astype(np.int64).reshape(n, episodes)

    # ------------------------------------------------------------------ SB3 plumbing
    def _setup_agent(self, opts: ESTrainingOptions, resume: bool) -> None:
        """Prepare the agent for ``agent.train`` outside ``agent.learn``.

        ``TD3.train`` needs a logger (it records losses), ``lr_schedule`` with
        ``_current_progress_remaining`` (the learning rate), ``_n_updates`` (policy delay) and
        the replay buffer. ``_setup_learn`` is SB3's own preparation that ``learn`` runs first:
        it configures the logger as ``learn`` would (stdout with ``verbose=1``, tensorboard with
        ``tensorboard_log``), sets ``_total_timesteps`` for the progress (here the env-step budget
        of all generations), the start time and the episode counters, and resets the agent's env
        once (which it needs). We then count our env steps into ``num_timesteps`` and update the
        progress before each ``train`` call, as ``learn`` does.
        """
        agent = self.agent
        if agent.env is None:
            agent.set_env(self.env_fn())
        budget = opts.max_generations * (opts.population_size + 1) * opts.evaluations_per_individual * opts.max_steps_per_episode
        remaining = max(1, budget - (agent.num_timesteps if resume else 0))
        agent._setup_learn(total_timesteps=remaining, reset_num_timesteps=not resume, tb_log_name="ES-TD3")

    def _store(self, results) -> tuple[int, int]:
        """Every evaluation transition into the shared buffer, as SB3's ``_store_transition`` would."""
        agent, rb = self.agent, self.agent.replay_buffer
        steps = episodes = 0
        for returns, tr in results:
            episodes += len(returns)
            # the buffer holds actions on the policy's [-1, 1] scale (SB3 stores scale_action(action))
            actions = agent.policy.scale_action(tr.actions)
            dones = tr.terminated | tr.truncated
            for t in range(tr.steps):
                # a time-limit cut is stored as done with TimeLimit.truncated, so that TD3 bootstraps it
                rb.add(
                    tr.observations[t : t + 1],
                    tr.next_observations[t : t + 1],
                    actions[t : t + 1],
                    tr.rewards[t : t + 1],
                    dones[t : t + 1],
                    [{"TimeLimit.truncated": bool(tr.truncated[t])}],
                )
            steps += tr.steps
        return steps, episodes

    def _train_agent(self, opts: ESTrainingOptions, new_steps: int) -> tuple[int, float, float]:
        agent = self.agent
        batch = int(agent.batch_size)
        if opts.train_epochs == 0 or agent.replay_buffer.size() < max(batch, int(agent.learning_starts)):
            return 0, math.nan, math.nan
        per_epoch = opts.gradient_steps_per_epoch or max(1, math.ceil(new_steps / batch))
        n = opts.train_epochs * per_epoch
        agent._update_current_progress_remaining(agent.num_timesteps, agent._total_timesteps)
        agent.train(gradient_steps=n, batch_size=batch)  # SB3's TD3 update: critics, delayed actor, targets
        agent.policy.set_training_mode(False)
        values = agent.logger.name_to_value
        critic = float(values["train/critic_loss"]) if "train/critic_loss" in values else math.nan
        actor = float(values["train/actor_loss"]) if "train/actor_loss" in values else math.nan
        return n, critic, actor

    # ------------------------------------------------------------------ one generation
    def _generation(self, opts: ESTrainingOptions, evaluator, wall0: float, t0: float) -> dict:
        agent, P = self.agent, opts.population_size
        population = self.sample_population(P)
        if opts.population_actor_steps:
            population = self.improve_half(population, opts.population_actor_steps)
        rl_actor = self.actor_vector()
        candidates = np.vstack([population, rl_actor[None]])
        seeds = self.episode_seeds(self.generation, len(candidates), opts.evaluations_per_individual)
        results = evaluator.evaluate(candidates, seeds)
        fitness = np.array([np.mean(r) for r, _ in results], dtype=np.float64)
        steps, episodes = self._store(results)
        agent.num_timesteps += steps
        agent._episode_num += episodes

        pool = len(candidates) if opts.inject_rl_actor else P
        n_elite = opts.elite_size
        order = select_elite(fitness[:pool], n_elite)
        weights = cem_weights(n_elite, opts.population_update_method)
        damping_used = self.damping
        self.mean, self.variance = update_distribution(self.mean, candidates[order], weights, damping_used)
        self.damping = decay_damping(self.damping, opts.damping_limit, opts.damping_decay)
        best = int(np.argmax(fitness[:pool]))
        if fitness[best] > self.best_fitness:
            self.best_fitness = float(fitness[best])
            self.best_parameters = candidates[best].copy()

        grad_steps, critic_loss, actor_loss = self._train_agent(opts, steps)
        self.generation += 1
        record = {
            "generation": self.generation,
            "best_fitness": float(fitness[best]),
            "mean_fitness": float(fitness[:P].mean()),
            "elite_mean_fitness": float(fitness[order].mean()),
            "rl_actor_fitness": float(fitness[P]),
            "rl_actor_in_elite": bool(opts.inject_rl_actor and P in order),
            "mean_std": float(np.sqrt(self.variance).mean()),
            "damping": float(damping_used),
            "critic_loss": critic_loss,
            "actor_loss": actor_loss,
            "gradient_steps": int(grad_steps),
            "env_steps": int(steps),
            "total_env_steps": int(self.result.total_env_steps + steps),
            "wall_time_s": float(wall0 + time.perf_counter() - t0),
            "fitness": [float(f) for f in fitness],
        }
        record = self.result.add_generation(record)
        log = agent.logger
        for key in ("best_fitness", "mean_fitness", "elite_mean_fitness", "rl_actor_fitness", "average_reward", "mean_std"):
            log.record(f"es/{key}", record[key])
        log.record("es/generation", record["generation"])
        log.dump(agent.num_timesteps)
        return record

    # ------------------------------------------------------------------ training
    def train(self, resume: bool = False) -> ESResult:
        """Run generations until the stop criterion or ``max_generations``; return the history.

        ``resume=True`` continues from the checkpoint in ``checkpoint_dir`` (distribution, RNG
        states, agent, replay buffer, history) up to ``max_generations``.
        """
        opts = self._effective_options()
        if resume:
            self._load_checkpoint()
            self.result.window = opts.score_averaging_window_length
            stopped = self.result.stop_reason.startswith(opts.stop_training_criteria + " ")
            if self.stop_condition is not None:  # stopped on the criterion alone: go on until the condition holds
                stopped = stopped and self.result.stop_reason.endswith(CONDITION_HOLDS)
            if stopped or self.generation >= opts.max_generations:
                self._finish(opts)
                return self.result
            self.result.stop_reason = ""
        else:
            self.initialise(opts)
        self.result.info["short_mode"] = short_mode()
        self._setup_agent(opts, resume)
        bar = None
        if opts.progress_bar:
            from tqdm.auto import tqdm

            bar = tqdm(total=opts.max_generations, initial=self.generation, unit="generation", desc="evolution strategy")
        wall0, t0 = self.result.wall_time_s, time.perf_counter()
        evaluator = make_evaluator(
            opts.parallel_backend,
            self.env_fn,
            self.agent.actor,
            opts.max_steps_per_episode,
            opts.num_workers,
            opts.mp_context,
            n_tasks=opts.population_size + 1,
        )
        try:
            while self.generation < opts.max_generations:
                record = self._generation(opts, evaluator, wall0, t0)
                self.result.wall_time_s = record["wall_time_s"]
                value = es_criterion_value(opts.stop_training_criteria, self.result)
                met = value is not None and value >= opts.stop_training_value
                if met and self.stop_condition is not None:
                    met = self._ask_stop_condition(opts)
                if met:
                    self.result.stop_reason = f"{opts.stop_training_criteria} {value:.4g} >= {opts.stop_training_value:.4g}"
                    if self.stop_condition is not None:
                        self.result.stop_reason += CONDITION_HOLDS
                elif self.generation >= opts.max_generations:
                    self.result.stop_reason = f"reached {self.generation} generations"
                if opts.verbose:
                    print(
                        f"Generation {self.generation:>4d}/{opts.max_generations}: best {record['best_fitness']:10.4g}  "
                        f"mean {record['mean_fitness']:10.4g}  elite {record['elite_mean_fitness']:10.4g}  "
                        f"average {record['average_reward']:10.4g}  TD3 actor {record['rl_actor_fitness']:10.4g}  "
                        f"std {record['mean_std']:.3g}  steps {record['total_env_steps']}",
                        flush=True,
                    )
                if bar is not None:
                    bar.set_postfix(
                        {"best": f"{record['best_fitness']:.4g}", "avg": f"{record['average_reward']:.4g}"}, refresh=False
                    )
                    bar.update(1)
                if self.result.stop_reason:
                    break
                if self.checkpoint_dir is not None and self.generation % opts.checkpoint_frequency == 0:
                    self.save_checkpoint()
        finally:
            evaluator.close()
            if bar is not None:
                bar.close()
        self.result.wall_time_s = wall0 + time.perf_counter() - t0
        if self.checkpoint_dir is not None:
            self.save_checkpoint()
        self._finish(opts)
        return self.result

    def _ask_stop_condition(self, opts: ESTrainingOptions) -> bool:
        """Ask the stop condition about the policy that training would return now; the TD3
        actor's own parameters are put back afterwards. The best policy is asked about once (it
        changes only when a better actor turns up); the distribution mean every time."""
        if opts.returned_policy == "BestPolicy":
            if getattr(self, "_asked_about", None) == self.best_fitness:
                return False
            self._asked_about = self.best_fitness
        own = self.actor_vector()
        self.load_actor_vector(self.policy_parameters(opts.returned_policy))
        self.agent.policy.set_training_mode(False)
        try:
            passed, report = self.stop_condition(self.agent)
        finally:
            self.load_actor_vector(own)
        checks = self.result.info.setdefault("stop_checks", [])
        checks.append({"generation": self.generation, "passed": bool(passed), "report": report})
        return bool(passed)

    def _finish(self, opts: ESTrainingOptions) -> None:
        """Keep the TD3 actor's parameters, then load the returned policy into ``agent.actor``."""
        self.rl_actor_parameters = self.actor_vector()
        self.load_actor_vector(self.policy_parameters(opts.returned_policy))
        self.agent.policy.set_training_mode(False)
        self.result.returned_policy = opts.returned_policy

    # ------------------------------------------------------------------ checkpoints
    def save_checkpoint(self) -> pathlib.Path:
        """Agent (with the TD3 actor), replay buffer, distribution, RNG states and history."""
        d = self.checkpoint_dir
        if d is None:
            raise ValueError("No checkpoint_dir was given.")
        d.mkdir(parents=True, exist_ok=True)
        tmp = d / "tmp"
        tmp.mkdir(exist_ok=True)
        files = {k: tmp / v for k, v in ES_CHECKPOINT_FILES.items()}
        self.agent.save(files["agent"])
        self.agent.save_replay_buffer(files["buffer"])
        self.result.save(files["result"])
        state = {
            "generation": self.generation,
            "base_seed": self.base_seed,
            "mean": self.mean,
            "variance": self.variance,
            "damping": self.damping,
            "best_parameters": self.best_parameters,
            "best_fitness": self.best_fitness,
            "rng": self.rng.bit_generator.state,
            "numpy_global": np.random.get_state(),
            "torch_global": th.get_rng_state(),
            "num_timesteps": int(self.agent.num_timesteps),
            "episodes": int(self.agent._episode_num),
            "options": self.options.as_dict(),
        }
        files["state"].write_bytes(pickle.dumps(state))
        for key, name in ES_CHECKPOINT_FILES.items():  # state last: it marks a complete checkpoint
            if key != "state":
                files[key].replace(d / name)
        files["state"].replace(d / ES_CHECKPOINT_FILES["state"])
        tmp.rmdir()
        return d

    def _load_checkpoint(self) -> None:
        from ..agents.builders import configure_loaded

        d = self.checkpoint_dir
        if d is None or not (d / ES_CHECKPOINT_FILES["state"]).is_file():
            raise FileNotFoundError(f"Nothing to resume: no evolution-strategy checkpoint in {d}.")
        agent = self.agent
        try:
            loaded = type(agent).load(d / ES_CHECKPOINT_FILES["agent"], env=agent.get_env(), device=agent.device)
        except Exception as exc:  # a truncated zip, a file of another agent: SB3 raises several kinds
            raise CheckpointError(
                f"The checkpoint in {d} cannot be read ({type(exc).__name__}: {exc}). It was probably cut short "
                "when training was interrupted while writing it. Delete the folder to train afresh, or train "
                "without --resume into another --run-dir."
            ) from exc
        agent.__dict__.update(loaded.__dict__)
        configure_loaded(
            agent,
            getattr(agent, "gradient_threshold", 1.0),
            getattr(agent, "actor_learning_rate", None),
            getattr(agent, "critic_learning_rate", None),
        )
        agent.load_replay_buffer(d / ES_CHECKPOINT_FILES["buffer"])
        state = pickle.loads((d / ES_CHECKPOINT_FILES["state"]).read_bytes())
        self.generation = int(state["generation"])
        self.base_seed = int(state["base_seed"])
        self.mean, self.variance = state["mean"], state["variance"]
        self.damping = float(state["damping"])
        self.best_parameters, self.best_fitness = state["best_parameters"], float(state["best_fitness"])
        self.rng = np.random.default_rng()
        self.rng.bit_generator.state = state["rng"]
        # after loading the agent (building it draws from torch's generator): the RNGs as they were
        np.random.set_state(state["numpy_global"])
        th.set_rng_state(state["torch_global"])
        agent.num_timesteps = int(state["num_timesteps"])
        agent._episode_num = int(state["episodes"])
        self.result = ESResult.load(d / ES_CHECKPOINT_FILES["result"])


def train_es(
    agent,
    env_fn: str | Callable,
    options: ESTrainingOptions | None = None,
    *,
    env_kwargs: dict | None = None,
    checkpoint_dir=None,
    resume: bool = False,
    stop_condition=None,
) -> ESResult:
    """Train ``agent`` (an SB3 TD3) with the evolution strategy; see :class:`ESTrainer`.

    ``stop_condition(agent) -> (bool, report)``, if given, is asked each time the stop criterion
    is met, with ``agent.actor`` holding the policy that would be returned: training stops only
    if it says True. Its answers are kept in ``result.info["stop_checks"]``.

    Returns the :class:`ESResult`; ``agent.actor`` then holds ``options.returned_policy``.
    In short mode (``COURSE_SHORT=1``) at most two generations of short episodes run (a few
    hundred env steps in all).
    """
    trainer = ESTrainer(
        agent, env_fn, options, env_kwargs=env_kwargs, checkpoint_dir=checkpoint_dir, stop_condition=stop_condition
    )
    return trainer.train(resume=resume)
