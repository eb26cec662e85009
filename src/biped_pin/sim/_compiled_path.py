"""The compiled integration paths of :func:`biped_pin.simulate` (:mod:`biped_pin.fast`).

``kernel="compiled"`` (and ``"auto"`` first): the paper's closed-form planar legs
(:mod:`biped_pin.fast.single`), verified against Pinocchio when the model is first used;
``"compiled-tree"`` (``"auto"`` second): a compiled ABA over any fixed-base revolute tree
(:mod:`biped_pin.fast.tree`). Both give the Pinocchio path's trajectory to rounding (1e-9
asserted) and raise DivergenceError the same way. When numba cannot be imported, neither
applies and :func:`biped_pin.simulate` falls back to the Pinocchio path.
A run with an environment (``"auto"`` or ``"compiled-environment"``): the planar scenario
kernel of :mod:`biped_pin.fast.environment` (:func:`try_environment`), the result of
:mod:`biped_pin.sim._environment_path` to rounding.
"""

from __future__ import annotations

import dataclasses
import functools
from typing import Any

import numpy as np

from biped_pin.control.laws import builtin_law
from biped_pin.sim._job import Job, raise_if_diverged, run_info
from biped_pin.sim.result import SimulationResult

__all__ = [
    "environment_loop",
    "jacobians",
    "prepare_planar",
    "run_planar",
    "try_environment",
    "try_tree",
    "window_integrator",
    "windows",
]

_REC6_KEYS = ("q", "v", "a", "tau", "q_des", "v_des", "a_des", "error", "power")
_REC1_KEYS = ("t", "V", "Vdot", "kinetic", "potential")
"""Rows of the planar kernel's recording (:class:`biped_pin.fast.single.RawRun`)."""

_JACOBIAN_STEP = 1e-6
"""Central-difference step of the closed-loop Jacobians [rad, rad/s] (the step check's)."""


def prepare_planar(job: Job) -> tuple[Any, str]:
    """The planar kernel's checked inputs (:class:`biped_pin.fast.single.CompiledRun`) when
    it applies to ``job``; else ``(None, reason)``."""
    try:
        from biped_pin.fast import single
    except ImportError as exc:  # numba missing or broken
        return None, f"the compiled kernel cannot be imported ({exc}); pip install numba"
    prep, reason = single.prepare(
        job.model, job.ref, job.bound, job.limit, job.n_steps * job.dt, job.integrator, job.hold
    )
    if prep is not None:
        _note_first_use(job, "planar")
    return prep, reason


_FIRST_USE = {
    "compile": "compiling the {} kernel (first use; kept on disk for later processes)",
    "load": "loading the compiled {} kernel from the disk cache",
}
"""What the progress bar says before stepping when a kernel is not in this process yet."""


def _note_first_use(job: Job, kernel: str) -> None:
    if job.bar.enabled:
        from biped_pin.fast._disk_cache import first_use

        text = _FIRST_USE.get(first_use(kernel))
        if text is not None:
            job.bar.note(text.format(kernel))


def jacobians(prep: Any, states: np.ndarray) -> np.ndarray:
    """Closed-loop Jacobians (T, 12, 12) at the reference states (T, 3, 6) through the planar
    kernel (the step check's central differences, compiled)."""
    from biped_pin.fast import points

    out = np.empty((len(states), 12, 12))
    R = np.ascontiguousarray(states, float)
    points.jacobians(prep.mo, prep.re, prep.co, prep.general, R, _JACOBIAN_STEP, out)
    return out


def windows(
    prep: Any, ts: float, q: np.ndarray, v: np.ndarray, h: float, steps: int, every: int
) -> tuple[np.ndarray | None, tuple[np.ndarray, np.ndarray]]:
    """The step check's RK4 windows (:data:`biped_pin.control.stability.WindowIntegrator`)
    in the planar kernel: ``steps`` steps of ``h`` [s] from (q [rad], v [rad/s]) at ``ts`` [s]
    through :func:`biped_pin.fast.loop.run` (the loop of every planar run: continuous control,
    the law and torque limits of ``prep``), with the reference shifted so that the kernel's
    time 0 is ``ts``. ``steps`` must be a multiple of ``every``."""
    from biped_pin.fast import _loop_args as kernel  # numba-free: the common run's
    from biped_pin.fast import _loop_args as loop
    from biped_pin.fast import structs

    if steps % every:
        raise ValueError(f"steps = {steps} is not a multiple of every = {every}")
    n_rec = steps // every + 1
    rec6, rec1, sat = np.empty((9, n_rec, 6)), np.empty((5, n_rec)), np.zeros(6, np.int64)
    W, Mp = kernel.workspace()
    W[kernel.W_Q], W[kernel.W_V] = q, v
    re = prep.re._replace(breaks=prep.re.breaks - float(ts))
    grid = structs.steps(h, steps, 0, every, np.inf)
    out = loop.record_outputs(rec6, rec1, sat)
    S = loop.scratch()
    _, fail, _, _ = loop.step(prep.mo, re, prep.co, prep.general, grid, out, W, Mp, S, 0, steps,
                              0, 0)  # fmt: skip
    end = (W[kernel.W_Q].copy(), W[kernel.W_V].copy())
    return (None if fail >= 0 else rec6[3].copy()), end


def window_integrator(prep: Any) -> Any:
    """The step check's :data:`~biped_pin.control.stability.WindowIntegrator` for ``prep``:
    :func:`windows` with what its calls share built once (the common run, ``general`` None:
    :class:`biped_pin.fast._planar_code.Windows`, the same call of the generated code);
    :func:`windows` itself otherwise."""
    if prep.general is None:
        from biped_pin.fast import _planar_code

        return _planar_code.Windows(prep.mo, prep.re, prep.co)
    return functools.partial(windows, prep)


def run_planar(job: Job, prep: Any) -> SimulationResult:
    """Integrate ``job`` on the planar kernel (inputs from :func:`prepare_planar`)."""
    from biped_pin.fast import single

    model = job.model
    raw = single.run(
        prep, job.q0, job.v0, job.dt, job.n_steps, job.hold, job.record_every, job.max_velocity,
        progress=job.bar.update if job.bar.enabled else None,
    )  # fmt: skip
    failure = None if raw.failure is None else (raw.failure[0], model.joint_names[raw.failure[1]])
    period = job.hold * job.dt if job.control == "zoh" else None
    sat = tuple(int(s) for s in raw.sat) if job.limit is not None else ()
    info = run_info(model, job.bound, job.integrator, job.dt, job.control, period, raw.wall,
                    failure, job.ref, kernel="compiled", saturation_counts=sat)  # fmt: skip
    arrays = dict(zip(_REC6_KEYS, raw.rec6, strict=True))
    arrays.update(zip(_REC1_KEYS, raw.rec1, strict=True))
    result = SimulationResult._adopt(info, arrays)  # the kernel's fresh buffer: no copy
    raise_if_diverged(result, failure, job.max_velocity)
    return result


def try_tree(job: Job) -> tuple[SimulationResult | None, str]:
    """The compiled general kernel (:mod:`biped_pin.fast.tree`: ABA over the Pinocchio tree)
    for rk4, continuous control, PD + gravity or PD and a piecewise-quintic reference; else
    ``(None, reason)``."""
    model = job.model
    try:
        from biped_pin.fast import single, structs, tree
    except ImportError as exc:  # numba missing or broken: the Pinocchio path
        return None, f"the compiled tree kernel cannot be imported ({exc}); pip install numba"
    gains = _gain_law(job, "tree")
    if isinstance(gains, str):
        return None, gains
    law, code, lim = gains
    if job.integrator != "rk4" or job.hold:
        return None, "the tree kernel integrates rk4 with continuous control only"
    pw = single.piecewise_of(job.ref, job.n_steps * job.dt)
    if isinstance(pw, str):
        return None, pw
    if pw[1].shape[2] != model.nq:
        return None, f"the reference has {pw[1].shape[2]} joints, the model {model.nq}"
    kern, reason = tree.try_tree(model)
    if kern is None:
        return None, reason
    _note_first_use(job, "tree")  # only now that the kernel will run
    co = structs.law(code, law.kp, law.kv, lim)
    grid = structs.steps(job.dt, job.n_steps, 0, job.record_every, job.max_velocity)
    raw = tree.run(kern, co, pw, job.q0, job.v0, grid,
                   progress=job.bar.update if job.bar.enabled else None)  # fmt: skip
    failure = None if raw.failure is None else (raw.failure[0], model.joint_names[raw.failure[1]])
    sat = tuple(int(s) for s in raw.sat) if job.limit is not None else ()  # as _job.package
    info = run_info(model, law, job.integrator, job.dt, job.control, None, raw.wall, failure,
                    job.ref, kernel="compiled-tree", saturation_counts=sat)  # fmt: skip
    arrays = raw.arrays()
    del arrays["gravity_power"]
    result = SimulationResult._adopt(info, arrays)  # the kernel's fresh buffer: no copy
    raise_if_diverged(result, failure, job.max_velocity)
    return result, ""


def _gain_law(job: Job, kernel: str) -> tuple[Any, int, np.ndarray] | str:
    """``job``'s built-in law, its code in ``fast.tree.CONTROLLERS`` and the torque limits
    [N m] (inf: none) for the compiled ``kernel`` ("tree", "environment"), or the reason
    that kernel cannot run the controller."""
    from biped_pin.fast import tree

    law = builtin_law(job.bound, job.model)
    code = None if law is None else tree.CONTROLLERS.get(law.kind)
    if law is None or code is None:
        return (
            f"controller {job.bound.kind!r} is not a built-in law bound to this model (the "
            f"{kernel} kernel runs only {list(tree.CONTROLLERS)} from their gains)"
        )
    assert law.kp is not None and law.kv is not None
    nq = job.model.nq
    lim = np.full(nq, np.inf) if job.limit is None else np.array(job.limit, dtype=float)
    return law, code, lim


def environment_loop(job: Job, erun: Any) -> tuple[tuple[Any, Any, Any] | None, str]:
    """The compiled environment kernel's closed loop for ``job`` in its scenario (``erun``:
    an :class:`biped_pin.sim._environment_path.EnvironmentRun`): ``(kernel, law, curve)``
    (:class:`biped_pin.fast.environment.EnvKernel`, its :class:`~biped_pin.fast.environment.
    EnvLaw` with the controller, the piecewise-quintic reference) for PD + gravity or PD
    (stance feedforward and torque limits included); else ``(None, reason)``."""
    try:
        from biped_pin.fast import environment as fenv
        from biped_pin.fast import single
    except ImportError as exc:  # numba missing or broken: the Pinocchio path
        return (
            None,
            f"the compiled environment kernel cannot be imported ({exc}); pip install numba",
        )
    gains = _gain_law(job, "environment")
    if isinstance(gains, str):
        return None, gains
    law, code, lim = gains
    pw = single.piecewise_of(job.ref, job.n_steps * job.dt)
    if isinstance(pw, str):
        return None, pw
    ker, reason = fenv.try_environment(erun.scenario, erun.environment)
    if ker is None:
        return None, reason
    from biped_pin.fast._env_law import with_schedule

    co = with_schedule(ker.with_law(code, law.kp, law.kv, lim, stance=erun.stance), erun.schedule)
    return (ker, co, pw), ""


def try_environment(job: Job, erun: Any, step_note: str) -> tuple[SimulationResult | None, str]:
    """The compiled environment kernel for ``job`` in its scenario (:func:`environment_loop`),
    else ``(None, reason)``. Same arrays, record and info as
    :func:`biped_pin.sim._environment_path.run` except ``info.kernel``."""
    loop, reason = environment_loop(job, erun)
    if loop is None:
        return None, reason
    from biped_pin.fast import environment as fenv
    from biped_pin.fast import structs

    ker, co, pw = loop
    _note_first_use(job, "environment")
    grid = structs.steps(job.dt, job.n_steps, 0, job.record_every, job.max_velocity)
    scn = erun.scenario
    q0 = scn.q_from_legs(job.q0, erun.root0)
    v0 = np.zeros(scn.nv)
    v0[scn.leg_indices] = job.v0
    raw = fenv.run(ker, co, pw, q0, v0, grid)
    if job.bar.enabled:
        job.bar.update(float(raw.t[-1]))
    law = builtin_law(job.bound, job.model)
    return _assemble_environment(job, erun, raw, law, step_note), ""


def _assemble_environment(job: Job, erun: Any, raw: Any, law: Any, step_note: str) -> Any:
    """The :class:`SimulationResult` of an environment run from the kernel's record (the
    layout of :func:`biped_pin.sim._environment_path.run`)."""
    from biped_pin.model.joint_map import SIDES
    from biped_pin.sim._environment_path import LYAPUNOV_NOTE, run_setting
    from biped_pin.sim.environment_record import EnvironmentRecord

    scn = erun.scenario
    legs, nr = scn.leg_indices, len(scn.root_names)
    names = dict(enumerate(scn.root_names))
    names.update(zip((int(i) for i in legs), scn.bm.joint_names, strict=True))
    failure = None if raw.failure is None else (raw.failure[0], names[raw.failure[1]])
    info = run_info(job.model, law, job.integrator, job.dt, job.control, None, raw.wall,
                    failure, job.ref)  # fmt: skip
    setting = run_setting(erun, step_note)
    record = EnvironmentRecord(
        pelvis=scn.pelvis, root_names=scn.root_names, sides=SIDES, body_weight=scn.weight,
        root_q=raw.q[:, :nr], root_v=raw.v[:, :nr], grf_fy=raw.grf[:, :, 0],
        grf_fz=raw.grf[:, :, 1], cop_y=raw.grf[:, :, 2], support=raw.support,
        contact_energy=raw.elastic, work=raw.work,
    )  # fmt: skip
    setting["record"] = record.meta()
    info = dataclasses.replace(info, kernel="compiled-environment", environment=setting,
                               notes=(*info.notes, LYAPUNOV_NOTE))  # fmt: skip
    if job.limit is not None:
        info = dataclasses.replace(info, saturation_counts=tuple(int(x) for x in raw.saturated))
    ql, vl, tau = raw.q[:, legs], raw.v[:, legs], raw.tau[:, legs]
    q_des = raw.q_des[:, legs]
    nan = np.full(len(raw.t), np.nan)
    result = SimulationResult(
        t=raw.t, q=ql, v=vl, a=raw.a[:, legs], tau=tau, q_des=q_des, v_des=raw.v_des[:, legs],
        a_des=raw.a_des[:, legs], error=q_des - ql, power=tau * vl, V=nan, Vdot=nan,
        kinetic=raw.kinetic, potential=raw.potential, info=info, environment=record,
    )  # fmt: skip
    raise_if_diverged(result, failure, job.max_velocity)
    return result
