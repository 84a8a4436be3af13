"""Lazy exports for package ``__init__`` modules: a name is imported from its module on first
use, so ``import ftnav`` (or a subpackage) stays cheap and adds no import edge between layers.

>>> getattr_, dir_ = lazy_exports("ftnav", {"wrap_to_pi": "ftnav.geometry"})
>>> getattr_("wrap_to_pi").__name__
'wrap_to_pi'
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(package: str, names: dict[str, str]) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` for a package exporting ``names``: ``{name: module}``."""

    def __getattr__(name: str) -> Any:
        module = names.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        return getattr(importlib.import_module(module), name)

    def __dir__() -> list[str]:
        return sorted(names)

    return __getattr__, __dir__
