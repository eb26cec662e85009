"""Target 8 of ``tools/bench.py`` (issue 14): a 10 s treadmill walking run, x real time, and
the same scenario in MuJoCo in the same process; the environment kernel's compilation on a
cold machine (8c: a fresh process, empty numba cache folder, no cache of checks; issue 16,
<= 3 s) and the CPU spent around the compiled loop (8d).

Workload: the shipped biped with an exoskeleton actuator at every joint (5e-6 kg m^2 behind
100:1: 0.05 kg m^2 reflected), pelvis ``treadmill`` (free vertically, the head-arms-trunk on
it), foot contact at heel, metatarsal head and toe (Hunt-Crossley + Hollars friction, OpenSim
2D_gait.osim values) against a belt at the gait's speed (stride / period, 1.15 m/s), 30 %
body-weight support (constant force), PD + gravity (Kp = 1600 N m/rad, Kv = 80 N m s/rad)
tracking the default gait (opensim table, 1.1 s cycles), RK4 at the default contact step
(``CONTACT_DT``, 0.5 ms), every sample recorded with the ground reaction per foot.

MuJoCo 3.x/4.x gets the same bodies (from the scenario's Pinocchio model: the pelvis + HAT on a
slide joint along z, the legs on hinges about x, the same inertias and armature), the same
contact points as 5 mm spheres (only sphere-belt pairs collide, condim 3, mu = 0.8, MuJoCo's
default soft contact solref = (0.02 s, 1): its time constant is that of the Hunt-Crossley
heel linearised at a quarter of body weight, sqrt(m / k) with k = 1.5 k_H d^0.5 = 3.6e4 N/m,
m = W / 4 g, 0.023 s), the belt a heavy box (1e6 kg) sliding along y at the belt speed, RK4 at
the same dt, PD + gravity as position servos (kp, kv; control q_des + Kv/Kp v_des per step)
with actuator gravity compensation of the legs (their share on the slide joint cancelled by
``qfrc_applied``, where the support force also acts), run by ``mujoco.rollout``. The
physics are the same kind, not identical (MuJoCo's contact is a soft constraint, not a
Hunt-Crossley force law; its control is held over a step): the ratio compares cost.
"""

from __future__ import annotations

import os
import statistics
import time
from collections.abc import Callable
from typing import Any

import mujoco
import numpy as np
from mujoco import rollout

import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.environment import BodyWeightSupport, Environment, build_scenario, gait_belt_speed
from biped_pin.gait.normative import gait_reference
from biped_pin.sim._environment_path import CONTACT_DT
from biped_pin.sim.closed_loop import simulate

KP, KV, SUPPORT, DURATION, RADIUS = 1600.0, 80.0, 0.3, 10.0, 0.005


def _workload() -> tuple[Any, Any, Any, Environment]:
    bm = biped_pin.load_model(actuator=biped_pin.Actuator(100.0, 5e-6))
    ref = gait_reference(bm, period=1.1, cycles=9)
    env = Environment(
        pelvis="treadmill", belt_speed=gait_belt_speed(bm, 1.1), support=BodyWeightSupport(SUPPORT)
    )
    return bm, ref, PDGravity(KP, KV), env


def _inertial(body: Any, inertia: Any) -> None:
    body.explicitinertial = True
    body.mass = float(inertia.mass)
    body.ipos = np.asarray(inertia.lever, dtype=float)
    i = np.asarray(inertia.inertia, dtype=float)
    body.fullinertia = [i[0, 0], i[1, 1], i[2, 2], i[0, 1], i[0, 2], i[1, 2]]


def mujoco_treadmill(bm: Any, env: Environment, root0: float) -> tuple[Any, list[int], int]:
    """The treadmill scenario in MuJoCo (module docstring): the model, the qpos index of each
    leg joint in ``bm`` order, and the pelvis slide's index."""
    scn = build_scenario(bm, "treadmill")
    pm = scn.model
    spec = mujoco.MjSpec()
    spec.option.timestep = CONTACT_DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_RK4
    spec.option.gravity = np.asarray(pm.gravity.linear, dtype=float)
    world = spec.worldbody
    belt = world.add_body(name="belt", pos=[0.0, 0.0, scn.ground_z - RADIUS - 0.05])
    belt.explicitinertial, belt.mass, belt.inertia = True, 1e6, [1e6, 1e6, 1e6]
    belt.add_joint(name="belt", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0.0, 1.0, 0.0])
    belt.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[5.0, 50.0, 0.05], contype=0,
                  conaffinity=1, friction=[0.8, 0.0, 0.0])  # fmt: skip
    bodies: dict[int, Any] = {}
    for j in range(1, pm.njoints):
        parent = world if pm.parents[j] == 0 else bodies[int(pm.parents[j])]
        body = parent.add_body(name=pm.names[j], pos=pm.jointPlacements[j].translation)
        _inertial(body, pm.inertias[j])
        kind = mujoco.mjtJoint.mjJNT_SLIDE if j == 1 else mujoco.mjtJoint.mjJNT_HINGE
        axis = [0.0, 0.0, 1.0] if j == 1 else [1.0, 0.0, 0.0]
        joint = body.add_joint(name=pm.names[j], type=kind, axis=axis)
        joint.armature = float(pm.armature[pm.joints[j].idx_v])
        if j > 1:
            body.gravcomp = 1.0
            joint.actgravcomp = True
            act = spec.add_actuator(name=pm.names[j], target=pm.names[j],
                                    trntype=mujoco.mjtTrn.mjTRN_JOINT)  # fmt: skip
            act.set_to_position(kp=KP, kv=KV)
        bodies[j] = body
    for f in scn.contact_frames:
        frame = pm.frames[f]
        bodies[int(frame.parentJoint)].add_geom(
            type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[RADIUS, 0.0, 0.0],
            pos=frame.placement.translation, contype=1, conaffinity=0, friction=[0.8, 0.0, 0.0],
            condim=3, mass=0.0,
        )  # fmt: skip
    m = spec.compile()
    names = [m.joint(i).name for i in range(m.njnt)]
    perm = [int(m.jnt_qposadr[names.index(j)]) for j in bm.joint_names]
    return m, perm, int(m.jnt_qposadr[names.index("pelvis")])


def mujoco_run(bm: Any, ref: Any, env: Environment, root0: float) -> tuple[Callable[[], Any], Any]:
    """A function running the MuJoCo rollout of the whole duration, and the model."""
    m, perm, iz = mujoco_treadmill(bm, env, root0)
    n = round(DURATION / CONTACT_DT)
    qd, vd, _ = ref(np.arange(n) * CONTACT_DT)
    ctrl = np.empty((1, n, m.nu))
    act = [int(m.actuator_trnid[a, 0]) for a in range(m.nu)]
    col = [perm.index(int(m.jnt_qposadr[j])) for j in act]
    ctrl[0] = qd[:, col] + KV / KP * vd[:, col]
    d = mujoco.MjData(m)
    d.qpos[perm] = qd[0]
    d.qpos[iz] = root0
    belt = int(m.jnt_qposadr[m.joint("belt").id])
    d.qvel[belt] = -env.belt_speed
    scn = build_scenario(bm, "treadmill")
    legs = scn.body_mass - scn.hat_mass
    g = float(np.linalg.norm(scn.model.gravity.linear))
    d.qfrc_applied[iz] = -legs * g + SUPPORT * scn.weight  # cancel the legs' gravcomp; support
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    x0 = np.empty((1, mujoco.mj_stateSize(m, spec)))
    mujoco.mj_getState(m, d, x0[0], spec)
    datas = [mujoco.MjData(m)]

    def go() -> Any:
        state, _ = rollout.rollout([m], datas, x0, ctrl)
        return state

    return go, m


_COLD = """
import sys, time
sys.path.insert(0, {tools!r})
from numba.core import event
from _bench_treadmill import _workload
from biped_pin.sim.closed_loop import simulate
bm, ref, ctrl, env = _workload()
depth, spent = [0], [0.0]

class Top(event.Listener):  # the compile time of the outermost compilations (no double count)
    def on_start(self, e):
        depth[0] += 1
        if depth[0] == 1:
            self.t0 = (time.perf_counter(), time.process_time())
    def on_end(self, e):
        depth[0] -= 1
        if depth[0] == 0:
            spent[0] += time.process_time() - self.t0[1]

event.register("numba:compile", Top())
c0, t0 = time.process_time(), time.perf_counter()
simulate(bm, ref, ctrl, environment=env, duration=1.0)
print(spent[0], time.process_time() - c0, time.perf_counter() - t0)
"""


def cold_first_use() -> tuple[float, float, float]:
    """A fresh process with an empty numba cache folder and no cache of checks: numba's
    compilation CPU [s] (the outermost compile events), the first ``simulate`` call's CPU [s]
    and wall [s] of a 1 s treadmill run (step check included)."""
    import subprocess
    import sys
    import tempfile
    from pathlib import Path

    code = _COLD.format(tools=str(Path(__file__).resolve().parent))
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache, "BIPED_PIN_CACHE_DIR": "off"}
        res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)  # fmt: skip
    a, b, c = (float(x) for x in res.stdout.split()[-3:])
    return a, b, c


def _median_rounds(fns: dict[str, Callable[[], Any]], repeats: int) -> dict[str, float]:
    """Median wall [s] per function (key) and median CPU time of this process (``key_cpu``):
    on a shared machine the CPU time is the comparable number."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    cpu: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(repeats):
        for key, fn in fns.items():
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            times[key].append(time.perf_counter() - t0)
            cpu[key].append(time.process_time() - c0)
    out = {k: statistics.median(v) for k, v in times.items()}
    out.update({f"{k}_cpu": statistics.median(v) for k, v in cpu.items()})
    return out


def measure(repeats: int) -> tuple[dict[str, float], dict[str, Any]]:
    """Median wall times [s] of the variants (a warm-up first, then interleaved rounds) and
    facts about the runs (kernel, samples, GRF peaks, MuJoCo's contact count)."""
    bm, ref, ctrl, env = _workload()
    kw: dict[str, Any] = {"environment": env, "duration": DURATION}
    first = time.perf_counter()
    res = simulate(bm, ref, ctrl, **kw)
    first = time.perf_counter() - first
    root0 = float(res.environment.root_q[0, 0])
    go, m = mujoco_run(bm, ref, env, root0)
    state = go()
    last: dict[str, Any] = {}

    from biped_pin.fast import _env_loop

    loop = _env_loop.run

    def timed(*args: Any) -> Any:  # the compiled loop's own CPU time
        c0 = time.process_time()
        out = loop(*args)
        last["cpu"] = time.process_time() - c0
        return out

    def kernel() -> None:
        _env_loop.run = timed
        try:
            c0 = time.process_time()
            last["wall"] = simulate(bm, ref, ctrl, check_step=False, **kw).info.wall_time
            last["around"] = time.process_time() - c0 - last["cpu"]
        finally:
            _env_loop.run = loop

    fns = {
        "simulate": lambda: simulate(bm, ref, ctrl, **kw),
        "no_check": lambda: simulate(bm, ref, ctrl, check_step=False, **kw),
        "mujoco": go,
    }
    t = _median_rounds(fns, repeats)
    walls, cpus, around = [], [], []
    for _ in range(repeats):
        kernel()
        walls.append(last["wall"])
        cpus.append(last["cpu"])
        around.append(last["around"])
    t["kernel"] = statistics.median(walls)
    t["kernel_cpu"] = statistics.median(cpus)
    t["around_cpu"] = statistics.median(around)
    fz = res.environment.grf_fz
    facts = {
        "kernel": res.info.kernel,
        "samples": len(res.t),
        "first": first,
        "fz_peak": float(fz.max() / res.environment.body_weight),
        "mj_pelvis_range": float(np.ptp(state[0, :, 1 + m.jnt_qposadr[m.joint("pelvis").id]])),
        "pelvis_range": float(np.ptp(res.environment.root_q[:, 0])),
    }
    return t, facts


def print_target(repeats: int) -> None:
    """The treadmill rows of the bench's target table, then what was measured."""
    t, facts = measure(repeats)
    rt = DURATION / t["simulate"]
    print(
        f"| 8  treadmill {DURATION:g} s walking run (contact, 30 % support, GRF), "
        f"simulate x real time | {rt:.0f} | >= 100 | {'PASS' if rt >= 100 else 'FAIL'} |"
    )
    rt = DURATION / t["no_check"]
    print(
        f"| 8a the same, check_step=False, x real time | {rt:.0f} | >= 100 | "
        f"{'PASS' if rt >= 100 else 'FAIL'} |"
    )
    print(f"| 8b the same vs MuJoCo rollout, same scenario (ratio) | "
          f"{t['mujoco'] / t['no_check']:.2f} | (printed) | - |")  # fmt: skip
    rt = DURATION / t["no_check_cpu"]
    print(
        f"| 8e check_step=False, x real time in CPU time (load average "
        f"{os.getloadavg()[0]:.1f}) | {rt:.0f} | >= 100 | {'PASS' if rt >= 100 else 'FAIL'} |"
    )
    print(f"| 8f the same vs MuJoCo rollout in CPU time (ratio) | "
          f"{t['mujoco_cpu'] / t['no_check_cpu']:.2f} | (printed) | - |")  # fmt: skip
    comp, cpu, wall = cold_first_use()
    print(
        f"| 8c environment kernel, first use on a cold machine: numba compilation CPU [s] "
        f"(first call {cpu:.1f} s CPU, {wall:.1f} s wall) | {comp:.1f} | <= 3 | "
        f"{'PASS' if comp <= 3.0 else 'FAIL'} |"
    )
    print(f"| 8d around the loop: CPU of `simulate(check_step=False)` outside the compiled loop, "
          f"same calls [ms] | {t['around_cpu'] * 1e3:.0f} | (printed) | - |")  # fmt: skip
    ms = {k: f"{v * 1e3:.0f} ms" for k, v in t.items()}
    print(
        f"\ntreadmill ({facts['kernel']}, dt {CONTACT_DT * 1e3:g} ms, {facts['samples']} "
        f"samples): simulate {ms['simulate']}, check_step=False {ms['no_check']}, compiled "
        f"loop alone {ms['kernel']}, MuJoCo rollout {ms['mujoco']} (CPU: loop {ms['kernel_cpu']}, "
        f"simulate "
        f"{ms['simulate_cpu']}, check_step=False {ms['no_check_cpu']}, MuJoCo "
        f"{ms['mujoco_cpu']}); first call in this "
        f"process {facts['first']:.2f} s; vertical GRF peak {facts['fz_peak']:.2f} W; pelvis "
        f"travel {facts['pelvis_range']:.3f} m (MuJoCo {facts['mj_pelvis_range']:.3f} m)"
    )


if __name__ == "__main__":
    print("| target | value | needed | result |\n|---|---|---|---|")
    import sys

    print_target(int(sys.argv[1]) if len(sys.argv) > 1 else 5)
