"""The generated batch code of one model: compiled once per machine, kept on disk, called from
threads.

:func:`code` writes the batch's common loop of a model (:mod:`biped_pin.fast._batch_codegen`)
and compiles it with numba's code generator, or loads its machine code from the package's
cache folder (:mod:`biped_pin.fast._ir_cache`: ``batch-<32 hex digits>.bin``); numba compiles
nothing for it. :func:`lean` says whether a batch takes it (continuous PD or PD + gravity,
diagonal gains, no torque limit: :func:`biped_pin.fast.loop.general` None); :func:`run` is
:func:`biped_pin.fast._batch_kernel.run_batch` for such a batch (the same arguments and
outputs), its runs spread over threads in slices (a ctypes call releases the GIL).
"""

from __future__ import annotations

import ctypes
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_pin.fast import _ir_cache
from biped_pin.fast.structs import Curve, Law, Legs, Steps

__all__ = ["BatchCode", "code", "first_use", "lean", "run"]

_P = ctypes.c_void_p
_C_ACC = ctypes.CFUNCTYPE(None, *([_P] * 10))


@dataclass(frozen=True, eq=False)
class BatchCode:
    """A compiled model: its :class:`~biped_pin.fast._ir_cache.Library` (keep it alive: it owns
    the machine code), the ``acc`` entry (ctypes), and whether it was ``"compiled"`` or
    ``"loaded"`` from disk."""

    library: Any
    acc: Any
    origin: str


_BY_MODEL: dict[bytes, BatchCode] = {}  # compiled code, not a verification: never emptied


def first_use(P: np.ndarray, idx: np.ndarray) -> str:
    """What the next :func:`code` of this model does in this process: ``"ready"``,
    ``"load"`` (its machine code is in the cache folder) or ``"compile"``."""
    key = _ir_cache.model_key(P, idx)
    return "ready" if key in _BY_MODEL else _ir_cache.state("batch", key)


def code(P: np.ndarray, idx: np.ndarray) -> BatchCode:
    """The compiled batch code of the model of packed constants ``P`` (2, 12) and joint
    indices ``idx`` (2, 3), cached in the process."""
    key = _ir_cache.model_key(P, idx)
    hit = _BY_MODEL.get(key)
    if hit is None:
        from biped_pin.fast._batch_codegen import emit

        P0, idx0 = np.array(P, dtype=float), np.array(idx, dtype=np.int64)
        lib = _ir_cache.library("batch", key, lambda m: emit(m, P0, idx0), ("acc",))
        hit = _BY_MODEL[key] = BatchCode(lib, _C_ACC(lib.addresses["acc"]), lib.origin)
    return hit


def lean(kind: int, hold: int, diag: np.ndarray, lim: np.ndarray) -> bool:
    """Whether a batch of law ``kind``, ZOH ``hold`` [steps], per-run diagonal flags ``diag``
    and limits ``lim`` takes the generated code: :func:`biped_pin.fast.loop.general` is None
    for each of its runs (continuous PD or PD + gravity, diagonal gains, no torque limit)."""
    from biped_pin.fast.loop import general

    eye = np.eye(6)
    return general(Law(int(kind), eye, eye, lim, bool(np.all(diag))), int(hold)) is None


def _ptr(x: np.ndarray, dtype: Any = np.float64) -> int:
    assert x.dtype == dtype and x.flags.c_contiguous, "the generated code reads C-ordered arrays"
    return int(x.__array_interface__["data"][0])


def run(
    mo: Legs, re: Curve, kind: int, Kp: np.ndarray, Kv: np.ndarray, Q0: np.ndarray,
    V0: np.ndarray, grid: Steps, m_out: np.ndarray, s_out: np.ndarray, traj: np.ndarray,
    threads: int,
) -> None:  # fmt: skip
    """:func:`biped_pin.fast._batch_kernel.run_batch` for a :func:`lean` batch: runs b with
    the diagonals of Kp[b], Kv[b] (B, 6, 6) from (Q0[b], V0[b]); metrics into m_out (B,
    len(M_FIELDS), 6), s_out (B, len(S_FIELDS)); q, v, tau every ``grid.every`` steps into
    traj (B, N, 3, 6) (NaN after a divergence); on ``threads`` threads."""
    dt, n_steps, hold, every, vmax = grid
    assert hold == 0 and re.coeffs.shape[1:] == (6, 6)
    c = code(mo.P, mo.idx)
    B = Kp.shape[0]
    gains = np.ascontiguousarray(
        np.concatenate((np.diagonal(Kp, axis1=1, axis2=2), np.diagonal(Kv, axis1=1, axis2=2)), 1)
    )
    x0 = np.ascontiguousarray(np.concatenate((Q0, V0), axis=1), dtype=float)
    rows = np.zeros(B, dtype=np.int64)
    N = traj.shape[1] if every > 0 else 0
    tr = traj if every > 0 else np.zeros((1, 1, 3, 6))
    fpar = np.array([dt, vmax, mo.offset])
    breaks, coeffs = np.ascontiguousarray(re.breaks), np.ascontiguousarray(re.coeffs)
    ptrs = (_ptr(gains), _ptr(x0), _ptr(m_out), _ptr(s_out), _ptr(tr), _ptr(rows, np.int64),
            _ptr(breaks), _ptr(coeffs), _ptr(fpar))  # fmt: skip
    keep = (gains, x0, rows, tr, fpar, breaks, coeffs)  # alive while the code runs

    def part(lo_hi: tuple[int, int]) -> None:
        ipar = np.array([lo_hi[0], lo_hi[1], n_steps, every, kind, int(bool(re.periodic)),
                         breaks.shape[0], N], dtype=np.int64)  # fmt: skip
        c.acc(*ptrs, _ptr(ipar, np.int64))

    n = max(1, min(int(threads), B))
    size = max(1, -(-B // (4 * n)))  # a few slices per thread: runs that stop early balance
    parts = [(lo, min(B, lo + size)) for lo in range(0, B, size)]
    if n == 1:
        for p in parts:
            part(p)
    else:
        with ThreadPoolExecutor(n) as pool:
            list(pool.map(part, parts))
    del keep
    if every > 0:
        for b in np.flatnonzero(s_out[:, 0] != 0.0):  # status: diverged
            traj[b, rows[b] :] = np.nan
