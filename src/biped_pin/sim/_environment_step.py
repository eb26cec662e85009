"""The step check of an environment run on the compiled environment kernel: the linearisation
of :func:`biped_pin.sim._environment_path.environment_max_step` with every evaluation of the
closed loop done by the run's own compiled stage (:func:`biped_pin.fast.environment.stage`),
in two batched calls instead of ~900 Python evaluations.

The same states and the same central differences as the Pinocchio-path check: the initial
state, and ``samples`` reference poses at rest on a stopped belt with the pelvis at its static
height. That height is the root of the vertical balance

    F_z(z) + S(z) - g_z = 0

(the feet's vertical ground force, the support force and the generalised gravity of
``pelvis_z``; at rest on a stopped belt friction is zero and the contact force is the elastic
k d^n), which decreases with z; it is bracketed as :func:`~biped_pin.sim._environment_path.
initial_root` does (1 mm doubled until the forces balance, at most 1 m into the belt), then
narrowed by evaluating :data:`_SECTIONS` heights per pose and round in one batch, to 1e-12 m.
The run's own initial root stays :func:`initial_root`'s (Pinocchio): only the check's poses
are found here.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.errors import SimulationError

__all__ = ["compiled_max_step", "static_heights"]

_SECTIONS = 32
"""Heights evaluated per pose and round of the narrowing (the bracket shrinks 33-fold)."""
_H = 1e-6
"""Central-difference step [m, rad, m/s, rad/s], that of the Pinocchio-path check."""


def static_heights(scn: Any, loop: tuple[Any, Any, Any], q_legs: np.ndarray) -> np.ndarray:
    """``pelvis_z`` [m] of the static balance (module docstring) of each pose ``q_legs``
    (P, nl) [rad] on a stopped belt, the other root coordinates 0; SimulationError when no
    height within 1 m of the belt balances the body weight (as :func:`initial_root`)."""
    from biped_pin.fast.environment import stage

    ker = loop[0]
    law = ker.law._replace(belt=0.0)
    iz = scn.index("pelvis_z")
    P = q_legs.shape[0]
    base = np.array([scn.q_from_legs(ql) for ql in q_legs])
    hi = np.empty(P)
    g_z = np.empty(P)
    data = scn.model.createData()
    for p in range(P):
        pin.framesForwardKinematics(scn.model, data, base[p])
        hi[p] = scn.ground_z - min(float(data.oMf[f].translation[2]) for f in scn.contact_frames)
        g_z[p] = pin.computeGeneralizedGravity(scn.model, data, base[p])[iz]

    def net(z: np.ndarray) -> np.ndarray:  # (P, K) heights -> (P, K) net vertical force [N]
        K = z.shape[1]
        Q = np.repeat(base, K, axis=0)
        Q[:, iz] = z.ravel()
        _, grf, sp = stage(ker, law, None, np.zeros(P * K), Q, np.zeros_like(Q))
        vertical = grf[:, :, 1].sum(axis=1) + sp[:, 0]
        return vertical.reshape(P, K) - g_z[:, None]

    steps = 1e-3 * 2.0 ** np.arange(10)  # 1 mm .. 0.512 m, initial_root's doubling
    found = net(hi[:, None] - steps[None, :]) > 0.0
    if not found.any(axis=1).all():
        raise SimulationError(
            f"no pelvis height balances the body weight ({scn.weight:.4g} N) within 1 m of "
            "the belt; check the contact law's stiffness and the support"
        )
    k = np.argmax(found, axis=1)
    lo = hi - steps[k]
    hi = np.where(k > 0, hi - steps[np.maximum(k - 1, 0)], hi)
    frac = np.arange(1, _SECTIONS + 1) / (_SECTIONS + 1)
    while np.max(hi - lo) >= 1e-12:
        z = lo[:, None] + (hi - lo)[:, None] * frac[None, :]
        above = net(z) > 0.0  # True up to the balance height, False above it
        j = above.sum(axis=1)  # heights with net > 0 (the first j of the row)
        rows = np.arange(P)
        new_lo = np.where(j > 0, z[rows, np.maximum(j - 1, 0)], lo)
        hi = np.where(j < _SECTIONS, z[rows, np.minimum(j, _SECTIONS - 1)], hi)
        lo = new_lo
    return 0.5 * (lo + hi)


def compiled_max_step(
    run: Any, job: Any, loop: tuple[Any, Any, Any], samples: int
) -> tuple[float, complex]:
    """:func:`biped_pin.sim._environment_path.environment_max_step` on the compiled kernel
    ``loop`` (:func:`biped_pin.sim._compiled_path.environment_loop`): the largest stable RK4
    step [s] and the fastest eigenvalue [1/s]."""
    from biped_pin.control.stability import rk4_max_stable_step
    from biped_pin.fast.environment import stage

    scn = run.scenario
    ker, law, curve = loop
    still = law._replace(belt=0.0)
    n = scn.nv
    t_end = job.n_steps * job.dt
    times = np.linspace(0.0, t_end, samples)
    q_legs = np.array([np.asarray(job.ref(float(t))[0], dtype=float) for t in times])
    q0 = scn.q_from_legs(job.q0, run.root0)
    v0 = np.zeros(n)
    v0[scn.leg_indices] = job.v0
    Q = [q0]
    if "pelvis_z" in scn.root_names and run.environment.contact is not None:
        heights = static_heights(scn, loop, q_legs)
    else:  # initial_root without contact: the root at 0
        heights = np.zeros(samples)
    for ql, z in zip(q_legs, heights, strict=True):
        q = scn.q_from_legs(ql)
        if "pelvis_z" in scn.root_names:
            q[scn.index("pelvis_z")] = z
        Q.append(q)
    T = np.concatenate([[0.0], times])
    V = np.zeros((len(Q), n))
    V[0] = v0
    d = _H * np.eye(2 * n)  # column k perturbs q (k < n) or v (k >= n)
    dq, dv = d[:, :n], d[:, n:]
    Qs = np.concatenate([np.concatenate([q + dq, q - dq]) for q in Q])
    Vs = np.concatenate([np.concatenate([v + dv, v - dv]) for v in V])
    Ts = np.repeat(T, 4 * n)
    A = stage(ker, still, curve, Ts, Qs, Vs)[0].reshape(len(Q), 2, 2 * n, n)
    eig = []
    for s in range(len(Q)):
        J = np.zeros((2 * n, 2 * n))
        J[:n, n:] = np.eye(n)
        J[n:, :] = ((A[s, 0] - A[s, 1]) / (2 * _H)).T
        eig.append(np.linalg.eigvals(J))
    lam = np.concatenate(eig)
    return float(rk4_max_stable_step(lam)), complex(lam[np.argmax(np.abs(lam))])
