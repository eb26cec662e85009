"""``biped-pin``: the command line (simulate, gait, check, animate, report, sweep).

Bad input ends with one line on stderr and exit code 2 (``--debug`` shows the traceback);
a failed ``check`` exits 1.
"""

from __future__ import annotations

import argparse
import errno
import sys
from collections.abc import Sequence
from typing import Any, NoReturn

from biped_pin.dynamics.commands import MAX_CHECK_SAMPLES
from biped_pin.errors import BipedError

__all__ = ["MAX_CHECK_SAMPLES", "build_parser", "main"]

# each command is a register(subparsers) of its package: the core ones, then the others
_CORE = ("biped_pin.sim.commands", "biped_pin.gait.commands", "biped_pin.dynamics.commands")
_PLUGINS = (
    "biped_pin.viz.commands",
    "biped_pin.batch.commands",
    "biped_pin.inverse.commands",
    "biped_pin.app.commands",
)


class _Parser(argparse.ArgumentParser):
    """A usage error is one line on stderr (exit code 2), like every other bad input."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}; see '{self.prog} --help'\n")


def build_parser(*, plugins: bool = True) -> argparse.ArgumentParser:
    """The argument parser of ``biped-pin`` with every subcommand (``plugins=False``: only
    the core commands, simulate, gait and check, without importing the packages that add
    the others)."""
    parser = _Parser(prog="biped-pin", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)
    for module in _CORE + (_PLUGINS if plugins else ()):
        _register(module, sub)
    return parser


def _register(module: str, sub: Any) -> None:
    import importlib

    try:
        mod = importlib.import_module(module)
    except ModuleNotFoundError as exc:
        if exc.name is not None and module.startswith(exc.name):
            return  # that part of the package is not built (yet)
        raise
    mod.register(sub)


def _parser_for(argv: Sequence[str]) -> argparse.ArgumentParser:
    """The parser without the other packages' commands when ``argv`` names one defined here
    (``simulate`` does not import the sweep, inverse, app and viewer packages: about 1 s of
    CPU, mostly scipy.signal), else the full one (help, errors and the other commands)."""
    command = next((a for a in argv if not a.startswith("-")), None)
    core = build_parser(plugins=False)
    sub = next(a for a in core._actions if isinstance(a, argparse._SubParsersAction))
    return core if command in sub.choices else build_parser()


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    if argv is None:  # the program itself, which exits after this: biped_pin._gc
        from biped_pin import _gc

        _gc.for_command()
        try:
            code = _main(argv)
        finally:
            _gc.before_exit()
        _gc.end_process(code)  # no teardown of the interpreter: the program ends here
        return code
    return _main(argv)


def _main(argv: Sequence[str] | None) -> int:
    parser = _parser_for(sys.argv[1:] if argv is None else argv)
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a usage error (already printed, one line) or --help
        return exc.code if isinstance(exc.code, int) else 2
    try:
        return int(args.func(args))
    except BipedError as exc:
        if args.debug:
            raise
        message = " ".join(str(exc).split())  # one line, whatever the message holds
        print(f"biped-pin {args.command}: error: {message}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"biped-pin {args.command}: interrupted", file=sys.stderr)
        return 130
    except OSError as exc:  # a path the system refuses outright, wherever it was named
        if args.debug or exc.errno != errno.ENAMETOOLONG:
            raise
        name = str(exc.filename or "")
        name = name if len(name) <= 80 else f"{name[:40]}...{name[-30:]}"
        print(
            f"biped-pin {args.command}: error: path {name!r} is too long for the file system "
            "(at most 255 bytes a name); give a shorter path",
            file=sys.stderr,
        )
        return 2


if __name__ == "__main__":
    sys.exit(main())
