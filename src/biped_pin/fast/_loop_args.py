"""The numba-free side of the planar loop: its codes, workspace rows and Python helpers.

:mod:`biped_pin.fast.kernel` (the compiled building blocks) and :mod:`biped_pin.fast.loop`
(numba's time loop) read these names from here, and re-export them; the common run (generated
code, :mod:`biped_pin.fast._planar_code`) and its checks (:mod:`biped_pin.fast.points`) use only
this module, so they import no numba. :func:`step` imports numba's loop only for a run that
needs it (a general run: computed torque, full gains, limits, ZOH; batches).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from biped_pin.fast.structs import Law, Outputs

__all__ = [
    "ACCUMULATE",
    "COMPUTED_TORQUE",
    "JACOBIAN",
    "M_FIELDS",
    "NO_REFCOUNT",
    "NW",
    "PD",
    "PD_GRAVITY",
    "RECORD",
    "S_FIELDS",
    "W_A1",
    "W_AD",
    "W_COS",
    "W_CS",
    "W_DE",
    "W_DV",
    "W_E",
    "W_G",
    "W_PE",
    "W_Q",
    "W_QD",
    "W_SAT",
    "W_SIN",
    "W_TAU",
    "W_TREF",
    "W_V",
    "W_VD",
    "W_Y",
    "general",
    "jacobian_outputs",
    "record_outputs",
    "scratch",
    "step",
    "unpack_mass",
    "workspace",
]

PD_GRAVITY, PD, COMPUTED_TORQUE = 0, 1, 2
"""Controller codes of the kernels (``BoundController.kind`` pd-gravity, pd, computed-torque)."""

# Rows of the (NW, 6) workspace; W[W_TREF, 0] is the time of the reference in W_QD..W_AD.
W_Q, W_V, W_QD, W_VD, W_AD, W_E, W_DE, W_PE, W_DV, W_TAU, W_SAT, W_G, W_CS, W_A1 = range(14)
W_TREF, W_Y, W_SIN, W_COS = 14, 15, 16, 17
NW = 18


def unpack_mass(m: np.ndarray) -> np.ndarray:
    """A leg's 3x3 M [kg m^2] from its packed row ``m11 m12 m13 m22 m23 m33``."""
    return np.array([[m[0], m[1], m[2]], [m[1], m[3], m[4]], [m[2], m[4], m[5]]])


def workspace() -> tuple[np.ndarray, np.ndarray]:
    """Fresh (W, Mp) work arrays (no reference cached yet)."""
    W = np.zeros((NW, 6))
    W[W_TREF, :] = np.nan
    return W, np.zeros((2, 6))


RECORD, ACCUMULATE, JACOBIAN = 0, 1, 2

M_FIELDS: tuple[str, ...] = (
    "sum_e2", "peak_e", "peak_tau", "sum_tau2", "peak_v", "peak_p", "sum_p", "sum_pos_p",
    "saturated", "q_final", "v_final", "first_e2", "first_tau2", "first_p", "first_pos_p",
    "last_e2", "last_tau2", "last_p", "last_pos_p",
)  # fmt: skip
"""Per-joint accumulators (len(M_FIELDS), 6): sums over samples, peaks, counts, ends."""
S_FIELDS: tuple[str, ...] = (
    "status", "fail_time", "fail_joint", "t_last", "n_samples", "dV_max", "Vdot_max", "V_first",
    "V_last",
)  # fmt: skip
"""Per-run scalars: 0 complete / 1 diverged, time [s], joint, last sample time [s], samples,
largest V increase between samples [J], largest Vdot [W], V at the first and last sample [J]."""

NO_REFCOUNT: dict[str, Any] = {"_nrt": False}
"""numba's flag compiling :func:`run` without reference counting: it allocates nothing (its
scratch comes from :func:`scratch`), and with counting every stage incremented and decremented
the arrays of its structures atomically (about half of the loop's time, measured with
``perf``), as in :mod:`biped_pin.fast._env_loop`."""


def general(co: Law, hold: int) -> bool | None:
    """The ``general`` argument of :func:`run` for the law ``co`` and ZOH ``hold`` [steps]:
    ``None`` when every stage takes the lean legs (:func:`~biped_pin.fast.kernel.leg_lean`:
    continuous PD or PD + gravity, diagonal gains, no torque limit), else ``True``."""
    lean = hold == 0 and co.diag and co.kind != COMPUTED_TORQUE
    return None if lean and not np.any(np.isfinite(co.lim)) else True


def scratch() -> np.ndarray:
    """The scratch of :func:`run` (6, 18): the four RK4 stage rows (q, v, a), the state and
    the diagonal gains (made here: :func:`run` allocates nothing)."""
    return np.zeros((6, 18))


def step(
    mo: Any, re: Any, co: Any, general: bool | None, grid: Any, out: Outputs, W: np.ndarray,
    Mp: np.ndarray, S: np.ndarray, k0: int, k1: int, row: int, hint: int,
) -> tuple[int, int, int, int]:  # fmt: skip
    """:func:`biped_pin.fast.loop.run` for every caller: the common run (``general`` None,
    RECORD) through the model's generated code (:func:`biped_pin.fast._planar_code.run`, the
    same operations: numba compiles nothing for it), every other run through numba's
    :func:`~biped_pin.fast.loop.run`."""
    if general is None and out.mode == RECORD:
        from biped_pin.fast import _planar_code

        return _planar_code.run(mo, re, co, grid, out, W, Mp, k0, k1, row, hint)
    from biped_pin.fast.loop import run  # numba's loop: imported (and numba) only here

    return run(mo, re, co, general, grid, out, W, Mp, S, k0, k1, row, hint)


def record_outputs(rec6: np.ndarray, rec1: np.ndarray, sat: np.ndarray) -> Outputs:
    """RECORD into rec6 (9, N, 6), rec1 (5, N), sat (6,) int64; placeholders for the rest."""
    m, s = np.empty((len(M_FIELDS), 6)), np.empty(len(S_FIELDS))
    R, J = np.empty((0, 3, 6)), np.empty((0, 12, 12))
    return Outputs(RECORD, rec6, rec1, sat, m, s, np.empty((0, 0, 3, 6)), 0, R, J, 0.0)


def jacobian_outputs(R: np.ndarray, J: np.ndarray, h: float) -> Outputs:
    """JACOBIAN: central differences of step ``h`` [rad, rad/s] at the reference rows R (T, 3,
    6) = (q_des, v_des, a_des) into J (T, 12, 12) (:func:`run`'s docstring)."""
    out = record_outputs(np.empty((9, 0, 6)), np.empty((5, 0)), np.zeros(6, np.int64))
    return out._replace(mode=JACOBIAN, R=R, J=J, h=float(h))
