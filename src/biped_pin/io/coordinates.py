"""OpenSim's sagittal coordinates of the legs and the biped's roles: one mapping for every
reader and writer (gait files, inverse dynamics, exports).

OpenSim's Gait2354/Gait2392 models name the sagittal leg coordinates ``hip_flexion_<s>``,
``knee_angle_<s>`` and ``ankle_angle_<s>`` (``<s>`` = ``r`` / ``l``), all about the same axis
(OpenSim ground z = the biped's x). With the project's anatomical convention (hip flexion +,
knee flexion +, ankle dorsiflexion +; ``docs/conventions.md``)::

    anatomical angle = sign * OpenSim coordinate

with sign +1 for the hip and the ankle and **-1 for the knee** (OpenSim's ``knee_angle`` is
negative in flexion). The same sign turns a moment conjugate to the OpenSim coordinate (an
OpenSim inverse-dynamics ``<coordinate>_moment``) into the moment conjugate to the anatomical
angle.
"""

from __future__ import annotations

from types import MappingProxyType

__all__ = ["OPENSIM_COORDINATES", "OPENSIM_SIDE_SUFFIX", "opensim_coordinate"]

OPENSIM_COORDINATES = MappingProxyType(
    {"hip": ("hip_flexion", 1.0), "knee": ("knee_angle", -1.0), "ankle": ("ankle_angle", 1.0)}
)
"""Joint kind -> (OpenSim coordinate stem, sign): anatomical angle = sign * coordinate."""
OPENSIM_SIDE_SUFFIX = MappingProxyType({"right": "r", "left": "l"})
"""Side -> OpenSim's suffix of the coordinate names."""


def opensim_coordinate(role: str) -> tuple[str, float]:
    """OpenSim's coordinate name and sign of a role: ``"right_knee"`` -> ``("knee_angle_r",
    -1.0)``; :class:`KeyError` for a name that is not ``<right|left>_<hip|knee|ankle>``."""
    side, _, kind = role.partition("_")
    stem, sign = OPENSIM_COORDINATES[kind]
    return f"{stem}_{OPENSIM_SIDE_SUFFIX[side]}", sign
