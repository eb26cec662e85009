"""Robustness, round two (issue 18): no silent overwrite, bounded memory and time, no orphan
processes, one-line errors, results files that are data and carry their model.

``CASES`` is this round's corpus of bad inputs, run like ``tests/test_robustness.py``'s: through
the Python API (the exception class and message fragments) and through ``biped_pin.cli.main``
(exit code 2, exactly one line on stderr at the file-descriptor level, no traceback, the
fragments). ``docs/robustness.md`` lists the same ids under "Round two", checked by
``test_doc_lists_every_round_two_case``. The faults and behaviours that are not one error
(overwrite, locks, recovery, killed drivers, custom models end to end) are test functions
below. Every case failed on the code before this round.
"""

from __future__ import annotations

import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import bad_urdfs as bad
import biped_pin
from bad_urdfs import GOOD
from biped_pin import _files, errors
from biped_pin.config import load_config
from biped_pin.control.laws import PDGravity
from biped_pin.model.robot_files import check_meshes
from biped_pin.model.urdf_check import check_urdf, read_description
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import ARRAY_KEYS, SimulationResult
from test_robustness import Ctx, _free_port, _run_cli

ROOT = Path(__file__).resolve().parents[1]
LONG = "a" * 300  # a file name longer than the 255 bytes Linux allows
E = errors

SWEEP = (
    "[sweep]\nname = '{name}'\n"
    "[base.gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
    "[base.simulation]\ndt = 0.002\nrecord_every = 5\nkernel = 'pinocchio'\n"
    "[axes]\n'controller.kp' = {kp}\n"
)


def _spec(c: Ctx, name: str = "r2", kp: str = "[900.0, 1000.0]", file: str = "s.toml") -> Path:
    return c.write(file, SWEEP.format(name=name, kp=kp))


@dataclass(frozen=True)
class Case:
    """One bad input: API and/or CLI provocation, the exception, message fragments."""

    id: str
    group: str
    how: str
    error: type[BaseException]
    fragments: tuple[str, ...]
    api: Callable[[Ctx], Any] | None = None
    cli: Callable[[Ctx], list[str]] | None = None


def _sim(c: Ctx, *extra: str) -> list[str]:
    return [
        "simulate",
        *extra,
        "--out",
        str(c.tmp / "out"),
        "--quiet",
        "--no-figures",
        "--no-report",
    ]


def _toml(c: Ctx, text: str) -> Path:
    return c.write("run.toml", text)


def _run_toml(text: str) -> tuple[Callable[[Ctx], Any], Callable[[Ctx], list[str]]]:
    def api(c: Ctx) -> Any:
        from biped_pin.run import run_config

        return run_config(load_config(_toml(c, text)))

    return api, lambda c: _sim(c, "--config", str(_toml(c, text)))


def _non_empty(c: Ctx) -> Path:
    out = c.tmp / "out"
    out.mkdir(exist_ok=True)
    (out / "results.npz").write_bytes(b"an earlier run")
    return out


def _backwards(c: Ctx) -> Path:
    r = SimulationResult.from_npz(c.good)
    arrays = {k: getattr(r, k) for k in ARRAY_KEYS}
    t = arrays["t"].copy()
    t[5], t[6] = t[6], t[5]  # two samples swapped: time runs backwards at sample 6
    arrays["t"] = t
    return SimulationResult(**arrays, info=r.info).to_npz(c.tmp / "back.npz")


def _inflating(c: Ctx) -> Path:
    """The valid results file with every member's uncompressed size in the zip's central
    directory raised to 4.29 GB: 68.7 GB declared (16 members), a few kB on disk (a zip
    bomb's directory)."""
    data = bytearray(c.good.read_bytes())
    start = 0
    while (i := data.find(b"PK\x01\x02", start)) >= 0:
        data[i + 24 : i + 28] = (0xFFFFFFF0).to_bytes(4, "little")
        start = i + 4
    return c.write("bomb.npz", bytes(data))


def _other_spec_in_folder(c: Ctx) -> Path:
    from biped_pin.batch import run_sweep

    out = c.tmp / "sweep"
    run_sweep(_spec(c, "first", "[900.0]", "first.toml"), out, backend="serial")
    (out / "sweep.json").unlink()
    return out


def _big_spec(c: Ctx) -> Path:
    """A grid of 200 x 60 = 12000 runs."""
    kp = "[" + ", ".join(f"{900.0 + i:.1f}" for i in range(200)) + "]"
    kv = "[" + ", ".join(f"{40.0 + i:.1f}" for i in range(60)) + "]"
    return c.write("big.toml", SWEEP.format(name="big", kp=kp) + f"'controller.kv' = {kv}\n")


def _urdf(c: Ctx, build: Callable[[], str], name: str = "robot.urdf") -> Path:
    """A bad URDF of ``tests/bad_urdfs.py`` written into the case's folder."""
    return c.write(name, build())


def _folder(c: Ctx) -> Path:
    folder = c.tmp / "robot"
    folder.mkdir(exist_ok=True)
    return folder


RUN_TOML_LONG_URDF = f"[model]\nurdf = '/tmp/{LONG}.urdf'\n"

DL, MB, TB, RD, UI = (
    "Data loss",
    "Memory and time bounds",
    "One-line errors",
    "Results files are data",
    "URDF input",
)
LIMIT = (
    "joint 'right_hip' has limit lower = 2.0944 > upper = -0.5236",
    "swap them (lower <= upper)",
)
MASS = ("link 'right_shank' has mass 1e+308 kg, more than 1e+06 kg (1000 t)", "give its mass in kg")

# fmt: off
CASES: tuple[Case, ...] = (
    Case("out-not-empty", DL, "simulate into a folder holding an earlier run", E.ConfigError,
         ("out' is not empty (1 files: results.npz)", "pass --overwrite"),
         lambda c: _files.prepare_output_dir(_non_empty(c), overwrite=False),
         lambda c: (_non_empty(c), _sim(c))[1]),
    Case("sweep-other-spec-in-folder", DL, "sweep.json deleted, another spec into the folder",
         E.SweepError, ("holds rows of another sweep spec (part-000000.parquet", "choose another"),
         lambda c: _module_batch().run_sweep(_spec(c), _other_spec_in_folder(c),
                                             backend="serial"),
         lambda c: ["sweep", str(_spec(c)), "--out", str(_other_spec_in_folder(c)),
                    "--workers", "1", "--quiet"]),
    Case("check-samples-huge", MB, "check --samples 100000000000", SystemExit,
         ("argument --samples: 100000000000 is outside [1, 100000]",),
         cli=lambda c: ["check", "--samples", "100000000000"]),
    Case("results-inflate", MB, "zip directory declares 4.29 GB per member", E.ResultsFileError,
         ("would inflate to 68.7 GB (sizes in its zip directory)", "it is not a results file"),
         lambda c: SimulationResult.from_npz(_inflating(c)),
         lambda c: ["animate", str(_inflating(c)), "-o", str(c.tmp / "a.html")]),
    Case("sweep-workers-over-cores", MB, "--workers 4096", E.SweepError,
         ("workers = 4096 is more than the", "cores of this machine", "pass --oversubscribe"),
         lambda c: _module_batch().run_sweep(_spec(c), c.tmp / "s", workers=4096),
         lambda c: ["sweep", str(_spec(c)), "--out", str(c.tmp / "s"), "--workers", "4096"]),
    Case("sweep-too-many-runs", MB, "a 12000-run spec without --yes", E.SweepError,
         ("expands to 12000 runs, more than 10000", "pass --yes"),
         lambda c: _module_batch().load_spec(_big_spec(c), max_runs=10_000),
         lambda c: ["sweep", str(_big_spec(c)), "--out", str(c.tmp / "s"), "--dry-run"]),
    Case("rk45-dt-longer-than-run", MB, "[simulation] dt = 100 with rk45", E.ConfigError,
         ("dt = 100 s is longer than the run (0.8 s)", "give dt <= 0.8 s"),
         *_run_toml("[gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
                    "[simulation]\ndt = 100.0\nintegrator = 'rk45'\n")),
    Case("record-every-coarser-than-run", MB, "record_every = 100000000", E.ConfigError,
         ("record_every = 100000000 is coarser than the run (800 steps",
          "only the first and last sample", "give record_every <= 400"),
         *_run_toml("[gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
                    "[simulation]\nrecord_every = 100000000\n")),
    Case("check-seed-negative", TB, "check --seed -1", SystemExit,
         ("argument --seed: -1 is outside [0, 4294967295]",),
         cli=lambda c: ["check", "--seed", "-1", "--samples", "1"]),
    Case("sweep-timeout-negative", TB, "sweep --timeout -1", E.SweepError,
         ("timeout = -1 must be a number of seconds > 0",),
         lambda c: _module_batch().run_sweep(_spec(c), c.tmp / "s", scheduler="tcp://h:1",
                                             timeout=-1),
         lambda c: ["sweep", str(_spec(c)), "--out", str(c.tmp / "s"), "--timeout", "-1"]),
    Case("sweep-scheduler-not-url", TB, "--scheduler 'not a url'", E.SweepError,
         ("scheduler address 'not a url' is not of the form tcp://HOST:PORT",),
         lambda c: _module_batch().run_sweep(_spec(c), c.tmp / "s", scheduler="not a url"),
         lambda c: ["sweep", str(_spec(c)), "--out", str(c.tmp / "s"), "--scheduler",
                    "not a url"]),
    Case("path-too-long-out", TB, "--out of a 300-character name", E.ConfigError,
         ("output folder", "is too long for the file system", "give a shorter path"),
         lambda c: _files.prepare_output_dir(c.tmp / LONG, overwrite=False),
         lambda c: ["simulate", "--out", str(c.tmp / LONG), "--quiet"]),
    Case("path-too-long-config", TB, "--config of a 300-character name", E.ConfigError,
         ("config file", "is too long for the file system", "give a shorter path"),
         lambda c: load_config(c.tmp / f"{LONG}.toml"),
         lambda c: _sim(c, "--config", str(c.tmp / f"{LONG}.toml"))),
    # OSError(ENAMETOOLONG) from deeper down: the CLI turns it into one line wherever the
    # path was named
    Case("path-too-long-html", TB, "animate -o of a 300-character name", OSError,
         ("is too long for the file system", "give a shorter path"),
         cli=lambda c: ["animate", str(c.good), "-o", str(c.tmp / f"{LONG}.html")]),
    Case("path-too-long-toml-urdf", TB, "run TOML naming a 300-character URDF path", OSError,
         ("is too long for the file system", "give a shorter path"),
         cli=lambda c: _sim(c, "--config", str(_toml(c, RUN_TOML_LONG_URDF)))),
    Case("sweep-spec-path-too-long", TB, "sweep of a 300-character spec name", E.ConfigError,
         ("sweep spec", "is too long for the file system"),
         cli=lambda c: ["sweep", str(c.tmp / f"{LONG}.toml"), "--out", str(c.tmp / "s")]),
    Case("results-time-backwards", TB, "results file whose time runs backwards",
         E.ResultsFileError,
         ("time runs backwards (or stands still) at sample 6", "sample times must increase"),
         lambda c: SimulationResult.from_npz(_backwards(c)),
         lambda c: ["animate", str(_backwards(c)), "-o", str(c.tmp / "a.html")]),
    Case("excessive-kp-advice", TB, "--kp 1e7 at dt = 1 ms", E.StepSizeError,
         ("outside RK4's stability region", "lower Kp (the fastest mode oscillates"),
         lambda c: simulate(_biped(), _biped().q_rest, PDGravity(1e7, 80.0), duration=0.05),
         lambda c: _sim(c, "--kp", "1e7", "--cycles", "1")),
    Case("results-without-model", RD, "an old results file of a custom model", E.ResultsFileError,
         ("does not store it", "is never loaded", "--urdf PATH --joint-map PATH"),
         lambda c: _viz_results().load_result_with_model(_old_custom(c)),
         lambda c: ["report", str(_old_custom(c)), "-o", str(c.tmp / "r.html")]),
    # the URDF-input cases: the builders and the checks one by one in tests/test_urdf_check.py
    Case("urdf-limit-reversed-check", UI, "`check --urdf`: a joint limit lower > upper",
         E.UrdfError, LIMIT,
         lambda c: check_urdf(bad.limit_lower_above_upper()),
         lambda c: ["check", "--urdf", str(_urdf(c, bad.limit_lower_above_upper))]),
    Case("urdf-limit-reversed-simulate", UI, "`simulate --urdf`: a joint limit lower > upper",
         E.UrdfError, LIMIT,
         lambda c: biped_pin.load_model(_urdf(c, bad.limit_lower_above_upper)),
         lambda c: _sim(c, "--urdf", str(_urdf(c, bad.limit_lower_above_upper)))),
    Case("urdf-mass-huge-simulate", UI, "`simulate --urdf`: a link of mass 1e308 kg",
         E.InertiaError, MASS,
         lambda c: biped_pin.load_model(_urdf(c, bad.huge_mass)),
         lambda c: _sim(c, "--urdf", str(_urdf(c, bad.huge_mass)))),
    Case("urdf-mass-huge-check", UI, "`check --urdf`: a link of mass 1e308 kg", E.InertiaError,
         MASS,
         lambda c: check_urdf(bad.huge_mass()),
         lambda c: ["check", "--urdf", str(_urdf(c, bad.huge_mass))]),
    Case("urdf-xacro-arg-without-default", UI, "a `<xacro:arg>` with no default", E.UrdfError,
         ("xacro expansion of", "xacro:arg: missing attribute 'default'",
          "give every <xacro:arg> a default or pass it"),
         lambda c: read_description(_urdf(c, bad.xacro_arg_without_default, "r.urdf.xacro")),
         lambda c: _sim(c, "--urdf",
                        str(_urdf(c, bad.xacro_arg_without_default, "r.urdf.xacro")))),
    # urdfdom prints on the C++ stderr: the CLI path (one line at the fd level) shows none leaks
    Case("urdf-urdfdom-message-captured", UI, "an inertia without ixy (urdfdom refuses it)",
         E.UrdfError,
         ("Pinocchio cannot build", "Error: Inertial: inertia element missing ixy attribute",
          "Could not parse inertial element for Link [right_shank]", "fix the URDF"),
         lambda c: biped_pin.load_model(_urdf(c, bad.inertia_without_ixy)),
         lambda c: ["check", "--urdf", str(_urdf(c, bad.inertia_without_ixy))]),
    Case("urdf-link-two-parents", UI, "a link that is the child of two joints", E.UrdfError,
         ("link 'right_shank' is the child of joints 'right_knee' and 'extra'",
          "a link has one parent (a URDF is a tree)"),
         lambda c: biped_pin.load_model(_urdf(c, bad.link_with_two_parents)),
         lambda c: ["check", "--urdf", str(_urdf(c, bad.link_with_two_parents))]),
    Case("urdf-path-is-folder", UI, "`--urdf` naming a folder", E.UrdfError,
         ("robot description '<tmp>/robot' is a folder",
          "give the path of a .urdf or .xacro file in it"),
         lambda c: biped_pin.load_model(_folder(c)),
         lambda c: ["check", "--urdf", str(_folder(c))]),
    # with its report (the default) simulate needs the meshes: refused before integrating
    # (test_urdf_check.py::test_a_missing_mesh_is_found_before_integrating proves the order)
    Case("urdf-missing-mesh", UI, "a visual mesh file that does not exist", E.ModelError,
         (f"mesh files not found: '{bad.MESH}' (link 'right_shank')",
          "install the meshes, pass package_dirs", "(the report: --no-report)"),
         lambda c: check_meshes(bad.missing_mesh(), source=str(_urdf(c, bad.missing_mesh))),
         lambda c: ["simulate", "--urdf", str(_urdf(c, bad.missing_mesh)), "--out",
                    str(c.tmp / "out"), "--quiet", "--no-figures"]),
)
# fmt: on

API_CASES = [c for c in CASES if c.api is not None]
CLI_CASES = [c for c in CASES if c.cli is not None]
_BIPED: list[biped_pin.BipedModel] = []


def _biped() -> biped_pin.BipedModel:
    if not _BIPED:
        _BIPED.append(biped_pin.load_model())
    return _BIPED[0]


def _module_batch() -> Any:
    import biped_pin.batch

    return biped_pin.batch


def _viz_results() -> Any:
    import biped_pin.viz.results

    return biped_pin.viz.results


def _old_custom(c: Ctx) -> Path:
    """A results file as written before results carried their model, of a custom model whose
    source is a xacro file (code) beside it."""
    r = SimulationResult.from_npz(c.good)
    xacro = c.write("custom.urdf.xacro", "<robot name='x'/>")
    info = replace(r.info, model_name="custom", model_urdf="", model_map={},
                   model_source=str(xacro))  # fmt: skip
    return SimulationResult(**{k: getattr(r, k) for k in ARRAY_KEYS}, info=info).to_npz(
        c.tmp / "old.npz"
    )


@pytest.fixture(scope="module")
def good_npz(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bm = _biped()
    result = simulate(bm, bm.q_rest, PDGravity(100.0, 10.0), duration=0.01, kernel="pinocchio")
    return result.to_npz(tmp_path_factory.mktemp("good") / "results.npz")


@pytest.fixture
def ctx(tmp_path: Path, good_npz: Path) -> Ctx:
    return Ctx(tmp_path, _free_port(), good_npz)


@pytest.mark.parametrize("case", API_CASES, ids=[c.id for c in API_CASES])
def test_api_raises_the_class_and_message(case: Case, ctx: Ctx) -> None:
    assert case.api is not None
    with pytest.raises(errors.BipedError) as info:
        case.api(ctx)
    assert type(info.value) is case.error, f"{type(info.value).__name__}: {info.value}"
    for fragment in case.fragments:
        assert ctx.sub(fragment) in str(info.value), str(info.value)


@pytest.mark.parametrize("case", CLI_CASES, ids=[c.id for c in CLI_CASES])
def test_cli_prints_one_line_and_exits_2(
    case: Case, ctx: Ctx, capfd: pytest.CaptureFixture[str]
) -> None:
    assert case.cli is not None
    argv = case.cli(ctx)
    capfd.readouterr()
    code = _run_cli(argv)
    _, err = capfd.readouterr()
    lines = [line for line in err.strip().splitlines() if not line.startswith("note: ")]
    assert code == 2, err
    assert len(lines) == 1, lines
    assert "Traceback" not in err
    assert lines[0].startswith(f"biped-pin {argv[0]}: error: "), lines[0]
    for fragment in case.fragments:
        assert ctx.sub(fragment) in lines[0], lines[0]


def test_round_two_corpus_is_grouped_and_unique() -> None:
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids)) >= 28
    import test_robustness

    assert not set(ids) & {c.id for c in test_robustness.CASES}
    for case in CASES:
        assert case.fragments and (case.api or case.cli), case.id


# -- data loss -----------------------------------------------------------------------------


def _cli_sim(out: Path, *extra: str) -> int:
    argv = ["simulate", "--cycles", "1", "--period", "0.6", "--out", str(out), "--quiet"]
    return _run_cli([*argv, "--no-report", *extra])


def test_overwrite_replaces_only_what_the_previous_run_wrote(tmp_path: Path) -> None:
    out = tmp_path / "run"
    assert _cli_sim(out) == 0  # figures on: fig7_*, torques, lyapunov
    first = {p.name for p in out.iterdir()}
    assert {"results.npz", "fig7_right.png", "torques.svg", _files.MANIFEST} <= first
    (out / "notes.txt").write_text("mine")  # a file of the user's
    before = (out / "results.npz").read_bytes()
    assert _cli_sim(out, "--no-figures") == 2  # refused: the folder is not empty
    assert (out / "results.npz").read_bytes() == before
    assert _cli_sim(out, "--no-figures", "--overwrite", "--kp", "900") == 0
    now = {p.name for p in out.iterdir()}
    # the first run's figures are gone (the folder describes one run), the user's file stays
    assert now == {"results.npz", "summary.csv", "summary.json", "config.json", "notes.txt",
                   _files.MANIFEST}  # fmt: skip
    manifest = json.loads((out / _files.MANIFEST).read_text())["files"]
    assert sorted(manifest) == ["config.json", "results.npz", "summary.csv", "summary.json"]
    assert SimulationResult.from_npz(out / "results.npz").info.kp[0][0] == 900.0


_HOLDER = """
import fcntl, os, sys, time
fh = open(sys.argv[1], "a+")
fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
fh.seek(0); fh.truncate(); fh.write(str(os.getpid())); fh.flush()
print("locked", flush=True)
time.sleep(120)
"""


def test_second_writer_is_refused_and_a_dead_writers_lock_is_taken_over(ctx: Ctx) -> None:
    from biped_pin.batch import load_sweep, run_sweep

    out = ctx.tmp / "sweep"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", _HOLDER, str(out / ".lock")], stdout=subprocess.PIPE, text=True
    )
    try:
        assert holder.stdout is not None and holder.stdout.readline().strip() == "locked"
        with pytest.raises(errors.SweepError, match=f"in use by another writer \\(process "
                           f"{holder.pid}\\)"):  # fmt: skip
            run_sweep(_spec(ctx), out, backend="serial")
        assert sorted(p.name for p in out.iterdir()) == [".lock"]  # nothing written
    finally:
        holder.kill()
        holder.wait()
        if holder.stdout is not None:
            holder.stdout.close()
    # the holder died: its lock file is stale and the next writer takes it over
    df = run_sweep(_spec(ctx), out, backend="serial")
    assert len(df) == 2 and (out / ".lock").read_text().strip() == str(os.getpid())
    assert len(load_sweep(out)) == 2


def _finished(c: Ctx) -> tuple[Path, Path]:
    from biped_pin.batch import run_sweep

    spec, out = _spec(c, kp="[900.0, 1000.0, 1100.0]"), c.tmp / "sweep"
    run_sweep(spec, out, backend="serial", chunk_rows=2)  # chunks of 2 rows and 1 row
    return spec, out


def test_resume_after_a_truncated_chunk_recovers_the_rest(
    ctx: Ctx, capfd: pytest.CaptureFixture[str]
) -> None:
    from biped_pin.batch import run_sweep

    spec, out = _finished(ctx)
    chunk = out / "table" / "part-000000.parquet"
    chunk.write_bytes(chunk.read_bytes()[:100])  # the 2-row chunk cut short
    capfd.readouterr()
    assert _run_cli(["sweep", str(spec), "--out", str(out), "--workers", "1", "--resume",
                     "--quiet"]) == 0  # fmt: skip
    err = capfd.readouterr().err
    assert "chunk part-000000.parquet of" in err and "is unreadable" in err
    assert (out / "table" / ".part-000000.parquet.damaged").is_file()
    import pandas as pd

    table = pd.read_parquet(out / "table")  # readable again: the damaged chunk is hidden
    assert sorted(table["run_index"]) == [0, 1, 2]
    df = run_sweep(spec, out, backend="serial", resume=True)
    assert df["run_index"].tolist() == [0, 1, 2] and (df["status"] == "ok").all()


def test_resume_skips_malformed_journal_lines_and_reports_them(
    ctx: Ctx, capfd: pytest.CaptureFixture[str]
) -> None:
    spec, out = _finished(ctx)
    lines = ["[1, 2]", '{"key": 5}', '{"key": "k", "run_index": "not an int"}', '{"torn']
    (out / "journal.jsonl").write_text("\n".join(lines))
    capfd.readouterr()
    assert _run_cli(["sweep", str(spec), "--out", str(out), "--workers", "1", "--resume",
                     "--quiet"]) == 0  # fmt: skip
    err = capfd.readouterr().err
    notes = [line for line in err.splitlines() if line.startswith("note: ")]
    assert len(notes) == 1 and "3 journal lines" in notes[0], err  # the torn last line: silent
    assert "line 1 (not a row)" in notes[0] and "line 3" in notes[0]
    from biped_pin.batch import load_sweep

    assert load_sweep(out)["run_index"].tolist() == [0, 1, 2]


# -- memory and time bounds ----------------------------------------------------------------


def test_animation_of_a_long_run_is_decimated_and_says_so(
    ctx: Ctx, capfd: pytest.CaptureFixture[str]
) -> None:
    from biped_pin.viz.animation import MAX_FRAMES

    r = SimulationResult.from_npz(ctx.good)
    arrays = {k: getattr(r, k) for k in ARRAY_KEYS}
    arrays["t"] = arrays["t"] * 1e7  # 0.01 s -> 1e5 s: 3e6 frames at 30 frames/s uncapped
    path = SimulationResult(**arrays, info=r.info).to_npz(ctx.tmp / "long.npz")
    capfd.readouterr()
    assert _run_cli(["animate", str(path), "-o", str(ctx.tmp / "a.html")]) == 0
    line = capfd.readouterr().out.strip()
    m = re.search(r"at ([\d.e+-]+) frames/s \((\d+) frames\), decimated from 30 frames/s", line)
    assert m, line
    n = int(m[2])
    assert n <= MAX_FRAMES and n >= MAX_FRAMES - 2
    assert float(m[1]) * r.duration * 1e7 == pytest.approx(n - 1, abs=1.0)  # frames span the run
    assert (ctx.tmp / "a.html").stat().st_size < 40e6


def test_a_10000_cycle_gait_is_refused_before_its_reference_is_built(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    import biped_pin.run

    def never(*args: Any, **kwargs: Any) -> Any:
        raise AssertionError("the gait reference was built")

    monkeypatch.setattr(biped_pin.run, "build_reference", never)
    config = load_config(None).with_overrides(gait={"cycles": 10_000})
    with pytest.raises(errors.ConfigError, match=r"1\.1e\+07 samples, more than the 1e\+07"):
        biped_pin.run.run_config(config)


def test_adaptive_run_stops_at_its_evaluation_budget(monkeypatch: pytest.MonkeyPatch) -> None:
    import biped_pin.sim._pinocchio_path as path

    monkeypatch.setattr(path, "EVALUATIONS_PER_SECOND", 20_000)
    monkeypatch.setattr(path, "MIN_EVALUATIONS", 2_000)
    bm = _biped()
    # the soft loop finishes within 2000 evaluations; Kp = 1e10 (omega ~ 1e5 rad/s) cannot
    soft = simulate(bm, bm.q_rest, PDGravity(100.0, 10.0), duration=0.1, integrator="rk45",
                    rtol=1e-6, atol=1e-8, kernel="pinocchio")  # fmt: skip
    assert soft.info.status == "complete"
    with pytest.raises(errors.SimulationError, match=r"rk45 used its budget of 2000 evaluations"):
        simulate(bm, bm.q_rest + 0.01, PDGravity(1e10, 1e3), duration=0.1, integrator="rk45",
                 rtol=1e-6, atol=1e-8, kernel="pinocchio")  # fmt: skip


# -- processes -----------------------------------------------------------------------------


def _children(pid: int) -> set[int]:
    """Every live descendant of ``pid`` (from /proc)."""
    parents: dict[int, int] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                stat = (entry / "stat").read_text()
            except OSError:
                continue
            fields = stat[stat.rindex(")") + 2 :].split()
            if fields[0] != "Z":
                parents[int(entry.name)] = int(fields[1])
    found, frontier = set(), {pid}
    while frontier:
        frontier = {p for p, pp in parents.items() if pp in frontier} - found
        found |= frontier
    return found


def _alive(pids: set[int]) -> set[int]:
    alive = set()
    for p in pids:
        try:
            state = Path(f"/proc/{p}/stat").read_text()
        except OSError:
            continue
        if state[state.rindex(")") + 2] != "Z":
            alive.add(p)
    return alive


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_pool_workers_die_with_a_killed_sweep_driver(ctx: Ctx) -> None:
    kp = "[" + ", ".join(f"{900.0 + i}" for i in range(8)) + "]"
    spec = ctx.write(
        "k.toml", SWEEP.format(name="kill", kp=kp).replace("cycles = 1", "cycles = 20")
    )
    cmd = [sys.executable, "-m", "biped_pin.cli", "sweep", str(spec), "--out", str(ctx.tmp / "k")]
    proc = subprocess.Popen([*cmd, "--workers", "2", "--quiet"], stdout=subprocess.DEVNULL)
    pids: set[int] = set()
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and len(pids) < 3:  # 2 workers + resource tracker
            pids = _children(proc.pid)
            time.sleep(0.1)
        assert len(pids) >= 3, pids
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(10)
        deadline = time.monotonic() + 5
        while _alive(pids) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(pids), f"processes of the sweep still running: {_alive(pids)}"
    finally:
        for p in _alive(pids):
            os.kill(p, signal.SIGKILL)
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_dask_local_ctrl_c_is_one_line_and_exit_130(ctx: Ctx) -> None:
    pytest.importorskip("distributed")
    kp = "[" + ", ".join(f"{900.0 + i}" for i in range(8)) + "]"
    spec = ctx.write(
        "d.toml", SWEEP.format(name="dask", kp=kp).replace("cycles = 1", "cycles = 30")
    )
    cmd = [sys.executable, "-m", "biped_pin.cli", "sweep", str(spec), "--out", str(ctx.tmp / "d")]
    proc = subprocess.Popen(
        [*cmd, "--dask-local", "--dask-workers", "2"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,  # its own process group, as a terminal's job
    )
    assert proc.stderr is not None
    try:
        first = proc.stderr.readline()  # the first finished run: workers are busy
        assert first.startswith("sweep ["), first
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C signals the whole group
        rest = proc.stderr.read()
        assert proc.wait(60) == 130
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        proc.stderr.close()
    lines = [line for line in rest.splitlines() if not line.startswith("sweep [")]
    assert lines == ["biped-pin sweep: interrupted"], rest[-3000:]


def test_dask_local_keeps_its_own_error_logs_off_stderr(capfd: pytest.CaptureFixture[str]) -> None:
    """What a loaded host made a worker print once while an interrupted sweep closed its
    cluster (the scheduler dropped a busy worker mid-heartbeat): distributed's ERROR line and
    traceback. Logged here the way distributed.worker logs it, in a worker process and in
    the driver (scheduler, nannies): neither reaches the process's stderr (fd 2, which the
    worker processes inherit), whatever the host's load."""
    pytest.importorskip("distributed")
    import logging

    from biped_pin.batch.backends import DaskBackend

    def heartbeat_fails() -> str:
        import logging

        try:
            raise OSError("Stream is closed")  # CommClosedError is an OSError
        except OSError:
            logging.getLogger("distributed.worker").exception(
                "Failed to communicate with scheduler during heartbeat."
            )
        return "logged"

    capfd.readouterr()
    backend = DaskBackend(workers=1)
    try:
        assert set(backend.client.run(heartbeat_fails).values()) == {"logged"}
        heartbeat_fails()  # in the driver, where the scheduler and the nannies log
        logging.getLogger("distributed.scheduler").error("Couldn't gather keys")
    finally:
        backend.close()
    err = capfd.readouterr().err
    assert "heartbeat" not in err and "gather" not in err and "Traceback" not in err, err


def test_a_bad_scheduler_leaves_no_files_behind(ctx: Ctx) -> None:
    out = ctx.tmp / "never"
    assert _run_cli(["sweep", str(_spec(ctx)), "--out", str(out), "--scheduler", "x y"]) == 2
    assert not out.exists()


# -- results files are data ----------------------------------------------------------------


def _custom_model(folder: Path) -> tuple[Path, Path]:
    """A copy of the shipped URDF with other joint names and a thigh 2 kg heavier, and its
    joint map (relative URDF path: resolved against the map's folder)."""
    text = GOOD
    for side in ("right", "left"):
        for joint in ("hip", "knee", "ankle"):
            text = text.replace(f'joint name="{side}_{joint}"', f'joint name="{side[0]}_{joint}_j"')
    start = text.index("<mass", text.index('<link name="right_thigh">'))
    found = re.match(r'<mass value="([^"]+)"', text[start:])
    assert found is not None
    heavier = f'<mass value="{float(found[1]) + 2.0!r}"'
    text = text[:start] + heavier + text[start + len(found[0]) :]
    urdf = folder / "model" / "custom.urdf"
    urdf.parent.mkdir(parents=True)
    urdf.write_text(text)
    lines = ['name = "custom"', 'urdf = "custom.urdf"', "[roles]"]
    for side in ("right", "left"):
        for joint, sign, offset in (("hip", 1, 0.0), ("knee", -1, 0.0), ("ankle", 1, np.pi / 2)):
            lines.append(f'{side}_{joint} = {{ joint = "{side[0]}_{joint}_j", sign = {sign}, '
                         f"offset = {offset!r} }}")  # fmt: skip
    lines += ["[feet]", 'right = "right_toe"', 'left = "left_toe"']
    jmap = folder / "model" / "custom.toml"
    jmap.write_text("\n".join(lines) + "\n")
    return urdf, jmap


def test_custom_model_end_to_end_simulate_animate_report_sweep(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capfd: pytest.CaptureFixture[str]
) -> None:
    urdf, jmap = _custom_model(tmp_path)
    (tmp_path / "run.toml").write_text(
        "[model]\nurdf = 'model/custom.urdf'\njoint_map = 'model/custom.toml'\n"
        "[gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)  # run-TOML paths resolve against the TOML, not the cwd
    assert (
        _run_cli(["simulate", "--config", "../run.toml", "--out", "out", "--quiet", "--no-figures"])
        == 0
    )  # fmt: skip  (the default report included)
    out = elsewhere / "out"
    assert (out / "report.html").stat().st_size > 100_000
    result = SimulationResult.from_npz(out / "results.npz")
    bm = biped_pin.load_model(urdf, joint_map=jmap)
    assert result.info.model_fingerprint == bm.fingerprint != _biped().fingerprint
    assert result.info.model_source == str(urdf)  # absolute
    assert result.info.model_urdf == urdf.read_text()
    # the model leaves the disk: animate and report rebuild it from the results file
    (tmp_path / "model").rename(tmp_path / "moved")
    assert _run_cli(["animate", str(out), "-o", str(tmp_path / "a.html")]) == 0
    assert _run_cli(["report", str(out), "-o", str(tmp_path / "r.html"), "--no-animation"]) == 0
    from biped_pin.viz.results import model_for_result

    rebuilt = model_for_result(result)
    assert rebuilt.fingerprint == bm.fingerprint and rebuilt.joint_names == bm.joint_names
    np.testing.assert_array_equal(rebuilt.armature, bm.armature)
    np.testing.assert_array_equal(rebuilt.model.gravity.linear, bm.model.gravity.linear)
    # sweep: an axis over the custom model's armature, paths relative to the spec
    (tmp_path / "moved").rename(tmp_path / "model")
    spec = tmp_path / "sweep.toml"
    spec.write_text(
        "[sweep]\nname = 'custom'\n[base.model]\nurdf = 'model/custom.urdf'\n"
        "joint_map = 'model/custom.toml'\n"
        "[base.gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
        "[base.simulation]\nrecord_every = 5\n"  # dt = 1 ms: no armature in a custom model
        "[axes]\n'controller.kp' = [900.0, 1600.0]\n"
    )
    capfd.readouterr()
    assert _run_cli(["sweep", "../sweep.toml", "--out", "s", "--workers", "1", "--quiet"]) == 0
    from biped_pin.batch import load_sweep

    df = load_sweep(elsewhere / "s")
    assert (df["status"] == "ok").all() and set(df["model_name"]) == {"custom"}


def test_a_results_file_never_makes_the_viewer_load_its_model_path(
    ctx: Ctx, monkeypatch: pytest.MonkeyPatch
) -> None:
    import biped_pin.model.loader

    opened: list[str] = []
    real = biped_pin.model.loader.read_description

    def spy(path: Any, **kwargs: Any) -> str:
        opened.append(str(path))
        return real(path, **kwargs)

    monkeypatch.setattr(biped_pin.model.loader, "read_description", spy)
    old = _old_custom(ctx)
    source = SimulationResult.from_npz(old).info.model_source
    with pytest.raises(errors.ResultsFileError, match="is never loaded"):
        _viz_results().load_result_with_model(old)
    assert source not in opened
    # a current results file: rebuilt from its own text, never from its source path
    assert _viz_results().load_result_with_model(ctx.good)[1].fingerprint == _biped().fingerprint
    assert all(Path(p).name == "model.urdf" for p in opened), opened


# -- the doc -------------------------------------------------------------------------------

_ROW = re.compile(r"^\| `(?P<id>[a-z0-9-]+)` \| .+? \| `(?P<error>\w+)` \| .+ \|$")
_SECTION = "## Round two"


def render_round_two_table() -> str:
    """This corpus as the Markdown of docs/robustness.md (``python tests/test_robustness2.py``)."""
    lines: list[str] = []
    for group in dict.fromkeys(c.group for c in CASES):
        lines += [f"### {group} (round two)", "",
                  "| case | provoked by | exception | the message holds | paths |",
                  "|---|---|---|---|---|"]  # fmt: skip
        for c in (c for c in CASES if c.group == group):
            via = "API + CLI" if c.api and c.cli else ("CLI" if c.cli else "API")
            message = " … ".join(f"`{f}`" for f in c.fragments).replace("|", "\\|")
            lines.append(f"| `{c.id}` | {c.how} | `{c.error.__name__}` | {message} | {via} |")
        lines.append("")
    return "\n".join(lines)


def test_doc_lists_every_round_two_case() -> None:
    text = (ROOT / "docs" / "robustness.md").read_text()
    assert f"{_SECTION} ({len(CASES)} cases" in text
    section = text[text.index(_SECTION) :]
    doc = {m["id"]: m["error"] for m in map(_ROW.match, section.splitlines()) if m}
    corpus = {c.id: c.error.__name__ for c in CASES}
    assert doc == corpus, "update docs/robustness.md:\n" + render_round_two_table()


if __name__ == "__main__":
    print(render_round_two_table())
