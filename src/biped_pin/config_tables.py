"""The tables of a run TOML (:mod:`biped_pin.config`): model, subject, actuator, gait,
controller, simulation and output, each a frozen dataclass of its keys and defaults."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import Any

from biped_pin.control.gains import DEFAULT_BANDWIDTH, DEFAULT_DAMPING, bandwidth_gains
from biped_pin.errors import ConfigError
from biped_pin.model.actuator import Actuator
from biped_pin.model.subject import Subject

__all__ = [
    "ActuatorConfig",
    "ControllerConfig",
    "Gain",
    "GaitConfig",
    "ModelConfig",
    "OutputConfig",
    "SimulationConfig",
    "SubjectConfig",
    "plain_value",
]

Gain = float | tuple[float, ...] | Mapping[str, float]


@dataclass(frozen=True)
class ModelConfig:
    """Which robot: a shipped name, or a URDF/xacro path with an optional joint map."""

    robot: str | None = None
    urdf: str | None = None
    joint_map: str | None = None
    armature: float | Mapping[str, float] | None = None


@dataclass(frozen=True)
class SubjectConfig:
    """Body ``mass`` [kg] and ``height`` [m] the shipped biped is scaled to (unset: shipped)."""

    mass: float | None = None
    height: float | None = None

    def build(self) -> Subject | None:
        """The :class:`~biped_pin.model.subject.Subject`, ``None`` when neither key is set."""
        if self.mass is None and self.height is None:
            return None
        shipped = Subject.shipped()
        return Subject(
            mass=shipped.mass if self.mass is None else self.mass,
            height=shipped.height if self.height is None else self.height,
        )


@dataclass(frozen=True)
class ActuatorConfig:
    """The actuator behind every joint (:class:`~biped_pin.model.actuator.Actuator`; unset:
    none)."""

    gear_ratio: float | None = None
    rotor_inertia: float | None = None
    efficiency: float | None = None
    torque_limit: float | None = None
    speed_limit: float | None = None

    def build(self) -> Actuator | None:
        """The actuator, ``None`` when no key is set (gear_ratio, rotor_inertia required)."""
        given = {k: v for k, v in asdict(self).items() if v is not None}
        return Actuator.from_dict(given, where="[actuator]") if given else None


@dataclass(frozen=True)
class GaitConfig:
    """The gait reference (see :func:`biped_pin.gait.normative.gait_reference`)."""

    source: str = "opensim"
    period: float | str = 1.1
    """[s] per cycle; ``"file"``: the mean measured cycle of a time-based gait ``file``."""
    cycles: int = 3
    waypoints: float | str | tuple[float, ...] = 4.0
    phase_shift: float = 0.5
    transition_time: float | None = None
    """[s] of each rest <-> gait transition; ``None``: one period (as gait_reference), for a
    trial file :data:`biped_pin.gait.trial.TRIAL_TRANSITION_TIME`."""
    file: str | None = None
    """A user's gait file (``docs/gait.md``, section 7) used instead of ``source``."""
    file_mode: str = "cycle"
    """``cycle``: the file's (mean) cycle, repeated ``cycles`` times; ``trial``: the file
    followed in time (:mod:`biped_pin.gait.files`)."""
    heel_strikes: tuple[float, ...] | None = None
    """Right heel strikes [s] cutting a time file into cycles (else its header's, or the
    file is one cycle)."""

    @property
    def duration(self) -> float:
        """The run's length [s]: rest -> transition -> ``cycles`` periods -> transition
        (a gait file: known once it is read, :attr:`GaitReference.duration`)."""
        if isinstance(self.period, str):
            raise ConfigError(
                f"[gait] period = {self.period!r}: the run's length is known once the gait "
                "file is read; give the period in s"
            )
        ramp = self.period if self.transition_time is None else self.transition_time
        return 2.0 * ramp + self.cycles * self.period


@dataclass(frozen=True)
class ControllerConfig:
    """Controller kind and gains: Kp [N m/rad], Kv [N m s/rad]; an unset gain comes from the
    closed-loop ``bandwidth`` [rad/s] and ``damping`` [-] (:func:`bandwidth_gains`)."""

    kind: str = "pd-gravity"
    kp: Gain | None = None
    kv: Gain | None = None
    bandwidth: float = DEFAULT_BANDWIDTH
    damping: float = DEFAULT_DAMPING
    feedforward: str | None = None
    """``"none"`` (None: the default), ``"stance"``: the law adds the stance loads -J^T F of
    the measured ground reaction (:func:`biped_pin.control.laws.stance_feedforward`), or
    ``"stance+inertial"``: also the swing leg's inertial feedforward
    (:mod:`biped_pin.control.feedforward`)."""
    stance_lag: float = 0.0
    """[s] time constant of the first-order lag by which the stance feedforward builds up from
    each stance onset (0: at once; :class:`biped_pin.control.laws.GainLaw`)."""

    def gains(self, bm: Any) -> tuple[Any, Any]:
        """(Kp, Kv) for model ``bm``: the given values, the unset ones by bandwidth."""
        kp_bw, kv_bw = bandwidth_gains(bm, self.bandwidth, self.damping)
        kp = kp_bw if self.kp is None else plain_value(self.kp)
        kv = kv_bw if self.kv is None else plain_value(self.kv)
        return kp, kv


@dataclass(frozen=True)
class SimulationConfig:
    """Integrator settings (see :func:`biped_pin.simulate`); ``dt`` [s] None: simulate's
    default, 1 ms, or 0.5 ms for a run with foot contact."""

    dt: float | None = None
    integrator: str = "rk4"
    control: str = "continuous"
    control_period: float | None = None
    saturate: bool = False
    record_every: int = 1
    rtol: float = 1e-8
    atol: float = 1e-10
    kernel: str = "auto"


@dataclass(frozen=True)
class OutputConfig:
    """Files ``biped-pin simulate`` writes besides the summary, figures and report:
    ``formats`` from :data:`biped_pin.choices.EXPORT_FORMATS` (``None``: ``npz`` only, as
    before; ``npz`` is always written, the report and ``animate`` read it)."""

    formats: tuple[str, ...] | None = None

    def resolved(self) -> tuple[str, ...]:
        """The formats to write, ``npz`` first, each once."""
        given = tuple(self.formats or ())
        return ("npz", *(f for f in dict.fromkeys(given) if f != "npz"))


def plain_value(value: Any) -> Any:
    """``value`` with its tuples as lists, recursively (as TOML and JSON write them)."""
    if isinstance(value, tuple):
        return [plain_value(v) for v in value]
    if isinstance(value, Mapping):
        return {k: plain_value(v) for k, v in value.items()}
    return value
