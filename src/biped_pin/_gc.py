"""Python's cyclic garbage collector in a one-shot command (``biped-pin simulate``).

Measured on ``biped-pin simulate --out DIR`` (2-core VM, shared): the collector took about
0.6 s of the run's 3.8 s CPU (importing numba, pinocchio, scipy and matplotlib creates
hundreds of thousands of long-lived objects, and every 700 allocations the youngest
generation is scanned, every few thousand the older ones), and the last collection when the
interpreter exits another 0.2-0.5 s of wall time, which nothing needs: the process ends.

:func:`for_command` raises the youngest generation's threshold from 700 to 100 000
allocations (memory stays bounded: cyclic garbage is still collected, in larger batches);
:func:`before_exit` moves every object to the permanent generation (``gc.freeze``), so the
collection at exit has nothing to scan; :func:`end_process` then ends the process once the exit
handlers have run and the output is flushed, without the interpreter's teardown (freeing the
objects of a thousand modules one by one: 20-50 ms of wall time after ``biped-pin simulate``,
measured). Only the program calls them (``biped-pin``, ``python -m biped_pin.cli``), never a
library call or a test calling ``main([...])``.
"""

from __future__ import annotations

import atexit
import gc
import os
import sys
import threading

__all__ = ["YOUNG_THRESHOLD", "before_exit", "end_process", "for_command"]

YOUNG_THRESHOLD = 100_000
"""Allocations between two collections of the youngest generation (Python's default: 700)."""


def for_command() -> None:
    """Collect the youngest generation every :data:`YOUNG_THRESHOLD` allocations."""
    _, middle, old = gc.get_threshold()
    gc.set_threshold(YOUNG_THRESHOLD, middle, old)


def before_exit() -> None:
    """Leave every live object out of the collection at interpreter exit."""
    gc.freeze()


def end_process(code: int) -> None:
    """End the process with exit status ``code`` as the interpreter would, minus its teardown:
    standard streams flushed, the exit handlers (``atexit``: multiprocessing's, logging's)
    run, streams flushed again, then ``os._exit``. Returns (the interpreter then exits as
    usual) when another thread runs (it would be killed instead of joined) or a stream cannot
    be flushed (a closed pipe: Python reports it as usual)."""
    if threading.active_count() != 1:
        return
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        return
    atexit._run_exitfuncs()
    try:
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        code = code or 1
    os._exit(code)
