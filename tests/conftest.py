"""Shared fixtures: models are loaded once per session (loading is pure, models are read-only
in the tests)."""

from __future__ import annotations

import os
import shutil
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import settings

import biped_pin
from biped_pin.model.actuator import Actuator

IN_CI = os.environ.get("CI", "").lower() in ("1", "true", "yes")

# Property tests: in CI the examples are derandomized (the same on every run: a submission
# never fails CI by chance); locally they are random, so new cases keep being explored.
# A failure prints its reproduction blob either way.
settings.register_profile("ci", derandomize=True, database=None, print_blob=True)
settings.register_profile("dev", derandomize=False, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if IN_CI else "dev"))


# The actuator the paper's gains (Kp 1600, Kv 80 at dt = 1 ms) were tuned against: a 5e-6
# kg m^2 rotor behind a 100:1 drive, armature J N^2 = 0.05 kg m^2 per joint.
GEARED = Actuator(gear_ratio=100.0, rotor_inertia=5e-6)


@pytest.fixture(scope="session", autouse=True)
def _check_cache_dir(tmp_path_factory: pytest.TempPathFactory) -> Iterator[None]:
    """The on-disk cache of checks (biped_pin._check_cache) in a folder of this session: the
    tests check for real and never read or fill the user's cache."""
    before = os.environ.get("BIPED_PIN_CACHE_DIR")
    os.environ["BIPED_PIN_CACHE_DIR"] = str(tmp_path_factory.mktemp("check_cache"))
    yield
    if before is None:
        os.environ.pop("BIPED_PIN_CACHE_DIR", None)
    else:
        os.environ["BIPED_PIN_CACHE_DIR"] = before


@pytest.fixture(scope="session")
def biped() -> biped_pin.BipedModel:
    """The shipped human model behind the GEARED actuator (armature 0.05 kg m^2)."""
    return biped_pin.load_model(actuator=GEARED)


@pytest.fixture(scope="session")
def human() -> biped_pin.BipedModel:
    """The shipped biped as it ships: a human model, no actuator, armature 0."""
    return biped_pin.load_model()


@pytest.fixture(scope="session", params=["bolt", "talos", "human"])
def third_party(request: pytest.FixtureRequest) -> biped_pin.BipedModel:
    return biped_pin.load_robot(request.param)


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20141023)


# -- headless Chromium (Debian's package; never a browser download) -------------------------

CHROMIUM = "/usr/bin/chromium"
CHROMIUM_FLAGS = (
    "--headless",
    "--no-sandbox",
    "--enable-unsafe-swiftshader",  # WebGL in software: there is no GPU
    "--disable-background-networking",  # no connections out of this machine
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)


def missing_browser(reason: str) -> None:
    """Skip locally, fail in CI (``.ci/run`` installs the browser)."""
    if IN_CI:
        pytest.fail(f"CI=true but {reason}: .ci/run must install Debian's chromium and playwright")
    pytest.skip(f"{reason} (apt-get install chromium; pip install playwright)")


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    """Headless Chromium driven by Playwright, one per test module."""
    if not Path(CHROMIUM).is_file() or shutil.which("chromium") is None:
        missing_browser(f"no Chromium at {CHROMIUM}")
    try:
        from playwright.sync_api import sync_playwright
    except ImportError:
        missing_browser("Playwright for Python is not installed")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=list(CHROMIUM_FLAGS), headless=True)
        yield b
        b.close()


@pytest.fixture
def can_fork_here(request: pytest.FixtureRequest) -> Any:
    """``can_fork_here(n)``: True when ``n`` tasks fork in this process. When they cannot only
    because earlier tests left Python threads running (a fork is refused then), the test is run
    alone in a fresh pytest process, its outcome asserted here, and False returned: the caller
    returns. Skipped where forking is impossible (not Linux, one CPU)."""
    import subprocess
    import sys

    from biped_pin.outputs._parallel import forking, usable_cpus

    def check(n_tasks: int = 2) -> bool:
        if forking(n_tasks):
            return True
        if not sys.platform.startswith("linux") or min(n_tasks, usable_cpus()) < 2:
            pytest.skip("no fork here (not Linux or one CPU)")
        if os.environ.get("BIPED_PIN_FRESH_TEST"):  # already the fresh process
            pytest.fail("threads run even in a fresh process: the forked path is not tested")
        env = dict(os.environ, BIPED_PIN_FRESH_TEST="1")
        cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", request.node.nodeid]
        run = subprocess.run(
            cmd, env=env, capture_output=True, text=True, cwd=request.config.rootpath
        )
        assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-2000:]
        assert " passed" in run.stdout and "skipped" not in run.stdout, run.stdout[-2000:]
        return False

    return check
