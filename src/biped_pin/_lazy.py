"""Lazy re-exports: the one definition behind every package's ``__init__``.

A package names its public API once, in its ``if TYPE_CHECKING:`` block of
``from module import X as X`` lines: type checkers and editors read it as the typed API, and
:func:`lazy_exports` reads the same lines (from the ``__init__``'s source) as the table of what
to import on first use. ``import biped_pin.<package>`` so stays cheap (no Pinocchio, meshcat or
matplotlib until a name that needs them is used), and the list cannot drift from the types.
"""

from __future__ import annotations

import ast
import importlib
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

__all__ = ["exports_of", "lazy_exports"]


def exports_of(init_file: str) -> dict[str, str]:
    """Name -> module of the ``X as X`` imports in the ``if TYPE_CHECKING:`` block of
    ``init_file``."""
    tree = ast.parse(Path(init_file).read_text("utf-8"))
    table: dict[str, str] = {}
    for node in tree.body:
        if isinstance(node, ast.If) and ast.unparse(node.test) == "TYPE_CHECKING":
            for imp in node.body:
                if isinstance(imp, ast.ImportFrom) and imp.module:
                    table.update({a.name: imp.module for a in imp.names if a.asname == a.name})
    return table


def lazy_exports(
    package: str, init_file: str
) -> tuple[Callable[[str], Any], Callable[[], list[str]], list[str]]:
    """``(__getattr__, __dir__, __all__)`` of ``package`` from its ``__init__`` file."""
    table = exports_of(init_file)
    names = sorted(table)

    def __getattr__(name: str) -> Any:  # noqa: N807 (the module protocol's name)
        module = table.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(sys.modules[package], name, value)  # later lookups skip __getattr__
        return value

    def __dir__() -> list[str]:  # noqa: N807
        return list(names)

    return __getattr__, __dir__, names
