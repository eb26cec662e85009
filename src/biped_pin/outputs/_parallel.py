"""Independent output tasks (figures, the animation scene) run in forked worker processes.

Rendering a figure or building the meshcat scene is pure Python and holds the GIL, so threads
do not help; forked processes do, and inherit every imported module and the inputs without
pickling; a process with other Python threads (the app's server) renders serially. A task
is ``(function, args)``. Forking is used on Linux with at least two usable CPUs; elsewhere
(macOS and Windows have no safe fork) the tasks run one after another in this process, with
the same results.

Two ways to fork:

* :func:`start_tasks` alone forks a pool of workers when the tasks are given, after importing
  what the tasks need here once (``preload``: matplotlib, meshcat).
* :func:`start_workers` first, before a long computation (``biped-pin simulate`` calls it
  before simulating): it forks one *host* process now that imports matplotlib and meshcat
  while this process simulates on the other core, then waits. The next :func:`start_tasks`
  sends it the tasks (pickled: a result pickles in a few ms); the host forks one helper (which
  inherits its imports) and the two take the tasks one by one from a shared queue. The
  imports (about 0.6 s of CPU) thus leave the critical path and are paid once, not once per
  worker. Between its imports and the tasks it does the ``idle`` work it was given, one piece
  at a time while no task has come (the figures' empty axes: :mod:`biped_pin.outputs.blanks`).
  One batch of tasks per :func:`start_workers`; with ``costs`` the longest tasks go first.
"""

from __future__ import annotations

import contextlib
import gc
import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass, replace
from multiprocessing.connection import Connection
from typing import Any

__all__ = [
    "Pending",
    "Task",
    "forking",
    "run_tasks",
    "share",
    "shared",
    "start_tasks",
    "start_workers",
    "stop_workers",
    "usable_cpus",
]

Task = tuple[Callable[..., Any], tuple[Any, ...]]
Outcome = tuple[bool, Any]  # (the task ran, its value)
_TASKS: Sequence[Task] = ()  # read by the processes a pool forks
_SHARED: dict[str, Any] = {}  # the object share() gave, inherited by processes forked later
_HOST: tuple[Any, Connection] | None = None  # (process, connection) of start_workers


def share(key: str, obj: Any) -> None:
    """Make ``obj`` (e.g. a model, which does not pickle) what :func:`shared` returns for
    ``key`` here and in processes forked from now on; one object at a time."""
    _SHARED.clear()
    _SHARED[key] = obj


def shared(key: str, make: Callable[[], Any]) -> Any:
    """The object :func:`share` gave for ``key``, else ``make()`` (once per process: a worker
    forked before it was shared builds its own)."""
    if key not in _SHARED:
        share(key, make())
    return _SHARED[key]


def usable_cpus() -> int:
    """CPUs this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def forking(n_tasks: int = 2) -> bool:
    """Whether ``n_tasks`` tasks would run in forked workers here: on Linux, with two or more
    usable CPUs, and only from a process with no other Python thread (a fork copies the locks
    other threads hold, e.g. in a web app's server, and a child could wait on them forever)."""
    return (
        sys.platform.startswith("linux")
        and min(n_tasks, usable_cpus()) >= 2
        and threading.active_count() == 1
    )


@contextlib.contextmanager
def _frozen() -> Iterator[None]:
    """Fork inside: this process's objects frozen (``gc.freeze``) while it forks, so that a
    child's collections do not scan them (nor write to their pages, which copying-on-write
    then copies: the gc module's advice for fork without exec); unfrozen here after."""
    sys.stdout.flush()
    sys.stderr.flush()
    gc.freeze()
    try:
        yield
    finally:
        gc.unfreeze()


def _call(task: Task) -> Outcome:
    try:
        fn, args = task
        return True, fn(*args)
    except BaseException:  # noqa: BLE001 - re-run in the parent, which raises it unchanged
        return False, None


def _run(k: int) -> Outcome:
    return _call(_TASKS[k])


# -- the host forked early ---------------------------------------------------------------------


def _take(queue: int, tasks: Sequence[Task]) -> list[tuple[int, Outcome]]:
    """Run the tasks whose indices this process reads from the ``queue`` pipe (one byte each:
    a pipe read is atomic, so every task is run by exactly one reader)."""
    done = []
    while index := os.read(queue, 1):
        done.append((index[0], _call(tasks[index[0]])))
    return done


def _serve(tasks: Sequence[Task]) -> list[Outcome]:
    """Run ``tasks`` here and in one helper forked from here, sharing a queue of indices."""
    outcomes: list[Outcome] = [(False, None)] * len(tasks)  # a lost task is re-run upstream
    queue, fill = os.pipe()
    os.write(fill, bytes(range(len(tasks))))
    os.close(fill)
    results, sender = multiprocessing.Pipe(duplex=False)
    split = len(tasks) > 1 and usable_cpus() >= 2
    if split:
        gc.freeze()  # as _frozen, for good: this process ends after the tasks
    pid = os.fork() if split else -1
    if pid == 0:  # the helper
        code = 1
        try:
            results.close()
            sender.send(_take(queue, tasks))
            code = 0
        finally:
            os._exit(code)  # never run the host's exit handlers twice
    sender.close()
    mine = _take(queue, tasks)
    os.close(queue)
    theirs: list[tuple[int, Outcome]] = []
    if pid > 0:
        with contextlib.suppress(EOFError, OSError):  # the helper died: re-run upstream
            theirs = results.recv()
        os.waitpid(pid, 0)
    for k, outcome in mine + theirs:
        outcomes[k] = outcome
    return outcomes


def _host(
    conn: Connection,
    other_end: Connection,
    preload: Sequence[Callable[[], Any]],
    idle: Sequence[Callable[[], Any]] = (),
) -> None:
    other_end.close()  # so that this end sees end of file when the parent goes
    for load in preload:
        try:
            load()
        except Exception:  # noqa: BLE001 - the tasks then fail here and run upstream
            idle = ()
            break
    for work in idle:  # while nothing has come: work that makes the tasks shorter
        if conn.poll(0):
            break
        try:
            work()
        except Exception:  # noqa: BLE001 - only a head start: the tasks do without it
            break
    _serve_after(conn)


def _serve_after(conn: Connection) -> None:
    """Wait for the batch of tasks, run it (:func:`_serve`) and send the outcomes back."""
    try:
        tasks = conn.recv()
    except (EOFError, OSError):  # the parent went away or gave nothing to do
        return
    conn.send(_serve(tasks))


def start_workers(
    preload: Sequence[Callable[[], Any]] = (), idle: Sequence[Callable[[], Any]] = ()
) -> bool:
    """Fork the host process now (see the module docstring), which calls each of
    ``preload`` (imports) while this process goes on, then each of ``idle`` (work that
    shortens the tasks, e.g. empty figures built ahead) until the tasks come; whether it was
    forked (Linux, two or more CPUs, no other thread). The next :func:`start_tasks` uses
    it."""
    global _HOST
    stop_workers()
    if not forking(2) or len(preload) > 255:
        return False
    ours, theirs = multiprocessing.Pipe()
    process = multiprocessing.get_context("fork").Process(
        target=_host,
        args=(theirs, ours, tuple(preload), tuple(idle)),
        daemon=True,
        name="biped_pin-outputs",
    )
    with _frozen():
        process.start()
    theirs.close()
    _HOST = (process, ours)
    return True


def stop_workers() -> None:
    """End the host of :func:`start_workers` if it is still waiting for tasks."""
    global _HOST
    if _HOST is not None:
        process, conn = _HOST
        _HOST = None
        conn.close()  # the host sees end of file and returns
        process.join(timeout=5)
        if process.is_alive():
            process.terminate()
            process.join()


# -- one batch of tasks ----------------------------------------------------------------------


@dataclass(frozen=True)
class Pending:
    """Tasks being run; :meth:`results` waits for them (a task that failed in a worker is run
    again here, so its exception surfaces as if there were no workers). ``order``: the
    position in the caller's list of each of ``tasks`` (None: the same order)."""

    tasks: Sequence[Task]
    collect: Callable[[], list[Outcome]] | None = None  # None: run here in results()
    order: Sequence[int] | None = None

    def results(self) -> list[Any]:
        """The task results, in the caller's order."""
        if self.collect is None:
            values = [fn(*args) for fn, args in self.tasks]
        else:
            pairs = zip(self.collect(), self.tasks, strict=True)
            values = [value if ok else fn(*args) for (ok, value), (fn, args) in pairs]
        if self.order is None:
            return values
        ordered: list[Any] = [None] * len(values)
        for k, value in zip(self.order, values, strict=True):
            ordered[k] = value
        return ordered


def _to_host(tasks: Sequence[Task]) -> Pending | None:
    """Send ``tasks`` to the waiting host (None: no host, or the tasks do not pickle)."""
    global _HOST
    if _HOST is None or len(tasks) > 255 or not forking(len(tasks)):
        return None
    process, conn = _HOST
    _HOST = None  # one batch per host
    try:
        conn.send(list(tasks))  # pickles first: nothing is written if that fails
    except Exception:  # noqa: BLE001 - a task argument that does not pickle: fork a pool
        conn.close()
        process.join()
        return None

    def collect() -> list[Outcome]:
        try:
            done: list[Outcome] = conn.recv()
        except (EOFError, OSError):  # the host died: run everything here
            done = [(False, None)] * len(tasks)
        conn.close()
        process.join()
        return done

    return Pending(tasks, collect)


def start_tasks(
    tasks: Sequence[Task],
    *,
    parallel: bool = True,
    preload: Sequence[Callable[[], Any]] = (),
    costs: Sequence[float] | None = None,
) -> Pending:
    """Start ``tasks`` (``fn(*args)`` each) and return at once.

    With ``parallel``: on the host of :func:`start_workers` if one waits, else in processes
    forked now (where :func:`forking`), after calling each of ``preload`` here (importing
    matplotlib once for every worker instead of once in each: measured 0.37 s of CPU a
    worker); else they run in :meth:`Pending.results`. Results must be picklable (bytes,
    text). ``costs``: each task's expected time (any unit): the workers take the longest
    first, so that the last to finish ends soonest (the longest-processing-time rule); the
    results keep the order of ``tasks``."""
    global _TASKS
    if not (parallel and tasks):
        return Pending(tasks)
    order: list[int] | None = None
    if costs is not None:
        order = sorted(range(len(tasks)), key=lambda k: -costs[k])  # stable for equal costs
        tasks = [tasks[k] for k in order]
    pending = _to_host(tasks)
    if pending is not None:
        return replace(pending, order=order)
    if not forking(len(tasks)):
        return Pending(tasks, order=order)
    for load in preload:
        load()
    _TASKS = tasks
    with _frozen():
        pool = multiprocessing.get_context("fork").Pool(min(len(tasks), usable_cpus()))
    mapped = pool.map_async(_run, range(len(tasks)), chunksize=1)

    def collect() -> list[Outcome]:
        global _TASKS
        try:
            return list(mapped.get())
        finally:
            pool.close()
            pool.join()
            _TASKS = ()

    return Pending(tasks, collect, order)


def run_tasks(
    tasks: Sequence[Task],
    *,
    parallel: bool = True,
    preload: Sequence[Callable[[], Any]] = (),
) -> list[Any]:
    """The results of ``tasks``, in order: :func:`start_tasks`, then wait."""
    return start_tasks(tasks, parallel=parallel, preload=preload).results()
