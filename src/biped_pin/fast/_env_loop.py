"""The closed loop of environment runs (:mod:`biped_pin.fast.environment`): generated code per
scenario (:mod:`biped_pin.fast._env_codegen`), numba only for the laws it calls.

Per RK4 stage: the reference (:func:`biped_pin.fast.kernel.reference`), the torque law on
the leg joints (:func:`~biped_pin.fast.kernel.pd_law`, clipped by
:func:`~biped_pin.fast.kernel.clip`), the environment's forces: foot contact
(:func:`biped_pin.environment.contact.contact_forces`, the very law of the Python path),
body-weight support, guidance, passive moments, joint friction and spasticity
(:func:`~biped_pin.environment.resistance.riener_edrich`, ``joint_friction``,
``stretch_reflex``), then the planar ABA (:mod:`biped_pin.fast._sagittal`) with the contact
forces applied to their bodies. How the terms combine mirrors
:func:`biped_pin.environment.environment_forces` term by term: support at the pelvis
coordinate, max(lift0 + k (z_ref - z), 0) (a harness never pushes); guidance -k y - d y';
resistance mapped onto q by the roles' signs and offsets; the stance feedforward -J_legs^T F
(:func:`biped_pin.control.laws.stance_feedforward`) as the contact forces projected onto the
leg joints; the controller's g the legs-only model's, the pelvis's tilt rotated out of
gravity (:func:`biped_pin.fast._sagittal.gravity`).

The structures: ``tr`` a :class:`~biped_pin.fast.environment.SagittalTree`, ``en`` an
:class:`~biped_pin.fast.environment.EnvLaw`, ``re`` a :class:`~biped_pin.fast.structs.Curve`,
``grid`` a :class:`~biped_pin.fast.structs.Steps`. The code of one tree and law structure is
compiled once per machine (about 0.15 s, :func:`code`) and its machine code kept in the
package's cache folder (:mod:`biped_pin.fast._disk_cache`) keyed by its content, the host and
the package's sources; the laws' numba functions are cached there by numba.
"""

from __future__ import annotations

import ctypes
import hashlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from llvmlite import ir

from biped_pin.fast import _disk_cache
from biped_pin.fast import kernel as kn
from biped_pin.fast._env_codegen import LAWS, N_RES, STAGE_ARGS, Stage, params, scheduled, structure
from biped_pin.fast._env_laws import addresses
from biped_pin.fast._env_rk4 import RUN_ARGS, emit_run

__all__ = ["N_GRF", "N_SCAL", "N_WORK", "EnvCode", "code", "run"]

N_GRF = 3
"""Ground reaction per foot: (F_y [N], F_z [N], centre of pressure y [m])."""
N_SCAL = 6
"""Scalars per sample: t [s], support force [N], kinetic, potential, contact elastic energy
[J], contact power [W]."""
N_WORK = 4
"""Work terms (:data:`biped_pin.sim.environment_record.WORK_TERMS`): actuators, support (+
guidance), resistance, contact."""

_C_TYPES: dict[Any, Any] = {ir.DoubleType(): ctypes.c_double, ir.IntType(64): ctypes.c_int64}
_C_RUN = ctypes.CFUNCTYPE(None, *[_C_TYPES.get(t, ctypes.c_void_p) for t in RUN_ARGS])
_MAGIC = b"biped_pin env 1\0"


@dataclass(frozen=True, eq=False)
class EnvCode:
    """A compiled kernel: its code library (keep it alive: it owns the machine code), the
    ``run`` entry (ctypes), the law wrappers' addresses in :data:`LAWS` order, the sizes of
    its scratch arrays ``buf`` and ``S``, and whether it was ``"compiled"`` or ``"loaded"``
    from the disk cache."""

    library: Any
    run: Any
    laws: np.ndarray
    n_buf: int
    n_scratch: int
    origin: str


_CODE: dict[Any, EnvCode] = {}  # by structure; compiled code, not a verification: never emptied
_LOADED: dict[str, EnvCode] = {}  # by content: one symbol per name in numba's JIT
_STAMP: list[str] = []


def code(tr: Any, en: Any) -> EnvCode:
    """The compiled kernel of ``tr`` under the structure of ``en`` (cached in the process)."""
    key = structure(tr, en)
    hit = _CODE.get(key)
    if hit is None:
        hit = _CODE[key] = _compiled(tr, en)
    return hit


def _digest(tr: Any, en: Any, codegen: Any) -> str:
    """SHA-256 of everything the machine code depends on: the structure of (tr, en), the law
    table, the host (triple, CPU name, features), numba, llvmlite and the package's sources."""
    import llvmlite
    import numba

    if not _STAMP:
        _STAMP.append(_disk_cache.kernel_stamp())
    parts = (structure(tr, en), LAWS, codegen.magic_tuple(), numba.__version__,
             llvmlite.__version__, _STAMP[0])  # fmt: skip
    return hashlib.sha256(repr(parts).encode()).hexdigest()


def _path(digest: str) -> Path:
    return _disk_cache.cache_folder(_STAMP[0]) / f"env-{digest[:32]}.bin"


def _load(codegen: Any, name: str, path: Path) -> Any:
    """The library stored at ``path`` (its checksum verified), or None."""
    parts = _disk_cache.load_object(path, _MAGIC)
    return None if parts is None else codegen.unserialize_library((name, "object", parts))


def _store(library: Any, path: Path) -> None:
    """Keep the library's object code and bitcode at ``path`` (written whole, then renamed;
    a read-only cache folder: compiled again by the next process)."""
    _disk_cache.store_object(library, path, _MAGIC)


def _compiled(tr: Any, en: Any) -> EnvCode:
    """Write the stage and the loop of ``tr`` under the structure of ``en`` as LLVM IR and
    compile them with numba's code generator (the host CPU's instructions, numba's
    optimisation level), or load their machine code from the package's cache folder (keyed by
    :func:`_digest`), where a compilation is kept for later processes."""
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.registry import cpu_target

    codegen = cpu_target.target_context.codegen()
    digest = _digest(tr, en, codegen)
    hit = _LOADED.get(digest)
    if hit is not None:
        return hit
    name = f"biped_pin_env_{digest[:24]}"
    n, nc = int(tr.parent.size), int(en.cbody.size)
    n_res = N_RES + 2 * int(en.legs.size)
    laws = addresses(LAWS)
    with global_compiler_lock:
        library = _load(codegen, name, _path(digest))
        origin = "loaded"
        if library is None:
            module = codegen._create_empty_module(name)
            stage = ir.Function(module, ir.FunctionType(ir.VoidType(), STAGE_ARGS), f"{name}_stage")
            stage.linkage = "internal"
            stage.attributes.add("noinline")
            stage.attributes.add("nounwind")
            Stage(stage, tr, en).emit()
            fn = ir.Function(module, ir.FunctionType(ir.VoidType(), RUN_ARGS), f"{name}_run")
            fn.attributes.add("nounwind")
            emit_run(fn, stage, n, [int(x) for x in en.legs], n_res)
            library = codegen.create_library(name)
            library.enable_object_caching()
            library.add_ir_module(module)
            library.finalize()
            _store(library, _path(digest))
            origin = "compiled"
        addr = library.get_pointer_to_function(f"{name}_run")
    table = np.array([laws[k] for k in LAWS], dtype=np.int64)
    out = EnvCode(library, _C_RUN(addr), table, 5 * nc + 5, 14 * n + 4 * n_res + 4, origin)
    _LOADED[digest] = out
    return out


def _ptr(x: np.ndarray, dtype: Any = np.float64) -> int:
    assert x.dtype == dtype and x.flags.c_contiguous, "the kernel reads C-ordered arrays"
    return int(x.ctypes.data)


def run(
    tr: Any, en: Any, re: Any, T0: np.ndarray, Q0: np.ndarray, V0: np.ndarray,
    TAU0: np.ndarray, grid: Any, rec: np.ndarray, scal: np.ndarray, grf_rec: np.ndarray,
    work_rec: np.ndarray, sat: np.ndarray,
) -> tuple[int, int, int]:  # fmt: skip
    """RK4 from each initial state (T0[s] [s], Q0[s], V0[s]) in turn over ``grid``
    (continuous control) under the law plus the constant generalised force ``TAU0[s]`` (zero
    for a run), recording every ``grid.every``-th sample and the last of each, one after the
    other: ``rec`` (7, N, nv) = q, v, a, tau (leg torques in their scenario slots, zero on
    the root), q_des, v_des, a_des (legs in their slots); ``scal`` (:data:`N_SCAL`, N) = t,
    support force [N], kinetic, potential, contact elastic energy [J], contact power [W];
    ``grf_rec`` (N, 2, 3) per foot (right, left); ``work_rec`` (N, 4) cumulative work [J] of
    :data:`N_WORK` (RK4-weighted stage powers); ``sat`` (n_legs,) saturated-sample counts
    (int64). With ``grid.n_steps`` = 0 each state gives its one sample: the closed loop's
    stage at m states (the verification and the step check). Returns (rows written, failed
    step or -1, failed coordinate)."""
    if int(grid.every) < 1:
        raise ValueError(f"record stride grid.every = {grid.every}: must be >= 1")
    c = code(tr, en)
    n, nl = Q0.shape[1], en.legs.shape[0]
    breaks = np.ascontiguousarray(re.breaks, dtype=float)
    coeffs = np.ascontiguousarray(re.coeffs, dtype=float)
    par = params(en)
    W = np.zeros((kn.NW, max(nl, 1)))
    buf, S = np.zeros(c.n_buf), np.zeros(c.n_scratch)
    out = np.zeros(3, dtype=np.int64)
    fft = np.ascontiguousarray(en.fft if scheduled(en) else np.zeros(1), dtype=float)
    nfft = fft.shape[0] if scheduled(en) else 0
    assert rec.shape[0] == 7 and rec.shape[2] == n and scal.shape[1] == rec.shape[1]
    c.run(_ptr(T0), _ptr(Q0), _ptr(V0), _ptr(TAU0), Q0.shape[0], float(grid.dt),
          int(grid.n_steps), int(grid.every), float(grid.vmax), _ptr(rec), _ptr(scal),
          _ptr(grf_rec), _ptr(work_rec), _ptr(sat, np.int64), rec.shape[1], _ptr(breaks),
          breaks.shape[0], _ptr(coeffs), int(bool(re.periodic)), _ptr(W), _ptr(par), _ptr(buf),
          _ptr(S), _ptr(out, np.int64), _ptr(fft), nfft, _ptr(c.laws, np.int64))  # fmt: skip
    return int(out[0]), int(out[1]), int(out[2])
