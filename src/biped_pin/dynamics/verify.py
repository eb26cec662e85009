"""Check a loaded model against the paper's properties 1-7 and the closed form.

``verify_model(bm)`` samples seeded random states and measures, for each property, the
largest violation; ``biped-pin check`` prints the table and exits non-zero on a failure. It is
the first thing to run on your own URDF.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin import dynamics
from biped_pin.errors import ConfigError, ModelError
from biped_pin.model.joint_map import SIDES
from biped_pin.model.loader import BipedModel

__all__ = ["Check", "VerifyReport", "verify_model"]


@dataclass(frozen=True)
class Check:
    """One property: its largest measured violation against a tolerance."""

    name: str
    value: float
    tolerance: float
    detail: str = ""
    applicable: bool = True

    @property
    def passed(self) -> bool:
        return (not self.applicable) or self.value <= self.tolerance


@dataclass(frozen=True)
class VerifyReport:
    """All checks of one model over ``samples`` random states."""

    model: str
    samples: int
    checks: tuple[Check, ...]

    @property
    def passed(self) -> bool:
        return all(c.passed for c in self.checks)

    def to_text(self) -> str:
        w = max(len(c.name) for c in self.checks)
        lines = [
            f"model {self.model!r}: {self.samples} seeded random states",
            f"{'property'.ljust(w)}  {'max error':>11}  {'tolerance':>9}  result  detail",
        ]
        for c in self.checks:
            value = f"{c.value:11.3e}" if c.applicable else f"{'-':>11}"
            verdict = "n/a" if not c.applicable else ("ok" if c.passed else "FAIL")
            lines.append(f"{c.name.ljust(w)}  {value}  {c.tolerance:9.1e}  {verdict:6}  {c.detail}")
        lines.append("all checks passed" if self.passed else "SOME CHECKS FAILED")
        return "\n".join(lines)


def _random_states(bm: BipedModel, n: int, seed: int) -> list[tuple[np.ndarray, ...]]:
    rng = np.random.default_rng(seed)
    lo, hi = bm.position_limits
    lo = np.where(np.isfinite(lo) & (lo > -10), lo, -np.pi)
    hi = np.where(np.isfinite(hi) & (hi < 10), hi, np.pi)
    return [
        (
            rng.uniform(lo, hi),
            rng.uniform(-4, 4, bm.nq),
            rng.uniform(-20, 20, bm.nq),
            rng.uniform(-30, 30, bm.nq),
        )
        for _ in range(n)
    ]


def _grad(f, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    return np.array([(f(x + h * e) - f(x - h * e)) / (2 * h) for e in np.eye(x.size)])


def _twist_kinetic_energy(bm: BipedModel, q: np.ndarray, v: np.ndarray) -> float:
    """K from the body twists, sum 1/2 v_i' I_i v_i, plus the rotors' 1/2 armature v^2 [J].

    Independent of CRBA. (Pinocchio 4.1's computeKineticEnergy leaves out the armature of
    RevoluteUnaligned joints, so it is not used here.)
    """
    pin.forwardKinematics(bm.model, bm.data, q, v)
    bodies = sum(bm.model.inertias[i].vtiv(bm.data.v[i]) for i in range(1, bm.model.njoints))
    return 0.5 * float(bodies) + 0.5 * float(bm.armature @ v**2)


def verify_model(bm: BipedModel, *, samples: int = 50, seed: int = 0) -> VerifyReport:
    """Measure properties 1-7, RNEA consistency, energy balance and the closed form."""
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ConfigError(f"samples = {samples!r} must be an integer >= 1")
    worst = dict.fromkeys(("sym", "pd", "k", "c5", "skew", "p7", "rnea", "energy", "aba"), 0.0)
    lam_min, lam_max = np.inf, 0.0
    for q, v, a, tau in _random_states(bm, samples, seed):
        M = dynamics.mass_matrix(bm, q)
        C = dynamics.coriolis_matrix(bm, q, v)
        g = dynamics.gravity(bm, q)
        scale = max(1.0, float(np.abs(M).max()))
        worst["sym"] = max(worst["sym"], float(np.abs(M - M.T).max()) / scale)
        eig = np.linalg.eigvalsh(M)
        lam_min, lam_max = min(lam_min, float(eig[0])), max(lam_max, float(eig[-1]))
        worst["pd"] = max(worst["pd"], float(-eig[0]))
        kin = 0.5 * v @ M @ v
        worst["k"] = max(worst["k"], abs(kin - _twist_kinetic_energy(bm, q, v)))
        x, y = v, a / 10.0
        c5 = dynamics.coriolis_matrix(bm, q, x) @ y - dynamics.coriolis_matrix(bm, q, y) @ x
        worst["c5"] = max(worst["c5"], float(np.abs(c5).max()))
        N = dynamics.mass_matrix_derivative(bm, q, v) - 2.0 * C
        worst["skew"] = max(worst["skew"], float(np.abs(N + N.T).max()))
        dK = _grad(lambda qq, v=v: 0.5 * v @ dynamics.mass_matrix(bm, qq) @ v, q)
        worst["p7"] = max(worst["p7"], float(np.abs(C.T @ v - dK).max()))
        rnea = dynamics.inverse_dynamics(bm, q, v, a)
        worst["rnea"] = max(worst["rnea"], float(np.abs(rnea - (M @ a + C @ v + g)).max()))
        acc = dynamics.forward_dynamics(bm, q, v, tau)
        worst["aba"] = max(worst["aba"], float(np.abs(M @ acc + C @ v + g - tau).max()))
        dEdq = _grad(lambda qq, v=v: dynamics.total_energy(bm, qq, v), q)
        dEdv = M @ v
        worst["energy"] = max(worst["energy"], abs(float(dEdq @ v + dEdv @ acc - v @ tau)))
    checks = [
        Check("P1 M symmetric", worst["sym"], 1e-12, "max |M - M'| / max|M|"),
        Check(
            "P1 M positive definite",
            worst["pd"],
            0.0,
            f"eigenvalues in [{lam_min:.4g}, {lam_max:.4g}] kg m^2",
        ),
        Check("P4 K = 1/2 v'Mv", worst["k"], 1e-10, "vs sum of 1/2 v_i' I_i v_i + rotors [J]"),
        Check("P5 C(q,x)y = C(q,y)x", worst["c5"], 1e-9, "[N m]"),
        Check("P6 Mdot - 2C skew", worst["skew"], 1e-6, "Mdot by central differences"),
        Check("P7 C(q,v)'v = dK/dq", worst["p7"], 1e-6, "dK/dq by central differences [N m]"),
        Check("RNEA = M a + C v + g", worst["rnea"], 1e-9, "[N m]"),
        Check("ABA solves M a + C v + g = tau", worst["aba"], 1e-8, "[N m]"),
        Check("energy balance dE/dt = v'tau", worst["energy"], 1e-5, "[W]"),
        _gravity_check(bm, samples, seed),
        _sign_check(bm),
        _closed_form_check(bm, samples, seed),
    ]
    return VerifyReport(bm.name, samples, tuple(checks))


def _gravity_check(bm: BipedModel, samples: int, seed: int) -> Check:
    """Every mapped joint must feel gravity at some pose: a joint whose gravity torque is zero
    at every random pose turns about an axis parallel to gravity (a y-up URDF read as z-up)."""
    peak = np.zeros(bm.nq)
    for q, _, _, _ in _random_states(bm, samples, seed + 2):
        peak = np.maximum(peak, np.abs(dynamics.gravity(bm, q)))
    dead = [r.role for r in bm.roles.values() if peak[r.index] <= 1e-9]
    name = "gravity acts on every mapped joint"
    if not dead:
        weakest = min(bm.roles.values(), key=lambda r: peak[r.index])
        return Check(
            name, 0.0, 0.0, f"weakest: {weakest.role}, max |g| {peak[weakest.index]:.3g} N m"
        )
    g = np.round(np.asarray(bm.model.gravity.linear, dtype=float), 6).tolist()
    return Check(
        name,
        float(len(dead)),
        0.0,
        f"gravity torque is 0 N m at every pose for {dead}: their axes are parallel to gravity "
        f'{g} m/s^2; state the model\'s up axis in the joint map (up = "+y" for a y-up URDF, '
        "e.g. one converted from OpenSim)",
    )


def _sign_check(bm: BipedModel) -> Check:
    """Anatomical signs by forward kinematics from the standing pose: hip flexion moves the
    leg's centre of mass forward, knee flexion moves the shank's backward, ankle dorsiflexion
    lifts the toe (the foot frame, else the foot's centre of mass, if ahead of the ankle)."""
    name = "anatomical signs (forward kinematics)"
    if bm.forward is None:
        return Check(name, 0.0, 0.0, "not applicable: the joint map states no forward", False)
    forward, up = np.asarray(bm.forward, dtype=float), np.asarray(bm.up, dtype=float)
    model, data = bm.model, bm.model.createData()

    def point(q: np.ndarray, r: Any) -> np.ndarray:
        pin.centerOfMass(model, data, q, True)  # subtree centres of mass, joint frames
        pin.framesForwardKinematics(model, data, q)
        com = np.array(data.oMi[r.joint_id].act(data.com[r.joint_id]))
        if r.kind == "ankle":
            ankle = data.oMi[r.joint_id].translation
            foot = bm.feet.get(r.side)
            if foot is not None:
                tip = data.oMf[model.getFrameId(foot)].translation
                if (tip - ankle) @ forward > 1e-2:
                    return np.array(tip)
        return com

    reversed_, skipped = [], []
    for r in bm.roles.values():
        h = 1e-3
        plus, minus = (point(bm.anatomical_to_q({r.role: s * h}), r) for s in (1.0, -1.0))
        move = plus - minus
        if r.kind == "ankle":
            ankle = point(bm.q_rest, r) - np.array(data.oMi[r.joint_id].translation)
            if ankle @ forward <= 1e-2:
                skipped.append(r.role)  # nothing ahead of the ankle to lift
                continue
            ok = move @ up > 0.0
        else:
            ok = move @ forward * (1.0 if r.kind == "hip" else -1.0) > 0.0
        if not ok:
            reversed_.append(r.role)
    note = f" (not checked: {skipped}, nothing ahead of the ankle)" if skipped else ""
    if not reversed_:
        return Check(name, 0.0, 0.0, f"hip/knee/ankle flexion move the leg as expected{note}")
    return Check(
        name,
        float(len(reversed_)),
        0.0,
        f"{reversed_} look reversed: hip flexion must move the leg forward, knee flexion the "
        "shank backward, dorsiflexion must lift the toe; flip the role's sign in the joint map "
        f"(or fix forward/up){note}",
    )


def _closed_form_check(bm: BipedModel, samples: int, seed: int) -> Check:
    from biped_pin.dynamics import paper

    name = "closed form (paper) = Pinocchio"
    try:
        legs = {side: paper.LegParams.from_model(bm, side) for side in SIDES}
    except ModelError as exc:
        return Check(name, 0.0, 1e-10, f"not applicable: {exc}", applicable=False)
    worst = 0.0
    for q, v, a, _ in _random_states(bm, samples, seed + 1):
        for side, p in legs.items():
            idx = list(bm.side_indices(side))
            M = dynamics.mass_matrix(bm, q)[np.ix_(idx, idx)]
            C = dynamics.coriolis_matrix(bm, q, v)[np.ix_(idx, idx)]
            g = dynamics.gravity(bm, q)[idx]
            tau = dynamics.inverse_dynamics(bm, q, v, a)[idx]
            err = max(
                float(np.abs(M - paper.mass_matrix(p, q[idx])).max()),
                float(np.abs(C - paper.coriolis_matrix(p, q[idx], v[idx])).max()),
                float(np.abs(g - paper.gravity(p, q[idx])).max()),
            )
            # the legs are decoupled: the other leg's motion must not enter this leg's torque
            err = max(
                err, float(np.abs(tau - paper.inverse_dynamics(p, q[idx], v[idx], a[idx])).max())
            )
            worst = max(worst, err)
    return Check(name, worst, 1e-10, "M, C, g, RNEA per leg")
