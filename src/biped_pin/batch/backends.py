"""Where runs execute: in-process, a local process pool, or Dask's distributed scheduler.

Every backend runs :func:`biped_pin.batch.grouped.execute_chunk` on a
:class:`~biped_pin.batch.grouped.RunChunk` (one run through ``simulate``, or a group on the
batched kernel) and hands back its :class:`RunOutcome` s; the driver keeps at most
``capacity`` chunks in flight (memory stays
bounded whatever the sweep size). A worker process that dies raises :class:`WorkerLost` for
the runs it held: the driver resubmits them (the pool is rebuilt) or, after
``max_attempts``, records them as failed. On Dask the scheduler itself reschedules the runs
of a dead worker; a run that kills ``distributed.scheduler.allowed-failures`` workers comes
back as ``KilledWorker`` and is recorded as failed.

Pool workers never outlive the driver: each asks the kernel for SIGKILL when its parent dies
(``prctl(PR_SET_PDEATHSIG)`` on Linux; a watchdog thread polling the parent elsewhere), so a
killed ``biped-pin sweep`` leaves no process behind. More workers than cores are refused
unless ``oversubscribe`` (each worker holds its own model and Pinocchio, about 230 MB, and
on a loaded machine they only compete).
"""

from __future__ import annotations

import ctypes
import logging
import multiprocessing
import os
import re
import signal
import sys
import threading
import time
from collections.abc import Iterable
from concurrent.futures import FIRST_COMPLETED, CancelledError, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any

from biped_pin.batch.grouped import RunChunk, execute_chunk
from biped_pin.batch.worker import RunOutcome
from biped_pin.errors import MissingDependencyError, SweepError, WorkerLost

__all__ = [
    "BACKENDS",
    "DaskBackend",
    "PoolBackend",
    "SerialBackend",
    "WorkerLost",
    "check_scheduler",
    "check_workers",
    "make_backend",
]

BACKENDS: tuple[str, ...] = ("serial", "process", "dask-local", "dask")


class SerialBackend:
    """Runs each chunk in this process when submitted."""

    name = "serial"
    capacity = 1

    def submit(self, chunk: RunChunk) -> Future[list[RunOutcome]]:
        fut: Future[list[RunOutcome]] = Future()
        fut.set_result(execute_chunk(chunk))
        return fut

    def wait(self, handles: Iterable[Any]) -> list[Any]:
        return list(handles)

    def outcome(self, handle: Any) -> list[RunOutcome]:
        return handle.result()

    def close(self) -> None:
        pass


_PR_SET_PDEATHSIG = 1  # <linux/prctl.h>


def _worker_init(parent: int) -> None:
    """Pool worker start: ignore Ctrl-C (the driver handles it and stops the pool) and die
    with the driver."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(_PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    else:  # pragma: no cover (no parent-death signal outside Linux)
        threading.Thread(target=_watch_parent, args=(parent,), daemon=True).start()
    if os.getppid() != parent:  # the driver died before the signal was armed
        os._exit(1)


def _watch_parent(parent: int) -> None:  # pragma: no cover
    while os.getppid() == parent:
        time.sleep(0.5)
    os._exit(1)


def check_workers(workers: int | None, *, oversubscribe: bool = False) -> None:
    """Refuse (SweepError) a worker count < 1, or above the cores unless ``oversubscribe``."""
    if workers is None:
        return
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise SweepError(f"workers = {workers!r} must be an integer >= 1")
    cores = os.cpu_count() or 1
    if workers > cores and not oversubscribe:
        raise SweepError(
            f"workers = {workers} is more than the {cores} cores of this machine: each worker "
            "holds its own model (about 230 MB) and they would only compete; use "
            f"--workers {cores} or fewer, or pass --oversubscribe"
        )


_ADDRESS = re.compile(r"^(?:(?:tcp|tls|ws|wss|ucx|inproc)://)?[\w.\-\[\]:]+:\d{1,5}$")


def check_scheduler(address: str) -> None:
    """Refuse (SweepError) an address that is not ``[PROTOCOL://]HOST:PORT``."""
    if not isinstance(address, str) or not _ADDRESS.match(address):
        raise SweepError(
            f"scheduler address {address!r} is not of the form tcp://HOST:PORT (e.g. "
            "tcp://127.0.0.1:8786); give the address the Dask scheduler prints"
        )


class PoolBackend:
    """A local process pool (``spawn`` processes: Pinocchio is never forked)."""

    name = "process"

    def __init__(self, workers: int | None = None) -> None:
        self.workers = workers or os.cpu_count() or 1
        self.capacity = 2 * self.workers
        self._pool: ProcessPoolExecutor | None = None
        self._generation = 0
        self._born: dict[Future[list[RunOutcome]], int] = {}

    def _executor(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(
                max_workers=self.workers,
                mp_context=multiprocessing.get_context("spawn"),
                initializer=_worker_init,
                initargs=(os.getpid(),),
            )
        return self._pool

    def submit(self, chunk: RunChunk) -> Future[list[RunOutcome]]:
        try:
            fut = self._executor().submit(execute_chunk, chunk)
        except BrokenProcessPool:
            self._restart(self._generation)
            fut = self._executor().submit(execute_chunk, chunk)
        self._born[fut] = self._generation
        return fut

    def wait(self, handles: Iterable[Any]) -> list[Any]:
        done, _ = wait(list(handles), return_when=FIRST_COMPLETED)
        return list(done)

    def outcome(self, handle: Any) -> list[RunOutcome]:
        generation = self._born.pop(handle, self._generation)
        try:
            return handle.result()
        except (BrokenProcessPool, CancelledError) as exc:
            self._restart(generation)
            raise WorkerLost(f"a pool process died: {exc or type(exc).__name__}") from exc

    def _restart(self, generation: int) -> None:
        """Drop the pool the lost future came from (not a newer one), once."""
        if self._pool is not None and generation == self._generation:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = None
            self._generation += 1

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


def _quiet_on_ctrl_c(start: Any) -> Any:
    """``start`` with SIGINT ignored while it spawns processes: they inherit the ignored
    signal (Python keeps an ignored SIGINT at startup), so Ctrl-C in a terminal, which
    signals the whole process group, reaches only the driver; it stops the cluster and
    prints one line, instead of every Dask worker printing its own traceback."""

    def wrapped(*args: Any, **kwargs: Any) -> Any:
        if threading.current_thread() is not threading.main_thread():
            return start(*args, **kwargs)
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
        try:
            return start(*args, **kwargs)
        finally:
            signal.signal(signal.SIGINT, previous)

    return wrapped


_LOCAL_LOG_LEVEL = logging.CRITICAL
"""Level of Dask's own log lines (scheduler, nannies, workers) of a local cluster. Every
outcome a sweep needs reaches the driver without them: a run's error as its failed row, a
lost worker as ``KilledWorker``, a bug as the exception re-raised here. What Dask logs at ERROR
is its own comm events, which it handles itself: a worker's heartbeat that meets a closed
comm ("Failed to communicate with scheduler during heartbeat", with a traceback) when the
scheduler drops a worker that is still busy while the cluster closes, which a loaded host
makes likely; printed, it turned the one line of an interrupted sweep into many."""


class DaskBackend:
    """Dask distributed: a ``LocalCluster`` on 127.0.0.1, or an existing scheduler."""

    def __init__(
        self,
        scheduler: str | None = None,
        *,
        workers: int | None = None,
        timeout: float = 5.0,
    ) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as exc:
            raise MissingDependencyError("distributed", "batch") from exc
        self.name = "dask" if scheduler else "dask-local"
        self._cluster = None
        if scheduler is None:
            self._cluster = _quiet_on_ctrl_c(LocalCluster)(
                n_workers=workers or os.cpu_count() or 1,
                threads_per_worker=1,
                processes=True,
                host="127.0.0.1",
                dashboard_address="127.0.0.1:0",  # loopback, any free port: no clash warning
                silence_logs=_LOCAL_LOG_LEVEL,
            )
            address = self._cluster.scheduler_address
        else:
            address = scheduler
        try:
            self.client = Client(address, timeout=f"{timeout}s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            self.close()
            raise SweepError(
                f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({exc}); "
                "check the address (tcp://HOST:PORT) and that the scheduler is running"
            ) from exc
        n = len(self.client.scheduler_info().get("workers", {})) or (workers or 1)
        self.capacity = 2 * n
        self._interrupted = False
        self._sigint: Any = None
        if threading.current_thread() is threading.main_thread():
            self._sigint = signal.signal(signal.SIGINT, self._defer_interrupt)

    def _defer_interrupt(self, signum: int, frame: Any) -> None:
        """Ctrl-C is noted and raised in :meth:`wait`, never inside Dask's own calls (a
        KeyboardInterrupt there makes distributed log tracebacks from its event loop)."""
        self._interrupted = True

    def submit(self, chunk: RunChunk) -> Any:
        first = chunk.tasks[0]
        key = f"biped-run-{first.index}-{first.key}-{len(chunk.tasks)}"
        return self.client.submit(execute_chunk, chunk, key=key, pure=False, retries=0)

    def wait(self, handles: Iterable[Any]) -> list[Any]:
        from distributed import wait as dwait

        futures = list(handles)
        while True:
            if self._interrupted:
                raise KeyboardInterrupt
            try:
                with self.client.as_current():
                    done, _ = dwait(futures, timeout=0.2, return_when="FIRST_COMPLETED")
            except TimeoutError:
                continue
            if done:
                return list(done)

    def outcome(self, handle: Any) -> list[RunOutcome]:
        from distributed import KilledWorker

        try:
            return handle.result()
        except KilledWorker as exc:
            raise WorkerLost(f"KilledWorker: {exc}") from exc
        finally:
            handle.release()

    def close(self) -> None:
        client, cluster = self.__dict__.pop("client", None), self._cluster
        self._cluster = None
        previous, self.__dict__["_sigint"] = self.__dict__.get("_sigint"), None
        if previous is not None:
            signal.signal(signal.SIGINT, previous)
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()


def make_backend(
    backend: str | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    timeout: float = 5.0,
    oversubscribe: bool = False,
) -> SerialBackend | PoolBackend | DaskBackend:
    """The backend by name (``None``: dask if a scheduler is given, else a process pool);
    ``timeout`` [s] to reach a scheduler; more ``workers`` than cores need ``oversubscribe``."""
    if backend is None:
        backend = "dask" if scheduler else ("serial" if workers == 1 else "process")
    if backend not in BACKENDS:
        raise SweepError(f"backend {backend!r} is unknown; choose one of {list(BACKENDS)}")
    check_workers(workers, oversubscribe=oversubscribe)
    if isinstance(timeout, bool) or not isinstance(timeout, int | float) or not timeout > 0:
        raise SweepError(f"timeout = {timeout!r} must be a number of seconds > 0")
    if scheduler is not None:
        check_scheduler(scheduler)
    if backend == "serial":
        return SerialBackend()
    if backend == "process":
        return PoolBackend(workers)
    if backend == "dask" and not scheduler:
        raise SweepError("backend 'dask' needs a scheduler address (--scheduler tcp://HOST:PORT)")
    if backend == "dask-local" and scheduler:
        raise SweepError("give either --dask-local or --scheduler, not both")
    return DaskBackend(scheduler if backend == "dask" else None, workers=workers, timeout=timeout)
