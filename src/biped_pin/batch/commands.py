"""``biped-pin sweep SPEC.toml --out DIR``: the batch runner's command line."""

from __future__ import annotations

import argparse
import math
import sys
import time
from typing import Any

__all__ = ["register"]


def _positive_seconds(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from exc
    if not math.isfinite(value) or value <= 0.0:
        raise argparse.ArgumentTypeError(f"timeout = {text} must be a number of seconds > 0")
    return value


def register(subparsers: Any) -> None:
    """Add the ``sweep`` subcommand to ``biped-pin``'s subparsers."""
    p = subparsers.add_parser(
        "sweep",
        help="run a sweep (gains, parameters, gaits, robots) into a Parquet table",
        description="Run every run of a sweep spec; rows land in DIR/table as runs finish.",
    )
    p.add_argument("spec", help="sweep spec TOML (see docs/batch.md)")
    p.add_argument("--out", required=True, help="sweep folder (table, journal, trajectories)")
    where = p.add_mutually_exclusive_group()
    where.add_argument(
        "--workers", type=int, help="local processes (default: all cores; 1: in this process)"
    )
    where.add_argument("--dask-local", action="store_true", help="a Dask LocalCluster on 127.0.0.1")
    where.add_argument("--scheduler", help="an existing Dask scheduler, tcp://HOST:PORT")
    p.add_argument("--dask-workers", type=int, help="workers of --dask-local (default: cores)")
    p.add_argument(
        "--timeout", type=_positive_seconds, default=5.0, help="seconds to reach --scheduler"
    )
    p.add_argument(
        "--oversubscribe",
        action="store_true",
        help="allow more --workers/--dask-workers than this machine's cores",
    )
    p.add_argument(
        "--yes", action="store_true", help="run a spec of more than 10000 runs without asking"
    )
    p.add_argument("--resume", action="store_true", help="skip runs already in DIR's table")
    p.add_argument(
        "--retry-failed", action="store_true", help="with --resume: re-run failed runs too"
    )
    p.add_argument("--rank-by", default="max_rms_error_deg", help="column ranking best/worst")
    p.add_argument("--dry-run", action="store_true", help="validate and count the runs only")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--one-at-a-time",
        action="store_true",
        help="every run through simulate (default: runs differing only in gains batched)",
    )
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from biped_pin._files import check_path
    from biped_pin.batch.backends import check_scheduler, check_workers
    from biped_pin.batch.spec import CONFIRM_RUNS, MAX_RUNS, load_spec
    from biped_pin.batch.sweep import check_runs, format_summary, run_sweep
    from biped_pin.batch.table import table_columns
    from biped_pin.errors import SweepError

    check_path(args.spec, "sweep spec")
    check_path(args.out, "sweep folder")
    if args.scheduler is not None:
        check_scheduler(args.scheduler)
    check_workers(args.workers or args.dask_workers, oversubscribe=args.oversubscribe)
    spec = load_spec(args.spec, max_runs=MAX_RUNS if args.yes else CONFIRM_RUNS)
    known = {name for name, _ in table_columns(dict.fromkeys(spec.runs[0].params, "str"))}
    if args.rank_by not in known:
        raise SweepError(f"--rank-by {args.rank_by!r} is not a column of the table")
    if args.dry_run:
        check_runs(spec)
        print(f"sweep {spec.name!r}: {len(spec.runs)} runs, spec digest {spec.digest()}")
        return 0
    if args.dask_local:
        backend, workers = "dask-local", args.dask_workers
    elif args.scheduler:
        backend, workers = "dask", None
    else:
        backend, workers = None, args.workers
    start = time.perf_counter()
    df = run_sweep(
        spec,
        args.out,
        backend=backend,
        workers=workers,
        scheduler=args.scheduler,
        resume=args.resume,
        retry_failed=args.retry_failed,
        progress=not args.quiet,
        timeout=args.timeout,
        oversubscribe=args.oversubscribe,
        batched=not args.one_at_a_time,
    )
    print(format_summary(df, rank_by=args.rank_by))
    print(f"table: {args.out}/table ({len(df)} rows), {time.perf_counter() - start:.1f} s")
    failed = int((df["status"] != "ok").sum())
    if failed:
        print(f"{failed} runs failed (see error_type/error columns)", file=sys.stderr)
    return 0
