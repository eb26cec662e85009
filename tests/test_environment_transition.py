"""The belt reference's rest transitions: the body handed from double support to the first
swing (``adapt_to_belt(..., transition_lift=1)``, the default).

Truths, from Pinocchio's forward kinematics of the shipped biped (level pelvis, both hips at
one point), independent of the closed-form chain :func:`adapt_to_belt` uses, and from the
gait reference's own clock (the left heel strikes half a cycle after the right one, also in
the transitions):

- without the lift, at the left heel strike inside the start transition (0.55 s) and inside
  the end transition, the leading (left) foot's lowest contact point is above the trailing
  one's by up to about 24 mm until the two cross: the body, free vertically, drops onto the
  left foot when the right lifts;
- with it, from that strike until the feet cross the two lowest points are at one height;
- the lift changes nothing in the gait cycles (bit for bit) nor at rest, and the curve stays
  C2 at every break.

What the lift does to a walking run (the start transition's vertical force against the steady
cycles' of the same run) is in tests/test_environment_walk.py.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.environment import gait_belt_speed
from biped_pin.gait.normative import gait_reference
from biped_pin.gait.treadmill import adapt_to_belt

PERIOD = 1.1


@pytest.fixture(scope="module")
def setting():
    bm = biped_pin.load_model()
    ref = gait_reference(bm, period=PERIOD, cycles=2)
    belt = gait_belt_speed(bm, PERIOD)
    runs = {s: adapt_to_belt(bm, ref, belt, transition_lift=s) for s in (0.0, 1.0)}
    return bm, ref, runs


def _lowest(bm, q):
    """Lowest contact point (heel or metatarsal head) of the right and the left foot [m]."""
    data = bm.model.createData()
    pin.framesForwardKinematics(bm.model, data, q)
    return [
        min(data.oMf[bm.model.getFrameId(f"{s}_{k}")].translation[2] for k in ("heel", "mtp"))
        for s in ("right", "left")
    ]


def _gaps(bm, reference, t):
    """Leading (left) minus trailing (right) lowest point [m] at times t."""
    return np.array([np.subtract(*_lowest(bm, q)[::-1]) for q in reference(t)[0]])


@pytest.mark.parametrize("where", ["start", "end"])
def test_both_feet_at_one_height_from_the_transitions_strike_until_they_cross(setting, where):
    bm, ref, runs = setting
    strike = (ref.cycle_start if where == "start" else ref.cycle_end + PERIOD) - 0.5 * PERIOD
    t = strike + np.arange(0.0, 0.6 * PERIOD, PERIOD / 800)
    t = t[t < ref.t_end]
    free = _gaps(bm, runs[0.0].reference, t)
    k = int(np.argmax(free <= 0.0))  # the unlifted feet cross (start: 0.70 s)
    assert k > 0
    cross = t[k - 1] + (t[k] - t[k - 1]) * free[k - 1] / (free[k - 1] - free[k])
    inside = t <= cross - 0.01 * PERIOD
    lifted = _gaps(bm, runs[1.0].reference, t)
    print(
        f"{where}: strike {strike:.3f} s, feet cross {cross:.3f} s; gap without the lift up to "
        f"{1e3 * free[inside].max():.1f} mm, with it {1e3 * np.abs(lifted[inside]).max():.1e} mm"
    )
    assert free[inside].max() > 0.015  # the leading heel well above the trailing foot
    # (near rest, at the end, the trailing heel comes level with its metatarsal head, the
    # point lifted: 0.06 mm)
    assert np.abs(lifted[inside]).max() < (1e-6 if where == "start" else 1e-4)
    # the largest lift (on the reference's knots, 1/400 cycle apart; of both transitions)
    assert runs[1.0].transition_lift_mm > 0.998e3 * free.max()


def test_cycles_and_rest_unchanged_and_the_curve_c2(setting):
    _, ref, runs = setting
    new, free = runs[1.0].reference, runs[0.0].reference
    h = PERIOD / 400
    pieces = [
        np.linspace(ref.cycle_start, ref.cycle_end, 801),  # the gait cycles
        np.linspace(ref.t0, ref.cycle_start - 0.65 * PERIOD, 41),  # before the lift's window
        np.linspace(ref.cycle_start - 0.25 * PERIOD, ref.cycle_start, 41),  # after it
    ]
    for t in pieces:
        for d, (x, y) in enumerate(zip(new(t), free(t), strict=True)):
            assert np.abs(x - y).max() < 1e-12 * h**-d
    assert runs[0.0].transition_lift_mm == 0.0 and runs[1.0].max_lift_mm == 0.0
    traj = new.trajectory
    c, dt = np.asarray(traj.coeffs), np.diff(traj.breaks)[:, None]
    k = np.arange(6)
    ends = [
        np.einsum("mkn,mk->mn", c, dt**k),
        np.einsum("mkn,mk->mn", c[:, 1:], k[1:] * dt ** (k[1:] - 1)),
        np.einsum("mkn,mk->mn", c[:, 2:], k[2:] * (k[2:] - 1) * dt ** (k[2:] - 2)),
    ]
    starts = [c[1:, 0], c[1:, 1], 2 * c[1:, 2]]
    for d in range(3):
        scale = max(1.0, float(np.abs(starts[d]).max()))
        assert np.abs(ends[d][:-1] - starts[d]).max() / scale < 1e-12 * float(dt.min()) ** -d


def test_lifted_acceleration_is_the_curvature_of_the_angles(setting):
    """v and a of the lifted reference against central differences of its angles over the
    start transition's lift (0.45-0.85 s): the lift's own h'' is in a (it was lost once:
    the Taylor step of the centre sample)."""
    ref = setting[2][1.0].reference
    t = np.linspace(0.45, 0.85, 161)
    e = 1e-5
    q0, qp, qm = (np.asarray(ref(t + s)[0]) for s in (0.0, e, -e))
    v, a = np.asarray(ref(t)[1]), np.asarray(ref(t)[2])
    assert np.abs(v - (qp - qm) / (2 * e)).max() < 1e-6 * np.abs(v).max()
    assert np.abs(a - (qp - 2 * q0 + qm) / e**2).max() < 1e-3 * np.abs(a).max()
