"""``biped-pin inverse``: inverse dynamics of a gait-lab trial (motion + force plates)."""

from __future__ import annotations

import argparse
from importlib.resources import files
from pathlib import Path
from typing import Any

__all__ = ["EXAMPLE_FILES", "STANCE_NEEDS_FORCES", "example_paths", "register"]

EXAMPLE_FILES = ("subject01_walk1_ik.mot", "subject01_walk1_grf.mot", "subject01_walk1_grf.xml")
"""The shipped example (OpenSim Gait2354 subject01_walk1, 72.6 kg; data/opensim_subject01)."""
EXAMPLE_MASS, EXAMPLE_HEIGHT = 72.6, 1.8

STANCE_NEEDS_FORCES = (
    "stance loads need ground reaction forces: from kinematics alone the moments are those of "
    "legs swinging in the air (the paper's torque table), several times too small at the ankle "
    "in stance. Give measured forces (--grf FORCES.mot --loads LOADS.xml, or a force CSV), or run "
    "the shipped gait-lab example: biped-pin inverse --example --out DIR. A forward simulation "
    "with ground contact is not part of biped_pin yet"
)


def example_paths() -> tuple[Path, Path, Path]:
    """Paths of the shipped example's motion, force and load-mapping files."""
    folder = Path(str(files("biped_pin").joinpath("data", "opensim_subject01")))
    motion, grf, loads = (folder / name for name in EXAMPLE_FILES)
    return motion, grf, loads


def register(subparsers: Any) -> None:
    """Add the ``inverse`` subcommand to ``biped-pin``'s subparsers."""
    p = subparsers.add_parser(
        "inverse",
        help="joint moments and powers from a gait-lab trial (motion + force plates)",
        description=(
            "Inverse dynamics on the biped scaled to the subject, pelvis moving as measured, "
            "ground forces at the centre of pressure. Writes moments, powers, the sizing "
            "table, events and figures."
        ),
    )
    p.add_argument("--motion", help="kinematics: OpenSim IK .mot/.sto or CSV")
    p.add_argument("--grf", help="ground reaction forces: force-plate .mot or CSV")
    p.add_argument("--loads", help="OpenSim ExternalLoads .xml mapping --grf columns to feet")
    p.add_argument("--example", action="store_true", help="the shipped trial (subject01_walk1)")
    p.add_argument("--gait", help="a shipped normative gait (kinematics only): explains why not")
    p.add_argument("--mass", type=float, help="body mass [kg]")
    p.add_argument("--height", type=float, help="body height [m] (default: 1.75; example: 1.8)")
    p.add_argument(
        "--cutoff", type=float, default=6.0, help="coordinate low-pass [Hz] (6; 0: none)"
    )
    p.add_argument("--order", type=int, default=2, help="Butterworth order per pass (2)")
    p.add_argument("--force-cutoff", type=float, help="also low-pass the forces [Hz]")
    p.add_argument("--threshold", type=float, default=20.0, help="stance force threshold [N]")
    p.add_argument("--rate", type=float, help="common sampling rate [Hz] (fastest file's)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--no-figures", action="store_true", help="skip the figures")
    p.set_defaults(func=_cmd_inverse)


def _cmd_inverse(args: argparse.Namespace) -> int:
    from biped_pin.errors import ConfigError
    from biped_pin.inverse.export import write_inverse_outputs
    from biped_pin.inverse.sizing import sizing_table
    from biped_pin.inverse.solve import InverseOptions, inverse_dynamics
    from biped_pin.inverse.trial import GAIT2354_HEIGHT, load_trial
    from biped_pin.model.loader import load_model
    from biped_pin.model.subject import Subject

    if args.gait is not None or (args.motion is not None and args.grf is None and not args.example):
        raise ConfigError(STANCE_NEEDS_FORCES)
    if args.example:
        if args.motion or args.grf or args.loads:
            raise ConfigError("--example runs the shipped trial; drop --motion/--grf/--loads")
        motion, grf, loads = example_paths()
        mass = args.mass if args.mass is not None else EXAMPLE_MASS
        height = args.height if args.height is not None else EXAMPLE_HEIGHT
    else:
        if args.motion is None:
            raise ConfigError("give --motion FILE and --grf FILE (or --example)")
        if args.mass is None:
            raise ConfigError("give the body mass: --mass KG")
        motion, grf, loads = args.motion, args.grf, args.loads
        mass = args.mass
        height = args.height if args.height is not None else Subject().height
    subject = Subject(mass=mass, height=height)
    trial = load_trial(motion, grf, loads, pelvis_scale=subject.height / GAIT2354_HEIGHT)
    biped = load_model(subject=subject, armature=0.0)
    options = InverseOptions(
        cutoff=args.cutoff if args.cutoff != 0 else None,
        order=args.order,
        force_cutoff=args.force_cutoff,
        rate=args.rate,
        force_threshold=args.threshold,
    )
    result = inverse_dynamics(biped, trial, subject=subject, options=options)
    paths = write_inverse_outputs(result, args.out, figures=not args.no_figures)
    print(
        f"subject: {subject.mass:g} kg, {subject.height:g} m"
        + ("" if args.height else " (height not given: default)")
    )
    for line in result.assumptions:
        print(f"  - {line}")
    for side, ev in result.events.items():
        stance = ", ".join(f"{s:.1f} %" for s in ev.stance_percent) or "no complete cycle"
        print(
            f"{side} foot: heel strikes {[round(t, 3) for t in ev.heel_strikes]} s, stance {stance}"
        )
    print(sizing_table(result).to_text())
    res = result.residual
    print(
        f"pelvis residual (RMS): force y {_rms(res[:, 0]):.1f} N, z {_rms(res[:, 1]):.1f} N, "
        f"moment {_rms(res[:, 2]):.1f} N m"
    )
    print(f"wrote {len(paths)} files to {args.out}: {', '.join(sorted(p.name for p in paths))}")
    return 0


def _rms(x: Any) -> float:
    import numpy as np

    return float(np.sqrt(np.mean(np.square(x))))
