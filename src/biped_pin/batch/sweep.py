"""The sweep driver: validate every run, skip finished ones, execute, record, summarise."""

from __future__ import annotations

import json
import sys
import tempfile
import time
from collections import Counter, deque
from collections.abc import Callable, Mapping
from dataclasses import replace
from pathlib import Path
from typing import Any

from biped_pin.batch.backends import WorkerLost, make_backend
from biped_pin.batch.grouped import BATCHED, RunChunk, execute_chunk, plan_chunks
from biped_pin.batch.spec import RunSpec, SweepSpec, load_spec
from biped_pin.batch.table import FORMAT, SweepTable, infer_param_type, load_sweep, table_columns
from biped_pin.batch.worker import RunOutcome, RunTask, execute, failed_outcome
from biped_pin.errors import BipedError, SweepError

__all__ = ["check_runs", "format_summary", "run_sweep"]

_MAX_ATTEMPTS = 3


def _as_spec(spec: SweepSpec | str | Path | Mapping[str, Any]) -> SweepSpec:
    if isinstance(spec, SweepSpec):
        return spec
    if isinstance(spec, Mapping):
        return SweepSpec.from_dict(spec)
    return load_spec(spec)


def check_runs(spec: SweepSpec) -> None:
    """Load every distinct model (with its scale) and bind every run's gains; SweepError if bad.

    This is the part of validation that needs the model (robot names, URDF paths, gains by
    role, scale targets); it runs in this process before any run starts.
    """
    from biped_pin.batch.perturb import scale_model
    from biped_pin.control.laws import make_controller
    from biped_pin.run import build_model

    models: dict[str, Any] = {}
    scaled: dict[tuple[str, str], Any] = {}
    for run in spec.runs:
        where = f"run #{run.index} (case {run.case!r}, {dict(run.params)})"
        mkey = json.dumps(run.config.model_tables(), sort_keys=True)
        skey = json.dumps(run.scale, sort_keys=True)
        try:
            if mkey not in models:
                models[mkey] = build_model(run.config)
            if (mkey, skey) not in scaled:
                scaled[mkey, skey] = scale_model(models[mkey], run.scale)
            c = run.config.controller
            make_controller(c.kind, *c.gains(scaled[mkey, skey])).bind(scaled[mkey, skey])
        except BipedError as exc:
            raise SweepError(f"{where}: {exc}") from exc


def _encode(value: Any, kind: str) -> Any:
    return json.dumps(value, sort_keys=True) if kind == "json" else value


def run_sweep(
    spec: SweepSpec | str | Path | Mapping[str, Any],
    out: str | Path | None = None,
    *,
    backend: str | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    resume: bool = False,
    retry_failed: bool = False,
    progress: bool = False,
    timeout: float = 5.0,
    oversubscribe: bool = False,
    chunk_rows: int = 64,
    on_row: Callable[[Mapping[str, Any]], None] | None = None,
    batched: bool = True,
) -> Any:
    """Run a sweep and return its table as a pandas DataFrame (one row per run).

    Args:
        spec: a :class:`SweepSpec`, a spec TOML path, or a parsed spec table.
        out: sweep folder (see :mod:`biped_pin.batch.table`); ``None``: a temporary one.
        backend: ``"serial"``, ``"process"`` (default; ``workers`` processes, all cores by
            default), ``"dask-local"`` (a LocalCluster on 127.0.0.1 with ``workers``
            workers) or ``"dask"`` (the scheduler at ``scheduler``, default when given).
        resume: continue the sweep in ``out``: runs whose key is in the table are skipped
            (failed ones too, unless ``retry_failed``). Without it, a folder holding a sweep
            is an error.
        progress: progress bar with ETA on stderr.
        timeout: seconds to reach a Dask scheduler [s].
        oversubscribe: allow more ``workers`` than cores.
        chunk_rows: rows per Parquet chunk.
        on_row: called with each finished row (e.g. a live plot).
        batched: runs that differ only in their gains go through the batched kernel in
            chunks (:mod:`biped_pin.batch.grouped`; the same table to rounding); ``False``:
            every run through ``simulate``, one at a time.

    ``df.attrs`` holds the throughput of the runs executed now (``simulated_s``, ``wall_s``,
    ``sim_s_per_wall_s``) and ``paths``: runs per path (``"batched"``, or why a run went
    through ``simulate`` alone).
    """
    spec = _as_spec(spec)
    check_runs(spec)
    types = {c: infer_param_type(r.params[c] for r in spec.runs) for c in spec.runs[0].params}
    meta = {
        "format": FORMAT,
        "name": spec.name,
        "spec_digest": spec.digest(),
        "n_runs": len(spec.runs),
        "spec": spec.normalized,
        "columns": table_columns(types),
    }
    with tempfile.TemporaryDirectory(prefix="biped-sweep-") as tmp:
        folder = Path(out) if out is not None else Path(tmp)
        # the backend first: a bad scheduler leaves no folder behind
        runner = make_backend(
            backend,
            workers=workers,
            scheduler=scheduler,
            timeout=timeout,
            oversubscribe=oversubscribe,
        )
        try:
            table = SweepTable(folder, meta, resume=resume, chunk_rows=chunk_rows)
            skip = {
                r["key"]
                for r in table.existing()
                if r["status"] == "ok" or (r["status"] == "failed" and not retry_failed)
            }
            todo = [r for r in spec.runs if r.key not in skip]
            bar = _Progress(progress, len(todo), len(spec.runs) - len(todo))
            try:
                _drive(runner, todo, spec, types, table, bar, on_row, batched)
            finally:
                table.close()
                bar.close()
        finally:
            runner.close()
        df = load_sweep(folder)
        df.attrs.update(bar.throughput())
        df.attrs["paths"] = dict(sorted(bar.paths.items()))
        return df


def _drive(
    runner: Any,
    todo: list[RunSpec],
    spec: SweepSpec,
    types: Mapping[str, str],
    table: SweepTable,
    bar: _Progress,
    on_row: Callable[[Mapping[str, Any]], None] | None,
    batched: bool,
) -> None:
    tasks = [
        RunTask(r.index, r.key, r.case, r.config.to_dict(), r.scale, spec.trajectories)
        for r in todo
    ]
    queue = deque(plan_chunks(todo, tasks, batched=batched, capacity=runner.capacity))
    by_key = {r.key: r for r in todo}

    def record(chunk: RunChunk, outcomes: list[RunOutcome]) -> None:
        rows = []
        for task, outcome in zip(chunk.tasks, outcomes, strict=True):
            run = by_key[task.key]
            rows.append({
                **outcome.row,
                **{c: _encode(v, types[c]) for c, v in run.params.items()},
                "config": run.config_json(),
            })  # fmt: skip
        table.add_many(rows, [o.trajectory for o in outcomes])
        for row, outcome in zip(rows, outcomes, strict=True):
            bar.update(row["status"] != "ok", row.get("duration") or 0.0, outcome.path)
            if on_row is not None:
                on_row(row)

    if queue and runner.name != "serial":
        # The first chunk in this process: it compiles (or loads) the compiled kernels the
        # runs use and writes numba's cache, which the workers then load instead of each
        # compiling them at once (biped_pin.fast._disk_cache). Same rows as on a worker.
        chunk = queue.popleft()
        record(chunk, _here(chunk))
    attempts: Counter[str] = Counter()
    inflight: dict[Any, RunChunk] = {}
    while queue or inflight:
        while queue and len(inflight) < runner.capacity:
            chunk = queue.popleft()
            inflight[runner.submit(chunk)] = chunk
        for handle in runner.wait(list(inflight)):
            chunk = inflight.pop(handle)
            try:
                outcomes = runner.outcome(handle)
            except WorkerLost as exc:
                key = chunk.tasks[0].key
                attempts[key] += 1
                if attempts[key] < _MAX_ATTEMPTS and "KilledWorker" not in str(exc):
                    queue.appendleft(chunk)
                    continue
                name = "KilledWorker" if "KilledWorker" in str(exc) else "WorkerLost"
                outcomes = [failed_outcome(t, name, str(exc), 0.0) for t in chunk.tasks]
            record(chunk, outcomes)


def _here(chunk: RunChunk) -> list[RunOutcome]:
    """``chunk`` in this process (a lone run through this module's ``execute``)."""
    if not chunk.batched:
        return [replace(execute(t), path=chunk.reason) for t in chunk.tasks]
    return execute_chunk(chunk)


class _Progress:
    """Runs done / total with rate and ETA on stderr (a bar on a terminal, else every 10 %)."""

    def __init__(self, enabled: bool, total: int, skipped: int) -> None:
        self.enabled, self.total, self.skipped = enabled, total, skipped
        self.done = self.failed = 0
        self.simulated = 0.0  # [s] of simulated time of the finished runs
        self.paths: Counter[str] = Counter()  # runs per path (batched, or why not)
        self.start = time.perf_counter()
        self.tty = enabled and sys.stderr.isatty()
        self._last = -1
        if enabled and skipped:
            sys.stderr.write(f"resuming: {skipped} runs already in the table\n")

    def update(self, failed: bool, simulated: float = 0.0, path: str = "") -> None:
        self.done += 1
        self.failed += failed
        self.simulated += simulated
        self.paths[path or "simulate"] += 1
        if not self.enabled:
            return
        pct = 100 * self.done // max(self.total, 1)
        if not self.tty and (pct // 10 == self._last // 10) and self.done < self.total:
            return
        self._last = pct
        elapsed = time.perf_counter() - self.start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        bar = "#" * (pct // 4) + "-" * (25 - pct // 4)
        line = (
            f"sweep [{bar}] {self.done}/{self.total} runs ({self.failed} failed, "
            f"{self.paths[BATCHED]} batched) {rate:.2f} run/s ETA {eta:.1f} s"
        )
        sys.stderr.write(("\r" + line) if self.tty else line + "\n")
        sys.stderr.flush()

    def close(self) -> None:
        self.wall = time.perf_counter() - self.start
        if self.tty and self.done:
            sys.stderr.write("\n")

    def throughput(self) -> dict[str, float]:
        """The runs executed now: ``simulated_s`` [s] of simulated time (finished runs),
        ``wall_s`` [s] from the first submission to the last row, and their ratio
        ``sim_s_per_wall_s`` (all workers together)."""
        wall = getattr(self, "wall", time.perf_counter() - self.start)
        rate = self.simulated / wall if wall > 0 else float("nan")
        return {"simulated_s": self.simulated, "wall_s": wall, "sim_s_per_wall_s": rate}


def format_summary(df: Any, *, rank_by: str = "max_rms_error_deg", n: int = 3) -> str:
    """Closing summary: counts, best and worst ``n`` runs by ``rank_by``, failures by cause."""
    if rank_by not in df.columns:
        raise SweepError(f"cannot rank by {rank_by!r}: not a column of the table")
    ok = df[df["status"] == "ok"]
    failed = df[df["status"] != "ok"]
    lines = [f"{len(df)} runs: {len(ok)} ok, {len(failed)} failed"]
    if df.attrs.get("simulated_s"):  # set by run_sweep for the runs it executed
        lines.append(
            f"throughput: {df.attrs['simulated_s']:.4g} simulated s in {df.attrs['wall_s']:.3g} s "
            f"of wall time, {df.attrs['sim_s_per_wall_s']:.4g} simulated s per wall s "
            "(all workers together)"
        )
    paths = dict(df.attrs.get("paths") or {})
    if paths:
        n_batched = paths.pop(BATCHED, 0)
        alone = "; ".join(f"{why}: {k}" for why, k in sorted(paths.items(), key=lambda x: -x[1]))
        lines.append(
            f"batched kernel: {n_batched} of {n_batched + sum(paths.values())} runs"
            + (f"; through simulate one at a time: {alone}" if alone else "")
        )
    params = [c for c in df.columns if "." in c and ":" not in c]
    if len(ok):
        ranked = ok.sort_values([rank_by, "run_index"])
        for title, part in (("best", ranked.head(n)), ("worst", ranked.tail(n)[::-1])):
            lines.append(f"{title} by {rank_by}:")
            for _, r in part.iterrows():
                values = ", ".join(f"{c}={r[c]}" for c in params)
                case = f" [{r['case']}]" if r["case"] else ""
                lines.append(f"  #{r['run_index']}{case} {rank_by}={r[rank_by]:.4g}  {values}")
    if len(failed):
        lines.append("failures by cause:")
        for cause, group in failed.groupby("error_type", sort=True):
            example = str(group["error"].iloc[0])
            example = example if len(example) <= 140 else example[:137] + "..."
            lines.append(
                f"  {cause}: {len(group)} (e.g. run #{group['run_index'].iloc[0]}: {example})"
            )
    return "\n".join(lines)
