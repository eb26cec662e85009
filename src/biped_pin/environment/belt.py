"""The treadmill belt's speed: stride length / gait period, the stride from the gait itself.

On a treadmill the stance foot rides the belt while the pelvis stays put, so the belt must
carry the foot back by one stride per gait cycle: speed = stride length / period. The stride
of a normative gait table follows from its kinematics: at right heel strike (0 % of the cycle)
both feet are on the belt, the left one half a cycle later in its own cycle (phase shift 0.5,
docs/conventions.md), and the distance between the two ankles along y is one step; a stride is
two steps of a symmetric gait. Applied to the shipped 1.75 m biped this gives 1.27 m for the
OpenSim, Schwartz 2008 and Winter 2009 tables alike (tests/test_environment_scenario.py), i.e.
1.15 m/s at the default 1.1 s period, inside the range of normal adult walking.
Approximation: the ankle stands for the foot's ground point (exact for a flat foot; at heel
strike the trailing foot is on its toes, which the step length ignores).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from biped_pin._checks import positive
from biped_pin.gait.tables import load_gait_table
from biped_pin.model.joint_map import JOINT_KINDS
from biped_pin.model.loader import BipedModel

__all__ = ["belt_speed", "gait_belt_speed", "stride_length"]


def belt_speed(stride_length: float, period: float) -> float:
    """Treadmill belt speed [m/s] = stride length [m] / gait period [s]."""
    return positive("stride length [m]", stride_length) / positive("gait period [s]", period)


def stride_length(bm: BipedModel, source: str = "opensim", phase_shift: float = 0.5) -> float:
    """Stride length [m] of the gait table ``source`` walked by ``bm`` (module docstring)."""
    table = load_gait_table(source)
    n = len(table.cycle_pct) - 1  # the last row repeats the first (100 % = 0 %)
    ahead = round(phase_shift * n) % n
    data = bm.model.createData()

    def ankle_y(row: int, side: str) -> float:
        angles = np.radians(table.angles[row])
        q = bm.anatomical_to_q({f"{side}_{j}": a for j, a in zip(JOINT_KINDS, angles, strict=True)})
        pin.forwardKinematics(bm.model, data, q)
        return float(data.oMi[bm.roles[f"{side}_ankle"].joint_id].translation[1])

    step = ankle_y(0, "right") - ankle_y(ahead, "left")
    return 2.0 * step


def gait_belt_speed(bm: BipedModel, period: float, source: str = "opensim") -> float:
    """Default belt speed [m/s]: :func:`stride_length` of ``source`` / ``period`` [s]."""
    return belt_speed(stride_length(bm, source), period)
