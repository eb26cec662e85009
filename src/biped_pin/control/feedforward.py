"""The scheduled feedforward of the built-in laws in runs with foot contact: a stance feedforward
that builds up over the first tens of ms of each stance, and the inertial feedforward of the
swing leg (docs/environment.md, "A softer heel strike").

Both follow the gait reference's own clock (:class:`biped_pin.gait.normative.GaitReference`:
right heel strike at ``cycle_start + k period``, the left leg ``phase_shift`` of a cycle
later), per leg:

- **stance lag** ``stance_lag`` = T [s]: the stance feedforward -J^T F of the leg
  (:func:`biped_pin.control.laws.stance_feedforward`) is multiplied by the step response of a
  first-order lag, w(tau) = 1 - exp(-tau / T), tau the time since the leg's last *stance
  onset*, :data:`STANCE_ONSET` of a cycle before its heel strike, for the onsets of the gait's
  cycles (from the first right one, ``cycle_start - STANCE_ONSET period``, to
  ``cycle_end - STANCE_ONSET period``). T = 0: w = 1 (the feedforward at once, as before).
  Before a leg's first onset (the standing start and the start transition, where the feet
  stay loaded) w = 1, after its last one w builds up to 1 and stays. At an onset w drops from
  about 1 to 0 while the foot is in the air (no force to scale).
- **inertial feedforward** (``feedforward = "stance+inertial"``): in swing the law adds the
  reference's inverse dynamics without gravity, M(q_ref) a_ref + C(q_ref, v_ref) v_ref =
  rnea(q_ref, v_ref, a_ref) - g(q_ref) of the legs' model (:func:`inertial_torque`; PD +
  gravity already adds g(q)), on the swing leg's joints, weighted by :func:`swing_weight`:
  faded in by a quintic smoothstep over :data:`INERTIAL_RISE` of a cycle after toe-off
  (:data:`biped_pin.gait.treadmill.BELT_STANCE_END`) and out over the terminal swing, from the
  stance onset to heel strike, while the stance feedforward builds up; over the rest
  transitions the weight is scaled down to 0 at rest by a quintic smoothstep.

Both paths of :func:`biped_pin.simulate` evaluate one :class:`FeedforwardTable`: the weights
and the weighted inertial torques sampled every :data:`TABLE_STEP` and interpolated linearly
(at the default contact step of 0.5 ms every RK4 stage is a sample).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin._checks import non_negative
from biped_pin.errors import ConfigError
from biped_pin.model.joint_map import JOINT_KINDS, SIDES

__all__ = [
    "INERTIAL_RISE",
    "STANCE_ONSET",
    "TABLE_STEP",
    "FeedforwardTable",
    "feedforward_table",
    "inertial_torque",
    "swing_weight",
]

STANCE_ONSET = 0.05
"""Stance onset [fraction of the cycle] before heel strike: the vasti, which control the knee's
yield in loading, start at 95 % of the cycle, in terminal swing (Perry 1992, *Gait Analysis:
Normal and Pathological Function*, ch. 9 "Knee", the vasti's EMG onset); the quadriceps' force
then builds up with the muscle's electromechanical delay (Cavanagh & Komi 1979, *Eur J Appl
Physiol* 42:159: 49.5 ms in eccentric, 53.9 isometric, 55.5 concentric contractions of the
elbow flexors; the loading knee works eccentrically), the walking setting's ``stance_lag`` of
0.05 s."""
INERTIAL_RISE = 0.05
"""Fade-in of the inertial feedforward after toe-off [fraction of the cycle] (quintic
smoothstep); its fade-out spans :data:`STANCE_ONSET` before heel strike."""
TABLE_STEP = 2.5e-4
"""Sampling step [s] of the :class:`FeedforwardTable`: half the default contact step
(:data:`biped_pin.sim._environment_path.CONTACT_DT`), so each RK4 stage of a default run is a
sample."""


def inertial_torque(
    bm: Any, q: np.ndarray, v: np.ndarray, a: np.ndarray, data: Any = None
) -> np.ndarray:
    """M(q) a + C(q, v) v [N m] of the legs' model ``bm`` (bm order): Pinocchio's
    rnea(q, v, a) - g(q), the inverse dynamics without gravity (``data``: a Pinocchio data
    of ``bm.model`` to work in, default a new one)."""
    data = bm.model.createData() if data is None else data
    tau = pin.rnea(bm.model, data, q, v, a)
    return np.asarray(tau - pin.computeGeneralizedGravity(bm.model, data, q), dtype=float)


def _smoothstep(u: Any) -> Any:
    u = np.clip(u, 0.0, 1.0)
    return u * u * u * (10.0 + u * (6.0 * u - 15.0))


def swing_weight(phase: Any, toe_off: float) -> Any:
    """Weight [-] of the inertial feedforward at ``phase`` (a number or an array) of the leg's
    cycle (0: its heel strike, [0, 1)): 0 in stance, a quintic smoothstep up over
    :data:`INERTIAL_RISE` after ``toe_off``, 1 in swing, down to 0 over the last
    :data:`STANCE_ONSET` of the cycle."""
    up = _smoothstep((phase - toe_off) / INERTIAL_RISE)
    down = _smoothstep((1.0 - phase) / STANCE_ONSET)
    return up * down


@dataclass(frozen=True, eq=False)
class FeedforwardTable:
    """The schedule of a run (module docstring), sampled at t_k = k ``step`` [s]:
    ``values`` (K, 2, nl) holds per leg joint (bm order) the stance feedforward's weight
    [-] (row 0) and the weighted inertial torque [N m] (row 1); ``feedforward``,
    ``stance_lag`` [s] as set. :meth:`at` interpolates linearly, held past the last sample.
    """

    step: float
    values: np.ndarray
    feedforward: str
    stance_lag: float

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(stance weights (nl,) [-], inertial torque (nl,) [N m]) at t [s]."""
        k, f = _segment(t, self.step, self.values.shape[0])
        row = self.values[k] + f * (self.values[k + 1] - self.values[k])
        return row[0], row[1]

    def describe(self) -> str:
        """One line for the run's summary."""
        parts = []
        if self.stance_lag > 0.0:
            parts.append(
                f"stance feedforward 1 - exp(-t/{self.stance_lag:g} s) from "
                f"{100 * STANCE_ONSET:g} % of the cycle before each heel strike"
            )
        if self.feedforward == "stance+inertial":
            parts.append(
                "inertial feedforward M a_ref + C v_ref in swing (faded in over "
                f"{100 * INERTIAL_RISE:g} % after toe-off, out over the last "
                f"{100 * STANCE_ONSET:g} % before heel strike)"
            )
        return "; ".join(parts)


def _envelope(t: np.ndarray, t0: float, start: float, stop: float, end: float) -> np.ndarray:
    """1 over the cycles, a quintic smoothstep over each rest transition (0 at rest)."""
    up = _smoothstep((t - t0) / (start - t0)) if start > t0 else 1.0
    down = _smoothstep((end - t) / (end - stop)) if end > stop else 1.0
    return np.asarray(np.where(t < start, up, np.where(t > stop, down, 1.0)), dtype=float)


def _segment(t: float, step: float, n: int) -> tuple[int, float]:
    u = t / step
    k = min(max(math.floor(u), 0), n - 2)
    return k, min(max(u - k, 0.0), 1.0)


def feedforward_table(
    bm: Any, ref: Any, feedforward: str, stance_lag: float, t_end: float
) -> FeedforwardTable | None:
    """The schedule of a run of ``t_end`` [s] on ``ref`` (a symmetric gait reference), or
    None when nothing is scheduled (no lag, no inertial term: the stance feedforward at once).
    ConfigError for a reference without a gait clock or a leg without hip, knee and ankle."""
    lag = non_negative("stance_lag", stance_lag)
    if lag == 0.0 and feedforward != "stance+inertial":
        return None
    from biped_pin.gait.treadmill import BELT_STANCE_END

    names = ("cycle_start", "period", "phase_shift", "t_end")
    if not all(hasattr(ref, n) for n in names) or getattr(ref, "left_cycle", None) is not None:
        raise ConfigError(
            f"feedforward={feedforward!r} with stance_lag={lag:g} s follows the gait's clock; "
            f"the reference {type(ref).__name__} has none (give a symmetric gait reference, "
            "biped_pin.gait.gait_reference) or use feedforward='stance' with stance_lag=0"
        )
    legs = {}
    for side in SIDES:
        roles = [f"{side}_{k}" for k in JOINT_KINDS]
        if not all(r in bm.roles for r in roles):
            raise ConfigError(
                f"feedforward={feedforward!r} schedules each leg; the model has no roles "
                f"{roles}: use feedforward='stance' with stance_lag=0"
            )
        legs[side] = [bm.index(r) for r in roles]
    n = math.ceil(max(t_end, float(ref.t_end)) / TABLE_STEP) + 2
    times = np.arange(n) * TABLE_STEP
    values = np.zeros((n, 2, bm.nq))
    period, start, stop = float(ref.period), float(ref.cycle_start), float(ref.cycle_end)
    lead = STANCE_ONSET * period
    inertial = feedforward == "stance+inertial"
    if inertial:
        q_ref, v_ref, a_ref = (np.asarray(x, dtype=float) for x in ref(times))
        data = bm.model.createData()
        envelope = _envelope(times, float(ref.t0), start, stop, float(ref.t_end))
    weight = np.zeros((n, bm.nq))  # the inertial term's weight per joint (its leg's)
    for side, idx in legs.items():
        shift = 0.0 if side == "right" else float(ref.phase_shift)
        # the leg's stance onsets within the cycles (the transitions keep w = 1)
        onsets = start + (shift + np.arange(ref.cycles + 1)) * period - lead
        onsets = onsets[(onsets >= start - lead - 1e-12) & (onsets <= stop - lead + 1e-12)]
        last = np.searchsorted(onsets - 1e-9, times, side="right") - 1  # a sample at an onset
        tau = np.maximum(times - onsets[np.maximum(last, 0)], 0.0)  # (to rounding) starts it
        w = np.where(last < 0, 1.0, 1.0 - np.exp(-tau / lag) if lag > 0.0 else 1.0)
        values[:, 0, idx] = w[:, None]
        if inertial:
            phase = ((times - start) / period - shift) % 1.0
            weight[:, idx] = (envelope * swing_weight(phase, BELT_STANCE_END))[:, None]
    if inertial:
        busy = np.flatnonzero(np.any(weight > 0.0, axis=1))
        torque = [inertial_torque(bm, q_ref[k], v_ref[k], a_ref[k], data) for k in busy]
        if busy.size:
            values[busy, 1] = weight[busy] * np.array(torque)
    values.setflags(write=False)
    return FeedforwardTable(TABLE_STEP, values, feedforward, lag)
