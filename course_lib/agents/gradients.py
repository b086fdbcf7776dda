"""Per-parameter gradient threshold, as the original toolbox applies it.

The original clips the gradient of *each learnable parameter* (each weight matrix and each
bias vector on its own) to an L2 norm of at most ``GradientThreshold`` before the optimiser
step. SB3's off-policy algorithms have no such option, so we attach a step pre-hook to the
optimisers: every ``optimizer.step()`` first rescales each parameter's gradient whose norm
exceeds the threshold. No training loop is forked.
"""

from __future__ import annotations

import math

import torch as th

__all__ = ["clip_each_parameter", "apply_gradient_threshold", "optimizers_of"]

_HOOK_ATTR = "_course_gradient_threshold"


@th.no_grad()
def clip_each_parameter(params, threshold: float) -> None:
    """Scale each parameter's gradient down to L2 norm ``threshold`` where it is larger."""
    for p in params:
        if p.grad is None:
            continue
        norm = th.linalg.vector_norm(p.grad)
        if norm > threshold:
            p.grad.mul_(threshold / (norm + 1e-12))


def optimizers_of(model) -> dict[str, th.optim.Optimizer]:
    """The actor and critic optimisers of an SB3 TD3/DDPG/SAC model."""
    policy = model.policy
    found = {}
    for name in ("actor", "critic"):
        part = getattr(policy, name, None)
        opt = getattr(part, "optimizer", None)
        if opt is not None:
            found[name] = opt
    if not found:
        raise TypeError(f"{type(model).__name__} has no actor/critic optimisers to apply a gradient threshold to.")
    return found


def apply_gradient_threshold(model, threshold: float | None = 1.0):
    """Clip each learnable parameter's gradient to ``threshold`` (L2) in every update of ``model``.

    Idempotent: calling it again replaces the previous threshold. ``None`` or ``inf`` removes it.
    Call it again after ``Model.load`` (which builds new optimisers); the course's loaders do.
    """
    if threshold is not None and not (threshold > 0):
        raise ValueError(f"gradient threshold must be positive, got {threshold}.")
    for opt in optimizers_of(model).values():
        old = getattr(opt, _HOOK_ATTR, None)
        if old is not None:
            old.remove()
            setattr(opt, _HOOK_ATTR, None)
        if threshold is None or math.isinf(threshold):
            continue

        def hook(optimizer, args, kwargs, _t=float(threshold)):
            for group in optimizer.param_groups:
                clip_each_parameter(group["params"], _t)

        setattr(opt, _HOOK_ATTR, opt.register_step_pre_hook(hook))
    model.gradient_threshold = threshold
    return model


_LR_ATTR = "_course_fixed_lr"


def apply_learning_rates(model, actor: float | None = None, critic: float | None = None):
    """Give the actor and critic optimisers their own, fixed learning rates.

    SB3 sets one learning rate on every optimiser at each update; the originals use separate
    actor and critic rates. A step pre-hook sets the optimiser's rate just before each step,
    so the configured rate is the one applied. ``None`` keeps SB3's shared rate.
    """
    rates = {"actor": actor, "critic": critic}
    for name, opt in optimizers_of(model).items():
        old = getattr(opt, _LR_ATTR, None)
        if old is not None:
            old.remove()
            setattr(opt, _LR_ATTR, None)
        lr = rates[name]
        if lr is None:
            continue
        if not lr > 0:
            raise ValueError(f"{name} learning rate must be positive, got {lr}.")

        def hook(optimizer, args, kwargs, _lr=float(lr)):
            for group in optimizer.param_groups:
                group["lr"] = _lr

        setattr(opt, _LR_ATTR, opt.register_step_pre_hook(hook))
        for group in opt.param_groups:
            group["lr"] = float(lr)
    model.actor_learning_rate, model.critic_learning_rate = actor, critic
    return model
