"""The split of an update into its parts (:data:`PARTS`) for ``updates.py``: a :class:`Timer`
of exclusive time per part, and the parts of SB3's ``agent.train`` (:func:`instrumented`) and of
:meth:`~update_plain.PlainUpdate.step` (:func:`instrumented_plain`) wrapped with it."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import torch
from update_plain import PlainUpdate

#: The parts of the split, in the report's order (``other`` is the rest of the update).
PARTS = (
    "sampling",
    "forward",
    "backward",
    "optimiser step",
    "zero_grad",
    "target update",
    "gradient threshold",
    "other",
)


# -------------------------------------------------------------------------------- split
class Timer:
    """Exclusive time per part: a part timed inside another counts for itself only. ``seconds``
    has the parts that something was wrapped for (a lesson without a gradient threshold has no
    such part), and ``other``."""

    def __init__(self):
        self.seconds = {"other": 0.0}
        self._inner: list[float] = []  # time of timed parts inside each open part

    def wrap(self, part: str, fn: Callable) -> Callable:
        self.seconds.setdefault(part, 0.0)

        def timed(*args, **kwargs):
            self._inner.append(0.0)
            start = time.perf_counter()
            try:
                return fn(*args, **kwargs)
            finally:
                elapsed = time.perf_counter() - start
                inner = self._inner.pop()
                self.seconds[part] += elapsed - inner
                if self._inner:
                    self._inner[-1] += elapsed

        return timed


@contextmanager
def instrumented(agent, timer: Timer) -> Iterator[None]:
    """Time the parts of ``agent.train`` with ``timer`` while in the block; restored after."""
    import stable_baselines3.sac.sac as sac_module
    import stable_baselines3.td3.td3 as td3_module

    from course_lib.agents import gradients

    undo: list[Callable[[], None]] = []

    def patch_instance(obj, name: str, part: str) -> None:
        if getattr(obj, name, None) is None:
            return
        obj.__dict__[name] = timer.wrap(part, getattr(obj, name))
        undo.append(lambda: obj.__dict__.pop(name))

    def patch_global(owner, name: str, part: str) -> None:
        original = getattr(owner, name)
        setattr(owner, name, timer.wrap(part, original))
        undo.append(lambda: setattr(owner, name, original))

    try:
        patch_instance(agent.replay_buffer, "sample", "sampling")
        for net in (agent.actor, getattr(agent, "actor_target", None), agent.critic, agent.critic_target):
            if net is not None:
                patch_instance(net, "forward", "forward")
        patch_instance(agent.critic, "q1_forward", "forward")
        patch_instance(agent.actor, "action_log_prob", "forward")
        patch_global(torch.Tensor, "backward", "backward")
        for module in (td3_module, sac_module):
            patch_global(module, "polyak_update", "target update")
        hook_parts = {gradients._HOOK_ATTR: "gradient threshold"}
        for opt in (agent.actor.optimizer, agent.critic.optimizer, getattr(agent, "ent_coef_optimizer", None)):
            if opt is None:
                continue
            patch_instance(opt, "step", "optimiser step")
            patch_instance(opt, "zero_grad", "zero_grad")
            for attr, part in hook_parts.items():
                handle = getattr(opt, attr, None)
                if handle is not None:
                    hooks, key = opt._optimizer_step_pre_hooks, handle.id
                    original = hooks[key]
                    hooks[key] = timer.wrap(part, original)
                    undo.append(lambda hooks=hooks, key=key, fn=original: hooks.__setitem__(key, fn))
        yield
    finally:
        for restore in reversed(undo):
            restore()


@contextmanager
def instrumented_plain(plain: PlainUpdate, timer: Timer) -> Iterator[None]:
    """Time the same parts of :meth:`PlainUpdate.step` with ``timer`` while in the block."""
    undo: list[Callable[[], None]] = []

    def patch(obj, name: str, part: str) -> None:
        obj.__dict__[name] = timer.wrap(part, getattr(obj, name))
        undo.append(lambda: obj.__dict__.pop(name))

    original_backward = torch.Tensor.backward
    try:
        patch(plain, "sample", "sampling")
        patch(plain, "polyak", "target update")
        for net in [plain.actor, plain.actor_target, *plain.critics, *plain.critic_targets]:
            if net is not None:
                patch(net, "forward", "forward")
        torch.Tensor.backward = timer.wrap("backward", original_backward)
        for opt in (plain.actor_optimizer, plain.critic_optimizer, getattr(plain, "alpha_optimizer", None)):
            if opt is not None:
                patch(opt, "step", "optimiser step")
                patch(opt, "zero_grad", "zero_grad")
        yield
    finally:
        torch.Tensor.backward = original_backward
        for restore in reversed(undo):
            restore()
