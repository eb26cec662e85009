"""The app's form: which config keys it shows, their defaults, and the run they describe.

The form is a table of :class:`Field` rows, each naming a ``[table] key`` of
:class:`~biped_pin.config.RunConfig`. Defaults come from ``RunConfig()`` (one source of
truth), values go back through :meth:`RunConfig.with_overrides`, so the config's own checks
judge them and name the bad key. A row whose table or key the config does not have (yet) is
left out, so a new config table becomes widgets by adding its rows to :data:`FIELDS`.

This module needs no GUI library: :mod:`biped_pin.app.ui` turns the rows into widgets.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields, replace
from typing import Any

from biped_pin.app.choices import choice_lists
from biped_pin.config import RunConfig
from biped_pin.errors import ConfigError

__all__ = [
    "DURATION",
    "FIELDS",
    "URDF_CHOICE",
    "Field",
    "FormValues",
    "available_fields",
    "default_values",
    "field_choices",
    "form_config",
]

URDF_CHOICE = "URDF file"
"""The robot drop-down's last entry: use the URDF / joint-map paths typed below it."""


@dataclass(frozen=True)
class Field:
    """One widget: ``[table] key`` of the run config, its label (unit in brackets) and
    kind: ``"choice"`` (a list of :func:`~biped_pin.app.choices.choice_lists`, by ``key``),
    ``"float"``, ``"int"``, ``"text"``, ``"numbers"`` (a comma list typed as text),
    ``"number_or_choice"`` (a number or one word of the ``key``'s choice list, typed as
    text) or ``"bool"``; ``step`` of a number input."""

    table: str
    key: str
    label: str
    kind: str
    step: float | None = None

    @property
    def name(self) -> str:
        """``table.key``: the widget's name in the form and in the page."""
        return f"{self.table}.{self.key}"


FIELDS: tuple[Field, ...] = (
    Field("model", "robot", "robot", "choice"),
    Field("model", "urdf", "URDF / xacro path (robot: URDF file)", "text"),
    Field("model", "joint_map", "joint map TOML (third-party URDF)", "text"),
    Field("subject", "mass", "subject mass [kg] (empty: the shipped subject)", "float", 1.0),
    Field("subject", "height", "subject height [m] (empty: the shipped subject)", "float", 0.01),
    Field("actuator", "gear_ratio", "gear ratio N [-] (empty: no actuator)", "float", 10.0),
    Field("actuator", "rotor_inertia", "rotor inertia J [kg m^2]", "float", 1e-6),
    Field("actuator", "efficiency", "gear efficiency [-] (empty: 1)", "float", 0.05),
    Field("actuator", "torque_limit", "motor torque limit [N m] (empty: none)", "float", 0.1),
    Field("actuator", "speed_limit", "motor speed limit [rad/s] (empty: none)", "float", 10.0),
    Field("gait", "source", "gait source", "choice"),
    Field(
        "gait",
        "period",
        "gait period [s], or file: a time-based gait file's measured cycle",
        "number_or_choice",
    ),
    Field("gait", "cycles", "gait cycles", "int", 1),
    Field(
        "gait", "transition_time", "rest <-> gait transition [s] (empty: one period)", "float", 0.1
    ),
    Field("gait", "file", "gait file: CSV or OpenSim .mot/.sto path (empty: the source)", "text"),
    Field("gait", "file_mode", "gait file: cycle (repeated) or trial (in time)", "choice"),
    Field("gait", "heel_strikes", "gait file: right heel strikes [s], comma list", "numbers"),
    Field("controller", "kind", "controller", "choice"),
    Field(
        "controller",
        "feedforward",
        "feedforward: none, stance (ground loads) or stance+inertial (+ swing M a + C v)",
        "choice",
    ),
    Field(
        "controller",
        "stance_lag",
        "stance feedforward build-up time constant [s] (0: at once)",
        "float",
        0.01,
    ),
    Field("controller", "kp", "Kp [N m/rad] (empty: from the bandwidth)", "float", 50.0),
    Field("controller", "kv", "Kv [N m s/rad] (empty: from the bandwidth)", "float", 5.0),
    Field("controller", "bandwidth", "closed-loop bandwidth [rad/s]", "float", 5.0),
    Field("controller", "damping", "damping ratio [-]", "float", 0.1),
    Field("simulation", "integrator", "integrator", "choice"),
    Field("simulation", "dt", "step dt [s]", "float", 1e-4),
    Field("simulation", "control", "control: continuous or zoh (sampled, held)", "choice"),
    Field("simulation", "control_period", "zoh control period [s] (empty: dt)", "float", 1e-3),
    Field("simulation", "kernel", "kernel", "choice"),
    Field("simulation", "saturate", "clip torques at the URDF effort limits", "bool"),
    Field("environment", "pelvis", "pelvis: fixed (the paper), treadmill or planar", "choice"),
    Field("environment", "support", "body-weight support [fraction of body weight]", "float", 0.05),
    Field("environment", "belt_speed", "belt speed [m/s] (empty: stride / period)", "float", 0.05),
    Field("environment", "passive", "passive joint moments (Riener & Edrich 1999)", "bool"),
    Field("environment", "friction_viscous", "joint viscous friction [N m s/rad]", "float", 0.1),
    Field(
        "environment", "spasticity_gain", "spasticity gain [N m s/rad] (empty: none)", "float", 0.1
    ),
    Field("environment", "spasticity_threshold", "spasticity threshold [rad/s]", "float", 0.1),
)
"""Every widget of the form, in page order (rows for tables the config lacks are skipped)."""

DURATION = Field("run", "duration", "simulation time [s] (empty: the whole gait)", "float", 0.1)
"""The simulation time: not a config key (a run lasts its reference by default)."""

FormValues = Mapping[str, Any]


def available_fields(config: RunConfig | None = None) -> tuple[Field, ...]:
    """The rows of :data:`FIELDS` whose ``[table] key`` the run config has, less the number
    rows that ``config`` sets to a list or table (gains per joint): those keep its value."""
    data = _tables(config or RunConfig())

    def shown(f: Field) -> bool:
        if f.key not in data.get(f.table, ()):
            return False
        value = data[f.table][f.key]
        number = isinstance(value, int | float) and not isinstance(value, bool)
        return f.kind not in ("float", "int") or value is None or number

    return tuple(f for f in FIELDS if shown(f))


def field_choices(field: Field) -> tuple[str, ...]:
    """The entries of a ``"choice"`` field's drop-down (the robot's end with
    :data:`URDF_CHOICE`)."""
    entries = choice_lists()[field.key]
    return (*entries, URDF_CHOICE) if field.name == "model.robot" else entries


def default_values(config: RunConfig | None = None) -> dict[str, Any]:
    """The form's values for ``config`` (default ``RunConfig()``), by :attr:`Field.name`;
    plus ``run.duration`` = None (the whole gait)."""
    config = config or RunConfig()
    data = _tables(config)
    values: dict[str, Any] = {}
    for f in available_fields(config):
        value = data[f.table][f.key]
        if f.name == "model.robot":
            value = value or (URDF_CHOICE if config.model.urdf else "biped")
        elif f.kind == "text":
            value = value or ""
        elif f.kind == "numbers":
            value = ", ".join(f"{x:g}" for x in value) if value else ""
        elif f.kind == "number_or_choice":
            value = "" if value is None else value if isinstance(value, str) else f"{value:g}"
        values[f.name] = value
    values[DURATION.name] = None
    return values


def form_config(
    values: FormValues, base: RunConfig | None = None
) -> tuple[RunConfig, float | None]:
    """The run the form describes: a config (``base`` with the form's values) and the
    simulation time [s] (None: the reference's duration).

    The robot drop-down and the two paths replace the base's model; empty text and None
    keep the base's value. Raises :class:`~biped_pin.errors.ConfigError` naming the key.
    """
    base = base or RunConfig()
    tables: dict[str, dict[str, Any]] = {}
    for f in available_fields(base):
        if f.name not in values:
            continue
        value = values[f.name]
        if f.kind == "text":
            value = str(value).strip() or None
        elif f.kind == "numbers":
            value = _numbers(f, value)
        elif f.kind == "number_or_choice":
            value = _number_or_choice(f, value)
        tables.setdefault(f.table, {})[f.key] = value
    model = tables.get("model", {})
    if model.get("robot") == URDF_CHOICE:
        if not model.get("urdf"):
            raise ConfigError(f"robot = {URDF_CHOICE!r} needs a URDF / xacro path; type one")
        model["robot"] = None
    else:
        model["urdf"] = model["joint_map"] = None
    if "model" in tables:
        base = replace(base, model=replace(base.model, robot=None, urdf=None, joint_map=None))
    config = base.with_overrides(**tables)
    duration = values.get(DURATION.name)
    if duration is not None and not isinstance(duration, int | float):
        raise ConfigError(f"simulation time = {duration!r} must be a number [s] or empty")
    return config, (None if duration is None else float(duration))


def _numbers(field: Field, text: Any) -> list[float] | None:
    """A comma list typed in a text box as numbers (empty: None, the base's value)."""
    if isinstance(text, list | tuple):
        return [float(x) for x in text] or None
    parts = [p.strip() for p in str(text or "").split(",") if p.strip()]
    try:
        return [float(p) for p in parts] or None
    except ValueError as exc:
        raise ConfigError(
            f"[{field.table}] {field.key} = {text!r}: type numbers separated by commas"
        ) from exc


def _number_or_choice(field: Field, value: Any) -> float | str | None:
    """A number [field's unit] or one word of the field's choice list, typed in a text box
    (empty: None, the base's value)."""
    if isinstance(value, int | float) and not isinstance(value, bool):
        return float(value)
    text = str(value or "").strip()
    words = field_choices(field)
    if not text or text in words:
        return text or None
    try:
        return float(text)
    except ValueError as exc:
        raise ConfigError(
            f"[{field.table}] {field.key} = {value!r}: type a number or one of {list(words)}"
        ) from exc


def _tables(config: RunConfig) -> dict[str, dict[str, Any]]:
    """Every table and key of ``config``, None values included (``to_dict`` drops them)."""
    return {
        t.name: {k.name: getattr(getattr(config, t.name), k.name) for k in fields(sec)}
        for t in fields(config)
        if (sec := getattr(config, t.name)) is not None
    }
