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
import os
import struct
import tokenize
import zipfile
import zlib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._files import atomic_write_bytes, atomic_write_text
from biped_pin.errors import ResultsFileError
from biped_pin.outputs.summary import JointSummary, Summary, summarize
from biped_pin.sim.environment_record import RECORD_KEYS, EnvironmentRecord, describe_environment

__all__ = [
    "ARRAY_KEYS",
    "MAX_RESULTS_BYTES",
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
_FORMAT = "biped_pin.sim.result/1"  # the file format tag (kept: files of every release read)


@dataclass(frozen=True)
class GaitTiming:
    """Where the gait cycles of a run lie [s]: rest -> transition -> ``cycles`` cycles of
    ``period`` from ``cycle_start`` (right heel strike) -> transition -> rest at ``t_end``.

    Recorded from the reference (a :class:`~biped_pin.gait.normative.GaitReference` knows it) so
    that
    the summary can tell the steady cycles from the artificial transitions.
    """

    t0: float
    cycle_start: float
    period: float
    cycles: int
    t_end: float

    def __post_init__(self) -> None:
        ok = (
            all(math.isfinite(x) for x in (self.t0, self.cycle_start, self.period, self.t_end))
            and self.period > 0
            and not isinstance(self.cycles, bool)
            and isinstance(self.cycles, int)
            and self.cycles >= 0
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
        ``t0`` and ``t_end`` (a gait reference); None for any other (a set point)."""
        names = ("t0", "cycle_start", "period", "cycles", "t_end")
        if not all(hasattr(reference, n) for n in names):
            return None
        t0, cs, period, cycles, t_end = (getattr(reference, n) for n in names)
        return cls(float(t0), float(cs), float(period), int(cycles), float(t_end))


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

    def to_npz(self, path: str | Path) -> Path:
        """Write every array and the run info to ``path`` atomically (no pickle)."""
        buf = io.BytesIO()
        arrays = {k: getattr(self, k) for k in ARRAY_KEYS}
        if self.environment is not None:
            arrays.update(self.environment.arrays())
        np.savez_compressed(
            buf, format=np.array(_FORMAT), info=np.array(self.info.to_json()), **arrays
        )
        return atomic_write_bytes(path, buf.getvalue())

    @classmethod
    def from_npz(
        cls, path: str | Path, *, expect_fingerprint: str | None = None
    ) -> SimulationResult:
        """Read a result written by :meth:`to_npz`; never unpickles.

        With ``expect_fingerprint`` (``BipedModel.fingerprint``), a result of another model
        is rejected.
        """
        path = Path(path)
        try:
            exists = path.is_file()
        except OSError as exc:  # a name too long for the file system
            raise ResultsFileError(
                f"results file path {str(path)[:60]!r}... cannot be looked up ({exc.strerror}); "
                "give a shorter path"
            ) from exc
        if not exists:
            raise ResultsFileError(
                f"results file {str(path)!r} does not exist; give the results.npz of a run"
            )
        name = str(path)
        try:
            # our own handle: np.load leaks the one it opens when the zip is bad
            with open(path, "rb") as fh:
                _check_members(fh, name)
                fh.seek(0)
                with np.load(fh, allow_pickle=False) as npz:
                    if str(npz["format"]) != _FORMAT:
                        raise ResultsFileError(
                            f"{name!r} has format {str(npz['format'])!r}, expected "
                            f"{_FORMAT!r}; it is not a biped_pin results file"
                        )
                    info_text = str(npz["info"])
                    arrays = {k: npz[k] for k in ARRAY_KEYS}
                    env_arrays = {
                        f"env_{k}": npz[f"env_{k}"] for k in RECORD_KEYS if f"env_{k}" in npz
                    }
            info = RunInfo.from_json(info_text)
            record = None
            if info.environment is not None:
                record = EnvironmentRecord.from_arrays(info.environment["record"], env_arrays)
        except ResultsFileError as exc:
            if name in str(exc):
                raise
            raise ResultsFileError(f"{name!r}: {exc}; re-run the simulation") from exc
        except ValueError as exc:
            if "pickle" not in str(exc):
                raise _unreadable(name, exc) from exc
            raise ResultsFileError(
                f"{name!r} holds pickled Python objects (or is no npz file at all); biped_pin "
                "never unpickles (allow_pickle=False) and writes none, so it is not a results "
                "file of biped_pin: re-run the simulation"
            ) from exc
        except (
            OSError,
            KeyError,
            EOFError,
            zipfile.BadZipFile,
            zlib.error,
            json.JSONDecodeError,
            TypeError,
            OverflowError,
            struct.error,
            # zipfile: unsupported compression, flag bits 5/6, version (NotImplementedError),
            # an encrypted member (RuntimeError "password required")
            RuntimeError,
            # numpy filters each member's .npy header with tokenize: a damaged header
            tokenize.TokenError,
        ) as exc:
            raise _unreadable(name, exc) from exc
        if expect_fingerprint is not None and info.model_fingerprint != expect_fingerprint:
            raise ResultsFileError(
                f"{name!r} comes from model {info.model_name!r} "
                f"(fingerprint {info.model_fingerprint}), not the loaded one "
                f"({expect_fingerprint}); load the model it was made with"
            )
        nq = len(info.joint_names)
        for key, arr in arrays.items():
            ok = arr.ndim == 1 if key in _SCALAR_KEYS else arr.shape[1:] == (nq,)
            if not ok or arr.dtype.kind not in "fiu":
                expected = "(N,)" if key in _SCALAR_KEYS else f"(N, {nq})"
                raise ResultsFileError(
                    f"{name!r}: array {key!r} has shape {arr.shape} and dtype {arr.dtype}; "
                    f"expected {expected} floats for joints {list(info.joint_names)}: the file "
                    "is corrupt, re-run the simulation"
                )
        _check_time(arrays["t"], name)
        try:
            return cls(**arrays, info=info, environment=record)
        except ResultsFileError as exc:
            raise ResultsFileError(
                f"{name!r}: {exc}; the file is corrupt, re-run the simulation"
            ) from exc
        except (TypeError, ValueError) as exc:
            raise _unreadable(name, exc) from exc

    def export(self, path: str | Path, format: str | None = None) -> Path:
        """Write the result as ``format`` (``npz``, ``sto``, ``mot``, ``mat``, ``csv``;
        default: from the suffix of ``path``), OpenSim names and signs in ``sto``/``mot``,
        anatomical signs and units in ``csv``: :mod:`biped_pin.io.export`."""
        from biped_pin.io.export import export_result

        return export_result(self, path, format)

    def to_csv(self, path: str | Path) -> Path:
        """Write the time series as CSV: one row per sample, columns ``<key>:<joint>``."""
        cols, data = ["t"], [self.t[:, None]]
        for key in ("q", "v", "a", "tau", "q_des", "v_des", "error", "power"):
            cols += [f"{key}:{j}" for j in self.joint_names]
            data.append(getattr(self, key))
        for key in ("V", "Vdot", "kinetic", "potential"):
            cols.append(key)
            data.append(getattr(self, key)[:, None])
        if self.environment is not None:
            env_cols, env_data = self.environment.csv_columns()
            cols += env_cols
            data += env_data
        table = np.hstack(data)
        buf = io.StringIO()
        buf.write(",".join(cols) + "\n")
        np.savetxt(buf, table, delimiter=",", fmt="%.10g")
        return atomic_write_text(path, buf.getvalue())


_SCALAR_KEYS = frozenset({"t", "V", "Vdot", "kinetic", "potential"})
MAX_RESULTS_BYTES = 8 * 2**30
"""Uncompressed size of a results file at most [bytes]: the simulation records at most 1e7
samples (``simulation.MAX_SAMPLES``), 4.7 GB for six joints; and at most half the memory
available when it is read."""


def _memory_limit() -> int:
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover (not POSIX)
        return MAX_RESULTS_BYTES
    return int(min(MAX_RESULTS_BYTES, available // 2))


def _check_members(fh: Any, name: str) -> None:
    """From the zip directory and the arrays' .npy headers, before inflating anything:
    the total uncompressed size fits in memory and every array has t's number of rows
    (no zip at all is left to ``np.load``, which names what it is)."""
    if not zipfile.is_zipfile(fh):
        return
    fh.seek(0)
    with zipfile.ZipFile(fh) as zf:
        members = {i.filename: i for i in zf.infolist()}
        total = sum(i.file_size for i in members.values())
        limit = _memory_limit()
        if total > limit:
            raise ResultsFileError(
                f"{name!r} would inflate to {total / 1e9:.3g} GB (sizes in its zip directory), "
                f"more than the {limit / 1e9:.3g} GB allowed (half the free memory, at most "
                f"{MAX_RESULTS_BYTES / 2**30:g} GiB); it is not a results file biped_pin wrote"
            )
        rows: dict[str, int] = {}
        sizes: dict[str, int] = {}
        for key in ARRAY_KEYS:
            member = members.get(f"{key}.npy")
            if member is None:
                continue  # reported when the arrays are read
            with zf.open(member) as npy:
                version = np.lib.format.read_magic(npy)
                if version == (1, 0):
                    shape = np.lib.format.read_array_header_1_0(npy)[0]
                else:
                    shape = np.lib.format.read_array_header_2_0(npy)[0]
            rows[key] = int(shape[0]) if shape else -1
            sizes[key] = member.file_size
    n = rows.get("t")
    # small odd arrays are read and reported with their dtype; big ones are never inflated
    odd = {k: r for k, r in rows.items() if r != n and sizes[k] > 2**20}
    if n is not None and odd:
        raise ResultsFileError(
            f"{name!r}: arrays {sorted(odd)} declare {sorted(set(odd.values()))} rows, t has "
            f"{n} samples: the file is corrupt, re-run the simulation"
        )


def _check_time(t: np.ndarray, name: str) -> None:
    """Sample times must be finite and strictly increasing."""
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ResultsFileError(
            f"{name!r}: sample time t[{bad[0]}] = {t[bad[0]]} is not finite: the file is "
            "corrupt, re-run the simulation"
        )
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise ResultsFileError(
            f"{name!r}: time runs backwards (or stands still) at sample {i}: t[{i}] = "
            f"{t[i]:.6g} s after t[{i - 1}] = {t[i - 1]:.6g} s; sample times must increase: "
            "the file is corrupt, re-run the simulation"
        )


def _unreadable(name: str, exc: BaseException) -> ResultsFileError:
    return ResultsFileError(
        f"{name!r} is not a readable biped_pin results file (corrupt or truncated: {exc}); "
        "re-run the simulation"
    )
