"""The belt reference's double-support options: the trailing foot's lift, the pre-strike law.

Options of :func:`adapt_to_belt` (off by default), at :data:`DOUBLE_SUPPORT_WALK`.

Truths, from Pinocchio's forward kinematics of the shipped biped (level pelvis, both hips at
one point), independent of the closed-form chain :func:`adapt_to_belt` uses:

- the gap in double support: the lowest contact point (heel or metatarsal head) of the
  leading foot minus the trailing foot's, from the leading heel strike until the two cross.
  With ``double_support = s`` the gap is (1 - s) times the gap without the lift (s = 1: both
  feet at one height, on the belt), to 1e-6 m;
- the lift keeps the trailing metatarsal head's horizontal position, so the stance pivot
  still moves back at the belt speed there (central differences of its world position), and
  the pre-strike stance law moves the heel at the belt speed from 2 % before heel strike;
- outside the lift's window the lifted reference equals the unlifted one, and in mid-swing
  (76-82 % of each leg's cycle with the 15 % swing fades) the angles equal the normative
  ones (to rounding);
- the curve is C2 at every break.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.environment import gait_belt_speed
from biped_pin.errors import ConfigError
from biped_pin.gait.normative import gait_reference
from biped_pin.gait.treadmill import DOUBLE_SUPPORT_WALK, adapt_to_belt

PERIOD = 1.1


@pytest.fixture(scope="module")
def setting():
    bm = biped_pin.load_model()
    ref = gait_reference(bm, period=PERIOD, cycles=2)
    belt = gait_belt_speed(bm, PERIOD)
    walk = dict(DOUBLE_SUPPORT_WALK)  # pre_strike 0.02, blend 0.15, double_support 0.5
    runs = {s: adapt_to_belt(bm, ref, belt, **{**walk, "double_support": s})
            for s in (0.0, 0.5, 1.0)}  # fmt: skip
    return bm, ref, belt, runs


def _feet(bm, q):
    """World (y, z) [m] of heel and metatarsal head of both feet at q."""
    data = bm.model.createData()
    pin.framesForwardKinematics(bm.model, data, q)
    return {(s, k): data.oMf[bm.model.getFrameId(f"{s}_{k}")].translation[1:].copy()
            for s in ("right", "left") for k in ("heel", "mtp")}  # fmt: skip


def _gap(bm, q):
    """Lowest contact point of the right foot minus the left's [m]."""
    p = _feet(bm, q)
    return min(p["right", k][1] for k in ("heel", "mtp")) - min(
        p["left", k][1] for k in ("heel", "mtp")
    )


def _pct_times(ref, pct, cycle=1):
    return ref.cycle_start + (cycle + np.asarray(pct) / 100.0) * PERIOD


def test_the_lift_closes_its_share_of_the_gap(setting):
    """Right heel strike at 0 % of the second cycle, the left foot trailing: the gap."""
    bm, ref, _, runs = setting
    pct = np.arange(0.0, 12.01, 0.25)
    gaps = {s: np.array([_gap(bm, r.reference(t)[0]) for t in _pct_times(ref, pct)])
            for s, r in runs.items()}  # fmt: skip
    free = gaps[0.0]
    k = int(np.argmax(free <= 0.0))  # where the unlifted feet cross (about 9.5 %)
    cross = pct[k - 1] + 0.25 * free[k - 1] / (free[k - 1] - free[k])
    inside = pct <= cross - 1.0  # the lift's fade-out: +-1 % about the crossing
    print(f"gap without the lift at heel strike {1e3 * free[0]:.1f} mm, crossing at {cross:.2f} %")
    print("gap [mm], share 0 / 0.5 / 1 at 0, 2, 5, 7.5 %:",
          {s: np.round(1e3 * g[[0, 8, 20, 30]], 2) for s, g in gaps.items()})  # fmt: skip
    assert free[0] > 0.01  # the leading heel > 1 cm above the trailing foot at heel strike
    assert np.abs(gaps[1.0][inside]).max() < 1e-6  # both feet at one height
    assert np.abs(gaps[0.5][inside] - 0.5 * free[inside]).max() < 1e-6
    after = pct >= cross + 1.0  # the trailing foot then lifts off as before
    assert np.abs(gaps[0.5][after] - free[after]).max() < 1e-9
    assert runs[0.5].max_lift_mm == pytest.approx(0.5 * runs[1.0].max_lift_mm, rel=1e-9)
    assert runs[1.0].max_lift_mm >= 1e3 * free[inside].max() - 1e-6
    assert runs[0.0].max_lift_mm == 0.0 and runs[0.5].pre_strike == 0.02


def test_lifted_pivot_still_moves_with_the_belt(setting):
    """The left (trailing) metatarsal head over 30-60 % of its cycle and the right heel over
    the pre-strike stance law (-2 to 0 % of its cycle): material velocity = -belt speed."""
    bm, ref, belt, runs = setting
    h = 1e-5
    new, free = runs[0.5].reference, runs[0.0].reference

    def vel(r, t, key):
        return (_feet(bm, r(t + h)[0])[key][0] - _feet(bm, r(t - h)[0])[key][0]) / (2 * h)

    slips, moved = [], []
    for pct in np.arange(31.0, 59.5, 0.5):  # the left leg's phase
        t = _pct_times(ref, pct + 50.0, cycle=0)
        p = _feet(bm, new(t)[0])
        d = p["left", "mtp"] - p["left", "heel"]
        if np.arctan2(d[1], d[0]) > -np.radians(3.0) - 1e-3:
            continue  # the heel is not up beyond the pivot band: the pivot is not the mtp
        slips.append(vel(new, t, ("left", "mtp")) + belt)
        moved.append(abs(p["left", "mtp"][1] - _feet(bm, free(t)[0])["left", "mtp"][1]))
    for pct in np.arange(-2.0, 0.01, 0.25):
        slips.append(vel(new, _pct_times(ref, pct), ("right", "heel")) + belt)
    print(
        f"{len(slips)} samples: slip max {np.abs(slips).max():.1e} m/s; "
        f"metatarsal head raised by up to {1e3 * max(moved):.1f} mm"
    )
    assert len(moved) > 20 and max(moved) > 0.005
    assert np.abs(slips).max() < 1e-6


def test_angles_unchanged_outside_the_windows(setting):
    bm, ref, _, runs = setting
    new, free = runs[0.5].reference, runs[0.0].reference
    h = PERIOD / 400
    for side, shift in (("right", 0.0), ("left", ref.phase_shift)):
        idx = [bm.index(f"{side}_{j}") for j in ("hip", "knee", "ankle")]
        for k in range(-1, ref.cycles):
            # the lift acts over 30-61 %; with the 15 % swing fades the angles are the
            # normative ones over 75-83 % of the cycle
            for lo, hi, other in ((0.02, 0.28, free), (0.63, 0.95, free), (0.76, 0.82, ref)):
                u = np.linspace(lo, hi, 27) + shift + k
                t = ref.cycle_start + u * PERIOD
                t = t[(t > ref.cycle_start) & (t < ref.cycle_end)]
                if t.size == 0:
                    continue
                for d, (x, y) in enumerate(zip(new(t), other(t), strict=True)):
                    assert np.abs(x[:, idx] - y[:, idx]).max() < 1e-12 * h**-d


def test_lifted_curve_is_c2(setting):
    _, _, _, runs = setting
    traj = runs[0.5].reference.trajectory
    c, h = np.asarray(traj.coeffs), np.diff(traj.breaks)[:, None]
    k = np.arange(6)
    ends = [
        np.einsum("mkn,mk->mn", c, h**k),
        np.einsum("mkn,mk->mn", c[:, 1:], k[1:] * h ** (k[1:] - 1)),
        np.einsum("mkn,mk->mn", c[:, 2:], k[2:] * (k[2:] - 1) * h ** (k[2:] - 2)),
    ]
    starts = [c[1:, 0], c[1:, 1], 2 * c[1:, 2]]
    for d in range(3):
        scale = max(1.0, float(np.abs(starts[d]).max()))
        assert np.abs(ends[d][:-1] - starts[d]).max() / scale < 1e-12 * float(h.min()) ** -d


def test_bad_double_support_options_are_one_clear_error(setting):
    bm, ref, belt, _ = setting
    with pytest.raises(ConfigError, match=r"double_support = 1\.5"):
        adapt_to_belt(bm, ref, belt, double_support=1.5)
    with pytest.raises(ConfigError, match=r"pre_strike = 0\.2"):
        adapt_to_belt(bm, ref, belt, pre_strike=0.2)
    with pytest.raises(ConfigError, match=r"lead_in = 0\.0"):
        adapt_to_belt(bm, ref, belt, lead_in=0.0)
