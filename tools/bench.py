"""Benchmark biped_pin against Pinocchio loops, scipy and MuJoCo in one run (one table).

    python tools/bench.py [--repeats 5] [--batch 1000] [--duration 10] [--end-to-end] [--first-run]
        [--tree]

Needs the ``[bench]`` extra (mujoco, numba). Workload: the shipped biped tracking the default
gait (opensim table, 1.1 s cycles) for ``--duration`` s with PD + gravity (Kp = 1600 N m/rad,
Kv = 80 N m s/rad), RK4 at dt = 1 ms, armature 0.05 kg m^2 (an actuator: 5e-6 kg m^2 behind
100:1). Each timing is a median after a
warm-up: of 3 x ``--repeats`` rounds for the single runs, of ``--repeats`` rounds for the two
1000-run batches; the ratios of the issue's targets are computed from these medians, in this
run. Target 4 fits wall time against duration and batch size and measures peak memory.
Target 5 times ``biped-pin simulate --out DIR`` (every output) as a user runs it: fresh
processes after a warm-up, where their time goes (rows "5. phase": ``tools/_bench_end_to_end.py``),
and (5b) the first run after an install but the compilation: empty
matplotlib and check caches (``--end-to-end``: this target alone). Target 6 times the first
``biped-pin simulate --no-report --no-figures`` with an empty numba cache folder and the
second one with the cache it wrote, and (6c) adds a run with every output and an empty
matplotlib cache to that compilation: the first run end to end (``--first-run``: this target
alone). Target 7 compares the compiled tree kernel with MuJoCo's rollout on three URDFs
(``tools/_bench_tree.py``; ``--tree``: this target alone). Target 8 runs a 10 s treadmill
walking run with contact against MuJoCo (``tools/_bench_treadmill.py``; ``--treadmill``: this
target alone). Target 9 runs the README's sweep examples batched and one run at a time
(``tools/_bench_sweep.py``; ``--sweep``: this target alone).
Agreement: compiled vs Pinocchio path (all arrays), and biped_pin vs MuJoCo final states in
the same controller discretisation.
"""

from __future__ import annotations

import argparse
import copy
import functools
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
import tracemalloc
from collections.abc import Callable
from typing import Any

import mujoco
import numba
import numpy as np
import pinocchio as pin
from mujoco import rollout
from numba import njit
from scipy.integrate import solve_ivp

import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.fast import planar_biped, simulate_batch
from biped_pin.fast.trig import sincos
from biped_pin.gait.normative import gait_reference
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import ARRAY_KEYS

DT, KP, KV = 1e-3, 1600.0, 80.0


def _rounds(fns: dict[str, Callable[[], Any]], repeats: int) -> dict[str, float]:
    """Median wall time [s] of each function over ``repeats`` rounds; a round runs every
    function once, so a change of machine load hits all variants alike."""
    times: dict[str, list[float]] = {key: [] for key in fns}
    for _ in range(repeats):
        for key, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            times[key].append(time.perf_counter() - t0)
    return {key: statistics.median(v) for key, v in times.items()}


# -- Pinocchio and scipy in Python ------------------------------------------------------------


def _pin_rk4(bm: Any, ref: Any, n: int) -> np.ndarray:
    """Lean Python RK4: Pinocchio aba + gravity, the reference pre-evaluated on the half grid."""
    m, d = bm.model, bm.data
    qd, vd, _ = ref(np.arange(2 * n + 1) * (0.5 * DT))
    kp, kv = KP, KV
    aba, grav = pin.aba, pin.computeGeneralizedGravity
    q, v = qd[0].copy(), vd[0].copy()
    h = 0.5 * DT
    for k in range(n):
        j = 2 * k
        a1 = aba(m, d, q, v, kp * (qd[j] - q) + kv * (vd[j] - v) + grav(m, d, q))
        q2, v2 = q + h * v, v + h * a1
        a2 = aba(m, d, q2, v2, kp * (qd[j + 1] - q2) + kv * (vd[j + 1] - v2) + grav(m, d, q2))
        q3, v3 = q + h * v2, v + h * a2
        a3 = aba(m, d, q3, v3, kp * (qd[j + 1] - q3) + kv * (vd[j + 1] - v3) + grav(m, d, q3))
        q4, v4 = q + DT * v3, v + DT * a3
        a4 = aba(m, d, q4, v4, kp * (qd[j + 2] - q4) + kv * (vd[j + 2] - v4) + grav(m, d, q4))
        q = q + (DT / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + (DT / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return np.concatenate([q, v])


def _pin_rk4_held_ref(bm: Any, ref: Any, n: int, kp: float, kv: float) -> np.ndarray:
    """MuJoCo's built-in actuator discretisation: reference sampled once per step, feedback
    and gravity compensation at every RK4 stage."""
    m, d = bm.model, bm.data
    qd, vd, _ = ref(np.arange(n + 1) * DT)

    def f(k: int, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = kp * (qd[k] - q) + kv * (vd[k] - v) + pin.computeGeneralizedGravity(m, d, q)
        return pin.aba(m, d, q, v, tau)

    q, v = qd[0].copy(), vd[0].copy()
    for k in range(n):
        a1 = f(k, q, v)
        a2 = f(k, q + 0.5 * DT * v, v + 0.5 * DT * a1)
        v2 = v + 0.5 * DT * a1
        a3 = f(k, q + 0.5 * DT * v2, v + 0.5 * DT * a2)
        v3 = v + 0.5 * DT * a2
        a4 = f(k, q + DT * v3, v + DT * a3)
        v4 = v + DT * a3
        q = q + (DT / 6.0) * (v + 2.0 * v2 + 2.0 * v3 + v4)
        v = v + (DT / 6.0) * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
    return np.concatenate([q, v])


def _scipy_rk45(bm: Any, ref: Any, duration: float) -> np.ndarray:
    m, d, nq = bm.model, bm.data, bm.nq

    def f(t: float, x: np.ndarray) -> np.ndarray:
        q, v = x[:nq], x[nq:]
        qd, vd, _ = ref(t)
        tau = KP * (qd - q) + KV * (vd - v) + pin.computeGeneralizedGravity(m, d, q)
        return np.concatenate([v, pin.aba(m, d, q, v, tau)])

    qd0, vd0, _ = ref(0.0)
    sol = solve_ivp(f, (0.0, duration), np.concatenate([qd0, vd0]), rtol=1e-6, atol=1e-9)
    return np.asarray(sol.y[:, -1])


# -- the compiled floor: the bare RK4 loop of the closed form --------------------------------


@njit(cache=True, inline="always", error_model="numpy", fastmath={"contract"})
def _libm_sincos(x):
    return np.sin(x), np.cos(x)


@njit(cache=True, error_model="numpy", fastmath={"contract"})  # the kernel's own flags
def _floor(P, idx, breaks, coeffs, kp, kv, x, dt, n, sc):
    """RK4 + closed-form legs + quintic reference + PD + gravity; nothing recorded. The six
    sines and cosines of a stage from ``sc``: :func:`_libm_sincos` or the kernel's vectorised
    :func:`biped_pin.fast.trig.sincos` (each compiles its own specialisation)."""
    y, acc = np.empty((4, 12)), np.empty((4, 12))
    qd, vd = np.empty(6), np.empty(6)
    S, C = np.empty(6), np.empty(6)
    seg = 0
    for k in range(n):
        t0 = k * dt
        for s in range(4):
            if s == 0:
                y[0] = x
            else:
                hs = dt if s == 3 else 0.5 * dt
                for i in range(12):
                    y[s, i] = x[i] + hs * acc[s - 1, i]
            for i in range(6):
                S[i], C[i] = sc(y[s, i])
            t = t0 + (dt if s == 3 else 0.0 if s == 0 else 0.5 * dt)
            tt = min(max(t, breaks[0]), breaks[-1])
            while seg < breaks.shape[0] - 2 and tt >= breaks[seg + 1]:
                seg += 1
            u = tt - breaks[seg]
            for j in range(6):
                c0, c1, c2 = coeffs[seg, 0, j], coeffs[seg, 1, j], coeffs[seg, 2, j]
                c3, c4, c5 = coeffs[seg, 3, j], coeffs[seg, 4, j], coeffs[seg, 5, j]
                qd[j] = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
                vd[j] = c1 + u * (2 * c2 + u * (3 * c3 + u * (4 * c4 + u * 5 * c5)))
            for leg in range(2):
                i1, i2, i3 = idx[leg, 0], idx[leg, 1], idx[leg, 2]
                p = P[leg]
                q1, q2, q3 = y[s, i1], y[s, i2], y[s, i3]
                d1, d2, d3 = y[s, 6 + i1], y[s, 6 + i2], y[s, 6 + i3]
                s1, c1, s2, c2, s3, c3 = S[i1], C[i1], S[i2], C[i2], S[i3], C[i3]
                c23, s23 = c2 * c3 - s2 * s3, s2 * c3 + c2 * s3
                s12, c12 = s1 * c2 + c1 * s2, c1 * c2 - s1 * s2
                s123 = s12 * c3 + c12 * s3
                A, B, D = p[3], p[4], p[5]
                m11 = p[0] + 2 * A * c2 + 2 * B * c3 + 2 * D * c23 + p[9]
                m12 = p[1] + A * c2 + 2 * B * c3 + D * c23
                m13 = p[2] + B * c3 + D * c23
                m22 = p[1] + 2 * B * c3 + p[10]
                m23 = p[2] + B * c3
                m33 = p[2] + p[11]
                h2, h3, b3 = A * s2 + D * s23, B * s3 + D * s23, B * s3
                d12 = d1 + d2
                d123 = d12 + d3
                g3 = p[8] * s123
                g2 = p[7] * s12 + g3
                g1 = p[6] * s1 + g2
                t1 = kp * (qd[i1] - q1) + kv * (vd[i1] - d1) + g1  # PD + gravity
                t2 = kp * (qd[i2] - q2) + kv * (vd[i2] - d2) + g2
                t3 = kp * (qd[i3] - q3) + kv * (vd[i3] - d3) + g3
                r1 = t1 - ((-h2 * d2 - h3 * d3) * d1 + (-h2 * d12 - h3 * d3) * d2 - h3 * d123 * d3)
                r2 = t2 - ((h2 * d1 - b3 * d3) * d1 - b3 * d3 * d2 - b3 * d123 * d3)
                r3 = t3 - ((h3 * d1 + b3 * d2) * d1 + b3 * d12 * d2)
                r1, r2, r3 = r1 - g1, r2 - g2, r3 - g3
                l21, l31 = m12 / m11, m13 / m11
                e2 = m22 - l21 * m12
                l32 = (m23 - l31 * m12) / e2
                e3 = m33 - l31 * m13 - l32 * l32 * e2
                z2 = r2 - l21 * r1
                z3 = r3 - l31 * r1 - l32 * z2
                a3 = z3 / e3
                a2 = z2 / e2 - l32 * a3
                acc[s, 6 + i1] = r1 / m11 - l21 * a2 - l31 * a3
                acc[s, 6 + i2], acc[s, 6 + i3] = a2, a3
            for i in range(6):
                acc[s, i] = y[s, 6 + i]
        for i in range(12):
            x[i] += dt / 6.0 * (acc[0, i] + 2 * acc[1, i] + 2 * acc[2, i] + acc[3, i])
    return x


# -- MuJoCo ------------------------------------------------------------------------------------


def _mj_model(bm: Any, builtin: bool, kp: float = KP, kv: float = KV) -> tuple[Any, list[int]]:
    """MuJoCo model of the same URDF at MuJoCo's fastest for the same physics: no visual or
    collision geometry, static bodies fused, the joints biped_pin locks (not in its joint
    map) removed at their zero position (biped_pin locks them at neutral: 0), armature,
    gravity, RK4, dt, constraints and contacts disabled; motors, or position servos (kp, kv)
    with actuator gravity compensation. Returns it and the MuJoCo index of each joint in
    biped_pin order."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(bm.urdf_xml)
    for link in root.iter("link"):
        for tag in ("visual", "collision"):
            for el in link.findall(tag):
                link.remove(el)
    head = '<mujoco><compiler fusestatic="true" balanceinertia="false"/></mujoco>'
    root.insert(0, ET.fromstring(head))
    spec = mujoco.MjSpec.from_string(ET.tostring(root, encoding="unicode"))
    spec.option.timestep = DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = np.asarray(bm.model.gravity.linear, dtype=float)
    off = mujoco.mjtDisableBit
    spec.option.disableflags |= off.mjDSBL_CONSTRAINT | off.mjDSBL_CONTACT
    arm = {name: float(bm.model.armature[i]) for i, name in enumerate(bm.joint_names)}
    for j in list(spec.joints):
        if j.name not in arm:
            spec.delete(j)
    for j in spec.joints:
        j.armature = arm[j.name]
        j.actgravcomp = builtin
        a = spec.add_actuator()
        a.name, a.target, a.trntype = j.name, j.name, mujoco.mjtTrn.mjTRN_JOINT
        if builtin:
            a.set_to_position(kp=kp, kv=kv)
        else:
            a.set_to_motor()
    if builtin:
        for b in spec.bodies[1:]:
            b.gravcomp = 1.0
    m = spec.compile()
    names = [m.joint(i).name for i in range(m.njnt)]
    return m, [names.index(j) for j in bm.joint_names]


def _mj_python(bm: Any, ref: Any, n: int, m: Any, perm: list[int], hold: int = 1) -> np.ndarray:
    """MuJoCo RK4, PD + gravity computed in Python every ``hold`` steps (torque held)."""
    d = mujoco.MjData(m)
    qd, vd, _ = ref(np.arange(n + 1) * DT)
    pm, pdat, grav = bm.model, bm.data, pin.computeGeneralizedGravity
    d.qpos[perm], d.qvel[perm] = qd[0], vd[0]
    for k in range(n):
        if k % hold == 0:
            q, v = d.qpos[perm], d.qvel[perm]
            d.ctrl[perm] = KP * (qd[k] - q) + KV * (vd[k] - v) + grav(pm, pdat, q)
        mujoco.mj_step(m, d)
    return np.concatenate([d.qpos[perm], d.qvel[perm]])


def _mj_rollout(
    models: list[Any], ref: Any, n: int, perm: list[int], kp: np.ndarray, kv: np.ndarray
) -> np.ndarray:
    """Built-in PD servos + gravcomp via mujoco.rollout, one model per gain set, chunks of 100
    runs over 2 threads (one run: one MjData, no thread pool); control = q_des + Kv/Kp v_des
    sampled once per step."""
    qd, vd, _ = ref(np.arange(n) * DT)
    datas = [mujoco.MjData(models[0]) for _ in range(min(os.cpu_count() or 1, len(models)))]
    m0 = models[0]
    size = mujoco.mj_stateSize(m0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    finals = []
    for b0 in range(0, len(models), 100):
        ms = models[b0 : b0 + 100]
        ratio = (kv[b0 : b0 + 100] / kp[b0 : b0 + 100])[:, None, None]
        ctrl = np.empty((len(ms), n, m0.nu))
        ctrl[:, :, perm] = qd[None] + ratio * vd[None]
        x0 = np.zeros((len(ms), size))
        d = datas[0]
        d.qpos[perm], d.qvel[perm] = qd[0], vd[0]
        mujoco.mj_getState(m0, d, x0[0], mujoco.mjtState.mjSTATE_FULLPHYSICS)
        x0[:] = x0[0]
        state, _ = rollout.rollout(ms, datas, x0, ctrl)
        finals.append(state[:, -1])
    return np.concatenate(finals)


def _mj_models(bm: Any, kp: np.ndarray, kv: np.ndarray) -> tuple[list[Any], list[int]]:
    base, perm = _mj_model(bm, True)
    models = []
    for a, b in zip(kp, kv, strict=True):
        mi = copy.copy(base)
        mi.actuator_gainprm[:, 0] = a
        mi.actuator_biasprm[:, 1] = -a
        mi.actuator_biasprm[:, 2] = -b
        models.append(mi)
    return models, perm


# -- target 4: cost linear in duration and batch size, memory bounded -------------------------


def _median_time(fn: Callable[[], Any], repeats: int) -> float:
    fn()
    return _rounds({"x": fn}, repeats)["x"]


def _peak_mb(fn: Callable[[], Any]) -> float:
    """Peak of the memory numpy allocates [MB] (tracemalloc traces numpy's buffers; a
    memory-mapped file's pages are the page cache's, not the heap's)."""
    tracemalloc.start()
    try:
        fn()
        return tracemalloc.get_traced_memory()[1] / 1e6
    finally:
        tracemalloc.stop()


def _affine(x: list[float], y: list[float]) -> tuple[float, float, float]:
    """Least-squares y = a + b x: (a, b, largest |residual| / y)."""
    b, a = np.polyfit(np.asarray(x, float), np.asarray(y, float), 1)
    res = max(abs(yi - (a + b * xi)) / yi for xi, yi in zip(x, y, strict=True))
    return float(a), float(b), float(res)


def _target4(bm: Any, ctrl: Any, repeats: int) -> list[tuple[str, float, float, bool]]:
    """(name, value, bound, pass) rows of target 4, each printed with its measurements: wall
    time against simulated duration and batch size (a fixed cost plus a cost per step or per
    run), and the peak memory with decimated or streamed recording."""
    ref = gait_reference(bm, cycles=19)  # 2 s ramp + 19 x 1.1 s: covers 20 s
    durs = (2.5, 5.0, 10.0, 20.0)
    walls = [_median_time(lambda d=d: simulate(bm, ref, ctrl, duration=d), repeats) for d in durs]
    a_t, b_t, r_t = _affine([d / DT for d in durs], walls)
    sizes = (250, 500, 1000)
    walls_b = []
    for b in sizes:
        kp, kv = KP * np.linspace(0.6, 1.4, b), KV * np.linspace(0.7, 1.3, b)
        run = functools.partial(simulate_batch, bm, ref, kp, kv, duration=5.0)
        walls_b.append(_median_time(run, repeats))
    a_b, b_b, r_b = _affine(list(sizes), walls_b)
    at_t = ", ".join(f"{d:g} s: {w * 1e3:.2f} ms" for d, w in zip(durs, walls, strict=True))
    at_b = ", ".join(f"B = {b}: {w:.3f} s" for b, w in zip(sizes, walls_b, strict=True))
    print("\ntarget 4, cost against size:")
    print(f"  simulate (defaults) wall at {at_t}; fit {a_t * 1e3:.2f} ms + {b_t * 1e6:.3f} us/step")
    print(f"  simulate_batch (5 s runs) wall at {at_b}; fit {a_b * 1e3:.0f} ms + "
          f"{b_b * 1e3:.3f} ms/run")  # fmt: skip
    m1 = _peak_mb(lambda: simulate(bm, ref, ctrl, duration=20.0))
    m100 = _peak_mb(lambda: simulate(bm, ref, ctrl, duration=20.0, record_every=100))
    kp, kv = KP * np.linspace(0.6, 1.4, 1000), KV * np.linspace(0.7, 1.3, 1000)
    mb_mem = _peak_mb(lambda: simulate_batch(bm, ref, kp, kv, duration=10.0, record_every=10))
    with tempfile.TemporaryDirectory() as tmp:
        f = os.path.join(tmp, "traj.npy")
        mb_file = _peak_mb(lambda: simulate_batch(bm, ref, kp, kv, duration=10.0,
                                                  record_every=10, trajectory_file=f))  # fmt: skip
        size_file = os.path.getsize(f) / 1e6
    print(f"  peak numpy memory: simulate 20 s {m1:.1f} MB (record_every 1), {m100:.2f} MB "
          f"(record_every 100); simulate_batch 1000 x 10 s, q v tau every 10 steps: "
          f"{mb_mem:.1f} MB in memory, {mb_file:.2f} MB streamed to a {size_file:.0f} MB "
          ".npy")  # fmt: skip
    return [
        ("4a simulate: largest deviation from fixed + per-step cost", r_t, 0.1, r_t <= 0.1),
        ("4b batch: largest deviation from fixed + per-run cost", r_b, 0.1, r_b <= 0.1),
        ("4c simulate memory, record_every 100 / 1", m100 / m1, 0.05, m100 / m1 <= 0.05),
        ("4d batch memory streamed / in memory", mb_file / mb_mem, 0.05, mb_file / mb_mem <= 0.05),
    ]


# -- compile times, machine -------------------------------------------------------------------

_COLD = """
import time, numpy as np
t0 = time.perf_counter()
import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.gait.normative import gait_reference
from biped_pin.sim.closed_loop import simulate
from biped_pin.fast import simulate_batch
bm = biped_pin.load_model(actuator=biped_pin.Actuator(100.0, 5e-6)); ref = gait_reference(bm)
t1 = time.perf_counter()
simulate(bm, ref, PDGravity(1600.0, 80.0), duration=0.01, check_step=False)
t2 = time.perf_counter()
simulate_batch(bm, ref, [1600.0], [80.0], duration=0.01)
t3 = time.perf_counter()
print(t2 - t1, t3 - t2)
"""


def _compile_times() -> tuple[tuple[float, float], tuple[float, float]]:
    """First-call times [s] of simulate and simulate_batch with an empty numba cache (compile)
    and with the cache just written (load), each in a fresh process."""
    out = []
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for _ in range(2):
            res = subprocess.run(
                [sys.executable, "-c", _COLD], env=env, capture_output=True, text=True, check=True
            )
            a, b = (float(x) for x in res.stdout.split()[-2:])
            out.append((a, b))
    return out[0], out[1]


def _end_to_end(repeats: int) -> tuple[float, float, float]:
    """``biped-pin simulate --out DIR`` with every default output (npz, CSV/JSON, figures,
    report), each run a fresh process after one warm-up run (numba cache written): median
    and least wall time [s], median CPU time [s] of the process and its workers."""
    import resource

    cmd = [sys.executable, "-m", "biped_pin.cli", "simulate", "--quiet", "--out"]
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:  # a new folder per run (no --overwrite)
        subprocess.run([*cmd, f"{tmp}/warm-up"], capture_output=True, check=True)
        for k in range(repeats):
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([*cmd, f"{tmp}/run{k}"], capture_output=True, check=True)
            walls.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return statistics.median(walls), min(walls), statistics.median(cpus)


def _end_to_end_first(repeats: int) -> tuple[float, float]:
    """The first ``biped-pin simulate --out DIR`` after an install except numba's compilation
    (row 6a): empty matplotlib cache folder (its font list is built on first import) and
    empty cache of URDF checks and kernel verifications, the numba cache warm; median wall
    and CPU [s] of ``repeats`` fresh processes, each with fresh empty caches."""
    import resource

    cmd = [sys.executable, "-m", "biped_pin.cli", "simulate", "--quiet", "--out"]
    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([*cmd, f"{tmp}/warm-up"], capture_output=True, check=True)  # numba
        for k in range(repeats):
            mpl, checks = f"{tmp}/mpl{k}", f"{tmp}/checks{k}"
            env = {**os.environ, "MPLCONFIGDIR": mpl, "BIPED_PIN_CACHE_DIR": checks}
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([*cmd, f"{tmp}/run{k}"], env=env, capture_output=True, check=True)
            walls.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return statistics.median(walls), statistics.median(cpus)


def _print_end_to_end(repeats: int) -> None:
    wall, best, cpu = _end_to_end(repeats)
    print(f"| 5  `biped-pin simulate --out DIR` end to end, warm, every output [s] (median of "
          f"{repeats}; least {best:.2f} s, CPU {cpu:.2f} s) | {wall:.2f} | <= 1 | "
          f"{'PASS' if wall <= 1.0 else 'FAIL'} |")  # fmt: skip
    from _bench_end_to_end import phases

    for name, p_wall, p_cpu in phases(repeats):  # where the wall time goes
        print(f"| 5. phase: {name} (median of {repeats}; CPU {p_cpu:.3f} s) | {p_wall:.3f} | | |")
    first, first_cpu = _end_to_end_first(3)
    print(f"| 5b first run after an install but numba's compilation (6a): empty matplotlib "
          f"and check caches [s] (median of 3; CPU {first_cpu:.2f} s; + 6a = the first run) "
          f"| {first:.2f} | <= 10 with 6a | 6c |")  # fmt: skip


def _first_run() -> list[tuple[str, float, float, bool]]:
    """Target 6 rows (name, value [s], bound [s], pass): ``biped-pin simulate --no-report
    --no-figures`` in a fresh process with an empty numba cache folder and an empty cache of
    checks (compiles every kernel the run uses, validates the URDF and verifies the kernel),
    then again with the caches it wrote (loads them); the difference is what a user's first
    run pays."""
    cmd = [sys.executable, "-m", "biped_pin.cli", "simulate", "--quiet", "--no-report",
           "--no-figures", "--overwrite", "--out"]  # fmt: skip
    import resource

    walls, cpus = [], []
    with (
        tempfile.TemporaryDirectory() as cache,
        tempfile.TemporaryDirectory() as checks,
        tempfile.TemporaryDirectory() as out,
    ):  # a first run after an install: no compiled kernel, no cached URDF check/verification
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "BIPED_PIN_CACHE_DIR": checks}
        for _ in range(2):
            r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run([*cmd, out], env=env, capture_output=True, check=True)
            walls.append(time.perf_counter() - t0)
            r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    (cold, warm), (cold_cpu, warm_cpu) = walls, cpus
    return [
        (f"6a first run, empty numba cache: compilation [s] (cold {cold:.1f} s - warm; CPU "
         f"{cold_cpu - warm_cpu:.1f} s)", cold - warm, 3.0, cold - warm <= 3.0),
        (f"6b second process, cache written: `simulate --no-report --no-figures` [s] (CPU "
         f"{warm_cpu:.2f} s)", warm, 1.0, warm <= 1.0),
    ]  # fmt: skip


def _first_run_outputs(compile_s: float) -> tuple[str, float, float, bool]:
    """Target 6's outputs share: ``biped-pin simulate --out DIR`` with every output in a fresh
    process with the numba cache warm but an empty matplotlib cache folder (matplotlib builds
    its font list on its first import after an install), plus the compilation ``compile_s``
    [s] of row 6a: the first run end to end after ``pip install .``, estimated."""
    cmd = [sys.executable, "-m", "biped_pin.cli", "simulate", "--quiet", "--out"]
    with tempfile.TemporaryDirectory() as mpl, tempfile.TemporaryDirectory() as out:
        env = {**os.environ, "MPLCONFIGDIR": mpl}
        subprocess.run([*cmd, f"{out}/warm-up"], capture_output=True, check=True)  # numba cache
        t0 = time.perf_counter()
        subprocess.run([*cmd, f"{out}/first"], env=env, capture_output=True, check=True)
        wall = time.perf_counter() - t0
    total = compile_s + wall
    name = (f"6c first run end to end, every output: compilation (6a) + `simulate --out DIR` "
            f"with an empty matplotlib cache ({wall:.1f} s) [s]")  # fmt: skip
    return name, total, 10.0, total <= 10.0


def _print_first_run() -> None:
    rows = _first_run()
    rows.append(_first_run_outputs(rows[0][1]))
    for name, value, bound, ok in rows:
        print(f"| {name} | {value:.2f} | <= {bound:g} | {'PASS' if ok else 'FAIL'} |")


def _machine() -> str:
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next(ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return (
        f"{os.cpu_count()} cores ({cpu}), Python {platform.python_version()}, numba "
        f"{numba.__version__}, mujoco {mujoco.__version__}, pinocchio {pin.__version__}, "
        f"numpy {np.__version__}, threading layer {numba.threading_layer()}"
    )


# -- main --------------------------------------------------------------------------------------


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--no-compile-times", action="store_true")
    ap.add_argument("--no-scaling", action="store_true", help="skip target 4 (cost vs size)")
    ap.add_argument("--end-to-end", action="store_true", help="only target 5 (the CLI's wall)")
    ap.add_argument("--first-run", action="store_true", help="only target 6 (compile, cache)")
    ap.add_argument("--tree", action="store_true", help="only target 7 (tree kernel, any URDF)")
    ap.add_argument("--planar", action="store_true", help="only targets 1-3 (no 4-8, no compile)")
    ap.add_argument("--treadmill", action="store_true", help="only target 8 (environment run)")
    ap.add_argument("--sweep", action="store_true", help="only target 9 (sweeps, batched)")
    args = ap.parse_args()
    if args.sweep:
        from _bench_sweep import print_target as print_sweep

        print("| target | value | needed | result |\n|---|---|---|---|")
        print_sweep(max(3, args.repeats))
        return 0
    if args.tree:
        return _tree(args.repeats, args.duration)
    if args.treadmill:
        from _bench_treadmill import print_target

        print("| target | value | needed | result |\n|---|---|---|---|")
        print_target(max(5, args.repeats))
        return 0
    if args.end_to_end or args.first_run:
        print(f"machine: {os.cpu_count()} cores, Python {platform.python_version()}, load "
              f"average {os.getloadavg()[0]:.1f}")  # fmt: skip
        print("\n| target | value | needed | result |\n|---|---|---|---|")
        if args.end_to_end:
            _print_end_to_end(max(5, args.repeats))
        if args.first_run:
            _print_first_run()
        return 0
    R, T, B = max(5, args.repeats), args.duration, args.batch
    n = round(T / DT)
    # the paper's gains need an actuator's armature (0.05 kg m^2) at dt = 1 ms
    bm = biped_pin.load_model(actuator=biped_pin.Actuator(100.0, 5e-6))
    ref = gait_reference(bm, cycles=max(1, int(np.ceil((T - 2.0) / 1.1))))
    ctrl = PDGravity(KP, KV)
    rows: list[tuple[str, str, str]] = []
    fns: dict[str, Callable[[], Any]] = {}

    def row(key: str, label: str, fn: Callable[[], Any], note: str = "") -> Any:
        rows.append((key, label, note))
        fns[key] = fn
        return fn()  # the warm-up; its output feeds the agreement checks

    pb = planar_biped(bm)
    P, idx = np.array(pb.packed), np.array(pb.index)
    br, co = np.array(ref.trajectory.breaks), np.array(ref.trajectory.coeffs)
    q0, v0, _ = ref(0.0)
    t_jit = time.perf_counter()
    _floor(P, idx, br, co, KP, KV, np.concatenate([q0, v0]), DT, 1, _libm_sincos)
    _floor(P, idx, br, co, KP, KV, np.concatenate([q0, v0]), DT, 1, sincos)
    t_jit = time.perf_counter() - t_jit
    x_floor = row("floor", "compiled floor: bare RK4 loop, closed form (numba)",
                  lambda: _floor(P, idx, br, co, KP, KV, np.concatenate([q0, v0]), DT, n,
                                 _libm_sincos),
                  "libm sin/cos, nothing recorded")  # fmt: skip
    x_vec = row("floor_vec", "compiled floor with the kernel's vectorised sin/cos",
                lambda: _floor(P, idx, br, co, KP, KV, np.concatenate([q0, v0]), DT, n, sincos),
                "fast.trig, nothing recorded")  # fmt: skip
    res = row("simulate", "biped_pin.simulate (auto -> compiled), check_step=False",
              lambda: simulate(bm, ref, ctrl, duration=T, check_step=False),
              "all 14 arrays recorded")  # fmt: skip
    row("simulate_chk", "biped_pin.simulate (auto -> compiled), defaults",
        lambda: simulate(bm, ref, ctrl, duration=T), "+ RK4 step-size check")  # fmt: skip
    slow = row("pin_path", "biped_pin.simulate kernel='pinocchio'",
               lambda: simulate(bm, ref, ctrl, duration=T, kernel="pinocchio", check_step=False),
               "general path, all arrays")  # fmt: skip
    tree = row("tree", "biped_pin.simulate kernel='compiled-tree' (any URDF)",
               lambda: simulate(bm, ref, ctrl, duration=T, kernel="compiled-tree",
                                check_step=False),
               "general compiled ABA, all arrays")  # fmt: skip
    row("pin_loop", "Pinocchio aba + gravity, lean Python RK4 loop",
        lambda: _pin_rk4(bm, ref, n), "reference pre-evaluated")  # fmt: skip
    row("scipy", "Pinocchio + scipy solve_ivp RK45 (rtol 1e-6)",
        lambda: _scipy_rk45(bm, ref, T), "adaptive")  # fmt: skip
    m_py, perm = _mj_model(bm, False)
    x_mj = row("mj_py", "MuJoCo RK4, Python PD + gravity each step",
               lambda: _mj_python(bm, ref, n, m_py, perm), "mj_step loop")  # fmt: skip
    m_b, _ = _mj_models(bm, np.array([KP]), np.array([KV]))
    x_roll = row("mj_roll", "MuJoCo rollout, built-in PD + gravcomp",
                 lambda: _mj_rollout(m_b, ref, n, perm, np.array([KP]), np.array([KV])),
                 "reference sampled once per step")  # fmt: skip
    kp_b, kv_b = KP * np.linspace(0.6, 1.4, B), KV * np.linspace(0.7, 1.3, B)
    batch = row("batch", f"biped_pin.fast.simulate_batch, {B} runs",
                lambda: simulate_batch(bm, ref, kp_b, kv_b, duration=T),
                f"{numba.get_num_threads()} threads, metrics per run")  # fmt: skip
    models, _ = _mj_models(bm, kp_b, kv_b)
    roll_b = row("mj_batch", f"MuJoCo rollout, {B} runs (one model per gain set)",
                 lambda: _mj_rollout(models, ref, n, perm, kp_b, kv_b),
                 f"{os.cpu_count()} threads")  # fmt: skip
    # The two multi-second batch variants run in their own rounds: they load both cores
    # for seconds, which would otherwise hit the single-run variants unevenly. The single
    # runs take 3R rounds: on this shared VM one round in three or four is slowed by the host.
    batches = ("batch", "mj_batch")
    t = _rounds({k: f for k, f in fns.items() if k not in batches}, 3 * R)
    t.update(_rounds({k: fns[k] for k in batches}, R))
    # -- agreement --
    diff_arrays = max(float(np.max(np.abs(getattr(res, k) - getattr(slow, k)))) for k in ARRAY_KEYS)
    # ZOH at 1 ms: at 2 ms the paper's gains diverge on this plant (largest stable continuous
    # step 2.04 ms; holding the torque over 2 ms loses the margin), so the check compared nothing
    zoh = simulate(bm, ref, ctrl, duration=T, control="zoh", control_period=DT,
                   check_step=False)  # fmt: skip
    x_zoh_mj = _mj_python(bm, ref, n, m_py, perm, hold=1)
    d_zoh = float(np.max(np.abs(np.concatenate([zoh.q[-1], zoh.v[-1]]) - x_zoh_mj)))
    x_held = _pin_rk4_held_ref(bm, ref, n, KP, KV)
    st = x_roll[0]
    d_roll = float(np.max(np.abs(np.concatenate([st[1:7][perm], st[7:13][perm]]) - x_held)))
    d_floor = float(np.max(np.abs(x_floor - np.concatenate([res.q[-1], res.v[-1]]))))
    d_vec = float(np.max(np.abs(x_vec - x_floor)))
    d_py = float(np.max(np.abs(x_mj - np.concatenate([res.q[-1], res.v[-1]]))))
    b0 = roll_b[0]
    x_b0 = np.concatenate([b0[1:7][perm], b0[7:13][perm]])
    d_batch = float(np.max(np.abs(x_b0 - np.concatenate([batch.q_final[0], batch.v_final[0]]))))
    # -- table --
    print(f"\nbiped_pin benchmark: {T:g} s of gait tracking, 6 DOF, PD + gravity, RK4 dt = 1 ms")
    print(f"machine: {_machine()}\nmedian of {3 * R} rounds after a warm-up (a round runs each "
          f"once), the two batch rows: median of {R} rounds of their own\n")  # fmt: skip
    print(f"| {'variant':<58} | {'wall [s]':>9} | {'x real time':>11} | {'us/step':>8} | note |")
    print(f"|{'-' * 60}|{'-' * 11}|{'-' * 13}|{'-' * 10}|------|")
    for key, label, note in rows:
        w = t[key]
        runs = B if "runs" in label else 1
        print(f"| {label:<58} | {w:9.4f} | {runs * T / w:11.0f} | {w / (runs * n) * 1e6:8.3f} "
              f"| {note} |")  # fmt: skip
    sim = t["simulate_chk"]  # biped_pin.simulate with its defaults (step check included)
    targets = [
        ("1a simulate (defaults) >= 15x MuJoCo rollout (PD + gravcomp)", t["mj_roll"] / sim, 15.0),
        ("1b simulate (defaults) within 1.5x of the compiled floor", t["floor"] * 1.5 / sim, 1.0),
        ("1b' the same, floor with the vectorised sin/cos", t["floor_vec"] * 1.5 / sim, 1.0),
        ("2  any URDF (compiled tree) >= MuJoCo + Python controller", t["mj_py"] / t["tree"], 1.0),
        ("2' Pinocchio path >= MuJoCo + Python controller", t["mj_py"] / t["pin_path"], 1.0),
        (f"3a batch: >= 2500 sim s / wall s ({B} runs)", B * T / t["batch"] / 2500.0, 1.0),
        ("3b batch >= 10x MuJoCo batched rollout", t["mj_batch"] / t["batch"], 10.0),
    ]
    print("\n| target | ratio | needed | result |\n|---|---|---|---|")
    for name, ratio, need in targets:
        print(f"| {name} | {ratio:.2f} | >= {need:g} | {'PASS' if ratio >= need else 'FAIL'} |")
    if args.planar:
        return 0
    if not args.no_scaling:
        for name, value, bound, ok in _target4(bm, ctrl, R):
            print(f"| {name} | {value:.3f} | <= {bound:g} | {'PASS' if ok else 'FAIL'} |")
    _print_end_to_end(R)
    _print_first_run()
    from _bench_treadmill import print_target

    print_target(R)
    from _bench_sweep import print_target as print_sweep

    print_sweep(max(3, R // 2))
    print("\nagreement (max abs difference):")
    print(f"  compiled vs Pinocchio path, all {len(ARRAY_KEYS)} arrays: {diff_arrays:.2e}")
    d_tree = max(float(np.max(np.abs(getattr(tree, k) - getattr(slow, k)))) for k in ARRAY_KEYS)
    print(f"  compiled tree vs Pinocchio path, all {len(ARRAY_KEYS)} arrays: {d_tree:.2e}")
    print(f"  compiled floor vs simulate, final q, v: {d_floor:.2e}; vectorised vs libm floor: "
          f"{d_vec:.2e}")  # fmt: skip
    print(f"  biped_pin zoh 1 ms vs MuJoCo + Python controller each step (torque held), "
          "final q, v: "
          f"{d_zoh:.2e}")  # fmt: skip
    print(f"  MuJoCo rollout vs Pinocchio RK4 with the reference held per step, final q, v: "
          f"{d_roll:.2e}")  # fmt: skip
    print(f"  MuJoCo rollout batch run 0 vs simulate_batch run 0 (different discretisation): "
          f"{d_batch:.2e}")  # fmt: skip
    print(f"  MuJoCo Python controller (torque held per step) vs simulate (continuous): "
          f"{d_py:.2e}")  # fmt: skip
    print(f"  floor JIT compile (this process, cached: {t_jit:.2f} s)")
    if not args.no_compile_times:
        cold, warm = _compile_times()
        print(f"first call in a fresh process: simulate {cold[0]:.1f} s, simulate_batch "
              f"{cold[1]:.1f} s with an empty numba cache (compile); {warm[0]:.2f} s and "
              f"{warm[1]:.2f} s with the cache written (numba cache=True)")  # fmt: skip
    return _tree(R, T)


def _tree(repeats: int, duration: float) -> int:
    """Target 7 (``tools/_bench_tree.py``), reusing this module's MuJoCo model and timing."""
    sys.modules.setdefault("bench", sys.modules[__name__])
    import _bench_tree

    _bench_tree.main(repeats, duration)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
