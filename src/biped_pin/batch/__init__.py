"""Batch runs: sweeps over gains, parameters, gaits and robots, locally or on Dask.

>>> from biped_pin.batch import run_sweep, load_spec
>>> df = run_sweep(load_spec("examples/sweep_gains.toml"), "out/gains")  # doctest: +SKIP

See ``docs/batch.md`` for the spec format, the table's columns and the backends.
"""

from __future__ import annotations

from biped_pin.batch.perturb import SCALE_KINDS, scale_model
from biped_pin.batch.spec import Axis, RunSpec, SweepSpec, load_spec
from biped_pin.batch.sweep import check_runs, format_summary, run_sweep
from biped_pin.batch.table import load_sweep

__all__ = [
    "SCALE_KINDS",
    "Axis",
    "RunSpec",
    "SweepSpec",
    "check_runs",
    "format_summary",
    "load_spec",
    "load_sweep",
    "run_sweep",
    "scale_model",
]
