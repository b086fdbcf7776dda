"""The course's SB3 algorithms: SB3's TD3, DDPG and SAC with separate actor and critic rates
and the original's per-parameter gradient threshold.

The original toolbox gives the actor and the critic each its own learning rate; SB3 sets one
rate, from its schedule, on every optimiser at the start of each ``train`` call
(``_update_learning_rate``). These subclasses take ``actor_learning_rate`` and
``critic_learning_rate`` as constructor arguments and override that method to give each
optimiser its own fixed rate afterwards (``None``: SB3's shared rate). They also take
``gradient_threshold`` (the toolbox's ``GradientThreshold``: each parameter's gradient clipped to
that L2 norm before every optimiser step, :mod:`.gradients`; ``None``: no clip), attached to the
optimisers whenever SB3 sets the model up. SB3 saves and loads all three with the rest of the
model's attributes and sets a loaded model up again, so a loaded agent keeps its rates and its
threshold (``agent.set_gradient_threshold`` changes it).
"""

from __future__ import annotations

from stable_baselines3 import DDPG, SAC, TD3

from .gradients import checked_threshold, optimizers_of, set_threshold_hooks

__all__ = ["CourseDDPG", "CourseSAC", "CourseTD3", "SeparateLearningRates"]


class SeparateLearningRates:
    """Mixin for an SB3 actor-critic algorithm: ``actor_learning_rate`` on the actor's optimiser
    and ``critic_learning_rate`` on the critics' (SAC's entropy coefficient keeps SB3's rate,
    ``learning_rate``), and ``gradient_threshold`` on both. Put it before the SB3 class:
    ``class CourseTD3(SeparateLearningRates, TD3)``."""

    actor_learning_rate: float | None = None  # class defaults: a model saved without them loads with SB3's shared rate
    critic_learning_rate: float | None = None
    gradient_threshold: float | None = None  # and without a gradient threshold

    def __init__(
        self,
        *args,
        actor_learning_rate: float | None = None,
        critic_learning_rate: float | None = None,
        gradient_threshold: float | None = None,
        **kwargs,
    ):
        for name, rate in (("actor", actor_learning_rate), ("critic", critic_learning_rate)):
            if rate is not None and not (isinstance(rate, (int, float)) and rate > 0):
                raise ValueError(f"The {name} learning rate must be a positive number or None, got {rate!r}.")
        self.actor_learning_rate = None if actor_learning_rate is None else float(actor_learning_rate)
        self.critic_learning_rate = None if critic_learning_rate is None else float(critic_learning_rate)
        self.gradient_threshold = checked_threshold(gradient_threshold)
        super().__init__(*args, **kwargs)

    def _own_rates(self) -> list:
        """``(optimiser, rate)`` for each optimiser with a rate of its own."""
        pairs = [(self.actor.optimizer, self.actor_learning_rate), (self.critic.optimizer, self.critic_learning_rate)]
        return [(opt, rate) for opt, rate in pairs if rate is not None]

    def _set_own_rates(self) -> None:
        for opt, rate in self._own_rates():
            for group in opt.param_groups:
                group["lr"] = rate

    def _setup_model(self) -> None:
        super()._setup_model()
        self._set_own_rates()  # from the start (and after load, which sets the model up again)
        set_threshold_hooks(optimizers_of(self).values(), self.gradient_threshold)  # on the optimisers SB3 has just built

    def set_gradient_threshold(self, threshold: float | None) -> None:
        """Clip each parameter's gradient to ``threshold`` from the next update on (``None``: no
        clip); ``save`` keeps it."""
        self.gradient_threshold = checked_threshold(threshold)
        set_threshold_hooks(optimizers_of(self).values(), self.gradient_threshold)

    def _update_learning_rate(self, optimizers) -> None:
        super()._update_learning_rate(optimizers)  # SB3's schedule (and its log entry), then each network's own
        self._set_own_rates()


class CourseTD3(SeparateLearningRates, TD3):
    """SB3's TD3 with separate actor and critic learning rates (:class:`SeparateLearningRates`)."""


class CourseDDPG(SeparateLearningRates, DDPG):
    """SB3's DDPG with separate actor and critic learning rates (:class:`SeparateLearningRates`)."""


class CourseSAC(SeparateLearningRates, SAC):
    """SB3's SAC with separate actor and critic learning rates (:class:`SeparateLearningRates`)."""
