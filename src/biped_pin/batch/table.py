"""The results table of a sweep: Parquet chunks written atomically, a journal, resume.

Layout of a sweep folder::

    DIR/sweep.json                  spec digest, name, run count, columns (written first)
    DIR/table/part-000000.parquet   row chunks, each written atomically (tmp file + rename)
    DIR/journal.jsonl               rows finished since the last chunk, one JSON line each,
                                    fsync'd per run (per batched chunk: its rows finish
                                    together); survives a killed process; folded into a chunk
                                    on the next flush, resume or load
    DIR/trajectories/<key>.npz      decimated trajectories (if the spec asks for them)
    DIR/.lock                       the writer's advisory lock (flock) and its process id

``pandas.read_parquet(DIR / "table")`` reads the chunks; :func:`load_sweep` also reads the
journal, keeps the last row of each run key and sorts by ``run_index``.

One writer at a time: :class:`SweepTable` holds an exclusive ``flock`` on ``DIR/.lock`` for
the whole sweep; a second writer is refused naming the holder's process. The kernel drops
the lock of a process that dies, so a lock file left by a killed sweep is stale and simply
taken over. Every chunk carries the spec digest in its Parquet metadata and every journal
line holds it too: rows of another spec are never mixed into the table, even with
``sweep.json`` deleted. A chunk that cannot be read (damaged on disk) is moved aside to
``.part-N.parquet.damaged`` (ignored by Parquet readers) and its runs run again on resume; a
journal line that is not a row is skipped; both are reported on stderr.
"""

from __future__ import annotations

import fcntl
import io
import json
import os
import sys
import time
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from biped_pin._files import atomic_write_bytes, atomic_write_text, ensure_output_dir
from biped_pin.batch.worker import METRIC_KEYS, ROLE_METRICS
from biped_pin.errors import MissingDependencyError, SweepError
from biped_pin.model.joint_map import ROLES
from biped_pin.outputs.summary import role_column_names

__all__ = ["FORMAT", "SweepTable", "infer_param_type", "load_sweep", "table_columns"]

FORMAT = "biped_pin.sweep/1"
_DIGEST_KEY = b"biped_pin.spec_digest"
_JOURNAL_DIGEST = "_spec_digest"
_FIXED: tuple[tuple[str, str], ...] = (
    ("run_index", "int"),
    ("key", "str"),
    ("case", "str"),
    ("status", "str"),
    ("error_type", "str"),
    ("error", "str"),
    ("wall_time", "float"),
    ("config", "str"),
)
_METRIC_TYPES = {
    "model_name": "str",
    "kernel": "str",
    "nq": "int",
    "samples": "int",
    "saturation_count": "int",
    "lyapunov_nonincreasing": "bool",
    "lyapunov_certified": "bool",
}


def _pa() -> Any:
    try:
        import pyarrow as pa
        import pyarrow.parquet
    except ImportError as exc:
        raise MissingDependencyError("pyarrow", "batch") from exc
    return pa


def infer_param_type(values: Iterable[Any]) -> str:
    """Column type of a parameter: bool, int, float, str, or json (lists and tables)."""
    vals = list(values)
    if all(isinstance(v, bool) for v in vals):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
        return "int"
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
        return "float"
    if all(isinstance(v, str) for v in vals):
        return "str"
    return "json"


def table_columns(param_types: Mapping[str, str]) -> list[tuple[str, str]]:
    """Every column of the table with its type, in order: fixed, parameters, metrics."""
    cols = list(_FIXED)
    cols += list(param_types.items())
    cols += [(k, _METRIC_TYPES.get(k, "float")) for k in METRIC_KEYS]
    for m in ROLE_METRICS:
        kind = "int" if m == "saturated_samples" else "float"
        cols += [(f"{m}:{role}", kind) for role in ROLES]
    # the summary's headline: per steady cycle (mean, sd, max over cycles), transitions apart
    cols += [(name, "float") for name in role_column_names(ROLES)]
    return cols


def _schema(columns: list[tuple[str, str]]) -> Any:
    pa = _pa()
    types = {
        "int": pa.int64(),
        "float": pa.float64(),
        "str": pa.string(),
        "json": pa.string(),
        "bool": pa.bool_(),
    }
    return pa.schema([(name, types[kind]) for name, kind in columns])


class SweepTable:
    """Appends rows to a sweep folder: journal per row, an atomic Parquet chunk per batch."""

    def __init__(
        self,
        out: str | Path,
        meta: Mapping[str, Any],
        *,
        resume: bool = False,
        chunk_rows: int = 64,
        flush_seconds: float = 30.0,
    ) -> None:
        self.out = ensure_output_dir(out)
        self.meta = dict(meta)
        self.columns: list[tuple[str, str]] = [(c[0], c[1]) for c in meta["columns"]]
        self.schema = _schema(self.columns)
        self.chunk_rows, self.flush_seconds = chunk_rows, flush_seconds
        self._buffer: list[dict[str, Any]] = []
        self._last_flush = time.monotonic()
        self._lock = _lock(self.out)
        try:
            self._open(resume)
        except BaseException:
            self._unlock()
            raise

    def _open(self, resume: bool) -> None:
        digest = str(self.meta["spec_digest"])
        _check_target(self.out, self.meta, resume)
        (self.out / "table").mkdir(exist_ok=True)
        _set_aside_damaged(self.out / "table")
        _check_chunk_digests(self.out, digest, resume)
        atomic_write_text(self.out / "sweep.json", json.dumps(self.meta, indent=1))
        names = [p.name for p in (self.out / "table").glob("*part-*.parquet*")]
        self._seq = 1 + max((int(n.split("-")[1].split(".")[0]) for n in names), default=-1)
        journal = _read_journal(self.out / "journal.jsonl", digest, self.schema)
        pending = self._unflushed(journal)
        if pending:
            self._buffer = pending
            self.flush()
        elif _size(self.out / "journal.jsonl"):  # its rows are in a chunk (or no rows)
            atomic_write_text(self.out / "journal.jsonl", "")

    def _unflushed(self, journal: list[dict[str, Any]]) -> list[dict[str, Any]]:
        """Journal rows not already in a chunk (a crash between chunk and journal reset leaves
        the chunk's rows in the journal too; a re-run of a key is a different row and stays)."""
        if not journal:
            return []
        pa = _pa()
        canon = pa.Table.from_pylist(journal, schema=self.schema).to_pylist()
        stored = set()
        for chunk in self._chunks():
            for row in pa.parquet.read_table(chunk).to_pylist():
                stored.add(json.dumps(row, sort_keys=True, default=str))
        return [r for r in canon if json.dumps(r, sort_keys=True, default=str) not in stored]

    def _chunks(self) -> list[Path]:
        return sorted((self.out / "table").glob("part-*.parquet"))

    def existing(self) -> list[dict[str, Any]]:
        """Rows already in the folder (key, status, error_type of each)."""
        digest = str(self.meta["spec_digest"])
        return [
            {k: row.get(k) for k in ("key", "status", "error_type")}
            for row in _read_rows(self.out, digest, self.schema, ("key", "status", "error_type"))
        ]

    def add(self, row: Mapping[str, Any], trajectory: Mapping[str, Any] | None = None) -> None:
        """Record one finished run (trajectory first, then the journal line)."""
        self.add_many([row], [trajectory])

    def add_many(
        self, rows: Sequence[Mapping[str, Any]], trajectories: Sequence[Mapping[str, Any] | None]
    ) -> None:
        """Record runs that finished together (a batched chunk): their trajectories first,
        then their journal lines in one write and one fsync."""
        lines = []
        for row, trajectory in zip(rows, trajectories, strict=True):
            if trajectory is not None:
                import numpy as np

                buf = io.BytesIO()
                np.savez_compressed(buf, **trajectory)
                folder = self.out / "trajectories"
                folder.mkdir(exist_ok=True)
                atomic_write_bytes(folder / f"{row['key']}.npz", buf.getvalue())
            clean = {name: row.get(name) for name, _ in self.columns}
            lines.append(json.dumps({**clean, _JOURNAL_DIGEST: self.meta["spec_digest"]}) + "\n")
            self._buffer.append(clean)
        with open(self.out / "journal.jsonl", "a", encoding="utf-8") as fh:
            fh.write("".join(lines))
            fh.flush()
            os.fsync(fh.fileno())
        due = time.monotonic() - self._last_flush > self.flush_seconds
        if len(self._buffer) >= self.chunk_rows or due:
            self.flush()

    def flush(self) -> None:
        """Write the buffered rows as one Parquet chunk, then empty the journal."""
        self._last_flush = time.monotonic()
        if not self._buffer:
            return
        pa = _pa()
        schema = self.schema.with_metadata({_DIGEST_KEY: str(self.meta["spec_digest"]).encode()})
        table = pa.Table.from_pylist(self._buffer, schema=schema)
        sink = pa.BufferOutputStream()
        pa.parquet.write_table(table, sink)
        name = f"part-{self._seq:06d}.parquet"
        atomic_write_bytes(self.out / "table" / name, sink.getvalue().to_pybytes())
        self._seq += 1
        self._buffer = []
        atomic_write_text(self.out / "journal.jsonl", "")

    def close(self) -> None:
        try:
            self.flush()
        finally:
            self._unlock()

    def _unlock(self) -> None:
        fh, self._lock = self._lock, None
        if fh is not None:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)
            fh.close()


def _size(path: Path) -> int:
    return path.stat().st_size if path.is_file() else 0


def _lock(out: Path) -> Any:
    """Take the folder's exclusive advisory lock (SweepError if another process holds it)."""
    fh = open(out / ".lock", "a+", encoding="utf-8")  # noqa: SIM115 (held until close)
    try:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        holder = fh.read().strip() or "?"
        fh.close()
        raise SweepError(
            f"sweep folder {str(out)!r} is in use by another writer (process {holder}); "
            "two writers would mix their rows: wait for it to finish, or choose another --out"
        ) from None
    fh.seek(0)
    fh.truncate()
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh


def _chunk_digest(path: Path) -> str | None:
    meta = _pa().parquet.read_schema(path).metadata or {}
    value = meta.get(_DIGEST_KEY)
    return None if value is None else value.decode()


def _set_aside_damaged(table_dir: Path) -> None:
    """Move chunks that cannot be read out of the table (reported on stderr)."""
    pa = _pa()
    for chunk in sorted(table_dir.glob("part-*.parquet")):
        try:
            rows = pa.parquet.read_table(chunk).num_rows
        except (pa.ArrowException, OSError) as exc:
            aside = chunk.with_name(f".{chunk.name}.damaged")
            os.replace(chunk, aside)
            print(
                f"note: chunk {chunk.name} of {str(table_dir.parent)!r} is unreadable "
                f"({' '.join(str(exc).split())[:120]}); moved to {aside.name}, its runs run "
                "again",
                file=sys.stderr,
            )
        else:
            del rows


def _check_chunk_digests(out: Path, digest: str, resume: bool) -> None:
    """Refuse a table holding chunks of another spec (or any chunk, unless resuming)."""
    for chunk in sorted((out / "table").glob("part-*.parquet")):
        found = _chunk_digest(chunk)
        if found is not None and found != digest:
            raise SweepError(
                f"{str(out / 'table')!r} holds rows of another sweep spec ({chunk.name}: "
                f"spec digest {found!r}, this spec {digest!r}); choose another --out"
            )
        if not resume:
            raise SweepError(
                f"output folder {str(out)!r} already holds rows of this sweep ({chunk.name}); "
                "pass --resume (resume=True) to continue it, or choose another --out"
            )


def _check_target(out: Path, meta: Mapping[str, Any], resume: bool) -> None:
    path = out / "sweep.json"
    if not path.is_file():
        return
    try:
        old = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise SweepError(f"{str(path)!r} is unreadable ({exc}); choose another --out") from exc
    if not resume:
        raise SweepError(
            f"output folder {str(out)!r} already holds sweep {old.get('name')!r}; "
            "pass --resume (resume=True) to continue it, or choose another --out"
        )
    if old.get("format") != FORMAT or old.get("spec_digest") != meta["spec_digest"]:
        differs = [k for k in meta.get("spec", {}) if old.get("spec", {}).get(k) != meta["spec"][k]]
        raise SweepError(
            f"cannot resume: {str(out)!r} holds sweep {old.get('name')!r} with spec digest "
            f"{old.get('spec_digest')!r}, this spec has digest {meta['spec_digest']!r} "
            f"(differs in: {', '.join(differs) or 'format'}); use the original spec or "
            "another --out"
        )


def _read_journal(path: Path, digest: str, schema: Any) -> list[dict[str, Any]]:
    """The journal's rows of spec ``digest``; other lines are skipped (a line torn by a
    killed process silently: that run re-runs; anything else is reported on stderr)."""
    if not path.is_file():
        return []
    pa = _pa()
    rows, bad = [], []
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    for number, line in enumerate(lines, 1):
        try:
            row = json.loads(line)
            if not isinstance(row, dict) or not isinstance(row.get("key"), str):
                raise ValueError("not a row")
            if row.pop(_JOURNAL_DIGEST, digest) != digest:
                raise ValueError("a row of another spec")
            pa.Table.from_pylist([row], schema=schema)
        except (ValueError, TypeError, pa.ArrowException) as exc:
            if number < len(lines) or not isinstance(exc, json.JSONDecodeError):
                bad.append(f"line {number} ({' '.join(str(exc).split())[:60]})")
            continue
        rows.append(row)
    if bad:
        print(
            f"note: {len(bad)} journal lines of {str(path)!r} are not rows of this sweep and "
            f"were skipped (their runs run again): {'; '.join(bad[:5])}",
            file=sys.stderr,
        )
    return rows


def _read_rows(
    out: Path, digest: str, schema: Any, columns: tuple[str, ...] | None = None
) -> list[dict[str, Any]]:
    pa = _pa()
    rows: list[dict[str, Any]] = []
    names = None if columns is None else list(columns)
    for chunk in sorted((out / "table").glob("part-*.parquet")):
        if _chunk_digest(chunk) not in (None, digest):
            continue
        rows += pa.parquet.read_table(chunk, columns=names).to_pylist()
    rows += _read_journal(out / "journal.jsonl", digest, schema)
    return rows


def load_sweep(out: str | Path) -> Any:
    """The table of a sweep folder as a pandas DataFrame: one row per run, by ``run_index``."""
    out = Path(out)
    meta_path = out / "sweep.json"
    if not meta_path.is_file():
        raise SweepError(f"{str(out)!r} holds no sweep (no sweep.json); run biped-pin sweep first")
    meta = json.loads(meta_path.read_text(encoding="utf-8"))
    schema = _schema([(c[0], c[1]) for c in meta["columns"]])
    latest: dict[str, dict[str, Any]] = {}
    for row in _read_rows(out, str(meta["spec_digest"]), schema):
        latest[row["key"]] = row
    pa = _pa()
    try:
        import pandas as pd
    except ImportError as exc:
        raise MissingDependencyError("pandas", "batch") from exc
    rows = sorted(latest.values(), key=lambda r: r["run_index"])
    table = pa.Table.from_pylist(rows, schema=schema)
    nullable = {pa.int64(): pd.Int64Dtype(), pa.bool_(): pd.BooleanDtype()}
    return table.to_pandas(types_mapper=nullable.get).reset_index(drop=True)
