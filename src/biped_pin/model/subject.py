"""The subject whose legs the shipped biped models: body mass [kg] and height [m].

The shipped model (``urdf/biped.urdf.xacro``) scales every segment with the subject: segment
length = fraction x height H, segment mass = fraction x body mass M, centre of mass and radius
of gyration = fractions of the segment length (Winter 2009, Table 4.1 and Fig. 4.1; the
fractions and their sources are in ``urdf/biped_params.yaml``). :class:`Subject` replaces the
mass and height of that parameter file, so changing the patient needs no file edit::

    bm = biped_pin.load_model(subject=biped_pin.Subject(mass=50.0, height=1.55))

Valid ranges (checked): mass 20..200 kg, height 1.0..2.2 m. They span the users of lower-limb
rehabilitation exoskeletons, from a child of about 6 years (1.15 m, 20 kg: CDC 2000 growth
charts, 50th percentile) to a heavy tall adult; outside them a number is almost certainly a
unit slip (a height in cm, a mass in lb). Winter's fractions come from adult cadavers
(Dempster 1955): for children they are an approximation (children's legs are shorter relative
to height), which the user must judge.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from biped_pin._checks import is_finite
from biped_pin.errors import ConfigError

__all__ = ["HEIGHT_RANGE", "MASS_RANGE", "Subject", "shipped_params"]

MASS_RANGE: tuple[float, float] = (20.0, 200.0)
"""Accepted body mass [kg] (see the module docstring)."""

HEIGHT_RANGE: tuple[float, float] = (1.0, 2.2)
"""Accepted body height [m] (see the module docstring)."""


def shipped_params() -> dict[str, Any]:
    """The shipped parameter file ``biped_params.yaml`` as a dict (a fresh copy), parsed once
    per content of the file (an edited file is parsed again)."""
    from biped_pin.model.robot_files import urdf_dir

    return copy.deepcopy(_parsed((urdf_dir() / "biped_params.yaml").read_bytes()))


@lru_cache(maxsize=4)
def _parsed(text: bytes) -> dict[str, Any]:
    import yaml

    return dict(yaml.safe_load(text.decode("utf-8")))


def _check(name: str, value: Any, bounds: tuple[float, float], unit: str, hint: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ConfigError(f"subject {name} {value!r} must be a number [{unit}]")
    lo, hi = bounds
    if not is_finite(value) or not lo <= value <= hi:
        raise ConfigError(
            f"subject {name} {value!r} [{unit}] is outside {lo:g}..{hi:g} {unit}; {hint}"
        )
    return float(value)


@dataclass(frozen=True)
class Subject:
    """A subject: body ``mass`` [kg] and ``height`` [m]; the default is the shipped model's.

    The default (75 kg, 1.75 m) equals ``subject`` in ``urdf/biped_params.yaml`` (a test
    checks it), so ``load_model()`` and ``load_model(subject=Subject())`` are one model.
    """

    mass: float = 75.0
    height: float = 1.75

    def __post_init__(self) -> None:
        mass = _check("mass", self.mass, MASS_RANGE, "kg", "give the body mass in kg")
        height = _check("height", self.height, HEIGHT_RANGE, "m", "give the body height in m")
        object.__setattr__(self, "mass", mass)
        object.__setattr__(self, "height", height)

    def params(self) -> dict[str, Any]:
        """The shipped parameter file with this subject's mass and height."""
        params = shipped_params()
        params["subject"] = {**params["subject"], "mass": self.mass, "height": self.height}
        return params

    @classmethod
    def shipped(cls) -> Subject:
        """The subject of the shipped parameter file."""
        s = shipped_params()["subject"]
        return cls(mass=s["mass"], height=s["height"])

    def to_dict(self) -> dict[str, float]:
        """``{"mass": [kg], "height": [m]}``."""
        return {"mass": self.mass, "height": self.height}
