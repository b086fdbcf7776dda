"""Per-parameter gradient threshold, as the original toolbox applies it.

The original clips the gradient of *each learnable parameter* (each weight matrix and each
bias vector on its own) to an L2 norm of at most ``GradientThreshold`` before the optimiser
step. SB3's off-policy algorithms have no such option and their ``train`` steps the optimisers
itself, with no call between the backward pass and the step to override; so this is the one
place the course reaches into SB3's objects: a step pre-hook on each optimiser (torch's public
``register_step_pre_hook``) rescales each parameter's gradient whose norm exceeds the threshold
before every ``optimizer.step()``. No training loop is forked.
"""

from __future__ import annotations

import math

import torch as th

__all__ = ["clip_each_parameter", "apply_gradient_threshold", "optimizers_of"]

_HOOK_ATTR = "_course_gradient_threshold"


@th.no_grad()
def clip_each_parameter(params, threshold: float) -> None:
    """Scale each parameter's gradient down to L2 norm ``threshold`` where it is larger.

    Each gradient ``g`` with ``||g|| > threshold`` becomes ``g * (threshold / (||g|| + 1e-12))``
    (float32, the factor computed per tensor); the others are left as they are. All of a group's
    norms are taken in one ``torch._foreach_norm`` call and all the rescaling in one
    ``torch._foreach_mul_`` (the kernels torch's own optimisers and ``clip_grad_norm_`` use), with
    one comparison read back for the group instead of one per tensor.
    """
    grads = [p.grad for p in params if p.grad is not None]
    if not grads:
        return
    norms = th.stack(th._foreach_norm(grads))
    over = norms > threshold
    if not bool(over.any()):
        return
    factors = th.where(over, threshold / (norms + 1e-12), th.ones_like(norms))
    th._foreach_mul_(grads, list(factors.unbind()))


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
