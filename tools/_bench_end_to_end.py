"""Target 5's phase breakdown: where the wall time of ``biped-pin simulate --out DIR`` goes.

Each run is a fresh ``python -c _DRIVER`` process that runs the command as the console script
does (``biped_pin.cli.console``) after installing an import hook: when one of the modules below
is imported, its functions are wrapped to print a time stamp (wall clock shared by every
process, and this process's CPU time) on entry and exit. The forked renderer processes
inherit the wrapped functions, so their imports and each task are stamped too. The command's
own imports, order and processes are unchanged; the stamps cost microseconds.
"""

from __future__ import annotations

import itertools
import statistics
import subprocess
import sys
import tempfile
import time

__all__ = ["PHASES", "phases"]

_DRIVER = r"""
import importlib.abc, importlib.machinery, os, sys, time

T0 = float(sys.argv.pop(1))
WRAP = {
    "biped_pin.run": ("build_model", "start_output_workers", "prepare", "write_outputs"),
    "biped_pin.sim.closed_loop": ("simulate",),
    "biped_pin.io.export": ("export_run",),
    "biped_pin.outputs.figures": ("write_rendered",),
    "biped_pin.viz.report_parts": ("start_report_parts",),
}


def stamp(what):
    sys.stderr.write(f"@@ {os.getpid()} {time.time() - T0:.6f} {time.process_time():.6f} {what}\n")


def wrapped(name, fn):
    def call(*args, **kwargs):
        stamp(f"> {name}")
        try:
            return fn(*args, **kwargs)
        finally:
            stamp(f"< {name}")
    return call


def patch(module):
    for name in WRAP.get(module.__name__, ()):
        setattr(module, name, wrapped(name, getattr(module, name)))
    if module.__name__ == "biped_pin.outputs._parallel":
        call, host = module._call, module._host

        def task(t):
            what = t[1][0] if t[1] and isinstance(t[1][0], str) else t[0].__name__
            stamp(f"> task {what}")
            try:
                return call(t)
            finally:
                stamp(f"< task {what}")

        def hosted(conn, other_end, preload, idle=()):
            stamp("> host")
            loads = [wrapped(f"preload {load.__module__}", load) for load in preload]
            return host(conn, other_end, loads, [wrapped("idle", work) for work in idle])

        module._call, module._host = task, hosted
        module.Pending.results = wrapped("results", module.Pending.results)


class Hook(importlib.abc.MetaPathFinder):
    def find_spec(self, fullname, path, target=None):
        if fullname not in WRAP and fullname != "biped_pin.outputs._parallel":
            return None
        spec = importlib.machinery.PathFinder.find_spec(fullname, path)
        if spec is None or spec.loader is None:
            return spec
        run = spec.loader.exec_module

        def exec_module(module):
            run(module)
            patch(module)

        spec.loader.exec_module = exec_module
        return spec


sys.meta_path.insert(0, Hook())
stamp("> main")
import atexit

atexit.register(stamp, "< main")  # the program ends inside console() (biped_pin._gc)
from biped_pin.cli import console

console()  # as the console script: it reads sys.argv
"""

PHASES = (
    "start: interpreter, imports, options, output folder",
    "model and its mesh check",
    "fork of the renderer host",
    "imports of the run, gait reference, controller",
    "simulate: compiled code loaded from the cache, run, step checks",
    "tasks sent, data files (npz, CSV/JSON) written while they run",
    "waiting for the figures and the scene",
    "figure files and report.html",
    "summary printed, exit",
    "total (the sum of the rows above; CPU: this process)",
    "host: imports and warm-up done, at [s from the start] (CPU: the host's)",
    "tasks in the host and its helper: first start to last end (CPU: sum)",
)
"""The rows :func:`phases` returns, in order."""


def _parse(err: str) -> tuple[dict[str, float], dict[str, float], list[tuple[float, float, float]]]:
    """Parent stamps (first entry and last exit of each name: wall [s]), their CPU [s], and
    the tasks of the forked processes as (start, end, CPU) [s]."""
    parent: int | None = None
    wall: dict[str, float] = {}
    cpu: dict[str, float] = {}
    opened: dict[tuple[int, str], tuple[float, float]] = {}
    tasks: list[tuple[float, float, float]] = []
    for line in err.splitlines():
        if not line.startswith("@@ "):
            continue
        _, pid_s, w_s, c_s, what = line.split(" ", 4)
        pid, w, c = int(pid_s), float(w_s), float(c_s)
        parent = pid if parent is None else parent
        if pid == parent:
            if what not in wall or what.startswith("<"):
                wall[what], cpu[what] = w, c
            continue
        kind, _, name = what.partition(" ")
        if kind == ">":
            opened[(pid, name)] = (w, c)
        elif (pid, name) in opened:
            w0, c0 = opened.pop((pid, name))
            if name.startswith("task "):
                tasks.append((w0, w, c - c0))
            else:
                wall[f"host {name}"], cpu[f"host {name}"] = w, c
    return wall, cpu, tasks


def _one(cmd: list[str]) -> list[tuple[float, float]]:
    t0 = time.time()
    res = subprocess.run([sys.executable, "-c", _DRIVER, repr(t0), *cmd], capture_output=True,
                         text=True, check=True)  # fmt: skip
    total = time.time() - t0
    w, c, tasks = _parse(res.stderr)

    def span(a: str, b: str) -> tuple[float, float]:
        return w[b] - w[a], c[b] - c[a]

    marks = ["> build_model", "> start_output_workers", "< start_output_workers", "> simulate",
             "< simulate", "> results", "< results", "< write_outputs"]  # fmt: skip
    rows = [(w[marks[0]], c[marks[0]])]
    rows += [span(a, b) for a, b in itertools.pairwise(marks)]
    rows.append((total - w["< write_outputs"], c["< main"] - c["< write_outputs"]))
    rows.append((total, c["< main"]))
    preload = [(v, c[k]) for k, v in w.items() if k.startswith("host preload")]
    rows.append(max(preload) if preload else (float("nan"), float("nan")))
    if tasks:
        rows.append((max(e for _, e, _ in tasks) - min(s for s, _, _ in tasks),
                     sum(cp for _, _, cp in tasks)))  # fmt: skip
    else:
        rows.append((float("nan"), float("nan")))
    return rows


def phases(repeats: int) -> list[tuple[str, float, float]]:
    """(phase, median wall [s], median CPU [s]) of ``repeats`` fresh ``biped-pin simulate
    --quiet --out DIR`` processes (every output, a new folder each, numba cache warm: run
    after target 5's warm-up); rows :data:`PHASES`."""
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for k in range(repeats):
            runs.append(_one(["simulate", "--quiet", "--out", f"{tmp}/run{k}"]))
    return [
        (name, statistics.median(r[i][0] for r in runs), statistics.median(r[i][1] for r in runs))
        for i, name in enumerate(PHASES)
    ]


if __name__ == "__main__":
    for name, w, c in phases(int(sys.argv[1]) if len(sys.argv) > 1 else 3):
        print(f"{name:66s} {w:6.3f} s  (CPU {c:.3f} s)")
