"""The laws the generated environment kernel calls, compiled by numba behind a C interface.

The generated code of :mod:`biped_pin.fast._env_codegen` holds the scenario's dynamics and
the bookkeeping of a run; every law it applies is the ``numba.njit`` definition of the
package, called through the address of the C wrapper numba makes for each compiled function
(:func:`addresses`): the reference's piecewise quintic (:func:`biped_pin.fast.kernel.
reference`), the PD (+ gravity) torque and its clipping (``kernel.pd_law``, ``kernel.clip``),
the kernels' sine and cosine (:func:`biped_pin.fast.trig.sincos`, libm beyond
``FAST_LIMIT``), foot contact (:func:`biped_pin.environment.contact.contact_forces`,
``hertz_energy``), the resistances (:mod:`biped_pin.environment.resistance`) and the
feedforward schedule (:func:`biped_pin.fast._env_law.feedforward`). Arrays cross
the interface as data pointers (C order) with their sizes.

Each wrapper is compiled for one explicit signature (:data:`SIGNATURES`) on first use and
cached on disk with the package's other kernels (:mod:`biped_pin.fast._disk_cache`): a few
small functions instead of one large loop.
"""

from __future__ import annotations

import math
from typing import Any

from numba import carray, njit, types

from biped_pin.fast import kernel as kn
from biped_pin.fast import trig
from biped_pin.fast._env_jit import (
    contact_forces,
    hertz_energy,
    joint_friction,
    riener_edrich,
    stretch_reflex,
)
from biped_pin.fast._env_law import feedforward

__all__ = ["NAMES", "SIGNATURES", "addresses"]

_F, _I, _P = types.float64, types.int64, types.CPointer(types.float64)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def reference(breaks, nb, coeffs, nj, periodic, t, w, nw, hint):  # pragma: no cover
    """:func:`biped_pin.fast.kernel.reference` on ``breaks`` (nb,), ``coeffs`` (nb - 1, 6,
    nj) and the workspace ``w`` (kernel.NW, nw); returns the next hint."""
    return kn.reference(carray(breaks, (nb,)), carray(coeffs, (nb - 1, 6, nj)), periodic != 0,
                        t, carray(w, (kn.NW, nw)), hint)  # fmt: skip


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def torque(kind, pe, dv, g):  # pragma: no cover - compiled
    """:func:`biped_pin.fast.kernel.pd_law` [N m]."""
    return kn.pd_law(kind, pe, dv, g)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def clip(tau, lim):  # pragma: no cover - compiled
    """:func:`biped_pin.fast.kernel.clip` [N m]."""
    return kn.clip(tau, lim)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def sincos(x, out):  # pragma: no cover - compiled
    """(sin x, cos x) into ``out`` (2,): the kernels' polynomial up to ``trig.FAST_LIMIT``
    [rad], libm beyond."""
    o = carray(out, (2,))
    if abs(x) <= trig.FAST_LIMIT:
        o[0], o[1] = trig.sincos(x)
    else:
        o[0], o[1] = math.sin(x), math.cos(x)


@njit(cache=True, error_model="numpy")
def contact(height, velocity, nc, belt, stiffness, law, out):  # pragma: no cover - compiled
    """:func:`biped_pin.environment.contact.contact_forces` on nc points: heights (nc,),
    velocities (nc, 2), stiffness (nc,), ``law`` (6,) = (exponent, dissipation, mu_s, mu_d,
    mu_v, v_t), forces into ``out`` (nc, 2)."""
    c = carray(law, (6,))
    contact_forces(carray(height, (nc,)), carray(velocity, (nc, 2)), belt,
                   carray(stiffness, (nc,)), c[0], c[1], c[2], c[3], c[4], c[5],
                   carray(out, (nc, 2)))  # fmt: skip


@njit(cache=True, error_model="numpy")
def elastic(depth, stiffness, exponent):  # pragma: no cover - compiled
    """:func:`biped_pin.environment.contact.hertz_energy` [J]."""
    return hertz_energy(depth, stiffness, exponent)


@njit(cache=True, error_model="numpy")
def passive(hip, knee, ankle, out):  # pragma: no cover - compiled
    """:func:`biped_pin.environment.resistance.riener_edrich` into ``out`` (3,) [N m]."""
    o = carray(out, (3,))
    o[0], o[1], o[2] = riener_edrich(hip, knee, ankle)


@njit(cache=True, error_model="numpy")
def friction(velocity, viscous, coulomb, v_eps):  # pragma: no cover - compiled
    """:func:`biped_pin.environment.resistance.joint_friction` [N m]."""
    return joint_friction(velocity, viscous, coulomb, v_eps)


@njit(cache=True, error_model="numpy")
def reflex(velocity, gain, threshold, direction):  # pragma: no cover - compiled
    """:func:`biped_pin.environment.resistance.stretch_reflex` [N m]."""
    return stretch_reflex(velocity, gain, threshold, direction)


@njit(cache=True, error_model="numpy", fastmath={"contract"})
def schedule(table, k, nl, step, t, i, out):  # pragma: no cover - compiled
    """:func:`biped_pin.fast._env_law.feedforward` of leg joint i at t [s] on the schedule
    ``table`` (k, 2, nl) sampled every ``step`` [s]: (stance weight, inertial torque [N m])
    into ``out`` (2,)."""
    o = carray(out, (2,))
    o[0], o[1] = feedforward(carray(table, (k, 2, nl)), step, t, i)


SIGNATURES: dict[str, Any] = {
    "reference": _I(_P, _I, _P, _I, _I, _F, _P, _I, _I),
    "torque": _F(_I, _F, _F, _F),
    "clip": _F(_F, _F),
    "sincos": types.void(_F, _P),
    "contact": types.void(_P, _P, _I, _F, _P, _P, _P),
    "elastic": _F(_F, _F, _F),
    "passive": types.void(_F, _F, _F, _P),
    "friction": _F(_F, _F, _F, _F),
    "reflex": _F(_F, _F, _F, _I),
    "schedule": types.void(_P, _I, _I, _F, _F, _I, _P),
}
"""The one signature each wrapper is compiled for (arrays as float64 data pointers)."""

NAMES = tuple(SIGNATURES)
"""The wrappers, in the order of the generated code's table of addresses."""

_ADDRESSES: dict[str, int] = {}


def addresses(names: tuple[str, ...] = NAMES) -> dict[str, int]:
    """The address of each named wrapper's C function (compiled, or loaded from numba's
    cache, on first use in the process)."""
    for name in names:
        if name not in _ADDRESSES:
            disp = globals()[name]
            sig = SIGNATURES[name]
            disp.compile(sig.args)
            cres = disp.get_compile_result(sig)
            _ADDRESSES[name] = int(
                cres.library.get_pointer_to_function(cres.fndesc.llvm_cfunc_wrapper_name)
            )
    return {name: _ADDRESSES[name] for name in names}
