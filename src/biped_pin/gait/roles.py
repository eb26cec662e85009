"""A desired motion of the gait roles (:class:`RoleTrajectory`) and the roles of a model.

:func:`role_table` reads the gait roles (:data:`biped_pin.model.joint_map.ROLES`) a model or a
role mapping has, with their ``q[index] = offset + sign * angle`` [rad]; a
:class:`RoleTrajectory` gives ``(q, v, a)`` and the anatomical angles of those roles. The
normative gait (:class:`biped_pin.gait.normative.GaitReference`) and a measured trial
(:class:`biped_pin.gait.trial.TrialReference`) are both.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from biped_pin.errors import JointMapError
from biped_pin.gait.trajectory import PiecewiseQuintic
from biped_pin.model.joint_map import ROLES

__all__ = ["RoleTrajectory", "role_table"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class RoleTrajectory:
    """A desired motion of the gait roles: ``ref(t) -> (q, v, a)`` and anatomical angles.

    ``roles`` (with ``role_index``, ``role_sign``, ``role_offset`` [rad]) are the driven
    joints; other joints stay at ``rest_q`` [rad].
    """

    trajectory: PiecewiseQuintic
    joint_names: tuple[str, ...]
    roles: tuple[str, ...]
    role_index: NDArray[np.intp]
    role_sign: FloatArray
    role_offset: FloatArray
    rest_q: FloatArray

    @property
    def t0(self) -> float:
        """Start, at rest [s]."""
        return self.trajectory.t0

    @property
    def t_end(self) -> float:
        """End, at rest again [s]."""
        return self.trajectory.t_end

    @property
    def duration(self) -> float:
        """Whole reference, transitions included [s]."""
        return self.trajectory.duration

    def __call__(self, t: ArrayLike, derivatives: int = 2) -> tuple[FloatArray, ...]:
        """q [rad], v [rad/s], a [rad/s^2], ... at t [s]; shapes ``np.shape(t) + (nq,)``."""
        return self.trajectory(t, derivatives)

    def anatomical(self, t: ArrayLike, derivatives: int = 0) -> tuple[FloatArray, ...]:
        """Anatomical angles of ``roles`` [rad] (then [rad/s], ...) at t [s], as
        :meth:`biped_pin.BipedModel.q_to_anatomical` and ``SimulationResult.anatomical``."""
        out = self.trajectory(t, derivatives)
        off = [self.role_offset] + [np.zeros_like(self.role_offset)] * derivatives
        return tuple(
            (x[..., self.role_index] - o) / self.role_sign + 0.0
            for x, o in zip(out, off, strict=True)
        )


def role_table(model: Any) -> tuple[tuple[str, ...], list[tuple[str, int, float, float]]]:
    """Joint names and (role, index, sign, offset) of the gait roles of ``model`` (or a role
    mapping) present, in role order; :class:`JointMapError` for a bad index, sign or offset."""
    roles = getattr(model, "roles", model)
    if not isinstance(roles, Mapping) or not roles:
        raise JointMapError(f"expected a model with .roles or a role mapping, got {model!r}")
    names = tuple(getattr(model, "joint_names", ()))
    nq = len(names) or 1 + max(int(r.index) for r in roles.values())
    out: list[tuple[str, int, float, float]] = []
    for name in (r for r in ROLES if r in roles):
        r = roles[name]
        idx, sign, off = int(r.index), float(r.sign), float(r.offset)
        if not (
            0 <= idx < nq
            and idx not in [o[1] for o in out]
            and math.isfinite(sign)
            and sign != 0.0
            and math.isfinite(off)
        ):
            raise JointMapError(
                f"role {name!r}: index {idx}, sign {sign}, offset {off}: need "
                f"a unique index in 0..{nq - 1}, sign != 0, finite offset"
            )
        out.append((name, idx, sign, off))
    return names or tuple(str(roles[r].joint) for r in roles), out
