"""Per-parameter gradient threshold, as the original toolbox applies it.

The original clips the gradient of *each learnable parameter* (each weight matrix and each
bias vector on its own) to an L2 norm of at most ``GradientThreshold`` before the optimiser
step. SB3's off-policy algorithms have no such option and their ``train`` steps the optimisers
itself, with no call between the backward pass and the step to override; so this is the one
place the course reaches into SB3's objects: a step pre-hook on each optimiser (torch's public
``register_step_pre_hook``) rescales each parameter's gradient whose norm exceeds the threshold
before every ``optimizer.step()``. No training loop is forked. The course's algorithms
(:mod:`.algorithms`) register these hooks whenever SB3 sets a model up and keep the threshold as
a constructor argument, so ``save`` and ``load`` keep it; ``agent.set_gradient_threshold`` changes it.
"""

from __future__ import annotations

import math

import torch as th

__all__ = ["checked_threshold", "clip_each_parameter", "optimizers_of", "set_threshold_hooks"]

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


def checked_threshold(threshold) -> float | None:
    """``threshold`` as a float, or ``None`` for no clip (``None`` or ``inf``); a threshold that is
    not a positive number raises ``ValueError``."""
    if threshold is None:
        return None
    if isinstance(threshold, bool) or not isinstance(threshold, (int, float)) or not threshold > 0:
        raise ValueError(f"The gradient threshold must be a positive number or None, got {threshold!r}.")
    return None if math.isinf(threshold) else float(threshold)


def set_threshold_hooks(optimizers, threshold: float | None) -> None:
    """Clip each learnable parameter's gradient to ``threshold`` (L2) before every step of each of
    ``optimizers``: one step pre-hook each, replacing the one an earlier call registered
    (``None``: the hooks are removed)."""
    threshold = checked_threshold(threshold)
    for opt in optimizers:
        old = getattr(opt, _HOOK_ATTR, None)
        if old is not None:
            old.remove()
            setattr(opt, _HOOK_ATTR, None)
        if threshold is None:
            continue

        def hook(optimizer, args, kwargs, _t=threshold):
            for group in optimizer.param_groups:
                clip_each_parameter(group["params"], _t)

        setattr(opt, _HOOK_ATTR, opt.register_step_pre_hook(hook))
