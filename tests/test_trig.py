"""The kernels' vectorisable sine and cosine against mpmath (120-bit) and libm."""

from __future__ import annotations

import math

import mpmath
import numpy as np
import pytest
from numba import njit

from biped_pin.fast.trig import FAST_LIMIT, sincos, stage_sincos


@njit(cache=False)
def _many(x):
    s, c = np.empty_like(x), np.empty_like(x)
    for i in range(x.size):
        s[i], c[i] = sincos(x[i])
    return s, c


def _stage(angles: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    X = np.zeros((4, 18))
    X[2, :6] = angles
    W = np.full((2, 6), -7.0)
    stage_sincos(X, 2, W, 0, 1)
    return W[0], W[1]


def test_within_one_ulp_of_the_exact_values() -> None:
    mpmath.mp.prec = 120
    x = np.random.default_rng(11).uniform(-20.0, 20.0, 2000)
    x = np.concatenate([x, np.pi / 4 * np.arange(-8, 9), [0.5, 1e-9, 3.0, -2.5]])
    s, c = _many(x)
    ts = np.array([float(mpmath.sin(mpmath.mpf(float(v)))) for v in x])
    tc = np.array([float(mpmath.cos(mpmath.mpf(float(v)))) for v in x])
    # one ulp of the exact value; at a zero of sin or cos (x near k pi/2) the two-part
    # pi/2 leaves an absolute error of a few 1e-27 instead (the value itself ~1e-16)
    assert np.all(np.abs(s - ts) <= np.spacing(np.abs(ts)) + 3e-26)
    assert np.all(np.abs(c - tc) <= np.spacing(np.abs(tc)) + 3e-26)
    assert max(np.max(np.abs(s - ts)), np.max(np.abs(c - tc))) <= 1.2e-16


@pytest.mark.parametrize("scale", [1e-6, 1.0, 30.0, 1e3, FAST_LIMIT])
def test_agrees_with_libm_over_the_fast_range(scale: float) -> None:
    x = np.random.default_rng(int(math.log10(scale) + 10)).uniform(-scale, scale, 100_000)
    s, c = _many(x)
    assert float(np.max(np.abs(s - np.sin(x)))) <= 2.3e-16
    assert float(np.max(np.abs(c - np.cos(x)))) <= 2.3e-16


def test_stage_hands_runaway_angles_to_libm() -> None:
    angles = np.array([0.3, -1.2, 2.0 * FAST_LIMIT, 1e300, -7.5e8, 4.0])
    s, c = _stage(angles)
    assert np.array_equal(s, np.sin(angles)) and np.array_equal(c, np.cos(angles))


def test_stage_fast_path_and_non_finite_angles() -> None:
    angles = np.array([0.1, -0.4, 1.3, np.pi, -3.0, 0.0])
    s, c = _stage(angles)
    assert np.max(np.abs(s - np.sin(angles))) <= 2.3e-16
    assert np.max(np.abs(c - np.cos(angles))) <= 2.3e-16
    s, c = _stage(np.array([np.nan, np.inf, -np.inf, 0.2, 0.3, 0.4]))
    assert np.all(np.isnan(s[:3])) and np.all(np.isnan(c[:3]))
    assert np.max(np.abs(s[3:] - np.sin([0.2, 0.3, 0.4]))) <= 2.3e-16
