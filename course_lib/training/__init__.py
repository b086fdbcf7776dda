"""The original toolbox's training vocabulary, driving SB3 through callbacks.

One layer for both training paths: :func:`train` (one SB3 off-policy agent, episode by episode)
and :func:`train_es` (the evolution strategy, generation by generation, as the SB3 algorithm
:class:`ESTD3`) share the options (:class:`~course_lib.training.options.CommonOptions`), the
result (:class:`~course_lib.training.results.RunResult`), the training monitor
(:class:`~course_lib.training.callbacks.RunMonitor`) and the checkpoints
(:mod:`course_lib.training.checkpoints`).
"""

from .callbacks import RunMonitor, TrainingMonitor, evaluate_policy_returns
from .checkpoints import CheckpointError, restore_agent
from .es_rl import ESTD3, DiagonalCEM, ESResult, ESTrainer, ESTrainingOptions, GenerationMonitor, train_es
from .options import CRITERIA, CommonOptions, Evaluator, TrainingOptions
from .results import RunResult, TrainingResult
from .train import SHORT_MODE_STEPS, is_short_mode, short_mode, train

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
    "evaluate_policy_returns",
    "is_short_mode",
    "restore_agent",
    "short_mode",
    "train",
    "train_es",
]
