"""The choice lists the app's drop-downs offer: those of :mod:`biped_pin.choices`, which the
CLI, the config schema and the API checks read too.

:func:`choice_lists` is the app's one door to them.
"""

from __future__ import annotations

__all__ = ["choice_lists"]


def choice_lists() -> dict[str, tuple[str, ...]]:
    """Every list a drop-down shows: ``robot``, ``source`` (gait data), ``file_mode`` (a
    gait file's), ``kind`` (controller), ``feedforward``, ``pelvis``, ``integrator``,
    ``control`` (continuous or zero-order hold) and ``kernel``, keyed like the config keys;
    and ``period``, the words a number box also takes (``"file"``: a time-based gait file's
    measured cycle)."""
    from biped_pin import choices

    return {
        "robot": tuple(choices.robots()),
        "source": tuple(choices.gait_sources()),
        "file_mode": tuple(choices.GAIT_FILE_MODES),
        "kind": tuple(choices.CONTROLLERS),
        "feedforward": tuple(choices.FEEDFORWARDS),
        "pelvis": tuple(choices.PELVIS_MODES),
        "integrator": tuple(choices.INTEGRATORS),
        "control": tuple(choices.CONTROL_MODES),
        "kernel": tuple(choices.KERNELS),
        "period": tuple(choices.PERIOD_WORDS),
    }
