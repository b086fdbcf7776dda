"""The plain PyTorch update of ``updates.py`` (:class:`PlainUpdate`): the agent's networks and
losses written out in the style of CleanRL, with plain Adam and batches drawn from tensors in
memory; and the FLOP count of one update's matrix products (:func:`update_flops`, counted as
``updates.py``'s docstring says) with the lesson's largest layer (:func:`largest_layer`)."""

from __future__ import annotations

import copy
import math

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn


# ------------------------------------------------------------------------ the plain update
def linears(module: nn.Module) -> list[nn.Linear]:
    """The ``nn.Linear`` layers of ``module``, in order."""
    return [m for m in module.modules() if isinstance(m, nn.Linear)]


def chain_flops(layers: list[nn.Linear], batch: int, params_grad: bool, input_grad: bool) -> tuple[int, int]:
    """Forward and backward FLOPs of a chain of Linear layers (see the module docstring)."""
    forward = backward = 0
    for layer in layers:
        flops = 2 * batch * layer.in_features * layer.out_features
        forward += flops
        backward += flops * (int(params_grad) + int(input_grad))
        input_grad = input_grad or params_grad
    return forward, backward


class PlainQ(nn.Module):
    """Q(s, a) with the layers of one of the agent's Q-networks: a course ``PathQNetwork``
    (observation and action paths, joined by concatenation or addition, ReLU, trunk) or SB3's
    stock MLP on ``[s, a]``. Takes the observation and the action apart."""

    def __init__(self, q_net: nn.Module):
        super().__init__()
        q_net = copy.deepcopy(q_net)
        self.has_paths = bool(getattr(q_net, "has_paths", False))
        if hasattr(q_net, "trunk"):
            self.observation_path, self.action_path, self.trunk = q_net.observation_path, q_net.action_path, q_net.trunk
            self.merge = q_net.merge
        else:  # SB3's stock critic: one Sequential on the concatenation
            self.observation_path, self.action_path, self.trunk = nn.Sequential(), nn.Sequential(), q_net
            self.merge = "concat"

    def forward(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        if self.merge == "add":
            return self.trunk(self.observation_path(obs) + self.action_path(action))
        return self.trunk(torch.cat([self.observation_path(obs), self.action_path(action)], dim=1))

    def flops(self, batch: int, params_grad: bool, action_grad: bool) -> tuple[int, int]:
        obs = chain_flops(linears(self.observation_path), batch, params_grad, False)
        act = chain_flops(linears(self.action_path), batch, params_grad, action_grad)
        trunk = chain_flops(linears(self.trunk), batch, params_grad, (params_grad and self.has_paths) or action_grad)
        return tuple(sum(parts) for parts in zip(obs, act, trunk, strict=True))


class PlainDeterministicActor(nn.Module):
    """The TD3/DDPG actor: its ``mu`` layers (Linear, ReLU, ..., Tanh)."""

    def __init__(self, actor: nn.Module):
        super().__init__()
        self.mu = copy.deepcopy(actor.mu)

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        return self.mu(obs)

    def flops(self, batch: int, params_grad: bool) -> tuple[int, int]:
        return chain_flops(linears(self.mu), batch, params_grad, False)


LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0  # SB3's clamp of the SAC actor's log std
HALF_LOG_2PI = 0.5 * math.log(2 * math.pi)


class PlainGaussianActor(nn.Module):
    """The SAC actor: latent layers, mean head and log-std head (a Linear, or the course's
    ``Linear -> ReLU -> softplus`` standard deviation), a tanh-squashed Gaussian sample and its
    log-probability, written out (the density of the normal, less ``log(1 - tanh^2 + 1e-6)``)."""

    def __init__(self, actor: nn.Module):
        super().__init__()
        self.latent_pi, self.mu = copy.deepcopy(actor.latent_pi), copy.deepcopy(actor.mu)
        head = actor.log_std
        self.softplus = hasattr(head, "linear")  # course_lib.agents.networks.SoftplusLogStd
        self.log_std = copy.deepcopy(head.linear if self.softplus else head)
        self.relu, self.eps = getattr(head, "relu", False), getattr(head, "eps", 0.0)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        latent = self.latent_pi(obs)
        mean, z = self.mu(latent), self.log_std(latent)
        log_std = torch.log(F.softplus(torch.relu(z) if self.relu else z) + self.eps) if self.softplus else z
        log_std = log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)
        noise = torch.randn_like(mean)
        action = torch.tanh(mean + log_std.exp() * noise)
        log_prob = (-0.5 * noise.square() - log_std - HALF_LOG_2PI).sum(dim=1) - torch.log(1 - action.square() + 1e-6).sum(dim=1)
        return action, log_prob.unsqueeze(1)

    def flops(self, batch: int, params_grad: bool) -> tuple[int, int]:
        latent = chain_flops(linears(self.latent_pi), batch, params_grad, False)
        mean = chain_flops(linears(self.mu), batch, params_grad, params_grad)
        log_std = chain_flops([self.log_std], batch, params_grad, params_grad)
        return tuple(sum(parts) for parts in zip(latent, mean, log_std, strict=True))


def _adam(params, optimizer: torch.optim.Optimizer) -> torch.optim.Adam:
    """Plain Adam with the learning rate and weight decay of ``optimizer``'s first group."""
    group = optimizer.param_groups[0]
    return torch.optim.Adam(params, lr=float(group["lr"]), weight_decay=float(group.get("weight_decay", 0.0)))


def _targets(algorithm: str, agent) -> tuple[nn.Module | None, list[PlainQ]]:
    actor_target = PlainDeterministicActor(agent.actor_target) if algorithm != "sac" else None
    return actor_target, [PlainQ(q) for q in agent.critic_target.q_networks]


class PlainUpdate:
    """One lesson's update in plain PyTorch, built from the agent's networks and settings.

    ``step()`` makes one update and returns its losses (detached tensors); the data are the
    agent's replay buffer as it stands, copied into tensors (observations that the agent's
    features extractor divides by constants are divided once, here).
    """

    def __init__(self, agent, algorithm: str):
        self.algorithm = algorithm
        self.batch = int(agent.batch_size)
        self.gamma, self.tau = float(agent.gamma), float(agent.tau)
        self.data = replay_tensors(agent)
        self.size = self.data[0].shape[0]
        self.critics = [PlainQ(q) for q in agent.critic.q_networks]
        self.actor_target, self.critic_targets = _targets(algorithm, agent)
        critic_params = [p for q in self.critics for p in q.parameters()]
        self.critic_optimizer = _adam(critic_params, agent.critic.optimizer)
        self.updates = 0
        if algorithm == "sac":
            self.actor = PlainGaussianActor(agent.actor)
            self.log_alpha = None
            if agent.ent_coef_optimizer is not None:
                self.log_alpha = agent.log_ent_coef.detach().clone().requires_grad_(True)
                self.alpha_optimizer = _adam([self.log_alpha], agent.ent_coef_optimizer)
                self.target_entropy = float(agent.target_entropy)
            else:
                self.alpha = agent.ent_coef_tensor.detach().clone()
            self.target_pairs = self._pairs(self.critics, self.critic_targets)
            self.target_update_interval = int(agent.target_update_interval)
        else:
            self.actor = PlainDeterministicActor(agent.actor)
            self.policy_delay = int(agent.policy_delay)
            self.noise, self.noise_clip = float(agent.target_policy_noise), float(agent.target_noise_clip)
            self.target_pairs = self._pairs([*self.critics, self.actor], [*self.critic_targets, self.actor_target])
        self.actor_optimizer = _adam(self.actor.parameters(), agent.actor.optimizer)

    @staticmethod
    def _pairs(online: list[nn.Module], target: list[nn.Module]) -> list[tuple[torch.Tensor, torch.Tensor]]:
        return [(p, t) for o, g in zip(online, target, strict=True) for p, t in zip(o.parameters(), g.parameters(), strict=True)]

    def sample(self) -> tuple[torch.Tensor, ...]:
        index = torch.randint(0, self.size, (self.batch,))
        return tuple(t[index] for t in self.data)

    @torch.no_grad()
    def polyak(self) -> None:
        for param, target in self.target_pairs:
            target.lerp_(param, self.tau)

    def step(self) -> dict[str, torch.Tensor]:
        return self._sac() if self.algorithm == "sac" else self._td3()

    def _td3(self) -> dict[str, torch.Tensor]:
        self.updates += 1
        obs, actions, next_obs, dones, rewards = self.sample()
        with torch.no_grad():
            next_actions = self.actor_target(next_obs)
            if self.noise > 0:
                noise = (torch.randn_like(actions) * self.noise).clamp(-self.noise_clip, self.noise_clip)
                next_actions = (next_actions + noise).clamp(-1, 1)
            next_q = torch.min(torch.cat([q(next_obs, next_actions) for q in self.critic_targets], dim=1), dim=1, keepdim=True)[0]
            target = rewards + (1 - dones) * self.gamma * next_q
        critic_loss = sum(F.mse_loss(q(obs, actions), target) for q in self.critics)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()
        losses = {"critic": critic_loss.detach()}
        if self.updates % self.policy_delay == 0:
            actor_loss = -self.critics[0](obs, self.actor(obs)).mean()
            self.actor_optimizer.zero_grad()
            actor_loss.backward()
            self.actor_optimizer.step()
            self.polyak()
            losses["actor"] = actor_loss.detach()
        return losses

    def _sac(self) -> dict[str, torch.Tensor]:
        self.updates += 1
        obs, actions, next_obs, dones, rewards = self.sample()
        actions_pi, log_prob = self.actor(obs)
        losses = {}
        if self.log_alpha is not None:
            alpha = self.log_alpha.detach().exp()
            alpha_loss = -(self.log_alpha * (log_prob + self.target_entropy).detach()).mean()
            self.alpha_optimizer.zero_grad()
            alpha_loss.backward()
            self.alpha_optimizer.step()
            losses["entropy coefficient"] = alpha_loss.detach()
        else:
            alpha = self.alpha
        with torch.no_grad():
            next_actions, next_log_prob = self.actor(next_obs)
            next_q = torch.min(torch.cat([q(next_obs, next_actions) for q in self.critic_targets], dim=1), dim=1, keepdim=True)[0]
            target = rewards + (1 - dones) * self.gamma * (next_q - alpha * next_log_prob)
        critic_loss = 0.5 * sum(F.mse_loss(q(obs, actions), target) for q in self.critics)
        self.critic_optimizer.zero_grad()
        critic_loss.backward()
        self.critic_optimizer.step()
        q_pi = torch.min(torch.cat([q(obs, actions_pi) for q in self.critics], dim=1), dim=1, keepdim=True)[0]
        actor_loss = (alpha * log_prob - q_pi).mean()
        self.actor_optimizer.zero_grad()
        actor_loss.backward()
        self.actor_optimizer.step()
        if (self.updates - 1) % self.target_update_interval == 0:
            self.polyak()
        losses.update(critic=critic_loss.detach(), actor=actor_loss.detach())
        return losses


def replay_tensors(agent) -> tuple[torch.Tensor, ...]:
    """``(obs, actions, next_obs, dones, rewards)`` of the agent's replay buffer as float32
    tensors (one row per stored step; dones that were time-outs count as not done, as SB3's)."""
    rb = agent.replay_buffer
    n = rb.buffer_size if rb.full else rb.pos
    scale = getattr(agent.actor.features_extractor, "scale", None)

    def tensor(array) -> torch.Tensor:
        return torch.tensor(np.asarray(array[:n, 0], dtype=np.float32))

    obs, next_obs = tensor(rb.observations), tensor(rb.next_observations)
    if scale is not None:
        obs, next_obs = obs * scale, next_obs * scale
    dones = (tensor(rb.dones) * (1 - tensor(rb.timeouts))).reshape(-1, 1)
    return obs, tensor(rb.actions), next_obs, dones, tensor(rb.rewards).reshape(-1, 1)


# ---------------------------------------------------------------------------- FLOP limit
def update_flops(plain: PlainUpdate) -> float:
    """FLOPs of the matrix products of one update, forward and backward (averaged over
    ``policy_delay`` updates for TD3 and DDPG; see the module docstring)."""
    b = plain.batch
    passes: list[tuple[int, int]] = [q.flops(b, False, False) for q in plain.critic_targets]  # targets
    passes += [q.flops(b, True, False) for q in plain.critics]  # critics on the batch's actions
    if plain.algorithm == "sac":
        passes.append(plain.actor.flops(b, False))  # next actions
        passes.append(plain.actor.flops(b, True))  # actions for the actor's loss
        passes += [q.flops(b, True, True) for q in plain.critics]  # Q of those actions
        return float(sum(f + g for f, g in passes))
    passes.append(plain.actor_target.flops(b, False))
    delayed = [plain.actor.flops(b, True), plain.critics[0].flops(b, True, True)]
    return float(sum(f + g for f, g in passes) + sum(f + g for f, g in delayed) / plain.policy_delay)


def largest_layer(plain: PlainUpdate) -> tuple[int, int]:
    """``(in, out)`` of the lesson's Linear layer with the most weights."""
    layers = [layer for net in [plain.actor, *plain.critics] for layer in linears(net)]
    best = max(layers, key=lambda layer: layer.in_features * layer.out_features)
    return best.in_features, best.out_features
