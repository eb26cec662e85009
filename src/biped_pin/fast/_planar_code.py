"""The generated planar code of one model: compiled once per machine, kept on disk, called.

:func:`code` writes the lean loop of a model (:mod:`biped_pin.fast._planar_codegen`: the packed
leg constants and joint indices folded in) and compiles it with numba's code generator (the
host CPU's instructions, numba's optimisation level), or loads its machine code from the
package's cache folder (:func:`biped_pin.fast._disk_cache.cache_folder`), where a compilation
is kept as ``planar-<32 hex digits>.bin``, the digits a SHA-256 of the constants, the host
(triple, CPU name and features), numba, llvmlite and the package's sources, with a checksum
(a damaged file is compiled again). numba compiles nothing for it.

:func:`run` and :func:`jacobians` are :func:`biped_pin.fast.loop.run` with ``general`` None in
its RECORD and JACOBIAN modes (the same arguments and outputs; the common run, its step
check and the model check). :func:`first_use` says whether the next call compiles, loads or
finds the code ready (the progress bar's note).
"""

from __future__ import annotations

import ctypes
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin.fast import _disk_cache
from biped_pin.fast.structs import Curve, Law, Legs, Outputs, Steps

__all__ = ["PlanarCode", "code", "first_use", "jacobians", "run"]

_MAGIC = b"biped_pin planar 1\0"
_P = ctypes.c_void_p
_C_RUN = ctypes.CFUNCTYPE(None, *([_P] * 10))
_C_JAC = ctypes.CFUNCTYPE(None, _P, _P, _P, ctypes.c_int64, ctypes.c_int64, ctypes.c_double)


@dataclass(frozen=True, eq=False)
class PlanarCode:
    """A compiled model: its code library (keep it alive: it owns the machine code), the
    ``run`` and ``jac`` entries (ctypes), and whether it was ``"compiled"`` or ``"loaded"``."""

    library: Any
    run: Any
    jac: Any
    origin: str


_BY_MODEL: dict[bytes, PlanarCode] = {}  # compiled code, not a verification: never emptied
_BY_DIGEST: dict[str, PlanarCode] = {}
_STAMP: list[str] = []


def _key(P: np.ndarray, idx: np.ndarray) -> bytes:
    return np.ascontiguousarray(P, float).tobytes() + np.ascontiguousarray(idx, np.int64).tobytes()


def _codegen() -> Any:
    from numba.core.registry import cpu_target

    return cpu_target.target_context.codegen()


def _digest(key: bytes, codegen: Any) -> str:
    """SHA-256 of what the machine code depends on: the constants, the host (triple, CPU name,
    features), numba, llvmlite and the package's sources (:func:`_disk_cache.kernel_stamp`)."""
    import llvmlite
    import numba

    if not _STAMP:
        _STAMP.append(_disk_cache.kernel_stamp())
    parts = (key, codegen.magic_tuple(), numba.__version__, llvmlite.__version__, _STAMP[0])
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def _path(digest: str) -> Path:
    return _disk_cache.cache_folder(_STAMP[0]) / f"planar-{digest[:32]}.bin"


def first_use(P: np.ndarray, idx: np.ndarray) -> str:
    """What the next :func:`code` of this model does in this process: ``"ready"``,
    ``"load"`` (its machine code is in the cache folder) or ``"compile"``."""
    key = _key(P, idx)
    if key in _BY_MODEL:
        return "ready"
    return "load" if _path(_digest(key, _codegen())).is_file() else "compile"


def code(P: np.ndarray, idx: np.ndarray) -> PlanarCode:
    """The compiled code of the model of packed constants ``P`` (2, 12) and joint indices
    ``idx`` (2, 3) (module docstring), cached in the process."""
    key = _key(P, idx)
    hit = _BY_MODEL.get(key)
    if hit is None:
        hit = _BY_MODEL[key] = _compiled(key, P, idx)
    return hit


def _compiled(key: bytes, P: np.ndarray, idx: np.ndarray) -> PlanarCode:
    from llvmlite import ir
    from numba.core.compiler_lock import global_compiler_lock

    from biped_pin.fast._planar_codegen import emit

    codegen = _codegen()
    digest = _digest(key, codegen)
    hit = _BY_DIGEST.get(digest)
    if hit is not None:
        return hit
    name = f"biped_pin_planar_{digest[:24]}"
    with global_compiler_lock:
        library = _disk_cache.load_object(codegen, name, _path(digest), _MAGIC)
        origin = "loaded"
        if library is None:
            module = codegen._create_empty_module(name)
            emit(module, np.asarray(P, float), np.asarray(idx, np.int64))
            for f in module.functions:
                if f.name in ("run", "jac"):
                    f.name = f"{name}_{f.name}"
            library = codegen.create_library(name)
            library.enable_object_caching()
            library.add_ir_module(module)
            library.finalize()
            _disk_cache.store_object(library, _path(digest), _MAGIC)
            origin = "compiled"
        fr = library.get_pointer_to_function(f"{name}_run")
        fj = library.get_pointer_to_function(f"{name}_jac")
    out = PlanarCode(library, _C_RUN(fr), _C_JAC(fj), origin)
    _BY_DIGEST[digest] = out
    return out


def _ptr(x: np.ndarray, dtype: Any = np.float64) -> int:
    assert x.dtype == dtype and x.flags.c_contiguous, "the generated code reads C-ordered arrays"
    return int(x.__array_interface__["data"][0])


def _gains(co: Law) -> np.ndarray:
    return np.concatenate([np.diag(co.kp), np.diag(co.kv)]).astype(float)


def run(
    mo: Legs, re: Curve, co: Law, grid: Steps, out: Outputs, W: np.ndarray, Mp: np.ndarray,
    k0: int, k1: int, row: int, hint: int,
) -> tuple[int, int, int, int]:  # fmt: skip
    """:func:`biped_pin.fast.loop.run` with ``general`` None in RECORD mode (the same
    arguments but the scratch, and the same returns)."""
    dt, n_steps, hold, every, vmax = grid
    assert hold == 0 and every >= 1 and co.diag, "the lean loop: continuous, diagonal gains"
    c = code(mo.P, mo.idx)
    rec6, rec1 = out.rec6, out.rec1
    breaks, coeffs = re.breaks, re.coeffs
    assert coeffs.shape[1:] == (6, 6) and rec6.shape[1] == rec1.shape[1]
    fpar = np.array([dt, vmax, mo.offset], dtype=float)
    ipar = np.array([n_steps, every, co.kind, int(bool(re.periodic)), breaks.shape[0],
                     rec6.shape[1], k0, k1], dtype=np.int64)  # fmt: skip
    io = np.array([row, hint, 0, 0], dtype=np.int64)
    c.run(_ptr(W), _ptr(Mp), _ptr(rec6), _ptr(rec1), _ptr(breaks), _ptr(coeffs),
          _ptr(_gains(co)), _ptr(fpar), _ptr(ipar, np.int64), _ptr(io, np.int64))  # fmt: skip
    return int(io[0]), int(io[1]), int(io[2]), int(io[3])


def jacobians(mo: Legs, co: Law, R: np.ndarray, J: np.ndarray, h: float) -> None:
    """:func:`biped_pin.fast.points.jacobians` for ``general`` None: the central differences
    of step ``h`` at the reference rows R (T, 3, 6) into J (T, 12, 12)."""
    assert co.diag and R.shape[1:] == (3, 6) and J.shape == (R.shape[0], 12, 12)
    c = code(mo.P, mo.idx)
    c.jac(_ptr(R), _ptr(J), _ptr(_gains(co)), R.shape[0], int(co.kind), float(h))

