"""``biped-pin animate`` and ``biped-pin report``: visualise saved results.

``biped-pin animate RESULTS.npz -o FILE.html`` writes the standalone animation;
``biped-pin report RESULTS_DIR -o FILE.html`` the self-contained run report, and
``biped-pin report RUN_A RUN_B ... -o compare.html`` a page comparing the runs. They rebuild the
model from the URDF text and joint map the results file stores and check its fingerprint; a
model path read from the file is never loaded (``--urdf``/``--joint-map``/``--robot`` name the
model of an older file that does not store it). Heavy modules are imported inside
the handlers only; errors are :class:`~biped_pin.errors.BipedError` (one line, exit 2).
"""

from __future__ import annotations

import argparse
from typing import Any

__all__ = ["register"]


def _fps(text: str) -> float:
    try:
        value = float(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of frames per second") from exc
    if not 1.0 <= value <= 240.0:
        raise argparse.ArgumentTypeError(f"--fps {text}: give 1..240 frames per second")
    return value


def _given_model(args: argparse.Namespace) -> Any:
    """The model the user names on the command line, or None (rebuilt from the file)."""
    if args.urdf is None and args.joint_map is None and args.robot is None:
        return None
    from biped_pin.config import load_config
    from biped_pin.run import build_model

    config = load_config(None).with_overrides(
        model={"urdf": args.urdf, "joint_map": args.joint_map, "robot": args.robot}
    )
    return build_model(config)


def _cmd_animate(args: argparse.Namespace) -> int:
    from biped_pin.viz.animation import (
        AnimationOptions,
        build_scene_html,
        check_writable,
        write_text,
    )
    from biped_pin.viz.results import find_results_file, load_result_with_model

    check_writable(args.output)
    result, model = load_result_with_model(find_results_file(args.results), _given_model(args))
    options = AnimationOptions(fps=args.fps, ghost=not args.no_ghost, traces=not args.no_traces)
    page, info = build_scene_html(result, model, options)
    path = write_text(args.output, page)
    print(f"wrote {path} ({info.describe()})")
    return 0


def _run_name(source: Any, taken: set[str]) -> str:
    """A run's name in a comparison: its folder's name (the file's stem if two share one)."""
    name = source.parent.name or source.stem
    if name in taken:
        name = f"{name}/{source.stem}"
    k, base = 2, name
    while name in taken:
        name, k = f"{base} ({k})", k + 1
    taken.add(name)
    return name


def _cmd_compare(args: argparse.Namespace) -> int:
    from biped_pin.errors import ConfigError
    from biped_pin.viz.compare import write_compare
    from biped_pin.viz.results import find_results_file, load_result_with_model

    if args.figures_dir is not None or args.no_animation:
        raise ConfigError("--figures-dir and --no-animation apply to the report of one run; "
                          "a comparison has no animation and writes no figure files")  # fmt: skip
    sources = [find_results_file(r) for r in args.results]  # all checked before any work
    given, taken = _given_model(args), set[str]()
    runs = []
    for source in sources:
        result, model = load_result_with_model(source, given)
        runs.append((_run_name(source, taken), result, model))
    path = write_compare(runs, args.output)
    print(f"wrote {path} ({len(runs)} runs: {', '.join(n for n, _, _ in runs)})")
    return 0


def _cmd_report(args: argparse.Namespace) -> int:
    from biped_pin.viz.animation import check_writable
    from biped_pin.viz.report import write_report
    from biped_pin.viz.results import find_results_file, load_result_with_model

    check_writable(args.output)
    if len(args.results) > 1:
        return _cmd_compare(args)
    source = find_results_file(args.results[0])
    result, model = load_result_with_model(source, _given_model(args))
    path = write_report(
        result,
        args.output,
        animation=not args.no_animation,
        fps=args.fps,
        model=model,
        figures_dir=args.figures_dir,
    )
    print(f"wrote {path}")
    return 0


def _model_options(p: argparse.ArgumentParser) -> None:
    what = "for a results file that does not store its model"
    p.add_argument("--urdf", help=f"the run's robot description (.urdf or .xacro), {what}")
    p.add_argument("--joint-map", help=f"the run's joint map TOML, {what}")
    p.add_argument("--robot", help=f"the run's shipped robot, {what}")


def register(subparsers: Any) -> None:
    """Add the ``animate`` and ``report`` subcommands to ``biped-pin``'s subparsers."""
    anim = subparsers.add_parser(
        "animate", help="standalone HTML animation of a results file (no server needed)"
    )
    anim.add_argument("results", help="results file (results.npz) or a run folder")
    anim.add_argument("-o", "--output", required=True, help="HTML file to write")
    anim.add_argument("--fps", type=_fps, default=30.0, help="frames per second (default 30)")
    anim.add_argument("--no-ghost", action="store_true", help="hide the desired-pose ghost")
    anim.add_argument("--no-traces", action="store_true", help="hide the foot traces")
    _model_options(anim)
    anim.set_defaults(func=_cmd_animate)

    rep = subparsers.add_parser(
        "report",
        help="self-contained HTML run report (animation, interactive plots, Fig. 8, summary); "
        "with several runs, one page comparing them",
    )
    rep.add_argument(
        "results",
        nargs="+",
        help="run folder (with results.npz) or a results file; several: a comparison page",
    )
    rep.add_argument("-o", "--output", required=True, help="HTML file to write")
    rep.add_argument("--fps", type=_fps, default=30.0, help="animation frames per second")
    rep.add_argument("--no-animation", action="store_true", help="leave the animation out")
    rep.add_argument("--figures-dir", help="also write Fig. 8 (PNG, SVG) to this folder")
    _model_options(rep)
    rep.set_defaults(func=_cmd_report)
