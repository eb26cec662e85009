"""The package surface: lazy, fast import; every export resolves; no display needed."""

from __future__ import annotations

import importlib
import subprocess
import sys

import biped_pin


def test_every_export_resolves() -> None:
    for name in biped_pin.__all__:
        assert getattr(biped_pin, name) is not None
    assert callable(biped_pin.simulate)
    importlib.import_module("biped_pin.simulation")  # must not shadow the function

    assert callable(biped_pin.simulate) and biped_pin.simulate.__module__ == "biped_pin.simulation"


def test_import_is_light() -> None:
    """`import biped_pin` loads neither Pinocchio, matplotlib, meshcat nor numba."""
    code = (
        "import sys, biped_pin; heavy = [m for m in ('pinocchio', 'matplotlib', 'meshcat', "
        "'numba', 'scipy') if m in sys.modules]; print(','.join(heavy))"
    )
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        check=True,
        env={"PATH": "", "DISPLAY": ""},
    ).stdout.strip()
    assert out == ""
