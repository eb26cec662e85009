"""`biped-pin check`: the paper's properties hold for every shipped robot, and the checks can
fail (the printed equations of the paper are caught)."""

from __future__ import annotations

import pytest

import biped_pin
from biped_pin.cli import main
from biped_pin.dynamics import paper
from biped_pin.dynamics.verify import verify_model


@pytest.mark.parametrize("name", ["biped", "bolt", "talos", "human"])
def test_every_shipped_robot_passes(name) -> None:
    report = verify_model(biped_pin.load_robot(name), samples=15, seed=3)
    assert report.passed, report.to_text()
    by_name = {c.name: c for c in report.checks}
    assert by_name["P6 Mdot - 2C skew"].value < 1e-6
    closed = by_name["closed form (paper) = Pinocchio"]
    assert closed.applicable == (name == "biped")
    if name == "biped":
        assert closed.value < 1e-12


def test_the_closed_form_check_catches_the_printed_model(monkeypatch, capsys) -> None:
    monkeypatch.setattr(paper, "mass_matrix", paper.printed_mass_matrix)
    report = verify_model(biped_pin.load_model(), samples=5)
    closed = next(c for c in report.checks if c.name.startswith("closed form"))
    assert not closed.passed and closed.value > 0.1  # E2: m12 off by ~0.5 kg m^2
    assert main(["check", "--samples", "5"]) == 1
    assert "SOME CHECKS FAILED" in capsys.readouterr().out


def test_report_is_deterministic() -> None:
    bm = biped_pin.load_model()
    a = verify_model(bm, samples=5, seed=7)
    b = verify_model(bm, samples=5, seed=7)
    assert [c.value for c in a.checks] == [c.value for c in b.checks]


def _human_map(**changes: object) -> dict:
    import tomllib

    from biped_pin.model.robots import resolve_map_urdf, shipped_joint_map_path

    path = shipped_joint_map_path("human")
    data = tomllib.loads(path.read_text())
    data["urdf"] = str(resolve_map_urdf(biped_pin.model.joint_map.load_joint_map(path)))
    for key, value in changes.items():
        if value is None:
            data.pop(key, None)
        else:
            data[key] = value
    return data


def test_human_preset_feels_gravity_on_its_flexion_joints() -> None:
    """y-up URDF: at 30 deg hip flexion the hip carries the leg's weight times the forward
    lever of its centre of mass (pinocchio's subtree COM, not RNEA)."""
    import numpy as np
    import pinocchio as pin

    from biped_pin import dynamics

    bm = biped_pin.load_robot("human")
    np.testing.assert_allclose(bm.model.gravity.linear, [0.0, -9.81, 0.0])
    q = bm.anatomical_to_q({"right_hip": np.radians(30.0)})
    r = bm.roles["right_hip"]
    data = bm.model.createData()
    pin.centerOfMass(bm.model, data, q, True)
    com = data.oMi[r.joint_id].act(data.com[r.joint_id])
    lever = (com - data.oMi[r.joint_id].translation) @ np.array(bm.forward)
    expected = data.mass[r.joint_id] * 9.81 * lever
    hip = r.sign * dynamics.gravity(bm, q)[r.index]  # anatomical: + resists flexion
    assert hip == pytest.approx(expected, rel=1e-9)
    assert hip > 15.0  # N m (0 with gravity along the flexion axes)


def test_check_fails_a_model_whose_flexion_axes_are_parallel_to_gravity() -> None:
    bm = biped_pin.load_model(joint_map=_human_map(up=None, forward=None))
    report = verify_model(bm, samples=5)
    check = next(c for c in report.checks if c.name.startswith("gravity acts"))
    assert not report.passed and check.value == 6
    assert 'up = "+y"' in check.detail and "parallel to gravity" in check.detail


def test_check_names_the_joint_whose_sign_looks_reversed() -> None:
    import tomllib

    from biped_pin.model.robots import shipped_joint_map_path

    data = tomllib.loads(shipped_joint_map_path("biped").read_text())
    data["urdf"] = str(biped_pin.model.loader.default_urdf_path())
    data["roles"]["left_knee"]["sign"] = 1.0
    data["roles"]["right_ankle"]["sign"] = -1.0
    report = verify_model(biped_pin.load_model(joint_map=data), samples=3)
    check = next(c for c in report.checks if c.name.startswith("anatomical signs"))
    assert check.value == 2 and "['right_ankle', 'left_knee'] look reversed" in check.detail
    assert not report.passed


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"up": "up"}, "up = 'up'; give an axis of the base frame"),
        ({"up": [0, 0, 0]}, "up = [0, 0, 0]"),
        ({"forward": "+y"}, "is not perpendicular to up"),
    ],
)
def test_bad_up_or_forward_is_one_clear_error(changes, words) -> None:
    with pytest.raises(biped_pin.errors.JointMapError, match="joint map") as info:
        biped_pin.load_model(joint_map=_human_map(**changes))
    assert words in str(info.value)


def test_the_romeo_example_of_the_joint_map_page_passes_check(tmp_path) -> None:
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "joint_map.md").read_text()
    block = next(b for b in re.findall(r"```toml\n(.*?)```", page, re.S) if "romeo" in b)
    (tmp_path / "romeo.toml").write_text(block)
    report = verify_model(biped_pin.load_model(joint_map=tmp_path / "romeo.toml"), samples=5)
    assert report.passed, report.to_text()
    signs = next(c for c in report.checks if c.name.startswith("anatomical signs"))
    assert signs.applicable and "not checked" not in signs.detail
