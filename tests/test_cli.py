"""The command line: the main job writes its files, bad input is one line and exit code 2."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from biped_pin.cli import main
from biped_pin.sim.result import SimulationResult


def test_simulate_writes_every_output(tmp_path, capsys) -> None:
    out = tmp_path / "run"
    code = main(["simulate", "--cycles", "1", "--out", str(out), "--quiet", "--no-report"])
    assert code == 0
    for name in ("results.npz", "summary.csv", "summary.json", "config.json"):
        assert (out / name).stat().st_size > 0
    for stem in ("fig7_right", "fig7_left", "torques", "lyapunov"):
        for ext in ("png", "svg"):
            assert (out / f"{stem}.{ext}").stat().st_size > 1000
    assert (out / "fig7_right.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert b"<svg" in (out / "torques.svg").read_bytes()[:500]
    table = capsys.readouterr().out
    assert "RMS err [deg]" in table and "right_knee" in table
    summary = json.loads((out / "summary.json").read_text())
    result = SimulationResult.from_npz(out / "results.npz")
    knee = next(j for j in summary["joints"] if j["role"] == "right_knee")
    e = result.error[:, result.index("right_knee")]
    assert knee["peak_error_deg"] == pytest.approx(np.degrees(np.abs(e).max()))
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["gait"]["cycles"] == 1 and len(cfg["digest"]) == 16


def test_options_override_the_config_file(tmp_path) -> None:
    cfg = tmp_path / "run.toml"
    cfg.write_text(
        "[controller]\nkp = 900.0\nkv = 60.0\n[gait]\ncycles = 1\n"
        "[actuator]\ngear_ratio = 100.0\nrotor_inertia = 5e-6\n"
    )
    out = tmp_path / "o"
    assert (
        main(
            [
                "simulate",
                "--config",
                str(cfg),
                "--kv",
                "70",
                "--out",
                str(out),
                "--quiet",
                "--no-figures",
                "--no-report",
            ]
        )
        == 0
    )
    info = SimulationResult.from_npz(out / "results.npz").info
    assert info.kp[0][0] == 900.0 and info.kv[0][0] == 70.0


@pytest.mark.parametrize(
    ("argv", "match"),
    [
        (["simulate", "--dt", "0.01"], "outside RK4's stability region"),
        (["simulate", "--kp", "-3"], "must be > 0"),
        (["simulate", "--robot", "atlas"], "robot 'atlas' is not shipped; choose one of"),
        (["simulate", "--urdf", "/nonexistent.urdf"], "does not exist"),
        (["check", "--samples", "0"], "--samples: 0 is outside [1, 100000]"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(tmp_path, capsys, argv, match) -> None:
    code = main([*argv, "--out", str(tmp_path / "x")] if argv[0] == "simulate" else argv)
    err = capsys.readouterr().err
    assert code == 2
    assert match in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_output_path_that_is_a_file(tmp_path, capsys) -> None:
    target = tmp_path / "file"
    target.write_text("keep me")
    assert main(["simulate", "--out", str(target), "--quiet"]) == 2
    assert "is a file, not a folder" in capsys.readouterr().err
    assert target.read_text() == "keep me"


def test_debug_shows_the_traceback(tmp_path) -> None:
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "biped_pin.cli",
            "--debug",
            "simulate",
            "--dt",
            "-1",
            "--out",
            str(tmp_path),
        ],
        capture_output=True,
        text=True,
        check=False,
    )
    assert proc.returncode != 0 and "Traceback" in proc.stderr and "dt = -1.0" in proc.stderr


def test_the_program_ends_with_its_output_and_exit_code(tmp_path) -> None:
    """The program skips the interpreter's teardown (biped_pin._gc.end_process): everything it
    printed to a pipe arrives, the files are complete, the exit status is the command's."""
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "biped_pin.cli", "simulate", "--quiet", "--no-figures",
           "--no-report", "--cycles", "1", "--out", str(out)]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    assert proc.returncode == 0, proc.stderr
    last = proc.stdout.rstrip("\n").splitlines()[-1]
    names = sorted(p.name for p in out.iterdir() if not p.name.startswith("."))
    assert last == f"wrote {len(names)} files to {out}: {', '.join(names)}"
    import json

    assert json.loads((out / "summary.json").read_text())  # complete JSON
    proc = subprocess.run([*cmd[:-1], str(out)], capture_output=True, text=True, check=False)
    assert proc.returncode == 2 and proc.stderr.count("\n") == 1 and "error" in proc.stderr


def test_check_passes_on_shipped_and_third_party_robots(capsys) -> None:
    for argv in (["check", "--samples", "10"], ["check", "--robot", "talos", "--samples", "5"]):
        assert main(argv) == 0
        out = capsys.readouterr().out
        assert "all checks passed" in out
    assert main(["check", "--samples", "5"]) == 0
    assert "closed form (paper) = Pinocchio" in capsys.readouterr().out


def test_gait_command_writes_csv_and_plot(tmp_path) -> None:
    assert main(["gait", "--out", str(tmp_path)]) == 0
    csv = next(tmp_path.glob("*.csv")).read_text().splitlines()
    assert len(csv) > 100
    assert any(p.suffix == ".png" and p.stat().st_size > 1000 for p in tmp_path.iterdir())


def test_simulate_a_subject_behind_an_actuator_then_report(tmp_path) -> None:
    """--mass/--height scale the shipped biped, --gear-ratio/--rotor-inertia add J N^2; the run
    records both, and `report` rebuilds that model from the results (same fingerprint)."""
    import biped_pin
    from biped_pin.viz.results import model_for_result

    out = tmp_path / "o"
    args = ["simulate", "--mass", "50", "--height", "1.55", "--gear-ratio", "100"]
    args += ["--rotor-inertia", "5e-6", "--cycles", "1", "--out", str(out), "--quiet"]
    assert main([*args, "--no-figures", "--no-report"]) == 0
    result = SimulationResult.from_npz(out / "results.npz")
    assert result.info.subject == {"mass": 50.0, "height": 1.55}
    assert result.info.actuator["right_ankle"] == {
        "gear_ratio": 100.0,
        "rotor_inertia": 5e-6,
        "efficiency": 1.0,
    }
    expected = biped_pin.load_model(
        subject=biped_pin.Subject(50.0, 1.55), actuator=biped_pin.Actuator(100.0, 5e-6)
    )
    assert result.info.model_fingerprint == expected.fingerprint
    assert model_for_result(result).fingerprint == expected.fingerprint
    assert main(["report", str(out), "-o", str(tmp_path / "r.html")]) == 0


def test_bad_subject_on_the_command_line_is_one_line(tmp_path, capsys) -> None:
    assert main(["simulate", "--height", "175", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "height 175.0 [m] is outside 1..2.2" in err[0]


def test_motor_limits_flag_the_samples_outside_the_envelope(tmp_path, capsys) -> None:
    """--torque-limit/--speed-limit: the summary counts the steady-cycle samples with
    |tau| / N > torque limit or N |v| > speed limit (efficiency 1), recounted here from the
    results file; the operating-point figure is written."""
    out = tmp_path / "o"
    args = ["simulate", "--gear-ratio", "100", "--rotor-inertia", "5e-6", "--cycles", "1"]
    args += ["--torque-limit", "0.3", "--speed-limit", "400", "--out", str(out), "--quiet"]
    assert main([*args, "--no-report"]) == 0
    assert "motor envelope: 6 joint(s) outside; worst" in capsys.readouterr().out
    assert (out / "actuator_envelope.png").stat().st_size > 10_000
    result = SimulationResult.from_npz(out / "results.npz")
    motor = {m["role"]: m for m in json.loads((out / "summary.json").read_text())["motor"]}
    g = result.info.gait
    steady = (result.t >= g.cycle_start) & (result.t <= g.cycle_end)
    for role, m in motor.items():
        j = result.index(role)
        over_t = np.abs(result.tau[steady, j]) / 100.0 > 0.3
        over_s = 100.0 * np.abs(result.v[steady, j]) > 400.0
        e = m["envelope"]
        assert (e["torque"], e["speed"]) == (over_t.sum(), over_s.sum()), role
        assert e["either"] == (over_t | over_s).sum() and e["samples"] == steady.sum()
    assert motor["right_hip"]["envelope"]["torque"] > 0  # 49 N m / 100 > 0.3 N m


def test_bad_motor_limit_is_one_line(tmp_path, capsys) -> None:
    args = ["simulate", "--gear-ratio", "100", "--rotor-inertia", "5e-6"]
    assert main([*args, "--torque-limit", "-1", "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "torque_limit -1.0 must be finite and > 0 [N m]" in err[0]
