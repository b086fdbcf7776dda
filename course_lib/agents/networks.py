"""The seeds' network shapes, expressed as SB3 policies.

The original examples build critics with two input paths: the observation goes through its own
fully connected layers, the action through its own, and the two are joined (concatenated, or
added as the walking-robot examples' addition layer does) and passed through a common trunk to
one Q-value. SB3's stock critic is a single MLP on
``[observation, action]``; :class:`PathQNetwork` adds the two paths, and the ``*PathPolicy``
classes below plug it into TD3 / DDPG / SAC through ``make_critic``, SB3's extension point.
With both paths empty the network is exactly the stock MLP critic.
"""

from __future__ import annotations

from typing import Any

import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BaseModel, ContinuousCritic
from stable_baselines3.common.torch_layers import BaseFeaturesExtractor
from stable_baselines3.sac.policies import SACPolicy
from stable_baselines3.td3.policies import TD3Policy
from torch import nn

__all__ = [
    "ScaledObservation",
    "CriticPaths",
    "PathQNetwork",
    "PathContinuousCritic",
    "SoftplusLogStd",
    "TD3PathPolicy",
    "SACPathPolicy",
    "describe",
]


def _mlp(sizes: list[int], activate_last: bool) -> list[nn.Module]:
    layers: list[nn.Module] = []
    for i, (n_in, n_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
        layers.append(nn.Linear(n_in, n_out))
        if i < len(sizes) - 2 or activate_last:
            layers.append(nn.ReLU())
    return layers


MERGES = ("concat", "add")


class ScaledObservation(BaseFeaturesExtractor):
    """The observation with some entries divided by fixed constants, before the networks see it.

    ``divisors`` maps observation indices to the value that reads as 1: a ball's mass of
    0.0027 kg divided by 0.0027 is an input of order 1, where the raw value would be nearly
    invisible next to the other inputs. The divisors are a buffer of the module (saved with the
    agent, never trained); the other entries pass unchanged.
    """

    def __init__(self, observation_space: spaces.Box, divisors: dict[int, float]):
        n = int(spaces.utils.flatdim(observation_space))
        super().__init__(observation_space, features_dim=n)
        scale = th.ones(n)
        for index, value in divisors.items():
            index, value = int(index), float(value)
            if not 0 <= index < n:
                raise ValueError(f"observation_divisor: index {index} is outside the {n}-entry observation.")
            if not value > 0:
                raise ValueError(f"observation_divisor: entry {index} must be divided by a positive value, got {value}.")
            scale[index] = 1.0 / value
        self.register_buffer("scale", scale)
        self.divisors = {int(k): float(v) for k, v in divisors.items()}

    def forward(self, observations: th.Tensor) -> th.Tensor:
        return th.flatten(observations, start_dim=1) * self.scale


class CriticPaths(dict):
    """``{"observation": [...], "action": [...], "joint": [...], "merge": "concat" | "add"}``:
    hidden units of each part and how the two paths are joined."""

    def __init__(self, observation=(), action=(), joint=(256, 256), merge="concat"):
        if merge not in MERGES:
            raise ValueError(f"critic merge must be one of {MERGES}, got {merge!r}.")
        super().__init__(observation=list(observation), action=list(action), joint=list(joint), merge=merge)


class PathQNetwork(nn.Module):
    """Q(s, a) with separate observation and action paths joined before a common trunk.

    ``observation`` -> Linear layers (ReLU between them, none after the last) ->|
                                                            concat or add -> ReLU -> trunk -> Q
    ``action``      -> Linear layers (ReLU between them, none after the last) ->|

    With both paths empty the raw observation and action are concatenated and fed to the trunk
    (``joint`` hidden layers with ReLU, then one linear output unit).

    ``merge="add"`` sums the two paths (they must end in the same width), as the original's
    addition layer: ``Q = w . relu(f(s) + g(a))`` then needs no joint layer. Concatenated paths
    with no joint layer would give ``Q = w1 . relu(f(s)) + w2 . relu(g(a))``, a Q-value whose best
    action is the same in every state; that combination raises ``ValueError``.
    """

    def __init__(self, obs_dim: int, action_dim: int, observation=(), action=(), joint=(256, 256), merge="concat"):
        super().__init__()
        self.obs_dim, self.action_dim = obs_dim, action_dim
        self.observation_path = nn.Sequential(*_mlp([obs_dim, *observation], activate_last=False))
        self.action_path = nn.Sequential(*_mlp([action_dim, *action], activate_last=False))
        self.has_paths = bool(observation or action)
        self.merge = merge
        widths = (observation[-1] if observation else obs_dim, action[-1] if action else action_dim)
        if merge == "add":
            if widths[0] != widths[1]:
                raise ValueError(f"merge='add' needs paths of the same width, got {widths[0]} and {widths[1]}.")
            joined = widths[0]
        elif merge == "concat":
            if self.has_paths and not joint:
                raise ValueError(
                    "Concatenated critic paths with no joint layer make Q(s, a) = f(s) + g(a): the best action "
                    "would not depend on the state. Add a joint layer or use merge='add'."
                )
            joined = widths[0] + widths[1]
        else:
            raise ValueError(f"merge must be one of {MERGES}, got {merge!r}.")
        trunk = [nn.ReLU()] if self.has_paths else []
        trunk += _mlp([joined, *joint, 1], activate_last=False)
        self.trunk = nn.Sequential(*trunk)

    def forward(self, obs_action: th.Tensor) -> th.Tensor:
        # SB3's critic passes [features, actions] concatenated; split them back into the two paths.
        obs, act = obs_action[:, : self.obs_dim], obs_action[:, self.obs_dim :]
        if self.merge == "add":
            return self.trunk(self.observation_path(obs) + self.action_path(act))
        return self.trunk(th.cat([self.observation_path(obs), self.action_path(act)], dim=1))


class PathContinuousCritic(ContinuousCritic):
    """SB3's twin critic with :class:`PathQNetwork` Q-networks (each initialised independently)."""

    def __init__(self, *args, paths: dict, **kwargs):
        super().__init__(*args, **kwargs)
        features_dim = kwargs["features_dim"]
        action_dim = self.action_space.shape[0]
        self.q_networks = []
        for idx in range(self.n_critics):
            q_net = PathQNetwork(features_dim, action_dim, **paths)
            self.add_module(f"qf{idx}", q_net)  # replaces the stock MLP of the same name
            self.q_networks.append(q_net)


class _PathPolicyMixin:
    """Adds a ``critic_paths`` argument and builds the critic from it."""

    def _init_paths(self, critic_paths: dict | None) -> None:
        self.critic_paths = dict(CriticPaths(**critic_paths)) if critic_paths else None

    def make_critic(self, features_extractor=None):
        if self.critic_paths is None:
            return super().make_critic(features_extractor)
        critic_kwargs = self._update_features_extractor(self.critic_kwargs, features_extractor)
        return PathContinuousCritic(**critic_kwargs, paths=self.critic_paths).to(self.device)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data["critic_paths"] = self.critic_paths
        return data

    def set_training_mode(self, mode: bool) -> None:
        """Put the actor and the critic in training (``True``) or evaluation mode, as SB3's
        policy does, with the same effect: ``training = mode`` on every module of the actor and
        the critic, and on the policy (the targets keep theirs).

        SB3 switches three times per environment step (acting, collecting, training), and
        ``Module.train`` walks the module tree, setting each flag through ``Module.__setattr__``:
        60-140 us a switch for these policies. This sets the same flags directly. A module with a
        ``train`` or ``set_training_mode`` of its own (none of the course's) is switched by SB3's
        way instead.
        """
        parts = (self.actor, self.critic)
        modules = [module for part in parts for module in part.modules()]
        plain = all(type(part).set_training_mode is BaseModel.set_training_mode for part in parts) and all(
            type(module).train is nn.Module.train for module in modules
        )
        if not plain:
            super().set_training_mode(mode)
            return
        mode = bool(mode)
        for module in (*modules, self):
            object.__setattr__(module, "training", mode)  # what Module.train sets, without its __setattr__


class TD3PathPolicy(_PathPolicyMixin, TD3Policy):
    """TD3/DDPG policy whose critic has observation and action paths (``critic_paths``)."""

    def __init__(self, *args, critic_paths: dict | None = None, **kwargs):
        self._init_paths(critic_paths)
        super().__init__(*args, **kwargs)


class SoftplusLogStd(nn.Module):
    """A standard-deviation head ``Linear -> ReLU -> softplus``, returned as a log std.

    SB3's Gaussian actor expects ``log_std`` from its head; the originals compute the standard
    deviation with a softplus layer. This head computes that standard deviation and hands SB3
    its logarithm (SB3 then clamps it to [-20, 2] and exponentiates it back).
    """

    def __init__(self, in_features: int, action_dim: int, eps: float = 1e-6, relu: bool = True):
        super().__init__()
        self.linear = nn.Linear(in_features, action_dim)
        self.eps = eps
        self.relu = relu  # the original's ReLU before the softplus keeps the std >= ln 2

    def forward(self, latent: th.Tensor) -> th.Tensor:
        z = self.linear(latent)
        std = nn.functional.softplus(th.relu(z) if self.relu else z) + self.eps
        return th.log(std)


class SACPathPolicy(_PathPolicyMixin, SACPolicy):
    """SAC policy whose critic has observation and action paths (``critic_paths``), and whose
    actor optionally has a hidden mean head (``mean_head``) and a softplus std head:
    ``softplus_std=True`` is the original's ``Linear -> ReLU -> softplus`` (std >= ln 2),
    ``"no_relu"`` is ``Linear -> softplus``, which lets the policy become precise."""

    def __init__(
        self,
        *args,
        critic_paths: dict | None = None,
        mean_head: list[int] | None = None,
        softplus_std: bool | str = False,
        **kwargs,
    ):
        self._init_paths(critic_paths)
        self.mean_head = list(mean_head or [])
        self.softplus_std = softplus_std  # False, True (Linear-ReLU-softplus) or "no_relu"
        super().__init__(*args, **kwargs)

    def make_actor(self, features_extractor=None):
        actor = super().make_actor(features_extractor)
        latent = actor.mu.in_features
        action_dim = actor.mu.out_features
        if self.mean_head:
            actor.mu = nn.Sequential(
                *_mlp([latent, *self.mean_head], activate_last=True), nn.Linear(self.mean_head[-1], action_dim)
            ).to(self.device)
        if self.softplus_std:
            relu = self.softplus_std != "no_relu"
            actor.log_std = SoftplusLogStd(latent, action_dim, relu=relu).to(self.device)
        return actor

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(mean_head=self.mean_head, softplus_std=self.softplus_std)
        return data


def describe(module: nn.Module, name: str | None = None) -> str:
    """A short printed summary: each layer with its learnable parameter count, and the total."""
    lines = [f"{name or type(module).__name__}"]
    total = 0
    for layer_name, layer in module.named_modules():
        if isinstance(layer, nn.Linear):
            n = sum(p.numel() for p in layer.parameters())
            total += n
            lines.append(f"  {layer_name:<28} Linear({layer.in_features:>4} -> {layer.out_features:<4})  {n:>8,d}")
        elif isinstance(layer, (nn.ReLU, nn.Tanh)) and layer_name:
            lines.append(f"  {layer_name:<28} {type(layer).__name__}")
    lines.append(f"  learnable parameters: {total:,d} ({total // 100 / 10:.1f}k)")  # 18,577 -> 18.5k
    return "\n".join(lines)
