"""Hold a pose in a scenario: PD + gravity on the legs, the environment's forces, RK4.

A small forward simulation for checks of the environment (standing on the treadmill, the
belt stopped): the paper's controller (eq. 27, tau = Kp (q_d - q) - Kv v + g(q) on the leg
joints; the root coordinates are unactuated) holds the legs at ``q_legs`` while the contact,
support and resistance forces of :func:`~biped_pin.environment.forces.environment_forces` act.
Fixed-step classic RK4 on (q, v); every scenario's coordinates are additive (prismatic and
revolute joints), so q advances as q + dt v. Not yet the project's ``simulate``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from biped_pin._checks import non_negative, positive
from biped_pin.environment.forces import Environment, EnvironmentForces, environment_forces
from biped_pin.environment.scenario import Scenario
from biped_pin.errors import ConfigError, DivergenceError

__all__ = ["HoldResult", "critical_damping", "hold_pose"]


@dataclass(frozen=True)
class HoldResult:
    """Final state of :func:`hold_pose`: time [s], q, v, the actuator torques [N m] (q
    order, zero on the root) and the environment's forces at that state; ``pelvis_z`` [m]
    sampled at every step (empty for a fixed pelvis)."""

    t: float
    q: np.ndarray
    v: np.ndarray
    actuator: np.ndarray
    forces: EnvironmentForces
    pelvis_z: np.ndarray


def critical_damping(scn: Scenario, kp: float, q_legs: np.ndarray) -> dict[str, float]:
    """Per-role Kv = 2 sqrt(Kp I_i) [N m s/rad]: each joint alone critically damped.

    I_i [kg m^2] is the joint's diagonal entry of the legs' mass matrix at ``q_legs``
    (armature included). Without armature the ankle's I is the foot's (0.010 kg m^2 for the
    shipped subject): a scalar Kv would put its pole at -Kv / I, far outside RK4's region.
    """
    m = pin.crba(scn.bm.model, scn.bm.model.createData(), np.asarray(q_legs, float))
    kp = positive("kp", kp)
    return {r.role: 2.0 * float(np.sqrt(kp * m[r.index, r.index])) for r in scn.bm.roles.values()}


def _gains(scn: Scenario, name: str, gain: float | Mapping[str, float]) -> np.ndarray:
    """A per-q gain vector from a scalar or a table by role (zero on the root)."""
    out = np.zeros(scn.model.nv)
    if isinstance(gain, Mapping):
        unknown = set(gain) - set(scn.bm.roles)
        if unknown:
            raise ConfigError(
                f"{name} names roles {sorted(unknown)} absent from {scn.bm.name!r}; "
                f"roles: {list(scn.bm.roles)}"
            )
        for role, value in gain.items():
            out[scn.index(role)] = non_negative(f"{name}[{role}]", value)
    else:
        out[scn.leg_indices] = non_negative(name, gain)
    return out


def _actuator(scn: Scenario, q: np.ndarray, v: np.ndarray, q_des: np.ndarray,
              kp: np.ndarray, kv: np.ndarray) -> np.ndarray:  # fmt: skip
    legs = scn.leg_indices
    g = pin.computeGeneralizedGravity(scn.model, scn.data, q)
    tau = np.zeros(scn.model.nv)
    tau[legs] = kp[legs] * (q_des[legs] - q[legs]) - kv[legs] * v[legs] + g[legs]
    return tau


def hold_pose(
    scn: Scenario,
    env: Environment,
    q_legs: np.ndarray,
    *,
    kp: float | Mapping[str, float],
    kv: float | Mapping[str, float],
    duration: float,
    dt: float = 5e-4,
    root: tuple[float, ...] | None = None,
) -> HoldResult:
    """Hold the legs at ``q_legs`` [rad] (``bm`` order) for ``duration`` [s], step ``dt`` [s].

    Starts at rest with the root coordinates ``root`` (default zero: the feet just touch
    the belt of a default scenario). ``kp`` [N m/rad], ``kv`` [N m s/rad]: one value for
    every joint or a table by role (e.g. :func:`biped_pin.control.gains.bandwidth_gains`). Without
    armature the light foot makes the ankle fast: keep each joint's Kv near 2 sqrt(Kp I) and
    dt well inside RK4's region (docs/environment.md).
    """
    positive("hold_pose dt [s]", dt)
    positive("hold_pose duration [s]", duration)
    kp_v = _gains(scn, "kp", kp)
    kv_v = _gains(scn, "kv", kv)
    q_des = scn.q_from_legs(q_legs)
    q = scn.q_from_legs(q_legs, root)
    v = np.zeros(scn.model.nv)
    steps = round(duration / dt)
    iz = scn.index("pelvis_z") if "pelvis_z" in scn.root_names else None
    zs = np.empty(steps if iz is not None else 0)

    def accel(qq: np.ndarray, vv: np.ndarray) -> np.ndarray:
        tau = _actuator(scn, qq, vv, q_des, kp_v, kv_v)
        tau += environment_forces(scn, env, qq, vv).total
        return np.array(pin.aba(scn.model, scn.data, qq, vv, tau))

    for k in range(steps):
        a1 = accel(q, v)
        a2 = accel(q + 0.5 * dt * v, v + 0.5 * dt * a1)
        v2 = v + 0.5 * dt * a1
        a3 = accel(q + 0.5 * dt * v2, v + 0.5 * dt * a2)
        v3 = v + 0.5 * dt * a2
        a4 = accel(q + dt * v3, v + dt * a3)
        v4 = v + dt * a3
        q = q + dt / 6.0 * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise DivergenceError(
                f"hold_pose diverged at t = {(k + 1) * dt:.4g} s; reduce dt {dt!r} s",
                time=(k + 1) * dt,
            )
        if iz is not None:
            zs[k] = q[iz]
    tau = _actuator(scn, q, v, q_des, kp_v, kv_v)
    return HoldResult(steps * dt, q, v, tau, environment_forces(scn, env, q, v), zs)
