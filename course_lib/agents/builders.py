"""Build SB3 agents from the course's YAML configs (hyperparameters are data).

Each ``course_lib/configs/<algorithm>.yaml`` maps env ids to a block with ``agent`` (SB3
constructor arguments), ``exploration`` (noise, in action units), ``gradient_threshold``,
``networks`` (actor hidden units; critic ``observation`` / ``action`` / ``joint`` paths;
``observation_divisor``, ``{index: value}``, entries the networks see divided by a constant;
``init``: ``glorot`` for the original toolbox's initialisation of every linear layer, Glorot-uniform
weights and zero biases, instead of PyTorch's; ``output_init``, see :func:`initialise_output_layers`),
``training`` and ``evaluator`` (see :mod:`course_lib.training.options`). A lesson that trains
differently on the same env has a block of its own, under the lesson's name (``Lesson.config``).
"""

from __future__ import annotations

import copy
import importlib.resources
from typing import Any

import gymnasium as gym
import numpy as np
import torch as th
import yaml
from stable_baselines3.common.noise import NormalActionNoise, OrnsteinUhlenbeckActionNoise

from .algorithms import CourseDDPG, CourseSAC, CourseTD3
from .networks import SACPathPolicy, ScaledObservation, TD3PathPolicy

__all__ = ["ALGORITHMS", "agent_algorithm", "load_config", "build_agent", "action_half_range"]

ALGORITHMS = {"td3": CourseTD3, "ddpg": CourseDDPG, "sac": CourseSAC}
#: Training methods whose agent is one of ALGORITHMS (the ES loop trains a TD3 agent).
AGENT_OF_METHOD = {"es_td3": "td3"}


def agent_algorithm(method: str) -> str:
    """The SB3 algorithm behind a lesson's training method (``"es_td3"`` -> ``"td3"``)."""
    return AGENT_OF_METHOD.get(method.lower(), method.lower())


_POLICIES = {"td3": TD3PathPolicy, "ddpg": TD3PathPolicy, "sac": SACPathPolicy}
_ACTION_UNIT_KEYS = ("target_policy_noise", "target_noise_clip")  # TD3 options given in action units


def load_config(algorithm: str, env_id: str) -> dict[str, Any]:
    """The config block of ``env_id`` (or of a lesson's own key) in ``configs/<algorithm>.yaml``
    (a deep copy)."""
    algorithm = algorithm.lower()
    try:
        text = importlib.resources.files("course_lib.configs").joinpath(f"{algorithm}.yaml").read_text()
    except FileNotFoundError:
        raise ValueError(f"No config file for algorithm {algorithm!r}; known: {sorted(ALGORITHMS)}.") from None
    configs = yaml.safe_load(text) or {}
    if env_id not in configs:
        raise KeyError(f"configs/{algorithm}.yaml has no entry for {env_id!r}; entries: {sorted(configs)}.")
    return copy.deepcopy(configs[env_id])


def action_half_range(space: gym.spaces.Box) -> np.ndarray:
    """Half-width of each action dimension: one unit of SB3's [-1, 1] scale in action units."""
    return (np.asarray(space.high, dtype=np.float64) - np.asarray(space.low, dtype=np.float64)) / 2.0


def _exploration_noise(spec: dict, space: gym.spaces.Box, dt: float | None):
    """SB3 action noise from an ``exploration`` block (std in action units)."""
    kind = spec.get("type", "gaussian").lower()
    n = space.shape[0]
    sigma = np.full(n, float(spec["std"])) / action_half_range(space)
    if kind == "gaussian":
        return NormalActionNoise(mean=np.zeros(n), sigma=sigma)
    if kind in ("ou", "ornstein-uhlenbeck", "ornstein_uhlenbeck"):
        # x += theta * (mu - x) dt + sigma sqrt(dt) N(0, 1): mean attraction theta at sample time dt
        return OrnsteinUhlenbeckActionNoise(
            mean=np.zeros(n), sigma=sigma, theta=float(spec.get("mean_attraction", 0.15)), dt=float(spec.get("dt", dt or 1e-2))
        )
    raise ValueError(f"Unknown exploration noise type {kind!r}; use 'gaussian' or 'ou'.")


def build_agent(
    algorithm: str,
    env: gym.Env,
    config: dict | None = None,
    seed: int | None = 0,
    verbose: int = 0,
    device: str = "cpu",
    algorithm_class: type | None = None,
    **agent_overrides,
):
    """An SB3 agent for ``env`` configured from ``configs/<algorithm>.yaml`` (or ``config``).

    Parameters
    ----------
    algorithm : {"td3", "ddpg", "sac"}
    env : gymnasium.Env
        The training environment (a ``gym.make`` env, so that ``env.spec.id`` finds the config).
    config : dict, optional
        A config block; by default the block of ``env.spec.id``.
    seed : int, optional
        Seeds SB3 (torch, numpy, the env's action space).
    algorithm_class : type, optional
        The class to build, a subclass of ``ALGORITHMS[algorithm]`` (default: that class), such
        as the evolution strategy's :class:`~course_lib.training.es_rl.CourseESTD3`.
    **agent_overrides
        Replace entries of the ``agent`` block, e.g. ``learning_starts=100``.
    """
    algorithm = algorithm.lower()
    if algorithm not in ALGORITHMS:
        raise ValueError(f"Unknown algorithm {algorithm!r}; choose one of {sorted(ALGORITHMS)}.")
    cls = ALGORITHMS[algorithm] if algorithm_class is None else algorithm_class
    if not (isinstance(cls, type) and issubclass(cls, ALGORITHMS[algorithm])):
        raise TypeError(f"algorithm_class must be a subclass of {ALGORITHMS[algorithm].__name__}, got {cls!r}.")
    if config is None:
        if env.spec is None:
            raise ValueError("Pass config=... or an env made with gym.make, whose spec id names its config.")
        config = load_config(algorithm, env.spec.id)
    agent_kwargs = dict(config.get("agent", {}))
    agent_kwargs.update(agent_overrides)
    half = float(np.mean(action_half_range(env.action_space)))
    for key in _ACTION_UNIT_KEYS:
        if key in agent_kwargs:
            agent_kwargs[key] = float(agent_kwargs[key]) / half
    actor_lr, critic_lr = agent_kwargs.get("actor_learning_rate"), agent_kwargs.get("critic_learning_rate")
    agent_kwargs.setdefault("learning_rate", critic_lr or actor_lr or 1e-3)  # SB3's schedule: SAC's entropy coefficient
    nets = config.get("networks", {})
    policy_kwargs = dict(agent_kwargs.pop("policy_kwargs", {}))
    if "actor" in nets:
        critic = nets.get("critic", {})
        joint = critic.get("joint", [256, 256]) if isinstance(critic, dict) else list(critic)
        policy_kwargs["net_arch"] = {"pi": list(nets["actor"]), "qf": list(joint)}
        if isinstance(critic, dict) and (critic.get("observation") or critic.get("action")):
            policy_kwargs["critic_paths"] = {k: list(critic.get(k, [])) for k in ("observation", "action", "joint")}
            policy_kwargs["critic_paths"]["merge"] = critic.get("merge", "concat")
    if nets.get("observation_divisor"):
        policy_kwargs["features_extractor_class"] = ScaledObservation
        policy_kwargs["features_extractor_kwargs"] = {"divisors": dict(nets["observation_divisor"])}
    if algorithm == "sac":
        if nets.get("actor_mean_head"):
            policy_kwargs["mean_head"] = list(nets["actor_mean_head"])
        if nets.get("actor_std") == "softplus":
            policy_kwargs["softplus_std"] = True
        elif nets.get("actor_std") == "softplus_no_relu":
            policy_kwargs["softplus_std"] = "no_relu"
    if "exploration" in config and algorithm in ("td3", "ddpg"):
        u = env.unwrapped
        dt = getattr(u, "SAMPLE_TIME", None) or getattr(u, "Ts", None)  # the agent's sample time (s)
        agent_kwargs["action_noise"] = _exploration_noise(config["exploration"], env.action_space, dt)
    agent_kwargs["gradient_threshold"] = config.get("gradient_threshold", 1.0)
    model = cls(_POLICIES[algorithm], env, policy_kwargs=policy_kwargs, seed=seed, verbose=verbose, device=device, **agent_kwargs)
    init = nets.get("init", "torch")
    if init == "glorot":
        initialise_glorot(model)
    elif init != "torch":
        raise ValueError(f"networks.init must be 'torch' (PyTorch's default) or 'glorot' (the toolbox's), got {init!r}.")
    if nets.get("output_init"):
        initialise_output_layers(model, float(nets["output_init"]))
    l2 = config.get("l2_regularization") or {}
    unknown = set(l2) - {"actor", "critic"}
    if unknown:
        raise ValueError(f"l2_regularization takes 'actor' and 'critic' factors, got {sorted(unknown)}.")
    for name, factor in l2.items():
        for group in getattr(model, name).optimizer.param_groups:
            group["weight_decay"] = float(factor)  # Adam's L2 term: the original's L2RegularizationFactor
    return model


def _networks(model) -> list[th.nn.Module]:
    """The actor and each critic of an SB3 TD3/DDPG/SAC model (not their targets)."""
    return [model.actor] + list(getattr(model.critic, "q_networks", []) or [])


def _sync_targets(model) -> None:
    for online, target in (("actor", "actor_target"), ("critic", "critic_target")):
        if getattr(model, target, None) is not None:
            getattr(model, target).load_state_dict(getattr(model, online).state_dict())


def initialise_glorot(model) -> None:
    """Every linear layer of the actor and of each critic drawn as the original toolbox draws a
    ``fullyConnectedLayer``: Glorot-uniform weights, ``U(-sqrt(6 / (fan_in + fan_out)), ...)``,
    and zero biases (PyTorch draws both in ``+/- 1 / sqrt(fan_in)``, which puts the kinks of a
    narrow action path anywhere in the action range). The target networks are synchronised
    afterwards. Draws from torch's global generator, in module order."""
    with th.no_grad():
        for net in _networks(model):
            for layer in net.modules():
                if isinstance(layer, th.nn.Linear):
                    th.nn.init.xavier_uniform_(layer.weight)
                    if layer.bias is not None:
                        th.nn.init.zeros_(layer.bias)
    _sync_targets(model)


def initialise_output_layers(model, half_width: float) -> None:
    """Draw the last linear layer of the actor and of each critic uniformly in ``+/- half_width``
    (the original networks' ``2 * 5e-3 * (rand - 0.5)``, after the DDPG paper): the actor starts
    with actions near 0 instead of saturating its tanh, the critics with Q-values near 0. The
    target networks are synchronised afterwards."""

    def last_linear(module):
        return [m for m in module.modules() if isinstance(m, th.nn.Linear)][-1]

    with th.no_grad():
        for net in _networks(model):
            layer = last_linear(net)
            layer.weight.uniform_(-half_width, half_width)
            layer.bias.uniform_(-half_width, half_width)
    _sync_targets(model)
