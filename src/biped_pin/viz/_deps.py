"""Optional imports with install hints (the ``[viz]`` extra)."""

from __future__ import annotations

import importlib
from pathlib import Path
from types import ModuleType

from biped_pin.errors import MissingDependencyError

__all__ = ["meshcat_viewer_js", "require"]


def require(module: str, *, package: str | None = None, extra: str = "viz") -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependencyError` naming the extra to install."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        raise MissingDependencyError(package or module.split(".")[0], extra) from exc


def meshcat_viewer_js() -> Path:
    """Path of meshcat's bundled viewer script (``viewer/dist/main.min.js``)."""
    meshcat = require("meshcat")
    path = Path(str(meshcat.__file__)).parent / "viewer" / "dist" / "main.min.js"
    if not path.is_file():
        raise MissingDependencyError("meshcat (its viewer/dist/main.min.js is missing)", "viz")
    return path
