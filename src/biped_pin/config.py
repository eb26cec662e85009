"""Run configuration: the TOML schema of ``biped-pin simulate --config run.toml``.

Every table and key is optional; unknown keys and bad values are errors naming the key::

    [model]                 # the shipped biped by default
    robot = "biped"         # a name of biped_pin.list_robots(), or:
    urdf = "my.urdf"        # a .urdf/.xacro path (with joint_map for third-party joints)
    joint_map = "map.toml"  # relative paths: relative to the TOML file that names them
    armature = 0.0          # [kg m^2], scalar or table by role (not with [actuator])

    [subject]               # the shipped biped scaled to a subject (Winter 2009 fractions)
    mass = 75.0             # [kg], 20..200
    height = 1.75           # [m], 1.0..2.2

    [actuator]              # a motor behind a gear at every joint: armature = J N^2
    gear_ratio = 100.0      # N [-]
    rotor_inertia = 5e-6    # J [kg m^2]
    efficiency = 1.0        # gear efficiency (0, 1]
    torque_limit = 1.0      # optional, motor side [N m]
    speed_limit = 600.0     # optional, motor side [rad/s]

    [gait]
    source = "opensim"      # opensim | schwartz2008 | winter2009
    period = 1.1            # [s] per gait cycle; "file": a time-based gait file's own
    cycles = 3
    waypoints = 4.0         # step [% of cycle], "events", or a list of percentages
    phase_shift = 0.5       # left leg behind the right, fraction of a cycle
    transition_time = 1.1   # [s] rest <-> gait; default one period (a trial file: 0.3)
    file = "patient.mot"    # a user's gait instead of source: CSV or OpenSim .mot/.sto
    file_mode = "cycle"     # cycle (one mean cycle, periodic) | trial (followed in time)
    heel_strikes = [0.62, 1.85]  # [s] right heel strikes cutting a trial into cycles

    [output]
    formats = ["sto", "mat", "csv"]  # files besides results.npz: npz | sto | mot | mat | csv

    [controller]
    kind = "pd-gravity"     # pd-gravity | pd | computed-torque
    kp = 1600.0             # [N m/rad]: scalar, list (model joint order) or table by role
    kv = 80.0               # [N m s/rad]; default (kp, kv unset): per-joint gains from
    bandwidth = 50.0        # [rad/s] the closed-loop natural frequency and
    damping = 1.0           # [-] damping ratio: Kp = I w^2, Kv = 2 zeta w I (I: M_ii at rest)
    feedforward = "none"    # none | stance (adds -J^T F of the ground reaction; contact runs)
                            # | stance+inertial (+ the swing leg's M a_ref + C v_ref)
    stance_lag = 0.0        # [s] the stance feedforward builds up as a first-order lag from
                            # each stance onset (0: at once; walking: 0.05, electromech. delay)

    [simulation]
    dt = 0.001              # [s]; default 1 ms, 0.5 ms with foot contact
    integrator = "rk4"      # rk4 | rk45 | dop853
    control = "continuous"  # continuous | zoh
    control_period = 0.001  # [s], zoh only
    saturate = false
    record_every = 1
    rtol = 1e-8
    atol = 1e-10
    kernel = "auto"         # auto | pinocchio | compiled | compiled-tree

    [environment]           # none by default: the paper's fixed pelvis, legs in the air
    pelvis = "treadmill"    # fixed | treadmill | planar (biped_pin.environment_config)
    support = 0.3           # body-weight support [fraction of body weight]
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from biped_pin._checks import finite, is_finite, non_negative, positive
from biped_pin._toml import read_toml
from biped_pin.choices import (
    CONTROL_MODES,
    CONTROLLERS,
    EXPORT_FORMATS,
    FEEDFORWARDS,
    GAIT_FILE_MODES,
    INTEGRATORS,
    KERNELS,
    PERIOD_WORDS,
    check_choice,
)
from biped_pin.config_tables import (
    ActuatorConfig,
    ControllerConfig,
    GaitConfig,
    ModelConfig,
    OutputConfig,
    SimulationConfig,
    SubjectConfig,
    plain_value,
)
from biped_pin.control.gains import bandwidth_gains
from biped_pin.environment_config import ENVIRONMENT_TYPES, EnvironmentConfig
from biped_pin.errors import ConfigError

__all__ = [
    "MODEL_PATH_KEYS",
    "RunConfig",
    "bandwidth_gains",
    "load_config",
    "resolve_model_paths",
    "resolve_path",
]


@dataclass(frozen=True)
class RunConfig:
    """A whole run: model, subject, actuator, gait, controller, simulation, environment."""

    model: ModelConfig = field(default_factory=ModelConfig)
    subject: SubjectConfig = field(default_factory=SubjectConfig)
    actuator: ActuatorConfig = field(default_factory=ActuatorConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    simulation: SimulationConfig = field(default_factory=SimulationConfig)
    environment: EnvironmentConfig = field(default_factory=EnvironmentConfig)
    output: OutputConfig = field(default_factory=OutputConfig)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, source: str = "config") -> RunConfig:
        """Validate a parsed TOML table; raise ConfigError naming the bad key."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"{source}: expected a table, got {type(data).__name__}")
        sections = {f.name: f.type for f in fields(cls)}
        unknown = set(data) - set(sections)
        if unknown:
            raise ConfigError(
                f"{source}: unknown table(s) {sorted(unknown)}; valid tables are {sorted(sections)}"
            )
        built = {}
        for name, section_cls in _SECTIONS.items():
            built[name] = _section(section_cls, data.get(name, {}), f"{source}: [{name}]")
        config = cls(**built)
        try:
            config.validate()
        except ConfigError as exc:  # name the file (or sweep axis) as the key errors do
            if source == "overrides":
                raise
            raise ConfigError(f"{source}: {exc}") from exc
        return config

    def with_overrides(self, **sections: Mapping[str, Any]) -> RunConfig:
        """A copy with keys replaced, e.g. ``with_overrides(controller={"kp": 900.0})``."""
        data = self.to_dict()
        data.setdefault("environment", {})
        for name, values in sections.items():
            if name not in data:
                raise ConfigError(f"unknown table {name!r}; valid tables are {sorted(data)}")
            data[name] = {**data[name], **{k: v for k, v in values.items() if v is not None}}
        return RunConfig.from_dict(data, source="overrides")

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain data (JSON/TOML-able); ``None`` values dropped, and the ``environment``
        table when it is the default (so a run's digest is the one it had before the table
        existed)."""
        out: dict[str, dict[str, Any]] = {}
        for name in _SECTIONS:
            if name == "environment" and not self.environment.active:
                continue
            raw = asdict(getattr(self, name))
            out[name] = {k: plain_value(v) for k, v in raw.items() if v is not None}
        return out

    def model_tables(self) -> dict[str, dict[str, Any]]:
        """The tables that make the model (model, subject, actuator): a cache key."""
        data = self.to_dict()
        return {k: data[k] for k in ("model", "subject", "actuator")}

    def digest(self) -> str:
        """A stable hash of the configuration (keys sorted): the identity of a run (the
        ``[output]`` files are not part of it)."""
        data = {k: v for k, v in self.to_dict().items() if k != "output"}
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def validate(self) -> None:
        """Check value ranges and names (gains are checked against the model at bind time)."""
        sim, gait, ctl = self.simulation, self.gait, self.controller
        check_choice("[controller] kind", ctl.kind, CONTROLLERS)
        check_choice("[simulation] integrator", sim.integrator, INTEGRATORS)
        check_choice("[simulation] control", sim.control, CONTROL_MODES)
        check_choice("[simulation] kernel", sim.kernel, KERNELS)
        for key in ("rtol", "atol"):
            positive(f"[simulation] {key}", getattr(sim, key))
        if sim.dt is not None:
            positive("[simulation] dt", sim.dt)
        if ctl.feedforward is not None:
            check_choice("[controller] feedforward", ctl.feedforward, FEEDFORWARDS)
        non_negative("[controller] stance_lag", ctl.stance_lag)
        if sim.control_period is not None:
            positive("[simulation] control_period", sim.control_period)
        if sim.record_every < 1:
            raise ConfigError(f"[simulation] record_every = {sim.record_every} must be >= 1")
        if isinstance(gait.period, str):
            if gait.period not in PERIOD_WORDS or gait.file is None:
                raise ConfigError(
                    f'[gait] period = {gait.period!r}: give a number [s], or "file" together '
                    "with [gait] file (its measured cycle)"
                )
        else:
            positive("[gait] period", gait.period)
        if gait.transition_time is not None:
            positive("[gait] transition_time", gait.transition_time)
        if gait.cycles < 1:
            raise ConfigError(f"[gait] cycles = {gait.cycles} must be >= 1")
        if not 0.0 <= gait.phase_shift < 1.0:
            raise ConfigError(f"[gait] phase_shift = {gait.phase_shift} must be in [0, 1)")
        check_choice("[gait] file_mode", gait.file_mode, GAIT_FILE_MODES)
        if gait.heel_strikes is not None:
            for x in gait.heel_strikes:
                finite("[gait] heel_strikes", x)
        for fmt in self.output.formats or ():
            check_choice("[output] formats", fmt, EXPORT_FORMATS)
        for key in ("kp", "kv"):
            if getattr(ctl, key) is not None:
                _check_gain(f"[controller] {key}", getattr(ctl, key))
        positive("[controller] bandwidth", ctl.bandwidth)
        positive("[controller] damping", ctl.damping)
        m = self.model
        if m.robot is not None and (m.urdf is not None or m.joint_map is not None):
            raise ConfigError("[model] give either robot or urdf/joint_map, not both")
        for name, section in (("subject", self.subject), ("actuator", self.actuator)):
            try:
                section.build()
            except ConfigError as exc:
                raise ConfigError(f"[{name}] {exc}") from exc
        shipped = m.robot in (None, "biped") and m.urdf is None and m.joint_map is None
        if self.subject.build() is not None and not shipped:
            raise ConfigError(
                "[subject] scales only the shipped biped; drop [subject] or the [model] "
                "robot/urdf/joint_map"
            )
        if self.actuator.build() is not None and m.armature is not None:
            raise ConfigError(
                "give either [model] armature or an [actuator] (armature = J N^2), not both"
            )
        self.environment.validate()


_SECTIONS: dict[str, type] = {
    "model": ModelConfig,
    "subject": SubjectConfig,
    "actuator": ActuatorConfig,
    "gait": GaitConfig,
    "controller": ControllerConfig,
    "simulation": SimulationConfig,
    "environment": EnvironmentConfig,
    "output": OutputConfig,
}

_TYPES: dict[str, tuple[type, ...]] = {
    "robot": (str,),
    "urdf": (str,),
    "joint_map": (str,),
    "armature": (float, int, dict),
    "mass": (float, int),
    "height": (float, int),
    "gear_ratio": (float, int),
    "rotor_inertia": (float, int),
    "efficiency": (float, int),
    "torque_limit": (float, int),
    "speed_limit": (float, int),
    "bandwidth": (float, int),
    "damping": (float, int),
    "feedforward": (str,),
    "stance_lag": (float, int),
    "source": (str,),
    "period": (float, int, str),
    "cycles": (int,),
    "waypoints": (float, int, str, list, tuple),
    "phase_shift": (float, int),
    "transition_time": (float, int),
    "kind": (str,),
    "kp": (float, int, list, tuple, dict),
    "kv": (float, int, list, tuple, dict),
    "dt": (float, int),
    "integrator": (str,),
    "control": (str,),
    "control_period": (float, int),
    "saturate": (bool,),
    "record_every": (int,),
    "rtol": (float, int),
    "atol": (float, int),
    "kernel": (str,),
    **ENVIRONMENT_TYPES,
    "file": (str,),
    "file_mode": (str,),
    "heel_strikes": (list, tuple),
    "formats": (list, tuple),
}


def _section(cls: type, data: Any, where: str) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(f"{where} must be a table, got {data!r}")
    names = [f.name for f in fields(cls)]
    unknown = set(data) - set(names)
    if unknown:
        raise ConfigError(f"{where}: unknown key(s) {sorted(unknown)}; valid keys are {names}")
    values = {}
    for key, value in data.items():
        allowed = _TYPES[key]
        if isinstance(value, bool) and bool not in allowed:
            raise ConfigError(f"{where} {key} = {value!r} has the wrong type (a boolean)")
        if not isinstance(value, allowed):
            names_ = "/".join(t.__name__ for t in allowed)
            raise ConfigError(f"{where} {key} = {value!r} must be {names_}")
        if isinstance(value, float) and not math.isfinite(value):
            raise ConfigError(f"{where} {key} = {value!r} must be finite")
        if isinstance(value, int) and float in allowed and not is_finite(int(value)):
            digits = len(str(abs(value)))
            raise ConfigError(
                f"{where} {key} is an integer of {digits} digits, too large for a float; "
                "give a finite number"
            )
        if isinstance(value, list):
            value = tuple(value)
        values[key] = value
    return replace(cls(), **values)


def _check_gain(name: str, gain: Any) -> None:
    flat: list[Any] = []

    def walk(x: Any) -> None:
        if isinstance(x, Mapping):
            for v in x.values():
                walk(v)
        elif isinstance(x, list | tuple):
            for v in x:
                walk(v)
        else:
            flat.append(x)

    walk(gain)
    for x in flat:
        if not isinstance(x, int | float) or not is_finite(x):
            raise ConfigError(f"{name} holds {x!r}; gains must be finite numbers")
    if not isinstance(gain, Mapping | list | tuple) and gain <= 0:
        raise ConfigError(f"{name} = {gain!r} must be > 0 (positive definite)")


MODEL_PATH_KEYS: tuple[str, ...] = ("urdf", "joint_map")
"""The keys of ``[model]`` that hold file paths."""


def resolve_path(text: str, base_dir: str | Path) -> str:
    """``text`` as an absolute path; a relative one is taken relative to ``base_dir``."""
    p = Path(text)
    return str(p if p.is_absolute() else (Path(base_dir) / p).resolve())


def resolve_model_paths(table: Mapping[str, Any], base_dir: str | Path) -> dict[str, Any]:
    """A copy of a run table whose ``[model]`` paths and ``[gait] file`` are absolute,
    relative ones taken relative to ``base_dir`` (the folder of the file that names them)."""
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in table.items()}
    model = out.get("model")
    if isinstance(model, dict):
        for key in MODEL_PATH_KEYS:
            if isinstance(model.get(key), str):
                model[key] = resolve_path(model[key], base_dir)
    gait = out.get("gait")
    if isinstance(gait, dict) and isinstance(gait.get("file"), str):
        gait["file"] = resolve_path(gait["file"], base_dir)
    return out


def load_config(path: str | Path | None) -> RunConfig:
    """Read a run TOML file (``None``: all defaults); relative ``[model]`` paths and
    ``[gait] file`` are relative to the file's folder and stored absolute."""
    if path is None:
        return RunConfig()
    data = read_toml(
        path,
        error=ConfigError,
        what="config file",
        missing="give the path of a run TOML (example: examples/run.toml)",
        hint=" (see docs/configuration.md)",
    )
    data = resolve_model_paths(data, Path(path).absolute().parent)
    return RunConfig.from_dict(data, source=str(path))
