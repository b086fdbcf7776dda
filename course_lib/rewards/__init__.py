"""Rewards generated from requirements: penalty functions, step-response and MPC specifications."""

from .generate import PENALTY_METHODS, GeneratedReward, generate_reward_function, load_reward_function, penalty_function
from .mpc import GeneratedMPCReward, MPCSpec, generate_mpc_reward_function
from .penalties import barrier_penalty, exterior_penalty, hyperbolic_penalty
from .step_response import StepResponseMetrics, StepResponseSpec

__all__ = [
    "PENALTY_METHODS",
    "GeneratedMPCReward",
    "GeneratedReward",
    "MPCSpec",
    "StepResponseMetrics",
    "StepResponseSpec",
    "barrier_penalty",
    "exterior_penalty",
    "generate_mpc_reward_function",
    "generate_reward_function",
    "hyperbolic_penalty",
    "load_reward_function",
    "penalty_function",
]
