"""Sweeps on the batched kernel: the same table as one ``simulate`` per run (the peer path).

Every sweep here runs twice, ``batched=True`` (runs that differ only in their gains go through
``fast.simulate_batch`` in chunks) and ``batched=False`` (``simulate`` per run, the path the
batched rows must reproduce): every column but ``wall_time`` agrees to 1e-9 relative (ints,
strings and flags exactly), failures included, across resume and on the process pool.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

from biped_pin.batch import load_sweep, run_sweep
from biped_pin.batch.grouped import BATCHED, RunChunk, plan_chunks
from biped_pin.batch.spec import SweepSpec
from biped_pin.batch.sweep import format_summary
from biped_pin.batch.worker import RunTask

# 0.8 s of gait at dt = 2 ms, every 5th sample recorded, behind a geared actuator (motor
# columns filled); the compiled kernel (kernel = "auto").
BASE: dict[str, Any] = {
    "actuator": {"gear_ratio": 100.0, "rotor_inertia": 5e-6},
    "gait": {"cycles": 1, "period": 0.6, "transition_time": 0.1},
    "simulation": {"dt": 0.002, "record_every": 5},
}
# Kv = 400 is outside RK4's region at 2 ms: the step check refuses it (StepSizeError)
GAINS = {"controller.kp": [900.0, 1600.0], "controller.kv": [40.0, 80.0, 400.0]}
REL = 1e-9
ABS = 1e-12
"""Floor in each column's unit: the batched rows take the reference from the Python evaluator,
the one-at-a-time ones from the kernel, which differ by an ulp at some samples (1.1e-16 rad).
Computed torque's tracking errors are ~1e-6 deg, where REL is below one ulp of the angles."""


def _spec(axes: dict[str, Any], base: dict[str, Any] | None = None, **sweep: Any) -> Any:
    return {"sweep": {"name": "g", **sweep}, "base": base or BASE, "axes": axes}


def _close(a: Any, b: Any) -> None:
    """Every column but wall_time: floats to REL relative or ABS (NaN where NaN), the rest
    exactly."""
    a, b = a.drop(columns="wall_time"), b.drop(columns="wall_time")
    assert list(a.columns) == list(b.columns)
    for col in a.columns:
        x, y = a[col], b[col]
        if x.dtype.kind == "f":
            xv, yv = x.to_numpy(float), y.to_numpy(float)
            assert np.array_equal(np.isnan(xv), np.isnan(yv)), col
            ok = ~np.isnan(xv)
            np.testing.assert_allclose(xv[ok], yv[ok], rtol=REL, atol=ABS, err_msg=col)
        else:
            assert x.equals(y), col


@pytest.fixture(scope="module")
def one_at_a_time(tmp_path_factory: pytest.TempPathFactory) -> Any:
    out = tmp_path_factory.mktemp("single")
    return run_sweep(_spec(GAINS, trajectories=3), out, backend="serial", batched=False)


def test_batched_sweep_gives_the_one_at_a_time_table(one_at_a_time: Any, tmp_path: Path) -> None:
    out = tmp_path / "b"
    df = run_sweep(_spec(GAINS, trajectories=3), out, backend="serial")
    _close(df, one_at_a_time)
    ok = df[df["status"] == "ok"]
    assert len(ok) == 4 and (ok["kernel"] == "compiled").all()
    assert ok["cycle_peak_motor_torque_mean:right_knee"].notna().all()  # the actuator's side
    assert ok["lyapunov_V0"].notna().all() and ok["lyapunov_identity_error"].notna().all()
    failed = df[df["status"] == "failed"]
    assert failed["controller.kv"].tolist() == [400.0, 400.0]
    assert set(failed["error_type"]) == {"StepSizeError"}
    # the 4 runs the checks let through went batched; the 2 refused ones through simulate
    paths = df.attrs["paths"]
    assert paths[BATCHED] == 4 and sum(paths.values()) == 6
    assert one_at_a_time.attrs["paths"] == {"one at a time (batched=False)": 6}
    assert "batched kernel: 4 of 6 runs" in format_summary(df)


def test_batched_trajectories_equal_the_one_at_a_time_ones(tmp_path: Path) -> None:
    spec = _spec({"controller.kp": [900.0, 1600.0, 2500.0]}, trajectories=3)
    run_sweep(spec, tmp_path / "b", backend="serial")
    run_sweep(spec, tmp_path / "s", backend="serial", batched=False)
    keys = load_sweep(tmp_path / "b")["key"]
    for key in keys:
        with (
            np.load(tmp_path / "b" / "trajectories" / f"{key}.npz") as a,
            np.load(tmp_path / "s" / "trajectories" / f"{key}.npz") as b,
        ):
            assert set(a.files) == set(b.files)
            for name in ("t", "q", "v", "tau", "q_des", "error"):
                np.testing.assert_allclose(a[name], b[name], rtol=REL, atol=1e-12, err_msg=name)


def test_diverging_runs_fail_alike_on_both_paths(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """With the step check patched out of both paths, Kv = 400 at 2 ms is integrated and
    diverges: the same DivergenceError row (time, joint, partial result's last sample)."""
    from biped_pin.control import stability
    from biped_pin.sim import closed_loop

    def no_check(*args: Any, **kwargs: Any) -> None:
        return None

    monkeypatch.setattr(stability, "check_rk4_step", no_check)
    monkeypatch.setattr(closed_loop, "check_rk4_step", no_check)
    spec = _spec({"controller.kv": [40.0, 400.0, 450.0]})
    a = run_sweep(spec, tmp_path / "b", backend="serial")
    b = run_sweep(spec, tmp_path / "s", backend="serial", batched=False)
    _close(a, b)
    assert a["status"].tolist() == ["ok", "failed", "failed"]
    assert set(a["error_type"][1:]) == {"DivergenceError"}
    assert a["error"][1:].str.contains("diverged at t = ").all()
    assert a.attrs["paths"] == {BATCHED: 3}


def test_interrupted_batched_sweep_resumes_to_the_same_table(
    one_at_a_time: Any, tmp_path: Path
) -> None:
    out = tmp_path / "r"
    seen: list[int] = []

    def stop(row: Any) -> None:
        seen.append(row["run_index"])
        if len(seen) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(_spec(GAINS, trajectories=3), out, backend="serial", on_row=stop)
    assert load_sweep(out)["run_index"].tolist() == [0, 1, 2]
    rerun: list[int] = []
    df = run_sweep(
        _spec(GAINS, trajectories=3),
        out,
        backend="serial",
        resume=True,
        on_row=lambda r: rerun.append(r["run_index"]),
    )
    assert rerun == [3, 4, 5]
    _close(df, one_at_a_time)


def test_process_pool_batched_gives_the_same_table(one_at_a_time: Any, tmp_path: Path) -> None:
    df = run_sweep(_spec(GAINS, trajectories=3), tmp_path / "p", backend="process", workers=2)
    _close(df, one_at_a_time)
    assert df.attrs["paths"][BATCHED] == 4


def test_runs_that_do_not_fit_go_one_at_a_time_with_the_reason(tmp_path: Path) -> None:
    base = {**BASE, "simulation": {**BASE["simulation"], "kernel": "pinocchio"}}
    df = run_sweep(_spec({"controller.kp": [900.0, 1600.0]}, base), backend="serial")
    assert df.attrs["paths"] == {"kernel 'pinocchio' asked for": 2}
    assert (df["kernel"] == "pinocchio").all()
    bolt = {**BASE, "model": {"robot": "bolt"}, "controller": {"kv": 1.0}}
    bolt.pop("actuator")
    df = run_sweep(_spec({"controller.kp": [20.0, 30.0]}, bolt), backend="serial")
    (why,) = df.attrs["paths"]
    assert why.startswith("the closed form does not apply") and set(df["status"]) == {"ok"}


def test_chunks_group_runs_that_differ_in_their_gains_only() -> None:
    spec = SweepSpec.from_dict(
        _spec({"gait.period": [0.6, 0.7], "controller.kp": [400.0, 900.0, 1600.0, 2500.0, 3600.0]})
    )
    tasks = [RunTask(r.index, r.key, r.case, r.config.to_dict(), r.scale) for r in spec.runs]
    chunks = plan_chunks(spec.runs, tasks, batched=True, capacity=1)
    # two groups of 5 (one per period), cut in chunks of ceil(5 / 2) = 3 and 2
    assert [[t.index for t in c.tasks] for c in chunks] == [[0, 1, 2], [3, 4], [5, 6, 7], [8, 9]]
    assert all(c.batched for c in chunks)
    periods = {tuple(spec.runs[t.index].config.gait.period for t in c.tasks) for c in chunks}
    assert all(len(set(p)) == 1 for p in periods)
    alone = plan_chunks(spec.runs, tasks, batched=False, capacity=1)
    assert alone == [RunChunk((t,), False, "one at a time (batched=False)") for t in tasks]


def test_dask_local_batched_gives_the_same_table(one_at_a_time: Any, tmp_path: Path) -> None:
    pytest.importorskip("distributed")
    df = run_sweep(_spec(GAINS, trajectories=3), tmp_path / "d", backend="dask-local", workers=2)
    _close(df, one_at_a_time)
    assert df.attrs["paths"][BATCHED] == 4


def test_zoh_saturated_and_computed_torque_runs_batched_alike(tmp_path: Path) -> None:
    """Torque held over 2 steps and clipped at the URDF limits (the paper's gains hit them in
    the transitions: saturation counted on the recorded samples), and computed torque."""
    sim = {**BASE["simulation"], "control": "zoh", "control_period": 0.002, "saturate": True}
    base = {**BASE, "simulation": {**sim, "dt": 0.001}}
    spec = _spec({"controller.kp": [900.0, 1600.0], "controller.kv": [20.0, 40.0]}, base)
    a = run_sweep(spec, tmp_path / "b", backend="serial")
    b = run_sweep(spec, tmp_path / "s", backend="serial", batched=False)
    _close(a, b)
    assert a.attrs["paths"] == {BATCHED: 4}
    assert (a["saturation_count"] > 0).any()
    ct = {**BASE, "controller": {"kind": "computed-torque"}}
    spec = _spec({"controller.kp": [400.0, 900.0], "controller.kv": [40.0]}, ct)
    a = run_sweep(spec, tmp_path / "cb", backend="serial")
    b = run_sweep(spec, tmp_path / "cs", backend="serial", batched=False)
    _close(a, b)
    assert a.attrs["paths"] == {BATCHED: 2}


def test_cli_states_the_paths_and_one_at_a_time_forces_simulate(
    tmp_path: Path, capsys: Any
) -> None:
    from biped_pin.cli import main

    spec = tmp_path / "s.toml"
    spec.write_text(
        "[base.gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
        "[base.simulation]\ndt = 0.002\nrecord_every = 5\n"
        "[base.actuator]\ngear_ratio = 100.0\nrotor_inertia = 5e-6\n"
        "[axes]\n'controller.kv' = [40.0, 80.0, 400.0]\n"
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "b"), "--workers", "1"]) == 0
    text = capsys.readouterr()
    assert "simulated s per wall s" in text.out
    assert (
        "batched kernel: 2 of 3 runs; through simulate one at a time: refused by simulate's "
        "checks (its error recorded): 1" in text.out
    )
    assert "2 batched)" in text.err  # the progress line
    out = tmp_path / "s"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--one-at-a-time"]) == 0
    text = capsys.readouterr()
    assert "batched kernel: 0 of 3 runs; through simulate one at a time: one at a time" in text.out
    _close(load_sweep(tmp_path / "b"), load_sweep(out))
