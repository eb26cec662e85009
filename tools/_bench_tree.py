"""Target 7 of ``tools/bench.py``: the compiled tree kernel against MuJoCo's rollout, any URDF.

    python tools/bench.py --tree [--repeats 5] [--duration 10]

For the shipped biped forced to the tree kernel (``kernel="compiled-tree"``), bolt and the
TALOS legs (``biped_pin.load_robot``), each with the bench's exoskeleton actuator (5e-6 kg m^2
behind 100:1, armature 0.05 kg m^2) tracking its default gait for ``--duration`` s with PD +
gravity (Kp = 1600 N m/rad, Kv = 80 N m s/rad), RK4 at dt = 1 ms: ``biped_pin.simulate`` with
every result array recorded, against ``mujoco.rollout`` of the same URDF at MuJoCo's fastest
for the same physics (:func:`bench._mj_model`: no geometry, static bodies fused, contacts and
constraints off, built-in PD servos and actuator gravity compensation, RK4, dt). Medians of
3 x ``--repeats`` interleaved rounds after a warm-up. Agreement: the tree kernel against the
Pinocchio path (all arrays) and MuJoCo against Pinocchio's RK4 with MuJoCo's discretisation
(reference held per step). Compilation: a fresh process with an empty numba cache folder
against a second process with the cache it wrote; judged on CPU seconds (the compiler's work:
on a shared host the wall time is that times the host's oversubscription, printed too).
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
from typing import Any

import numpy as np

import bench
import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.gait.normative import gait_reference
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import ARRAY_KEYS

ROBOTS = ("biped", "bolt", "talos")
RATIO, COMPILE = 5.0, 3.0
"""Targets: tree kernel >= 5x MuJoCo's rollout; <= 3 s of compilation at first use."""

_COLD = """
import sys, time
import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.gait.normative import gait_reference
from biped_pin.sim.closed_loop import simulate
out = []
for name in sys.argv[1:]:
    bm = biped_pin.load_robot(name, actuator=biped_pin.Actuator(100.0, 5e-6))
    ref = gait_reference(bm, cycles=1)
    w, c = time.perf_counter(), time.process_time()
    simulate(bm, ref, PDGravity(1600.0, 80.0), duration=0.01, kernel="compiled-tree",
             check_step=False)
    out += [time.perf_counter() - w, time.process_time() - c]
print(*out)
"""


def _load(name: str) -> Any:
    return biped_pin.load_robot(name, actuator=biped_pin.Actuator(100.0, 5e-6))


def _first_use() -> tuple[list[float], list[float]]:
    """(wall, CPU) [s] of each robot's first compiled-tree run in a fresh process with an
    empty numba cache, then in a second process with the cache written: per robot, wall and
    CPU of the cold process, then of the warm one."""
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        runs = []
        for _ in range(2):
            res = subprocess.run([sys.executable, "-c", _COLD, *ROBOTS], env=env,
                                 capture_output=True, text=True, check=True)  # fmt: skip
            runs.append([float(x) for x in res.stdout.split()[-2 * len(ROBOTS) :]])
    return runs[0], runs[1]


def main(repeats: int, duration: float) -> None:
    """Print target 7: the timings, the agreement and the target rows with PASS/FAIL."""
    n = round(duration / bench.DT)
    fns: dict[str, Any] = {}
    agree: list[str] = []
    for name in ROBOTS:
        bm = _load(name)
        ref = gait_reference(bm, cycles=max(1, int(np.ceil((duration - 2.0) / 1.1))))
        ctrl = PDGravity(bench.KP, bench.KV)

        def tree(bm: Any = bm, ref: Any = ref, ctrl: Any = ctrl) -> Any:
            return simulate(bm, ref, ctrl, duration=duration, kernel="compiled-tree",
                            check_step=False)  # fmt: skip

        models, perm = bench._mj_models(bm, np.array([bench.KP]), np.array([bench.KV]))

        def mj(models: Any = models, ref: Any = ref, perm: Any = perm) -> Any:
            return bench._mj_rollout(models, ref, n, perm, np.array([bench.KP]),
                                     np.array([bench.KV]))  # fmt: skip

        fast, state = tree(), mj()
        fns[f"tree {name}"], fns[f"mujoco {name}"] = tree, mj
        slow = simulate(bm, ref, ctrl, duration=duration, kernel="pinocchio", check_step=False)
        d_tree = max(float(np.max(np.abs(getattr(fast, k) - getattr(slow, k)))) for k in ARRAY_KEYS)
        nq = bm.nq
        held = bench._pin_rk4_held_ref(bm, ref, n, bench.KP, bench.KV)
        x_mj = np.concatenate([state[0][1 : 1 + nq][perm], state[0][1 + nq : 1 + 2 * nq][perm]])
        d_mj = float(np.max(np.abs(x_mj - held)))
        agree.append(f"  {name}: compiled tree vs Pinocchio path, all {len(ARRAY_KEYS)} arrays "
                     f"{d_tree:.2e}; MuJoCo rollout vs Pinocchio RK4 (reference held per "
                     f"step), final q, v {d_mj:.2e}")  # fmt: skip
    t = bench._rounds(fns, 3 * max(5, repeats))
    print(f"\ntarget 7: the compiled tree kernel against MuJoCo's rollout, {duration:g} s of "
          f"gait, RK4 dt = 1 ms, PD + gravity, every array recorded (median of "
          f"{3 * max(5, repeats)} rounds)\n")  # fmt: skip
    print("| robot | tree kernel [ms] | MuJoCo rollout [ms] | ratio |\n|---|---|---|---|")
    rows = []
    for name in ROBOTS:
        a, b = t[f"tree {name}"], t[f"mujoco {name}"]
        print(f"| {name} | {a * 1e3:.1f} | {b * 1e3:.1f} | {b / a:.2f} |")
        rows.append((f"7  tree kernel ({name}) >= {RATIO:g}x MuJoCo rollout", b / a, RATIO))
    print("\nagreement (max abs difference):\n" + "\n".join(agree))
    cold, warm = _first_use()
    compile_wall, compile_cpu = cold[0] - warm[0], cold[1] - warm[1]
    others = ", ".join(f"{name} {cold[2 * i] * 1e3:.0f} ms" for i, name in
                       enumerate(ROBOTS) if i)  # fmt: skip
    print(f"  first use, empty numba cache: {ROBOTS[0]} {cold[0]:.2f} s wall ({cold[1]:.2f} s "
          f"CPU), then in the same process {others}; with the cache written {warm[0]:.2f} s "
          f"({warm[1]:.2f} s CPU)")  # fmt: skip
    print("\n| target | value | needed | result |\n|---|---|---|---|")
    for label, ratio, need in rows:
        print(f"| {label} | {ratio:.2f} | >= {need:g} | {'PASS' if ratio >= need else 'FAIL'} |")
    ok = compile_cpu <= COMPILE
    print(f"| 7' tree kernel first use, empty numba cache: compilation CPU [s] (cold - warm; wall "
          f"{compile_wall:.2f} s at a load average of {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores) | {compile_cpu:.2f} | <= {COMPILE:g} | "
          f"{'PASS' if ok else 'FAIL'} |")  # fmt: skip
