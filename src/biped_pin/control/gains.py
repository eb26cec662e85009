"""Default PD gains by closed-loop bandwidth: one natural frequency and damping ratio for every
joint, whatever its inertia (docs/configuration.md, "Default gains")."""

from __future__ import annotations

from typing import Any

import numpy as np

from biped_pin._checks import positive

__all__ = ["DEFAULT_BANDWIDTH", "DEFAULT_DAMPING", "bandwidth_gains"]

DEFAULT_BANDWIDTH = 50.0
"""Default closed-loop natural frequency w [rad/s] of every joint (docs/configuration.md)."""

DEFAULT_DAMPING = 1.0
"""Default closed-loop damping ratio zeta [-] of every joint: critical damping."""


def bandwidth_gains(
    bm: Any, bandwidth: float = DEFAULT_BANDWIDTH, damping: float = DEFAULT_DAMPING
) -> tuple[dict[str, float], dict[str, float]]:
    """Per-joint PD gains by role: Kp_i = I_i w^2 [N m/rad], Kv_i = 2 zeta w I_i [N m s/rad].

    I_i [kg m^2] is the joint's diagonal entry of M at the standing pose ``bm.q_rest``, armature
    (an actuator's J N^2) included: each joint alone, I qdd + Kv qd + Kp q = 0, then has the
    natural frequency w = ``bandwidth`` [rad/s] and damping ratio zeta = ``damping``, and the
    fastest closed-loop pole is near w (zeta + sqrt(zeta^2 - 1)) whatever the joint's inertia
    (the paper's scalar gains put the ankle's pole at -Kv / I_ankle, ~ -8000 1/s without
    armature). The gains are diagonal and positive, so PD + gravity keeps its Lyapunov
    certificate (eq. 29).
    """
    positive("[controller] bandwidth", bandwidth)
    positive("[controller] damping", damping)
    from biped_pin.dynamics.rigid_body import mass_matrix

    inertia = np.diag(mass_matrix(bm, bm.q_rest))
    kp = {r.role: float(inertia[r.index] * bandwidth**2) for r in bm.roles.values()}
    kv = {r.role: float(2.0 * damping * bandwidth * inertia[r.index]) for r in bm.roles.values()}
    return kp, kv
