"""QuinticSpline: knots met to rounding however the pieces are conditioned, and the
minimum-jerk solve (numpy block elimination) against an independent sparse solve and the
variational conditions it must satisfy."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.sparse import csc_matrix
from scipy.sparse.linalg import splu

from biped_pin.errors import TrajectoryError
from biped_pin.gait.spline import QuinticSpline
from biped_pin.gait.tables import load_gait_table
from biped_pin.gait.trajectory import PiecewiseQuintic, concatenate

EPS = np.finfo(float).eps

# Hypothesis found it for tests/test_properties.py::test_valid_knots_give_a_spline_through_them
# (knot gaps 1 ms then 9 s, values up to 250); this is its worst sign pattern.
JUMP_TIMES = 100.0 + np.array([0.0, 1e-3, 9.001])
JUMP_POS = np.array([250.0, -250.0, 250.0])


def _old_horner_end(c: np.ndarray, h: float) -> float:
    """The value at the far end of a piece by Horner's rule in t - breaks[i], as the
    evaluator read every piece before (and the compiled kernels still do)."""
    acc = c[5]
    for k in range(4, -1, -1):
        acc = acc * h + c[k]
    return float(acc)


def test_last_knot_after_a_millisecond_jump_is_met_to_rounding() -> None:
    """Bound: Horner's rule at the far end t = breaks[i] + h computes sum_k c_k h^k with an
    error up to gamma_10 sum_k |c_k| h^k (gamma_n = n eps / (1 - n eps); Higham, Accuracy and
    Stability of Numerical Algorithms, 2002, section 5.1), plus the coefficients' own rounding
    of the same size. Here the last piece starts at -250 with v ~ 1e6, a ~ 1e9: the terms
    reach 5e11 and cancel to 250, so the power basis cannot give that knot better than
    ~1e-5 (the property's 1e-7 relative tolerance is 2.5e-5). From the piece's right end the
    value is its first coefficient, the knot itself: exact."""
    s = QuinticSpline(JUMP_TIMES, JUMP_POS)
    h = float(s.breaks[-1] - s.breaks[-2])
    c = s.coeffs[-1, :, 0]
    size = float(np.sum(np.abs(c) * h ** np.arange(6)))
    assert size > 1e11  # so the power basis' end is uncertain by eps * size > 1e-5
    assert abs(_old_horner_end(c, h) - JUMP_POS[-1]) > 1e-7 * (1.0 + 250.0)  # the old miss
    scale = 1.0 + np.abs(JUMP_POS).max()
    q, v, a = s(JUMP_TIMES)
    np.testing.assert_allclose(q[:, 0], JUMP_POS, rtol=0, atol=1e-12 * scale)
    for k, tk in enumerate(JUMP_TIMES):
        qs, vs, as_ = s(float(tk))
        assert abs(qs[0] - JUMP_POS[k]) <= 1e-12 * scale
        np.testing.assert_allclose(vs, s.knot_velocities[k], rtol=1e-12)
        np.testing.assert_allclose(as_, s.knot_accelerations[k], rtol=1e-12)
    np.testing.assert_allclose(v, s.knot_velocities, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a, s.knot_accelerations, rtol=1e-12, atol=1e-12)
    # the curves built from it keep the exact end (hold beyond it too)
    for curve in (s.to_piecewise(), concatenate([s]), s.to_piecewise().shifted(0.0)):
        assert abs(curve(float(JUMP_TIMES[-1]))[0][0] - JUMP_POS[-1]) <= 1e-12 * scale
        assert abs(curve(JUMP_TIMES[-1:] + 1.0)[0][0, 0] - JUMP_POS[-1]) <= 1e-12 * scale


def _draw(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The property's distribution: 2..8 knots, gaps 1e-3..10 s, t0 in +-100, values +-1e3."""
    k, n = int(rng.integers(2, 9)), int(rng.integers(1, 4))
    gaps = np.where(rng.random(k - 1) < 0.5, 10 ** rng.uniform(-3, 1, k - 1), 1e-3)
    times = rng.uniform(-100, 100) + np.concatenate([[0.0], np.cumsum(gaps)])
    pos = rng.uniform(-1e3, 1e3, (k, n)) * (rng.random((k, n)) < 0.8)
    return times, pos


@pytest.mark.parametrize("mode", ["smooth", "matlab"])
@pytest.mark.parametrize("periodic", [False, True])
def test_seeded_knots_are_met_to_rounding(mode: str, periodic: bool) -> None:
    rng = np.random.default_rng(16)
    for _ in range(150):
        times, pos = _draw(rng)
        if periodic:
            pos[-1] = pos[0]
        s = QuinticSpline(times, pos, periodic=periodic, mode=mode)
        scale = 1.0 + np.abs(pos).max()
        assert np.abs(s(times)[0] - pos).max() <= 1e-12 * scale
        for tk, pk in zip(times, pos, strict=True):
            assert np.abs(s(float(tk))[0] - pk).max() <= 1e-12 * scale


def test_right_coefficients_of_a_known_quintic() -> None:
    """q = t^5 on [0, 2]: about t = 2, q = sum_j C(5, j) 2^(5-j) (t - 2)^j."""
    c = np.zeros((1, 6, 1))
    c[0, 5, 0] = 1.0
    pq = PiecewiseQuintic(np.array([0.0, 2.0]), c)
    assert pq.right_coeffs is not None
    np.testing.assert_array_equal(pq.right_coeffs[0, :, 0], [32.0, 80.0, 80.0, 40.0, 10.0, 1.0])
    q, v, a = pq(np.array([1.5, 2.0]))
    np.testing.assert_allclose(q[:, 0], [1.5**5, 32.0], rtol=1e-15)
    np.testing.assert_allclose(v[:, 0], [5 * 1.5**4, 80.0], rtol=1e-15)
    np.testing.assert_allclose(a[:, 0], [20 * 1.5**3, 160.0], rtol=1e-15)
    wrong = pq.right_coeffs.copy()
    wrong[0, 0, 0] = 32.001
    with pytest.raises(TrajectoryError, match=r"right_coeffs\[0, 0, 0\]"):
        PiecewiseQuintic(pq.breaks, c, right_coeffs=wrong)
    with pytest.raises(TrajectoryError, match="right_coeffs has shape"):
        PiecewiseQuintic(pq.breaks, c, right_coeffs=np.zeros((1, 6, 2)))


# -- the minimum-jerk solve --------------------------------------------------------------


def _jerk_gram(T: float) -> np.ndarray:
    """G (6, 6): int_0^T q'''^2 dt = y^T G y for y = (p0, v0, a0, p1, v1, a1), derived here
    from the six end conditions (not the package's Hermite table); 3-point Gauss-Legendre
    is exact for the degree-4 integrand."""
    k = np.arange(6.0)

    def rows(tau: float) -> np.ndarray:
        with np.errstate(divide="ignore", invalid="ignore"):
            p = np.where(k >= 0, tau**k, 0.0)
            d1 = np.where(k >= 1, k * tau ** (k - 1), 0.0)
            d2 = np.where(k >= 2, k * (k - 1) * tau ** (k - 2), 0.0)
        return np.stack([p, d1, d2])

    E = np.vstack([rows(0.0), rows(T)])  # E c = y
    Einv = np.linalg.inv(E)
    x, w = np.polynomial.legendre.leggauss(3)
    J = np.zeros((6, 6))
    for xi, wi in zip(0.5 * T * (x + 1.0), 0.5 * T * w, strict=True):
        with np.errstate(divide="ignore", invalid="ignore"):
            d3 = np.where(k >= 3, k * (k - 1) * (k - 2) * xi ** (k - 3), 0.0)
        J += wi * np.outer(d3, d3)
    return Einv.T @ J @ Einv


def _sparse_min_jerk(
    t: np.ndarray, p: np.ndarray, vel: np.ndarray, acc: np.ndarray, periodic: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Knot (v, a) minimising the jerk energy: the free part of the stationarity equations,
    one joint at a time, by scipy's sparse LU (the solver the spline used before)."""
    K, n = p.shape
    nk = K - 1 if periodic else K
    knot = np.arange(K) % nk
    H = np.zeros((3 * nk, 3 * nk))
    for m in range(K - 1):
        idx = np.r_[3 * knot[m] : 3 * knot[m] + 3, 3 * knot[m + 1] : 3 * knot[m + 1] + 3]
        np.add.at(H, np.ix_(idx, idx), _jerk_gram(float(t[m + 1] - t[m])))  # repeats add up
    v_out, a_out = vel[:nk].copy(), acc[:nk].copy()
    for j in range(n):
        z = np.stack([p[:nk, j], vel[:nk, j], acc[:nk, j]], axis=1).ravel()
        free = np.isnan(z)
        f, g = np.flatnonzero(free), np.flatnonzero(~free)
        zf = splu(csc_matrix(H[np.ix_(f, f)])).solve(-H[np.ix_(f, g)] @ z[g])
        z[f] = zf
        v_out[:, j], a_out[:, j] = z.reshape(nk, 3)[:, 1], z.reshape(nk, 3)[:, 2]
    return v_out[knot], a_out[knot]


def _free_pattern(
    rng: np.random.Generator, K: int, n: int, periodic: bool
) -> tuple[np.ndarray, np.ndarray]:
    vel = np.where(rng.random((K, n)) < 0.6, np.nan, rng.normal(0.0, 50.0, (K, n)))
    acc = np.where(rng.random((K, n)) < 0.6, np.nan, rng.normal(0.0, 50.0, (K, n)))
    if periodic:
        vel[-1], acc[-1] = vel[0], acc[0]
    elif K == 2:
        vel[0] = 0.0  # two knots with all four end values free are underdetermined
    return vel, acc


@pytest.mark.parametrize("periodic", [False, True])
def test_min_jerk_equals_an_independent_sparse_solve(periodic: bool) -> None:
    rng = np.random.default_rng(1416 + periodic)
    worst = 0.0
    for case in range(60):
        K, n = int(rng.integers(2, 30)), int(rng.integers(1, 4))
        t = rng.uniform(-5, 5) + np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, K - 1))])
        p = rng.uniform(-100, 100, (K, n))
        if periodic:
            p[-1] = p[0]
        vel, acc = (None, None) if case % 4 == 0 else _free_pattern(rng, K, n, periodic)
        s = QuinticSpline(t, p, vel, acc, periodic=periodic)
        if vel is None:  # the defaults: interior free, ends at rest (periodic: all free)
            vel, acc = np.full((K, n), np.nan), np.full((K, n), np.nan)
            if not periodic:
                vel[[0, -1]] = acc[[0, -1]] = 0.0
        v_ref, a_ref = _sparse_min_jerk(t, p, vel, acc, periodic)
        h = float(np.diff(t).min())  # the natural scales of a knot's velocity and acceleration
        vs = 1.0 + np.abs(v_ref).max() + np.abs(p).max() / h
        as_ = 1.0 + np.abs(a_ref).max() + vs / h
        err = max(np.abs(s.knot_velocities - v_ref).max() / vs,
                  np.abs(s.knot_accelerations - a_ref).max() / as_)  # fmt: skip
        worst = max(worst, err)
    assert worst <= 1e-12


def _jumps(s: QuinticSpline) -> np.ndarray:
    """(K, 6, n): derivative d of the piece after knot k minus the piece before it (the wrap
    for k = 0 when periodic; NaN where there is no piece), from the two expansions."""
    pq = s.to_piecewise()
    assert pq.right_coeffs is not None
    fact = np.array([1.0, 1.0, 2.0, 6.0, 24.0, 120.0])[None, :, None]
    after, before = pq.coeffs * fact, pq.right_coeffs * fact
    K, n = s.times.size, s.n_dof
    out = np.full((K, 6, n), np.nan)
    out[1:-1] = after[1:] - before[:-1]
    if s.periodic:
        out[0] = out[-1] = after[0] - before[-1]
    else:
        out[0], out[-1] = after[0], -before[-1]  # the natural conditions read these
    return out


@pytest.mark.parametrize("periodic", [False, True])
def test_min_jerk_meets_its_variational_conditions(periodic: bool) -> None:
    """First variation of int q'''^2: jerk continuous where a knot's acceleration is free,
    snap continuous where its velocity is free; at a free end, jerk = 0 (free acceleration)
    and snap = 0 (free velocity). Positions, velocities and accelerations stay continuous;
    a periodic spline is C4 through the wrap when every value there is free."""
    rng = np.random.default_rng(2014 + periodic)
    for _ in range(40):
        K, n = int(rng.integers(3, 25)), int(rng.integers(1, 4))
        t = np.concatenate([[0.0], np.cumsum(rng.uniform(0.5, 1.5, K - 1))])
        p = rng.uniform(-1.0, 1.0, (K, n))
        if periodic:
            p[-1] = p[0]
        vel, acc = _free_pattern(rng, K, n, periodic)
        s = QuinticSpline(t, p, vel, acc, periodic=periodic)
        jump = _jumps(s)
        scale = 1.0 + np.abs(s.coeffs * np.array([1, 1, 2, 6, 24, 120.0])[None, :, None]).max()
        tol = 1e-10 * scale
        inner = slice(None) if periodic else slice(1, -1)
        assert np.abs(jump[inner, :3]).max() <= tol  # C2 by construction
        free_a, free_v = np.isnan(acc), np.isnan(vel)
        assert np.abs(np.where(free_a, jump[:, 3], 0.0)[inner]).max() <= tol
        assert np.abs(np.where(free_v, jump[:, 4], 0.0)[inner]).max() <= tol
        if not periodic:
            for k in (0, -1):
                assert np.abs(np.where(free_a[k], jump[k, 3], 0.0)).max() <= tol
                assert np.abs(np.where(free_v[k], jump[k, 4], 0.0)).max() <= tol
        np.testing.assert_allclose(s(t)[0], p, rtol=0, atol=1e-12 * (1.0 + np.abs(p).max()))


def test_default_reference_and_simulate_help_do_not_import_scipy_sparse(tmp_path: Path) -> None:
    """With the cache of checks warm (the first load of a URDF checks it with yourdfpy, which
    imports trimesh and scipy.spatial, hence scipy.sparse: not the gait's doing), building
    the default run's model and reference imports nothing of scipy.sparse; nor does
    ``biped-pin simulate --help``."""
    src = str(Path(__file__).resolve().parents[1] / "src")
    env = {
        **os.environ,
        "PYTHONPATH": src + os.pathsep + os.environ.get("PYTHONPATH", ""),
        "BIPED_PIN_CACHE_DIR": str(tmp_path / "checks"),
    }
    build = (
        "import sys\n"
        "from biped_pin.config import RunConfig\n"
        "from biped_pin.run import build_model, build_reference\n"
        "cfg = RunConfig()\n"
        "ref = build_reference(cfg, build_model(cfg))\n"
        "assert ref(0.5)[0].shape == (6,)\n"
        "print(sorted(m for m in sys.modules if m.startswith('scipy.sparse')))\n"
    )
    helptext = (
        "import sys\n"
        "from biped_pin.cli import main\n"
        "assert main(['simulate', '--help']) == 0\n"
        "print(sorted(m for m in sys.modules if m.startswith('scipy.sparse')))\n"
    )
    lines = []
    for code in (build, build, helptext):  # the first build fills the cache of checks
        out = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300
        )
        assert out.returncode == 0, out.stderr
        lines.append(out.stdout.strip().splitlines()[-1])
    assert lines[1:] == ["[]", "[]"]


def test_parsed_tables_are_shared_and_immutable() -> None:
    a, b = load_gait_table("opensim"), load_gait_table("opensim")
    assert a is b  # parsed once per content
    assert not (a.hip.flags.writeable or a.knee.flags.writeable or a.ankle.flags.writeable)
    assert load_gait_table("winter2009") is not a
