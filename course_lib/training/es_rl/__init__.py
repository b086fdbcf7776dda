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
SaveAgentCriteria / Value / Directory          ``save_agent_criteria`` / ``_value`` / ``_directory``
(a Ray cluster)                                ``ray_address`` (with ``parallel_backend="ray"``)
=============================================  ===================================================

The package's parts:

- :mod:`~course_lib.training.es_rl.cem`: :class:`DiagonalCEM`, the distribution as an ask/tell
  object, and the population update methods (:func:`cem_weights`, :func:`select_elite`,
  :func:`update_distribution`, :func:`decay_damping`);
- :mod:`~course_lib.training.es_rl.problem`: the actor parameters as the search space (vectors in
  and out of the actor, the initial variance, episode seeds, the shared buffer, CEM-RL's step);
- :mod:`~course_lib.training.es_rl.algorithm`: :class:`ESTD3`, the TD3 whose ``learn()`` runs
  the generations, the course's :class:`CourseESTD3` and :class:`CourseESDDPG` with
  :func:`build_es_agent`, and :class:`SearchState`;
- :mod:`~course_lib.training.es_rl.trainer`: :func:`train_es`, :class:`ESTrainer` and
  :class:`GenerationMonitor` (options, history, checkpoints and resume);
- :mod:`~course_lib.training.es_rl.options` and :mod:`~course_lib.training.es_rl.result`:
  :class:`ESTrainingOptions` and :class:`ESResult`.

The population is evaluated by the workers of :mod:`course_lib.training.es_rl.workers`; the figures
are in :mod:`course_lib.viz.plots` (:func:`~course_lib.viz.plots.plot_es_fitness`,
:func:`~course_lib.viz.plots.plot_es_progress`).
"""

from __future__ import annotations

from ..._lazy import lazy_names

__all__ = [
    "UPDATE_METHODS",
    "ES_CRITERIA",
    "RETURNED_POLICIES",
    "ES_CHECKPOINT_FILES",
    "DiagonalCEM",
    "ES_ALGORITHMS",
    "CourseESDDPG",
    "CourseESTD3",
    "ESTD3",
    "ESResult",
    "ESTrainer",
    "ESTrainingOptions",
    "GenerationMonitor",
    "SearchState",
    "bias_mask",
    "build_es_agent",
    "cem_weights",
    "decay_damping",
    "effective_options",
    "elite_size",
    "es_criterion_value",
    "initial_variance",
    "select_elite",
    "step_budget",
    "train_es",
    "update_distribution",
]

#: Each name of :data:`__all__` and the module (of this package) it is imported from: they load at
#: their first use (PEP 562), so that an evaluation worker, which imports
#: :mod:`~course_lib.training.es_rl.evaluators` (and :mod:`~course_lib.training.es_rl.runner`), imports
#: neither the ES loop (:mod:`~course_lib.training.es_rl.algorithm`, :mod:`~course_lib.training.es_rl.trainer`)
#: nor the SB3 training code they import.
_LAZY = {
    **dict.fromkeys(
        ("ES_ALGORITHMS", "CourseESDDPG", "CourseESTD3", "ESTD3", "SearchState", "build_es_agent", "step_budget"), "algorithm"
    ),
    **dict.fromkeys(
        ("UPDATE_METHODS", "DiagonalCEM", "cem_weights", "decay_damping", "elite_size", "select_elite", "update_distribution"),
        "cem",
    ),
    **dict.fromkeys(("ES_CRITERIA", "RETURNED_POLICIES", "ESTrainingOptions"), "options"),
    **dict.fromkeys(("bias_mask", "initial_variance"), "problem"),
    **dict.fromkeys(("ESResult", "es_criterion_value"), "result"),
    **dict.fromkeys(("ES_CHECKPOINT_FILES", "ESTrainer", "GenerationMonitor", "effective_options", "train_es"), "trainer"),
}
assert set(_LAZY) == set(__all__)


__getattr__, __dir__ = lazy_names(__name__, _LAZY)
