"""Generated LLVM IR compiled by numba's code generator, its machine code kept on disk.

:func:`library` compiles the module an ``emit`` function writes (the host CPU's instructions,
numba's optimisation level) once per machine, or loads its machine code from the package's
cache folder (:func:`biped_pin.fast._disk_cache.cache_folder`), where each compilation is kept
as ``<kind>-<32 hex digits>.bin``, the digits a SHA-256 of the caller's key (what the code is
specialised on), the host (triple, CPU name and features), numba, llvmlite and the package's
sources (:func:`~biped_pin.fast._disk_cache.kernel_stamp`), behind a checksum (a damaged file is
compiled again). numba compiles no function for it. Used by the planar kernel's code
(:mod:`biped_pin.fast._planar_code`) and the step check's RK4 region (:mod:`biped_pin.fast.
region`).
"""

from __future__ import annotations

import hashlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from biped_pin.fast import _disk_cache

__all__ = ["Library", "library", "state"]

_MAGIC = b"biped_pin code 1\0"


@dataclass(frozen=True, eq=False)
class Library:
    """A compiled module: the code library (keep it alive: it owns the machine code), the
    address of each entry, and whether it was ``"compiled"`` or ``"loaded"`` from disk."""

    library: Any
    addresses: dict[str, int]
    origin: str


_BY_KEY: dict[tuple[str, bytes], Library] = {}  # compiled code, not a verification: kept
_STAMP: list[str] = []


def _codegen() -> Any:
    from numba.core.registry import cpu_target

    return cpu_target.target_context.codegen()


def _digest(kind: str, key: bytes) -> str:
    import llvmlite
    import numba

    if not _STAMP:
        _STAMP.append(_disk_cache.kernel_stamp())
    parts = (kind, key, _codegen().magic_tuple(), numba.__version__, llvmlite.__version__,
             _STAMP[0])  # fmt: skip
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def _path(kind: str, digest: str) -> Path:
    return _disk_cache.cache_folder(_STAMP[0]) / f"{kind}-{digest[:32]}.bin"


def state(kind: str, key: bytes) -> str:
    """What :func:`library` of (kind, key) does next in this process: ``"ready"``,
    ``"load"`` (its machine code is in the cache folder) or ``"compile"``."""
    if (kind, key) in _BY_KEY:
        return "ready"
    return "load" if _path(kind, _digest(kind, key)).is_file() else "compile"


def library(
    kind: str, key: bytes, emit: Callable[[Any], None], entries: tuple[str, ...]
) -> Library:
    """The compiled module of ``kind`` specialised on ``key`` (bytes), written by ``emit``
    (called with an empty ``llvmlite.ir.Module`` when it must be compiled) and defining the
    functions ``entries``; cached in the process and on disk (module docstring)."""
    hit = _BY_KEY.get((kind, key))
    if hit is not None:
        return hit
    from numba.core.compiler_lock import global_compiler_lock

    codegen = _codegen()
    digest = _digest(kind, key)
    name = f"biped_pin_{kind}_{digest[:24]}"
    path = _path(kind, digest)
    with global_compiler_lock:
        lib = _disk_cache.load_object(codegen, name, path, _MAGIC)
        origin = "loaded"
        if lib is None:
            module = codegen._create_empty_module(name)
            emit(module)
            for f in module.functions:  # one symbol per compiled content in numba's JIT
                if f.name in entries:
                    f.name = f"{name}_{f.name}"
            lib = codegen.create_library(name)
            lib.enable_object_caching()
            lib.add_ir_module(module)
            lib.finalize()
            _disk_cache.store_object(lib, path, _MAGIC)
            origin = "compiled"
        addresses = {e: int(lib.get_pointer_to_function(f"{name}_{e}")) for e in entries}
    out = _BY_KEY[(kind, key)] = Library(lib, addresses, origin)
    return out
