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

Loading needs no numba: the object code goes into an MCJIT engine of llvmlite's own (the
process's libm resolves its ``sin``/``cos``), and the host part of the key is read from llvmlite
with numba's overrides (``NUMBA_CPU_NAME``, ``NUMBA_CPU_FEATURES``, ``NUMBA_OPT``,
``NUMBA_ENABLE_AVX``) and numba's version file, so a run whose code is on disk imports no numba
(0.16-0.27 s of imports). Only a compilation imports numba, for its code generator.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin.fast import _disk_cache

__all__ = ["Library", "library", "model_key", "state"]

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
_HOST: list[tuple[tuple[str, ...], str]] = []


def _codegen() -> Any:
    from numba.core.registry import cpu_target

    return cpu_target.target_context.codegen()


def _numba_version() -> str:
    """numba's version file, read without importing numba (its import costs 0.16-0.27 s)."""
    spec = importlib.util.find_spec("numba")
    if spec is None or spec.origin is None:
        return "no numba"
    try:
        return (Path(spec.origin).parent / "_version.py").read_text("utf-8")
    except OSError:
        return spec.origin


def _host() -> tuple[str, ...]:
    """numba's ``magic_tuple`` (triple, CPU name, features) and its code generator's settings,
    from llvmlite and numba's environment variables (what numba's codegen reads)."""
    import llvmlite.binding as ll

    env = tuple(os.environ.get(f"NUMBA_{v}", "") for v in ("CPU_NAME", "CPU_FEATURES", "OPT",
                                                             "ENABLE_AVX"))  # fmt: skip
    cpu = env[0] or ll.get_host_cpu_name()
    return (ll.get_process_triple(), cpu, env[1] or ll.get_host_cpu_features().flatten(), *env)


def _digest(kind: str, key: bytes) -> str:
    import llvmlite

    if not _STAMP:
        _STAMP.append(_disk_cache.kernel_stamp())
    if not _HOST:
        _HOST.append((_host(), _numba_version()))
    parts = (kind, key, _HOST[0][0], _HOST[0][1], llvmlite.__version__, _STAMP[0])
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def _engine(obj: bytes) -> Any:
    """An llvmlite MCJIT engine holding the object code ``obj`` (no numba)."""
    import llvmlite.binding as ll

    ll.initialize_native_target()
    ll.initialize_native_asmprinter()
    host = _HOST[0][0]
    target = ll.Target.from_triple(host[0])
    tm = target.create_target_machine(cpu=host[1], features=host[2], reloc="static",
                                      codemodel="jitdefault", jit=True)  # fmt: skip
    engine = ll.create_mcjit_compiler(ll.parse_assembly(""), tm)
    engine.add_object_file(ll.ObjectFileRef.from_data(obj))
    engine.finalize_object()
    return engine


def _path(kind: str, digest: str) -> Path:
    return _disk_cache.cache_folder(_STAMP[0]) / f"{kind}-{digest[:32]}.bin"


def model_key(P: np.ndarray, idx: np.ndarray) -> bytes:
    """The content key of a planar model's generated code: its packed leg constants ``P``
    (2, 12) and joint indices ``idx`` (2, 3), as bytes."""
    return np.ascontiguousarray(P, float).tobytes() + np.ascontiguousarray(idx, np.int64).tobytes()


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
    digest = _digest(kind, key)
    name = f"biped_pin_{kind}_{digest[:24]}"
    path = _path(kind, digest)
    parts = _disk_cache.load_object(path, _MAGIC)
    obj = None if parts is None else parts[0]
    if obj is not None:
        engine = _engine(obj)
        addresses = {e: int(engine.get_function_address(f"{name}_{e}")) for e in entries}
        if all(addresses.values()):
            out = _BY_KEY[(kind, key)] = Library(engine, addresses, "loaded")
            return out
    from numba.core.compiler_lock import global_compiler_lock

    codegen = _codegen()
    with global_compiler_lock:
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
        addresses = {e: int(lib.get_pointer_to_function(f"{name}_{e}")) for e in entries}
    out = _BY_KEY[(kind, key)] = Library(lib, addresses, "compiled")
    return out
