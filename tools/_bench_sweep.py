"""Target 9 of ``tools/bench.py`` (issue 16): the README's shipped sweeps, batched against one
``simulate`` per run, as aggregate simulated seconds per wall second.

Each spec (``examples/sweep_gains.toml``: 12 runs of the shipped biped differing only in their
gains; the same with a 10 x 10 grid of Kp in 400-2500 N m/rad and Kv in 20-80 N m s/rad, 100
runs, where the sweep's fixed costs weigh less; ``examples/sweep_robots.toml``: 8 runs on four
robots, none sharing a group) runs
through :func:`biped_pin.batch.run_sweep` into a fresh temporary folder, both ways in
alternating rounds in this process (``batched=True``, the default, and ``batched=False``), on
the serial backend and on a 2-process pool; the value is the median over the rounds of the
sweep's own ``sim_s_per_wall_s`` (``df.attrs``: simulated time of the runs over the sweep's
wall time, all workers together), after a warm-up round of each that loads the compiled
kernels. The two tables are compared column by column (1e-9 relative) in the same run.
"""

from __future__ import annotations

import statistics
import tempfile
from pathlib import Path
from typing import Any

import numpy as np
import tomllib

from biped_pin.batch import SweepSpec, load_spec, run_sweep

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
SPECS = ("sweep_gains.toml", "sweep_gains.toml 10 x 10", "sweep_robots.toml")
_GRID = {
    "controller.kp": {"low": 400.0, "high": 2500.0, "num": 10},
    "controller.kv": {"low": 20.0, "high": 80.0, "num": 10},
}
_NOISE = 0.9
BACKENDS: tuple[tuple[str, int | None], ...] = (("serial", None), ("process", 2))


def _spec(name: str) -> SweepSpec:
    file, *grid = name.split(" ", 1)
    if not grid:
        return load_spec(EXAMPLES / file)
    data = tomllib.loads((EXAMPLES / file).read_text(encoding="utf-8"))
    data["axes"] = _GRID
    return SweepSpec.from_dict(data, base_dir=EXAMPLES, source=name)


def _sweep(spec: Any, backend: str, workers: int | None, batched: bool) -> Any:
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        return run_sweep(spec, Path(tmp) / "s", backend=backend, workers=workers,
                         batched=batched)  # fmt: skip


def _worst_difference(a: Any, b: Any) -> float:
    """Largest relative difference of any float column (NaN pattern must match; the other
    columns exactly), wall_time aside; inf when a column differs otherwise."""
    worst = 0.0
    for col in a.columns.drop("wall_time"):
        x, y = a[col], b[col]
        if x.dtype.kind != "f":
            if not x.equals(y):
                return float("inf")
            continue
        xv, yv = x.to_numpy(float), y.to_numpy(float)
        if not np.array_equal(np.isnan(xv), np.isnan(yv)):
            return float("inf")
        ok = ~np.isnan(xv)
        if ok.any():
            rel = np.abs(xv[ok] - yv[ok]) / np.maximum(np.abs(yv[ok]), 1e-300)
            worst = max(worst, float(rel.max()))
    return worst


def rows(repeats: int) -> list[tuple[str, float, float, bool]]:
    """(name, value, bound, ok) per spec and backend: the ratio batched / one at a time of
    the simulated seconds per wall second, with both rates, the runs that went batched and
    the tables' agreement in the name. PASS: the tables agree to 1e-9 and batching does not
    slow the sweep beyond this shared VM's round-to-round noise (ratio >= 0.9; a spec with no
    run batched measures that noise)."""
    out = []
    for name in SPECS:
        spec = _spec(name)
        for backend, workers in BACKENDS:
            a = _sweep(spec, backend, workers, True)  # warm-up (kernels loaded), agreement
            b = _sweep(spec, backend, workers, False)
            diff = _worst_difference(a, b)
            rate: dict[bool, list[float]] = {True: [], False: []}
            for _ in range(repeats):
                for batched in (True, False):
                    df = _sweep(spec, backend, workers, batched)
                    rate[batched].append(df.attrs["sim_s_per_wall_s"])
            on, off = statistics.median(rate[True]), statistics.median(rate[False])
            n_b = a.attrs["paths"].get("batched", 0)
            where = backend if workers is None else f"{backend} x{workers}"
            label = (f"9  sweep {name} ({where}): batched {on:.1f} / one at a time {off:.1f} "
                     f"sim s per wall s; {n_b} of {len(a)} runs batched, tables agree to "
                     f"{diff:.1e}")  # fmt: skip
            out.append((label, on / off, _NOISE, on / off >= _NOISE and diff <= 1e-9))
    return out


def print_target(repeats: int) -> None:
    """The rows of :func:`rows` in bench.py's target table."""
    for name, value, bound, ok in rows(repeats):
        print(f"| {name} | {value:.2f} | >= {bound:g} | {'PASS' if ok else 'FAIL'} |")
