"""``biped-pin simulate``: track the gait with the paper's controller and write the outputs.

The options override the run TOML (``--config``, :func:`biped_pin.config.load_config`); the
run is :func:`biped_pin.run.run_config`, its files :func:`biped_pin.run.write_outputs`.
Heavy modules are imported inside the handler only; errors are
:class:`~biped_pin.errors.BipedError` (one line, exit 2, :func:`biped_pin.cli.main`).
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from biped_pin import choices
from biped_pin._cli_args import model_args, model_overrides

__all__ = ["register"]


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


def register(subparsers: Any) -> None:
    """Add ``simulate`` to the ``biped-pin`` subcommands."""
    sim = subparsers.add_parser("simulate", help="track the gait with the paper's controller")
    sim.add_argument("--config", help="run TOML (see docs/configuration.md)")
    model_args(sim)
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
        help="none; stance: add -J^T F of the ground reaction (contact runs); stance+inertial: "
        "also the swing leg's inertial feedforward",
    )
    sim.add_argument(
        "--stance-lag",
        type=float,
        help="[s] the stance feedforward builds up as a first-order lag (0: at once)",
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
        model=model_overrides(args),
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
            "stance_lag": args.stance_lag,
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
    summary = result.summary()  # once: the files, the report and the console
    paths = write_outputs(
        result,
        out,
        config=config,
        figures=not args.no_figures,
        report=not args.no_report,
        model=model,
        summary=summary,
    )
    record_outputs(out, paths)
    print(summary.to_text())
    if "gait_file" in result.info.extra:
        from biped_pin.gait.trial import describe_gait_file

        print(describe_gait_file(result.info.extra["gait_file"]))
    written = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    print(f"wrote {len(written)} files to {out}: {', '.join(written)}")
    return 0


_ENVIRONMENT_FLAGS = (
    "pelvis",
    "reference",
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
    "belt_preset",
    "pre_strike",
    "belt_blend",
    "double_support",
    "lead_in",
    "transition_lift",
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
        "--reference",
        choices=choices.ENVIRONMENT_REFERENCES,
        help="gait angles as tabulated, or adapted so the stance foot rides the belt (normative)",
    )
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
    belt = "belt reference (--reference belt): "
    env.add_argument(
        "--belt-preset", choices=choices.BELT_PRESETS, help=belt + "named options (none)"
    )
    env.add_argument("--pre-strike", type=float, help=belt + "stance law before heel strike")
    env.add_argument("--belt-blend", type=float, help=belt + "swing fades [cycle] (0.1)")
    env.add_argument("--double-support", type=float, help=belt + "share of the gap lifted (0)")
    env.add_argument("--lead-in", type=float, help=belt + "the lift's fade-in [cycle] (0.2)")
    env.add_argument(
        "--transition-lift", type=float, help=belt + "share lifted in the rest transitions (1)"
    )
