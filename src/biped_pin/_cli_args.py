"""The model options every core command takes (``--urdf``, ``--joint-map``, ``--robot``) and
the ``[model]`` overrides of the run configuration they give."""

from __future__ import annotations

import argparse
from typing import Any

from biped_pin import choices

__all__ = ["model_args", "model_overrides"]


def model_args(p: argparse.ArgumentParser) -> None:
    """Add ``--urdf``, ``--joint-map`` and ``--robot`` to ``p``."""
    p.add_argument("--urdf", help="robot description (.urdf or .xacro); default: shipped biped")
    p.add_argument("--joint-map", help="joint map TOML for a third-party URDF")
    p.add_argument("--robot", help=f"a shipped robot: {', '.join(choices.robots())}")


def model_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The ``[model]`` keys of :meth:`biped_pin.config.RunConfig.with_overrides` given by
    :func:`model_args`' options (None: not given)."""
    return {"urdf": args.urdf, "joint_map": args.joint_map, "robot": args.robot}
