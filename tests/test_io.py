"""OpenSim Storage, ExternalLoads and CSV files: the shipped files read as written, round
trips are exact, malformed files give one clear error."""

from __future__ import annotations

import numpy as np
import pytest

from biped_pin.errors import BipedError, DataFileError
from biped_pin.inverse.commands import example_paths
from biped_pin.io import (
    read_csv_table,
    read_external_loads,
    read_storage,
    write_csv_table,
    write_storage,
)


def test_the_shipped_ik_file_reads_as_its_header_says() -> None:
    motion = read_storage(example_paths()[0])
    assert motion.in_degrees and motion.time.size == 73  # nRows=73, nColumns=24
    assert len(motion.columns) + 1 == 24
    assert motion.columns[:3] == ("pelvis_tilt", "pelvis_list", "pelvis_rotation")
    # the first data row, as printed in the file
    assert motion.time[0] == 0.4 and motion.column("knee_angle_r")[0] == -54.91982332
    assert motion.radians("knee_angle_r")[0] == pytest.approx(np.radians(-54.91982332), abs=1e-15)
    np.testing.assert_allclose(np.diff(motion.time), 1 / 60, atol=1e-7)


def test_the_shipped_force_file_and_its_mapping() -> None:
    _, grf_path, loads_path = example_paths()
    grf = read_storage(grf_path)
    assert grf.time.size == 1501 and grf.time[-1] == 2.5 and len(grf.columns) == 18
    loads = read_external_loads(loads_path)
    assert loads.datafile == "subject01_walk1_grf.mot"
    right, left = loads.on_body("calcn_r"), loads.on_body("calcn_l")
    assert right.force_columns == ("ground_force_vx", "ground_force_vy", "ground_force_vz")
    assert left.point_columns == ("1_ground_force_px", "1_ground_force_py", "1_ground_force_pz")
    assert left.torque_columns == ("1_ground_torque_x", "1_ground_torque_y", "1_ground_torque_z")
    assert right.force_frame == right.point_frame == "ground"
    for f in (right, left):
        for c in (*f.force_columns, *f.point_columns, *f.torque_columns):
            assert grf.has(c)
    with pytest.raises(DataFileError, match="pelvis"):
        loads.on_body("pelvis")


def test_storage_round_trip_is_exact(tmp_path, rng) -> None:
    t = np.cumsum(rng.uniform(0.001, 0.01, 50))
    cols = {"a": rng.normal(size=50), "knee_angle_r": rng.normal(size=50) * 60}
    path = write_storage(
        tmp_path / "x.sto", t, cols, name="trial", in_degrees=True, comments=["units: S.I."]
    )
    back = read_storage(path)
    assert back.name == "trial" and back.in_degrees and back.comments == ("units: S.I.",)
    assert back.columns == ("a", "knee_angle_r")
    np.testing.assert_array_equal(back.time, t)
    np.testing.assert_array_equal(back.column("a"), cols["a"])
    assert "nRows=50" in path.read_text() and "nColumns=3" in path.read_text()


def test_csv_round_trip_is_exact_and_keeps_the_header(tmp_path, rng) -> None:
    t = np.linspace(0, 1, 11)
    cols = {"right_force_x": rng.normal(size=11), "right_cop_y": rng.normal(size=11)}
    path = write_csv_table(tmp_path / "x.csv", t, cols, name="plates", comments=["force [N]"])
    text = path.read_text()
    assert text.startswith("# name = plates\n# in_degrees = no\n# force [N]\ntime,right_force_x")
    back = read_csv_table(path)
    assert back.name == "plates" and not back.in_degrees and back.comments == ("force [N]",)
    np.testing.assert_array_equal(back.data[:, 0], cols["right_force_x"])


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ("name\nversion=1\ntime\ta\n0\t1\n", "endheader"),
        ("name\nendheader\nx\ta\n0\t1\n1\t2\n", "not 'time'"),
        ("name\nendheader\ntime\ta\n0\t1\n0\t2\n", "does not increase"),
        ("name\nendheader\ntime\ta\n0\t1\n1\n", "1 values for 2 columns"),
        ("name\nendheader\ntime\ta\n0\t1\n1\tnan\n", "not a finite number"),
        ("name\ninDegrees=maybe\nendheader\ntime\ta\n0\t1\n1\t2\n", "inDegrees"),
    ],
)
def test_malformed_storage_is_one_clear_error(tmp_path, text, words) -> None:
    path = tmp_path / "bad.mot"
    path.write_text(text)
    with pytest.raises(DataFileError, match=words) as info:
        read_storage(path)
    assert isinstance(info.value, BipedError) and str(path) in str(info.value)


def test_malformed_external_loads_is_one_clear_error(tmp_path) -> None:
    bad = tmp_path / "bad.xml"
    bad.write_text(
        "<OpenSimDocument><ExternalLoads><objects><ExternalForce name='r'>"
        "<applied_to_body>calcn_r</applied_to_body></ExternalForce></objects>"
        "</ExternalLoads></OpenSimDocument>"
    )
    with pytest.raises(DataFileError, match="force_identifier"):
        read_external_loads(bad)
    bad.write_text("<not-closed>")
    with pytest.raises(DataFileError, match="cannot read"):
        read_external_loads(bad)


def test_a_comment_that_would_read_back_as_a_header_key_is_refused(tmp_path) -> None:
    with pytest.raises(DataFileError, match="without '='"):
        write_storage(tmp_path / "x.sto", [0.0, 1.0], {"a": [1.0, 2.0]}, comments=["g = 9.81"])


def test_readers_tell_a_stated_unit_from_the_default_and_name_a_bad_cell(tmp_path) -> None:
    body = "endheader\ntime\tknee_angle_r\n0\t1\n1\t2\n"
    assert not read_storage(_text(tmp_path / "a.mot", "x\n" + body)).units_stated
    stated = read_storage(_text(tmp_path / "b.mot", "x\ninDegrees=no\n" + body))
    assert stated.units_stated and not stated.in_degrees and stated.index_name == "time"
    pct = read_csv_table(
        _text(tmp_path / "c.csv", "# in_degrees = yes\npercent,a\n0,1\n100,2\n"),
        index_names=("time", "percent"),
    )
    assert pct.index_name == "percent" and pct.units_stated and pct.in_degrees
    with pytest.raises(DataFileError, match=r"first column is 'percent', not 'time'"):
        read_csv_table(tmp_path / "c.csv")
    bad = _text(tmp_path / "d.mot", "x\nendheader\ntime\ta\tb\n0\t1\t2\n1\t3\tnan\n")
    with pytest.raises(DataFileError, match=r"sample 1 \(row 2 of the data\) column 'b' is nan"):
        read_storage(bad)


def _text(path, text: str):
    path.write_text(text)
    return path
