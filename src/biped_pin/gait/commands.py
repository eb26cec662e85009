"""``biped-pin gait``: write a normative gait reference (CSV) and its plot."""

from __future__ import annotations

import argparse
from typing import Any

from biped_pin import choices
from biped_pin._cli_args import model_args, model_overrides

__all__ = ["register"]


def register(subparsers: Any) -> None:
    """Add ``gait`` to the ``biped-pin`` subcommands."""
    gait = subparsers.add_parser("gait", help="write the gait reference (CSV) and its plot")
    model_args(gait)
    gait.add_argument("--source", default=choices.gait_sources()[0],
                      help=f"gait data: {', '.join(choices.gait_sources())}")  # fmt: skip
    gait.add_argument("--period", type=float, default=1.1, help="gait period [s]")
    gait.add_argument("--cycles", type=int, default=1)
    gait.add_argument("--out", required=True, help="output folder")
    gait.set_defaults(func=_cmd_gait)


def _cmd_gait(args: argparse.Namespace) -> int:
    from biped_pin.config import load_config
    from biped_pin.gait.outputs import write_gait_outputs
    from biped_pin.run import build_model

    config = load_config(None).with_overrides(model=model_overrides(args))
    outputs = write_gait_outputs(
        args.out,
        model=build_model(config),
        source=args.source,
        period=args.period,
        cycles=args.cycles,
    )
    print(outputs)
    return 0
