"""Optional imports with install hints (the ``[viz]`` extra)."""

from __future__ import annotations

import importlib
import sys
from pathlib import Path
from types import ModuleType
from typing import Any

from biped_pin.errors import MissingDependencyError

__all__ = ["meshcat_viewer_js", "require"]


def _ipython_html(*args: Any, **kwargs: Any) -> Any:
    """IPython's ``HTML`` (imported on first use)."""
    from IPython.display import HTML

    return HTML(*args, **kwargs)


def _import_meshcat(module: str) -> ModuleType:
    """Import a meshcat module without importing IPython if it is not loaded yet.

    ``meshcat.visualizer`` (imported by ``import meshcat``) imports ``IPython.display`` at
    the top only for the ``HTML`` class of its notebook helpers (``jupyter_cell``,
    ``render_static``): IPython and prompt_toolkit cost about 0.25 s here, a quarter of a
    scene's build. During that import a stand-in ``IPython.display`` whose ``HTML`` imports
    IPython's on first call takes its place; it is removed right after, so a later
    ``import IPython.display`` gets the real module.
    """
    if "meshcat.visualizer" in sys.modules or "IPython.display" in sys.modules:
        return importlib.import_module(module)
    stand_in = ModuleType("IPython.display")
    stand_in.HTML = _ipython_html  # type: ignore[attr-defined]
    sys.modules["IPython.display"] = stand_in
    try:
        return importlib.import_module(module)
    finally:
        if sys.modules.get("IPython.display") is stand_in:
            del sys.modules["IPython.display"]


def require(module: str, *, package: str | None = None, extra: str = "viz") -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependencyError` naming the extra to install."""
    try:
        if module.split(".")[0] == "meshcat":
            return _import_meshcat(module)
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
