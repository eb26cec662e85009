"""One closed-loop run on the compiled kernel: what it accepts, and the recorded arrays.

:func:`prepare` decides whether the kernel applies (model, controller, reference, integrator)
and gives the reason when it does not; :func:`run` integrates and returns every array of
:class:`~biped_pin.sim.result.SimulationResult` with the Pinocchio path's definitions.
:func:`biped_pin.simulate` calls both (``kernel="auto"`` or ``"compiled"``).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_pin.choices import CONTROLLERS
from biped_pin.control.laws import BoundController, builtin_law
from biped_pin.fast import _loop_args as kn  # numba-free: the common run imports no numba
from biped_pin.fast import _loop_args as lp
from biped_pin.fast import structs
from biped_pin.fast.planar import PlanarBiped, try_planar_biped
from biped_pin.fast.structs import Curve, Law, Legs
from biped_pin.gait.reference import SetPoint
from biped_pin.gait.spline import QuinticSpline
from biped_pin.gait.trajectory import PiecewiseQuintic, QuinticSegment
from biped_pin.model.loader import BipedModel

__all__ = [
    "CONTROLLER_CODES",
    "CompiledRun",
    "RawRun",
    "first_use",
    "legs_of",
    "piecewise_of",
    "prepare",
    "run",
]

CONTROLLER_CODES: dict[str, int] = dict(
    zip(CONTROLLERS, (kn.PD_GRAVITY, kn.PD, kn.COMPUTED_TORQUE), strict=True)
)
"""``BoundController.kind`` -> kernel code, for the controllers the kernel compiles."""

_GAIT = (
    "biped_pin.gait.normative",
    "GaitReference",
)  # its __call__ is its .trajectory's (exact type)
_N_PROGRESS = 100


@dataclass(frozen=True, eq=False)
class CompiledRun:
    """Checked kernel inputs: the verified model, and the structures the kernels take
    (:mod:`biped_pin.fast.structs`): the legs ``mo``, the reference ``re`` and the law
    ``co``; ``general``: the loop's specialisation for this law and ZOH hold
    (:func:`biped_pin.fast.loop.general`: ``None`` lean legs only, ``True`` both), used by the
    run and by its step check so that a run compiles one loop."""

    planar: PlanarBiped
    mo: Legs
    re: Curve
    co: Law
    general: bool | None


def legs_of(planar: PlanarBiped) -> Legs:
    """The kernels' :class:`~biped_pin.fast.structs.Legs` (writable copies, so every call
    has the same types)."""
    return Legs(
        np.array(planar.packed, dtype=float),
        np.array(planar.index, dtype=np.int64),
        float(planar.potential_offset),
    )


@dataclass(frozen=True, eq=False)
class RawRun:
    """Kernel output: ``rec6`` (9, N, 6) q, v, a, tau, q_des, v_des, a_des, error, power and
    ``rec1`` (5, N) t, V, Vdot, kinetic, potential; ``sat`` (6,) saturated samples; ``failure``
    (time [s], joint index) of a divergence or None; ``wall`` [s] of the integration. The
    arrays are views of one fresh buffer that only this object references."""

    rec6: np.ndarray
    rec1: np.ndarray
    sat: np.ndarray
    failure: tuple[float, int] | None
    wall: float


def piecewise_of(ref: Any, t_end: float, *, copy: bool = True) -> Curve | str:
    """The :class:`~biped_pin.fast.structs.Curve` of a reference the kernel evaluates, else
    the reason.

    Accepted (exact types, whose values are the curve's by construction):
    :class:`~biped_pin.gait.trajectory.PiecewiseQuintic`, ``QuinticSpline``, ``QuinticSegment``,
    :class:`~biped_pin.gait.reference.SetPoint` and
    :class:`~biped_pin.gait.normative.GaitReference`. Any
    other reference (a subclass, an object exposing a ``trajectory``) takes the general path:
    nothing is trusted after a spot check. Copies are writable float64 arrays (the types
    numba compiled the loops for); ``copy=False``: the curve's own coefficients when they are
    C-ordered float64 already, possibly read-only (the generated code only reads them).
    """
    curve = ref
    if type(ref) is SetPoint:
        coeffs = np.zeros((1, 6, ref.q.size))
        coeffs[0, 0] = ref.q
        return Curve(np.array([0.0, 1.0]), coeffs, False)
    if type(ref) not in (PiecewiseQuintic, QuinticSpline, QuinticSegment):
        curve = getattr(ref, "trajectory", None)
        gait = (type(ref).__module__, type(ref).__qualname__) == _GAIT
        if not gait or type(curve) not in (PiecewiseQuintic, QuinticSpline, QuinticSegment):
            return (
                f"reference {type(ref).__name__} is not a piecewise quintic the kernel reads "
                "(PiecewiseQuintic, QuinticSpline, QuinticSegment, SetPoint, GaitReference)"
            )
        assert curve is not None
    inside = curve.t0 <= 0.0 and curve.t_end >= t_end
    if not curve.periodic and curve.extrapolate != "hold" and not inside:
        return "the reference raises outside its time range (extrapolate='raise')"
    coeffs = np.ascontiguousarray(curve.coeffs, dtype=float)
    return Curve(
        np.array(curve.breaks, dtype=float),
        coeffs.copy() if copy else coeffs,
        bool(curve.periodic),
    )


def prepare(
    model: BipedModel,
    ref: Any,
    bound: BoundController,
    limit: np.ndarray | None,
    t_end: float,
    integrator: str,
    hold: int = 0,
) -> tuple[CompiledRun | None, str]:
    """Kernel inputs for this run (ZOH ``hold`` [steps], 0: continuous control), or
    ``(None, reason)`` when the kernel does not apply."""
    if integrator != "rk4":
        return None, f"integrator {integrator!r}: the kernel integrates with fixed-step rk4 only"
    law = builtin_law(bound, model)
    if law is None:
        return None, (
            f"controller {bound.kind!r} is not a built-in law bound to this model (the "
            f"kernel runs only {list(CONTROLLER_CODES)} from their gains)"
        )
    code = CONTROLLER_CODES[law.kind]
    assert law.kp is not None and law.kv is not None
    planar, reason = try_planar_biped(model)
    if planar is None:
        return None, reason
    lim = np.full(model.nq, np.inf) if limit is None else np.array(limit, dtype=float)
    co = structs.law(code, law.kp, law.kv, lim)
    general = lp.general(co, hold)
    # the common run (general None) reads the coefficients in the generated code only: no copy
    pw = piecewise_of(ref, t_end, copy=general is not None)
    if isinstance(pw, str):
        return None, pw
    if pw.coeffs.shape[2] != model.nq:
        return None, f"the reference has {pw.coeffs.shape[2]} joints, the model {model.nq}"
    prep = CompiledRun(planar, legs_of(planar), pw, co, general)
    _PREPARED[:] = [prep]
    return prep, ""


_PREPARED: list[CompiledRun] = []


def first_use() -> str:
    """What the first run of the run :func:`prepare` prepared last does in this process:
    ``"ready"``, ``"load"`` (every code it needs is in the cache folder) or ``"compile"``:
    the model's generated code (:mod:`biped_pin.fast._planar_code`), the step check's region
    (:mod:`biped_pin.fast.region`) and, for a general run (``general`` True), numba's
    :func:`biped_pin.fast.loop.run`."""
    from biped_pin.fast import _disk_cache, _ir_cache, _planar_code

    if not _PREPARED:
        return "compile"
    prep = _PREPARED[0]
    states = {_planar_code.first_use(prep.mo.P, prep.mo.idx), _ir_cache.state("region", b"")}
    if prep.general:
        states.add(_disk_cache.numba_state(("loop.run",)))
    return next(s for s in ("compile", "load", "ready") if s in states or s == "ready")


def run(
    prep: CompiledRun,
    q0: np.ndarray,
    v0: np.ndarray,
    dt: float,
    n_steps: int,
    hold: int,
    every: int,
    vmax: float,
    progress: Callable[[float], None] | None = None,
) -> RawRun:
    """Integrate n_steps RK4 steps of size dt [s] from (q0, v0); record every ``every``-th
    sample and the last; ZOH torque held over ``hold`` steps (0: continuous control)."""
    n_rec = -(-n_steps // every) + 1
    buf = np.empty(59 * n_rec)  # one allocation: >= 4 MiB gets huge pages (fewer faults)
    rec6 = buf[: 54 * n_rec].reshape(9, n_rec, 6)
    rec1 = buf[54 * n_rec :].reshape(5, n_rec)
    sat = np.zeros(6, dtype=np.int64)
    W, Mp = kn.workspace()
    S = lp.scratch()
    W[kn.W_Q], W[kn.W_V] = q0, v0
    grid = structs.steps(dt, n_steps, hold, every, vmax)
    out = lp.record_outputs(rec6, rec1, sat)
    general = lp.general(prep.co, hold) or prep.general
    re = prep.re
    if general is not None and not re.coeffs.flags.writeable:  # numba's loop: its types
        re = re._replace(coeffs=re.coeffs.copy())
    chunk = n_steps if progress is None else max(1, -(-n_steps // _N_PROGRESS))
    row, hint, failure = 0, 0, None
    wall = time.perf_counter()
    for k0 in range(0, n_steps, chunk):
        k1 = min(n_steps, k0 + chunk)
        row, fail, joint, hint = lp.step(prep.mo, re, prep.co, general, grid, out, W, Mp,
                                         S, k0, k1, row, hint)  # fmt: skip
        if fail >= 0:
            failure = ((fail + 1) * dt, int(joint))
            break
        if progress is not None:
            progress(k1 * dt)
    wall = time.perf_counter() - wall
    return RawRun(rec6[:, :row], rec1[:, :row], sat, failure, wall)
