"""Python's cyclic garbage collector in a one-shot command (``biped-pin simulate``).

Measured on ``biped-pin simulate --out DIR`` (2-core VM, shared): the collector took about
0.6 s of the run's 3.8 s CPU (importing numba, pinocchio, scipy and matplotlib creates
hundreds of thousands of long-lived objects, and every 700 allocations the youngest
generation is scanned, every few thousand the older ones), and the last collection when the
interpreter exits another 0.2-0.5 s of wall time, which nothing needs: the process ends.

:func:`for_command` raises the youngest generation's threshold from 700 to 100 000
allocations (memory stays bounded: cyclic garbage is still collected, in larger batches);
:func:`before_exit` moves every object to the permanent generation (``gc.freeze``), so the
collection at exit has nothing to scan. Only the program calls them (``biped-pin``, ``python
-m biped_pin.cli``), never a library call or a test calling ``main([...])``.
"""

from __future__ import annotations

import gc

__all__ = ["YOUNG_THRESHOLD", "before_exit", "for_command"]

YOUNG_THRESHOLD = 100_000
"""Allocations between two collections of the youngest generation (Python's default: 700)."""


def for_command() -> None:
    """Collect the youngest generation every :data:`YOUNG_THRESHOLD` allocations."""
    _, middle, old = gc.get_threshold()
    gc.set_threshold(YOUNG_THRESHOLD, middle, old)


def before_exit() -> None:
    """Leave every live object out of the collection at interpreter exit."""
    gc.freeze()
