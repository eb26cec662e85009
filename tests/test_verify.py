"""`biped-pin check`: the paper's properties hold for every shipped robot, and the checks can
fail (the printed equations of the paper are caught)."""

from __future__ import annotations

import pytest

import biped_pin
from biped_pin import paper
from biped_pin.cli import main
from biped_pin.verify import verify_model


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
