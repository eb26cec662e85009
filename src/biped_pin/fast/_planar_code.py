"""The generated planar code of one model: compiled once per machine, kept on disk, called.

:func:`code` writes the lean loop of a model (:mod:`biped_pin.fast._planar_codegen`: the packed
leg constants and joint indices folded in) and compiles it with numba's code generator (the
host CPU's instructions, numba's optimisation level), or loads its machine code from the
package's cache folder (:mod:`biped_pin.fast._ir_cache`: ``planar-<32 hex digits>.bin``,
keyed by the constants, the host, numba, llvmlite and the package's sources). numba compiles
nothing for it.

:func:`run` and :func:`jacobians` are :func:`biped_pin.fast.loop.run` with ``general`` None in
its RECORD and JACOBIAN modes (the same arguments and outputs; the common run, its step
check and the model check). :func:`first_use` says whether the next call compiles, loads or
finds the code ready (the progress bar's note).
"""

from __future__ import annotations

import ctypes
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_pin.fast import _ir_cache
from biped_pin.fast.structs import Curve, Law, Legs, Outputs, Steps

__all__ = ["PlanarCode", "Windows", "code", "first_use", "jacobians", "run"]

_P = ctypes.c_void_p
_C_RUN = ctypes.CFUNCTYPE(None, *([_P] * 8))
_C_JAC = ctypes.CFUNCTYPE(None, _P, _P, _P, ctypes.c_int64, ctypes.c_int64, ctypes.c_double)


@dataclass(frozen=True, eq=False)
class PlanarCode:
    """A compiled model: its :class:`~biped_pin.fast._ir_cache.Library` (keep it alive: it owns
    the machine code), the ``run`` and ``jac`` entries (ctypes), and whether it was
    ``"compiled"`` or ``"loaded"`` from disk."""

    library: Any
    run: Any
    jac: Any
    origin: str


_BY_MODEL: dict[bytes, PlanarCode] = {}  # compiled code, not a verification: never emptied


def first_use(P: np.ndarray, idx: np.ndarray) -> str:
    """What the next :func:`code` of this model does in this process: ``"ready"``,
    ``"load"`` (its machine code is in the cache folder) or ``"compile"``."""
    key = _ir_cache.model_key(P, idx)
    return "ready" if key in _BY_MODEL else _ir_cache.state("planar", key)


def code(P: np.ndarray, idx: np.ndarray) -> PlanarCode:
    """The compiled code of the model of packed constants ``P`` (2, 12) and joint indices
    ``idx`` (2, 3) (module docstring), cached in the process."""
    key = _ir_cache.model_key(P, idx)
    hit = _BY_MODEL.get(key)
    if hit is None:
        P0, idx0 = np.array(P, dtype=float), np.array(idx, dtype=np.int64)
        lib = _ir_cache.library("planar", key, lambda m: _emit(m, P0, idx0), ("run", "jac"))
        run_, jac_ = _C_RUN(lib.addresses["run"]), _C_JAC(lib.addresses["jac"])
        hit = _BY_MODEL[key] = PlanarCode(lib, run_, jac_, lib.origin)
    return hit


def _emit(module: Any, P: np.ndarray, idx: np.ndarray) -> None:
    """The writer, imported only to compile (it imports numba's trigonometry definitions)."""
    from biped_pin.fast._planar_codegen import emit

    emit(module, P, idx)


def _ptr(x: np.ndarray, dtype: Any = np.float64) -> int:
    assert x.dtype == dtype and x.flags.c_contiguous, "the generated code reads C-ordered arrays"
    return int(x.__array_interface__["data"][0])


def _gains(co: Law) -> np.ndarray:
    return np.concatenate((co.kp.diagonal(), co.kv.diagonal()))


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
    fpar = np.concatenate((co.kp.diagonal(), co.kv.diagonal(), (dt, vmax, mo.offset)))
    ipar = np.array([n_steps, every, co.kind, int(bool(re.periodic)), breaks.shape[0],
                     rec6.shape[1], k0, k1, row, hint, 0, 0], dtype=np.int64)  # fmt: skip
    c.run(_ptr(W), _ptr(Mp), _ptr(rec6), _ptr(rec1), _ptr(breaks), _ptr(coeffs), _ptr(fpar),
          _ptr(ipar, np.int64))  # fmt: skip
    return int(ipar[8]), int(ipar[9]), int(ipar[10]), int(ipar[11])


class Windows:
    """The step check's RK4 windows in the generated code (the ``run`` entry, RECORD,
    continuous control): each call is :func:`run` from ``k0 = 0`` with a fresh workspace
    (``kernel.workspace()``'s values), the reference shifted so that the code's time 0 is
    ``ts`` [s], no speed limit: the same arguments number for number, so the same numbers bit
    for bit. The argument arrays and their addresses are made once per step check and
    refilled by every window (one thread; nothing outlives the check)."""

    def __init__(self, mo: Legs, re: Curve, co: Law) -> None:
        from biped_pin.fast import _loop_args as kn  # numba-free constants

        assert co.diag and re.coeffs.shape[1:] == (6, 6), "the lean loop: diagonal gains, 6 joints"
        self._run = code(mo.P, mo.idx).run
        self._w0 = np.zeros((kn.NW, 6))
        self._w0[kn.W_TREF, :] = np.nan  # no reference cached yet
        self._qv = (kn.W_Q, kn.W_V)
        self._breaks, self._coeffs = re.breaks, re.coeffs
        self._W, self._Mp = np.empty_like(self._w0), np.empty((2, 6))
        self._b = np.empty_like(re.breaks)  # the shifted breaks
        self._fpar = np.concatenate((co.kp.diagonal(), co.kv.diagonal(), (0.0, np.inf, mo.offset)))
        self._ipar = np.empty(12, np.int64)
        self._head = (co.kind, int(bool(re.periodic)), re.breaks.shape[0])
        self._args = [_ptr(x) for x in (self._W, self._Mp, self._b, self._coeffs, self._fpar)]
        self._args.append(_ptr(self._ipar, np.int64))
        self._rec: dict[int, tuple[np.ndarray, int]] = {}  # n_rec -> (rec6 and rec1, address)

    def __call__(
        self, ts: float, q: np.ndarray, v: np.ndarray, h: float, steps: int, every: int
    ) -> tuple[np.ndarray | None, tuple[np.ndarray, np.ndarray]]:
        """``steps`` RK4 steps of ``h`` [s] from (q [rad], v [rad/s]) at ``ts`` [s]: the torque
        [N m] of every ``every``-th sample (None when the run diverged) and the end state."""
        if steps % every:
            raise ValueError(f"steps = {steps} is not a multiple of every = {every}")
        n_rec = steps // every + 1
        rec = self._rec.get(n_rec)
        if rec is None:
            buf = np.empty(59 * n_rec)  # rec6 (9, N, 6) then rec1 (5, N), as run's
            rec = self._rec[n_rec] = (buf, _ptr(buf))
        buf, a = rec
        iq, iv = self._qv
        W, ipar = self._W, self._ipar
        W[:] = self._w0
        W[iq], W[iv] = q, v
        self._Mp.fill(0.0)
        np.subtract(self._breaks, float(ts), out=self._b)
        self._fpar[12] = h  # dt; vmax inf
        kind, periodic, nb = self._head
        ipar[:] = (steps, every, kind, periodic, nb, n_rec, 0, steps, 0, 0, 0, 0)
        pW, pM, pb, pc, pf, pi = self._args
        self._run(pW, pM, a, a + 8 * 54 * n_rec, pb, pc, pf, pi)
        end = (W[iq].copy(), W[iv].copy())
        if ipar[9] >= 0:  # the failed step
            return None, end
        return buf[: 54 * n_rec].reshape(9, n_rec, 6)[3].copy(), end  # rec6[3]: tau


def jacobians(mo: Legs, co: Law, R: np.ndarray, J: np.ndarray, h: float) -> None:
    """:func:`biped_pin.fast.points.jacobians` for ``general`` None: the central differences
    of step ``h`` at the reference rows R (T, 3, 6) into J (T, 12, 12)."""
    assert co.diag and R.shape[1:] == (3, 6) and J.shape == (R.shape[0], 12, 12)
    c = code(mo.P, mo.idx)
    c.jac(_ptr(R), _ptr(J), _ptr(_gains(co)), R.shape[0], int(co.kind), float(h))
