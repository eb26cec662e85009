"""``biped-pin check``: verify a model (the paper's properties 1-7, the closed form); a failed
check exits 1."""

from __future__ import annotations

import argparse
from typing import Any

from biped_pin._cli_args import model_args, model_overrides

__all__ = ["MAX_CHECK_SAMPLES", "register"]

MAX_CHECK_SAMPLES = 100_000
"""Upper bound of ``check --samples``: each random state costs about 4 ms (measured: 50 take
1.7 s with start-up, 500 take 3.7 s); 1e5 states is about 7 minutes, more only grows memory."""


def _bounded_int(low: int, high: int) -> Any:
    """An argparse type: an integer in [low, high]."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer") from exc
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} is outside [{low}, {high}]")
        return value

    return parse


def register(subparsers: Any) -> None:
    """Add ``check`` to the ``biped-pin`` subcommands."""
    check = subparsers.add_parser("check", help="verify a model: properties 1-7, closed form")
    model_args(check)
    check.add_argument("--mass", type=float, help="subject body mass [kg] (shipped biped)")
    check.add_argument("--height", type=float, help="subject height [m] (shipped biped)")
    check.add_argument(
        "--samples",
        type=_bounded_int(1, MAX_CHECK_SAMPLES),
        default=50,
        help=f"random states (1..{MAX_CHECK_SAMPLES})",
    )
    check.add_argument(
        "--seed", type=_bounded_int(0, 2**32 - 1), default=0, help="random seed (0..2**32-1)"
    )
    check.set_defaults(func=_cmd_check)


def _cmd_check(args: argparse.Namespace) -> int:
    from biped_pin.config import load_config
    from biped_pin.dynamics.verify import verify_model
    from biped_pin.run import build_model

    config = load_config(None).with_overrides(
        model=model_overrides(args),
        subject={"mass": args.mass, "height": args.height},
    )
    report = verify_model(build_model(config), samples=args.samples, seed=args.seed)
    print(report.to_text())
    return 0 if report.passed else 1
