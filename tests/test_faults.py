"""Faults: killed and interrupted runs, failed writes, divergence mid-run, torn sweep journals.

Nothing is lost: every file is written to a temporary ``.<name>.*.tmp`` in the target folder
and renamed, so an earlier results file survives any death of the writer, and a temporary
left behind never looks like a result. A sweep resumed after a crash has every run exactly
once. (Dask workers and pool processes killed mid-sweep, and meshcat servers on every exit
path, are covered by ``test_batch_dask.py``, ``test_batch.py`` and ``test_viz.py``.)
"""

from __future__ import annotations

import hashlib
import os
import re
import selectors
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin import _files
from biped_pin.cli import main
from biped_pin.config import RunConfig
from biped_pin.control.laws import BoundController, PDGravity
from biped_pin.errors import ConfigError, DivergenceError
from biped_pin.run import write_outputs
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import SimulationResult

TMP_NAME = re.compile(r"^\..+\.tmp$")


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def earlier(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A run folder written by a short run: the files a crash must not damage."""
    bm = biped_pin.load_model()
    result = simulate(bm, bm.q_rest, PDGravity(100.0, 10.0), duration=0.02, kernel="pinocchio")
    out = tmp_path_factory.mktemp("earlier")
    write_outputs(result, out, config=RunConfig(), figures=False)
    return out


def _copy_run(src: Path, dst: Path) -> dict[str, str]:
    dst.mkdir(parents=True, exist_ok=True)
    for f in src.iterdir():
        (dst / f.name).write_bytes(f.read_bytes())
    return {f.name: _digest(f) for f in dst.iterdir()}


def _assert_intact(folder: Path, before: dict[str, str]) -> list[str]:
    """Every earlier file unchanged, results.npz loadable; return the temporaries left."""
    for name, digest in before.items():
        assert _digest(folder / name) == digest, f"{name} changed"
    result = SimulationResult.from_npz(folder / "results.npz")
    assert result.info.status == "complete" and len(result.t) == 21
    extra = sorted(f.name for f in folder.iterdir() if f.name not in before)
    assert all(TMP_NAME.match(n) for n in extra), extra
    assert sorted(p.name for p in folder.glob("*.npz")) == ["results.npz"]
    return extra


def _wait_for_line(proc: subprocess.Popen[bytes], needle: bytes, timeout: float) -> bytes:
    """Read the child's stderr until a line holds ``needle`` (bounded wait)."""
    assert proc.stderr is not None
    seen = b""
    deadline = time.monotonic() + timeout
    with selectors.DefaultSelector() as sel:
        sel.register(proc.stderr, selectors.EVENT_READ)
        while needle not in seen:
            left = deadline - time.monotonic()
            assert left > 0, f"no {needle!r} within {timeout} s: {seen[-500:]!r}"
            if sel.select(timeout=left):
                chunk = os.read(proc.stderr.fileno(), 4096)
                assert chunk, f"the process ended first: {seen[-800:]!r}"
                seen += chunk
    return seen


@pytest.fixture
def procs() -> Iterator[list[subprocess.Popen[bytes]]]:
    """Child processes a test starts; any still running at the end is killed (by pid)."""
    started: list[subprocess.Popen[bytes]] = []
    yield started
    for proc in started:
        if proc.poll() is None:
            proc.kill()
        proc.wait(10)
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()


# -- killed and interrupted runs ----------------------------------------------------------


@pytest.mark.parametrize(
    ("sig", "code"),
    [(signal.SIGKILL, -signal.SIGKILL), (signal.SIGTERM, -signal.SIGTERM), (signal.SIGINT, 130)],
    ids=["SIGKILL", "SIGTERM", "SIGINT"],
)
def test_killed_simulation_leaves_the_earlier_results_intact(
    earlier: Path, tmp_path: Path, procs: list[subprocess.Popen[bytes]], sig: int, code: int
) -> None:
    out = tmp_path / "run"
    before = _copy_run(earlier, out)
    cmd = [sys.executable, "-m", "biped_pin.cli", "simulate", "--cycles", "50"]
    cmd += ["--kernel", "pinocchio", "--out", str(out), "--no-figures", "--no-report"]
    cmd += ["--overwrite"]  # the earlier run's folder
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    procs.append(proc)
    _wait_for_line(proc, b"simulating [", timeout=60)  # the 57 s run has started
    proc.send_signal(sig)
    assert proc.wait(20) == code
    assert proc.stderr is not None
    tail = proc.stderr.read().decode()
    if sig == signal.SIGINT:
        assert tail.strip().splitlines()[-1] == "biped-pin simulate: interrupted"
        assert "Traceback" not in tail
    assert _assert_intact(out, before) == []  # killed before writing: nothing new at all


_MID_WRITE = """
import os, sys, time
import biped_pin
from biped_pin import _files
from biped_pin.config import RunConfig
from biped_pin.control.laws import PDGravity
from biped_pin.run import write_outputs
from biped_pin.sim.closed_loop import simulate

real_fsync = os.fsync

def fsync_then_hang(fd):  # the new results.npz is complete in its temporary file
    real_fsync(fd)
    print("written", flush=True)
    time.sleep(60)

bm = biped_pin.load_model()
result = simulate(bm, bm.q_rest + 0.1, PDGravity(100.0, 10.0), duration=0.05, kernel="pinocchio")
_files.os.fsync = fsync_then_hang
write_outputs(result, sys.argv[1], config=RunConfig(), figures=False)
"""


def test_sigkill_mid_write_keeps_the_earlier_file_and_the_temporary_is_no_result(
    earlier: Path, tmp_path: Path, procs: list[subprocess.Popen[bytes]]
) -> None:
    out = tmp_path / "run"
    before = _copy_run(earlier, out)
    script = tmp_path / "writer.py"
    script.write_text(_MID_WRITE)
    proc = subprocess.Popen(
        [sys.executable, str(script), str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    procs.append(proc)
    assert proc.stdout is not None
    line = proc.stdout.readline()  # blocks until the temporary is written (or the child dies)
    assert line == b"written\n", proc.stderr.read() if proc.stderr else line
    proc.kill()
    assert proc.wait(10) == -signal.SIGKILL
    (left,) = _assert_intact(out, before)  # the renaming never happened
    assert left.startswith(".results.npz.") and left.endswith(".tmp")
    from biped_pin.viz.results import find_results_file

    assert find_results_file(out) == out / "results.npz"


@pytest.mark.parametrize("fail", ["write", "fsync", "replace"])
def test_failed_write_removes_the_temporary_and_keeps_the_earlier_file(
    earlier: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, fail: str
) -> None:
    out = tmp_path / "run"
    before = _copy_run(earlier, out)
    result = SimulationResult.from_npz(out / "results.npz")

    def no_space(*args: Any) -> None:
        raise OSError(28, "No space left on device")

    if fail == "write":
        monkeypatch.setattr(_files.os, "fdopen", _FullDisk)
    else:
        monkeypatch.setattr(_files.os, fail, no_space)
    with pytest.raises(ConfigError) as info:
        result.to_npz(out / "results.npz")
    assert str(info.value) == (
        f"cannot write '{out}/results.npz': No space left on device; free some space or "
        "choose another output folder (an earlier file of that name is intact)"
    )
    monkeypatch.undo()
    assert _assert_intact(out, before) == []  # no temporary left either
    assert SimulationResult.from_npz(result.to_npz(out / "again.npz")).info == result.info


class _FullDisk:
    """``os.fdopen`` whose file fails on write, as on a full disk."""

    def __init__(self, fd: int, mode: str) -> None:
        self.fh = open(fd, mode)  # noqa: SIM115 (closed in __exit__)

    def __enter__(self) -> _FullDisk:
        return self

    def __exit__(self, *exc: object) -> None:
        self.fh.close()

    def write(self, data: bytes) -> int:
        self.fh.write(data[:100])
        raise OSError(28, "No space left on device")

    def fileno(self) -> int:
        return self.fh.fileno()


# -- divergence mid-run -------------------------------------------------------------------


def test_divergence_through_the_cli_writes_the_partial_result(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """A controller that turns unstable at t = 0.3 s: the CLI saves what was computed."""
    import biped_pin.run as run_module
    from biped_pin.dynamics.rigid_body import gravity

    class Unstable:
        def bind(self, bm: Any) -> BoundController:
            def law(t: float, q: Any, v: Any, qd: Any, vd: Any, ad: Any) -> Any:
                return gravity(bm, q) + (t > 0.3) * (1e3 * v + 1.0)

            return BoundController("custom", law)

    monkeypatch.setattr(run_module, "make_controller", lambda *a: Unstable())
    out = tmp_path / "run"
    argv = ["simulate", "--cycles", "1", "--kernel", "pinocchio", "--out", str(out), "--quiet"]
    assert main([*argv, "--no-report"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[0] == f"partial result written to {out / 'results.npz'}"
    m = re.fullmatch(
        r"biped-pin simulate: error: simulation diverged at t = (\d\.\d{4}) s in joint "
        r"'(\w+)' \(state non-finite or \|v\| > 1000 rad/s\); lower dt or the gains, or add "
        r"armature; the partial result up to t = (\d\.\d{4}) s is attached \(error.partial\)",
        err[1],
    )
    assert m is not None and len(err) == 2, err
    t_fail, joint, t_last = float(m[1]), m[2], float(m[3])
    assert 0.3 < t_fail < 1.0 and joint in biped_pin.load_model().joint_names
    partial = SimulationResult.from_npz(out / "results.npz")
    assert partial.info.status == "diverged" and joint in partial.info.message
    assert partial.t[-1] == pytest.approx(t_last, abs=1e-4) and t_last < t_fail
    assert np.all(np.isfinite(partial.q)) and np.abs(partial.v).max() <= 1e3
    for name in ("summary.csv", "summary.json", "config.json"):
        assert (out / name).stat().st_size > 0
    assert not list(out.glob("*.png"))  # figures are skipped for a partial result


def test_divergence_error_carries_time_joint_and_partial() -> None:
    bm = biped_pin.load_model()

    def law(t: float, q: Any, v: Any, *ref: Any) -> Any:
        return (t > 0.1) * 1e4 * v

    with pytest.raises(DivergenceError) as info:
        simulate(bm, bm.q_rest, law, duration=1.0, check_step=False, kernel="pinocchio")
    err = info.value
    assert err.joint in bm.joint_names and 0.1 < err.time < 1.0
    assert err.partial.t[-1] < err.time and err.partial.info.status == "diverged"
    assert f"t = {err.time:.4f} s in joint {err.joint!r}" in str(err)


def test_animate_starts_no_server_and_leaves_no_temporary(
    earlier: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The CLI's animation is serverless; the live-server exit paths are in test_viz.py."""
    pytest.importorskip("biped_pin.viz.commands")
    from biped_pin.viz.server import server_processes

    before = {pid for pid, _ in server_processes()}
    out = tmp_path / "anim.html"
    assert main(["animate", str(earlier / "results.npz"), "-o", str(out), "--fps", "10"]) == 0
    assert "wrote" in capsys.readouterr().out and out.stat().st_size > 10_000
    assert {pid for pid, _ in server_processes()} <= before
    assert [f.name for f in tmp_path.iterdir()] == ["anim.html"]


# -- sweeps: a torn journal and a crash between chunk and journal -------------------------

SPEC = (
    "[sweep]\nname = 'faults'\n"
    "[base.gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
    "[base.simulation]\ndt = 0.002\nrecord_every = 5\nkernel = 'pinocchio'\n"
    "[axes]\n'controller.kp' = [700.0, 900.0, 1100.0, 1300.0, 1500.0]\n"
)


def _rows_once(out: Path, n: int) -> None:
    """load_sweep gives every run exactly once, in order, all finished."""
    from biped_pin.batch import load_sweep

    df = load_sweep(out)
    assert df["run_index"].tolist() == list(range(n)) and (df["status"] == "ok").all()


def _chunk_rows(out: Path) -> list[int]:
    """run_index of every row in the Parquet chunks, as any Parquet reader sees them."""
    import pandas as pd

    return sorted(pd.read_parquet(out / "table")["run_index"])


def test_sweep_killed_with_a_torn_journal_line_resumes_every_run_once(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("biped_pin.batch")
    from biped_pin.batch import load_spec, run_sweep
    from biped_pin.batch.table import SweepTable

    (tmp_path / "s.toml").write_text(SPEC)
    spec, out = load_spec(tmp_path / "s.toml"), tmp_path / "out"
    done: list[int] = []

    def die_after_two(row: Any) -> None:
        done.append(row["run_index"])
        if len(done) == 2:
            raise KeyboardInterrupt  # with close() disabled below: like a SIGKILL

    with monkeypatch.context() as m:
        m.setattr(SweepTable, "close", lambda self: None)
        with pytest.raises(KeyboardInterrupt):
            run_sweep(spec, out, backend="serial", on_row=die_after_two)
    journal = out / "journal.jsonl"
    assert journal.read_text().count("\n") == 2 and not list((out / "table").iterdir())
    with journal.open("a") as fh:  # the third row was being written when the process died
        fh.write('{"run_index": 2, "key": "' + spec.runs[2].key[:7])
    rerun: list[int] = []
    run_sweep(spec, out, backend="serial", resume=True, on_row=lambda r: rerun.append(1))
    assert len(rerun) == 3  # the torn run and the two never started
    _rows_once(out, 5)
    assert _chunk_rows(out) == list(range(5))


def _crash_between_chunk_and_journal(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A sweep that dies after writing a chunk, before emptying the journal; then resumed."""
    from biped_pin.batch import load_spec, run_sweep
    from biped_pin.batch import table as table_module

    (tmp_path / "s.toml").write_text(SPEC)
    spec, out = load_spec(tmp_path / "s.toml"), tmp_path / "out"
    real = table_module.atomic_write_text

    def die_on_journal_reset(path: Path, text: str) -> Path:
        if Path(path).name == "journal.jsonl" and text == "":
            raise KeyboardInterrupt  # the chunk is on disk, the journal still holds its rows
        return real(path, text)

    with monkeypatch.context() as m:
        m.setattr(table_module, "atomic_write_text", die_on_journal_reset)
        with pytest.raises(KeyboardInterrupt):
            run_sweep(spec, out, backend="serial", chunk_rows=3)
    assert len(list((out / "table").glob("part-*.parquet"))) == 1
    rerun: list[int] = []
    run_sweep(spec, out, backend="serial", resume=True, on_row=lambda r: rerun.append(1))
    assert len(rerun) == 2  # the three rows of the chunk are not run again
    return out


def test_sweep_crash_between_chunk_and_journal_loses_and_repeats_no_run(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("biped_pin.batch")
    _rows_once(_crash_between_chunk_and_journal(tmp_path, monkeypatch), 5)


def test_sweep_chunks_hold_each_run_once_after_that_crash(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    pytest.importorskip("biped_pin.batch")
    assert _chunk_rows(_crash_between_chunk_and_journal(tmp_path, monkeypatch)) == list(range(5))
