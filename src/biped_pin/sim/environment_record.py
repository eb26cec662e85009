"""The environment's record of a run: root motion, ground reaction per foot, support, work.

A :class:`~biped_pin.sim.result.SimulationResult` of a run with an
:class:`~biped_pin.environment.Environment` carries an :class:`EnvironmentRecord` (``None``
for the paper's fixed run). Arrays (read-only), N samples, the result's sample times:

=================  ========  =====  ==============================================================
key                shape     unit   meaning
=================  ========  =====  ==============================================================
root_q, root_v     (N, r)    m, rad root coordinates (``root_names``: ``pelvis_z``; ``pelvis_y``,
                             m/s,   ``pelvis_z``, ``pelvis_tilt``) and their rates; r = 0 fixed
                             rad/s
grf_fy, grf_fz     (N, 2)    N      ground reaction on each foot (``sides``: right, left) in the
                                    world frame: y forward (walking direction), z up
cop_y              (N, 2)    m      centre of pressure along y on the belt plane (NaN unloaded)
support            (N,)      N      body-weight support force (upward, at the mid-hip)
contact_energy     (N,)      J      elastic energy stored in the contacts, sum k d^(n+1)/(n+1)
work               (N, 4)    J      cumulative work since t = 0 of ``WORK_TERMS``: actuators,
                                    support (+ guidance), resistance (passive moments, joint
                                    friction, spasticity), contact (normal + friction)
=================  ========  =====  ==============================================================

The work is integrated with the run's own RK4 stages (the quadrature of an augmented state),
so the energy balance ``sum(work) = change of kinetic + potential energy`` of the whole body
(:attr:`SimulationResult.kinetic <biped_pin.sim.result.SimulationResult>` and ``potential`` are the
whole body's in an environment run) holds to the integration's accuracy. The contact's
dissipation up to a sample is ``-(work[:, 3] + contact_energy - contact_energy[0])`` (with the
belt stopped; a moving belt also works on the feet).

Gait events (:meth:`EnvironmentRecord.events`) come from the vertical ground force of each foot
by :func:`biped_pin.inverse.foot_events`: stance while F_z exceeds the threshold (default
:data:`~biped_pin.inverse.events.DEFAULT_FORCE_THRESHOLD` = 20 N, about 3 % of body weight),
heel strike at the upward crossing, toe off at the downward one.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from biped_pin.errors import ResultsFileError

if TYPE_CHECKING:
    from biped_pin.inverse.events import FootEvents

__all__ = ["RECORD_KEYS", "WORK_TERMS", "EnvironmentRecord", "describe_environment"]

WORK_TERMS: tuple[str, ...] = ("actuator", "support", "resistance", "contact")
"""Columns of :attr:`EnvironmentRecord.work`."""

RECORD_KEYS: tuple[str, ...] = (
    "root_q",
    "root_v",
    "grf_fy",
    "grf_fz",
    "cop_y",
    "support",
    "contact_energy",
    "work",
)
"""Array fields of :class:`EnvironmentRecord` (``env_<key>`` in a results npz)."""

_UNITS = {
    "grf_fy": "N",
    "grf_fz": "N",
    "cop_y": "m",
    "support": "N",
    "contact_energy": "J",
    "work": "J",
}


@dataclass(frozen=True, eq=False)
class EnvironmentRecord:
    """What the environment did at every sample of a run (module docstring for the arrays).

    ``pelvis``: the scenario's pelvis mode; ``root_names``: the root coordinates; ``sides``:
    the columns of the per-foot arrays; ``body_weight`` [N]: legs + HAT in the scenario.
    """

    pelvis: str
    root_names: tuple[str, ...]
    sides: tuple[str, ...]
    body_weight: float
    root_q: np.ndarray
    root_v: np.ndarray
    grf_fy: np.ndarray
    grf_fz: np.ndarray
    cop_y: np.ndarray
    support: np.ndarray
    contact_energy: np.ndarray
    work: np.ndarray

    def __post_init__(self) -> None:
        n = len(self.support)
        shapes = {
            "root_q": (n, len(self.root_names)),
            "root_v": (n, len(self.root_names)),
            "grf_fy": (n, len(self.sides)),
            "grf_fz": (n, len(self.sides)),
            "cop_y": (n, len(self.sides)),
            "support": (n,),
            "contact_energy": (n,),
            "work": (n, len(WORK_TERMS)),
        }
        for key, shape in shapes.items():
            arr = np.array(getattr(self, key), dtype=float).reshape(shape)
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "root_names", tuple(self.root_names))
        object.__setattr__(self, "sides", tuple(self.sides))

    def __len__(self) -> int:
        return len(self.support)

    def root(self, name: str) -> np.ndarray:
        """A root coordinate's samples [m or rad] by name (``pelvis_z``)."""
        if name not in self.root_names:
            raise ResultsFileError(
                f"{name!r} is not a root coordinate of this {self.pelvis!r} run; "
                f"root coordinates: {list(self.root_names)}"
            )
        return self.root_q[:, self.root_names.index(name)]

    def foot(self, side: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(F_y [N], F_z [N], COP_y [m]) of one foot (``"right"`` or ``"left"``)."""
        if side not in self.sides:
            raise ResultsFileError(f"foot {side!r} unknown; feet: {list(self.sides)}")
        i = self.sides.index(side)
        return self.grf_fy[:, i], self.grf_fz[:, i], self.cop_y[:, i]

    @property
    def vertical_total(self) -> np.ndarray:
        """Total vertical ground force on both feet [N]."""
        return self.grf_fz.sum(axis=1)

    def events(self, t: np.ndarray, threshold: float | None = None) -> dict[str, FootEvents]:
        """Heel strikes and toe offs [s] per foot from the vertical ground force (module
        docstring); ``t`` [s]: the result's sample times; ``threshold`` [N] (default 20 N)."""
        from biped_pin.inverse.events import DEFAULT_FORCE_THRESHOLD, foot_events

        level = DEFAULT_FORCE_THRESHOLD if threshold is None else threshold
        return {s: foot_events(t, self.foot(s)[1], level) for s in self.sides}

    def meta(self) -> dict[str, Any]:
        """The non-array fields (stored with the run info)."""
        return {
            "pelvis": self.pelvis,
            "root_names": list(self.root_names),
            "sides": list(self.sides),
            "body_weight": self.body_weight,
        }

    def arrays(self) -> dict[str, np.ndarray]:
        """``env_<key>`` -> array, for a results npz."""
        return {f"env_{k}": getattr(self, k) for k in RECORD_KEYS}

    @classmethod
    def from_arrays(cls, meta: dict[str, Any], arrays: dict[str, np.ndarray]) -> EnvironmentRecord:
        """The record from :meth:`meta` and :meth:`arrays` (a results file)."""
        try:
            return cls(
                pelvis=str(meta["pelvis"]),
                root_names=tuple(meta["root_names"]),
                sides=tuple(meta["sides"]),
                body_weight=float(meta["body_weight"]),
                **{k: arrays[f"env_{k}"] for k in RECORD_KEYS},
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ResultsFileError(
                f"the environment record is incomplete or malformed ({exc}); re-run the simulation"
            ) from exc

    def csv_columns(self) -> tuple[list[str], list[np.ndarray]]:
        """Column names with units and (N, k) blocks for the results CSV."""
        units = {"pelvis_z": "m", "pelvis_y": "m", "pelvis_tilt": "rad"}
        cols = [f"root:{r} [{units.get(r, '')}]" for r in self.root_names]
        cols += [f"root_rate:{r} [{units.get(r, '')}/s]" for r in self.root_names]
        data = [self.root_q, self.root_v]
        for key in ("grf_fy", "grf_fz", "cop_y"):
            cols += [f"{key}:{s} [{_UNITS[key]}]" for s in self.sides]
            data.append(getattr(self, key))
        cols += ["support [N]", "contact_energy [J]"]
        data += [self.support[:, None], self.contact_energy[:, None]]
        cols += [f"work:{w} [J]" for w in WORK_TERMS]
        data.append(self.work)
        return cols, data


def describe_environment(setting: dict[str, Any] | None) -> tuple[str, ...]:
    """The assumptions of an environment run that change its torques, one line each, from
    ``RunInfo.environment`` (empty for the paper's run)."""
    if not setting:
        return ()
    scn = setting.get("scenario", {})
    nan = float("nan")
    body, hat = scn.get("body_mass", nan), scn.get("hat_mass", nan)
    lines = [
        f"environment: pelvis {setting.get('pelvis')}, body {body:.4g} kg (HAT {hat:.4g} kg on "
        f"the pelvis), belt {setting.get('belt_speed', 0.0):.3g} m/s, feedforward "
        f"{scn.get('feedforward', 'none')}"
    ]
    if scn.get("feedforward_schedule"):
        lines.append(f"feedforward schedule: {scn['feedforward_schedule']}")
    contact = setting.get("contact")
    if contact:
        points = "+".join(setting.get("foot_points", ()))
        lines.append(
            f"contact: {points} per foot, Hunt-Crossley c = {contact['dissipation']:g} s/m, "
            f"mu = {contact['mu_dynamic']:g}, v_t = {contact['transition_velocity']:g} m/s"
        )
    support = setting.get("support")
    if support:
        kind = "spring" if support["stiffness"] > 0 else "constant"
        lines.append(f"body-weight support: {100 * support['fraction']:g} % ({kind})")
    for key in ("guidance", "passive", "friction", "spasticity"):
        if setting.get(key):
            lines.append(f"{key}: {setting[key]}")
    if scn.get("step"):
        lines.append(f"step: {scn['step']}")
    return tuple(lines)
