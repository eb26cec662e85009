"""Lazy re-exports: the one definition behind every package's ``__init__``.

A package lists its public names and the module each lives in; :func:`lazy_exports` returns the
module-level ``__getattr__`` and ``__dir__`` that import a name's module on first use and cache
the value on the package. ``import biped_pin.<package>`` so stays cheap (no Pinocchio, meshcat or
matplotlib until a name that needs them is used); each ``__init__``'s ``TYPE_CHECKING`` block
gives type checkers the same names with their types.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping
from typing import Any

__all__ = ["lazy_exports"]


def lazy_exports(
    package: str, exports: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``(__getattr__, __dir__)`` of ``package`` re-exporting ``exports`` (name -> module)."""
    names = sorted(exports)

    def __getattr__(name: str) -> Any:  # noqa: N807 (the module protocol's name)
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)  # later lookups skip __getattr__
        return value

    def __dir__() -> list[str]:  # noqa: N807
        return list(names)

    return __getattr__, __dir__
