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

from biped_pin import choices
from biped_pin.errors import BipedError

__all__ = ["MAX_CHECK_SAMPLES", "build_parser", "main"]


class _Parser(argparse.ArgumentParser):
    """A usage error is one line on stderr (exit code 2), like every other bad input."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message}; see '{self.prog} --help'\n")


def _floats(text: str) -> float | list[float]:
    """A gain option: one number, or comma-separated numbers (one per joint)."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number or a comma list") from exc
    return values[0] if len(values) == 1 else values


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


def _model_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--urdf", help="robot description (.urdf or .xacro); default: shipped biped")
    p.add_argument("--joint-map", help="joint map TOML for a third-party URDF")
    p.add_argument("--robot", help=f"a shipped robot: {', '.join(choices.robots())}")


def _cmd_simulate(args: argparse.Namespace) -> int:
    from biped_pin._files import check_path, prepare_output_dir, record_outputs
    from biped_pin.config import load_config
    from biped_pin.errors import DivergenceError
    from biped_pin.model.robot_files import check_meshes
    from biped_pin.run import build_model, run_config, write_outputs

    if args.config is not None:
        check_path(args.config, "config file")
    out = prepare_output_dir(args.out, overwrite=args.overwrite)
    config = load_config(args.config).with_overrides(
        model={"urdf": args.urdf, "joint_map": args.joint_map, "robot": args.robot},
        subject={"mass": args.mass, "height": args.height},
        actuator={
            "gear_ratio": args.gear_ratio,
            "rotor_inertia": args.rotor_inertia,
            "efficiency": args.efficiency,
        },
        gait={"cycles": args.cycles, "period": args.period, "source": args.source},
        controller={
            "kind": args.controller,
            "kp": args.kp,
            "kv": args.kv,
            "bandwidth": args.bandwidth,
            "damping": args.damping,
        },
        simulation={"dt": args.dt, "integrator": args.integrator, "kernel": args.kernel},
    )
    model = build_model(config)
    if not args.no_report:  # the report shows the meshes: a missing one before integrating
        check_meshes(model.urdf_xml, source=model.source, package_dirs=model.package_dirs)
    try:
        result = run_config(config, model=model, progress=not args.quiet)
    except DivergenceError as exc:
        if exc.partial is not None:
            record_outputs(out, write_outputs(exc.partial, out, config=config, figures=False))
            print(f"partial result written to {out / 'results.npz'}", file=sys.stderr)
        raise
    paths = write_outputs(
        result,
        out,
        config=config,
        figures=not args.no_figures,
        report=not args.no_report,
        model=model,
    )
    record_outputs(out, paths)
    print(result.summary().to_text())
    written = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    print(f"wrote {len(written)} files to {out}: {', '.join(written)}")
    return 0


def _cmd_gait(args: argparse.Namespace) -> int:
    from biped_pin.config import load_config
    from biped_pin.gait.outputs import write_gait_outputs
    from biped_pin.run import build_model

    config = load_config(None).with_overrides(
        model={"urdf": args.urdf, "joint_map": args.joint_map, "robot": args.robot}
    )
    outputs = write_gait_outputs(
        args.out,
        model=build_model(config),
        source=args.source,
        period=args.period,
        cycles=args.cycles,
    )
    print(outputs)
    return 0


def _cmd_check(args: argparse.Namespace) -> int:
    from biped_pin.config import load_config
    from biped_pin.dynamics.verify import verify_model
    from biped_pin.run import build_model

    config = load_config(None).with_overrides(
        model={"urdf": args.urdf, "joint_map": args.joint_map, "robot": args.robot},
        subject={"mass": args.mass, "height": args.height},
    )
    report = verify_model(build_model(config), samples=args.samples, seed=args.seed)
    print(report.to_text())
    return 0 if report.passed else 1


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``biped-pin`` with every subcommand."""
    parser = _Parser(prog="biped-pin", description=__doc__)
    parser.add_argument("--debug", action="store_true", help="show tracebacks on errors")
    sub = parser.add_subparsers(dest="command", required=True)

    sim = sub.add_parser("simulate", help="track the gait with the paper's controller")
    sim.add_argument("--config", help="run TOML (see docs/configuration.md)")
    _model_args(sim)
    sim.add_argument("--controller", choices=choices.CONTROLLERS)
    sim.add_argument("--kp", type=_floats, help="Kp [N m/rad]: number or comma list")
    sim.add_argument("--kv", type=_floats, help="Kv [N m s/rad]: number or comma list")
    sim.add_argument(
        "--bandwidth", type=float, help="closed-loop w [rad/s] of the default gains (50)"
    )
    sim.add_argument("--damping", type=float, help="damping ratio of the default gains (1)")
    sim.add_argument("--mass", type=float, help="subject body mass [kg] (shipped biped: 75)")
    sim.add_argument("--height", type=float, help="subject height [m] (shipped biped: 1.75)")
    sim.add_argument("--gear-ratio", type=float, help="actuator gear ratio N [-]")
    sim.add_argument("--rotor-inertia", type=float, help="actuator rotor inertia J [kg m^2]")
    sim.add_argument("--efficiency", type=float, help="actuator gear efficiency (0, 1]")
    sim.add_argument("--cycles", type=int, help="gait cycles")
    sim.add_argument("--period", type=float, help="gait period [s]")
    sim.add_argument("--source", help=f"gait data: {', '.join(choices.gait_sources())}")
    sim.add_argument("--dt", type=float, help="step [s]")
    sim.add_argument("--integrator", choices=choices.INTEGRATORS)
    sim.add_argument("--kernel", choices=choices.KERNELS)
    sim.add_argument("--out", default="results", help="output folder (default: results)")
    sim.add_argument(
        "--overwrite",
        action="store_true",
        help="reuse a non-empty --out: the previous run's files are replaced or removed",
    )
    sim.add_argument("--no-figures", action="store_true", help="skip the figures")
    sim.add_argument("--no-report", action="store_true", help="skip report.html")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(func=_cmd_simulate)

    gait = sub.add_parser("gait", help="write the gait reference (CSV) and its plot")
    _model_args(gait)
    gait.add_argument("--source", default=choices.gait_sources()[0],
                      help=f"gait data: {', '.join(choices.gait_sources())}")  # fmt: skip
    gait.add_argument("--period", type=float, default=1.1, help="gait period [s]")
    gait.add_argument("--cycles", type=int, default=1)
    gait.add_argument("--out", required=True, help="output folder")
    gait.set_defaults(func=_cmd_gait)

    check = sub.add_parser("check", help="verify a model: properties 1-7, closed form")
    _model_args(check)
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

    for module in (
        "biped_pin.viz.commands",
        "biped_pin.batch.commands",
        "biped_pin.inverse.commands",
        "biped_pin.app.commands",
    ):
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


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the console script; returns the exit code."""
    parser = build_parser()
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
