"""The paper's stability argument checked on a simulated run (eq. 29-33).

For PD + gravity compensation and a constant set point, V = 1/2 v'M v + 1/2 e'Kp e (v = dq/dt) is
non-increasing, dV/dt = -v'Kv v (eq. 31, via the skew symmetry of Mdot - 2C), and by
LaSalle's invariance principle e and v tend to 0. :func:`lyapunov_certificate` measures
each of these on any result; for a tracking reference it reports the same numbers, which
then need not satisfy the set-point bounds.

A run with an environment (contact, support, resistance: ``result.info.lyapunov_applies`` is
False) is outside the argument: those forces are not part of V. Its report is marked
(``applies`` False, NaN measures, ``certified`` False, ``note`` saying why), never certified.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from biped_pin.errors import ConfigError
from biped_pin.sim.result import SimulationResult

__all__ = ["LyapunovReport", "lyapunov_certificate"]


@dataclass(frozen=True)
class LyapunovReport:
    """Measured Lyapunov quantities of a run (energies [J], powers [W], angles [rad])."""

    set_point: bool
    V0: float
    V_end: float
    max_increase: float
    nonincreasing: bool
    identity_error: float
    derivative_error: float
    final_error: float
    final_velocity: float
    converged: bool
    applies: bool = True
    note: str = ""

    @property
    def certified(self) -> bool:
        """All of the paper's claims hold on this run (set point, V down, identity, LaSalle)."""
        return (
            self.applies
            and self.set_point
            and self.nonincreasing
            and self.converged
            and (self.identity_error <= 1e-6 * max(1.0, self.V0))
        )


def lyapunov_certificate(
    result: SimulationResult, *, rtol: float = 1e-6, error_tol: float = 1e-3
) -> LyapunovReport:
    """Measure V's monotonicity, dV/dt = -v'Kv v and convergence on ``result``.

    ``max_increase`` is the largest step-to-step rise of V [J]; ``nonincreasing`` allows
    ``rtol * V0`` for integration error. ``identity_error`` is max |dV/dt + v'Kv v| [W]
    (the exact recorded dV/dt, see :mod:`biped_pin.sim.result`); ``derivative_error`` compares the
    recorded dV/dt with a central difference of V (relative to max |dV/dt|). ``converged``:
    final |e| and |v| below ``error_tol`` [rad], [rad/s].
    """
    if result.info.kp is None or result.info.kv is None:
        raise ConfigError(
            f"result of controller {result.info.controller!r} has no Kp/Kv; the "
            "Lyapunov function of eq. 29 needs them (use pd-gravity)"
        )
    if len(result.t) < 3:
        raise ConfigError("result has fewer than 3 samples; simulate longer")
    if not result.info.lyapunov_applies:
        nan = float("nan")
        note = next((n for n in result.info.notes if "Lyapunov" in n), "")
        return LyapunovReport(
            set_point=False, V0=nan, V_end=nan, max_increase=nan, nonincreasing=False,
            identity_error=nan, derivative_error=nan, final_error=nan, final_velocity=nan,
            converged=False, applies=False,
            note=note or "an environment acts on the legs: eq. 29 does not certify this run",
        )  # fmt: skip
    kv = np.asarray(result.info.kv)
    V, Vdot, t = result.V, result.Vdot, result.t
    set_point = bool(
        np.ptp(result.q_des, axis=0).max() == 0.0
        and not np.any(result.v_des)
        and not np.any(result.a_des)
    )
    rises = np.diff(V)
    max_increase = float(max(rises.max(), 0.0))
    identity = np.abs(Vdot + np.einsum("ni,ij,nj->n", result.v, kv, result.v))
    central = (V[2:] - V[:-2]) / (t[2:] - t[:-2])
    scale = max(float(np.abs(Vdot).max()), 1e-300)
    derivative_error = float(np.abs(central - Vdot[1:-1]).max() / scale)
    final_error = float(np.abs(result.error[-1]).max())
    final_velocity = float(np.abs(result.v[-1]).max())
    return LyapunovReport(
        set_point=set_point,
        V0=float(V[0]),
        V_end=float(V[-1]),
        max_increase=max_increase,
        nonincreasing=max_increase <= rtol * max(float(V[0]), 1e-300),
        identity_error=float(identity.max()),
        derivative_error=derivative_error,
        final_error=final_error,
        final_velocity=final_velocity,
        converged=final_error < error_tol and final_velocity < error_tol,
    )
