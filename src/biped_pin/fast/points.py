"""The planar loop at single states: the step check's Jacobians, the model check's terms.

Each evaluation is one call of :func:`biped_pin.fast.loop.run` with no step (``n_steps = 0``):
the first RK4 stage of the state in W[W_Q], W[W_V], whose acceleration, packed M, gravity and
link cosines the loop leaves in W[W_A1], ``Mp``, W[W_G] and W[W_CS]. So the Jacobians of the
step check and the closed form checked against Pinocchio are the run's own code (same legs,
same law), and their first use compiles nothing beyond the loop the run needs anyway
(:func:`jacobians`, a small compiled loop of calls, takes the run's specialisation of the
loop; :func:`terms` and :func:`potential`, Python calls, the lean one with a zero-gain PD).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from biped_pin.fast import kernel as kn
from biped_pin.fast import loop as lp
from biped_pin.fast.structs import Curve, Law, Legs, Outputs, Steps, steps

__all__ = ["first_stage", "jacobians", "potential", "terms"]


def first_stage() -> tuple[Steps, Outputs]:
    """The grid (no step) and the outputs (one row) of a call of
    :func:`biped_pin.fast.loop.run` that evaluates the first stage of the state in W only."""
    rec6, rec1, sat = np.empty((9, 1, 6)), np.empty((5, 1)), np.zeros(6, np.int64)
    return steps(1.0, 0, 0, 1, np.inf), lp.record_outputs(rec6, rec1, sat)


@njit(cache=True, error_model="numpy", fastmath={"contract"}, **lp.NO_REFCOUNT)
def jacobians(mo, re, co, general, grid, out, W, Mp, S, R, h, J):
    """Central-difference Jacobians of the closed loop x' = (v, a(x)) into J (T, 12, 12), at
    x = (q_des, v_des) of each reference row R[t] = (q_des, v_des, a_des) (T, 3, 6), with
    the step ``h`` [rad, rad/s] and the torque law and limits of ``co`` (``general``: of
    :func:`biped_pin.fast.loop.general`), as
    :func:`biped_pin.control.stability.closed_loop_eigenvalues` does with Python calls.
    ``grid``, ``out``: of :func:`first_stage`; ``re`` only types the call of the loop (the
    reference of each row is R[t]); ``W``, ``Mp``: a :func:`biped_pin.fast.kernel.workspace`,
    ``S`` (7, 18): the loop's :func:`biped_pin.fast.loop.scratch` and a row for the forward
    differences (allocated by the caller: this function allocates nothing and is compiled
    without reference counting, as the loop)."""
    fp = S[6, 0:12]
    L = S[0:6]
    k0 = grid.n_steps  # 0
    for t in range(R.shape[0]):
        for k in range(12):
            for sign in (1.0, -1.0):
                W[kn.W_TREF, 0] = 0.0  # the loop's time 0 has the reference R[t]
                for i in range(6):
                    W[kn.W_QD, i], W[kn.W_VD, i], W[kn.W_AD, i] = R[t, 0, i], R[t, 1, i], R[t, 2, i]
                    W[kn.W_Q, i], W[kn.W_V, i] = R[t, 0, i], R[t, 1, i]
                if k < 6:
                    W[kn.W_Q, k] += sign * h
                else:
                    W[kn.W_V, k - 6] += sign * h
                lp.run(mo, re, co, general, grid, out, W, Mp, L, k0, k0, k0, k0)
                for i in range(6):
                    if sign > 0.0:
                        fp[i], fp[6 + i] = W[kn.W_V, i], W[kn.W_A1, i]
                    else:
                        J[t, i, k] = (fp[i] - W[kn.W_V, i]) / (2.0 * h)
                        J[t, 6 + i, k] = (fp[6 + i] - W[kn.W_A1, i]) / (2.0 * h)


def _at(
    P: np.ndarray, idx: np.ndarray, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, Legs]:
    """W (state q, v; reference zero) and Mp after the first stage at (q, v) with zero torque
    (a PD of zero gains: zero at any state), and the Legs of (P, idx)."""
    mo = Legs(np.array(P, dtype=float), np.array(idx, dtype=np.int64), 0.0)
    W, Mp = kn.workspace()
    W[kn.W_Q], W[kn.W_V] = q, v
    re = Curve(np.array([0.0, 1.0]), np.zeros((1, 6, 6)), False)
    co = Law(kn.PD, np.zeros((6, 6)), np.zeros((6, 6)), np.full(6, np.inf), True)
    lp.run(mo, re, co, lp.general(co, 0), *first_stage(), W, Mp, lp.scratch(), 0, 0, 0, 0)
    return W, Mp, mo


def terms(
    P: np.ndarray, idx: np.ndarray, q: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form (M (6, 6) [kg m^2], C(q, v) v [N m], g [N m]) at one state, through the
    kernel's own code (zero torque: M a = -C v - g)."""
    W, Mp, mo = _at(P, idx, q, v)
    M = np.zeros((6, 6))
    for lg in range(2):
        M[np.ix_(mo.idx[lg], mo.idx[lg])] = kn.unpack_mass(Mp[lg])
    g = W[kn.W_G].copy()
    return M, -(M @ W[kn.W_A1]) - g, g


def potential(P: np.ndarray, idx: np.ndarray, offset: float, q: np.ndarray) -> float:
    """Gravitational potential energy [J] at q (Pinocchio's, given its ``offset``)."""
    W, _, mo = _at(P, idx, q, np.zeros(6))
    u = float(offset)
    for lg in range(2):
        u -= float(mo.P[lg, 6:9] @ W[kn.W_CS, 3 * lg : 3 * lg + 3])
    return u
