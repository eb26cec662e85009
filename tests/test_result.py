"""Results: read-only arrays, the summary against hand-computed integrals, files."""

from __future__ import annotations

import math

import numpy as np
import pytest

from biped_pin.control.laws import PDGravity
from biped_pin.errors import ResultsFileError
from biped_pin.gait.normative import gait_reference
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import ARRAY_KEYS, SimulationResult


@pytest.fixture(scope="module")
def result(biped):
    return simulate(
        biped,
        gait_reference(biped, cycles=1, transition_time=0.5),
        PDGravity(1600.0, 80.0),
        duration=1.0,
        saturate=True,
        kernel="pinocchio",
    )


def test_arrays_are_read_only(result) -> None:
    for key in ARRAY_KEYS:
        with pytest.raises(ValueError, match="read-only"):
            getattr(result, key)[0] = 1.0


def test_summary_matches_direct_computation(result) -> None:
    j = result.index("right_knee")
    row = next(r for r in result.summary().joints if r.role == "right_knee")
    e, tau, v, t = result.error[:, j], result.tau[:, j], result.v[:, j], result.t
    # trapezoid integrals done by hand
    w = np.diff(t)
    integral = lambda x: float(np.sum(w * (x[1:] + x[:-1]) / 2))  # noqa: E731
    assert row.rms_error_deg == pytest.approx(math.degrees(math.sqrt(integral(e**2) / 1.0)))
    assert row.peak_torque == pytest.approx(np.abs(tau).max())
    assert row.net_work == pytest.approx(integral(tau * v))
    assert row.positive_work == pytest.approx(integral(np.maximum(tau * v, 0)))
    assert row.positive_work >= row.net_work
    # work = change of energy: sum of joint net work = dE (+ nothing lost)
    total = sum(r.net_work for r in result.summary().joints)
    dE = (result.kinetic + result.potential)[-1] - (result.kinetic + result.potential)[0]
    assert total == pytest.approx(dE, rel=1e-3)  # trapezoid rule: O(dt^2)


def test_npz_roundtrip_and_errors(result, biped, tmp_path) -> None:
    path = result.to_npz(tmp_path / "r.npz")
    back = SimulationResult.from_npz(path, expect_fingerprint=biped.fingerprint)
    for key in ARRAY_KEYS:
        np.testing.assert_array_equal(getattr(back, key), getattr(result, key))
    assert back.info == result.info
    with pytest.raises(ResultsFileError, match="comes from model 'biped'"):
        SimulationResult.from_npz(path, expect_fingerprint="0123456789abcdef")
    truncated = tmp_path / "t.npz"
    truncated.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    with pytest.raises(ResultsFileError, match="corrupt or truncated"):
        SimulationResult.from_npz(truncated)
    with pytest.raises(ResultsFileError, match="does not exist"):
        SimulationResult.from_npz(tmp_path / "none.npz")
    pickled = tmp_path / "p.npz"
    np.savez(pickled, format=np.array(["biped_pin.result/1", {"a": 1}], dtype=object))
    with pytest.raises(ResultsFileError):
        SimulationResult.from_npz(pickled)


def test_csv_has_one_row_per_sample(result, tmp_path) -> None:
    path = result.to_csv(tmp_path / "r.csv")
    lines = path.read_text().splitlines()
    assert len(lines) == len(result.t) + 1
    header = lines[0].split(",")
    assert header[0] == "t" and "q:right_knee" in header and "V" in header
    first = np.array(lines[1].split(","), dtype=float)
    assert first[header.index("q:right_knee")] == pytest.approx(
        result.q[0, result.index("right_knee")]
    )


def test_written_files_get_the_usual_permissions(result, tmp_path) -> None:
    import os
    import stat

    mask = os.umask(0o022)
    try:
        path = result.to_npz(tmp_path / "perm.npz")
    finally:
        os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644


# -- zip damage that zipfile reports with its own exceptions (found by hypothesis) ------------


def _patch_central_directory(data: bytes, *, offset: int, fmt: str, value: int) -> bytes:
    """Set one field of every central-directory record (and, for the flag bits and the
    method, of every local header too) of a zip file.

    Zip layout (PKWARE APPNOTE 4.3.7, 4.3.12): a local header starts ``PK\\x03\\x04``, a central
    record ``PK\\x01\\x02``; ``offset`` is the field's offset in the central record.
    """
    import struct

    out = bytearray(data)
    size = struct.calcsize("<" + fmt)
    local_offset = {8: 6, 10: 8}.get(offset)  # flag bits, compression method
    pos = out.find(b"PK\x01\x02")
    while pos >= 0:
        out[pos + offset : pos + offset + size] = struct.pack("<" + fmt, value)
        pos = out.find(b"PK\x01\x02", pos + 4)
    if local_offset is not None:
        pos = out.find(b"PK\x03\x04")
        while pos >= 0:
            out[pos + local_offset : pos + local_offset + size] = struct.pack("<" + fmt, value)
            pos = out.find(b"PK\x03\x04", pos + 4)
    return bytes(out)


@pytest.mark.parametrize(
    ("offset", "fmt", "value", "zip_says"),
    [
        (10, "H", 99, "compression method is not supported"),
        (8, "H", 0x20, "compressed patched data"),
        (8, "H", 0x40, "strong encryption"),
        (6, "H", 109, "zip file version 10.9"),
        (8, "H", 0x01, "encrypted, password required"),
    ],
)
def test_zip_damage_zipfile_raises_itself_is_a_results_file_error(
    result, tmp_path, offset: int, fmt: str, value: int, zip_says: str
) -> None:
    good = result.to_npz(tmp_path / "good.npz").read_bytes()
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(_patch_central_directory(good, offset=offset, fmt=fmt, value=value))
    with pytest.raises(ResultsFileError, match="corrupt or truncated") as info:
        SimulationResult.from_npz(damaged)
    assert str(damaged) in str(info.value)
    assert zip_says in str(info.value)  # the cause is named, not swallowed


@pytest.mark.parametrize(
    ("old", "new", "numpy_says"),
    [
        (b"'shape': (", b"'shape': ((", "EOF in multi-line statement"),  # tokenize.TokenError
        (b"'descr': '<f8'", b"'descr': '<f8", "Cannot parse header"),  # numpy's ValueError
    ],
)
def test_damaged_npy_header_is_a_results_file_error(
    result, tmp_path, old: bytes, new: bytes, numpy_says: str
) -> None:
    """A member whose .npy header (a Python dict literal, NEP 1) is damaged: numpy's header
    filter lets tokenize's own exception out (found by hypothesis)."""
    import io
    import zipfile

    src = zipfile.ZipFile(io.BytesIO(result.to_npz(tmp_path / "good.npz").read_bytes()))
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as out:
        for m in src.infolist():
            data = src.read(m)
            if m.filename == "t.npy":
                hlen = int.from_bytes(data[8:10], "little")  # format 1.0: 2-byte length
                header = data[10 : 10 + hlen].replace(old, new, 1)
                data = data[:10] + header.ljust(hlen)[:hlen] + data[10 + hlen :]
            out.writestr(m.filename, data)
    damaged = tmp_path / "damaged.npz"
    damaged.write_bytes(buf.getvalue())
    with pytest.raises(ResultsFileError, match="corrupt or truncated") as info:
        SimulationResult.from_npz(damaged)
    assert numpy_says in str(info.value)
