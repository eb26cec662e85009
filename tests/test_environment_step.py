"""The environment run's step check on the compiled kernel, and the kernel's verification on disk.

Truth: the Pinocchio-path check (``environment_max_step`` without ``loop``: Pinocchio's ABA and
:func:`biped_pin.environment.environment_forces` at the same states and central differences)
and the Pinocchio bisection of :func:`initial_root` for the static heights; for the cache, the
verification itself (counted calls, the same gap) and a changed environment that must miss.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.environment import BodyWeightSupport, Environment, build_scenario
from biped_pin.fast import _cache
from biped_pin.fast import environment as fe
from biped_pin.gait.normative import gait_reference
from biped_pin.sim import _compiled_path, _environment_path, _environment_step, closed_loop

GEARED = biped_pin.Actuator(100.0, 5e-6)


@pytest.fixture(scope="module")
def bm() -> Any:
    return biped_pin.load_model(actuator=GEARED)


def _job_and_run(bm: Any, env: Environment, monkeypatch: pytest.MonkeyPatch) -> tuple[Any, Any]:
    """The Job and EnvironmentRun simulate builds for a 0.6 s gait run in ``env``."""
    seen: dict[str, Any] = {}
    real = closed_loop._simulate_environment

    def spy(job: Any, *args: Any) -> Any:
        seen["job"] = job
        return real(job, *args)

    monkeypatch.setattr(closed_loop, "_simulate_environment", spy)
    ref = gait_reference(bm, period=1.1, cycles=1)
    closed_loop.simulate(bm, ref, PDGravity(1600.0, 80.0), environment=env, duration=0.6,
                         dt=5e-4, check_step=False)  # fmt: skip
    job = seen["job"]
    scn = build_scenario(bm, env.pelvis)  # type: ignore[arg-type]
    root0 = _environment_path.initial_root(scn, env, job.q0)
    return job, _environment_path.EnvironmentRun(scn, env, root0, False)


ENVIRONMENTS = {
    "treadmill-30": Environment(pelvis="treadmill", belt_speed=1.1, support=BodyWeightSupport(0.3)),
    "treadmill-spring": Environment(
        pelvis="treadmill", belt_speed=0.8, support=BodyWeightSupport(0.6, 2000.0, 0.01)
    ),
    "planar-0": Environment(pelvis="planar", belt_speed=1.0),
    "fixed": Environment(pelvis="fixed", belt_speed=1.0),
}


@pytest.mark.parametrize("name", list(ENVIRONMENTS))
def test_compiled_step_check_equals_the_pinocchio_check(
    bm: Any, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    job, erun = _job_and_run(bm, ENVIRONMENTS[name], monkeypatch)
    loop, reason = _compiled_path.environment_loop(job, erun)
    assert loop is not None, reason
    dt_py, lam_py = _environment_path.environment_max_step(erun, job, samples=5)
    dt_c, lam_c = _environment_path.environment_max_step(erun, job, samples=5, loop=loop)
    # central differences of h = 1e-6 on accelerations of ~1e3: agreement to ~1e-8 relative
    assert dt_c == pytest.approx(dt_py, rel=1e-7)
    assert abs(lam_c - lam_py) <= 1e-7 * abs(lam_py)
    assert _environment_path.contact_step(dt_c) == _environment_path.contact_step(dt_py)


@pytest.mark.parametrize("name", ["treadmill-30", "treadmill-spring", "planar-0"])
def test_static_heights_equal_initial_root(
    bm: Any, name: str, monkeypatch: pytest.MonkeyPatch
) -> None:
    env = ENVIRONMENTS[name]
    job, erun = _job_and_run(bm, env, monkeypatch)
    loop, _ = _compiled_path.environment_loop(job, erun)
    assert loop is not None
    still = dataclasses.replace(env, belt_speed=0.0)
    poses = np.array([np.asarray(job.ref(t)[0], dtype=float) for t in (0.0, 0.2, 0.35, 0.5)])
    mine = _environment_step.static_heights(erun.scenario, loop, poses)
    iz = erun.scenario.index("pelvis_z")
    truth = [_environment_path.initial_root(erun.scenario, still, q)[iz] for q in poses]
    assert np.max(np.abs(mine - truth)) < 1e-11  # both bisect to 1e-12 m


@pytest.fixture
def cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Iterator[Path]:
    folder = tmp_path / "checks"
    monkeypatch.setenv("BIPED_PIN_CACHE_DIR", str(folder))
    _cache.clear_cache()
    yield folder
    _cache.clear_cache()


def test_environment_verification_is_kept_on_disk_and_redone_for_a_changed_environment(
    bm: Any, cache: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[int] = []
    real = fe._verify

    def counted(*args: Any) -> float:
        calls.append(1)
        return real(*args)

    monkeypatch.setattr(fe, "_verify", counted)
    scn = build_scenario(bm, "treadmill")
    env = ENVIRONMENTS["treadmill-30"]
    first, _ = fe.try_environment(scn, env)
    assert first is not None and calls == [1]
    assert len(list(cache.glob("environment-*.json"))) == 1
    fe._CACHE.clear()  # memory only, the disk entry kept
    again, _ = fe.try_environment(scn, env)
    assert again is not None and calls == [1]  # served from disk, the same gap
    assert again.gap == first.gap
    other = dataclasses.replace(env, support=BodyWeightSupport(0.31))
    changed, _ = fe.try_environment(scn, other)
    assert changed is not None and calls == [1, 1]  # another environment: verified for real
    for path in cache.glob("environment-*.json"):  # damaged entries: verified afresh
        path.write_text("{not json", encoding="utf-8")
    fe._CACHE.clear()
    fe.try_environment(scn, env)
    assert calls == [1, 1, 1]


_SECOND = """
import json, sys
from numba.core import event
compiled = []
class _Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", _Count())
import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.environment import BodyWeightSupport, Environment
from biped_pin.fast import environment as fe
from biped_pin.gait.normative import gait_reference
verified = []
real = fe._verify
fe._verify = lambda *a: verified.append(1) or real(*a)
bm = biped_pin.load_model(actuator=biped_pin.Actuator(100.0, 5e-6))
env = Environment(pelvis="treadmill", belt_speed=1.1, support=BodyWeightSupport(0.3))
res = biped_pin.simulate(bm, gait_reference(bm), PDGravity(1600.0, 80.0), environment=env,
                         duration=0.05)
print(json.dumps({"compiled": compiled, "verified": len(verified), "kernel": res.info.kernel,
                  "z": float(res.environment.root_q[-1, 0])}))
"""


def test_a_second_process_neither_compiles_nor_verifies_the_environment_kernel(
    tmp_path: Path,
) -> None:
    import json
    import os
    import subprocess
    import sys

    env = {**os.environ, "BIPED_PIN_CACHE_DIR": str(tmp_path / "checks")}
    runs = []
    for _ in range(2):
        out = subprocess.run([sys.executable, "-c", _SECOND], capture_output=True, text=True,
                             env=env, check=True)  # fmt: skip
        runs.append(json.loads(out.stdout.strip().splitlines()[-1]))
    first, second = runs
    assert first["kernel"] == second["kernel"] == "compiled-environment"
    assert first["verified"] == 1 and second["verified"] == 0  # the outcome read from disk
    assert second["compiled"] == []  # numba's cache: nothing compiled
    assert second["z"] == first["z"]  # the same run, bit for bit
