"""The lessons, one record each (:class:`Lesson`): the CLI, README table, benchmarks, tests and
notebooks all read them. A record names its env by id; :mod:`course_lib.envs` registers the
envs (the lessons play no part in it), and :func:`register_envs` checks the records against it.

A lesson module defines its records at its end and lists them in ``LESSON_RECORDS``; they are
collected here from every module of this package, in notebook order.
"""

from __future__ import annotations

import importlib
import pkgutil

import gymnasium as gym

from .. import envs
from .record import WALKING_BAR, Bar, Lesson

__all__ = ["Bar", "Lesson", "WALKING_BAR", "LESSONS", "env_specs", "get_lesson", "published_lessons", "register_envs"]


def _collect() -> dict[str, Lesson]:
    records: list[Lesson] = []
    for info in pkgutil.iter_modules(__path__):
        module = importlib.import_module(f"{__name__}.{info.name}")
        records.extend(getattr(module, "LESSON_RECORDS", ()))
    names = [r.name for r in records]
    if len(set(names)) != len(names):
        raise RuntimeError(f"two lesson records share a name: {sorted(names)}")
    return {r.name: r for r in sorted(records, key=lambda r: r.notebook)}  # stable: a module's own order stays


LESSONS: dict[str, Lesson] = _collect()


def published_lessons() -> dict[str, Lesson]:
    """The lessons whose pretrained agent ships (and is tested against its bar)."""
    return {name: lesson for name, lesson in LESSONS.items() if lesson.published}


def get_lesson(name: str) -> Lesson:
    """The lesson called ``name``, or a ``KeyError`` listing the lessons there are."""
    if name not in LESSONS:
        raise KeyError(f"Unknown lesson {name!r}. Lessons: {', '.join(LESSONS)}.")
    return LESSONS[name]


def env_specs() -> dict[str, tuple[str, int]]:
    """``{env id: (entry point, max_episode_steps)}`` of every lesson's env, from the records
    (lessons that share an env must agree on it)."""
    specs: dict[str, tuple[str, int]] = {}
    for lesson in LESSONS.values():
        spec = (lesson.entry_point, int(lesson.max_episode_steps))
        if specs.setdefault(lesson.env_id, spec) != spec:
            raise RuntimeError(f"lessons disagree on {lesson.env_id}: {specs[lesson.env_id]} and {spec} ({lesson.name}).")
    return specs


def register_envs() -> None:
    """Kept for callers of old: the envs register themselves when :mod:`course_lib.envs` is
    imported (:func:`course_lib.envs.register_envs`, idempotent, is called again here). Then
    checks that every lesson's record agrees with its env's registration (entry point and time
    limit): a ``RuntimeError`` that names the lesson otherwise."""
    envs.register_envs()
    for env_id, spec in env_specs().items():
        registered = gym.spec(env_id) if env_id in gym.registry else None
        if registered is None or (registered.entry_point, registered.max_episode_steps) != spec:
            found = None if registered is None else (registered.entry_point, registered.max_episode_steps)
            names = ", ".join(lesson.name for lesson in LESSONS.values() if lesson.env_id == env_id)
            raise RuntimeError(f"the record of {names} says {env_id} is {spec}; course_lib.envs registers {found}.")
