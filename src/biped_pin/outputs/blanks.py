"""Empty figures built ahead: a renderer process makes them while it waits for the run.

A figure's axes and their tick objects are the same whatever the data: building them is a
tenth of a time figure's rendering and a third of the frame strip's (eight panels, each with
its own ticks). :func:`make` builds one (``build()``: the figure with its axes, nothing
drawn) and makes the major ticks its axes will need; :func:`take` returns it to the
drawing function, or a new ``build()`` when none was built. The drawing is the same either
way: matplotlib makes the same ticks when it first needs them, each a copy of its axis'
first (``Axis.get_major_ticks``), and draws only as many as there are tick positions.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any

__all__ = ["make", "take"]

_POOL: dict[Hashable, list[Any]] = {}


def make(key: Hashable, build: Callable[[], Any], ticks: tuple[int, int] = (10, 10)) -> None:
    """Build one empty figure for :func:`take` ``(key, ...)``: ``build()`` and ``ticks``
    major ticks on each of its x and y axes (as many as the default run's figures draw; a
    figure that needs more makes the others when it is drawn, as it would anyway)."""
    fig = build()
    for ax in fig.axes:
        ax.xaxis.get_major_ticks(ticks[0])
        ax.yaxis.get_major_ticks(ticks[1])
    _POOL.setdefault(key, []).append(fig)


def take(key: Hashable, build: Callable[[], Any]) -> Any:
    """An empty figure :func:`make` built for ``key`` (each is used once), else ``build()``."""
    figures = _POOL.get(key)
    return figures.pop() if figures else build()
