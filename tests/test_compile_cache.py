"""numba's on-disk cache of the compiled kernels: a second process loads every kernel (planar,
tree, lanes, batch) without compiling or writing anything, and the cache key covers every
source of the package (an edit of a module a kernel inlines from must not be served stale)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path
from typing import Any

from biped_pin.fast import _disk_cache

_COUNT = r"""
import json, os, sys
import numpy as np
from numba.core import event

compiled = []
class _Count(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__module__)
    def on_end(self, ev):
        pass
event.register("numba:compile", _Count())
"""
"""A child process's prologue: the module of every function numba compiles, in ``compiled``."""

_SCRIPT = (
    _COUNT
    + r"""

import biped_pin
from biped_pin import simulate
from biped_pin.control.laws import PDGravity
from biped_pin.fast import _disk_cache, simulate_batch
from biped_pin.gait.reference import SetPoint

bm = biped_pin.load_model()
ref = SetPoint(np.zeros(bm.nq))
simulate(bm, ref, PDGravity(100.0, 5.0), duration=0.01)  # the planar kernel's generated code
simulate(bm, ref, PDGravity(100.0, 5.0), duration=0.01, control="zoh", control_period=2e-3,
         check_step=False)  # the planar kernel's general loop (numba)
simulate(bm, ref, PDGravity(100.0, 5.0), duration=0.01, kernel="compiled-tree")
simulate_batch(bm, ref, np.full(2, 100.0), np.full(2, 5.0), duration=0.01)  # generated code
simulate_batch(bm, ref, np.full(2, 100.0), np.full(2, 5.0), duration=0.01, saturate=True)  # lanes
kp = np.tile(np.diag(np.full(bm.nq, 100.0)), (2, 1, 1))
kp[:, 0, 1] = kp[:, 1, 0] = 1.0  # not diagonal: the one-at-a-time batch kernel
simulate_batch(bm, ref, kp, np.full(2, 5.0), duration=0.01)
files = {}
for disp in _disk_cache.dispatchers():
    folder = disp._cache._cache_path
    for name in os.listdir(folder):
        if name.endswith((".nbi", ".nbc", ".bin")):
            files[os.path.join(folder, name)] = os.stat(os.path.join(folder, name)).st_mtime_ns
used = {d.py_func.__module__ + "." + d.py_func.__qualname__: len(d.signatures)
        for d in _disk_cache.dispatchers()}
from biped_pin.fast import _ir_cache
code = {k[0]: v.origin for k, v in _ir_cache._BY_KEY.items()}
print(json.dumps({"compiled": compiled, "files": files, "used": used, "code": code}))
"""
)


def _run() -> dict[str, Any]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_DISABLE")}
    out = subprocess.run(
        [sys.executable, "-c", _SCRIPT], capture_output=True, text=True, env=env, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_a_second_process_loads_every_kernel_without_compiling() -> None:
    _run()  # compiles what the cache lacks (nothing once the suite has run the kernels)
    second = _run()
    fast = [m for m in second["compiled"] if m.startswith("biped_pin.fast")]
    assert fast == [], f"recompiled in a second process: {sorted(set(fast))}"
    for entry in (
        "biped_pin.fast.loop.run",
        "biped_pin.fast._tree_loop.run",
        "biped_pin.fast._lanes.run_lanes",
        "biped_pin.fast._batch_kernel.run_batch",
    ):
        assert second["used"][entry] >= 1, entry  # called, so loaded from the cache
    assert second["code"] == {"planar": "loaded", "region": "loaded", "batch": "loaded"}
    assert any(os.path.basename(f).startswith("planar-") for f in second["files"])
    third = _run()
    assert third["compiled"] == [] or all(
        not m.startswith("biped_pin.fast") for m in third["compiled"]
    )
    assert second["files"] and third["files"] == second["files"], "cache files were rewritten"


def test_the_cache_key_covers_every_source_of_the_package(tmp_path: Path) -> None:
    src = Path(_disk_cache.__file__).parent
    copy = tmp_path / "fast"
    shutil.copytree(src, copy, ignore=shutil.ignore_patterns("__pycache__"))
    stamp = _disk_cache.package_stamp()
    assert _disk_cache.package_stamp(copy) == stamp
    kernel = copy / "kernel.py"  # inlined into loop.run, whose own file is unchanged
    kernel.write_text(kernel.read_text() + "\n# edited\n")
    assert _disk_cache.package_stamp(copy) != stamp
    sealed = _disk_cache.dispatchers()
    assert len(sealed) >= 20
    key = _disk_cache.kernel_stamp()  # the package's sources and the environment laws
    folder = str(_disk_cache.cache_folder(key))
    for disp in sealed:
        assert disp._cache._cache_file._source_stamp == key, disp.py_func.__qualname__
        assert disp._cache._cache_path == folder, disp.py_func.__qualname__


_SMALL = (
    _COUNT
    + r"""
import biped_pin.fast
from biped_pin.fast import _env_laws, _ir_cache, region
_env_laws.addresses(("clip",))  # a small numba kernel
region.ray_limits(np.array([-1.0, 0.0]), np.array([0.0, 1.0]))  # generated code
origin = _ir_cache._BY_KEY[("region", b"")].origin
print(json.dumps({"file": region.__file__, "compiled": compiled, "origin": origin}))
"""
)


def _install(tmp_path: Path, name: str) -> Path:
    """A copy of the package at its own path with fresh modification times (an install)."""
    src = Path(_disk_cache.__file__).parents[2]
    dest = tmp_path / name
    shutil.copytree(src / "biped_pin", dest / "biped_pin",
                    ignore=shutil.ignore_patterns("__pycache__"))  # fmt: skip
    for path in dest.rglob("*.py"):
        os.utime(path, None)
    return dest


def test_a_fresh_install_of_the_same_sources_loads_the_cache(tmp_path: Path) -> None:
    """Two installs of the same package (other paths, other modification times: a fresh
    virtual environment, a fresh Dask worker) share one cache folder: the second compiles
    nothing; an edit of a source compiles again (in a folder of its own)."""
    cache = tmp_path / "cache"
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_DISABLE")}
    env["NUMBA_CACHE_DIR"] = str(cache)

    def run(root: Path) -> dict[str, Any]:
        out = subprocess.run([sys.executable, "-c", _SMALL], capture_output=True, text=True,
                             env={**env, "PYTHONPATH": str(root)}, check=True)  # fmt: skip
        return json.loads(out.stdout.strip().splitlines()[-1])

    first, second = _install(tmp_path, "venv1"), _install(tmp_path, "venv2")
    a, b = run(first), run(second)
    assert a["file"].startswith(str(first)) and b["file"].startswith(str(second))
    assert "biped_pin.fast._env_laws" in a["compiled"] and a["origin"] == "compiled"
    assert b["compiled"] == [] and b["origin"] == "loaded"
    ours = [p for p in cache.iterdir() if p.name.startswith("biped_pin-")]
    assert [p.name for p in ours] == [f"biped_pin-{_disk_cache.kernel_stamp()[:16]}"]
    assert any(p.suffix == ".nbi" for p in ours[0].iterdir())
    assert any(p.name.startswith("region-") for p in ours[0].iterdir())
    assert all(p in ours or not any(p.iterdir()) for p in cache.iterdir())  # numba's own: empty
    region = second / "biped_pin" / "fast" / "region.py"
    region.write_text(region.read_text() + "\n# edited\n")
    edited = run(second)
    assert "biped_pin.fast._env_laws" in edited["compiled"] and edited["origin"] == "compiled"
    assert len([p for p in cache.iterdir() if p.name.startswith("biped_pin-")]) == 2


def test_the_eta_leaves_out_the_time_before_stepping(monkeypatch: Any, capsys: Any) -> None:
    """100 s of compiling, then stepping at 1 wall s per simulated s: at t = 1 s of 10 s the
    remaining 9 s of stepping take 9 s (the old ETA, from the bar's creation, said 909 s)."""
    from biped_pin.sim import _job

    clock = [0.0]
    monkeypatch.setattr(_job.time, "perf_counter", lambda: clock[0])
    bar = _job.Progress(True, 10.0)
    bar.note("compiling the planar kernel (first use)")
    clock[0] = 100.0 + 0.1  # compile, then the first chunk of steps (0.1 s simulated)
    bar.update(0.1)
    clock[0] += 0.9
    bar.update(1.0)
    lines = capsys.readouterr().err.splitlines()
    assert lines[0] == "compiling the planar kernel (first use)"
    assert lines[-1].startswith("simulating [##") and lines[-1].endswith("ETA   9.0 s")


_LEAN = r"""
import json, warnings
import numpy as np
from numba.core import event

compiled = []
class _Count(event.Listener):
    def on_start(self, ev):
        f = ev.data["dispatcher"].py_func
        compiled.append(f.__module__ + "." + f.__qualname__)
    def on_end(self, ev):
        pass
event.register("numba:compile", _Count())
import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.fast import _ir_cache
from biped_pin.gait.normative import gait_reference

bm = biped_pin.load_model(actuator=biped_pin.Actuator(100.0, 5e-6))  # the bench's plant
ref = gait_reference(bm, cycles=1)
warnings.simplefilter("ignore")
biped_pin.simulate(bm, ref, PDGravity(1600.0, 80.0), duration=0.2)  # defaults: step check
lean = list(compiled)
code = sorted((k[0], v.origin) for k, v in _ir_cache._BY_KEY.items())
biped_pin.simulate(bm, ref, PDGravity(1600.0, 80.0), duration=0.2, control="zoh",
                   control_period=1e-3, check_step=False)
print(json.dumps({"lean": lean, "code": code, "zoh": compiled[len(lean):]}))
"""


def test_the_common_run_compiles_no_numba_function(tmp_path: Path) -> None:
    """A first `simulate` with its defaults (PD + gravity, diagonal gains, no limit: the lean
    legs; step check and model check included), empty caches, compiles no numba function: the
    model's generated code and the step check's region are compiled (generated IR, once);
    a ZOH run then compiles numba's general loop, with one specialisation of `kernel.leg` (not
    one per leg)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_DISABLE")}
    env.update(NUMBA_CACHE_DIR=str(tmp_path / "numba"), BIPED_PIN_CACHE_DIR=str(tmp_path / "c"))
    out = subprocess.run([sys.executable, "-c", _LEAN], capture_output=True, text=True,
                         env=env, check=True)  # fmt: skip
    got = json.loads(out.stdout.strip().splitlines()[-1])
    lean = [f for f in got["lean"] if f.startswith("biped_pin.fast")]
    assert lean == [], lean
    assert got["code"] == [["planar", "compiled"], ["region", "compiled"]]
    zoh = [f for f in got["zoh"] if f.startswith("biped_pin.fast")]
    assert zoh.count("biped_pin.fast.loop.run") == 1, zoh
    assert zoh.count("biped_pin.fast.kernel.leg") == 1, zoh


_DEFAULT_RUN = r"""
import json, sys
from biped_pin.cli import main

sys.argv = ["biped-pin", "simulate", "--quiet", "--no-figures", "--no-report", "--out", OUT]
try:
    main()
except SystemExit as exc:
    assert not exc.code, exc.code
default = {m: m in sys.modules for m in ("numba", "biped_pin.fast.loop", "biped_pin.fast.kernel")}
import numpy as np
import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.gait.reference import SetPoint

bm = biped_pin.load_model()
res = biped_pin.simulate(bm, SetPoint(np.zeros(bm.nq)), PDGravity(100.0, 5.0), duration=0.01,
                         control="zoh", control_period=2e-3, check_step=False)
from biped_pin.fast import loop
print(json.dumps({"default": default, "zoh_numba": "numba" in sys.modules,
                  "zoh_loop": len(loop.run.signatures), "zoh_kernel": res.info.kernel}))
"""


def test_the_default_run_imports_no_numba(tmp_path: Path) -> None:
    """`biped-pin simulate` (the common planar run, its code on disk) imports no numba: the
    generated code loads into llvmlite's own engine and the loop's arguments are numba-free
    (fast._loop_args); a ZOH run in the same process still imports numba and calls its
    general loop (``loop.run`` gets a signature)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_DISABLE")}

    def run(name: str) -> dict[str, Any]:
        script = f"OUT = {str(tmp_path / name)!r}\n" + _DEFAULT_RUN
        out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                             env=env, check=True)  # fmt: skip
        return json.loads(out.stdout.strip().splitlines()[-1])

    run("warm")  # compiles (with numba) whatever code the cache folder lacks
    got = run("out")
    assert got["default"] == {
        "numba": False,
        "biped_pin.fast.loop": False,
        "biped_pin.fast.kernel": False,
    }
    assert (tmp_path / "out" / "results.npz").is_file()
    assert got["zoh_numba"] and got["zoh_loop"] >= 1
    assert got["zoh_kernel"] == "compiled"
