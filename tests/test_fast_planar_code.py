"""The planar kernel's generated code (biped_pin.fast._planar_code): every copy of a definition
against its Python definition (py_func) on each branch, the whole loop against numba's loop
(biped_pin.fast.loop.run, general=None) to rounding, the step check's region bit for bit, and
the machine code kept on disk and loaded by a second process. No timing assertions."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from biped_pin.control.laws import PD, PDGravity, bind_controller
from biped_pin.fast import _planar_code, region, single, structs, trig
from biped_pin.fast import kernel as kn
from biped_pin.fast import loop as lp
from biped_pin.gait.reference import SetPoint
from biped_pin.gait.spline import QuinticSpline

_REL = 1e-12  # the generated code and numba contract multiply-adds differently


@pytest.fixture(scope="module")
def gait(biped: Any) -> Any:
    from biped_pin.gait.normative import gait_reference

    return gait_reference(biped, cycles=1, transition_time=0.4)


def _prep(bm: Any, ref: Any, ctrl: Any, t_end: float = 1.0) -> Any:
    prep, reason = single.prepare(bm, ref, bind_controller(ctrl, bm), None, t_end, "rk4")
    assert prep is not None and prep.general is None, reason
    return prep


def _writable(re: Any) -> Any:
    """``re`` with its own writable coefficients: the types numba compiled its loop for (the
    common run's prepare hands the generated code the reference's read-only ones)."""
    return re._replace(coeffs=np.array(re.coeffs))


def _loop(prep: Any, re: Any, q0: Any, v0: Any, dt: float, n: int, every: int,
          numba: bool, chunk: int | None = None, vmax: float = 1e3) -> tuple[Any, ...]:  # fmt: skip
    """A RECORD run through numba's lean loop or the generated code, in chunks of ``chunk``."""
    n_rec = -(-n // every) + 1
    rec6, rec1, sat = np.zeros((9, n_rec, 6)), np.zeros((5, n_rec)), np.zeros(6, np.int64)
    W, Mp = kn.workspace()
    W[kn.W_Q], W[kn.W_V] = q0, v0
    grid = structs.steps(dt, n, 0, every, vmax)
    out = lp.record_outputs(rec6, rec1, sat)
    row, hint, res = 0, 0, (0, -1, -1, 0)
    for k0 in range(0, n, chunk or n):
        k1 = min(n, k0 + (chunk or n))
        if numba:
            res = lp.run(prep.mo, _writable(re), prep.co, None, grid, out, W, Mp, lp.scratch(),
                         k0, k1, row, hint)  # fmt: skip
        else:
            res = _planar_code.run(prep.mo, re, prep.co, grid, out, W, Mp, k0, k1, row, hint)
        row, hint = res[0], res[3]
        if res[1] >= 0:
            break
    return rec6[:, : res[0]], rec1[:, : res[0]], res, W, Mp


def _close(a: np.ndarray, b: np.ndarray, rel: float = _REL) -> None:
    assert a.shape == b.shape
    scale = max(1.0, float(np.max(np.abs(b)))) if b.size else 1.0
    assert float(np.max(np.abs(a - b), initial=0.0)) <= rel * scale


@pytest.mark.parametrize("law", [PDGravity, PD], ids=["pd-g", "pd"])
@pytest.mark.parametrize(
    ("case", "every", "chunk"),
    [("gait", 1, None), ("gait", 7, 13), ("set-point", 3, None), ("held", 1, 57)],
)
def test_generated_loop_equals_numbas_loop(
    biped: Any, gait: Any, law: Any, case: str, every: int, chunk: int | None
) -> None:
    """Every recorded array, the returned row, hint and failure, and the state, reference cache
    and sample quantities left in W and Mp: generated code = numba's lean loop to rounding
    (periodic gait, a set point, a non-periodic curve held past its end, decimated, chunked)."""
    if case == "set-point":
        ref = SetPoint(biped.q_rest + 0.2)
    elif case == "held":
        ref = QuinticSpline(np.linspace(0.0, 0.3, 7), np.random.default_rng(3).normal(
            0.0, 0.3, (7, 6)))  # fmt: skip
    else:
        ref = gait
    ctrl = law(np.linspace(900.0, 1900.0, 6), np.linspace(40.0, 90.0, 6))
    prep = _prep(biped, ref, ctrl)
    q0, v0 = np.asarray(gait(0.0)[0]) + 0.05, np.zeros(6)
    fast = _loop(prep, prep.re, q0, v0, 1e-3, 600, every, False, chunk)
    slow = _loop(prep, prep.re, q0, v0, 1e-3, 600, every, True, chunk)
    assert fast[2] == slow[2]
    for a, b in zip(fast[:2], slow[:2], strict=True):
        for c in range(a.shape[0]):
            _close(a[c], b[c])
    rows = [kn.W_Q, kn.W_V, kn.W_QD, kn.W_VD, kn.W_AD, kn.W_TAU, kn.W_G, kn.W_CS, kn.W_A1, kn.W_E]
    _close(fast[3][rows], slow[3][rows])
    assert fast[3][kn.W_TREF, 0] == slow[3][kn.W_TREF, 0]
    _close(fast[4], slow[4])


def test_a_diverging_run_stops_at_the_same_step_and_joint(biped: Any, gait: Any) -> None:
    """The divergence check (non-finite or |v| > vmax): the same failed step, joint, rows and
    runaway state as numba's loop."""
    prep = _prep(biped, gait, PDGravity(1600.0, 80.0))
    q0, v0 = np.asarray(gait(0.0)[0]), np.zeros(6)
    fast = _loop(prep, prep.re, q0, v0, 9e-3, 400, 1, False, vmax=30.0)  # unstable step
    slow = _loop(prep, prep.re, q0, v0, 9e-3, 400, 1, True, vmax=30.0)
    assert fast[2][1] >= 0 and fast[2] == slow[2]
    _close(fast[3][[kn.W_Q, kn.W_V]], slow[3][[kn.W_Q, kn.W_V]], 1e-9)


def _python_stage(prep: Any, q: np.ndarray, v: np.ndarray, W: np.ndarray) -> dict[str, Any]:
    """The first stage and the sample from the Python definitions (py_func of trig.sincos,
    kernel.leg_terms, pd_law, ldl_solve, sample) at (q, v), the reference in W."""
    P, idx, co = prep.mo.P, prep.mo.idx, prep.co
    if np.max(np.abs(q)) > trig.FAST_LIMIT:  # trig.stage_sincos: libm for all six
        sc = [(math.sin(x), math.cos(x)) for x in q]
    else:
        sc = [trig.sincos.py_func(x) for x in q]
    a, tau, g = np.zeros(6), np.zeros(6), np.zeros(6)
    Mp, cs = np.zeros((2, 6)), np.zeros(6)
    for lg in range(2):
        ii = idx[lg]
        args = [x for i in ii for x in sc[i]] + [v[i] for i in ii]
        t = kn.leg_terms.py_func(P, lg, *args)
        m, hh, gg = t[0:6], t[6:9], t[9:12]
        tq = [kn.pd_law.py_func(co.kind, co.kp[i, i] * (W[kn.W_QD, i] - q[i]),
                                co.kv[i, i] * (W[kn.W_VD, i] - v[i]), gg[j])
              for j, i in enumerate(ii)]  # fmt: skip
        acc = kn.ldl_solve.py_func(*m, *(tq[j] - hh[j] - gg[j] for j in range(3)))
        a[ii], tau[ii], g[ii], Mp[lg] = acc, tq, gg, m
        cs[3 * lg : 3 * lg + 3] = sc[ii[0]][1], t[12], t[13]
    Ws = W.copy()
    Ws[kn.W_Q], Ws[kn.W_V], Ws[kn.W_TAU], Ws[kn.W_G], Ws[kn.W_CS] = q, v, tau, g, cs
    sample = kn.sample.py_func(prep.mo, co, Mp, Ws)
    return {"a": a, "tau": tau, "g": g, "M": Mp, "cs": cs, "sample": np.array(sample)}


@pytest.mark.parametrize("law", [PDGravity, PD], ids=["pd-g", "pd"])
def test_first_stage_equals_the_python_definitions(biped: Any, law: Any) -> None:
    """Accelerations, torques, g, M, link cosines and the sample (kinetic, potential, V, Vdot)
    of the generated stage = the Python definitions at seeded states, angles in every
    quadrant of the polynomial sine and beyond trig.FAST_LIMIT (libm), to 1e-13 relative."""
    ctrl = law(np.linspace(900.0, 1900.0, 6), np.linspace(40.0, 90.0, 6))
    ref = SetPoint(np.linspace(-0.3, 0.4, 6))
    prep = _prep(biped, ref, ctrl)
    rng = np.random.default_rng(20141023)
    states = [(rng.uniform(-7.0, 7.0, 6), rng.uniform(-5.0, 5.0, 6)) for _ in range(12)]
    states.append((np.array([0.0, np.pi / 2, np.pi, -np.pi / 4, 3 * np.pi / 4, 2e5]), np.ones(6)))
    for q, v in states:
        rec6, rec1 = np.zeros((9, 1, 6)), np.zeros((5, 1))
        W, Mp = kn.workspace()
        W[kn.W_Q], W[kn.W_V] = q, v
        grid = structs.steps(1.0, 0, 0, 1, np.inf)
        row = _planar_code.run(prep.mo, prep.re, prep.co, grid,
                               lp.record_outputs(rec6, rec1, np.zeros(6, np.int64)), W, Mp, 0, 0,
                               0, 0)  # fmt: skip
        assert row == (1, -1, -1, 0)
        Wr = np.zeros((kn.NW, 6))
        kn.reference.py_func(prep.re.breaks, prep.re.coeffs, prep.re.periodic, 0.0, Wr, 0)
        want = _python_stage(prep, q, v, Wr)
        _close(rec6[2, 0], want["a"], 1e-13)
        _close(rec6[3, 0], want["tau"], 1e-13)
        _close(W[kn.W_G], want["g"], 1e-13)
        _close(W[kn.W_CS], want["cs"], 1e-13)
        _close(Mp, want["M"], 1e-13)
        _close(rec1[[3, 4, 1, 2], 0], want["sample"], 1e-13)


@pytest.mark.parametrize("periodic", [True, False], ids=["periodic", "held"])
def test_generated_reference_equals_kernel_reference(periodic: bool) -> None:
    """q_des, v_des, a_des of every sample = kernel.reference.py_func at the sample's time:
    steps that jump several segments (the bisection), times before, inside and past the curve
    (wrapped or held), to 1e-14 relative."""
    rng = np.random.default_rng(7)
    breaks = np.cumsum(np.r_[0.2, rng.uniform(0.01, 0.2, 15)])
    coeffs = rng.normal(0.0, 1.0, (15, 6, 6))
    re = structs.Curve(breaks, coeffs, periodic)
    co = structs.law(kn.PD, np.zeros((6, 6)), np.zeros((6, 6)), np.full(6, np.inf))
    mo = structs.Legs(np.ones((2, 12)), np.array([[0, 1, 2], [3, 4, 5]]), 0.0)
    n, dt = 300, 0.0137
    rec6, rec1 = np.zeros((9, n + 1, 6)), np.zeros((5, n + 1))
    W, Mp = kn.workspace()
    grid = structs.steps(dt, n, 0, 1, np.inf)
    out = lp.record_outputs(rec6, rec1, np.zeros(6, np.int64))
    _planar_code.run(mo, re, co, grid, out, W, Mp, 0, n, 0, 0)
    Wp = np.zeros((kn.NW, 6))
    hint = 0
    for k in range(n + 1):
        hint = kn.reference.py_func(breaks, coeffs, periodic, k * dt, Wp, hint)
        for c, r in enumerate((kn.W_QD, kn.W_VD, kn.W_AD)):
            _close(rec6[4 + c, k], Wp[r], 1e-14)


@pytest.mark.parametrize("law", [PDGravity, PD], ids=["pd-g", "pd"])
def test_generated_jacobians_equal_numbas(biped: Any, gait: Any, law: Any) -> None:
    """The step check's central differences (JACOBIAN mode) = numba's loop to rounding."""
    prep = _prep(biped, gait, law(np.linspace(900.0, 1900.0, 6), np.linspace(40.0, 90.0, 6)))
    rng = np.random.default_rng(5)
    R = rng.normal(0.0, 0.5, (5, 3, 6))
    fast, slow = np.zeros((5, 12, 12)), np.zeros((5, 12, 12))
    _planar_code.jacobians(prep.mo, prep.co, R, fast, 1e-6)
    W, Mp = kn.workspace()
    lp.run(prep.mo, _writable(prep.re), prep.co, None, structs.steps(0.0, 119, 0, 1, np.inf),
           lp.jacobian_outputs(R, slow, 1e-6), W, Mp, lp.scratch(), 0, 119, 0, 0)  # fmt: skip
    _close(fast, slow, 1e-9)  # differences of 1e-6: rounding of the stage / 2e-6


def test_the_common_run_reads_the_references_own_coefficients(biped: Any, gait: Any) -> None:
    """prepare gives the generated code the curve's coefficients without a copy (read-only,
    the same memory); a run that needs numba's loop (torque limits) gets a writable copy, and
    both give the trajectory of a run whose coefficients are a fresh writable copy, bit for bit
    (generated) and to rounding (numba's loop, 1e-12)."""
    import dataclasses as dc

    prep = _prep(biped, gait, PDGravity(1600.0, 80.0))
    assert np.shares_memory(prep.re.coeffs, gait.trajectory.coeffs)
    assert not prep.re.coeffs.flags.writeable
    q0, v0, _ = gait(0.0)
    own = single.run(prep, q0, v0, 1e-3, 500, 0, 1, 1e3)
    copied = dc.replace(prep, re=_writable(prep.re))
    assert np.array_equal(single.run(copied, q0, v0, 1e-3, 500, 0, 1, 1e3).rec6, own.rec6)
    limited = dc.replace(prep, co=prep.co._replace(lim=np.full(6, 1e300)))  # numba's loop
    general = single.run(limited, q0, v0, 1e-3, 500, 0, 1, 1e3)
    _close(general.rec6, own.rec6)
    _close(general.rec1, own.rec1)
    assert not prep.re.coeffs.flags.writeable  # the reference's own array untouched


def test_region_equals_its_python_definition_bit_for_bit() -> None:
    """ray_limits (generated) = region._scan (Python) exactly, on seeded rays and the axes."""
    rng = np.random.default_rng(11)
    th = np.r_[rng.uniform(0.0, 2.0 * np.pi, 200), 0.0, np.pi / 2, np.pi, 3 * np.pi / 4]
    ur, ui = np.cos(th), np.sin(th)
    want = np.empty(th.size)
    region._scan(ur, ui, want)
    got = region.ray_limits(ur, ui)
    assert np.array_equal(got, want)
    assert got[-2] == pytest.approx(2.785293563405282, rel=1e-10)  # RK4 on the real axis
    assert math.isclose(got[-3], 2.0 * math.sqrt(2.0), rel_tol=1e-10)  # imaginary: 2 sqrt(2)


_CODE = r"""
import json
import numpy as np
import biped_pin
from biped_pin import simulate
from biped_pin.control.laws import PDGravity, bind_controller
from biped_pin.fast import _planar_code, single
from biped_pin.gait.normative import gait_reference
bm = biped_pin.load_model()
ref, law = gait_reference(bm), PDGravity(100.0, 5.0)
single.prepare(bm, ref, bind_controller(law, bm), None, 0.05, "rk4")
before = single.first_use()  # what the progress bar says before stepping
res = simulate(bm, ref, law, duration=0.05)
(code,) = _planar_code._BY_MODEL.values()
print(json.dumps({"origin": code.origin, "q": res.q[-1].tolist(), "before": before,
                  "after": single.first_use()}))
"""


def test_the_machine_code_is_kept_on_disk_and_loaded(tmp_path: Path) -> None:
    """A first process compiles the model's code and writes it to the cache folder, a second
    loads it (same numbers bit for bit, the file untouched), a damaged file is compiled and
    written again; the first-use state the progress bar reads says so (the first process:
    the model check compiled the model's code, the step check's region is still to compile;
    the second: both to load)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "n"),
           "BIPED_PIN_CACHE_DIR": str(tmp_path / "c")}  # fmt: skip

    def run() -> dict[str, Any]:
        out = subprocess.run([sys.executable, "-c", _CODE], capture_output=True, text=True,
                             env=env, check=True)  # fmt: skip
        return dict(json.loads(out.stdout.strip().splitlines()[-1]))

    first = run()
    (path,) = (tmp_path / "n").glob("biped_pin-*/planar-*.bin")
    stamp = path.stat().st_mtime_ns
    second = run()
    assert (first["origin"], second["origin"]) == ("compiled", "loaded")
    assert (first["before"], second["before"]) == ("compile", "load")
    assert first["after"] == second["after"] == "ready"
    assert second["q"] == first["q"] and path.stat().st_mtime_ns == stamp
    blob = bytearray(path.read_bytes())
    blob[len(blob) // 2] ^= 0xFF
    path.write_bytes(bytes(blob))
    third = run()
    assert third["origin"] == "compiled" and third["q"] == first["q"]
    assert run()["origin"] == "loaded"
