"""The shipped biped and third-party robots load with the paper's geometry and conventions."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

import biped_pin
from biped_pin import dynamics
from biped_pin.model.joint_map import ROLES

ROOT = Path(__file__).resolve().parents[1]


def test_generated_urdf_is_up_to_date() -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "gen_urdf.py"), "--check"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


def test_xacro_and_urdf_give_the_same_model(human: biped_pin.BipedModel, rng) -> None:
    biped = human
    from_xacro = biped_pin.load_model(ROOT / "urdf" / "biped.urdf.xacro")
    q = rng.uniform(-1, 1, 6)
    np.testing.assert_allclose(
        dynamics.mass_matrix(from_xacro, q), dynamics.mass_matrix(biped, q), atol=1e-14
    )


def _frame(bm: biped_pin.BipedModel, q: np.ndarray, name: str) -> np.ndarray:
    import pinocchio as pin

    data = bm.model.createData()
    pin.framesForwardKinematics(bm.model, data, q)
    return data.oMf[bm.model.getFrameId(name)].translation.copy()


# Winter 2009 foot (independent of the parameter file): Fig. 4.1 foot length 0.152 H and ankle
# height 0.039 H; Table A.1 markers: ankle 0.244, metatarsal head 0.701 of the foot length from
# the heel. Winter's foot segment (Table 4.1) runs ankle -> metatarsal head.
FOOT, ANKLE_HEIGHT, ANKLE_FROM_HEEL, MTP_FROM_HEEL = 0.152, 0.039, 0.244, 0.701


def test_shipped_biped_follows_the_paper(human: biped_pin.BipedModel) -> None:
    biped = human
    params = yaml.safe_load((ROOT / "urdf" / "biped_params.yaml").read_text())
    H, M = params["subject"]["height"], params["subject"]["mass"]
    L = 0.5 * params["subject"]["hip_width_fraction"] * H
    assert set(biped.roles) == set(ROLES)
    assert set(biped.joint_names) == set(ROLES)
    pts = dynamics.forward_kinematics(biped, np.zeros(6))
    seg = params["segments"]
    foot = np.hypot((MTP_FROM_HEEL - ANKLE_FROM_HEEL) * FOOT, ANKLE_HEIGHT) * H
    lengths = [seg[s]["length_fraction"] * H for s in ("thigh", "shank")] + [foot]
    for side, x in (("right", L), ("left", -L)):
        p = pts[side]
        np.testing.assert_allclose(p["hip"], [x, 0, 0], atol=1e-15)
        np.testing.assert_allclose(p["knee"], [x, 0, -lengths[0]], atol=1e-15)
        np.testing.assert_allclose(p["ankle"], [x, 0, -lengths[0] - lengths[1]], atol=1e-15)
        # the paper's hanging foot (q = 0) points its ankle -> metatarsal-head line down
        mtp = _frame(biped, np.zeros(6), f"{side}_mtp")
        np.testing.assert_allclose(mtp, [x, 0, -sum(lengths)], atol=1e-12)
    total = sum(seg[s]["mass_fraction"] * M for s in seg) * 2
    assert sum(i.mass for i in biped.model.inertias) == pytest.approx(total, rel=1e-12)
    np.testing.assert_array_equal(biped.armature, params["armature"])
    np.testing.assert_allclose(biped.model.gravity.linear, [0, 0, -params["gravity"]])


def test_foot_is_winters_segment_with_heel_mtp_and_toe_on_a_flat_sole(biped, rng) -> None:
    """Standing (anatomical zero): the sole points lie level, 0.039 H below the ankle, heel
    0.244 x 0.152 H behind it, toe 0.152 H ahead of the heel; the foot's COM sits half-way along
    ankle -> metatarsal head and its inertia about the ankle is m (0.690 L)^2, Winter's
    proximal radius of gyration (Table 4.1), a check independent of the COM radius 0.475."""
    H, M = 1.75, 75.0
    for side in ("right", "left"):
        q = biped.q_rest.copy()
        ankle = dynamics.forward_kinematics(biped, q)[side]["ankle"]
        heel, mtp, toe = (_frame(biped, q, f"{side}_{n}") - ankle for n in ("heel", "mtp", "toe"))
        for point in (heel, mtp, toe):
            assert point[2] == pytest.approx(-ANKLE_HEIGHT * H, abs=1e-12)
        assert heel[1] == pytest.approx(-ANKLE_FROM_HEEL * FOOT * H, abs=1e-12)
        assert toe[1] - heel[1] == pytest.approx(FOOT * H, abs=1e-12)
        assert mtp[1] - heel[1] == pytest.approx(MTP_FROM_HEEL * FOOT * H, abs=1e-12)
        # the joint map's foot frame is the toe
        np.testing.assert_allclose(dynamics.forward_kinematics(biped, q)[side]["toe"] - ankle, toe)
        # inertia about the ankle from the mass matrix: M[ankle, ankle] - armature
        i = biped.index(f"{side}_ankle")
        L = float(np.linalg.norm(mtp))
        about_ankle = dynamics.mass_matrix(biped, q)[i, i] - biped.armature[i]
        assert about_ankle == pytest.approx(0.0145 * M * (0.690 * L) ** 2, rel=2e-3)
        # the COM: gravity torque of the foot alone is m g times its lever to the ankle
        g = dynamics.gravity(biped, q)[i]
        half = 0.5 * mtp[1]
        assert abs(g) == pytest.approx(0.0145 * M * 9.81 * half, rel=1e-12)


def test_joint_axes_are_base_x_and_positive_swings_forward(biped: biped_pin.BipedModel) -> None:
    """theta > 0 moves every distal point towards +y (the paper's y = l sin(theta))."""
    for role in ROLES:
        q = np.zeros(6)
        q[biped.index(role)] = 0.3
        side = role.split("_")[0]
        toe = dynamics.forward_kinematics(biped, q)[side]["toe"]
        toe0 = dynamics.forward_kinematics(biped, np.zeros(6))[side]["toe"]
        assert toe[0] == pytest.approx(toe0[0], abs=1e-15)
        assert toe[1] > toe0[1] + 1e-3


def test_anatomical_mapping_roundtrip(biped: biped_pin.BipedModel, rng) -> None:
    ana = {r: rng.uniform(-0.5, 0.5, 7) for r in ROLES}
    q = biped.anatomical_to_q(ana)
    assert q.shape == (7, 6)
    back = biped.q_to_anatomical(q)
    for r in ROLES:
        np.testing.assert_allclose(back[r], ana[r], atol=1e-15)
    # Knee flexion bends the shank backwards: the ankle moves to -y.
    q = biped.anatomical_to_q({"right_knee": 0.5})
    ankle = dynamics.forward_kinematics(biped, q)["right"]["ankle"]
    assert ankle[1] < -0.1
    # Anatomical rest: the foot points forward (its sole is checked in the foot test).
    pts = dynamics.forward_kinematics(biped, biped.q_rest)["right"]
    assert (pts["toe"] - pts["ankle"])[1] > 0.2


def test_index_by_role_and_joint_name(biped: biped_pin.BipedModel) -> None:
    assert biped.index("right_knee") == biped.joint_names.index("right_knee")
    with pytest.raises(biped_pin.BipedError, match="neither a role nor a joint"):
        biped.index("right_elbow")


def test_list_robots() -> None:
    assert set(biped_pin.list_robots()) >= {"biped", "bolt", "talos", "human"}


def test_third_party_flexion_signs(third_party: biped_pin.BipedModel) -> None:
    """Anatomical flexion of each hip moves that foot forward (the robot's +x) and knee flexion
    moves it backward; dorsiflexion raises the toe relative to the ankle."""
    bm = third_party
    up = 1 if bm.name == "human" else 2  # the human model is y-up
    for side in ("right", "left"):
        base = dynamics.forward_kinematics(bm, bm.q_rest)[side]
        for kind, direction in (("hip", 1.0), ("knee", -1.0)):
            q = bm.anatomical_to_q({f"{side}_{kind}": 0.2})
            foot = dynamics.forward_kinematics(bm, q)[side]["toe"]
            assert direction * (foot[0] - base["toe"][0]) > 0.01, (bm.name, side, kind)
        if f"{side}_ankle" in bm.roles:
            fid = bm.model.getFrameId(bm.feet[side])
            import pinocchio as pin

            q = bm.anatomical_to_q({f"{side}_ankle": 0.2})
            pin.framesForwardKinematics(bm.model, bm.data, q)
            R1 = bm.data.oMf[fid].rotation.copy()
            pin.framesForwardKinematics(bm.model, bm.data, bm.q_rest)
            R0 = bm.data.oMf[fid].rotation.copy()
            # The foot's forward axis (world x at rest) tilts upward with dorsiflexion.
            fwd = R0.T @ np.eye(3)[0]
            assert (R1 @ fwd)[up] > 0.1, (bm.name, side)
