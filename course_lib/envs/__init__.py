"""The course's environments, one module each, registered with Gymnasium where they are defined.

Importing this package (``import course_lib.envs``, which ``import course_lib`` does) registers
every env of :data:`ENV_CLASSES` (each env module's ``ENV_IDS``, declared at its end) under its
id, as Gymnasium registers its own envs beside their classes: the entry point is the class
(``"module:Class"``, :func:`entry_point_of`), the time limit its ``MAX_STEPS`` (Gymnasium's
``TimeLimit``), and no keyword arguments (the class's defaults).
``gym.make("course_lib/QuadrupedWalk-v0")`` then needs nothing but this package: not the lessons,
the training code or Stable-Baselines3. Gymnasium's ``"module:id"`` form,
``gym.make("course_lib.envs:course_lib/QuadrupedWalk-v0")``, imports it first.

:class:`EnvMaker` is such a ``gym.make`` as a picklable zero-argument factory: what a lesson's
``env_maker(**kwargs)`` returns (its ``make_env(**kwargs)`` calls it) and what the evolution
strategy's workers build their envs with. Unpickled in a fresh worker process it imports this
package, which registers the envs, and nothing of the lessons or the training code.
"""

from __future__ import annotations

import importlib
import pkgutil
from dataclasses import dataclass, field

import gymnasium as gym

from .biped import BipedWalkEnv
from .kinova_ball_balance import KinovaBallBalanceEnv
from .quadruped import QuadrupedWalkEnv
from .water_tank import WaterTankEnv

__all__ = [
    "BipedWalkEnv",
    "ENV_CLASSES",
    "EnvMaker",
    "KinovaBallBalanceEnv",
    "QuadrupedWalkEnv",
    "WaterTankEnv",
    "entry_point_of",
    "register_envs",
]


def _collect() -> dict[str, type[gym.Env]]:
    """Every ``ENV_IDS`` of this package's env modules (those not starting with ``_``), by module
    name: a new env module declares its ids at its end and needs no line here."""
    found: dict[str, type[gym.Env]] = {}
    for info in pkgutil.iter_modules(__path__):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{__name__}.{info.name}")
        for env_id, env_class in getattr(module, "ENV_IDS", {}).items():
            if found.setdefault(env_id, env_class) is not env_class:
                raise RuntimeError(f"two env classes claim {env_id!r}: {found[env_id].__name__} and {env_class.__name__}.")
    return found


#: The course's env ids and their classes, from each env module's ``ENV_IDS``.
ENV_CLASSES: dict[str, type[gym.Env]] = _collect()


def entry_point_of(env_class: type) -> str:
    """``"module:Class"``, how Gymnasium's registration names an env class."""
    return f"{env_class.__module__}:{env_class.__qualname__}"


def register_envs() -> None:
    """Register every env of :data:`ENV_CLASSES` with Gymnasium: its class as entry point, its
    ``MAX_STEPS`` as time limit. Idempotent: an id already registered is left as it is (importing
    this package has done it once)."""
    for env_id, env_class in ENV_CLASSES.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point_of(env_class), max_episode_steps=env_class.MAX_STEPS)


register_envs()


@dataclass(frozen=True)
class EnvMaker:
    """A picklable zero-argument env factory: ``EnvMaker(env_id, kwargs)()`` is
    ``gym.make(env_id, **kwargs)``.

    A lesson's ``env_maker(**kwargs)`` is one (its ``make_env`` calls it), and the evolution
    strategy's workers build their envs with one; it is defined here, so that a worker that
    unpickles it imports only this package (which registers the course's ids) to make the env.
    """

    env_id: str
    kwargs: dict = field(default_factory=dict)

    def __call__(self) -> gym.Env:
        return gym.make(self.env_id, **self.kwargs)
