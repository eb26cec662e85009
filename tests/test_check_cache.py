"""The on-disk cache of checks (``biped_pin._check_cache``): a URDF validated before is not read
again, a compiled model verified before is not verified again, and any change of the content
(one digit of an inertia) or a damaged cache file makes the check run again for real."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin import _check_cache
from biped_pin.errors import InertiaError
from biped_pin.fast import _cache, planar, tree
from biped_pin.model import urdf_check
from biped_pin.model.loader import default_urdf_path

SHIPPED = Path(default_urdf_path())
THIGH_IXX = 'ixx="0.14383831079296877"'  # right thigh's moment about the joint axis [kg m^2]


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    folder = tmp_path / "checks"
    monkeypatch.setenv("BIPED_PIN_CACHE_DIR", str(folder))
    _cache.clear_cache()  # in-memory verifications too: every test starts cold
    yield folder
    _cache.clear_cache()


def _counting(monkeypatch: pytest.MonkeyPatch, module: Any, name: str) -> list[int]:
    calls: list[int] = []
    real = getattr(module, name)

    def wrapped(*args: Any, **kwargs: Any) -> Any:
        calls.append(1)
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, wrapped)
    return calls


def _inertials_from_text(xml: str) -> dict[str, tuple[float, ...]]:
    """Independent reading of the URDF: (mass, ixx .. izz) per link with an inertial."""
    out = {}
    for link in ET.fromstring(xml).findall("link"):
        inertial = link.find("inertial")
        if inertial is None:
            continue
        mass = float(inertial.find("mass").get("value"))  # type: ignore[union-attr]
        el = inertial.find("inertia")
        moments = tuple(float(el.get(k)) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))  # type: ignore[union-attr, arg-type]
        out[link.get("name")] = (mass, *moments)
    return out


def _as_numbers(links: dict[str, Any]) -> dict[str, tuple[float, ...]]:
    return {n: (i.mass, *i.inertia) for n, i in links.items() if i is not None}


def test_urdf_check_is_read_once_then_served_and_a_changed_digit_misses(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    xml = SHIPPED.read_text(encoding="utf-8")
    assert THIGH_IXX in xml
    reads = _counting(monkeypatch, urdf_check, "read_urdf")
    first = urdf_check.check_urdf(xml, source="biped.urdf")
    assert len(reads) == 1
    second = urdf_check.check_urdf(xml, source="biped.urdf")
    assert len(reads) == 1  # served from disk: yourdfpy not called
    assert second == first
    assert _as_numbers(second) == _inertials_from_text(xml)  # exact: JSON keeps every digit
    assert len(list(cache.glob("urdf-*.json"))) == 1

    edited = xml.replace(THIGH_IXX, 'ixx="0.14383831079296977"', 1)  # one digit
    third = urdf_check.check_urdf(edited, source="edited.urdf")
    assert len(reads) == 2  # a miss: read and checked again
    assert _as_numbers(third) == _inertials_from_text(edited)
    assert _as_numbers(third) != _as_numbers(first)
    # lenient inertials is part of the key: the strict result is not served for it
    urdf_check.check_urdf(xml, source="biped.urdf", lenient_inertials=True)
    assert len(reads) == 3


def test_an_impossible_inertia_is_refused_even_with_the_valid_text_cached(cache: Path) -> None:
    xml = SHIPPED.read_text(encoding="utf-8")
    urdf_check.check_urdf(xml, source="biped.urdf")
    # ixx = 0.01 with iyy = 0.1438, izz = 0.0046: izz + ixx < iyy, no rigid body has it
    bad = xml.replace(THIGH_IXX, 'ixx="0.01"', 1)
    with pytest.raises(InertiaError, match="triangle inequality"):
        urdf_check.check_urdf(bad, source="bad.urdf")
    with pytest.raises(InertiaError, match="triangle inequality"):  # failures are not stored
        urdf_check.check_urdf(bad, source="bad.urdf")


@pytest.mark.parametrize(
    "damage", [b"", b"{not json", b"\xff\xfe", b'{"format": "other", "value": []}', b"[1, 2]"]
)
def test_a_corrupt_urdf_entry_is_ignored_and_checked_afresh(
    cache: Path, monkeypatch: pytest.MonkeyPatch, damage: bytes
) -> None:
    xml = SHIPPED.read_text(encoding="utf-8")
    urdf_check.check_urdf(xml, source="biped.urdf")
    (entry,) = cache.glob("urdf-*.json")
    entry.write_bytes(damage)
    reads = _counting(monkeypatch, urdf_check, "read_urdf")
    links = urdf_check.check_urdf(xml, source="biped.urdf")
    assert len(reads) == 1
    assert _as_numbers(links) == _inertials_from_text(xml)
    urdf_check.check_urdf(xml, source="biped.urdf")  # rewritten: served again
    assert len(reads) == 1


def test_a_well_formed_entry_with_wrong_shapes_is_ignored(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    xml = SHIPPED.read_text(encoding="utf-8")
    urdf_check.check_urdf(xml, source="biped.urdf")
    (entry,) = cache.glob("urdf-*.json")
    digest = entry.stem.split("-", 1)[1]
    _check_cache.store("urdf", digest, [["thigh", [1.0, 2.0]]])  # 2 numbers, not 7
    reads = _counting(monkeypatch, urdf_check, "read_urdf")
    assert _as_numbers(urdf_check.check_urdf(xml, source="x")) == _inertials_from_text(xml)
    assert len(reads) == 1


def test_mesh_references_are_cached_by_text(cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    xml = SHIPPED.read_text(encoding="utf-8")
    reads = _counting(monkeypatch, urdf_check, "read_urdf")
    first = urdf_check.mesh_references(xml)
    second = urdf_check.mesh_references(xml)
    assert len(reads) == 1 and first == second
    truth = tuple(
        (link.get("name"), mesh.get("filename"))
        for link in ET.fromstring(xml).findall("link")
        for mesh in link.findall("visual/geometry/mesh")
    )
    assert first == truth


def _edited_model(tmp_path: Path, old: str, new: str) -> biped_pin.BipedModel:
    path = tmp_path / "biped.urdf"
    path.write_text(SHIPPED.read_text(encoding="utf-8").replace(old, new, 1), encoding="utf-8")
    return biped_pin.load_model(path)


def test_planar_verification_is_kept_on_disk_and_redone_for_a_changed_model(
    cache: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    verifies = _counting(monkeypatch, planar, "_verify")
    bm = biped_pin.load_model(SHIPPED)
    fresh, reason = planar.try_planar_biped(bm)
    assert fresh is not None, reason
    assert len(verifies) == 1 and fresh.max_error < planar.TOLERANCE
    for c in _cache._CACHES.values():  # a new process: memory empty, the disk kept
        c.clear()
    served, _ = planar.try_planar_biped(bm)
    assert served is not None and len(verifies) == 1
    assert served.potential_offset == fresh.potential_offset
    assert served.max_error == fresh.max_error
    np.testing.assert_array_equal(served.packed, fresh.packed)

    edited = _edited_model(tmp_path, THIGH_IXX, 'ixx="0.14383831079296977"')
    again, _ = planar.try_planar_biped(edited)
    assert again is not None and len(verifies) == 2  # verified for real
    # the first coefficient k0 holds the thigh's moment: it moved by the digit (1e-15)
    assert not np.array_equal(again.packed, fresh.packed)


def test_a_corrupt_or_failing_planar_entry_is_verified_afresh(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    bm = biped_pin.load_model(SHIPPED)
    planar.try_planar_biped(bm)
    (entry,) = cache.glob("planar-*.json")
    digest = entry.stem.split("-", 1)[1]
    verifies = _counting(monkeypatch, planar, "_verify")
    for bad in ([0.0, 1.0], [0.0], "verified", [float("nan"), 0.0]):  # err 1 > TOLERANCE ...
        for c in _cache._CACHES.values():
            c.clear()
        _check_cache.store("planar", digest, bad)
        pb, _ = planar.try_planar_biped(bm)
        assert pb is not None and pb.max_error < planar.TOLERANCE
    assert len(verifies) == 4
    entry.write_text("{", encoding="utf-8")
    for c in _cache._CACHES.values():
        c.clear()
    planar.try_planar_biped(bm)
    assert len(verifies) == 5


def test_tree_verification_is_kept_on_disk_and_redone_for_a_changed_model(
    cache: Path, monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    verifies = _counting(monkeypatch, tree, "_verify")
    bm = biped_pin.load_model(SHIPPED)
    t1, reason = tree.try_tree(bm)
    assert t1 is not None, reason
    assert len(verifies) == 1
    for c in _cache._CACHES.values():
        c.clear()
    t2, _ = tree.try_tree(bm)
    assert t2 is not None and len(verifies) == 1
    np.testing.assert_array_equal(t2.tree.inertia, t1.tree.inertia)
    (entry,) = cache.glob("tree-*.json")
    entry.write_bytes(b"\x00garbage")
    for c in _cache._CACHES.values():
        c.clear()
    tree.try_tree(bm)
    assert len(verifies) == 2  # corrupt: verified afresh
    edited = _edited_model(tmp_path, THIGH_IXX, 'ixx="0.14383831079296977"')
    tree.try_tree(edited)
    assert len(verifies) == 3


def test_clear_cache_empties_the_disk_and_off_disables_it(
    cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    xml = SHIPPED.read_text(encoding="utf-8")
    urdf_check.check_urdf(xml, source="biped.urdf")
    assert list(cache.glob("*.json"))
    biped_pin.fast.clear_cache()
    assert not list(cache.glob("*.json"))
    monkeypatch.setenv("BIPED_PIN_CACHE_DIR", "off")
    assert _check_cache.cache_dir() is None
    reads = _counting(monkeypatch, urdf_check, "read_urdf")
    urdf_check.check_urdf(xml, source="biped.urdf")
    urdf_check.check_urdf(xml, source="biped.urdf")
    assert len(reads) == 2 and not list(cache.glob("*.json"))


def test_the_key_covers_every_part_and_the_package_sources() -> None:
    k = _check_cache.key("urdf", "a", "bc")
    assert k != _check_cache.key("urdf", "ab", "c")  # parts are length-delimited
    assert k != _check_cache.key("meshes", "a", "bc")
    assert k == _check_cache.key("urdf", b"a", b"bc")
    assert _check_cache.stamp("pinocchio 1") != _check_cache.stamp("pinocchio 2")


def test_a_second_process_loads_the_model_without_yourdfpy_or_trimesh(cache: Path) -> None:
    import os
    import subprocess
    import sys

    code = (
        "import sys; from biped_pin.model.loader import load_model; load_model(); "
        "print(sorted(m for m in ('yourdfpy', 'trimesh', 'scipy.spatial') if m in sys.modules))"
    )
    env = {**os.environ, "BIPED_PIN_CACHE_DIR": str(cache)}
    runs = [
        subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
        for _ in range(2)
    ]
    assert all(r.returncode == 0 for r in runs), [r.stderr for r in runs]
    assert runs[0].stdout.split("\n")[0].startswith("['scipy.spatial', 'trimesh', 'yourdfpy']")
    assert runs[1].stdout.strip() == "[]"
