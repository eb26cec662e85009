"""The model options every core command takes (``--urdf``, ``--joint-map``, ``--robot``)."""

from __future__ import annotations

import argparse

from biped_pin import choices

__all__ = ["model_args"]


def model_args(p: argparse.ArgumentParser) -> None:
    """Add ``--urdf``, ``--joint-map`` and ``--robot`` to ``p``."""
    p.add_argument("--urdf", help="robot description (.urdf or .xacro); default: shipped biped")
    p.add_argument("--joint-map", help="joint map TOML for a third-party URDF")
    p.add_argument("--robot", help=f"a shipped robot: {', '.join(choices.robots())}")
