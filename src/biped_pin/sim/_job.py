"""One checked run: its bundle (:class:`Job`), progress bar, run info and result assembly.

Shared by the integration paths of :func:`biped_pin.simulate`: the Pinocchio path
(:mod:`biped_pin.sim._pinocchio_path`) and the compiled kernels
(:mod:`biped_pin.sim._compiled_path`).
"""

from __future__ import annotations

import dataclasses
import functools
import os
import sys
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_pin.control.laws import BoundController
from biped_pin.errors import DivergenceError
from biped_pin.model.actuator import Actuator
from biped_pin.model.loader import BipedModel
from biped_pin.sim.result import GaitTiming, RunInfo, SimulationResult

__all__ = ["Job", "Progress", "package", "raise_if_diverged", "run_info"]


class Progress:
    """Progress on stderr: a live bar on a terminal, a line every 10 % otherwise.

    The ETA is the rate since the first update times what is left: the first update comes
    after the first chunk of steps, so the time spent before it (compiling or loading a
    compiled kernel, the step check) is not extrapolated; :meth:`note` says what that time is.
    """

    def __init__(self, enabled: bool, total: float) -> None:
        self.enabled, self.total, self.last = enabled, total, -1
        self.tty = enabled and sys.stderr.isatty()
        self.origin: tuple[float, float] | None = None  # (wall [s], t [s]) of the first update

    def note(self, text: str) -> None:
        """One line on stderr (when enabled) about a phase before stepping starts."""
        if self.enabled:
            sys.stderr.write(text + "\n")
            sys.stderr.flush()

    def update(self, t: float) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if self.origin is None:
            self.origin = (now, t)
        pct = min(100, int(100 * t / self.total)) if self.total > 0 else 100
        if pct == self.last or (not self.tty and pct % 10 != 0):
            return
        self.last = pct
        wall0, t0 = self.origin
        rate = (now - wall0) / (t - t0) if t > t0 else None  # wall [s] per simulated [s]
        eta = f"{rate * (self.total - t):5.1f} s" if rate is not None else "  ?  "
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        line = f"simulating [{bar}] {pct:3d}%  t = {t:7.3f} s  ETA {eta}"
        if self.tty:
            sys.stderr.write("\r" + line + ("\n" if pct >= 100 else ""))
        else:
            sys.stderr.write(line + "\n")
        sys.stderr.flush()


@dataclass(frozen=True, eq=False)
class Job:
    """One checked run, read by field by every integration path (dt [s], q0 [rad], v0
    [rad/s], ``hold`` ZOH steps or 0, ``limit`` torque limits [N m] or None); the compiled
    kernels get named structures built from it (:mod:`biped_pin.fast.structs`)."""

    model: BipedModel
    ref: Any
    bound: BoundController
    limit: np.ndarray | None
    q0: np.ndarray
    v0: np.ndarray
    dt: float
    n_steps: int
    hold: int
    record_every: int
    max_velocity: float
    integrator: str
    control: str
    bar: Progress


def run_info(
    model: BipedModel,
    bound: BoundController,
    integrator: str,
    dt: float,
    control: str,
    period: float | None,
    wall: float,
    failure: Any,
    reference: Any = None,
    *,
    kernel: str = "pinocchio",
    saturation_counts: tuple[int, ...] = (),
) -> RunInfo:
    """What produced a run (:class:`RunInfo`): ``wall`` [s], ``failure`` (time [s], joint
    name) or None, ``kernel`` and ``saturation_counts`` set at once (no second copy)."""
    roles: dict[str, dict[str, float | int | str]] = {
        r.role: {"index": r.index, "joint": r.joint, "sign": r.sign, "offset": r.offset}
        for r in model.roles.values()
    }
    from biped_pin.model.record import model_record

    return RunInfo(
        model_name=model.name,
        model_fingerprint=model.fingerprint,
        model_source=_absolute(model.source),
        joint_names=model.joint_names,
        roles=roles,
        controller=bound.kind,
        kp=None if bound.kp is None else bound.kp.tolist(),
        kv=None if bound.kv is None else bound.kv.tolist(),
        integrator=integrator,
        dt=dt,
        control=control,
        control_period=period,
        kernel=kernel,
        saturation_counts=saturation_counts,
        status="complete" if failure is None else "diverged",
        message="" if failure is None else f"diverged at t = {failure[0]:.4f} s in {failure[1]}",
        wall_time=wall,
        model_urdf=model.urdf_xml,
        model_map=model_record(model),
        gait=GaitTiming.of(reference),
        subject=None if model.subject is None else model.subject.to_dict(),
        actuator={r: dict(_actuator_items(a)) for r, a in model.actuators.items()} or None,
        notes=(adapted,) if (adapted := getattr(reference, "adaptation", "")) else (),
    )


@functools.lru_cache(maxsize=256)
def _actuator_items(actuator: Actuator) -> tuple[tuple[str, float], ...]:
    """``actuator.to_dict()`` as items, kept per actuator value (a frozen dataclass of numbers:
    equal actuators give equal records; ``dataclasses.asdict`` cost 40-70 us per run)."""
    return tuple(actuator.to_dict().items())


def _absolute(source: str) -> str:
    """A model path made absolute (a results file outlives the working folder it ran in);
    ``str(Path(source).absolute())``, returned as is when it already is that (absolute and
    normalised: the loader's paths; pathlib's parsing cost more than the rest of the run info)."""
    if not source or source.startswith("<"):
        return source
    posix = os.sep == "/" and source.startswith("/") and "//" not in source
    if posix and "/./" not in source and not source.endswith(("/", "/.")):
        return source
    from pathlib import Path

    return str(Path(source).absolute())


def package(
    t: np.ndarray,
    q: np.ndarray,
    v: np.ndarray,
    acc: np.ndarray,
    tau: np.ndarray,
    q_des: np.ndarray,
    v_des: np.ndarray,
    a_des: np.ndarray,
    kin: np.ndarray,
    pot: np.ndarray,
    grav_power: np.ndarray,
    bound: BoundController,
    sat: np.ndarray | None,
    info: RunInfo,
) -> SimulationResult:
    """The result from the sample arrays: error, power, and the Lyapunov function of eq. 29
    with its exact derivative dV/dt = v'(tau - g) + e'Kp de/dt (NaN without Kp)."""

    err, derr = q_des - q, v_des - v
    if bound.kp is not None:
        V = kin + 0.5 * np.einsum("ni,ij,nj->n", err, bound.kp, err)
        Vdot = (np.einsum("ni,ni->n", v, tau) - grav_power
                + np.einsum("ni,ij,nj->n", err, bound.kp, derr))  # fmt: skip
    else:
        V = Vdot = np.full(len(t), np.nan)
    if sat is not None:
        info = dataclasses.replace(info, saturation_counts=tuple(int(x) for x in sat))
    return SimulationResult(t=t, q=q, v=v, a=acc, tau=tau, q_des=q_des, v_des=v_des, a_des=a_des,
                            error=err, power=tau * v, V=V, Vdot=Vdot, kinetic=kin,
                            potential=pot, info=info)  # fmt: skip


def raise_if_diverged(
    result: SimulationResult, failure: tuple[float, str] | None, max_velocity: float
) -> None:
    """Raise DivergenceError (time, joint, the partial result attached) if the run failed."""
    if failure is None:
        return
    t_fail, joint = failure
    raise DivergenceError(
        f"simulation diverged at t = {t_fail:.4f} s in joint {joint!r} (state non-finite "
        f"or |v| > {max_velocity:g} rad/s); lower dt or the gains, or add armature; the "
        f"partial result up to t = {result.t[-1]:.4f} s is attached (error.partial)",
        partial=result,
        time=t_fail,
        joint=joint,
    )
