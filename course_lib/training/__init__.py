"""The original toolbox's training vocabulary, driving SB3 through callbacks."""

from .callbacks import CriticWarmup, TrainingMonitor, evaluate_policy_returns
from .es_rl import ESResult, ESTrainer, ESTrainingOptions, train_es
from .options import CRITERIA, Evaluator, TrainingOptions
from .results import TrainingResult
from .train import SHORT_MODE_STEPS, CheckpointError, short_mode, train

__all__ = [
    "CRITERIA",
    "CheckpointError",
    "CriticWarmup",
    "ESResult",
    "ESTrainer",
    "ESTrainingOptions",
    "SHORT_MODE_STEPS",
    "Evaluator",
    "TrainingMonitor",
    "TrainingOptions",
    "TrainingResult",
    "evaluate_policy_returns",
    "short_mode",
    "train",
    "train_es",
]
