"""numba's on-disk cache of the compiled kernels: one stamp over all their sources, and whether
a first call will compile or load.

Every ``@njit`` of :mod:`biped_pin.fast` has ``cache=True``: the first process compiles a kernel
and writes it to ``__pycache__`` beside the source (or to ``NUMBA_CACHE_DIR``; an installed
package whose folder is read-only falls back to numba's per-user cache folder), later processes
load it. numba keys a cached function by the stamp (path, modification time, size) of *its own*
file only, so a kernel that inlines or calls functions of another module (``loop.run`` calls
``kernel.leg``, ``trig.sincos``...) would be served stale after an edit of that module.
:func:`seal` replaces each kernel's stamp by one over the sources of the whole package, so any
edit of any kernel module recompiles every kernel, and an unchanged package always loads.
"""

from __future__ import annotations

import hashlib
import importlib
import pkgutil
import sys
from pathlib import Path
from typing import Any

__all__ = ["KERNELS", "dispatchers", "first_use", "kernel_stamp", "package_stamp", "seal"]

_PACKAGE = "biped_pin.fast"
_DIR = Path(__file__).resolve().parent

KERNELS: dict[str, tuple[str, ...]] = {
    "planar": ("loop.run", "kernel.jacobians", "region.ray_limits"),
    "tree": ("_tree_loop.run",),
    "environment": ("_env_loop.run",),
}
"""The entry points a single run of each kernel calls first (``module.function``)."""


_LAWS = ("contact.py", "resistance.py")
"""The modules of :mod:`biped_pin.environment` whose ``njit`` laws the environment kernel
compiles in: part of the stamp of :mod:`biped_pin.fast`."""


def package_stamp(folder: Path = _DIR) -> str:
    """SHA-256 over the name and bytes of every ``.py`` file of ``folder`` (default: the
    package :mod:`biped_pin.fast`)."""
    h = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def kernel_stamp() -> str:
    """The key :func:`seal` adds: :func:`package_stamp` and the environment laws the kernels
    compile in (:data:`_LAWS`)."""
    h = hashlib.sha256(package_stamp().encode())
    for name in _LAWS:
        path = _DIR.parent / "environment" / name
        h.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def dispatchers() -> list[Any]:
    """Every numba dispatcher with an on-disk cache defined in a module of the package (each
    module is imported)."""
    from numba.core.dispatcher import Dispatcher

    found: list[Any] = []
    for info in pkgutil.iter_modules([str(_DIR)]):
        module = importlib.import_module(f"{_PACKAGE}.{info.name}")
        for value in vars(module).values():
            if (
                isinstance(value, Dispatcher)
                and value.py_func.__module__ == module.__name__
                and hasattr(getattr(value, "_cache", None), "_cache_file")
            ):
                found.append(value)
    return found


def seal() -> None:
    """Key every kernel's cached code by :func:`kernel_stamp` as well as numba's own stamp."""
    stamp = kernel_stamp()
    for disp in dispatchers():
        cache_file = disp._cache._cache_file
        own = getattr(cache_file, "_own_stamp", cache_file._source_stamp)
        cache_file._own_stamp = own
        cache_file._source_stamp = (own, stamp)


def first_use(kernel: str) -> str:
    """What the first call of ``kernel`` (a key of :data:`KERNELS`) does in this process:
    ``"ready"`` (compiled or loaded already), ``"load"`` (numba's cache holds it for these
    sources) or ``"compile"``."""
    funcs: list[Any] = []
    for name in KERNELS[kernel]:
        module, func = name.split(".")
        found = getattr(sys.modules.get(f"{_PACKAGE}.{module}"), func, None)
        if found is None:  # module not imported yet: nothing of it is in this process
            found = getattr(importlib.import_module(f"{_PACKAGE}.{module}"), func)
        funcs.append(found)
    if all(f.signatures for f in funcs):
        return "ready"
    try:
        cached = all(bool(f._cache._cache_file._load_index()) for f in funcs if not f.signatures)
    except (AttributeError, OSError, EOFError, ValueError):  # numba's private layout changed
        return "compile"
    return "load" if cached else "compile"
