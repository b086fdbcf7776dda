"""The lessons, one record each (:class:`Lesson`): the CLI, benchmarks, tests and notebooks all
read them, and the README's lesson table is checked against them (``tests/test_readme.py``). A
record names its env by id; :mod:`course_lib.envs` registers the envs (the lessons play no part
in it), and :func:`env_specs` lists what the records say of them.

A lesson module defines its records at its end and lists them in ``LESSON_RECORDS``; they are
collected here from every module of this package, in notebook order. A lesson's figures are in
its ``<lesson>_figures`` module beside it (matplotlib, on :mod:`course_lib.viz`'s axes), which
holds no record and is not imported here: the lesson imports it when it draws.
"""

from __future__ import annotations

import importlib
import pkgutil

from .. import envs  # noqa: F401  (importing it registers every course env)
from .record import WALKING_BAR, Bar, Lesson

__all__ = ["Bar", "Lesson", "WALKING_BAR", "LESSONS", "env_specs", "get_lesson", "published_lessons"]


def _collect() -> dict[str, Lesson]:
    records: list[Lesson] = []
    for info in pkgutil.iter_modules(__path__):
        if info.name.endswith("_figures"):
            continue  # figures only, imported when drawn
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
