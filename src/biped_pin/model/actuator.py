"""The actuator behind a joint: a motor with a rotor inertia, a gear, optional limits.

The shipped biped is a human model: its joints have no rotor (armature 0). An exoskeleton
joint adds a motor behind a gear of ratio N [-]; the rotor's inertia J [kg m^2] turns N times
faster than the joint, so the joint sees it as the reflected inertia (armature)

    armature = J N^2                                                    [kg m^2]

on the diagonal of M. The simulated joint torque tau [N m] is the gear output: it accelerates
the limb and the rotor together, M(q) qdd + C qd + g = tau with J N^2 in M. Split apart:

    limb-side torque   tau - J N^2 qdd     the torque the limb receives [N m]
    motor torque       tau / (N eta)       at the motor shaft, the rotor's share included
                                           (tau eta / N while the joint drives the motor back,
                                           tau v < 0) [N m]
    motor speed        N v                 [rad/s]

``Actuator(gear_ratio=100, rotor_inertia=5e-6)`` is a typical exoskeleton joint (a 100:1
harmonic drive and a small brushless motor: armature 0.05 kg m^2). Give one actuator for every
mapped joint, or a table by role (``{"right_ankle": Actuator(...), ...}``) to
:func:`biped_pin.load_model`, the ``[actuator]`` table of a run TOML or ``biped-pin simulate
--gear-ratio N --rotor-inertia J``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np

from biped_pin.errors import ConfigError

__all__ = ["Actuator", "MotorSide", "actuators_from_dict"]


def _number(name: str, value: Any, *, low: float, strict: bool, unit: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ConfigError(f"actuator {name} {value!r} must be a number [{unit}]")
    try:
        v = float(value)
    except OverflowError as exc:
        raise ConfigError(f"actuator {name} {value!r} is too large; give a finite number") from exc
    ok = math.isfinite(v) and (v > low if strict else v >= low)
    if not ok:
        bound = f"> {low:g}" if strict else f">= {low:g}"
        raise ConfigError(f"actuator {name} {value!r} must be finite and {bound} [{unit}]")
    return v


@dataclass(frozen=True)
class MotorSide:
    """Motor-side view of joint torques: arrays shaped like the ``tau`` given.

    ``motor_torque`` [N m] and ``motor_speed`` [rad/s] at the motor shaft, ``limb_torque``
    [N m] at the limb (the gear output minus the rotor's share ``rotor_torque`` = J N^2 qdd).
    ``torque_fraction`` / ``speed_fraction``: |motor value| / limit, ``None`` without limit.
    """

    motor_torque: np.ndarray
    motor_speed: np.ndarray
    limb_torque: np.ndarray
    rotor_torque: np.ndarray
    torque_fraction: np.ndarray | None
    speed_fraction: np.ndarray | None


@dataclass(frozen=True)
class Actuator:
    """A motor behind a gear: ``gear_ratio`` N [-] (> 0), ``rotor_inertia`` J [kg m^2] (>= 0),
    ``efficiency`` eta (0 < eta <= 1, of the gear, default 1), optional motor-side
    ``torque_limit`` [N m] and ``speed_limit`` [rad/s]."""

    gear_ratio: float
    rotor_inertia: float
    efficiency: float = 1.0
    torque_limit: float | None = None
    speed_limit: float | None = None

    def __post_init__(self) -> None:
        n = _number("gear_ratio", self.gear_ratio, low=0.0, strict=True, unit="-")
        j = _number("rotor_inertia", self.rotor_inertia, low=0.0, strict=False, unit="kg m^2")
        eta = _number("efficiency", self.efficiency, low=0.0, strict=True, unit="-")
        if eta > 1.0:
            raise ConfigError(f"actuator efficiency {self.efficiency!r} must be in (0, 1]")
        object.__setattr__(self, "gear_ratio", n)
        object.__setattr__(self, "rotor_inertia", j)
        object.__setattr__(self, "efficiency", eta)
        for name, unit in (("torque_limit", "N m"), ("speed_limit", "rad/s")):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(
                    self, name, _number(name, value, low=0.0, strict=True, unit=unit)
                )

    @property
    def armature(self) -> float:
        """Reflected rotor inertia J N^2 [kg m^2] the joint sees."""
        return self.rotor_inertia * self.gear_ratio**2

    def motor_side(self, tau: Any, v: Any, qdd: Any) -> MotorSide:
        """Motor torque, motor speed and limb-side torque from the joint torque ``tau`` [N m],
        velocity ``v`` [rad/s] and acceleration ``qdd`` [rad/s^2] (broadcast arrays)."""
        tau, v, qdd = (np.asarray(x, dtype=float) for x in (tau, v, qdd))
        n, eta = self.gear_ratio, self.efficiency
        driving = tau * v >= 0.0
        motor_torque = np.where(driving, tau / (n * eta), tau * eta / n)
        motor_speed = n * v
        rotor = self.armature * qdd
        tf = None if self.torque_limit is None else np.abs(motor_torque) / self.torque_limit
        sf = None if self.speed_limit is None else np.abs(motor_speed) / self.speed_limit
        return MotorSide(motor_torque, motor_speed, tau - rotor, rotor, tf, sf)

    def to_dict(self) -> dict[str, float]:
        """Plain data (limits left out when unset)."""
        return {k: v for k, v in asdict(self).items() if v is not None}

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], *, where: str = "actuator") -> Actuator:
        """An actuator from a table; unknown or missing keys are a ConfigError."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"{where} must be a table of actuator keys, got {data!r}")
        names = [f.name for f in fields(cls)]
        unknown = set(data) - set(names)
        missing = {"gear_ratio", "rotor_inertia"} - set(data)
        if unknown or missing:
            raise ConfigError(
                f"{where}: unknown key(s) {sorted(unknown)}, missing {sorted(missing)}; "
                f"valid keys are {names} (gear_ratio and rotor_inertia required)"
            )
        return cls(**dict(data))


def actuators_from_dict(data: Mapping[str, Any] | None) -> dict[str, Actuator]:
    """Actuators by role from ``{role: {gear_ratio: .., rotor_inertia: ..}}`` (``RunInfo``)."""
    return {
        role: Actuator.from_dict(d, where=f"actuator {role}") for role, d in (data or {}).items()
    }
