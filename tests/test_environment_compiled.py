"""The environment's laws are one definition for Python and compiled code.

Truth: each law's plain-Python definition (:mod:`biped_pin.environment.contact`,
``resistance``: the source as written, importing no numba) on random inputs; their numba copies
(:mod:`biped_pin.fast._env_jit`, compiled from those very functions) compose inside another
``numba.njit`` function, as the compiled kernels call them.
"""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from biped_pin.environment import contact as ct
from biped_pin.environment import resistance as rs
from biped_pin.fast._env_jit import (
    contact_forces,
    hollars_friction,
    hunt_crossley,
    joint_friction,
    riener_edrich,
    stretch_reflex,
)


@njit(cache=False)
def _kernel_like(depth, rate, slip, hip, knee, ankle, vel):
    fn = hunt_crossley(depth, rate, 2.7e5, 1.5, 2.0)
    ft = hollars_friction(slip, fn, 0.8, 0.8, 0.5, 0.2)
    mh, mk, ma = riener_edrich(hip, knee, ankle)
    return (
        fn,
        ft,
        mh + mk + ma,
        joint_friction(vel, 0.3, 1.0, 0.01),
        stretch_reflex(vel, 2.0, 1.0, 0),
    )


def test_compiled_laws_equal_their_python_source_and_compose():
    rng = np.random.default_rng(7)
    for _ in range(200):
        depth, rate, slip = rng.uniform(-0.01, 0.02), rng.normal(), rng.normal()
        hip, knee, ankle = rng.uniform([-0.3, 0.0, -0.5], [1.5, 2.0, 0.4])
        vel = rng.normal(scale=3.0)
        got = _kernel_like(depth, rate, slip, hip, knee, ankle, vel)
        fn = ct.hunt_crossley(depth, rate, 2.7e5, 1.5, 2.0)
        ft = ct.hollars_friction(slip, fn, 0.8, 0.8, 0.5, 0.2)
        m = rs.riener_edrich(hip, knee, ankle)
        expected = (
            fn,
            ft,
            sum(m),
            rs.joint_friction(vel, 0.3, 1.0, 0.01),
            rs.stretch_reflex(vel, 2.0, 1.0, 0),
        )
        assert got == pytest.approx(expected, rel=1e-13, abs=1e-12)


def test_array_contact_law_equals_the_scalar_laws():
    rng = np.random.default_rng(8)
    n = 6
    height = rng.uniform(-0.01, 0.005, n)
    velocity = rng.normal(size=(n, 2))
    stiffness = rng.uniform(1e5, 3e5, n)
    out = np.zeros((n, 2))
    contact_forces(height, velocity, -1.2, stiffness, 1.5, 2.0, 0.9, 0.8, 0.5, 0.2, out)
    for i in range(n):
        fn = hunt_crossley(-height[i], -velocity[i, 1], stiffness[i], 1.5, 2.0)
        assert out[i, 1] == fn
        assert out[i, 0] == hollars_friction(velocity[i, 0] + 1.2, fn, 0.9, 0.8, 0.5, 0.2)


def test_python_contact_law_equals_its_numba_copy():
    """The Python path's law (plain Python) and the kernels' copy give the same forces."""
    rng = np.random.default_rng(9)
    n = 40
    height, velocity = rng.uniform(-0.01, 0.005, n), rng.normal(size=(n, 2))
    stiffness = rng.uniform(1e5, 3e5, n)
    mine, theirs = np.zeros((n, 2)), np.zeros((n, 2))
    ct.contact_forces(height, velocity, -1.2, stiffness, 1.5, 2.0, 0.9, 0.8, 0.5, 0.2, mine)
    contact_forces(height, velocity, -1.2, stiffness, 1.5, 2.0, 0.9, 0.8, 0.5, 0.2, theirs)
    assert np.count_nonzero(mine[:, 1]) > 10
    assert mine == pytest.approx(theirs, rel=1e-13, abs=1e-12)
