"""The batch's generated code (continuous PD / PD + gravity, diagonal gains, no limits) against
numba's lanes kernel (the batch's truth, itself tested against the one-run-at-a-time loop) and
against single runs of ``simulate``; it compiles no numba function. No timing assertions."""

from __future__ import annotations

import dataclasses
import json
import os
import subprocess
import sys
from typing import Any

import numpy as np
import pytest

from biped_pin.control.laws import PD, PDGravity
from biped_pin.fast import _batch_code, simulate_batch
from biped_pin.fast import batch as fb
from biped_pin.fast.kernel import COMPUTED_TORQUE, PD_GRAVITY
from biped_pin.fast.loop import general
from biped_pin.fast.structs import Law
from biped_pin.sim.closed_loop import simulate

_METRICS = ("rms_error", "peak_error", "rms_torque", "peak_torque", "peak_velocity",
            "peak_power", "net_work", "positive_work", "V_max_increase", "Vdot_max", "q_final",
            "v_final", "trajectories")  # fmt: skip
_EXACT = ("status", "fail_time", "fail_joint", "duration", "saturated", "V_monotone")


@pytest.fixture(scope="module")
def gait(biped: Any) -> Any:
    from biped_pin.gait.normative import gait_reference

    return gait_reference(biped, cycles=1, transition_time=0.4)


def _spy(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Counts the runs the generated code takes."""
    calls: list[int] = []
    real = _batch_code.run

    def counted(*args: Any) -> None:
        calls.append(args[3].shape[0])
        real(*args)

    monkeypatch.setattr(fb._batch_code, "run", counted)
    return calls


@pytest.mark.parametrize("controller", ["pd-gravity", "pd"])
@pytest.mark.parametrize("every", [0, 3])
def test_generated_batch_equals_the_lanes_kernel(
    biped: Any, gait: Any, monkeypatch: pytest.MonkeyPatch, controller: str, every: int
) -> None:
    """11 runs (seeded gains and initial offsets), one with an RK4-unstable Kv that diverges
    mid-run: every metric, the final states and the trajectories equal numba's lanes kernel to
    1e-12 of their scale; status, failure time and joint exactly."""
    rng = np.random.default_rng(16)
    kp = rng.uniform(300.0, 2500.0, size=(11, 6))
    kv = rng.uniform(20.0, 90.0, size=(11, 6))
    kv[4] = 600.0  # Kv dt / I ~ 12 at dt = 1 ms, beyond RK4's real-axis limit (2.79): diverges
    q0 = gait(0.0)[0] + rng.normal(scale=0.05, size=(11, 6))
    kw: dict[str, Any] = dict(controller=controller, duration=0.5, dt=1e-3, record_every=every,
                              q0=q0)  # fmt: skip
    calls = _spy(monkeypatch)
    got = simulate_batch(biped, gait, kp, kv, **kw)
    assert calls == [11]
    monkeypatch.setattr(fb._batch_code, "lean", lambda *a: False)
    want = simulate_batch(biped, gait, kp, kv, **kw)
    assert calls == [11]  # the second went through numba's lanes
    assert want.status.tolist() == [0] * 4 + [1] + [0] * 6
    for name in _EXACT:
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), name)
    for name in _METRICS:
        a, b = getattr(got, name), getattr(want, name)
        if b is None:
            assert a is None and every == 0
            continue
        finite = np.isfinite(b)
        np.testing.assert_array_equal(np.isfinite(a), finite, name)
        scale = float(np.max(np.abs(b[finite]), initial=1.0))
        np.testing.assert_allclose(a[finite], b[finite], rtol=0.0, atol=1e-12 * scale,
                                   err_msg=name)  # fmt: skip


def test_generated_batch_equals_single_runs(
    biped: Any, gait: Any, monkeypatch: pytest.MonkeyPatch, tmp_path: Any
) -> None:
    """Each run's summary = ``simulate``'s with record_every = 1 (1e-9), its streamed q, v,
    tau = the single run's samples every 5 steps, for both laws."""
    kp = np.array([900.0, 1600.0, 2500.0])
    kv = np.array([[50.0] * 6, [80.0] * 6, [100.0] * 3 + [90.0] * 3])
    q0 = gait(0.0)[0] + 0.1
    calls = _spy(monkeypatch)
    for law, name in ((PDGravity, "pd-gravity"), (PD, "pd")):
        path = tmp_path / f"{name}.npy"
        batch = simulate_batch(biped, gait, kp, kv, controller=name, duration=0.5, q0=q0,
                               record_every=5, trajectory_file=path)  # fmt: skip
        stored = np.load(path, mmap_mode="r")
        assert np.all(batch.status == 0)
        for i in range(3):
            single = simulate(biped, gait, law(kp[i], np.diag(kv[i])), duration=0.5, q0=q0,
                              check_step=False)  # fmt: skip
            a, b = single.summary(), batch.summary(i)
            assert b.duration == pytest.approx(a.duration, abs=1e-12)
            for ja, jb in zip(a.joints, b.joints, strict=True):
                for f in dataclasses.fields(ja):
                    x, y = getattr(ja, f.name), getattr(jb, f.name)
                    if isinstance(x, float):
                        assert y == pytest.approx(x, rel=1e-9, abs=1e-9), f.name
                    else:
                        assert x == y, f.name
            for c, arr in enumerate((single.q, single.v, single.tau)):
                np.testing.assert_allclose(stored[i, :, c], arr[::5], atol=1e-9)
            np.testing.assert_allclose(batch.v_final[i], single.v[-1], atol=1e-9)
            assert batch.Vdot_max[i] == pytest.approx(float(single.Vdot.max()), abs=1e-9)
    assert calls == [3, 3]


@pytest.mark.parametrize("kind", [0, PD_GRAVITY, COMPUTED_TORQUE])
@pytest.mark.parametrize("hold", [0, 2])
@pytest.mark.parametrize("diag", [True, False])
@pytest.mark.parametrize("limited", [True, False])
def test_the_generated_path_is_taken_where_the_loop_is_lean(
    kind: int, hold: int, diag: bool, limited: bool
) -> None:
    """:func:`_batch_code.lean` agrees with the loop's own choice (``general`` None)."""
    lim = np.full(6, np.inf)
    if limited:
        lim[2] = 150.0
    kp = np.eye(6) if diag else np.eye(6) + 0.1
    co = Law(kind, kp, kp, lim, diag)
    flags = np.array([True, diag, True])
    assert _batch_code.lean(kind, hold, flags, lim) == (general(co, hold) is None)


def test_a_fresh_process_compiles_no_numba_function_for_the_common_batch(tmp_path: Any) -> None:
    """With empty caches the batch's first use writes its generated code (``batch-*.bin``) and
    numba compiles nothing; a second process loads that code."""
    script = r"""
import json
import numpy as np
from numba.core import event
compiled = []
class _Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", _Count())
import biped_pin
from biped_pin.fast import _batch_code, simulate_batch
from biped_pin.gait.reference import SetPoint
bm = biped_pin.load_model()
res = simulate_batch(bm, SetPoint(np.zeros(bm.nq)), np.full(3, 100.0), np.full(3, 5.0),
                     duration=0.05, record_every=2)
origin = [c.origin for c in _batch_code._BY_MODEL.values()]
print(json.dumps({"compiled": compiled, "origin": origin, "status": res.status.tolist()}))
"""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_DISABLE")}
    env["NUMBA_CACHE_DIR"] = str(tmp_path)
    out = []
    for _ in range(2):
        res = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             env=env, check=True)  # fmt: skip
        out.append(json.loads(res.stdout.splitlines()[-1]))
    assert out[0]["compiled"] == [] and out[1]["compiled"] == []
    assert [o["origin"] for o in out] == [["compiled"], ["loaded"]]
    assert out[0]["status"] == [0, 0, 0]
    assert len(list(tmp_path.rglob("batch-*.bin"))) == 1
