"""The lessons, one record each (:class:`Lesson`): the CLI, README table, benchmarks, tests and
notebooks all read them, and :func:`register_envs` registers their envs with Gymnasium.

A lesson module defines its records at its end and lists them in ``LESSON_RECORDS``; they are
collected here from every module of this package, in notebook order.
"""

from __future__ import annotations

import importlib
import pkgutil

import gymnasium as gym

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
    """Register every lesson's env with Gymnasium under its id (idempotent)."""
    for env_id, (entry_point, max_steps) in env_specs().items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=entry_point, max_episode_steps=max_steps)
