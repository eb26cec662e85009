"""Simulation results: arrays, run information, the actuator-sizing summary, npz/CSV files.

Arrays (read-only), N samples, nq joints in ``info.joint_names`` order:

==========  ========  ==========  ===========================================================
key         shape     unit        meaning
==========  ========  ==========  ===========================================================
t           (N,)      s           sample times
q, v, a     (N, nq)   rad, rad/s, joint position, velocity, acceleration
                      rad/s^2
tau         (N, nq)   N m         applied joint torque (after saturation)
q_des ...   (N, nq)   as q        reference position, velocity, acceleration
error       (N, nq)   rad         e = q_des - q
power       (N, nq)   W           joint mechanical power tau * v
V           (N,)      J           Lyapunov function 1/2 v^T M v + 1/2 e^T Kp e (eq. 29)
Vdot        (N,)      W           its time derivative v^T (tau - g) + e^T Kp de/dt (exact)
kinetic     (N,)      J           1/2 v^T M v (armature included)
potential   (N,)      J           gravitational potential energy
==========  ========  ==========  ===========================================================

A run with an environment (``simulate(..., environment=...)``) also has ``environment``, an
:class:`~biped_pin.sim.environment_record.EnvironmentRecord` (root motion, ground reaction per
foot, support, work); its ``kinetic`` and ``potential`` are the whole body's (root and HAT
included), and ``V``/``Vdot`` are NaN: the Lyapunov function of eq. 29 certifies the legs
alone, not the loop with contact, support or resistance (``info.notes`` says so).
"""

from __future__ import annotations

import io
import json
import math
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._files import atomic_write_bytes
from biped_pin.errors import ResultsFileError
from biped_pin.outputs.statistics import summarize
from biped_pin.outputs.summary import JointSummary, Summary
from biped_pin.sim.environment_record import EnvironmentRecord, describe_environment

__all__ = [
    "ARRAY_KEYS",
    "GaitTiming",
    "JointSummary",
    "RunInfo",
    "SimulationResult",
    "Summary",
]

ARRAY_KEYS: tuple[str, ...] = (
    "t",
    "q",
    "v",
    "a",
    "tau",
    "q_des",
    "v_des",
    "a_des",
    "error",
    "power",
    "V",
    "Vdot",
    "kinetic",
    "potential",
)


@dataclass(frozen=True)
class GaitTiming:
    """Where the gait cycles of a run lie [s]: rest -> transition -> ``cycles`` cycles of
    ``period`` from ``cycle_start`` (right heel strike) -> transition -> rest at ``t_end``.

    Recorded from the reference (a :class:`~biped_pin.gait.normative.GaitReference` knows it) so
    that the summary can tell the steady cycles from the artificial transitions. ``trial``:
    the one "cycle" is a measured trial window followed in time
    (:class:`~biped_pin.gait.trial.TrialReference`), not a repeated gait cycle.
    """

    t0: float
    cycle_start: float
    period: float
    cycles: int
    t_end: float
    trial: bool = False

    def __post_init__(self) -> None:
        ok = (
            all(math.isfinite(x) for x in (self.t0, self.cycle_start, self.period, self.t_end))
            and self.period > 0
            and not isinstance(self.cycles, bool)
            and isinstance(self.cycles, int)
            and self.cycles >= 0
            and isinstance(self.trial, bool)
            and self.t0 <= self.cycle_start
            and self.cycle_start + self.cycles * self.period <= self.t_end + 1e-9 * self.period
        )
        if not ok:
            raise ResultsFileError(
                f"gait timing {self!r} is inconsistent: need finite times t0 <= cycle_start, "
                "period > 0, an integer cycles >= 0 that end by t_end [s]"
            )

    @property
    def cycle_end(self) -> float:
        """End of the last cycle [s]."""
        return self.cycle_start + self.cycles * self.period

    def cycle(self, k: int) -> tuple[float, float]:
        """Start and end [s] of cycle ``k`` (0-based)."""
        a = self.cycle_start + k * self.period
        return a, a + self.period

    @classmethod
    def of(cls, reference: Any) -> GaitTiming | None:
        """The timing of a reference that has ``cycle_start``, ``period``, ``cycles``,
        ``t0`` and ``t_end`` (a gait reference); None for any other (a set point).
        ``trial``: the reference's ``is_trial`` (False when it has none)."""
        names = ("t0", "cycle_start", "period", "cycles", "t_end")
        if not all(hasattr(reference, n) for n in names):
            return None
        t0, cs, period, cycles, t_end = (getattr(reference, n) for n in names)
        trial = bool(getattr(reference, "is_trial", False))
        return cls(float(t0), float(cs), float(period), int(cycles), float(t_end), trial)


@dataclass(frozen=True)
class RunInfo:
    """What produced a result: model, controller, integrator, outcome.

    ``model_source`` is the absolute path the model was read from (information only: it is
    never loaded again); ``model_urdf`` (the expanded URDF text) and ``model_map`` (roles,
    feet, armature, gravity: :func:`biped_pin.model.record.model_record`) rebuild the model.
    """

    model_name: str
    model_fingerprint: str
    model_source: str
    joint_names: tuple[str, ...]
    roles: dict[str, dict[str, float | int | str]]
    controller: str
    kp: list[list[float]] | None
    kv: list[list[float]] | None
    integrator: str
    dt: float | None
    control: str
    control_period: float | None
    kernel: str = "pinocchio"
    status: str = "complete"
    message: str = ""
    saturation_counts: tuple[int, ...] = ()
    wall_time: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)
    model_urdf: str = field(default="", repr=False)
    model_map: dict[str, Any] = field(default_factory=dict, repr=False)
    gait: GaitTiming | None = None
    subject: dict[str, float] | None = None  # mass [kg], height [m] of the shipped biped
    actuator: dict[str, dict[str, float]] | None = None  # by role: Actuator.to_dict()
    environment: dict[str, Any] | None = None  # Environment.to_dict() + scenario; None: fixed
    notes: tuple[str, ...] = ()  # assumptions a reader must see (e.g. no Lyapunov certificate)

    @property
    def lyapunov_applies(self) -> bool:
        """Whether eq. 29's certificate can hold: no environment acted on the legs."""
        return self.environment is None

    def to_json(self) -> str:
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> RunInfo:
        data = json.loads(text)
        names = {f.name for f in fields(cls)}
        if not isinstance(data, dict) or not {"model_name", "joint_names"} <= set(data):
            raise ResultsFileError("results metadata lacks model_name/joint_names")
        data = {k: v for k, v in data.items() if k in names}
        data["joint_names"] = tuple(data["joint_names"])
        data["saturation_counts"] = tuple(data.get("saturation_counts", ()))
        data["notes"] = tuple(data.get("notes", ()))
        if isinstance(data.get("gait"), dict):
            data["gait"] = GaitTiming(**data["gait"])
        return cls(**data)


@dataclass(frozen=True, eq=False)
class SimulationResult:
    """Time series of a closed-loop run (see the module docstring for keys and units)."""

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    a: np.ndarray
    tau: np.ndarray
    q_des: np.ndarray
    v_des: np.ndarray
    a_des: np.ndarray
    error: np.ndarray
    power: np.ndarray
    V: np.ndarray
    Vdot: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    info: RunInfo
    environment: EnvironmentRecord | None = None

    def __post_init__(self) -> None:
        n = len(self.t)
        if self.environment is not None and len(self.environment) != n:
            raise ResultsFileError(
                f"environment record has {len(self.environment)} samples, t has {n}"
            )
        for key in ARRAY_KEYS:
            arr = np.array(getattr(self, key), dtype=float)
            if arr.shape[:1] != (n,):
                raise ResultsFileError(
                    f"result array {key!r} has {arr.shape[:1]} samples, t has {n}"
                )
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)

    @classmethod
    def _adopt(cls, info: RunInfo, arrays: dict[str, np.ndarray]) -> SimulationResult:
        """Wrap float64 arrays that nothing else references (a compiled kernel's fresh
        output) without copying them; they are made read-only, shapes are checked."""
        self = object.__new__(cls)
        n = len(arrays["t"])
        for key in ARRAY_KEYS:
            arr = arrays[key]
            if arr.dtype != np.float64 or arr.shape[:1] != (n,):
                raise ResultsFileError(
                    f"result array {key!r} is {arr.dtype} {arr.shape}; need float64 with {n} rows"
                )
            arr.setflags(write=False)
            object.__setattr__(self, key, arr)
        object.__setattr__(self, "info", info)
        object.__setattr__(self, "environment", None)
        return self

    @property
    def joint_names(self) -> tuple[str, ...]:
        return self.info.joint_names

    @property
    def duration(self) -> float:
        """Simulated time span [s]."""
        return float(self.t[-1] - self.t[0]) if len(self.t) else 0.0

    def index(self, name: str) -> int:
        """Column of a joint, by joint or role name."""
        if name in self.info.roles:
            return int(self.info.roles[name]["index"])
        if name in self.info.joint_names:
            return self.info.joint_names.index(name)
        raise ResultsFileError(
            f"{name!r} is not a joint or role of this result; joints: "
            f"{list(self.info.joint_names)}, roles: {list(self.info.roles)}"
        )

    def anatomical(self, key: str = "q") -> dict[str, np.ndarray]:
        """Anatomical angles [rad] by role of ``q`` or ``q_des`` (flexion/dorsiflexion +)."""
        x = getattr(self, key)
        return {
            role: float(r["sign"]) * (x[:, int(r["index"])] - float(r["offset"]))
            for role, r in self.info.roles.items()
        }

    def anatomical_moments(self) -> dict[str, np.ndarray]:
        """Joint moments [N m] by role as gait labs report them: extensor (ankle:
        plantarflexor) moment +, i.e. ``-sign * tau`` (the moment conjugate to the
        anatomical angle, flexion +, with its sign flipped)."""
        return {
            role: -float(r["sign"]) * self.tau[:, int(r["index"])]
            for role, r in self.info.roles.items()
        }

    def gait_events(self, threshold: float | None = None) -> dict[str, Any]:
        """Heel strikes and toe offs [s] per foot (``"right"``, ``"left"``:
        :class:`~biped_pin.inverse.events.FootEvents`) from the recorded vertical ground
        force, stance while F_z > ``threshold`` [N] (default 20 N;
        :mod:`biped_pin.sim.environment_record`). Only for a run with foot contact."""
        if self.environment is None:
            raise ResultsFileError(
                "this run has no environment, hence no ground reaction to find gait events in; "
                "simulate with environment=Environment(pelvis='treadmill')"
            )
        return self.environment.events(self.t, threshold)

    def summary(self, *, mass: float | None = None) -> Summary:
        """The actuator-sizing table: statistics over the steady gait cycles (the headline),
        the transitions from and back to rest apart, and the whole run (see
        :mod:`biped_pin.outputs.summary`). ``mass`` [kg]: the subject's, for N m/kg and W/kg columns
        (default: the one the run info records, if any)."""
        table = summarize(self, mass=mass)
        if self.info.environment is None and not self.info.notes:
            return table
        from dataclasses import replace

        notes = (*describe_environment(self.info.environment), *self.info.notes)
        return replace(table, notes=notes)

    # -- files ---------------------------------------------------------------------------

    def to_npz(self, path: str | Path, *, compress: bool = True) -> Path:
        """Write every array and the run info to ``path`` atomically (no pickle;
        :mod:`biped_pin.sim.results_file`); ``compress``: deflate the members (zlib level 6,
        about 55 ms for a 10 s run; else stored, 1.4x the size, the same content)."""
        from biped_pin.sim.results_file import FORMAT

        buf = io.BytesIO()
        arrays = {k: getattr(self, k) for k in ARRAY_KEYS}
        if self.environment is not None:
            arrays.update(self.environment.arrays())
        save = np.savez_compressed if compress else np.savez
        save(buf, format=np.array(FORMAT), info=np.array(self.info.to_json()), **arrays)
        return atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def from_npz(
        cls, path: str | Path, *, expect_fingerprint: str | None = None
    ) -> SimulationResult:
        """Read a result written by :meth:`to_npz`; never unpickles
        (:func:`biped_pin.sim.results_file.read_results` checks the file).

        With ``expect_fingerprint`` (``BipedModel.fingerprint``), a result of another model
        is rejected.
        """
        from biped_pin.sim.results_file import read_results, unreadable

        name = str(path)
        arrays, info, record = read_results(path, expect_fingerprint=expect_fingerprint)
        try:
            return cls(**arrays, info=info, environment=record)
        except ResultsFileError as exc:
            raise ResultsFileError(
                f"{name!r}: {exc}; the file is corrupt, re-run the simulation"
            ) from exc
        except (TypeError, ValueError) as exc:
            raise unreadable(name, exc) from exc

    def export(self, path: str | Path, format: str | None = None) -> Path:
        """Write the result as ``format`` (``npz``, ``sto``, ``mot``, ``mat``, ``csv``;
        default: from the suffix of ``path``), OpenSim names and signs in ``sto``/``mot``,
        anatomical signs and units in ``csv``: :mod:`biped_pin.io.export`."""
        from biped_pin.io.export import export_result

        return export_result(self, path, format)

    def to_csv(self, path: str | Path) -> Path:
        """Write the time-series CSV: ``export(path, "csv")``, the one CSV of a run
        (anatomical signs, units in the header: :func:`biped_pin.io.export.write_result_csv`).
        """
        return self.export(path, "csv")
