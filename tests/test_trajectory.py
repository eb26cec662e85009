"""Tests of biped_pin.gait.trajectory against independent truth (closed forms, scipy, FD)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.polynomial import polynomial as npoly
from scipy.interpolate import make_interp_spline

from biped_pin.errors import TrajectoryError
from biped_pin.gait.spline import QuinticSpline
from biped_pin.gait.trajectory import PiecewiseQuintic, QuinticSegment, concatenate

HYP = settings(max_examples=40, deadline=None)


def _random_knots(seed: int, K: int = 7, n: int = 3) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    t = np.concatenate([[rng.uniform(-1, 1)], rng.uniform(0.05, 1.0, K - 1)]).cumsum()
    return t, rng.normal(scale=2.0, size=(K, n))


def _one_sided(pc, i: int, side: str, d: int) -> np.ndarray:
    """d-th derivative at knot i from the left or right piece, via numpy.polynomial."""
    if side == "left":
        c, tau = pc.coeffs[i - 1], pc.breaks[i] - pc.breaks[i - 1]
    else:
        c, tau = pc.coeffs[i], 0.0
    return np.array([npoly.polyval(tau, npoly.polyder(c[:, j], d)) for j in range(c.shape[1])])


def _jerk_integral(pc, n: int = 4001) -> float:
    t = np.linspace(pc.t0, pc.t_end, n)
    j = pc(t, 3)[3]
    return float(np.trapezoid((j**2).sum(axis=1), t))


# ---------------------------------------------------------------- QuinticSegment


def test_segment_rest_to_rest_is_the_classical_polynomial() -> None:
    seg = QuinticSegment(0.0, 2.0, [0.0], [0.0], [0.0], [3.0], [0.0], [0.0])
    t = np.linspace(0.0, 2.0, 41)
    s = t / 2.0
    q, v, a = seg(t)
    np.testing.assert_allclose(q[:, 0], 3.0 * (10 * s**3 - 15 * s**4 + 6 * s**5), atol=1e-13)
    np.testing.assert_allclose(v[:, 0], 1.5 * (30 * s**2 - 60 * s**3 + 30 * s**4), atol=1e-12)
    np.testing.assert_allclose(a[:, 0], 0.75 * (60 * s - 180 * s**2 + 120 * s**3), atol=1e-12)


@HYP
@given(
    t0=st.floats(-5, 5),
    T=st.floats(0.05, 3.0),
    state=st.lists(st.floats(-10, 10), min_size=12, max_size=12),
)
def test_segment_boundary_values_exact(t0: float, T: float, state: list[float]) -> None:
    s = np.array(state).reshape(6, 2)
    seg = QuinticSegment(t0, t0 + T, *s)
    for t, ref in ((t0, s[:3]), (t0 + T, s[3:])):
        got = np.array(seg(t))
        scale = 1.0 + np.abs(s).max() / T**2
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(np.array(seg(np.array([t])))[:, 0], ref, atol=1e-12 * scale)


def test_segment_rejects_bad_input() -> None:
    z = np.zeros(2)
    with pytest.raises(TrajectoryError, match=r"t1=1\.0"):
        QuinticSegment(1.0, 1.0, z, z, z, z, z, z)
    with pytest.raises(TrajectoryError, match="v1 has shape"):
        QuinticSegment(0.0, 1.0, z, z, z, z, np.zeros(3), z)
    with pytest.raises(TrajectoryError, match="not finite"):
        QuinticSegment(0.0, 1.0, z, z, [np.nan, 0.0], z, z, z)


def test_stored_arrays_are_copies_and_read_only() -> None:
    p0 = np.array([1.0, 2.0])
    seg = QuinticSegment(0.0, 1.0, p0, p0, p0, p0, p0, p0)
    p0[0] = 99.0
    assert seg.p0[0] == 1.0
    with pytest.raises(ValueError, match="read-only"):
        seg.coeffs[0, 0, 0] = 1.0
    t, p = _random_knots(1)
    spl = QuinticSpline(t, p)
    p[0, 0] = 123.0
    assert spl.positions[0, 0] != 123.0
    assert not spl.breaks.flags.writeable and not spl.knot_velocities.flags.writeable


# ---------------------------------------------------------------- QuinticSpline


def test_spline_equals_scipy_clamped_quintic_spline() -> None:
    t, p = _random_knots(2, K=9)
    v0, v1, a0, a1 = (np.random.default_rng(3).normal(size=3) for _ in range(4))
    vel = np.full_like(p, np.nan)
    acc = np.full_like(p, np.nan)
    vel[0], vel[-1], acc[0], acc[-1] = v0, v1, a0, a1
    spl = QuinticSpline(t, p, vel, acc)
    ref = make_interp_spline(t, p, k=5, bc_type=([(1, v0), (2, a0)], [(1, v1), (2, a1)]))
    tt = np.linspace(t[0], t[-1], 777)
    out = spl(tt, 4)
    for d in range(5):
        scale = np.abs(ref(tt, d)).max()
        np.testing.assert_allclose(out[d], ref(tt, d), atol=1e-10 * scale)


def test_periodic_spline_equals_scipy_periodic_quintic() -> None:
    t, p = _random_knots(4, K=8)
    p[-1] = p[0]
    spl = QuinticSpline(t, p, periodic=True)
    ref = make_interp_spline(t, p, k=5, bc_type="periodic")
    tt = np.linspace(t[0], t[-1], 501)
    for d in range(4):
        np.testing.assert_allclose(spl(tt, 3)[d], ref(tt, d), atol=1e-9 * np.abs(ref(tt, d)).max())


def test_default_ends_are_rest_and_interior_is_c4() -> None:
    t, p = _random_knots(5)
    spl = QuinticSpline(t, p)
    for end in (t[0], t[-1]):
        _, v, a = spl(end)
        assert np.abs(v).max() < 1e-12 and np.abs(a).max() < 1e-12
    for i in range(1, len(t) - 1):
        for d in range(5):
            left, right = _one_sided(spl, i, "left", d), _one_sided(spl, i, "right", d)
            scale = 1.0 + np.abs(left).max()
            np.testing.assert_allclose(left, right, atol=1e-9 * scale, err_msg=f"knot {i} d{d}")


def test_free_values_minimise_integrated_squared_jerk() -> None:
    t, p = _random_knots(6, K=6, n=2)
    spl = QuinticSpline(t, p)
    best = _jerk_integral(spl)
    rng = np.random.default_rng(7)
    for _ in range(5):
        v = spl.knot_velocities + rng.normal(scale=0.05, size=p.shape) * [
            [0],
            [1],
            [1],
            [1],
            [1],
            [0],
        ]
        a = spl.knot_accelerations.copy()
        other = QuinticSpline(t, p, v, a, mode="matlab")  # every value given
        assert _jerk_integral(other) > best


def test_natural_free_end_has_zero_jerk_and_snap() -> None:
    t, p = _random_knots(8)
    free = np.full_like(p, np.nan)
    spl = QuinticSpline(t, p, free, free)
    for end in (t[0], t[-1]):
        jerk, snap = spl(end, 4)[3:]
        assert np.abs(jerk).max() < 1e-8 and np.abs(snap).max() < 1e-8


def test_free_acceleration_only_gives_c3_and_given_velocity_is_kept() -> None:
    t, p = _random_knots(9)
    vel = np.random.default_rng(10).normal(size=p.shape)
    spl = QuinticSpline(t, p, vel)  # accelerations None: interior free, ends zero
    np.testing.assert_allclose(spl(t)[1], vel, atol=1e-11)
    for i in range(1, len(t) - 1):
        left, right = _one_sided(spl, i, "left", 3), _one_sided(spl, i, "right", 3)
        np.testing.assert_allclose(left, right, atol=1e-9 * (1 + np.abs(left).max()))


def test_joints_with_different_free_patterns() -> None:
    t, p = _random_knots(11, n=2)
    vel = np.full_like(p, np.nan)
    vel[:, 1] = 0.5  # joint 1 fully given, joint 0 free
    vel[[0, -1], 0] = 0.0
    both = QuinticSpline(t, p, vel)
    alone = QuinticSpline(t, p[:, :1])
    np.testing.assert_allclose(both(t)[1][:, 1], 0.5, atol=1e-12)
    tt = np.linspace(t[0], t[-1], 99)
    np.testing.assert_allclose(both(tt)[0][:, 0], alone(tt)[0][:, 0], atol=1e-12)


@HYP
@given(
    seed=st.integers(0, 10_000),
    K=st.integers(2, 9),
    periodic=st.booleans(),
    mode=st.sampled_from(["smooth", "matlab"]),
)
def test_property_interpolation_boundaries_and_c2(
    seed: int, K: int, periodic: bool, mode: str
) -> None:
    t, p = _random_knots(seed, K=K, n=2)
    rng = np.random.default_rng(seed + 1)
    vel = np.full_like(p, np.nan) if mode == "smooth" else rng.normal(size=p.shape)
    vel[0], vel[-1] = rng.normal(size=2), rng.normal(size=2)
    if periodic:
        p[-1], vel[-1] = p[0], vel[0]
    spl = QuinticSpline(t, p, vel, None, periodic=periodic, mode=mode)  # type: ignore[arg-type]
    q, v, a = spl(t)
    scale = 1.0 + np.abs(p).max() + np.abs(vel[np.isfinite(vel)]).max()
    np.testing.assert_allclose(q, p, atol=1e-12 * scale)
    np.testing.assert_allclose(v[[0, -1]], vel[[0, -1]], atol=1e-10 * scale / np.diff(t).min())
    if not periodic:
        np.testing.assert_allclose(a[[0, -1]], 0.0, atol=1e-10 * scale / np.diff(t).min() ** 2)
    for i in range(1, K - 1):
        for d in range(3):
            left, right = _one_sided(spl, i, "left", d), _one_sided(spl, i, "right", d)
            np.testing.assert_allclose(left, right, atol=1e-9 * (1 + np.abs(left).max()))


def test_periodic_wrap_and_end_derivatives_equal() -> None:
    t, p = _random_knots(12)
    p[-1] = p[0] + 1e-12
    spl = QuinticSpline(t, p, periodic=True)
    period = t[-1] - t[0]
    tt = np.linspace(t[0], t[-1], 73)
    for k in (-2, 1, 3):
        for d, (x, y) in enumerate(zip(spl(tt + k * period, 3), spl(tt, 3), strict=True)):
            np.testing.assert_allclose(x, y, atol=1e-8 * (1 + np.abs(y).max()), err_msg=f"d{d}")
    for d in range(5):
        left, right = _one_sided(spl, len(t) - 1, "left", d), _one_sided(spl, 0, "right", d)
        np.testing.assert_allclose(left, right, atol=1e-9 * (1 + np.abs(left).max()))


def test_derivatives_match_central_differences() -> None:
    t, p = _random_knots(13)
    spl = QuinticSpline(t, p)
    tt = np.linspace(t[0] + 0.01, t[-1] - 0.01, 37)
    h = 1e-5
    out = spl(tt, 4)
    for d in range(4):
        fd = (spl(tt + h, d)[d] - spl(tt - h, d)[d]) / (2 * h)
        np.testing.assert_allclose(out[d + 1], fd, rtol=1e-5, atol=1e-5 * np.abs(fd).max())


def test_vectorised_equals_scalar_and_shapes() -> None:
    t, p = _random_knots(14)
    spl = QuinticSpline(t, p)
    tt = np.linspace(t[0] - 0.5, t[-1] + 0.5, 41).reshape(41, 1)
    vec = spl(tt, 5)
    assert vec[0].shape == (41, 1, 3) and len(vec) == 6
    for k, tk in enumerate(tt.ravel()):
        sca = spl(float(tk), 5)
        for d in range(6):
            np.testing.assert_allclose(sca[d], vec[d][k, 0], atol=1e-9 * (1 + np.abs(sca[d]).max()))
    assert spl(t[0], 0)[0].shape == (3,)


def test_outside_range_holds_or_raises() -> None:
    t, p = _random_knots(15)
    vel = np.ones_like(p)
    spl = QuinticSpline(t, p, vel, mode="matlab")
    for tk, ref in ((t[0] - 1.0, p[0]), (t[-1] + 2.0, p[-1])):
        q, v, a = spl(np.array([tk]))
        np.testing.assert_allclose(q[0], ref, atol=1e-12)
        assert not v.any() and not a.any()
        qs, vs, _ = spl(tk)
        np.testing.assert_allclose(qs, ref, atol=1e-12)
        assert not vs.any()
    strict = QuinticSpline(t, p, extrapolate="raise")
    with pytest.raises(TrajectoryError, match="outside"):
        strict(t[-1] + 0.1)
    with pytest.raises(TrajectoryError, match="outside"):
        strict(np.array([t[0], t[0] - 0.1]))


def test_matlab_mode_stops_at_every_knot() -> None:
    t, p = _random_knots(16)
    spl = QuinticSpline(t, p, mode="matlab")
    _, v, a = spl(t)
    assert np.abs(v).max() < 1e-11 and np.abs(a).max() < 1e-10
    # Each piece is then the rest-to-rest polynomial: check one against the closed form.
    s = np.linspace(0, 1, 11)
    q = spl(t[2] + s * (t[3] - t[2]), 0)[0]
    np.testing.assert_allclose(
        q, p[2] + np.outer(10 * s**3 - 15 * s**4 + 6 * s**5, p[3] - p[2]), atol=1e-12
    )
    with pytest.raises(TrajectoryError, match="NaN in mode='matlab'"):
        QuinticSpline(t, p, np.full_like(p, np.nan), mode="matlab")


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"times": [0.0, 1.0, 1.0]}, r"times\[2\] = 1\.0 <= times\[1\] = 1\.0"),
        ({"times": [0.0, 2.0, 1.0]}, "strictly increasing"),
        ({"times": [0.0]}, "at least 2"),
        ({"positions": np.zeros((2, 2))}, r"positions has shape \(2, 2\); expected \(3, n\)"),
        ({"positions": [[0.0, 1.0], [np.inf, 0.0], [1.0, 1.0]]}, r"positions\[1, 0\] = inf"),
        ({"times": [0.0, np.nan, 2.0]}, "times"),
        ({"velocities": np.zeros((3, 1))}, r"velocities has shape \(3, 1\)"),
        ({"accelerations": [[0.0, 0.0], [np.inf, 0.0], [0.0, 0.0]]}, "not finite"),
        ({"mode": "cubic"}, "mode='cubic'"),
        ({"extrapolate": "wrap"}, "extrapolate='wrap'"),
        ({"periodic": True}, r"positions\[-1, 1\] = 1\.0 != positions\[0, 1\] = 0\.0"),
    ],
)
def test_bad_spline_input_raises(kwargs: dict, match: str) -> None:
    args = {"times": [0.0, 1.0, 2.0], "positions": [[0.0, 0.0], [1.0, 0.5], [0.0, 1.0]], **kwargs}
    with pytest.raises(TrajectoryError, match=match):
        QuinticSpline(**args)


def test_underdetermined_two_knot_spline_raises() -> None:
    free = np.full((2, 1), np.nan)
    with pytest.raises(TrajectoryError, match="underdetermined"):
        QuinticSpline([0.0, 1.0], [[0.0], [1.0]], free, free)
    with pytest.raises(TrajectoryError, match="derivatives=6"):
        QuinticSpline([0.0, 1.0], [[0.0], [1.0]])(0.5, 6)
    with pytest.raises(TrajectoryError, match="NaN or infinite"):
        QuinticSpline([0.0, 1.0], [[0.0], [1.0]])(math.nan)


# ---------------------------------------------------------------- concatenation


def test_concatenate_segments_and_spline_cycles() -> None:
    t, p = _random_knots(17, K=5, n=2)
    p[-1] = p[0]
    cyc = QuinticSpline(t - t[0], p, periodic=True).to_piecewise()
    rest = np.zeros(2)
    q0, v0, a0 = cyc(0.0)
    start = QuinticSegment(-1.0, 0.0, rest, rest, rest, q0, v0, a0)
    n = 3
    stop = QuinticSegment(n * cyc.duration, n * cyc.duration + 1.0, q0, v0, a0, rest, rest, rest)
    whole = concatenate([start, cyc.repeated(n), stop])
    assert whole.t0 == -1.0 and math.isclose(whole.duration, 2.0 + n * cyc.duration)
    tt = np.linspace(0.0, n * cyc.duration, 200, endpoint=False)
    for x, y in zip(whole(tt), cyc(tt), strict=True):
        np.testing.assert_allclose(x, y, atol=1e-10)
    tt = np.linspace(-1.0, 0.0, 21)
    for x, y in zip(whole(tt), start(tt), strict=True):
        np.testing.assert_allclose(x, y, atol=1e-10)
    shifted = cyc.shifted(0.25)
    np.testing.assert_allclose(shifted(0.3)[0], cyc(0.05)[0], atol=1e-12)


def test_concatenate_rejects_gaps_and_jumps() -> None:
    z, o = np.zeros(1), np.ones(1)
    a = QuinticSegment(0.0, 1.0, z, z, z, o, z, z)
    with pytest.raises(TrajectoryError, match=r"piece 1 starts at t = 1\.5"):
        concatenate([a, QuinticSegment(1.5, 2.0, o, z, z, z, z, z)])
    with pytest.raises(TrajectoryError, match="derivative 1 of joint 0"):
        concatenate([a, QuinticSegment(1.0, 2.0, o, o, z, z, z, z)])
    with pytest.raises(TrajectoryError, match="at least one"):
        concatenate([])
    with pytest.raises(TrajectoryError, match="periodic"):
        a_pw = PiecewiseQuintic(a.breaks, a.coeffs)
        a_pw.repeated(2)
    with pytest.raises(TrajectoryError, match="M >= 1"):
        PiecewiseQuintic(np.array([0.0, 1.0]), np.zeros((2, 6, 1)))
