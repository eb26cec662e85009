"""The treadmill-consistent gait reference (``biped_pin.gait.treadmill.adapt_to_belt``).

Truths, all from Pinocchio's forward kinematics of the shipped biped, independent of the
closed-form chain the adaptation uses:

- in stance the foot's material point at the pivot moves back at the belt speed: central
  finite differences of the world position of a foot-fixed point (the heel while the sole is
  toes-up beyond the pivot band, the metatarsal head once the heel is up beyond it);
- the foot's sagittal angle (the sole's slope heel -> metatarsal head), the knee angle and the
  hip-to-ankle distance equal the normative ones at every sample (the leg only turns about
  the hip);
- outside stance and the swing blends, and at rest, the adapted angles equal the normative
  ones (to rounding);
- the curve is C2: value, velocity and acceleration agree on both sides of every break.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.environment import gait_belt_speed
from biped_pin.environment_config import EnvironmentConfig
from biped_pin.errors import BipedError, ConfigError
from biped_pin.gait import SetPoint
from biped_pin.gait.normative import gait_reference
from biped_pin.gait.treadmill import adapt_to_belt

PERIOD = 1.1
BAND = math.radians(3.0)


@pytest.fixture(scope="module")
def setting():
    bm = biped_pin.load_model()
    ref = gait_reference(bm, period=PERIOD, cycles=2)
    belt = gait_belt_speed(bm, PERIOD)
    # the stance law alone (the rest transitions' lift: tests/test_environment_transition.py)
    return bm, ref, belt, adapt_to_belt(bm, ref, belt, transition_lift=0.0)


def _points(bm, q):
    """World (y, z) [m] of heel, metatarsal head, ankle, hip of the right leg at q."""
    data = bm.model.createData()
    pin.framesForwardKinematics(bm.model, data, q)
    out = {k: data.oMf[bm.model.getFrameId(f"right_{k}")].translation[1:].copy()
           for k in ("heel", "mtp")}  # fmt: skip
    for j in ("hip", "ankle"):
        out[j] = data.oMi[bm.roles[f"right_{j}"].joint_id].translation[1:].copy()
    return out


def _tilt(p):
    d = p["mtp"] - p["heel"]
    return math.atan2(d[1], d[0])  # > 0: toes up


def test_stance_pivot_moves_back_at_belt_speed(setting):
    bm, ref, belt, ad = setting
    new = ad.reference
    h = 1e-5
    slips, normative_slips = [], []
    start = ref.cycle_start + PERIOD  # the second cycle
    for pct in np.arange(0.0, 60.0, 0.5):
        t = start + pct / 100.0 * PERIOD
        tilt = _tilt(_points(bm, new(t)[0]))
        if abs(tilt) < BAND + 1e-3:
            continue  # pivot between heel and metatarsal head: the flat foot
        kind = "heel" if tilt > 0 else "mtp"
        for r, out in ((new, slips), (ref, normative_slips)):
            a, b = _points(bm, r(t + h)[0]), _points(bm, r(t - h)[0])
            out.append((a[kind][0] - b[kind][0]) / (2 * h) + belt)
    slips_a, norm = np.abs(slips), np.abs(normative_slips)
    print(f"{len(slips)} samples: slip max {slips_a.max():.2e} m/s (normative {norm.max():.3f})")
    assert len(slips) > 40  # heel: 0-10 %, metatarsal head: 40-60 %
    assert slips_a.max() < 1e-6  # FD truncation ~1e-9; normative: up to 0.35 m/s
    assert norm.max() > 0.3


def test_foot_angle_knee_and_leg_length_kept(setting):
    bm, ref, _, ad = setting
    t = np.linspace(ref.t0, ref.t_end, 701)
    qa, qn = ad.reference(t)[0], ref(t)[0]
    knee = bm.index("right_knee")
    assert np.abs(qa[:, knee] - qn[:, knee]).max() < 1e-10
    for k in range(0, t.size, 7):
        pa, pn = _points(bm, qa[k]), _points(bm, qn[k])
        assert abs(_tilt(pa) - _tilt(pn)) < 1e-10
        la = np.linalg.norm(pa["ankle"] - pa["hip"])
        ln = np.linalg.norm(pn["ankle"] - pn["hip"])
        assert abs(la - ln) < 1e-10
    change = dict(ad.max_change_deg)
    print("max change [deg]:", {k: round(v, 2) for k, v in change.items()})
    assert change["right_knee"] == change["left_knee"] == 0.0
    assert 1.0 < change["right_hip"] < 6.0  # the adaptation is a few degrees
    assert change["right_hip"] == pytest.approx(change["right_ankle"], abs=1e-9)


def test_normative_outside_stance_and_blends(setting):
    bm, ref, _, ad = setting
    new = ad.reference
    for side, shift in (("right", 0.0), ("left", ref.phase_shift)):
        idx = [bm.index(f"{side}_{j}") for j in ("hip", "knee", "ankle")]
        for k in range(-1, ref.cycles):  # this leg's mid-swing (70-90 % of its cycle)
            u = np.linspace(0.71, 0.89, 37) + shift + k
            t = ref.cycle_start + u * PERIOD
            t = t[(t > ref.cycle_start) & (t < ref.cycle_end)]
            if t.size == 0:
                continue
            # q, v, a equal up to the rounding of quintic pieces h = 1/400 cycle long:
            # about 1e-13 |q| / h^d for derivative d
            h = PERIOD / 400
            for d, (x, y) in enumerate(zip(new(t), ref(t), strict=True)):
                assert np.abs(x[:, idx] - y[:, idx]).max() < 1e-12 * h**-d
    ends = np.array([ref.t0 - 0.1, ref.t0, ref.t_end, ref.t_end + 0.1])
    for d, (x, y) in enumerate(zip(new(ends), ref(ends), strict=True)):  # at rest
        assert np.abs(x - y).max() < 1e-12 * (PERIOD / 400) ** -d


def test_adapted_curve_is_c2(setting):
    _, _, _, ad = setting
    traj = ad.reference.trajectory
    c, h = np.asarray(traj.coeffs), np.diff(traj.breaks)[:, None]
    k = np.arange(6)
    ends = [  # position, velocity, acceleration at the end of each piece (local time h)
        np.einsum("mkn,mk->mn", c, h**k),
        np.einsum("mkn,mk->mn", c[:, 1:], k[1:] * h ** (k[1:] - 1)),
        np.einsum("mkn,mk->mn", c[:, 2:], k[2:] * (k[2:] - 1) * h ** (k[2:] - 2)),
    ]
    starts = [c[1:, 0], c[1:, 1], 2 * c[1:, 2]]
    hmin = float(h.min())
    for d in range(3):
        scale = max(1.0, float(np.abs(starts[d]).max()))
        gap = np.abs(ends[d][:-1] - starts[d]).max() / scale
        print(f"derivative {d}: largest jump {gap:.1e} (relative)")
        assert gap < 1e-12 * hmin**-d  # rounding only


def test_bad_input_is_one_clear_error(setting):
    bm, ref, belt, _ = setting
    with pytest.raises(ConfigError, match="symmetric gait reference"):
        adapt_to_belt(bm, SetPoint(bm.q_rest), belt)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="stance_end"):
        adapt_to_belt(bm, ref, belt, stance_end=0.9)
    with pytest.raises(BipedError, match="belt speed"):
        adapt_to_belt(bm, ref, -1.0)
    with pytest.raises(ConfigError, match="reference = 'belt'"):
        EnvironmentConfig(reference="belt").validate()
    with pytest.raises(ConfigError, match="reference"):
        EnvironmentConfig(pelvis="treadmill", reference="overground").validate()
    EnvironmentConfig(pelvis="treadmill", reference="belt").validate()


def test_run_config_reference_belt_adapts_the_gait(setting):
    from biped_pin.config import RunConfig
    from biped_pin.run import prepare

    bm, _, belt, _ = setting
    base = {"environment": {"pelvis": "treadmill"}, "gait": {"period": PERIOD, "cycles": 2}}
    plain = prepare(RunConfig.from_dict(base), model=bm)
    base["environment"]["reference"] = "belt"
    adapted = prepare(RunConfig.from_dict(base), model=bm)
    expected = adapt_to_belt(bm, plain.reference, belt).reference
    t = np.linspace(plain.reference.t0, plain.reference.t_end, 301)
    assert adapted.options["environment"].belt_speed == pytest.approx(belt, rel=1e-12)
    assert np.abs(adapted.reference(t)[0] - expected(t)[0]).max() < 1e-12
    assert np.abs(adapted.reference(t)[0] - plain.reference(t)[0]).max() > 0.03  # [rad]


def test_the_adaptation_is_stated_in_the_run_and_its_summary(setting):
    """The changed joint angles change every torque: the run's notes and summary say so."""
    from biped_pin.control import PDGravity
    from biped_pin.sim.closed_loop import simulate

    bm, ref, belt, _ = setting
    adapted = adapt_to_belt(bm, ref, belt, transition_lift=0.0)
    assert ref.adaptation == ""
    note = adapted.reference.adaptation
    assert f"{belt:.3g} m/s" in note
    hip = adapted.max_change_deg["right_hip"]
    assert f"right_hip {hip:.2f}" in note and "knee" not in note.split("[deg]:")[1]
    res = simulate(bm, adapted.reference, PDGravity(400.0, 40.0), duration=0.01, dt=5e-4)
    assert note in res.info.notes and note in res.summary().notes
    plain = simulate(bm, ref, PDGravity(400.0, 40.0), duration=0.01, dt=5e-4)
    assert not any("adapted" in n for n in plain.info.notes)
