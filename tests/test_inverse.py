"""Inverse dynamics checked against physics written here, independently of the package.

- zero ground force and a still pelvis: the fixed-base RNEA of the same kinematics;
- a moving pelvis with a foot load: a planar Newton-Euler recursion written out below;
- a static one-foot pose with the centre of pressure under the centre of mass: the statics of
  the segments below each joint and the ground force's lever arm, and a zero pelvis residual;
- forward consistency: ABA with the computed torques (and residual) and the measured loads
  gives back the accelerations;
- the work-energy theorem: the joints' work equals the legs' change of energy.
"""

from __future__ import annotations

import math
from types import MappingProxyType

import numpy as np
import pinocchio as pin
import pytest

import biped_pin
from biped_pin.inverse import (
    FootLoad,
    GaitTrial,
    InverseOptions,
    InverseResult,
    floating_biped,
    inverse_dynamics,
    load_trial,
    sizing_table,
    spatial_loads,
)
from biped_pin.inverse.commands import example_paths
from biped_pin.inverse.trial import GAIT2354_HEIGHT
from biped_pin.model.subject import Subject

SUBJECT = Subject(mass=72.6, height=1.8)
# Winter 2009, Table 4.1 (HAT, greater trochanter to glenohumeral joint) and Fig. 4.1
HAT_MASS = 0.678 * SUBJECT.mass
HAT_LENGTH = (0.818 - 0.530) * SUBJECT.height
HAT_COM = 0.626 * HAT_LENGTH
HAT_INERTIA = HAT_MASS * (0.496 * HAT_LENGTH) ** 2
KINDS = ("hip", "knee", "ankle")


@pytest.fixture(scope="module")
def human() -> biped_pin.BipedModel:
    return biped_pin.load_model(subject=SUBJECT, armature=0.0)


@pytest.fixture(scope="module")
def example_result(human: biped_pin.BipedModel) -> InverseResult:
    """Inverse dynamics of the shipped gait-lab example (72.6 kg, 1.8 m)."""
    trial = load_trial(*example_paths(), pelvis_scale=SUBJECT.height / GAIT2354_HEIGHT)
    return inverse_dynamics(human, trial)


def _synthetic(
    human: biped_pin.BipedModel, *, pelvis: bool, force: tuple[float, float, float] = (0, 0, 0)
) -> GaitTrial:
    t = np.arange(0.0, 2.0 + 1e-9, 1.0 / 200.0)
    w = 2.0 * math.pi * 0.9
    angles = {}
    for k, side in enumerate(("right", "left")):
        phase = math.pi * k
        angles[f"{side}_hip"] = 0.1 + 0.35 * np.sin(w * t + phase)
        angles[f"{side}_knee"] = 0.6 + 0.4 * np.sin(w * t + phase + 1.0)
        angles[f"{side}_ankle"] = 0.05 + 0.2 * np.sin(w * t + phase + 2.0)
    pel = None
    if pelvis:
        pel = np.column_stack(
            [
                1.2 * t + 0.03 * np.sin(2 * w * t),
                0.95 + 0.025 * np.cos(2 * w * t),
                0.08 * np.sin(w * t + 0.3),
            ]
        )
    f = np.tile(np.asarray(force, float), (t.size, 1))
    cop = np.column_stack([0.1 + 0 * t, 0.3 + 0.2 * t, 0.01 * np.sin(w * t)])
    free = np.tile([0.5, 1.5, 4.0], (t.size, 1)) * (np.linalg.norm(force) > 0)
    zero = np.zeros((t.size, 3))
    loads = {
        "right": FootLoad(time=t, force=f, point=cop, moment=free),
        "left": FootLoad(time=t, force=zero, point=zero, moment=zero),
    }
    return GaitTrial("synthetic", t, pel, MappingProxyType(angles), MappingProxyType(loads))


def test_zero_force_still_pelvis_is_the_fixed_base_rnea(human) -> None:
    res = inverse_dynamics(human, _synthetic(human, pelvis=False))
    expected = np.array(
        [
            pin.rnea(human.model, human.data, q, v, a)
            for q, v, a in zip(res.q, res.v, res.a, strict=True)
        ]
    )
    assert np.max(np.abs(expected)) > 5.0  # a real motion, not a trivial one
    np.testing.assert_allclose(res.tau, expected, rtol=0, atol=1e-10)
    for role, r in human.roles.items():  # reported extensor-positive moment = -sign * tau
        np.testing.assert_allclose(res.moments[role], -r.sign * expected[:, r.index], atol=1e-10)


def _cross(a: np.ndarray, b: np.ndarray) -> float:
    return float(a[0] * b[1] - a[1] * b[0])


def _rot(phi: float) -> np.ndarray:
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]])


_J = np.array([[0.0, -1.0], [1.0, 0.0]])  # d/dphi R(phi) = J R(phi)


def _leg_newton_euler(human, side, base, q, v, a, f_ext, p_ext, t_ext):
    """Planar Newton-Euler of one leg in the (y, z) plane; returns (tau, hip force, hip point).

    ``base`` = (p0 (2,), tilt, tilt rate, tilt acceleration, p0 acceleration (2,)).
    """
    p0, phi, om, al, acc = base
    g = np.array([0.0, human.model.gravity.linear[2]])
    p, a_p = np.array(p0, float), np.array(acc, float)
    links = []
    for kind in KINDS:
        role = human.roles[f"{side}_{kind}"]
        jid = role.joint_id
        placement = human.model.jointPlacements[jid]
        assert np.allclose(placement.rotation, np.eye(3))  # the recursion assumes it
        s = placement.translation[1:]
        rs = _rot(phi) @ s
        p, a_p = p + rs, a_p + al * (_J @ rs) - om**2 * rs
        phi, om, al = phi + q[role.index], om + v[role.index], al + a[role.index]
        inertia = human.model.inertias[jid]
        rc = _rot(phi) @ inertia.lever[1:]
        links.append(
            dict(
                joint=p.copy(),
                com=p + rc,
                acc=a_p + al * (_J @ rc) - om**2 * rc,
                alpha=al,
                m=inertia.mass,
                I=inertia.inertia[0, 0],
            )
        )
    tau = {}
    F_next, M_next, p_next = np.zeros(2), 0.0, None
    for i in reversed(range(3)):
        L = links[i]
        fe = f_ext if i == 2 else np.zeros(2)
        te = t_ext if i == 2 else 0.0
        F = L["m"] * (L["acc"] - g) + F_next - fe
        c = L["com"]
        M = L["I"] * L["alpha"] + M_next - _cross(L["joint"] - c, F) - _cross(p_ext - c, fe) - te
        if p_next is not None:
            M += _cross(p_next - c, F_next)
        tau[KINDS[i]] = M
        F_next, M_next, p_next = F, M, L["joint"]
    return tau, F_next, links[0]["joint"]


def test_moving_pelvis_with_a_foot_load_is_newton_euler_by_hand(human) -> None:
    trial = _synthetic(human, pelvis=True, force=(15.0, 120.0, 650.0))
    res = inverse_dynamics(human, trial)
    g = np.array([0.0, human.model.gravity.linear[2]])
    worst = 0.0
    for k in range(0, res.time.size, 7):
        p0, tilt = res.pelvis[k, :2], res.pelvis[k, 2]
        om, al, acc = res.pelvis_v[k, 2], res.pelvis_a[k, 2], res.pelvis_a[k, :2]
        load = res.loads["right"]
        base = (p0, tilt, om, al, acc)
        F_root = np.zeros(2)
        M_root = 0.0
        for side in ("right", "left"):
            if side == "right":
                f, p, t_x = load.force[k, 1:], load.point[k, 1:], load.moment[k, 0]
            else:
                f, p, t_x = np.zeros(2), np.zeros(2), 0.0
            tau, F_hip, p_hip = _leg_newton_euler(
                human, side, base, res.q[k], res.v[k], res.a[k], f, p, t_x
            )
            for kind in KINDS:
                got = res.tau[k, human.index(f"{side}_{kind}")]
                worst = max(worst, abs(got - tau[kind]))
            F_root += F_hip
            M_root += tau["hip"] + _cross(p_hip - p0, F_hip)
        d = _rot(tilt) @ np.array([0.0, HAT_COM])
        a_hat = acc + al * (_J @ d) - om**2 * d
        F_root += HAT_MASS * (a_hat - g)
        M_root += HAT_INERTIA * al + _cross(d, HAT_MASS * (a_hat - g))
        np.testing.assert_allclose(res.residual[k, :2], F_root, rtol=0, atol=1e-8)
        assert abs(res.residual[k, 2] - M_root) < 1e-8
    assert worst < 1e-9
    assert np.max(np.abs(res.tau)) > 50.0


def test_static_one_foot_pose_gives_the_analytic_moments(human) -> None:
    t = np.linspace(0.0, 1.0, 101)
    angles = {"right_hip": 0.15, "right_knee": 0.25, "right_ankle": -0.05}
    angles |= {"left_hip": -0.3, "left_knee": 0.7, "left_ankle": 0.1}
    pelvis = (0.2, 0.92, 0.06)
    g = np.array([0.0, human.model.gravity.linear[2]])
    # segment centres of mass and joint points by trigonometry
    points: dict[str, np.ndarray] = {}
    masses: dict[str, float] = {}
    for side in ("right", "left"):
        p, phi = np.array(pelvis[:2]), pelvis[2]
        for kind in KINDS:
            role = human.roles[f"{side}_{kind}"]
            p = p + _rot(phi) @ human.model.jointPlacements[role.joint_id].translation[1:]
            phi += role.offset + role.sign * angles[f"{side}_{kind}"]
            inertia = human.model.inertias[role.joint_id]
            points[f"{side}_{kind}_joint"] = p
            points[f"{side}_{kind}_com"] = p + _rot(phi) @ inertia.lever[1:]
            masses[f"{side}_{kind}"] = inertia.mass
    points["hat"] = np.array(pelvis[:2]) + _rot(pelvis[2]) @ np.array([0.0, HAT_COM])
    masses["hat"] = HAT_MASS
    total = sum(masses.values())
    assert total == pytest.approx(SUBJECT.mass, rel=1e-12)  # Winter's fractions sum to 1
    com = sum(masses[n] * points["hat" if n == "hat" else f"{n}_com"] for n in masses) / total
    weight = -total * g[1]
    cop = np.array([com[0], -0.01])  # under the centre of mass, on the ground
    n = t.size
    loads = {
        "right": FootLoad(
            t,
            np.tile([0.0, 0.0, weight], (n, 1)),
            np.tile([0.02, cop[0], cop[1]], (n, 1)),
            np.tile([0.0, 0.0, 3.0], (n, 1)),  # free moment about the vertical: no effect
        ),
        "left": FootLoad(t, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))),
    }
    trial = GaitTrial(
        "static",
        t,
        np.tile(pelvis, (n, 1)),
        MappingProxyType({r: np.full(n, a) for r, a in angles.items()}),
        MappingProxyType(loads),
    )
    res = inverse_dynamics(human, trial, options=InverseOptions(cutoff=None))
    F = np.array([0.0, weight])
    for side in ("right", "left"):
        below: list[str] = []
        for kind in reversed(KINDS):
            below.append(f"{side}_{kind}")
            j = points[f"{side}_{kind}_joint"]
            expected = -sum(_cross(points[f"{b}_com"] - j, masses[b] * g) for b in below)
            if side == "right":
                expected -= _cross(cop - j, F)
            got = res.tau[:, human.index(f"{side}_{kind}")]
            np.testing.assert_allclose(got, expected, rtol=0, atol=1e-9)
    # the whole body in equilibrium: nothing is left for the pelvis
    np.testing.assert_allclose(res.residual, 0.0, atol=1e-9)
    # standing on the right leg, the weight in front of its ankle: a plantarflexor moment
    assert res.moments["right_ankle"][0] == pytest.approx(
        -res.tau[0, human.index("right_ankle")], abs=1e-12
    )


def test_forward_dynamics_with_the_computed_torques_gives_back_the_accelerations(
    human, example_result
) -> None:
    res = example_result
    fb = floating_biped(human, body_mass=SUBJECT.mass, height=SUBJECT.height)
    worst = 0.0
    for k in range(res.time.size):
        q = fb.configuration(res.pelvis[k], res.q[k])
        v = fb.configuration(res.pelvis_v[k], res.v[k])
        a = fb.configuration(res.pelvis_a[k], res.a[k])
        tau = fb.configuration(res.residual[k], res.tau[k])
        loads = res.loads
        fext = spatial_loads(
            fb, q, {s: (ld.force[k], ld.point[k], ld.moment[k]) for s, ld in loads.items()}
        )
        worst = max(worst, float(np.max(np.abs(pin.aba(fb.model, fb.data, q, v, tau, fext) - a))))
    assert worst < 1e-8


def test_joint_work_equals_the_change_of_leg_energy(human) -> None:
    res = inverse_dynamics(
        human, _synthetic(human, pelvis=False), options=InverseOptions(rate=2000.0)
    )
    table = sizing_table(res)
    work = sum(
        table.row(r, "all").positive_work + table.row(r, "all").negative_work for r in res.roles
    )

    def energy(k: int) -> float:
        q, v = res.q[k], res.v[k]
        return float(
            pin.computeKineticEnergy(human.model, human.data, q, v)
            + pin.computePotentialEnergy(human.model, human.data, q)
        )

    change = energy(-1) - energy(0)
    scale = sum(abs(table.row(r, "all").negative_work) for r in res.roles)
    assert scale > 10.0
    assert work == pytest.approx(change, abs=1e-5 * scale)


# --- the shipped example trial against published normative data (Schwartz et al. 2008) ---


def _stance_curve(res: InverseResult, role: str, what: str = "moments"):  # type: ignore[no-untyped-def]
    """(percent, value per kg) of the complete stance of that foot inside the trial."""
    side = role.split("_")[0]
    pct = res.cycle_percent(side)
    values = res.per_kg(what)[role]
    ev = res.events[side]
    start = ev.heel_strikes[0] if side == "right" else ev.heel_strikes[0] - ev.stride_time()
    sel = (res.time >= start) & res.stance[side]
    return pct[sel], values[sel]


def test_example_events_come_from_the_force_plates(example_result) -> None:
    from biped_pin.io import read_storage

    grf = read_storage(example_paths()[1])
    for side, column in (("right", "ground_force_vy"), ("left", "1_ground_force_vy")):
        fz = grf.column(column)
        first_loaded = grf.time[np.flatnonzero((fz[1:] > 20.0) & (fz[:-1] <= 20.0)) + 1]
        hs = np.asarray(example_result.events[side].heel_strikes)
        assert hs.size == first_loaded.size == 2
        assert np.all((hs <= first_loaded) & (hs >= first_loaded - 1.0 / 500.0))
        # adults at comfortable speed: stance about 60-65 % of the cycle
        assert all(58.0 < s < 67.0 for s in example_result.events[side].stance_percent)


def test_example_stance_features_and_peaks_are_those_of_walking(example_result) -> None:
    from biped_pin.inverse.normative import load_moment_power_band

    res, band = example_result, load_moment_power_band()
    for side in ("right", "left"):
        stance_end = float(np.mean(res.events[side].stance_percent))
        for kind in KINDS:
            pct, m = _stance_curve(res, f"{side}_{kind}")
            early, late = pct < 0.4 * stance_end, pct > 0.6 * stance_end
            mean, sd = band.moment[kind]
            if kind == "ankle":  # plantarflexor peak in late stance
                i = int(np.argmax(m))
                assert pct[i] > 0.6 * stance_end
                peak, j = float(m[i]), int(np.argmax(mean))
            elif kind == "hip":  # extensor early, flexor late
                assert m[early].max() > 0.3 and m[late].min() < -0.2
                peak, j = float(m[early].max()), int(np.argmax(mean[band.cycle_pct < 25]))
            else:  # knee extensor in early stance
                assert m[early].max() > 0.2
                assert 5.0 < pct[early][int(np.argmax(m[early]))] < 25.0
                peak, j = float(m[early].max()), int(np.argmax(mean[band.cycle_pct < 25]))
            # the peak lies within the normative population's spread (mean +- 3 SD)
            assert abs(peak - mean[j]) < 3.0 * sd[j], (side, kind, peak, mean[j], sd[j])
            # and the stance curve has the normative shape (correlation with the mean)
            keep = band.cycle_pct <= min(pct.max(), 60.0)
            keep &= band.cycle_pct >= pct.min()
            ours = np.interp(band.cycle_pct[keep], np.sort(pct), m[np.argsort(pct)])
            assert np.corrcoef(ours, mean[keep])[0, 1] > 0.8, (side, kind)
        # the push-off: ankle power generation peaks late in stance
        pct, p = _stance_curve(res, f"{side}_ankle", "powers")
        assert p.max() > 1.0 and pct[int(np.argmax(p))] > 0.75 * stance_end


def test_example_residual_is_small_against_body_weight(example_result) -> None:
    weight = example_result.body_mass * 9.81
    rms = np.sqrt(np.mean(example_result.residual**2, axis=0))
    # motion and forces agree: the pelvis needs < 10 % body weight and < 0.1 BW x 1 m
    assert rms[0] < 0.1 * weight and rms[1] < 0.1 * weight and rms[2] < 0.1 * weight
