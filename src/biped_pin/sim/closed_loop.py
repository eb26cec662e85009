"""Closed-loop simulation: reference + controller + rigid-body dynamics, integrated in time.

``integrator="rk4"`` is the classic fixed-step Runge-Kutta of the paper; ``"rk45"`` (ode45's
Dormand-Prince pair) and ``"dop853"`` are scipy's adaptive methods. ``control="continuous"``
evaluates reference and controller at every integrator stage (the continuous closed loop of
eq. 28); ``control="zoh"`` samples them every ``control_period`` and holds the torque (a
digital controller).

:func:`simulate` validates the arguments, runs the RK4 step check
(:mod:`biped_pin.control.stability`) and hands one :class:`~biped_pin.sim._job.Job` to an
integration
path: the compiled kernels (:mod:`biped_pin.sim._compiled_path`) when they apply, else Pinocchio
from Python (:mod:`biped_pin.sim._pinocchio_path`). All paths return the same
:class:`~biped_pin.sim.result.SimulationResult` and raise the same errors.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray

from biped_pin._checks import positive
from biped_pin.choices import CONTROL_MODES, INTEGRATORS, KERNELS, check_choice
from biped_pin.control.laws import bind_controller, uses_stance_feedforward
from biped_pin.control.stability import check_rk4_step, check_zoh_period
from biped_pin.environment import Environment, build_scenario, environment_forces
from biped_pin.errors import ConfigError
from biped_pin.gait.reference import as_reference
from biped_pin.model.loader import BipedModel
from biped_pin.sim import _compiled_path, _environment_path, _pinocchio_path
from biped_pin.sim._environment_path import CONTACT_DT
from biped_pin.sim._job import Job, Progress
from biped_pin.sim.result import SimulationResult

__all__ = ["INTEGRATORS", "KERNELS", "check_run_size", "simulate", "torque_limit", "zoh_hold"]

MAX_STEPS = 1e9
"""Most integration steps of one run (about a day of Pinocchio RK4)."""
MAX_SAMPLES = 1e7
"""Most recorded samples of one run (about 10 GB of result arrays)."""


def simulate(
    model: BipedModel,
    reference: Any,
    controller: Any,
    *,
    duration: float | None = None,
    dt: float | None = None,
    integrator: str = "rk4",
    control: str = "continuous",
    control_period: float | None = None,
    q0: Any = None,
    v0: Any = None,
    saturate: bool = False,
    rtol: float = 1e-8,
    atol: float = 1e-10,
    record_every: int = 1,
    check_step: bool = True,
    max_velocity: float = 1e3,
    progress: bool = False,
    kernel: str = "auto",
    environment: Environment | None = None,
) -> SimulationResult:
    """Integrate the closed loop and record every ``record_every``-th step of size ``dt``.

    Args:
        model: the loaded biped.
        reference: ``ref(t) -> (q, v, a)`` (a gait, a spline) or an array (a set point).
        controller: :class:`~biped_pin.control.laws.PDGravity`, ``PD``, ``ComputedTorque``, or a
            callable ``tau = f(t, q, v, q_des, v_des, a_des)``.
        duration: simulated time [s]; default: the reference's ``duration``.
        dt: RK4 step and recording period [s] (adaptive integrators record on this grid);
            default 1 ms; a run with foot contact takes the largest round step within 0.8 of
            the largest stable one and at most
            :data:`~biped_pin.sim._environment_path.CONTACT_DT` = 0.5 ms (its note says which;
            docs/environment.md, "Step size").
        integrator: ``"rk4"``, ``"rk45"`` or ``"dop853"``.
        control: ``"continuous"`` or ``"zoh"`` (torque held over ``control_period`` [s]).
        q0, v0: initial state [rad], [rad/s]; default: the reference at t = 0.
        saturate: clip torques at the URDF effort limits and count the clipped samples.
        rtol, atol: tolerances of the adaptive integrators.
        check_step: refuse an RK4 step outside the stability region (StepSizeError).
        max_velocity: a joint faster than this [rad/s] means divergence.
        progress: show a progress bar on stderr.
        kernel: ``"pinocchio"`` (the general path, Pinocchio's ABA), ``"compiled"`` (the
            compiled closed-form kernel of :mod:`biped_pin.fast`, for planar-chain legs with a
            built-in controller and a piecewise-quintic reference; an error when it does not
            apply), ``"compiled-tree"`` (:mod:`biped_pin.fast.tree`, a compiled ABA over any
            fixed-base revolute tree, PD(+g), continuous control) or ``"auto"`` (the planar
            kernel, else the tree kernel, else Pinocchio); with an environment
            ``"compiled-environment"`` (:mod:`biped_pin.fast.environment`) or ``"auto"`` (it,
            else Pinocchio, the reason in ``info.notes``).
        environment: an :class:`~biped_pin.environment.Environment` (pelvis mode, contact,
            belt, body-weight support, guidance, resistance). ``None`` (or one with a fixed
            pelvis and no force at all) is the paper's run, bit for bit. Otherwise the biped
            runs in the scenario of ``environment.pelvis``: the root coordinates are passive,
            start level and at rest at the height where the vertical forces balance
            (:func:`~biped_pin.sim._environment_path.initial_root`); reference, controller, q0, v0,
            saturation and the result's joint arrays are the legs' (``model``'s joints); the
            controller's gravity term is the legs' g(q) (the fixed-base model's: exact for
            ``treadmill``, at zero tilt for ``planar``); a law with ``feedforward="stance"``
            adds the stance loads -J_legs^T F. RK4 with continuous control on the Pinocchio
            path; the result has ``environment`` (:mod:`biped_pin.sim.environment_record`), its
            ``kinetic``/``potential`` are the whole body's and ``V``/``Vdot`` NaN (eq. 29
            does not certify a loop with contact; ``info.notes``).

    Every path checks the same rules before it integrates and returns the same result (any
    ``record_every`` with ZOH too: the torque recorded is the one held since the last tick).
    The compiled kernels run only the laws of :mod:`biped_pin.control.laws` bound to ``model``
    (:func:`~biped_pin.control.laws.builtin_law`); any other controller takes the Pinocchio path.

    Raises:
        ConfigError: a bad argument (unknown integrator, control mode or kernel; dt,
            duration, control_period, rtol or atol not finite and > 0; control_period not a
            whole multiple of dt; record_every not an integer >= 1; too many steps or
            samples; q0/v0 of the wrong size or not finite; bad gains; a controller that is
            neither a Controller nor a callable; a forced kernel that does not apply, with
            the reason).
        StepSizeError: dt (RK4) or the ZOH control period outside the stability region
            (``check_step``), with the largest stable value.
        DivergenceError: the state became non-finite or faster than ``max_velocity``
            (``partial`` holds the result up to the last good sample, ``time``, ``joint``).
        SimulationError: an adaptive integrator failed (its message).
        TrajectoryError: the reference refused a time (``extrapolate="raise"``).
    """
    check_choice("integrator", integrator, INTEGRATORS)
    check_choice("control", control, CONTROL_MODES)
    if environment is not None and not isinstance(environment, Environment):
        raise ConfigError(
            f"environment = {environment!r} must be a biped_pin.environment.Environment or None"
        )
    if environment is not None and environment.is_empty:
        environment = None  # a fixed pelvis without any force: the paper's run
    auto_step = dt is None and environment is not None and environment.contact is not None
    if dt is None:
        dt = CONTACT_DT if auto_step else 1e-3
    dt = positive("dt", dt)
    ref = as_reference(reference, model.nq)
    if duration is None:
        duration = getattr(ref, "duration", None)
        if duration is None:
            raise ConfigError("duration is required when the reference has no duration")
    duration = positive("duration", duration)
    check_run_size(duration, dt, record_every)
    hold = zoh_hold(control, control_period, dt)
    positive("rtol", rtol)
    positive("atol", atol)
    bound = bind_controller(controller, model)
    limit = torque_limit(model, saturate)
    n_steps = max(1, round(duration / dt))
    q_des0, v_des0, _ = ref(0.0)
    q = _initial(q0, q_des0, model.nq, "q0")
    v = _initial(v0, v_des0, model.nq, "v0")
    check_choice("kernel", kernel, KERNELS)
    bar = Progress(progress, n_steps * dt)
    job = Job(model=model, ref=ref, bound=bound, limit=limit, q0=q, v0=v, dt=dt,
              n_steps=n_steps, hold=hold, record_every=record_every, max_velocity=max_velocity,
              integrator=integrator, control=control, bar=bar)  # fmt: skip
    stance = uses_stance_feedforward(bound)
    if environment is not None:
        return _simulate_environment(job, environment, kernel, check_step, stance, auto_step)
    if kernel == "compiled-environment":
        raise ConfigError(
            "kernel='compiled-environment' runs environments only; this run has none: pass "
            "environment=Environment(pelvis='treadmill') or use kernel='auto'"
        )
    if stance:
        raise ConfigError(
            f"feedforward={getattr(bound, 'feedforward', None)!r} adds the ground reaction's "
            "loads, but this run has no "
            "environment with foot contact; pass environment=Environment(pelvis='treadmill') "
            "or use feedforward='none'"
        )
    prep, reason = None, ""
    if kernel in ("auto", "compiled"):
        prep, reason = _compiled_path.prepare_planar(job)
    if integrator == "rk4" and check_step:
        jac = win = None
        if prep is not None:  # the check's linearisation and RK4 windows in the kernel
            jac = functools.partial(_compiled_path.jacobians, prep)
            win = _compiled_path.window_integrator(prep)
        check_rk4_step(model, controller, bound, ref, dt, n_steps * dt, saturate=limit,
                       jacobians=jac, integrate=win)  # fmt: skip
    if hold and check_step:
        check_zoh_period(model, bound, ref, hold * dt, n_steps * dt)
    if prep is not None:
        return _compiled_path.run_planar(job, prep)
    if kernel == "compiled":
        raise ConfigError(
            f"the compiled kernel does not apply: {reason}; use kernel='auto' or 'pinocchio'"
        )
    if kernel in ("auto", "compiled-tree"):
        fast, reason = _compiled_path.try_tree(job)
        if fast is not None:
            return fast
        if kernel == "compiled-tree":
            raise ConfigError(
                f"the compiled tree kernel does not apply: {reason}; use kernel='auto' or "
                "'pinocchio'"
            )
    return _pinocchio_path.run(job, rtol, atol)


def _simulate_environment(
    job: Job, env: Environment, kernel: str, check_step: bool, stance: bool, auto_step: bool
) -> SimulationResult:
    """Check and run ``job`` in the scenario of ``env`` (:mod:`biped_pin.sim._environment_path`)."""
    if job.integrator != "rk4" or job.control != "continuous":
        raise ConfigError(
            f"a run with an environment integrates with rk4 and continuous control; got "
            f"integrator={job.integrator!r}, control={job.control!r}"
        )
    if kernel not in ("auto", "pinocchio", "compiled-environment"):
        raise ConfigError(
            f"kernel={kernel!r} does not run environments; use kernel='auto', "
            "'compiled-environment' or 'pinocchio'"
        )
    if stance and env.contact is None:
        raise ConfigError(
            f"feedforward={getattr(job.bound, 'feedforward', None)!r} needs foot contact, but "
            "the environment has contact=None; "
            "give it a contact law or use feedforward='none'"
        )
    scn = build_scenario(job.model, env.pelvis, points=env.foot_points)  # type: ignore[arg-type]
    environment_forces(scn, env, scn.q_from_legs(job.q0), np.zeros(scn.nv))  # checks env
    erun = _environment_path.EnvironmentRun(
        scn, env, _environment_path.initial_root(scn, env, job.q0), stance,
        _environment_path.law_schedule(job),
    )  # fmt: skip
    note = f"dt = {job.dt:g} s, not checked"
    loop = None  # the compiled closed loop evaluates the step check when it applies
    if kernel != "pinocchio" and (auto_step or check_step):
        loop = _compiled_path.environment_loop(job, erun)[0]
    if auto_step:  # dt not given: the step the linearised loop allows, with a margin
        dt_max, _ = _environment_path.environment_max_step(erun, job, loop=loop)
        dt = _environment_path.contact_step(dt_max)
        T = job.n_steps * job.dt
        job = dataclasses.replace(job, dt=dt, n_steps=max(1, round(T / dt)))
        note = (
            f"dt = {dt:g} s chosen by the step check (dt not given): largest stable RK4 step "
            f"{dt_max:.3g} s (linearised), 0.8 of it rounded down, at most {CONTACT_DT:g} s"
        )
    elif check_step:
        dt_max = _environment_path.check_environment_step(erun, job, loop=loop)
        note = f"dt = {job.dt:g} s, largest stable RK4 step {dt_max:.3g} s (linearised)"
    if kernel in ("auto", "compiled-environment"):
        fast, reason = _compiled_path.try_environment(job, erun, note)
        if fast is not None:
            return fast
        if kernel == "compiled-environment":
            raise ConfigError(
                f"the compiled environment kernel does not apply: {reason}; use kernel='auto' "
                "or 'pinocchio'"
            )
        result = _environment_path.run(job, erun, note)
        why = f"compiled environment kernel not used: {reason}"
        info = dataclasses.replace(result.info, notes=(*result.info.notes, why))
        return dataclasses.replace(result, info=info)
    return _environment_path.run(job, erun, note)


def zoh_hold(control: str, control_period: float | None, dt: float) -> int:
    """Steps [-] over which ZOH holds the torque: ``control_period`` (default ``dt``) [s] /
    ``dt`` [s]; 0 for continuous control. ConfigError unless a whole multiple of ``dt``."""
    if control != "zoh":
        return 0
    period = positive("control_period", control_period if control_period is not None else dt)
    hold = round(period / dt)
    if hold < 1 or abs(hold * dt - period) > 1e-9 * period:
        raise ConfigError(
            f"control_period = {period:g} s must be a whole multiple of dt = {dt:g} s"
        )
    return hold


def torque_limit(model: BipedModel, saturate: bool) -> NDArray[np.float64] | None:
    """The joint torque limits [N m] a saturating run clips to (the URDF's effort; inf where it
    gives none or 0), None without saturation."""
    if not saturate:
        return None
    limit = model.effort_limit
    return np.where((limit > 0) & np.isfinite(limit), limit, np.inf)


def check_run_size(duration: float, dt: float, record_every: int = 1) -> None:
    """Refuse (ConfigError) a run of ``duration`` [s] in steps ``dt`` [s] recorded every
    ``record_every`` steps before any work: more than MAX_STEPS steps or MAX_SAMPLES samples,
    a step longer than the run, or a recording grid coarser than the run."""
    if isinstance(record_every, bool) or not isinstance(record_every, int) or record_every < 1:
        raise ConfigError(f"record_every = {record_every!r} must be an integer >= 1")
    steps = duration / dt
    if not steps <= MAX_STEPS:
        raise ConfigError(
            f"duration / dt = {duration:g} s / {dt:g} s = {steps:.3g} steps, more than "
            f"{MAX_STEPS:.0e}; raise dt or split the run"
        )
    if steps / record_every > MAX_SAMPLES:
        raise ConfigError(
            f"{steps:.3g} steps recorded every {record_every} give {steps / record_every:.3g} "
            f"samples, more than the {MAX_SAMPLES:.0e} that fit in memory; set record_every >= "
            f"{math.ceil(steps / MAX_SAMPLES)}"
        )
    if dt > duration * (1 + 1e-9):
        raise ConfigError(
            f"dt = {dt:g} s is longer than the run ({duration:g} s): the run would be "
            f"stretched to one step of {dt:g} s; give dt <= {duration:g} s (dt is the step "
            "and the recording period, adaptive integrators too)"
        )
    if record_every > round(steps):
        raise ConfigError(
            f"record_every = {record_every} is coarser than the run ({round(steps)} steps of "
            f"{dt:g} s): only the first and last sample would be kept; give record_every <= "
            f"{max(1, round(steps) // 2)}"
        )


def _initial(x: Any, default: np.ndarray, n: int, name: str) -> np.ndarray:
    arr = np.array(default if x is None else x, dtype=float)
    if arr.shape != (n,) or not np.all(np.isfinite(arr)):
        raise ConfigError(f"{name} must be {n} finite numbers, got {np.asarray(x).tolist()}")
    return arr
