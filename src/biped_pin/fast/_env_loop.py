"""The closed loop of environment runs (:mod:`biped_pin.fast.environment`): generated code per
scenario (:mod:`biped_pin.fast._env_codegen`), numba only for the laws it calls.

Per RK4 stage: the reference (:func:`biped_pin.fast.kernel.reference`), the torque law on
the leg joints (:func:`~biped_pin.fast.kernel.pd_law`, clipped by
:func:`~biped_pin.fast.kernel.clip`), the environment's forces: foot contact
(:func:`biped_pin.environment.contact.contact_forces`, the very law of the Python path),
body-weight support, guidance, passive moments, joint friction and spasticity
(:func:`~biped_pin.environment.resistance.riener_edrich`, ``joint_friction``,
``stretch_reflex``), then the planar ABA (:mod:`biped_pin.fast._sagittal`) with the contact
forces applied to their bodies. How the terms combine mirrors
:func:`biped_pin.environment.environment_forces` term by term: support at the pelvis
coordinate, max(lift0 + k (z_ref - z), 0) (a harness never pushes); guidance -k y - d y';
resistance mapped onto q by the roles' signs and offsets; the stance feedforward -J_legs^T F
(:func:`biped_pin.control.laws.stance_feedforward`) as the contact forces projected onto the
leg joints; the controller's g the legs-only model's, the pelvis's tilt rotated out of
gravity (:func:`biped_pin.fast._sagittal.gravity`).

The structures: ``tr`` a :class:`~biped_pin.fast.environment.SagittalTree`, ``en`` an
:class:`~biped_pin.fast.environment.EnvLaw`, ``re`` a :class:`~biped_pin.fast.structs.Curve`,
``grid`` a :class:`~biped_pin.fast.structs.Steps`. The code of one tree and law structure is
compiled once per process (about 0.1 s, :func:`code`); the laws' numba functions once per
machine (cached on disk with the package's kernels).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from biped_pin.fast import kernel as kn
from biped_pin.fast._cache import new_cache
from biped_pin.fast._env_codegen import EnvCode, compile_kernel, params, scheduled, structure

__all__ = ["N_GRF", "N_SCAL", "N_WORK", "code", "run"]

N_GRF = 3
"""Ground reaction per foot: (F_y [N], F_z [N], centre of pressure y [m])."""
N_SCAL = 6
"""Scalars per sample: t [s], support force [N], kinetic, potential, contact elastic energy
[J], contact power [W]."""
N_WORK = 4
"""Work terms (:data:`biped_pin.sim.environment_record.WORK_TERMS`): actuators, support (+
guidance), resistance, contact."""

_CODE: dict[Any, EnvCode] = new_cache("environment code")


def code(tr: Any, en: Any) -> EnvCode:
    """The compiled kernel of ``tr`` under the structure of ``en`` (cached in the process)."""
    key = structure(tr, en)
    hit = _CODE.get(key)
    if hit is None:
        hit = _CODE[key] = compile_kernel(tr, en)
    return hit


def _ptr(x: np.ndarray, dtype: Any = np.float64) -> int:
    assert x.dtype == dtype and x.flags.c_contiguous, "the kernel reads C-ordered arrays"
    return int(x.ctypes.data)


def run(
    tr: Any, en: Any, re: Any, T0: np.ndarray, Q0: np.ndarray, V0: np.ndarray,
    TAU0: np.ndarray, grid: Any, rec: np.ndarray, scal: np.ndarray, grf_rec: np.ndarray,
    work_rec: np.ndarray, sat: np.ndarray,
) -> tuple[int, int, int]:  # fmt: skip
    """RK4 from each initial state (T0[s] [s], Q0[s], V0[s]) in turn over ``grid``
    (continuous control) under the law plus the constant generalised force ``TAU0[s]`` (zero
    for a run), recording every ``grid.every``-th sample and the last of each, one after the
    other: ``rec`` (7, N, nv) = q, v, a, tau (leg torques in their scenario slots, zero on
    the root), q_des, v_des, a_des (legs in their slots); ``scal`` (:data:`N_SCAL`, N) = t,
    support force [N], kinetic, potential, contact elastic energy [J], contact power [W];
    ``grf_rec`` (N, 2, 3) per foot (right, left); ``work_rec`` (N, 4) cumulative work [J] of
    :data:`N_WORK` (RK4-weighted stage powers); ``sat`` (n_legs,) saturated-sample counts
    (int64). With ``grid.n_steps`` = 0 each state gives its one sample: the closed loop's
    stage at m states (the verification and the step check). Returns (rows written, failed
    step or -1, failed coordinate)."""
    c = code(tr, en)
    n, nl = Q0.shape[1], en.legs.shape[0]
    breaks = np.ascontiguousarray(re.breaks, dtype=float)
    coeffs = np.ascontiguousarray(re.coeffs, dtype=float)
    par = params(en)
    W = np.zeros((kn.NW, max(nl, 1)))
    buf, S = np.zeros(c.n_buf), np.zeros(c.n_scratch)
    out = np.zeros(3, dtype=np.int64)
    fft = np.ascontiguousarray(getattr(en, "fft", np.zeros(1)), dtype=float)
    nfft = fft.shape[0] if scheduled(en) else 0
    assert rec.shape[0] == 7 and rec.shape[2] == n and scal.shape[1] == rec.shape[1]
    c.run(_ptr(T0), _ptr(Q0), _ptr(V0), _ptr(TAU0), Q0.shape[0], float(grid.dt),
          int(grid.n_steps), int(grid.every), float(grid.vmax), _ptr(rec), _ptr(scal),
          _ptr(grf_rec), _ptr(work_rec), _ptr(sat, np.int64), rec.shape[1], _ptr(breaks),
          breaks.shape[0], _ptr(coeffs), int(bool(re.periodic)), _ptr(W), _ptr(par), _ptr(buf),
          _ptr(S), _ptr(out, np.int64), _ptr(fft), nfft)  # fmt: skip
    return int(out[0]), int(out[1]), int(out[2])
