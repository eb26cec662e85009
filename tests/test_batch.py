"""Batch runner: spec expansion, perturbation physics, table/resume, serial = process pool."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

pytest.importorskip("pyarrow")
pytest.importorskip("pandas")

import biped_pin
from biped_pin.batch import SweepSpec, check_runs, load_spec, load_sweep, run_sweep
from biped_pin.batch.perturb import scale_model
from biped_pin.batch.sweep import format_summary
from biped_pin.cli import main
from biped_pin.dynamics.rigid_body import forward_kinematics, gravity
from biped_pin.errors import ConfigError, SweepError

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# Short runs: 0.8 s of gait at dt = 2 ms, every 5th step recorded; the Pinocchio kernel so the
# tests do not depend on (or pay for) the compiled one.
BASE: dict[str, Any] = {
    # the paper's gains (Kv up to 80) at dt = 2 ms need a geared actuator's armature (0.05)
    "actuator": {"gear_ratio": 100.0, "rotor_inertia": 5e-6},
    "gait": {"cycles": 1, "period": 0.6, "transition_time": 0.1},
    "simulation": {"dt": 0.002, "record_every": 5, "kernel": "pinocchio"},
}
_ACTUATOR_TOML = "[base.actuator]\ngear_ratio = 100.0\nrotor_inertia = 5e-6\n"


def _spec(axes: dict[str, Any], **sweep: Any) -> dict[str, Any]:
    return {"sweep": {"name": "t", **sweep}, "base": BASE, "axes": axes}


def _same(a: Any, b: Any) -> None:
    """Tables equal in every column but the wall time (exact floats); a difference names the
    column and, for each run that differs, its status, error type and error on both sides
    (a run lost to a worker shows as WorkerLost there)."""
    a, b = a.drop(columns="wall_time"), b.drop(columns="wall_time")
    assert list(a.columns) == list(b.columns)
    assert list(a["run_index"]) == list(b["run_index"]), (
        list(a["run_index"]),
        list(b["run_index"]),
    )
    for col in a.columns:
        if not a[col].equals(b[col]):
            differ = [i for i in range(len(a)) if repr(a[col].iloc[i]) != repr(b[col].iloc[i])]
            why = {
                int(a["run_index"].iloc[i]): [
                    (t["status"].iloc[i], t["error_type"].iloc[i], t["error"].iloc[i])
                    for t in (a, b)
                ]
                for i in differ
            }
            raise AssertionError(f"column {col!r} differs in runs {why}")


# -- expansion -----------------------------------------------------------------------------


def test_grid_counts_order_and_cases() -> None:
    spec = SweepSpec.from_dict(
        _spec({"controller.kp": [400.0, 900.0, 1600.0], "controller": {"kv": [20.0, 40.0]}})
    )
    assert len(spec.runs) == 6
    got = [(r.params["controller.kp"], r.params["controller.kv"]) for r in spec.runs]
    assert got == [(kp, kv) for kp in (400.0, 900.0, 1600.0) for kv in (20.0, 40.0)]
    assert [r.index for r in spec.runs] == list(range(6))
    assert len({r.key for r in spec.runs}) == 6
    assert spec.runs[0].key == spec.runs[0].config.digest()  # unperturbed: the config digest
    data = _spec({"controller.kv": {"low": 10.0, "high": 40.0, "num": 4}})
    data["cases"] = [
        {"label": "a", "gait.period": 0.6},
        {"label": "b", "gait": {"period": 0.7}, "scale.mass.all": 1.5},
    ]
    spec = SweepSpec.from_dict(data)
    assert len(spec.runs) == 8
    assert [r.params["controller.kv"] for r in spec.runs[:4]] == [10.0, 20.0, 30.0, 40.0]
    assert [r.case for r in spec.runs] == ["a"] * 4 + ["b"] * 4
    assert spec.runs[4].config.gait.period == 0.7
    assert spec.runs[4].scale == {"mass": {"all": 1.5}} and spec.runs[0].scale == {}
    assert spec.runs[4].params["scale.mass.all"] == 1.5


@pytest.mark.parametrize("mode", ["random", "lhs"])
def test_random_and_lhs_are_seeded_counted_and_in_range(mode: str) -> None:
    axes = {
        "controller.kp": {"low": 400.0, "high": 1600.0},
        "controller.kv": {"low": 10.0, "high": 80.0, "log": True},
        "scale.length.shank": {"low": 0.9, "high": 1.1},
    }

    def draw(seed: int) -> np.ndarray:
        spec = SweepSpec.from_dict(_spec(axes, mode=mode, seed=seed, count=9))
        assert len(spec.runs) == 9
        return np.array([[r.params[a] for a in axes] for r in spec.runs])

    a, b, c = draw(7), draw(7), draw(8)
    assert np.array_equal(a, b) and not np.array_equal(a, c)
    lo, hi = np.array([400.0, 10.0, 0.9]), np.array([1600.0, 80.0, 1.1])
    assert np.all((a >= lo) & (a <= hi))
    if mode == "lhs":  # one sample per stratum on every axis
        u = (a - lo) / (hi - lo)
        u[:, 1] = np.log(a[:, 1] / 10.0) / np.log(8.0)
        for j in range(3):
            assert sorted(np.floor(u[:, j] * 9).astype(int).tolist()) == list(range(9))


def test_random_choices_from_lists_are_deduplicated() -> None:
    spec = SweepSpec.from_dict(
        _spec({"controller.kv": [20.0, 40.0]}, mode="random", seed=1, count=30)
    )
    assert sorted(r.params["controller.kv"] for r in spec.runs) == [20.0, 40.0]


@pytest.mark.parametrize(
    ("axes", "sweep", "needle"),
    [
        ({"controller.kpp": [1.0]}, {}, "controller.kpp"),
        ({"motor.kp": [1.0]}, {}, "motor.kp"),
        ({"controller.kp.right_hip": [1.0]}, {}, "controller.kp.right_hip"),
        ({"scale.weight.all": [1.0]}, {}, "scale.weight.all"),
        ({"scale.mass.elbow": [1.0]}, {}, "elbow"),
        ({"controller.kp": []}, {}, "empty"),
        ({"controller.kp": ["stiff"]}, {}, "'stiff'"),
        ({"gait.cycles": [1.5]}, {}, "1.5"),
        ({"simulation.integrator": ["euler"]}, {}, "euler"),
        ({"scale.mass.all": [-1.0]}, {}, "-1.0"),
        ({"controller.kp": 5.0}, {}, "controller.kp"),
        ({"controller.kp": {"low": 5.0, "high": 1.0, "num": 3}}, {}, "low < high"),
        ({"controller.kp": {"low": 1.0, "high": 5.0}}, {}, "num"),
        ({"controller.kp": {"low": 1.0, "high": 5.0}}, {"mode": "random"}, "seed"),
        ({"controller.kp": [1.0]}, {"mode": "sobol"}, "sobol"),
        ({"controller.kp": [1.0]}, {"seeds": 3}, "seeds"),
    ],
)
def test_bad_specs_name_the_value(axes: dict[str, Any], sweep: dict[str, Any], needle: str) -> None:
    with pytest.raises(SweepError, match=None) as info:
        SweepSpec.from_dict(_spec(axes, **sweep))
    assert needle in str(info.value)


def test_model_level_errors_stop_the_sweep_before_any_run(tmp_path: Path) -> None:
    rows: list[Any] = []
    bad = [
        ({"model.robot": ["biped", "atlas"]}, "atlas"),
        ({"controller.kp": [{"right_hip": 100.0}]}, "missing joints"),
        ({"model.robot": ["bolt"], "scale.mass.right_foot": [2.0]}, "right_ankle"),
    ]
    for axes, needle in bad:
        with pytest.raises(SweepError, match=needle):
            run_sweep(_spec(axes), tmp_path / "out", backend="serial", on_row=rows.append)
    assert rows == [] and not (tmp_path / "out").exists()


# -- perturbation physics -------------------------------------------------------------------


@pytest.mark.parametrize("robot", ["biped", "bolt", "talos", "human"])
def test_mass_scale_two_doubles_gravity_torques_exactly(robot: str, rng: Any) -> None:
    bm = biped_pin.load_robot(robot)
    heavy = scale_model(bm, {"mass": {"all": 2.0}})
    assert heavy.fingerprint != bm.fingerprint
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, bm.nq)
        assert np.array_equal(gravity(heavy, q), 2.0 * gravity(bm, q))
    q = rng.uniform(-1.0, 1.0, bm.nq)  # the nominal model is untouched
    assert np.array_equal(gravity(bm, q), gravity(biped_pin.load_robot(robot), q))


def test_length_scale_moves_the_toe_by_the_factor(biped: Any, rng: Any) -> None:
    long = scale_model(biped, {"length": {"all": 1.3}})
    foot = scale_model(biped, {"length": {"foot": 0.5}})
    for _ in range(5):
        q = rng.uniform(-1.0, 1.0, biped.nq)
        p0, p1, p2 = (forward_kinematics(m, q) for m in (biped, long, foot))
        for side in ("right", "left"):
            hip = p0[side]["hip"]
            np.testing.assert_allclose(p1[side]["hip"], hip, atol=1e-15)
            for point in ("knee", "ankle", "toe"):
                np.testing.assert_allclose(
                    p1[side][point] - hip, 1.3 * (p0[side][point] - hip), atol=1e-12
                )
            np.testing.assert_allclose(p2[side]["ankle"], p0[side]["ankle"], atol=1e-15)
            np.testing.assert_allclose(
                p2[side]["toe"] - p0[side]["ankle"],
                0.5 * (p0[side]["toe"] - p0[side]["ankle"]),
                atol=1e-12,
            )


def test_length_and_inertia_scales_act_on_the_named_body_only(biped: Any) -> None:
    jid = biped.roles["right_knee"].joint_id
    other = biped.roles["left_knee"].joint_id
    s = scale_model(biped, {"length": {"right_shank": 1.2}, "inertia": {"knee": 3.0}})
    a, b = biped.model.inertias[jid], s.model.inertias[jid]
    assert b.mass == a.mass
    np.testing.assert_allclose(b.lever, 1.2 * a.lever, rtol=1e-15)
    np.testing.assert_allclose(b.inertia, 3.0 * 1.44 * a.inertia, rtol=1e-14)
    c = s.model.inertias[other]
    assert c.mass == biped.model.inertias[other].mass
    np.testing.assert_allclose(c.inertia, 3.0 * biped.model.inertias[other].inertia, rtol=1e-15)
    with pytest.raises(ConfigError, match="unknown"):
        scale_model(biped, {"mass": {"elbow": 2.0}})
    assert scale_model(biped, {"mass": {"all": 1.0}}) is biped
    q = pin.neutral(biped.model)
    spun = scale_model(biped, {"inertia": {"all": 5.0}})
    assert np.array_equal(gravity(spun, q), gravity(biped, q))


# -- running, table, resume ------------------------------------------------------------------


GAINS = {"controller.kp": [900.0, 1600.0], "controller.kv": [40.0, 80.0, 400.0]}


@pytest.fixture(scope="module")
def serial_table(tmp_path_factory: pytest.TempPathFactory) -> Any:
    out = tmp_path_factory.mktemp("serial")
    return run_sweep(_spec(GAINS), out, backend="serial")


def test_serial_sweep_rows_and_recorded_failures(serial_table: Any) -> None:
    df = serial_table
    assert len(df) == 6 and df["run_index"].tolist() == list(range(6))
    failed = df[df["status"] == "failed"]
    assert failed["controller.kv"].tolist() == [400.0, 400.0]  # outside RK4's region at 2 ms
    assert set(failed["error_type"]) == {"StepSizeError"}
    assert failed["error"].str.contains("stability region").all()
    ok = df[df["status"] == "ok"]
    assert ok["max_rms_error_deg"].notna().all() and (ok["nq"] == 6).all()
    assert (ok["max_peak_torque"] >= ok["peak_torque:right_hip"]).all()
    assert (ok["kernel"] == "pinocchio").all()
    # higher Kp tracks better at equal Kv
    rms = ok.set_index(["controller.kp", "controller.kv"])["max_rms_error_deg"]
    assert rms[1600.0, 40.0] < rms[900.0, 40.0]
    cfg = json.loads(df["config"].iloc[0])
    assert cfg["controller"]["kp"] == 900.0 and cfg["scale"] == {}


def test_a_sweep_states_its_simulated_seconds_per_wall_second(serial_table: Any) -> None:
    """The aggregate throughput: the simulated time of the finished runs over the sweep's
    wall time (serial: at least the runs' own wall times one after another)."""
    df = serial_table
    ok = df[df["status"] == "ok"]
    assert df.attrs["simulated_s"] == pytest.approx(float(ok["duration"].sum()), rel=1e-12)
    assert df.attrs["wall_s"] >= float(df["wall_time"].sum())
    rate = df.attrs["simulated_s"] / df.attrs["wall_s"]
    assert df.attrs["sim_s_per_wall_s"] == pytest.approx(rate, rel=1e-12)
    assert f"{rate:.4g} simulated s per wall s" in format_summary(df)


def test_process_pool_gives_the_same_table(
    serial_table: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The same table; the driver runs the first run itself (so it compiles or loads the
    kernel and writes numba's cache before the workers start: they load it) and only it."""
    from biped_pin.batch import sweep, worker

    here: list[int] = []

    def execute(task: Any) -> Any:
        here.append(task.index)
        return worker.execute(task)

    monkeypatch.setattr(sweep, "execute", execute)
    df = run_sweep(_spec(GAINS), tmp_path / "pool", backend="process", workers=2)
    _same(df, serial_table)
    assert here == [0], (here, df.attrs["paths"])


def test_a_pool_process_killed_mid_sweep_loses_no_row(
    serial_table: Any, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    psutil = pytest.importorskip("psutil")
    from biped_pin.batch.backends import PoolBackend

    killed: list[int] = []
    lost: list[int] = []
    restart = PoolBackend._restart

    def spy(self: PoolBackend, generation: int) -> None:
        lost.append(generation)
        restart(self, generation)

    monkeypatch.setattr(PoolBackend, "_restart", spy)

    def kill_a_pool_process(row: Any) -> None:
        if killed:
            return
        for child in psutil.Process().children():
            if "spawn_main" in " ".join(child.cmdline()):
                killed.append(child.pid)
                os.kill(child.pid, signal.SIGKILL)
                return

    df = run_sweep(
        _spec(GAINS), tmp_path / "pool", backend="process", workers=2, on_row=kill_a_pool_process
    )
    assert killed and lost  # the pool broke, its runs were resubmitted to a new one
    _same(df, serial_table)


def test_interrupted_sweep_is_readable_and_resume_runs_only_the_missing(
    serial_table: Any, tmp_path: Path
) -> None:
    out = tmp_path / "sweep"
    seen: list[int] = []

    def stop_after_two(row: Any) -> None:
        seen.append(row["run_index"])
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_sweep(_spec(GAINS), out, backend="serial", on_row=stop_after_two)
    part = load_sweep(out)
    assert part["run_index"].tolist() == [0, 1]
    with pytest.raises(SweepError, match="--resume"):
        run_sweep(_spec(GAINS), out, backend="serial")
    rerun: list[int] = []
    df = run_sweep(
        _spec(GAINS),
        out,
        backend="serial",
        resume=True,
        on_row=lambda r: rerun.append(r["run_index"]),
    )
    assert rerun == [2, 3, 4, 5]
    _same(df, serial_table)
    again: list[int] = []
    run_sweep(_spec(GAINS), out, resume=True, backend="serial", on_row=lambda r: again.append(1))
    assert again == []
    retried: list[int] = []
    run_sweep(
        _spec(GAINS),
        out,
        resume=True,
        retry_failed=True,
        backend="serial",
        on_row=lambda r: retried.append(r["run_index"]),
    )
    assert retried == [2, 5]  # the two StepSizeError runs
    assert len(load_sweep(out)) == 6


def test_resume_with_another_spec_is_refused(serial_table: Any, tmp_path: Path) -> None:
    out = tmp_path / "s"
    run_sweep(_spec({"controller.kp": [900.0]}), out, backend="serial")
    with pytest.raises(SweepError, match=r"spec digest .*differs in: axes"):
        run_sweep(_spec({"controller.kp": [901.0]}), out, backend="serial", resume=True)


def test_killed_process_leaves_every_finished_row_and_resume_completes(tmp_path: Path) -> None:
    spec_path = tmp_path / "spec.toml"
    spec_path.write_text(
        "[sweep]\nname = 'kill'\n"
        "[base.gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
        "[base.simulation]\ndt = 0.002\nrecord_every = 5\nkernel = 'pinocchio'\n"
        + _ACTUATOR_TOML
        + "[axes]\n'controller.kp' = "
        "[700.0, 900.0, 1100.0, 1300.0, 1500.0, 1700.0, 1900.0, 2100.0]\n"
    )
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "biped_pin.cli", "sweep", str(spec_path), "--out", str(out)]
    proc = subprocess.Popen([*cmd, "--workers", "1", "--quiet"], stdout=subprocess.DEVNULL)
    journal = out / "journal.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if journal.is_file() and journal.read_text().count("\n") >= 2:
            break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    finished = load_sweep(out)
    assert 2 <= len(finished) < 8 and (finished["status"] == "ok").all()
    rerun: list[int] = []
    df = run_sweep(
        load_spec(spec_path), out, resume=True, backend="serial", on_row=lambda r: rerun.append(1)
    )
    assert len(rerun) == 8 - len(finished)
    assert df["run_index"].tolist() == list(range(8)) and (df["status"] == "ok").all()


def test_trajectories_are_decimated_npz_per_run(tmp_path: Path) -> None:
    df = run_sweep(_spec({"controller.kv": [40.0, 80.0]}, trajectories=4), tmp_path, workers=1)
    for key, samples in zip(df["key"], df["samples"], strict=True):
        with np.load(tmp_path / "trajectories" / f"{key}.npz") as npz:
            assert npz["q"].shape == (-(-samples // 4), 6)
            assert list(npz["joint_names"]) == list(biped_pin.load_model().joint_names)


def test_robots_example_completes_with_no_failure() -> None:
    spec = load_spec(EXAMPLES / "sweep_robots.toml")
    assert {r.params["model.robot"] for r in spec.runs} == {"biped", "bolt", "talos", "human"}
    base = {k: v for k, v in BASE.items() if k != "actuator"}  # biped and human name their own
    data = {"sweep": {"name": "robots"}, "base": base, "axes": {"scale.mass.all": [1.0, 1.25]}}
    import tomllib

    data["cases"] = tomllib.loads((EXAMPLES / "sweep_robots.toml").read_text())["cases"]
    df = run_sweep(data, backend="serial")
    assert len(df) == 8 and (df["status"] == "ok").all(), df[["case", "error"]]
    assert df.groupby("case")["nq"].first().to_dict() == {
        "biped": 6,
        "bolt": 4,
        "human": 6,
        "talos": 6,
    }
    bolt = df[df["case"] == "bolt"]
    assert bolt["rms_error_deg:right_ankle"].isna().all()
    heavy = df[df["scale.mass.all"] == 1.25].set_index("case")["max_rms_torque"]
    light = df[df["scale.mass.all"] == 1.0].set_index("case")["max_rms_torque"]
    assert (heavy > light).all()


def test_cli_sweep_dry_run_run_and_errors(tmp_path: Path, capsys: Any) -> None:
    for name in ("sweep_gains.toml", "sweep_robots.toml"):
        assert main(["sweep", str(EXAMPLES / name), "--out", str(tmp_path), "--dry-run"]) == 0
    assert "12 runs" in capsys.readouterr().out
    spec = tmp_path / "s.toml"
    spec.write_text(
        "[base.gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
        "[base.simulation]\ndt = 0.002\nrecord_every = 5\nkernel = 'pinocchio'\n"
        + _ACTUATOR_TOML
        + "[axes]\n'controller.kv' = [80.0, 400.0]\n"
    )
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "1"]) == 0
    text = capsys.readouterr()
    assert "2 runs: 1 ok, 1 failed" in text.out and "StepSizeError: 1" in text.out
    assert "best by max_rms_error_deg" in text.out and "ETA" in text.err
    assert "simulated s per wall s" in text.out
    spec.write_text("[axes]\n'controller.kq' = [1.0]\n")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "p")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "controller.kq" in err
    assert check_runs(load_spec(EXAMPLES / "sweep_gains.toml")) is None


def test_worker_caches_references_per_gait_table(tmp_path: Path) -> None:
    """Rows from the worker's cached gait references = a fresh run_config of each run's own
    config (the cache is keyed by the gait table: two periods, two references)."""
    from biped_pin.run import run_config

    spec = SweepSpec.from_dict(
        _spec({"gait.period": [0.6, 0.7], "controller.kp": [900.0, 1600.0]}, mode="grid")
    )
    df = run_sweep(spec, tmp_path / "s", backend="serial").sort_values("run_index")
    assert len(df) == 4 and set(df["status"]) == {"ok"}
    for run, (_, row) in zip(spec.runs, df.iterrows(), strict=True):
        fresh = run_config(run.config).summary()
        assert row["duration"] == pytest.approx(fresh.duration, rel=1e-12)
        assert row["max_rms_error_deg"] == max(j.rms_error_deg for j in fresh.joints)
    assert df["duration"].nunique() == 2


def test_subject_mass_is_a_sweep_axis_and_torques_scale_with_it() -> None:
    """Same height, mass x k: M, C, g and the bandwidth gains all scale by k, so the motion is
    the same and every torque scales by k exactly (no armature in the human model)."""
    base = {k: v for k, v in BASE.items() if k != "actuator"}
    base = {**base, "simulation": {**base["simulation"], "dt": 0.001}}
    spec = {"sweep": {"name": "subjects"}, "base": base, "axes": {"subject.mass": [50.0, 100.0]}}
    df = run_sweep(spec, backend="serial")
    assert list(df["status"]) == ["ok", "ok"]
    light, heavy = (df[df["subject.mass"] == m].iloc[0] for m in (50.0, 100.0))
    for role in ("right_hip", "right_knee", "right_ankle"):
        ratio = heavy[f"peak_torque:{role}"] / light[f"peak_torque:{role}"]
        assert ratio == pytest.approx(2.0, rel=1e-9)
        assert heavy[f"rms_error_deg:{role}"] == pytest.approx(light[f"rms_error_deg:{role}"])
