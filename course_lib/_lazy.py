"""Names of a package that load at their first use (PEP 562): the one ``__getattr__`` and
``__dir__`` that :mod:`course_lib`, :mod:`course_lib.training` and
:mod:`course_lib.training.es_rl` install, so that importing one of their modules imports only
what that module needs."""

from __future__ import annotations

import importlib
import pkgutil
import sys
from collections.abc import Callable, Iterable

__all__ = ["lazy_names"]


def lazy_names(package: str, names: dict[str, str], submodules: Iterable[str] | None = None) -> tuple[Callable, Callable]:
    """``(__getattr__, __dir__)`` for the package named ``package`` (its ``__name__``, already in
    ``sys.modules``): each key of ``names`` is imported, at its first use, from the package's
    module that its value names; each of ``submodules`` (default: every module on the package's
    path) is imported at its first use as an attribute; anything else is an ``AttributeError``.
    A name found is kept in the package, so that it is looked up only once."""
    module = sys.modules[package]
    listed = None if submodules is None else frozenset(submodules)

    def modules() -> frozenset[str]:
        return listed if listed is not None else frozenset(info.name for info in pkgutil.iter_modules(module.__path__))

    def __getattr__(name: str):
        if name in names:
            value = getattr(importlib.import_module(f".{names[name]}", package), name)
        elif name in modules():  # a submodule used as an attribute before anything imported it
            value = importlib.import_module(f".{name}", package)
        else:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        vars(module)[name] = value  # found here from now on
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(module), *names, *modules()})

    return __getattr__, __dir__
