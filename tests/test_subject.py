"""Subject(mass, height) scales the shipped biped with Winter 2009's fractions."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

import biped_pin
from biped_pin import dynamics
from biped_pin.errors import BipedError, ConfigError
from biped_pin.model.joint_map import ROLES
from biped_pin.model.subject import Subject

ROOT = Path(__file__).resolve().parents[1]

# Winter 2009, Table 4.1: segment mass / body mass (independent of the parameter file).
WINTER_MASS = {"thigh": 0.100, "shank": 0.0465, "foot": 0.0145}
# Winter 2009, Fig. 4.1: segment length / height (greater trochanter -> knee -> ankle).
WINTER_LENGTH = {"thigh": 0.530 - 0.285, "shank": 0.285 - 0.039}


@pytest.fixture(scope="module")
def small() -> biped_pin.BipedModel:
    return biped_pin.load_model(subject=Subject(mass=50.0, height=1.55))


def _without_armature(bm: biped_pin.BipedModel, q: np.ndarray) -> np.ndarray:
    return dynamics.mass_matrix(bm, q) - np.diag(bm.armature)


def test_default_subject_is_the_shipped_parameter_file() -> None:
    params = yaml.safe_load((ROOT / "urdf" / "biped_params.yaml").read_text())
    assert Subject() == Subject.shipped()
    assert Subject().to_dict() == {
        "mass": params["subject"]["mass"],
        "height": params["subject"]["height"],
    }
    assert biped_pin.load_model().subject == Subject()


def test_segment_masses_are_winter_fractions_of_the_subject_mass(small) -> None:
    assert small.subject == Subject(50.0, 1.55)
    total = 2 * sum(WINTER_MASS.values()) * 50.0
    assert sum(i.mass for i in small.model.inertias) == pytest.approx(total, rel=1e-12)
    for side in ("right", "left"):
        for role, seg in (("hip", "thigh"), ("knee", "shank")):
            jid = small.roles[f"{side}_{role}"].joint_id
            assert small.model.inertias[jid].mass == pytest.approx(WINTER_MASS[seg] * 50.0)


def test_segment_lengths_scale_with_height(small) -> None:
    pts = dynamics.forward_kinematics(small, small.q_rest)["right"]
    assert pts["hip"][2] - pts["knee"][2] == pytest.approx(WINTER_LENGTH["thigh"] * 1.55)
    assert pts["knee"][2] - pts["ankle"][2] == pytest.approx(WINTER_LENGTH["shank"] * 1.55)


def test_dynamics_follow_the_scaling_law(human, small, rng) -> None:
    """Every length x h, every mass x m: M scales by m h^2 and g by m h (exact, no fit)."""
    m, h = 50.0 / 75.0, 1.55 / 1.75
    biped = human
    for _ in range(5):
        q = biped.q_rest + rng.uniform(-0.6, 0.6, 6)
        np.testing.assert_allclose(
            _without_armature(small, q), m * h**2 * _without_armature(biped, q), atol=1e-13
        )
        np.testing.assert_allclose(
            dynamics.gravity(small, q), m * h * dynamics.gravity(biped, q), atol=1e-12
        )
    np.testing.assert_array_equal(small.armature, biped.armature)


def test_expanding_the_default_subject_reproduces_the_shipped_urdf(biped, rng) -> None:
    from biped_pin.model.loader import _expand_for_subject, urdf_dir

    xml = _expand_for_subject(urdf_dir() / "biped.urdf.xacro", Subject())
    import pinocchio as pin

    model = pin.buildModelFromXML(xml)
    data = model.createData()
    q = biped.q_rest + rng.uniform(-0.6, 0.6, 6)
    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T
    np.testing.assert_allclose(M, _without_armature(biped, q), atol=1e-14)
    assert [n for n in model.names[1:]] == list(biped.joint_names)


def test_different_subjects_are_different_models(biped, small) -> None:
    assert small.fingerprint != biped.fingerprint
    assert set(small.roles) == set(ROLES)


@pytest.mark.parametrize(
    ("mass", "height", "words"),
    [
        (75.0, 175.0, "175"),  # a height in cm
        (165.0 * 2.2, 1.75, "363"),  # far too heavy (lb?)
        (float("nan"), 1.75, "nan"),
        (10.0, 1.75, "10"),
        (75.0, 0.5, "0.5"),
        (True, 1.75, "True"),
        ("75", 1.75, "'75'"),
    ],
)
def test_bad_subject_is_one_clear_error(mass, height, words) -> None:
    with pytest.raises(ConfigError, match="subject") as info:
        Subject(mass=mass, height=height)
    assert words in str(info.value)
    assert isinstance(info.value, BipedError)


def test_subject_on_another_robot_is_refused() -> None:
    with pytest.raises(ConfigError, match="only the shipped biped"):
        biped_pin.load_robot("bolt", subject=Subject(50.0, 1.55))
