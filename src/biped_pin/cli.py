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


def _number_list(text: str) -> list[float]:
    """Comma-separated numbers."""
    try:
        return [float(x) for x in text.split(",") if x.strip()]
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a comma list of numbers") from exc


def _period(text: str) -> float | str:
    """A gait period [s], or ``file`` (the gait file's measured cycle)."""
    if text == "file":
        return text
    try:
        return float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number [s] or 'file'") from exc


def _format_list(text: str) -> list[str]:
    """Comma-separated export formats, each one of ``choices.EXPORT_FORMATS``."""
    names = [x.strip().lower() for x in text.split(",") if x.strip()]
    bad = [n for n in names if n not in choices.EXPORT_FORMATS]
    if bad or not names:
        raise argparse.ArgumentTypeError(
            f"{text!r}: choose from {','.join(choices.EXPORT_FORMATS)} (comma list)"
        )
    return names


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
    from biped_pin.run import build_model, run_config, start_output_workers, write_outputs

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
            "torque_limit": args.torque_limit,
            "speed_limit": args.speed_limit,
        },
        gait={
            "cycles": args.cycles,
            "period": args.period,
            "source": args.source,
            "file": None
            if args.gait_file is None
            else str(check_path(args.gait_file, "gait file").absolute()),
            "file_mode": args.gait_mode,
            "heel_strikes": args.heel_strikes,
        },
        output={"formats": args.format},
        controller={
            "kind": args.controller,
            "kp": args.kp,
            "kv": args.kv,
            "bandwidth": args.bandwidth,
            "damping": args.damping,
            "feedforward": args.feedforward,
        },
        simulation={"dt": args.dt, "integrator": args.integrator, "kernel": args.kernel},
        environment=_environment_overrides(args),
    )
    model = build_model(config)
    if not args.no_report:  # the report shows the meshes: a missing one before integrating
        check_meshes(model.urdf_xml, source=model.source, package_dirs=model.package_dirs)
    start_output_workers(model, figures=not args.no_figures, report=not args.no_report)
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
    if "gait_file" in result.info.extra:
        from biped_pin.gait.trial import describe_gait_file

        print(describe_gait_file(result.info.extra["gait_file"]))
    written = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    print(f"wrote {len(written)} files to {out}: {', '.join(written)}")
    return 0


_ENVIRONMENT_FLAGS = (
    "pelvis",
    "contact",
    "belt_speed",
    "support",
    "support_stiffness",
    "passive",
    "passive_scale",
    "friction_viscous",
    "friction_coulomb",
    "spasticity_gain",
    "spasticity_threshold",
    "spasticity_joints",
)


def _environment_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The ``[environment]`` keys given on the command line (None: not given)."""
    return {key: getattr(args, key) for key in _ENVIRONMENT_FLAGS}


def _roles(text: str) -> list[str]:
    """A comma list of roles (``right_ankle,left_ankle``)."""
    return [x.strip() for x in text.split(",") if x.strip()]


def _environment_args(p: argparse.ArgumentParser) -> None:
    env = p.add_argument_group("environment (docs/configuration.md, [environment])")
    env.add_argument("--pelvis", choices=choices.PELVIS_MODES, help="pelvis mode (fixed)")
    env.add_argument(
        "--contact",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="foot-ground contact (default: on with a free pelvis)",
    )
    env.add_argument(
        "--belt-speed", type=float, help="belt speed [m/s] (default: stride / period; 0: stopped)"
    )
    env.add_argument("--support", type=float, help="body-weight support, fraction of weight")
    env.add_argument(
        "--support-stiffness", type=float, help="support spring [N/m] (0: constant force)"
    )
    env.add_argument(
        "--passive", action="store_true", default=None, help="passive joint moments (Riener 1999)"
    )
    env.add_argument("--passive-scale", type=float, help="passive moments x healthy mean (1)")
    env.add_argument("--friction-viscous", type=float, help="joint friction [N m s/rad]")
    env.add_argument("--friction-coulomb", type=float, help="joint Coulomb friction [N m]")
    env.add_argument("--spasticity-gain", type=float, help="stretch reflex gain [N m s/rad]")
    env.add_argument("--spasticity-threshold", type=float, help="stretch reflex onset [rad/s]")
    env.add_argument(
        "--spasticity-joints", type=_roles, help="spastic roles, comma list (default: all)"
    )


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


def build_parser(*, plugins: bool = True) -> argparse.ArgumentParser:
    """The argument parser of ``biped-pin`` with every subcommand (``plugins=False``: only
    the commands defined here, without importing the packages that add the others)."""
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
    sim.add_argument(
        "--feedforward",
        choices=choices.FEEDFORWARDS,
        help="none, or stance: add -J^T F of the ground reaction (contact runs)",
    )
    sim.add_argument("--mass", type=float, help="subject body mass [kg] (shipped biped: 75)")
    sim.add_argument("--height", type=float, help="subject height [m] (shipped biped: 1.75)")
    sim.add_argument("--gear-ratio", type=float, help="actuator gear ratio N [-]")
    sim.add_argument("--rotor-inertia", type=float, help="actuator rotor inertia J [kg m^2]")
    sim.add_argument("--efficiency", type=float, help="actuator gear efficiency (0, 1]")
    sim.add_argument(
        "--torque-limit", type=float, help="motor-side torque limit [N m] (reported, not enforced)"
    )
    sim.add_argument(
        "--speed-limit", type=float, help="motor-side speed limit [rad/s] (reported, not enforced)"
    )
    sim.add_argument("--cycles", type=int, help="gait cycles")
    sim.add_argument(
        "--period",
        type=_period,
        help="gait period [s]; 'file': a time-based --gait-file's measured cycle",
    )
    sim.add_argument("--source", help=f"gait data: {', '.join(choices.gait_sources())}")
    sim.add_argument(
        "--gait-file",
        help="a user's gait: joint angles as CSV or OpenSim .mot/.sto (docs/gait.md), "
        "instead of --source",
    )
    sim.add_argument(
        "--gait-mode",
        help=f"{' | '.join(choices.GAIT_FILE_MODES)}: the gait file's (mean) cycle repeated "
        "(default), or the file followed in time",
    )
    sim.add_argument(
        "--heel-strikes",
        type=_number_list,
        help="right heel strikes [s] cutting the gait file into cycles, comma list",
    )
    sim.add_argument("--dt", type=float, help="step [s] (default 1 ms, 0.5 ms with contact)")
    sim.add_argument("--integrator", choices=choices.INTEGRATORS)
    sim.add_argument("--kernel", choices=choices.KERNELS)
    sim.add_argument(
        "--format",
        type=_format_list,
        help=f"files besides results.npz, comma list of {','.join(choices.EXPORT_FORMATS)} "
        "(default: npz only)",
    )
    _environment_args(sim)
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
        ()
        if not plugins
        else (
            "biped_pin.viz.commands",
            "biped_pin.batch.commands",
            "biped_pin.inverse.commands",
            "biped_pin.app.commands",
        )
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
            return _main(argv)
        finally:
            _gc.before_exit()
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
