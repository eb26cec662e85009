"""Independent output tasks (figures, the animation scene) run in forked worker processes.

Rendering a figure or building the meshcat scene is pure Python and holds the GIL, so threads
do not help; forked processes do, and inherit every imported module and the inputs without
pickling; a process with other Python threads (the app's server) renders serially. A task
is ``(function, args)``. (Workers forked before the simulation, importing
matplotlib and meshcat while it runs, were measured: on two cores they only move the same
CPU time around, and both import everything.) Forking is used on Linux with at least two
usable CPUs; elsewhere (macOS and Windows have no safe fork) the tasks run one after another
in this process, with the same results.
"""

from __future__ import annotations

import multiprocessing
import os
import sys
import threading
from collections.abc import Callable, Sequence
from typing import Any

__all__ = ["Task", "forking", "run_tasks", "share", "shared", "usable_cpus"]

Task = tuple[Callable[..., Any], tuple[Any, ...]]
_TASKS: Sequence[Task] = ()  # read by the processes run_tasks forks
_SHARED: dict[str, Any] = {}  # the object share() gave, inherited by processes forked later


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


def _call(task: Task) -> tuple[bool, Any]:
    try:
        fn, args = task
        return True, fn(*args)
    except BaseException:  # noqa: BLE001 - re-run in the parent, which raises it unchanged
        return False, None


def _run(k: int) -> tuple[bool, Any]:
    return _call(_TASKS[k])


def run_tasks(tasks: Sequence[Task], *, parallel: bool = True) -> list[Any]:
    """The results of ``tasks`` (``fn(*args)`` each), in order: longest first is best.

    With ``parallel``, in processes forked now (where :func:`forking`). A task that fails in
    a worker is run again here, so its exception surfaces as if there were no workers;
    results must be picklable (bytes, text).
    """
    global _TASKS
    if parallel and forking(len(tasks)):
        sys.stdout.flush()
        sys.stderr.flush()
        _TASKS = tasks
        try:
            with multiprocessing.get_context("fork").Pool(min(len(tasks), usable_cpus())) as pool:
                done = pool.map(_run, range(len(tasks)), chunksize=1)
        finally:
            _TASKS = ()
    else:
        return [fn(*args) for fn, args in tasks]
    return [value if ok else fn(*args) for (ok, value), (fn, args) in zip(done, tasks, strict=True)]
