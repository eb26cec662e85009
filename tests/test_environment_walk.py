"""Walking on the treadmill at 0 % support: the shipped normal gait (OpenSim table, 1.1 s).

Setting: pelvis ``treadmill`` (held horizontally and in pitch, free vertically), belt at the
gait's stride / period (1.15 m/s), heel and metatarsal-head contact points (the rigid Winter
foot has no toe joint: a rigid toe point props the trailing leg up by up to 4 cm at heel
strike, where a real forefoot flexes at the MTP joint), PD + gravity at the default bandwidth
gains with the stance feedforward -J^T F. Two references: the normative angles as prescribed
(``reference = "normative"``) and the treadmill-consistent one (``"belt"``,
:func:`biped_pin.gait.treadmill.adapt_to_belt`: the stance foot moves back at the belt speed).

Truths: the momentum balance over each steady cycle (impulse of the vertical ground force =
body weight x period, no support); the heel meets the belt when the gait table says (right heel
strike at 0 % of each cycle) and stance lasts about 60 % of the cycle (Perry 1992: 60-62 %);
the vertical force has the two humps of walking (loading and push-off above body weight, the
mid-stance trough below); the ankle plantarflexor moment peaks in late stance; the horizontal
ground force of mid and late stance within the +-0.2-0.25 body weights of walking (Winter 2009,
Table A.5's force-plate data: anterior-posterior peaks about 0.2 W); the per-kg stance moments
against the Schwartz 2008 band (mean +- 2 SD) - the fraction of 0-60 % of the cycle inside.

A third run ("soft") takes the belt reference with the softer heel strike
(``feedforward="stance+inertial"``, ``stance_lag`` 50 ms: :mod:`biped_pin.control.feedforward`):
the swing leg's inertial feedforward removes its lag in terminal swing, and the stance
feedforward builds up over the first tens of ms of contact, so the loaded knee yields.
A fourth run ("lift") adds the belt reference's double-support options
(:data:`~biped_pin.gait.treadmill.DOUBLE_SUPPORT_WALK`: the stance law from 2 % before heel
strike, the trailing foot lifted by half of its gap to the leading heel): loading F_z 1.53 ->
1.26 W, fractions hip 0.58, knee 0.68, ankle 0.61, the hip's largest torque 145 -> 281 N m
(in terminal swing).

Measured (3 cycles, dt 0.5 ms, both legs, every cycle): fractions inside the band, normative
hip 0.13, knee 0.16, ankle 0.26; belt hip 0.46, knee 0.48, ankle 0.61; soft hip 0.55,
knee 0.68, ankle 0.68. The normative
reference slips (the stance foot moves back at 1.5 / 1.1 / 1.5 m/s relative to the hip
against the belt's 1.15): horizontal forces up to 1.6 W. The belt reference removes the slip
of mid and late stance (|F_y| <= 0.24 W from 15 % on, normative 1.0 W); what remains is the
heel-strike impact of a rigid, lagging swing leg (docs/environment.md). The floors asserted
below are measured lower bounds, not a claim of normal kinetics.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

import biped_pin
from biped_pin.config import bandwidth_gains
from biped_pin.control.laws import PDGravity
from biped_pin.environment import FOOT_GROUND, Environment, gait_belt_speed
from biped_pin.gait.normative import gait_reference
from biped_pin.gait.treadmill import DOUBLE_SUPPORT_WALK, adapt_to_belt
from biped_pin.inverse.normative import load_moment_power_band

PERIOD = 1.1
CYCLES = 3


STANCE_LAG = 0.05
"""[s] the stance feedforward's lag of the "soft" run (a muscle's electromechanical delay,
about 50 ms: Cavanagh & Komi 1979)."""


@pytest.fixture(scope="module", params=["normative", "belt", "soft", "lift"])
def walk(request):
    return _walk(request.param)


_RUNS: dict[str, object] = {}


def _walk(reference: str):
    if reference not in _RUNS:
        bm = biped_pin.load_model()
        ref = gait_reference(bm, period=PERIOD, cycles=CYCLES)
        belt = gait_belt_speed(bm, PERIOD)
        if reference == "lift":  # the belt reference with its double-support options
            ref = adapt_to_belt(bm, ref, belt, **DOUBLE_SUPPORT_WALK).reference
        elif reference != "normative":
            ref = adapt_to_belt(bm, ref, belt).reference
        kp, kv = bandwidth_gains(bm)
        env = Environment(pelvis="treadmill", belt_speed=belt, foot_points=("heel", "mtp"))
        if reference == "frictionless":  # the soft run on a belt without friction
            frictionless = replace(FOOT_GROUND, mu_static=0.0, mu_dynamic=0.0, mu_viscous=0.0)
            env = replace(env, contact=frictionless)
        law = PDGravity(kp, kv, feedforward="stance")
        if reference in ("soft", "lift", "frictionless"):  # the softer heel strike
            law = PDGravity(kp, kv, feedforward="stance+inertial", stance_lag=STANCE_LAG)
        _RUNS[reference] = biped_pin.simulate(bm, ref, law, environment=env)
    return _RUNS[reference]


def _cycles(r):
    g = r.info.gait
    return [g.cycle(k) for k in range(g.cycles)]


def _trapezoid(t, y, a, b):
    sel = (t >= a - 1e-12) & (t <= b + 1e-12)
    return float(np.trapezoid(y[sel], t[sel]))


def test_vertical_impulse_over_each_cycle_is_body_weight_times_period(walk):
    rec = walk.environment
    up = rec.vertical_total + rec.support
    errors = []
    for a, b in _cycles(walk):
        impulse = _trapezoid(walk.t, up, a, b)
        errors.append(impulse / (rec.body_weight * (b - a)) - 1.0)
    print("impulse / (W T) - 1 per cycle:", np.round(errors, 5))
    assert np.abs(errors).max() < 0.01


def test_gait_events_from_the_ground_force_match_the_gait_table(walk):
    events = walk.gait_events()
    right = events["right"]
    assert right.threshold == 20.0
    starts = np.array([a for a, _ in _cycles(walk)])
    strikes = np.array(right.heel_strikes)
    nearest = np.array([strikes[np.argmin(np.abs(strikes - s))] for s in starts])
    print("right heel strike - cycle start [% of the cycle]:", 100 * (nearest - starts) / PERIOD)
    # the belt reference turns the leg back by 2.3 deg at heel strike (its mean over stance is
    # zero): the heel is 1.3 cm lower and meets the belt about 2 % of the cycle earlier; with
    # the inertial feedforward the swing leg no longer lags that reference: 3.6 % earlier
    # (with the double-support options 3.3 %)
    early = 0.04 if walk.info.environment["scenario"]["feedforward"] != "stance" else 0.03
    assert np.abs(nearest - starts).max() < early * PERIOD
    # the cycles' stances (a heel strike of the start transition may be a brief touch)
    stance = [s for h, s in zip(right.heel_strikes, right.stance_percent, strict=False)
              if s > 0 and h > starts[0] - 0.05 * PERIOD]  # fmt: skip
    print("right stance % per cycle:", np.round(stance, 1))
    assert all(50.0 < s < 66.0 for s in stance)  # normative 55.9, belt 60.5, soft 61.8, lift 62.7
    # the left foot strikes half a cycle later
    left = np.array(events["left"].heel_strikes)
    half = starts + 0.5 * PERIOD
    assert np.abs([left[np.argmin(np.abs(left - h))] - h for h in half]).max() < early * PERIOD


def test_vertical_force_has_two_humps_and_ankle_peaks_in_late_stance(walk):
    rec = walk.environment
    _, fz, _ = rec.foot("right")
    ankle = walk.anatomical_moments()["right_ankle"]
    for a, b in _cycles(walk):
        pct = 100.0 * (walk.t - a) / (b - a)
        early = (pct >= 0) & (pct < 25)
        mid = (pct >= 15) & (pct < 40)
        late = (pct >= 35) & (pct < 60)
        first, trough, second = fz[early].max(), fz[mid].min(), fz[late].max()
        w = rec.body_weight
        print(f"Fz/W hump {first / w:.2f}, trough {trough / w:.2f}, hump {second / w:.2f}")
        assert first > w and second > w and trough < 0.9 * w
        stance = (pct >= 0) & (pct < 62)
        peak_pct = pct[stance][np.argmax(ankle[stance])]
        assert 40.0 < peak_pct < 60.0  # plantarflexor peak in late stance (normal: ~48 %)


def _band_fractions(walk) -> dict[str, float]:
    band = load_moment_power_band()
    mass = 75.0
    moments = walk.anatomical_moments()
    pct = band.cycle_pct
    stance = pct <= 60.0
    inside: dict[str, list[float]] = {"hip": [], "knee": [], "ankle": []}
    for side, shift in (("right", 0.0), ("left", 0.5)):
        for a, _ in _cycles(walk):
            start = a + shift * PERIOD
            if start + PERIOD > walk.t[-1]:
                continue
            ts = start + pct / 100.0 * PERIOD
            for joint in inside:
                m = np.interp(ts, walk.t, moments[f"{side}_{joint}"]) / mass
                mean, sd = band.moment[joint]
                ok = np.abs(m - mean) <= 2.0 * sd
                inside[joint].append(float(ok[stance].mean()))
    return {j: float(np.mean(v)) for j, v in inside.items()}


def test_stance_moments_against_schwartz_2008_band():
    kinds = ("normative", "belt", "soft", "lift")
    normative, belt, soft, lift = (_band_fractions(_walk(k)) for k in kinds)
    print("fraction of stance inside Schwartz 2008 +- 2 SD, normative:", normative)
    print("                                                  belt:", belt)
    print("                                                  soft:", soft)
    print("                                                  lift:", lift)
    assert normative["ankle"] > 0.2 and normative["knee"] > 0.1 and normative["hip"] > 0.08
    assert belt["ankle"] > 0.55 and belt["knee"] > 0.42 and belt["hip"] > 0.4
    assert all(belt[j] > normative[j] + 0.2 for j in belt)
    # the softer heel strike: hip and knee inside over more than half of stance
    assert soft["hip"] > 0.5 and soft["knee"] > 0.6 and soft["ankle"] > 0.6
    assert soft["knee"] > belt["knee"] + 0.1
    # the double-support options keep them (hip 0.58, knee 0.68, ankle 0.61)
    assert lift["hip"] > 0.5 and lift["knee"] > 0.6 and lift["ankle"] > 0.6


def _trial_horizontal_peak() -> float:
    """Largest |anterior-posterior force| / body weight of either force plate of the shipped
    OpenSim trial subject01_walk1 (72.6 kg) while loaded (> 20 N)."""
    from importlib.resources import files

    path = files("biped_pin") / "data" / "opensim_subject01" / "subject01_walk1_grf.mot"
    d = np.genfromtxt(str(path), skip_header=6, names=True)
    peaks = []
    for p in ("", "1_"):
        loaded = d[f"{p}ground_force_vy"] > 20.0
        peaks.append(np.abs(d[f"{p}ground_force_vx"][loaded]).max() / (72.6 * 9.81))
    return float(max(peaks))


def test_belt_reference_removes_the_slip_of_mid_and_late_stance():
    w = _walk("belt").environment.body_weight
    walking = _trial_horizontal_peak()  # 0.195
    peaks = {}
    for kind in ("normative", "belt", "soft", "lift"):
        r = _walk(kind)
        fy, _, _ = r.environment.foot("right")
        a, b = _cycles(r)[1]
        pct = 100.0 * (r.t - a) / (b - a)
        peaks[kind] = [float(np.abs(fy[(pct >= lo) & (pct < hi)]).max() / w)
                       for lo, hi in ((0, 15), (15, 62))]  # fmt: skip
    print("max |F_y| / W at loading (0-15 %), mid and late stance (15-62 %):", peaks)
    print(f"walking (subject01_walk1 force plates): {walking:.3f}")
    assert 0.15 < walking < 0.25
    assert peaks["belt"][1] < 1.5 * walking  # 0.24 W
    assert peaks["normative"][1] > 4.0 * walking  # the slip against the belt
    assert peaks["belt"][0] < 0.6 * peaks["normative"][0]
    # the softer heel strike: the loading slip halves, mid and late stance stay near walking's
    assert peaks["soft"][0] < 0.5 * peaks["belt"][0]
    assert peaks["soft"][1] < 2.0 * walking
    # the double-support options: the heel lands moving with the belt (0.23 W at loading)
    assert peaks["lift"][0] < 1.5 * walking and peaks["lift"][1] < 1.5 * walking


def test_softer_heel_strike_lowers_the_loading_peak():
    """The loading hump of F_z: the belt reference's impact (1.74 W) against the soft run's,
    towards walking's 1.1-1.3 W (subject01_walk1's plates: 1.13 W)."""
    peaks = {}
    for kind in ("belt", "soft", "lift"):
        r = _walk(kind)
        _, fz, _ = r.environment.foot("right")
        loading = []
        for a, b in _cycles(r):
            pct = 100.0 * (r.t - a) / (b - a)
            loading.append(fz[(pct >= 0) & (pct < 25)].max() / r.environment.body_weight)
        peaks[kind] = max(loading)
    print("loading peak of F_z / W:", peaks)
    assert peaks["soft"] < 1.6 < peaks["belt"]
    # the feet's gap in double support closed by half (DOUBLE_SUPPORT_WALK): walking's hump
    assert 1.1 < peaks["lift"] < 1.3 < peaks["soft"]


def test_double_support_options_cost_a_terminal_swing_hip_peak():
    """What the double-support options cost: the hip's largest limb-side torque of the steady
    cycles moves from loading or toe-off (soft, 145 N m) to terminal swing (the stance law
    from 2 % before heel strike turns the swing leg back fast: 281 N m)."""
    peaks = {}
    for kind in ("soft", "lift"):
        r = _walk(kind)
        j = r.index("right_hip")
        a, b = _cycles(r)[0][0], _cycles(r)[-1][1]
        sel = (r.t > a) & (r.t < b)
        k = int(np.argmax(np.abs(r.tau[sel, j])))
        peaks[kind] = (abs(float(r.tau[sel, j][k])), float(((r.t[sel][k] - a) / PERIOD) % 1))
    print("largest |right hip torque| [N m] and its phase:", peaks)
    assert peaks["lift"][0] > 1.5 * peaks["soft"][0]
    assert 0.9 < peaks["lift"][1] < 1.0  # terminal swing


def test_start_transition_lands_no_harder_than_the_steady_cycles():
    """The start transition (rest -> gait over one period) against the steady cycles of the
    same run (soft setting). Without the belt reference's transition lift the body dropped
    onto the left foot at 0.7 s (2.07 W; the left hip 1208 N m); with it the largest vertical
    foot force of the start transition is below the steady cycles' (1.21 < 1.53 W). What
    remains above the steady torques in the transitions is the feet slipping on the running
    belt (standing at t = 0 on a 1.15 m/s belt: friction (0.8 + 0.5 x 1.15) x 0.5 W per foot,
    the hip 467 N m): on the same belt without friction every joint's largest torque in the
    transitions is within 5 % of the steady cycles' (hip 148 / 206, knee 73 / 87, ankle
    95.3 / 94.8 N m)."""
    peaks = {}
    for kind in ("soft", "frictionless"):
        r = _walk(kind)
        g = r.info.gait
        a, b = g.cycle(0)[0], g.cycle(g.cycles - 1)[1]
        parts = {"start": r.t < a, "steady": (r.t >= a) & (r.t < b), "end": r.t >= b}
        fz = r.environment.grf_fz.max(axis=1) / r.environment.body_weight
        peaks[kind] = {p: {"F_z": float(fz[sel].max())} for p, sel in parts.items()}
        for joint in ("hip", "knee", "ankle"):
            cols = [r.index(f"{s}_{joint}") for s in ("right", "left")]
            tau = np.abs(r.tau[:, cols]).max(axis=1)
            for p, sel in parts.items():
                peaks[kind][p][joint] = float(tau[sel].max())
    print("largest F_z [W] and |tau| [N m] per part of the run:", peaks)
    soft = peaks["soft"]
    assert soft["start"]["F_z"] < soft["steady"]["F_z"]
    free = peaks["frictionless"]
    for joint in ("hip", "knee", "ankle"):
        for p in ("start", "end"):
            assert free[p][joint] < 1.05 * free["steady"][joint], (joint, p)
    # what the friction adds, by hand at t = 0: the feet at rest on the belt slip at its
    # speed, F_y = -F_z (mu_d + mu_v v) (Hollars' law beyond v_t, mu_s = mu_d), and the hip
    # holds that force's moment about it, the contact on the belt under the hip (FK)
    import pinocchio as pin

    r = _walk("soft")
    bm = biped_pin.load_model()
    law, v = FOOT_GROUND, gait_belt_speed(bm, PERIOD)
    fy, fz, cop = (x[0, 0] for x in (r.environment.grf_fy, r.environment.grf_fz,
                                     r.environment.cop_y))  # fmt: skip
    assert fy == pytest.approx(-fz * (law.mu_dynamic + law.mu_viscous * v), rel=1e-6)
    data = bm.model.createData()
    pin.framesForwardKinematics(bm.model, data, r.q[0])
    hip = data.oMi[bm.roles["right_hip"].joint_id].translation
    z = min(data.oMf[bm.model.getFrameId(f"right_{k}")].translation[2] for k in ("heel", "mtp"))
    moment = (cop - hip[1]) * fz - (z - hip[2]) * fy  # [N m] about +x
    tau = float(r.tau[0, r.index("right_hip")]) * bm.roles["right_hip"].sign
    print(f"t = 0: hip {tau:.1f} N m, moment of the slipping foot's force {moment:.1f} N m")
    assert abs(tau) > 3.0 * soft["steady"]["hip"]  # 467 N m against 145
    assert tau == pytest.approx(-moment, rel=0.02)  # the leg's own weight and deflection aside
