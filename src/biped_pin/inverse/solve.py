"""Inverse dynamics of a gait trial on the biped: joint moments, powers, pelvis residual.

Steps (each stated in the result's ``assumptions``):

1. Common time base over the files' shared range (:func:`~biped_pin.inverse.signals.common_grid`).
2. Coordinates (pelvis and joint angles) low-pass filtered at their own rate (zero-lag
   Butterworth, default 6 Hz), then the cubic spline through them gives q, v, a on the grid.
3. Ground loads interpolated linearly onto the grid; a foot whose vertical force is at or
   below the stance threshold carries no load (its centre of pressure is undefined).
4. Each foot's load (force F at the centre of pressure p, free moment T) is the spatial force
   (F, p x F + T) about the ground origin, moved to the foot joint's frame; then
   ``tau = pin.rnea(model, data, q, v, a, fext)`` on the floating biped
   (:mod:`biped_pin.inverse.model`). The root part of tau is the pelvis residual, the rest the
   joint moments.
5. Moments in the gait-lab sign, **extensor +** (hip extensor, knee extensor, ankle
   plantarflexor): minus the moment conjugate to the anatomical angle (flexion / dorsiflexion
   +). Power = moment x angular velocity of the joint, + = generation.

Out-of-plane parts of the loads (lateral force, free moment about the vertical) have no
moment about the joints' axis (all along ground x): the planar model uses the sagittal
components only, exactly.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np
import pinocchio as pin

from biped_pin.errors import ConfigError, DataFileError
from biped_pin.inverse.events import DEFAULT_FORCE_THRESHOLD, FootEvents, foot_events
from biped_pin.inverse.model import FloatingBiped, floating_biped
from biped_pin.inverse.signals import common_grid, lowpass, sampling_rate, spline_derivatives
from biped_pin.inverse.trial import FootLoad, GaitTrial
from biped_pin.model.loader import BipedModel
from biped_pin.model.subject import Subject

__all__ = ["InverseOptions", "InverseResult", "inverse_dynamics", "spatial_loads"]


@dataclass(frozen=True)
class InverseOptions:
    """Processing choices.

    ``cutoff`` [Hz] and ``order`` (per pass) of the coordinates' zero-lag Butterworth filter
    (``cutoff=None``: no filter); ``force_cutoff`` [Hz]: filter the loads too (default
    ``None``: used as measured, as OpenSim's setup of the example does); ``rate`` [Hz] of the
    common grid (``None``: the fastest file's); ``force_threshold`` [N]: vertical force that
    defines stance.
    """

    cutoff: float | None = 6.0
    order: int = 2
    force_cutoff: float | None = None
    rate: float | None = None
    force_threshold: float = DEFAULT_FORCE_THRESHOLD


@dataclass(frozen=True, eq=False)
class InverseResult:
    """Inverse dynamics of one trial on the grid ``time`` [s].

    ``q``, ``v``, ``a``: leg joint angles [rad], rates [rad/s], accelerations [rad/s^2] in the
    biped's q order (``joint_names``); ``pelvis``, ``pelvis_v``, ``pelvis_a``: the root's
    ``(y, z, tilt)`` and derivatives; ``tau``: model joint torques [N m] (about +x);
    ``residual``: pelvis residual (force along y [N], along z [N], moment about x [N m] at the
    mid-hip); ``loads``: the applied loads per side on the grid; ``moments``/``powers``: by
    role, extensor + [N m] and [W]; ``stance``: by side, the foot is loaded; ``events``: by
    side, from the whole force file; ``body_mass`` [kg]; ``index``/``sign``/``offset``: each
    role's q index and joint map (q = offset + sign x anatomical); ``assumptions``: every
    choice that changes a moment, in words.
    """

    name: str
    time: np.ndarray
    joint_names: tuple[str, ...]
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    pelvis: np.ndarray
    pelvis_v: np.ndarray
    pelvis_a: np.ndarray
    tau: np.ndarray
    residual: np.ndarray
    loads: Mapping[str, FootLoad]
    moments: Mapping[str, np.ndarray]
    powers: Mapping[str, np.ndarray]
    stance: Mapping[str, np.ndarray]
    events: Mapping[str, FootEvents]
    body_mass: float
    model_mass: float
    options: InverseOptions
    index: Mapping[str, int]
    sign: Mapping[str, float]
    offset: Mapping[str, float]
    assumptions: tuple[str, ...] = field(default=())

    @property
    def roles(self) -> tuple[str, ...]:
        """Roles with a moment, in ROLES order."""
        return tuple(self.moments)

    def per_kg(self, what: str = "moments") -> dict[str, np.ndarray]:
        """Moments [N m/kg] or powers [W/kg] per kg of body mass, by role."""
        table = {"moments": self.moments, "powers": self.powers}[what]
        return {r: x / self.body_mass for r, x in table.items()}

    def anatomical_angles(self) -> dict[str, np.ndarray]:
        """Anatomical angles [rad] by role (hip/knee flexion +, ankle dorsiflexion +)."""
        return {r: self.sign[r] * (self.q[:, i] - self.offset[r]) for r, i in self.index.items()}

    def cycle_percent(self, side: str) -> np.ndarray:
        """Percent of that foot's gait cycle at each sample (NaN without events)."""
        return self.events[side].percent(self.time)


def spatial_loads(
    fb: FloatingBiped, q: np.ndarray, loads: Mapping[str, tuple[np.ndarray, np.ndarray, np.ndarray]]
) -> list[pin.Force]:
    """External forces per joint (in each joint's frame) for ``pin.rnea`` at configuration q.

    ``loads[side] = (force, point, moment)`` in the ground frame [N, m, N m] at one sample.
    """
    pin.forwardKinematics(fb.model, fb.data, q)
    fext = [pin.Force.Zero() for _ in range(fb.model.njoints)]
    for side, (force, point, moment) in loads.items():
        jid = fb.foot_joint[side]
        about_origin = pin.Force(force, np.cross(point, force) + moment)
        fext[jid] = fext[jid] + fb.data.oMi[jid].actInv(about_origin)
    return fext


def _leg_angles(biped: BipedModel, trial: GaitTrial) -> np.ndarray:
    missing = [r for r in biped.roles if r not in trial.angles]
    if missing:
        raise DataFileError(
            f"trial {trial.name!r} has no angle for roles {missing} of model {biped.name!r}; "
            f"it has {list(trial.angles)}"
        )
    return biped.anatomical_to_q({r: trial.angles[r] for r in biped.roles})


def _filtered(
    time: np.ndarray, x: np.ndarray, cutoff: float | None, order: int, what: str
) -> np.ndarray:
    if cutoff is None:
        return x
    return lowpass(x, sampling_rate(time, source=what), cutoff, order=order)


def _grid_loads(
    trial: GaitTrial, grid: np.ndarray, options: InverseOptions
) -> tuple[dict[str, FootLoad], dict[str, np.ndarray]]:
    loads: dict[str, FootLoad] = {}
    stance: dict[str, np.ndarray] = {}
    for side, load in trial.loads.items():
        stacked = np.column_stack([load.force, load.point, load.moment])
        if options.force_cutoff is not None:
            stacked = _filtered(load.time, stacked, options.force_cutoff, options.order, "forces")
        on_grid = np.column_stack([np.interp(grid, load.time, c) for c in stacked.T])
        force, point, moment = on_grid[:, 0:3], on_grid[:, 3:6], on_grid[:, 6:9]
        loaded = force[:, 2] > options.force_threshold
        force[~loaded] = 0.0
        moment[~loaded] = 0.0
        loads[side] = FootLoad(time=grid, force=force, point=point, moment=moment)
        stance[side] = loaded
    return loads, stance


def _assumptions(fb: FloatingBiped, options: InverseOptions, body_mass: float) -> tuple[str, ...]:
    filt = (
        f"coordinates low-pass filtered: zero-lag Butterworth, {options.cutoff:g} Hz, "
        f"order {options.order} per pass (filtfilt)"
        if options.cutoff is not None
        else "coordinates not filtered"
    )
    return (
        filt,
        "velocities and accelerations: derivatives of the cubic spline through the filtered"
        " samples",
        "ground loads "
        + (f"filtered at {options.force_cutoff:g} Hz" if options.force_cutoff else "as measured")
        + f", zero while the vertical force is at most {options.force_threshold:g} N",
        "loads applied at the centre of pressure with the free moment; sagittal components act",
        f"head-arms-trunk {fb.hat_mass:.2f} kg on the pelvis (Winter 2009 Table 4.1: 0.678 M), "
        "upright, trunk motion relative to the pelvis ignored (changes the residual only)",
        f"model mass {float(sum(i.mass for i in fb.model.inertias)):.2f} kg for body mass "
        f"{body_mass:g} kg; joint armature {float(np.max(fb.biped.armature)):g} kg m^2",
        "moments extensor + (hip and knee extensor, ankle plantarflexor); power + is generation",
    )


def inverse_dynamics(
    biped: BipedModel,
    trial: GaitTrial,
    *,
    subject: Subject | None = None,
    options: InverseOptions | None = None,
) -> InverseResult:
    """Joint moments, powers and the pelvis residual of ``trial`` on ``biped``.

    Args:
        biped: the legs, scaled to the subject
            (``load_model(subject=..., armature=0.0)``: a human joint has no rotor inertia).
        trial: motion and loads (:func:`~biped_pin.inverse.trial.load_trial`).
        subject: body mass [kg] (HAT mass, per-kg values) and height [m] (HAT centre of
            mass); default: the subject ``biped`` was scaled to.
        options: processing choices (:class:`InverseOptions`).
    """
    options = options or InverseOptions()
    subject = subject if subject is not None else biped.subject
    if subject is None:
        raise ConfigError(
            f"model {biped.name!r} has no subject: pass subject=Subject(mass, height)"
        )
    body_mass = subject.mass
    fb = floating_biped(biped, body_mass=body_mass, height=subject.height)
    if not trial.loads:
        raise ConfigError(
            f"trial {trial.name!r} has no ground reaction forces: stance loads need forces "
            "(force plates, --grf and --loads)"
        )
    missing_feet = [s for s in trial.loads if s not in fb.foot_joint]
    if missing_feet:
        raise ConfigError(f"model {biped.name!r} has no foot frame for sides {missing_feet}")
    if trial.pelvis is None and any(np.any(ld.force != 0.0) for ld in trial.loads.values()):
        raise DataFileError(
            f"trial {trial.name!r} has ground forces but no pelvis motion: the feet cannot be "
            "placed against the centres of pressure; give pelvis_tx, pelvis_ty, pelvis_tilt"
        )
    grid = common_grid([trial.time, *(f.time for f in trial.loads.values())], options.rate)
    q_native = _leg_angles(biped, trial)
    pelvis_native = trial.pelvis if trial.pelvis is not None else np.zeros((trial.time.size, 3))
    coords = np.column_stack([pelvis_native, q_native])
    coords = _filtered(trial.time, coords, options.cutoff, options.order, "kinematics")
    x, xd, xdd = spline_derivatives(trial.time, coords, grid)
    if trial.pelvis is None:  # held still at the origin: exactly zero motion
        x[:, :3] = xd[:, :3] = xdd[:, :3] = 0.0
    loads, stance = _grid_loads(trial, grid, options)
    nv = fb.nv
    tau_all = np.zeros((grid.size, nv))
    for k in range(grid.size):
        qk = fb.configuration(x[k, :3], x[k, 3:])
        vk = fb.configuration(xd[k, :3], xd[k, 3:])
        ak = fb.configuration(xdd[k, :3], xdd[k, 3:])
        fext = spatial_loads(
            fb, qk, {s: (ld.force[k], ld.point[k], ld.moment[k]) for s, ld in loads.items()}
        )
        tau_all[k] = pin.rnea(fb.model, fb.data, qk, vk, ak, fext)
    tau = fb.legs(tau_all)
    moments: dict[str, np.ndarray] = {}
    powers: dict[str, np.ndarray] = {}
    for role, r in biped.roles.items():
        moments[role] = -r.sign * tau[:, r.index]
        powers[role] = tau[:, r.index] * xd[:, 3 + r.index]
    events = {
        s: foot_events(ld.time, ld.force[:, 2], options.force_threshold)
        for s, ld in trial.loads.items()
    }
    return InverseResult(
        name=trial.name,
        time=grid,
        joint_names=biped.joint_names,
        q=x[:, 3:],
        v=xd[:, 3:],
        a=xdd[:, 3:],
        pelvis=x[:, :3],
        pelvis_v=xd[:, :3],
        pelvis_a=xdd[:, :3],
        tau=tau,
        residual=tau_all[:, :3],
        loads=MappingProxyType(loads),
        moments=MappingProxyType(moments),
        powers=MappingProxyType(powers),
        stance=MappingProxyType(stance),
        events=MappingProxyType(events),
        body_mass=float(body_mass),
        model_mass=float(sum(i.mass for i in fb.model.inertias)),
        options=options,
        index=MappingProxyType({r: j.index for r, j in biped.roles.items()}),
        sign=MappingProxyType({r: j.sign for r, j in biped.roles.items()}),
        offset=MappingProxyType({r: j.offset for r, j in biped.roles.items()}),
        assumptions=_assumptions(fb, options, body_mass),
    )
