"""URDF input read through yourdfpy and checked: each bad input of issue 18 is one error that
names the element and the value, found before anything is integrated."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from bad_urdfs import (
    GOOD,
    MESH,
    huge_mass,
    inertia_without_ixy,
    limit_lower_above_upper,
    link_with_two_parents,
    missing_mesh,
    shank_inertia,
    xacro_arg_without_default,
)
from biped_pin.cli import main
from biped_pin.errors import InertiaError, ModelError, UrdfError
from biped_pin.model.robot_files import check_meshes
from biped_pin.model.urdf_check import (
    MAX_MASS,
    check_urdf,
    mesh_references,
    read_description,
)


def _write(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def _one_line_cli_error(argv: list[str], capsys: pytest.CaptureFixture[str]) -> str:
    code = main(argv)
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err, err
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    return lines[0]


def test_the_shipped_robots_read_through_yourdfpy_with_every_mesh_found() -> None:
    """The shipped models pass; bolt's and talos's visual meshes (package:// paths) are
    found as files in the model's package dirs, without loading any."""
    assert mesh_references(GOOD) == ()  # the biped draws primitives only
    for name in ("bolt", "talos"):
        bm = biped_pin.load_robot(name)
        refs = mesh_references(bm.urdf_xml)
        assert refs and all(f.startswith("package://") for _, f in refs)
        files = check_meshes(bm.urdf_xml, source=bm.source, package_dirs=bm.package_dirs)
        assert len(files) == len(refs) and all(p.is_file() for p in files)


def test_limit_lower_above_upper_is_one_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _write(tmp_path, limit_lower_above_upper())
    with pytest.raises(UrdfError, match=r"limit lower = 2.0944 > upper = -0.5236"):
        biped_pin.load_model(path)
    for command in ("check", "simulate"):
        line = _one_line_cli_error([command, "--urdf", str(path)], capsys)
        assert "joint 'right_hip' has limit lower = 2.0944 > upper = -0.5236" in line


def test_a_huge_mass_is_one_error(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    with pytest.raises(InertiaError, match=r"link 'right_shank' has mass 1e\+308 kg, more than"):
        biped_pin.load_model(_write(tmp_path, huge_mass()))
    line = _one_line_cli_error(["check", "--urdf", str(tmp_path / "robot.urdf")], capsys)
    assert f"more than {MAX_MASS:g} kg" in line
    assert "RuntimeWarning" not in capsys.readouterr().err


def test_a_xacro_arg_without_default_is_one_error(tmp_path: Path) -> None:
    with pytest.raises(UrdfError, match=r"xacro:arg: missing attribute 'default'.*give every"):
        read_description(_write(tmp_path, xacro_arg_without_default(), "r.urdf.xacro"))


def test_urdfdom_messages_go_into_the_error_not_the_terminal(
    tmp_path: Path, capfd: pytest.CaptureFixture[str]
) -> None:
    """An inertia without ixy: yourdfpy reads it as 0, urdfdom (inside Pinocchio) refuses it
    and says why on the C++ stderr; the error carries that text, the terminal gets none."""
    with pytest.raises(UrdfError, match="inertia element missing ixy attribute"):
        biped_pin.load_model(_write(tmp_path, inertia_without_ixy()))
    err = capfd.readouterr().err
    assert "urdf_parser" not in err and "Error:" not in err, err


def test_a_link_with_two_parents_is_one_error(tmp_path: Path) -> None:
    with pytest.raises(UrdfError, match="link 'right_shank' is the child of joints 'right_knee'"):
        biped_pin.load_model(_write(tmp_path, link_with_two_parents()))


def test_a_folder_given_as_the_urdf_is_one_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(UrdfError, match=r"is a folder; give the path of a \.urdf"):
        biped_pin.load_model(tmp_path)
    line = _one_line_cli_error(["check", "--urdf", str(tmp_path)], capsys)
    assert "is a folder" in line


def test_a_missing_mesh_is_found_before_integrating(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    bad = missing_mesh()
    path = _write(tmp_path, bad)
    with pytest.raises(ModelError, match=r"mesh files not found: 'meshes/shank.stl' \(link"):
        check_meshes(bad, source=str(path))
    (tmp_path / MESH).parent.mkdir()
    (tmp_path / MESH).write_text("solid s\nendsolid s\n")
    assert check_meshes(bad, source=str(path)) == (tmp_path / MESH,)
    (tmp_path / MESH).unlink()

    import biped_pin.run

    def never(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("integrated before the mesh check")

    monkeypatch.setattr(biped_pin.run, "run_config", never)
    out = tmp_path / "out"
    line = _one_line_cli_error(["simulate", "--urdf", str(path), "--out", str(out)], capsys)
    assert "mesh files not found: 'meshes/shank.stl'" in line and "--no-report" in line
    assert not (out / "results.npz").exists()


@pytest.mark.parametrize("tiny", [-2.4e-35, 0.0, 1e-40])
def test_moments_within_rounding_of_zero_are_accepted(tiny: float) -> None:
    """A slender rod (one principal moment zero to rounding, as iCub's reduced head)."""
    links = check_urdf(
        shank_inertia(f'ixx="0.06" iyy="0.06" izz="{tiny!r}" ixy="0" ixz="0" iyz="0"')
    )
    inertial = links["right_shank"]
    assert inertial is not None and inertial.inertia[5] == tiny


def test_a_negative_moment_is_refused_and_the_message_names_the_way_out() -> None:
    bad = shank_inertia('ixx="0.06" iyy="0.06" izz="-1e-6" ixy="0" ixz="0" iyz="0"')
    with pytest.raises(InertiaError, match=r"not positive definite.*lenient_inertials = true"):
        check_urdf(bad)
    inertial = check_urdf(bad, lenient_inertials=True)["right_shank"]
    assert inertial is not None
    eig = np.linalg.eigvalsh(np.array([[0.06, 0, 0], [0, 0.06, 0], [0, 0, -1e-6]]))
    assert eig[0] == pytest.approx(-1e-6)  # the value the message would name
