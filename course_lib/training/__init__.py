"""The original toolbox's training vocabulary, driving SB3 through callbacks.

One layer for both training paths: :func:`train` (one SB3 off-policy agent, episode by episode)
and :func:`train_es` (the evolution strategy, generation by generation, as the SB3 algorithm
:class:`ESTD3`) share the options (:class:`~course_lib.training.options.CommonOptions`), the
result (:class:`~course_lib.training.results.RunResult`), the training monitor
(:class:`~course_lib.training.callbacks.RunMonitor`) and the checkpoints
(:mod:`course_lib.training.checkpoints`).

The names below load from their modules at their first use (PEP 562), so that importing a
module of this package imports only what that module needs: an ES evaluation worker, which
imports :mod:`course_lib.training.es_rl.evaluators`, gets neither :mod:`~course_lib.training.sb3_loop`
nor :mod:`~course_lib.training.callbacks` (``tests/test_es_rl.py`` checks it).
"""

from __future__ import annotations

from .._lazy import lazy_names

__all__ = [
    "CRITERIA",
    "CheckpointError",
    "CommonOptions",
    "DiagonalCEM",
    "ESResult",
    "ESTD3",
    "ESTrainer",
    "ESTrainingOptions",
    "Evaluator",
    "GenerationMonitor",
    "RunMonitor",
    "RunResult",
    "SHORT_MODE_STEPS",
    "TrainingMonitor",
    "TrainingOptions",
    "TrainingResult",
    "build_es_agent",
    "evaluate_policy_returns",
    "is_short_mode",
    "restore_agent",
    "short_mode",
    "train",
    "train_es",
]

#: Each name of :data:`__all__` and the module (of this package) it is imported from.
_LAZY = {
    **dict.fromkeys(("RunMonitor", "TrainingMonitor", "evaluate_policy_returns"), "callbacks"),
    **dict.fromkeys(("CheckpointError", "restore_agent"), "checkpoints"),
    **dict.fromkeys(
        ("ESTD3", "DiagonalCEM", "ESResult", "ESTrainer", "ESTrainingOptions", "GenerationMonitor", "build_es_agent", "train_es"),
        "es_rl",
    ),
    **dict.fromkeys(("CRITERIA", "CommonOptions", "Evaluator", "TrainingOptions"), "options"),
    **dict.fromkeys(("RunResult", "TrainingResult"), "results"),
    **dict.fromkeys(("SHORT_MODE_STEPS", "is_short_mode", "short_mode", "train"), "sb3_loop"),
}
assert set(_LAZY) == set(__all__)


__getattr__, __dir__ = lazy_names(__name__, _LAZY)
