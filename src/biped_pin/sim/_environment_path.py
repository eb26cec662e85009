"""The integration path of :func:`biped_pin.simulate` with an environment (Pinocchio, RK4).

The biped runs in its scenario (:func:`biped_pin.environment.build_scenario` with the
environment's pelvis mode): root coordinates first (passive, no actuator), then the leg joints.
The reference and the controller act on the leg joints alone, in ``bm`` order, with the legs'
model ``bm`` (so ``PDGravity``'s g is the legs' gravity torque g_legs(q) of the fixed-base
model: for ``treadmill`` it equals the scenario's leg rows exactly, a vertical translation of
the pelvis does not change how the legs' potential depends on their angles; for ``planar`` it
is exact at zero pelvis tilt). The stance loads that the ground puts on the legs are not in
g_legs: a ``feedforward="stance"`` law adds :func:`biped_pin.control.laws.stance_feedforward` of
the contact's generalised force on the legs; with a ``stance_lag`` or
``feedforward="stance+inertial"`` it follows the gait's clock, a
:class:`biped_pin.control.feedforward.FeedforwardTable` both integration paths read
(:func:`law_schedule`).

Per RK4 stage: the law's torque (+ the stance feedforward, clipped at the effort limits when
saturating) on the legs, plus the environment's generalised force
(:func:`biped_pin.environment.environment_forces`), through Pinocchio's ABA of the scenario.
The work of each force is integrated with the same RK4 weights. Initial root: the legs at q0,
at rest, the pelvis at the height where the vertical forces balance (:func:`initial_root`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin.control.feedforward import FeedforwardTable, feedforward_table
from biped_pin.control.laws import stance_feedforward
from biped_pin.environment.contact import hertz_energy
from biped_pin.environment.forces import Environment, EnvironmentForces, environment_forces
from biped_pin.environment.scenario import Scenario
from biped_pin.errors import SimulationError, StepSizeError
from biped_pin.model.joint_map import SIDES
from biped_pin.sim._job import Job, raise_if_diverged, run_info
from biped_pin.sim.environment_record import EnvironmentRecord
from biped_pin.sim.result import SimulationResult

__all__ = [
    "CONTACT_DT",
    "LYAPUNOV_NOTE",
    "EnvironmentRun",
    "check_environment_step",
    "contact_step",
    "environment_max_step",
    "initial_root",
    "law_schedule",
    "run",
    "run_setting",
]

CONTACT_DT = 5e-4
"""Default RK4 step [s] of a run with foot contact (docs/environment.md, "Step size"): the
shipped subject standing or walking on the default contact (OpenSim 2D_gait.osim values) is
stable to about 0.8 ms; 0.5 ms keeps a margin for the dynamic loads of walking (1.2-1.3 body
weights on one foot)."""

LYAPUNOV_NOTE = (
    "the Lyapunov certificate of eq. 29 does not hold for this run: contact, support and "
    "resistance forces act on the legs and are not part of V = 1/2 v'Mv + 1/2 e'Kp e "
    "(V and dV/dt are not recorded)"
)
"""The note an environment run's info carries."""


@dataclass(frozen=True, eq=False)
class EnvironmentRun:
    """An environment run's checked inputs: the scenario, the environment, the initial root
    coordinates [m, rad], whether the law adds the stance feedforward and its ``schedule``
    (:func:`law_schedule`; None: the stance feedforward at once, no inertial term)."""

    scenario: Scenario
    environment: Environment
    root0: tuple[float, ...]
    stance: bool
    schedule: FeedforwardTable | None = None


def law_schedule(job: Job) -> FeedforwardTable | None:
    """The feedforward schedule of ``job``'s law (:func:`biped_pin.control.feedforward.
    feedforward_table` over the run and its reference), None when it schedules nothing."""
    ff = getattr(job.bound, "feedforward", "none")
    lag = float(getattr(job.bound, "stance_lag", 0.0))
    return feedforward_table(job.model, job.ref, ff, lag, job.n_steps * job.dt)


def _rates(run: EnvironmentRun, job: Job, t: float, q: np.ndarray, v: np.ndarray,
           env: Environment | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                    EnvironmentForces, np.ndarray]:  # fmt: skip
    """(a, powers of WORK_TERMS, actuator torque on the legs, environment forces, the torque
    before saturation) at a state."""
    scn = run.scenario
    legs = scn.leg_indices
    f = environment_forces(scn, run.environment if env is None else env, q, v, t)
    qd, vd, ad = job.ref(t)
    ql, vl = q[legs], v[legs]
    tau_legs = np.asarray(job.bound(t, ql, vl, qd, vd, ad), dtype=float)
    if run.stance:
        ff = stance_feedforward(f.contact[legs])
        if run.schedule is None:
            tau_legs = tau_legs + ff
        else:  # the scheduled stance weight and inertial torque (fast/_env_law.py's order)
            w, inertial = run.schedule.at(t)
            tau_legs = tau_legs + (w * ff + inertial)
    raw = tau_legs
    if job.limit is not None:
        tau_legs = np.clip(tau_legs, -job.limit, job.limit)
    tau = f.total.copy()
    tau[legs] += tau_legs
    a = np.asarray(pin.aba(scn.model, scn.data, q, v, tau))
    powers = np.array([tau_legs @ vl, f.support @ v, f.resistance @ v, f.contact @ v])
    return a, powers, tau_legs, f, raw


def initial_root(scn: Scenario, env: Environment, q_legs: np.ndarray) -> tuple[float, ...]:
    """Root coordinates [m, rad] of a static start: the pelvis level (``pelvis_y`` and
    ``pelvis_tilt`` 0) at the height where contact + support balance the body weight with the
    legs at ``q_legs`` [rad] and everything at rest (bisection to 1e-12 m). Without contact
    there is no such height: the root starts at 0 (the feet just touch the default belt)."""
    nr = len(scn.root_names)
    if nr == 0:
        return ()
    if env.contact is None:
        return (0.0,) * nr
    iz = scn.index("pelvis_z")
    zero = np.zeros(scn.nv)
    g_data = scn.model.createData()

    def net(z: float) -> float:
        root = [0.0] * nr
        root[iz] = z
        q = scn.q_from_legs(q_legs, tuple(root))
        f = environment_forces(scn, env, q, zero)
        g = pin.computeGeneralizedGravity(scn.model, g_data, q)
        return float(f.contact[iz] + f.support[iz] - g[iz])

    q = scn.q_from_legs(q_legs)
    pin.framesForwardKinematics(scn.model, scn.data, q)
    lowest = min(float(scn.data.oMf[f].translation[2]) for f in scn.contact_frames)
    hi = scn.ground_z - lowest  # the lowest point just touches: no contact force
    step = 1e-3
    lo = hi - step
    while net(lo) <= 0.0:
        step *= 2.0
        lo = hi - step
        if step > 1.0:  # a metre into the belt and still no balance: a bug in the setting
            raise SimulationError(
                f"no pelvis height balances the body weight ({scn.weight:.4g} N) within 1 m of "
                "the belt; check the contact law's stiffness and the support"
            )
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if net(mid) > 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo < 1e-12:
            break
    root = [0.0] * nr
    root[iz] = 0.5 * (lo + hi)
    return tuple(root)


def check_environment_step(
    run: EnvironmentRun, job: Job, *, samples: int = 12, loop: Any = None
) -> float:
    """Refuse (StepSizeError) an RK4 step outside the stability region of the loop with its
    environment; return the largest stable step [s] (:func:`environment_max_step`)."""
    dt_max, fastest = environment_max_step(run, job, samples=samples, loop=loop)
    if job.dt > dt_max:
        raise StepSizeError(
            f"dt = {job.dt:g} s is outside RK4's stability region for this environment run: "
            f"the fastest eigenvalue of the loop with contact is {fastest.real:.4g}"
            f"{fastest.imag:+.4g}j 1/s (the light foot on the contact's damping and friction), "
            f"so the largest stable step is {dt_max:.3g} s; use dt <= {0.8 * dt_max:.2g} s "
            "or leave dt unset (a contact run then takes the step this check chooses)"
        )
    return dt_max


def contact_step(dt_max: float) -> float:
    """The step [s] of a contact run whose dt is not given: the largest of 1, 2, 2.5, 5 x 10^k
    at most 0.8 of the largest stable step ``dt_max`` [s] (a 25 % margin), and at most
    :data:`CONTACT_DT`."""
    from biped_pin.control.stability import round_step_down

    return round_step_down(min(CONTACT_DT, 0.8 * dt_max))


def environment_max_step(
    run: EnvironmentRun, job: Job, *, samples: int = 12, loop: Any = None
) -> tuple[float, complex]:
    """The largest stable RK4 step [s] of the loop with its environment and its fastest
    eigenvalue [1/s].

    The closed loop x' = (v, a(t, x)) of the scenario is linearised by central differences
    at the initial state and at ``samples`` reference poses, each at rest on a stopped belt
    with the pelvis at its static height (:func:`initial_root`): there the contact's damping
    (1.5 c F per point) and the friction's slope at zero slip (F_n (mu_s / v_t + mu_v)) are
    largest for the pose's load (docs/environment.md, "Step size"). With ``loop`` (the
    compiled kernel's closed loop, :func:`biped_pin.sim._compiled_path.environment_loop`) the
    same states and differences are evaluated by the compiled stage
    (:func:`biped_pin.sim._environment_step.compiled_max_step`), else by Pinocchio.
    """
    from biped_pin.control.stability import rk4_max_stable_step

    if loop is not None:
        from biped_pin.sim._environment_step import compiled_max_step

        return compiled_max_step(run, job, loop, samples)

    scn = run.scenario
    still = replace(run.environment, belt_speed=0.0)
    n = scn.nv
    h = 1e-6
    states = [(0.0, scn.q_from_legs(job.q0, run.root0), np.zeros(n))]
    states[0][2][scn.leg_indices] = job.v0
    t_end = job.n_steps * job.dt
    for t in np.linspace(0.0, t_end, samples):
        q_legs = np.asarray(job.ref(float(t))[0], dtype=float)
        root = initial_root(scn, still, q_legs)
        states.append((float(t), scn.q_from_legs(q_legs, root), np.zeros(n)))
    eig = []
    for t, q, v in states:
        J = np.zeros((2 * n, 2 * n))
        J[:n, n:] = np.eye(n)
        for k in range(2 * n):
            dq, dv = np.zeros(n), np.zeros(n)
            (dq if k < n else dv)[k % n] = h
            ap = _rates(run, job, t, q + dq, v + dv, still)[0]
            am = _rates(run, job, t, q - dq, v - dv, still)[0]
            J[n:, k] = (ap - am) / (2 * h)
        eig.append(np.linalg.eigvals(J))
    lam = np.concatenate(eig)
    return float(rk4_max_stable_step(lam)), complex(lam[np.argmax(np.abs(lam))])


def _bad(q: np.ndarray, v: np.ndarray, vmax: float) -> int | None:
    bad = ~np.isfinite(q) | ~np.isfinite(v) | (np.abs(v) > vmax)
    return int(np.argmax(bad)) if bad.any() else None


def run_setting(erun: EnvironmentRun, step_note: str) -> dict[str, Any]:
    """``RunInfo.environment`` of a run of ``erun`` (both integration paths): the
    environment's settings and the scenario's (body and HAT mass [kg], ground height [m],
    initial root, feedforward, the step check's note)."""
    scn = erun.scenario
    setting = erun.environment.to_dict()
    setting["scenario"] = {
        "body_mass": scn.body_mass,
        "hat_mass": scn.hat_mass,
        "ground_z": scn.ground_z,
        "root0": list(erun.root0),
        "feedforward": _feedforward_name(erun),
        "stance_lag": 0.0 if erun.schedule is None else erun.schedule.stance_lag,
        "feedforward_schedule": "" if erun.schedule is None else erun.schedule.describe(),
        "step": step_note,
    }
    return setting


def _feedforward_name(erun: EnvironmentRun) -> str:
    if erun.schedule is not None:
        return erun.schedule.feedforward
    return "stance" if erun.stance else "none"


def run(job: Job, erun: EnvironmentRun, step_note: str) -> SimulationResult:
    """Integrate ``job`` in its environment with RK4 (continuous control) and assemble the
    result; DivergenceError with the partial result if the state blew up."""
    wall = time.perf_counter()
    scn = erun.scenario
    n = scn.nv
    q = scn.q_from_legs(job.q0, erun.root0)
    v = np.zeros(n)
    v[scn.leg_indices] = job.v0
    dt, half = job.dt, 0.5 * job.dt
    work = np.zeros(4)
    t_rec, q_rec, v_rec, w_rec = [0.0], [q.copy()], [v.copy()], [work.copy()]
    failure = None
    names = dict(enumerate(scn.root_names))
    names.update(zip((int(i) for i in scn.leg_indices), scn.bm.joint_names, strict=True))
    for k in range(job.n_steps):
        t = k * dt
        a1, p1, *_ = _rates(erun, job, t, q, v)
        q2, v2 = q + half * v, v + half * a1
        a2, p2, *_ = _rates(erun, job, t + half, q2, v2)
        q3, v3 = q + half * v2, v + half * a2
        a3, p3, *_ = _rates(erun, job, t + half, q3, v3)
        q4, v4 = q + dt * v3, v + dt * a3
        a4, p4, *_ = _rates(erun, job, t + dt, q4, v4)
        q = q + (dt / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + (dt / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        work = work + (dt / 6.0) * (p1 + 2.0 * p2 + 2.0 * p3 + p4)
        bad = _bad(q, v, job.max_velocity)
        if bad is not None:
            failure = ((k + 1) * dt, names[bad])
            break
        if (k + 1) % job.record_every == 0 or k + 1 == job.n_steps:
            t_rec.append((k + 1) * dt)
            q_rec.append(q)
            v_rec.append(v)
            w_rec.append(work)
            job.bar.update((k + 1) * dt)
    info = run_info(job.model, job.bound, job.integrator, job.dt, job.control, None,
                    time.perf_counter() - wall, failure, job.ref)  # fmt: skip
    setting = run_setting(erun, step_note)
    result = _assemble(job, erun, np.array(t_rec), np.array(q_rec), np.array(v_rec),
                       np.array(w_rec), info, setting)  # fmt: skip
    raise_if_diverged(result, failure, job.max_velocity)
    return result


def _assemble(
    job: Job,
    erun: EnvironmentRun,
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    work: np.ndarray,
    info: Any,
    setting: dict[str, Any],
) -> SimulationResult:
    scn = erun.scenario
    model, data = scn.model, scn.data
    legs = scn.leg_indices
    nr = len(scn.root_names)
    N, nl = len(t), len(legs)
    q_des, v_des, a_des = job.ref(t) if N else (np.zeros((0, nl)),) * 3
    q_des, v_des, a_des = (np.asarray(x, float).reshape(N, nl) for x in (q_des, v_des, a_des))
    tau, acc = np.zeros((N, nl)), np.zeros((N, nl))
    kin, pot, lift, elastic = np.zeros(N), np.zeros(N), np.zeros(N), np.zeros(N)
    fy, fz, cop = (np.zeros((N, len(SIDES))) for _ in range(3))
    sat = np.zeros(nl, dtype=int)
    law = erun.environment.contact
    stiff = np.array([law.stiffness_of(c.kind) for c in scn.contacts]) if law else None
    for i in range(N):
        a, _, tau[i], f, raw = _rates(erun, job, float(t[i]), q[i], v[i])
        acc[i] = a[legs]
        if job.limit is not None:
            sat += np.abs(raw) > job.limit
        M = pin.crba(model, data, q[i])
        M = np.triu(M) + np.triu(M, 1).T
        kin[i] = 0.5 * v[i] @ M @ v[i]
        pot[i] = pin.computePotentialEnergy(model, data, q[i])
        lift[i] = f.support_force
        for j, side in enumerate(SIDES):
            r = f.reactions.get(side)
            if r is not None:
                fy[i, j], fz[i, j], cop[i, j] = r.fy, r.fz, r.cop_y
            else:
                cop[i, j] = np.nan
        if law is not None and stiff is not None:
            pin.framesForwardKinematics(model, data, q[i])
            depth = np.array(
                [scn.ground_z - data.oMf[fr].translation[2] for fr in scn.contact_frames]
            )
            elastic[i] = float(sum(hertz_energy(d, k, law.exponent)
                                   for d, k in zip(depth, stiff, strict=True)))  # fmt: skip
    record = EnvironmentRecord(
        pelvis=scn.pelvis, root_names=scn.root_names, sides=SIDES, body_weight=scn.weight,
        root_q=q[:, :nr], root_v=v[:, :nr], grf_fy=fy, grf_fz=fz, cop_y=cop, support=lift,
        contact_energy=elastic, work=work,
    )  # fmt: skip
    setting["record"] = record.meta()
    info = replace(info, environment=setting, notes=(*info.notes, LYAPUNOV_NOTE))
    if job.limit is not None:
        info = replace(info, saturation_counts=tuple(int(x) for x in sat))
    ql, vl = q[:, legs], v[:, legs]
    nan = np.full(N, np.nan)
    return SimulationResult(
        t=t, q=ql, v=vl, a=acc, tau=tau, q_des=q_des, v_des=v_des, a_des=a_des,
        error=q_des - ql, power=tau * vl, V=nan, Vdot=nan, kinetic=kin, potential=pot,
        info=info, environment=record,
    )  # fmt: skip
