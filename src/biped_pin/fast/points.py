"""The planar loop at single states: the step check's Jacobians, the model check's terms.

Each evaluation is the first RK4 stage of :func:`biped_pin.fast.loop.run` (through
:func:`~biped_pin.fast.loop.step`): :func:`terms` and :func:`potential` call it with no step
(``n_steps = 0``) at the state in W[W_Q], W[W_V], whose acceleration, packed M, gravity and
link cosines the loop leaves in W[W_A1], ``Mp``, W[W_G] and W[W_CS] (a zero-gain PD: the
common run's generated code, :mod:`biped_pin.fast._planar_code`); :func:`jacobians` runs the
step check's central differences in the run's own code (the generated ``jac`` for the common
run, else the loop once in its JACOBIAN mode, one perturbed state per step). So the
Jacobians of the step check and the closed form checked against Pinocchio are the run's own
code (same legs, same law), and their first use compiles nothing beyond what the run needs
anyway. A compiled caller of the loop would cost its own compilation (0.6-0.7 s: numba
links the loop into it and LLVM optimises it again).
"""

from __future__ import annotations

import numpy as np

from biped_pin.fast import _loop_args as kn  # numba-free: the common run imports no numba
from biped_pin.fast import _loop_args as lp
from biped_pin.fast.structs import Curve, Law, Legs, Outputs, Steps, steps

__all__ = ["first_stage", "jacobians", "potential", "terms"]


def first_stage() -> tuple[Steps, Outputs]:
    """The grid (no step) and the outputs (one row) of a call of
    :func:`biped_pin.fast.loop.run` that evaluates the first stage of the state in W only."""
    rec6, rec1, sat = np.empty((9, 1, 6)), np.empty((5, 1)), np.zeros(6, np.int64)
    return steps(1.0, 0, 0, 1, np.inf), lp.record_outputs(rec6, rec1, sat)


def jacobians(
    mo: Legs, re: Curve, co: Law, general: bool | None, R: np.ndarray, h: float, J: np.ndarray
) -> None:
    """Central-difference Jacobians of the closed loop x' = (v, a(x)) into J (T, 12, 12), at
    x = (q_des, v_des) of each reference row R[t] = (q_des, v_des, a_des) (T, 3, 6), with
    the step ``h`` [rad, rad/s] and the torque law and limits of ``co`` (``general``: of
    :func:`biped_pin.fast.loop.general`), as
    :func:`biped_pin.control.stability.closed_loop_eigenvalues` does with Python calls: one
    call of :func:`biped_pin.fast.loop.run` in its JACOBIAN mode (24 T first stages; ``re``
    only types the call, the reference of each row is R[t])."""
    if general is None:  # the model's generated code (fast._planar_code)
        from biped_pin.fast import _planar_code

        _planar_code.jacobians(mo, co, R, J, h)
        return
    n = 24 * R.shape[0]
    W, Mp = kn.workspace()
    grid = steps(0.0, n - 1, 0, 1, np.inf)
    from biped_pin.fast.loop import run

    run(mo, re, co, general, grid, lp.jacobian_outputs(R, J, h), W, Mp, lp.scratch(), 0,
           n - 1, 0, 0)  # fmt: skip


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
    lp.step(mo, re, co, lp.general(co, 0), *first_stage(), W, Mp, lp.scratch(), 0, 0, 0, 0)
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
