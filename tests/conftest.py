"""Shared fixtures: models are loaded once per session (loading is pure, models are read-only
in the tests)."""

from __future__ import annotations

import os

import numpy as np
import pytest

import biped_pin

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")


@pytest.fixture(scope="session")
def biped() -> biped_pin.BipedModel:
    return biped_pin.load_model()


@pytest.fixture(scope="session", params=["bolt", "talos", "human"])
def third_party(request: pytest.FixtureRequest) -> biped_pin.BipedModel:
    return biped_pin.load_robot(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20141023)
