"""Every choice list of biped_pin in one place: the CLI, the run-TOML schema, the API checks and
the docs read them from here.

The names of the shipped gait tables and robots come from the package data (``data/gait/
sources.json``, ``data/robots/*.toml``): :func:`gait_sources` and :func:`robots` list them.
:func:`check_choice` is the one check of a name against its list.
"""

from __future__ import annotations

from collections.abc import Sequence

from biped_pin.errors import ConfigError

__all__ = [
    "BELT_PRESETS",
    "CONTROLLERS",
    "CONTROL_MODES",
    "ENVIRONMENT_REFERENCES",
    "EXPORT_FORMATS",
    "FEEDFORWARDS",
    "GAIT_FILE_MODES",
    "INTEGRATORS",
    "KERNELS",
    "PELVIS_MODES",
    "PERIOD_WORDS",
    "check_choice",
    "gait_sources",
    "robots",
]

CONTROLLERS: tuple[str, ...] = ("pd-gravity", "pd", "computed-torque")
"""Built-in torque laws (:mod:`biped_pin.control.laws`): the paper's PD + gravity (eq. 27), PD,
computed torque."""
FEEDFORWARDS: tuple[str, ...] = ("none", "stance", "stance+inertial")
"""Feedforward terms a built-in law adds (:mod:`biped_pin.control.laws`): none, the stance loads
-J_legs^T F of the measured ground reaction (runs with foot contact), or those plus the swing
leg's inertial feedforward M a_ref + C v_ref (:mod:`biped_pin.control.feedforward`)."""
INTEGRATORS: tuple[str, ...] = ("rk4", "rk45", "dop853")
"""Fixed-step RK4 (the paper's) and scipy's adaptive Dormand-Prince pairs."""
CONTROL_MODES: tuple[str, ...] = ("continuous", "zoh")
"""The law at every integrator stage, or sampled and held (zero-order hold)."""
KERNELS: tuple[str, ...] = (
    "auto",
    "pinocchio",
    "compiled",
    "compiled-tree",
    "compiled-environment",
)
"""Integration paths of :func:`biped_pin.simulate`."""
PELVIS_MODES: tuple[str, ...] = ("fixed", "treadmill", "planar")
"""Pelvis of :func:`biped_pin.environment.build_scenario`: fixed (the paper), on a treadmill
(free vertically), planar (free in y, z and pitch)."""
ENVIRONMENT_REFERENCES: tuple[str, ...] = ("normative", "belt")
"""Gait references of an environment run (``[environment] reference``): the prescribed angles,
or :func:`biped_pin.gait.treadmill.adapt_to_belt`'s (the stance foot moves with the belt)."""
BELT_PRESETS: tuple[str, ...] = ("none", "walk")
"""Named option sets of the belt reference (``[environment] belt_preset``): ``none``, the
adaptation alone; ``walk``, :data:`biped_pin.gait.treadmill.DOUBLE_SUPPORT_WALK` (the
double-support options measured for walking)."""
GAIT_FILE_MODES: tuple[str, ...] = ("cycle", "trial")
"""A user's gait file (:mod:`biped_pin.gait.files`): one mean cycle replayed periodically, or
the trial followed in time as measured."""
PERIOD_WORDS: tuple[str, ...] = ("file",)
"""What ``[gait] period`` takes besides a number [s]: ``"file"``, the mean measured cycle of a
time-based gait file (:meth:`biped_pin.gait.files.GaitFile.measured_period`)."""
EXPORT_FORMATS: tuple[str, ...] = ("npz", "sto", "mot", "mat", "csv")
"""Files of a run (:mod:`biped_pin.io.export`): the results archive (always written), an
OpenSim storage of angles and moments, an OpenSim motion, MATLAB, a time-series CSV."""


def gait_sources() -> tuple[str, ...]:
    """Names of the shipped gait tables; the first, ``"opensim"``, is the default."""
    from biped_pin.gait.tables import gait_sources as shipped

    return shipped()


def robots() -> tuple[str, ...]:
    """Names of the shipped robots (:func:`biped_pin.load_robot`)."""
    from biped_pin.model.robot_files import list_robots

    return list_robots()


def check_choice(name: str, value: object, valid: Sequence[str]) -> str:
    """``value`` if it is one of ``valid``, else :class:`ConfigError` naming it and the list."""
    if not isinstance(value, str) or value not in valid:
        raise ConfigError(f"{name} = {value!r} is unknown; choose one of {list(valid)}")
    return value
