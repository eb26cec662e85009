"""Gait-lab formats: a user's gait file in (CSV, OpenSim .mot), every run out (OpenSim .sto/.mot,
MATLAB .mat, a time-series CSV), each checked against an independent truth: analytic curves
and the spline's convergence order, the shipped table, the shipped OpenSim trial as written in
its file, and readers written here (a plain .sto parser, scipy.io.loadmat, the csv module)
with the signs worked out from docs/conventions.md by hand."""

from __future__ import annotations

import csv
import hashlib
import html
import json
import math
from pathlib import Path

import numpy as np
import pytest

from biped_pin.cli import main
from biped_pin.config import RunConfig, load_config
from biped_pin.errors import ConfigError, DataFileError
from biped_pin.gait.files import read_gait_file
from biped_pin.gait.normative import gait_reference, load_gait_table
from biped_pin.gait.trial import TrialReference, file_fit_rms, file_reference
from biped_pin.inverse.commands import example_paths
from biped_pin.run import build_reference, run_config
from biped_pin.sim.result import SimulationResult

JOINTS = ("hip", "knee", "ankle")
# docs/conventions.md, shipped biped: q = offset + sign * anatomical
SIGN = {"hip": 1.0, "knee": -1.0, "ankle": 1.0}
ANKLE_OFFSET = math.pi / 2 - 0.5116  # "pi/2 - 0.5116" (1.0592), rounded to 1e-4 there
# OpenSim (opensim_subject01/SOURCE.md): knee_angle negative in flexion, hip and ankle as ours
OSIM = {"hip": ("hip_flexion", 1.0), "knee": ("knee_angle", -1.0), "ankle": ("ankle_angle", 1.0)}


def _analytic(p: np.ndarray) -> np.ndarray:
    """Periodic hip, knee, ankle [rad] at p cycles (0..1): a few harmonics of gait size."""
    w = 2 * np.pi * p
    return np.stack(
        [
            0.35 * np.sin(w) + 0.10 * np.cos(2 * w) - 0.1,
            0.45 - 0.40 * np.cos(w) + 0.12 * np.sin(2 * w),
            0.12 * np.sin(w + 0.3) - 0.05 * np.sin(3 * w),
        ],
        axis=-1,
    )


def _write_csv(path: Path, header: list[str], names: list[str], rows: np.ndarray) -> Path:
    lines = [f"# {h}" for h in header] + [",".join(names)]
    lines += [",".join(repr(float(x)) for x in row) for row in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def _write_mot(path: Path, names: list[str], rows: np.ndarray, degrees: bool = True) -> Path:
    head = ["trial", "version=1", f"nRows={len(rows)}", f"nColumns={len(names)}"]
    head += [f"inDegrees={'yes' if degrees else 'no'}", "endheader", "\t".join(names)]
    body = ["\t".join(f"{x:.15g}" for x in row) for row in rows]
    path.write_text("\n".join(head + body) + "\n")
    return path


def _read_sto(path: Path) -> tuple[dict[str, str], dict[str, np.ndarray]]:
    """A plain OpenSim Storage parser: key=value lines up to endheader, then a table."""
    lines = path.read_text().splitlines()
    end = lines.index("endheader")
    header = dict(line.split("=", 1) for line in lines[:end] if "=" in line)
    names = lines[end + 1].split("\t")
    data = np.array([[float(x) for x in line.split("\t")] for line in lines[end + 2 :]])
    return header, {n: data[:, k] for k, n in enumerate(names)}


# -- gait files in ------------------------------------------------------------------------


def test_an_analytic_cycle_is_fitted_back_with_the_splines_sixth_order(tmp_path, human) -> None:
    pct = np.linspace(0.0, 100.0, 101)  # 1 % samples, radians, the project's names
    names = ["percent", *(f"right_{j}_angle" for j in JOINTS)]
    rows = np.column_stack([pct, _analytic(pct / 100)])
    data = read_gait_file(_write_csv(tmp_path / "a.csv", ["in_degrees = no"], names, rows))
    assert data.index_name == "percent" and data.period_file is None and data.left is None
    p = np.linspace(0.0, 1.0, 2001)
    rms = {}
    for step in (4.0, 2.0):
        ref = file_reference(human, data, period=1.0, waypoints=step)
        err = np.degrees(ref.cycle(p, 0)[0] - _analytic(p))
        rms[step] = np.sqrt(np.mean(err**2, axis=0))
        fit = file_fit_rms(ref, data)  # at the file's samples, as the run reports it
        np.testing.assert_allclose([fit[f"right_{j}"] for j in JOINTS], rms[step], rtol=0.2)
    assert np.all(rms[4.0] < 1e-4)  # the stated bound: 1e-4 deg RMS at the 4 % default
    order = np.log2(rms[4.0] / rms[2.0])  # a quintic spline converges as h^6
    assert np.all((order > 5.5) & (order < 6.7)), order
    # the left leg is the right one half a cycle later, as for the shipped tables
    q = ref(ref.cycle_start + 0.3 + np.array([0.0]))[0][0]
    q_late = ref(ref.cycle_start + 0.8 + np.array([0.0]))[0][0]
    assert q[human.index("left_hip")] == pytest.approx(q_late[human.index("right_hip")], abs=1e-12)


def test_the_shipped_table_written_as_mot_gives_the_same_reference(tmp_path, human) -> None:
    table = load_gait_table("opensim")
    period = 1.1
    osim = np.column_stack([table.hip, -table.knee, table.ankle])  # knee_angle = -flexion
    rows = np.column_stack([table.cycle_pct / 100 * period, osim])
    names = ["time", "hip_flexion_r", "knee_angle_r", "ankle_angle_r"]
    data = read_gait_file(_write_mot(tmp_path / "normal.mot", names, rows))
    assert data.period_file == pytest.approx(period, abs=1e-12)
    ours = file_reference(human, data, period=period, cycles=2)
    shipped = gait_reference(human, source="opensim", period=period, cycles=2)
    t = np.linspace(shipped.t0, shipped.t_end, 5001)
    for mine, theirs in zip(ours(t), shipped(t), strict=True):
        scale = max(1.0, float(np.abs(theirs).max()))
        assert np.abs(mine - theirs).max() <= 1e-9 * scale


def test_a_trial_cut_at_heel_strikes_averages_its_cycles(tmp_path, human) -> None:
    period, strikes = 1.2, [0.1, 1.3, 2.5, 3.7]
    t = np.arange(0.0, 3.8 + 1e-9, 0.01)  # 100 Hz
    p = (t - strikes[0]) / period
    scale = np.select([p < 1, p < 2], [0.95, 1.0], 1.05)  # cycle amplitudes 0.95, 1, 1.05
    shape = _analytic(p) - _analytic(np.zeros(1))  # zero at every heel strike: no jump
    right = shape * scale[:, None]
    left = (_analytic(p - 0.4) - _analytic(-0.4 + np.zeros(1))) * scale[:, None]
    cols = [np.degrees(s * x) for leg in (right, left) for x, s in
            zip(leg.T, [OSIM[j][1] for j in JOINTS], strict=True)]  # fmt: skip
    names = ["time", *(f"{OSIM[j][0]}_{s}" for s in "rl" for j in JOINTS)]
    data = read_gait_file(
        _write_mot(tmp_path / "trial.mot", names, np.column_stack([t, *cols])),
        heel_strikes=strikes,
    )
    assert data.period_file == pytest.approx(period, abs=1e-12)
    assert data.cycle_bounds == ((0.1, 1.3), (1.3, 2.5), (2.5, 3.7))
    grid = data.right.cycle_pct / 100  # type: ignore[union-attr]
    mean = np.degrees(_analytic(grid) - _analytic(np.zeros(1)))
    np.testing.assert_allclose(data.right.angles, mean, atol=2e-3)  # type: ignore[union-attr]
    sd = 0.05 * np.abs(mean[:, 1])  # sd of (0.95, 1, 1.05) = 0.05
    np.testing.assert_allclose(data.right.knee_sd, sd, atol=2e-3)  # type: ignore[union-attr]
    ref = file_reference(human, data, period=period)
    assert ref.left_cycle is not None  # measured phase: the file's left columns
    config = RunConfig().with_overrides(
        gait={"file": str(tmp_path / "trial.mot"), "heel_strikes": strikes, "period": "file"}
    )
    assert build_reference(config, human).period == pytest.approx(period, abs=1e-12)
    with pytest.raises(ConfigError, match=r'period = \'file\': give a number \[s\], or "file"'):
        RunConfig().with_overrides(gait={"period": "file"})  # without a file
    lmean = np.degrees(_analytic(grid - 0.4) - _analytic(-0.4 + np.zeros(1)))
    np.testing.assert_allclose(np.degrees(ref.left_cycle(grid * period, 0)[0]), lmean, atol=0.02)


def test_the_shipped_opensim_trial_runs_through_simulate(tmp_path, capsys) -> None:
    motion = example_paths()[0]
    out = tmp_path / "run"
    args = ["simulate", "--gait-file", str(motion), "--gait-mode", "trial", "--format",
            "sto,csv", "--out", str(out), "--quiet", "--no-report", "--no-figures"]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert "fit RMS at the file's samples [deg]: right hip" in printed
    assert "the file's pelvis motion not applied" in printed  # the base is fixed: said
    result = SimulationResult.from_npz(out / "results.npz")
    record = result.info.extra["gait_file"]
    assert record["sha256"] == hashlib.sha256(Path(motion).read_bytes()).hexdigest()
    assert record["mode"] == "trial" and record["columns"]["right_knee"] == "knee_angle_r"
    assert max(record["fit_rms_deg"].values()) < 0.2
    assert record["pelvis_motion_in_file"] and "pelvis_tilt" in record["unused_columns"]
    assert json.loads((out / "gait_file.json").read_text()) == record
    assert "gait file subject01_walk1_ik.mot (trial, sha256" in (out / "results.sto").read_text()
    # the desired motion, exported in OpenSim's names and signs, is the file's own motion
    header, sto = _read_sto(out / "results.sto")
    assert header["inDegrees"] == "yes"
    _, ik = _read_sto_like_opensim(Path(motion))
    start = result.info.gait.cycle_start  # where the trial's first sample (0.4 s) lies
    for name in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r", "knee_angle_l"):
        desired = np.interp(ik["time"] - 0.4 + start, sto["time"], sto[f"{name}_desired"])
        err = desired - ik[name]
        # measured: RMS 0.05-0.12 deg (the fit at 0.044 s knots), max 0.42 deg
        assert np.sqrt(np.mean(err**2)) < 0.15 and np.abs(err).max() < 0.5, name
    assert result.info.status == "complete"


def _read_sto_like_opensim(path: Path) -> tuple[dict[str, str], dict[str, np.ndarray]]:
    """The shipped .mot is whitespace-aligned: split on any whitespace."""
    lines = path.read_text().splitlines()
    end = lines.index("endheader")
    names = lines[end + 1].split()
    data = np.array([[float(x) for x in line.split()] for line in lines[end + 2 :]])
    return {}, {n: data[:, k] for k, n in enumerate(names)}


def test_trial_transitions_start_and_end_at_rest(human) -> None:
    data = read_gait_file(example_paths()[0], mode="trial")
    ref = file_reference(human, data)
    assert isinstance(ref, TrialReference) and ref.transition_time == 0.3
    q0, v0, a0 = ref(ref.t0)
    q1, v1, a1 = ref(ref.t_end)
    assert np.abs(v0).max() == 0 and np.abs(a0).max() == 0
    np.testing.assert_allclose(q0, ref(ref.cycle_start)[0], atol=1e-12)  # rest: first pose
    np.testing.assert_allclose(q1, ref(ref.cycle_end)[0], atol=1e-12)  # and the last one
    assert np.abs(v1).max() < 1e-12 and np.abs(a1).max() < 1e-12
    first = ref.anatomical(ref.cycle_start)[0]
    knee = ref.roles.index("right_knee")
    assert np.degrees(first[knee]) == pytest.approx(54.91982332, abs=0.3)  # file row 1, -(-54.9)


def _cycle_rows(n: int = 51) -> tuple[list[str], np.ndarray]:
    pct = np.linspace(0, 100, n)
    return ["percent", *(f"right_{j}_angle" for j in JOINTS)], np.column_stack(
        [pct, np.degrees(_analytic(pct / 100))]
    )


@pytest.mark.parametrize(
    ("case", "match"),
    [
        ("no_ankle", r"lacks the right leg's column\(s\) \['right_ankle_angle"),
        ("left_partial", r"lacks the left leg's column"),
        ("both_names", r"has both 'right_hip_angle' and 'hip_flexion_r'"),
        ("no_unit", r"does not say whether its angles are degrees or radians"),
        ("rad_says", r"says radians but 'right_knee_angle' reaches .* look like degrees"),
        ("deg_says", r"says degrees but every angle column spans less than"),
        ("nan", r"column 'right_knee_angle' is nan, not a finite number"),
        ("backwards", r"percent does not increase at sample 3"),
        ("coarse", r"gap of 10 % of the cycle; need samples at most 5 % apart"),
        ("not_0_100", r"percent runs from 0 to 98"),
        ("suffix", r"unknown suffix '.txt'"),
        ("missing", r"does not exist"),
    ],
)
def test_bad_gait_files_raise_one_clear_error(tmp_path, case: str, match: str) -> None:
    names, rows = _cycle_rows()
    head = ["in_degrees = yes"]
    path = tmp_path / "g.csv"
    if case == "no_ankle":
        names, rows = names[:3], rows[:, :3]
    elif case == "left_partial":
        names, rows = [*names, "left_hip_angle"], np.column_stack([rows, rows[:, 1]])
    elif case == "both_names":
        names, rows = [*names, "hip_flexion_r"], np.column_stack([rows, rows[:, 1]])
    elif case == "no_unit":
        head = []
    elif case == "rad_says":
        head = ["in_degrees = no"]
    elif case == "deg_says":
        rows[:, 1:] = np.radians(rows[:, 1:])
    elif case == "nan":
        rows[7, 2] = np.nan
    elif case == "backwards":
        rows[[2, 3]] = rows[[3, 2]]
    elif case == "coarse":
        names, rows = _cycle_rows(11)
    elif case == "not_0_100":
        rows = rows[:-1]
    elif case == "suffix":
        path = tmp_path / "g.txt"
    _write_csv(path, head, names, rows)
    target = tmp_path / "absent.csv" if case == "missing" else path
    with pytest.raises(DataFileError, match=match):
        read_gait_file(target)


def test_a_trial_read_as_one_cycle_says_how_to_cut_it(tmp_path, capsys) -> None:
    with pytest.raises(DataFileError, match=r"knee_angle_r' ends cycle 1 .*not one gait cycle"):
        read_gait_file(example_paths()[0])
    with pytest.raises(DataFileError, match=r"heel_strikes \[0.5, 2.0\] reach outside"):
        read_gait_file(example_paths()[0], heel_strikes=[0.5, 2.0])
    code = main(["simulate", "--gait-file", str(example_paths()[0]), "--out",
                 str(tmp_path / "o"), "--quiet"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "heel_strikes" in err


def test_the_toml_keys_resolve_the_file_and_check_formats(tmp_path) -> None:
    names, rows = _cycle_rows()
    _write_csv(tmp_path / "patient.csv", ["in_degrees = yes"], names, rows)
    toml = tmp_path / "run.toml"
    toml.write_text('[gait]\nfile = "patient.csv"\ncycles = 1\n[output]\nformats = ["mat"]\n')
    config = load_config(toml)
    assert config.gait.file == str(tmp_path / "patient.csv")
    assert config.output.resolved() == ("npz", "mat")
    assert config.digest() == config.with_overrides(output={"formats": ["csv"]}).digest()
    with pytest.raises(ConfigError, match=r"\[output\] formats = 'xls' is unknown"):
        RunConfig().with_overrides(output={"formats": ["xls"]})
    with pytest.raises(ConfigError, match=r"\[gait\] file_mode = 'loop' is unknown"):
        RunConfig().with_overrides(gait={"file_mode": "loop"})


# -- every run out ------------------------------------------------------------------------


@pytest.fixture(scope="module")
def run() -> SimulationResult:
    return run_config(RunConfig().with_overrides(gait={"cycles": 1}))


def _col(result: SimulationResult, role: str) -> int:
    return result.index(role)


def test_mat_round_trip_with_scipy(tmp_path, run: SimulationResult) -> None:
    from scipy.io import loadmat

    m = loadmat(run.export(tmp_path / "r.mat"), squeeze_me=True, struct_as_record=False)
    np.testing.assert_array_equal(m["time"], run.t)
    for key in ("q", "v", "a", "tau", "q_des", "v_des", "a_des", "error", "power"):
        np.testing.assert_array_equal(m[key], getattr(run, key))
    np.testing.assert_array_equal(m["V"], run.V)
    assert list(m["joint_names"]) == list(run.joint_names)
    assert m["units"].tau == "N m" and m["units"].q == "rad" and m["units"].V == "J"
    assert m["info"].controller == "pd-gravity" and m["info"].integrator == "rk4"
    knee = m["roles"].right_knee
    assert knee.column == run.joint_names.index("right_knee") + 1  # 1-based for MATLAB
    assert knee.sign == SIGN["knee"]
    ana = m["anatomical"]
    for joint in JOINTS:
        i = _col(run, f"right_{joint}")
        off = ANKLE_OFFSET if joint == "ankle" else 0.0
        expected = np.degrees(SIGN[joint] * (run.q[:, i] - off))
        np.testing.assert_allclose(getattr(ana, f"right_{joint}_angle"), expected, atol=6e-3)
        # extensor +: minus the moment conjugate to the anatomical angle
        moment = getattr(ana, f"right_{joint}_moment")
        np.testing.assert_allclose(moment, -SIGN[joint] * run.tau[:, i], rtol=0, atol=1e-12)


def test_sto_and_mot_round_trip_with_a_plain_parser(tmp_path, run: SimulationResult) -> None:
    header, sto = _read_sto(run.export(tmp_path / "r.sto"))
    assert header["inDegrees"] == "yes" and int(header["nRows"]) == run.t.size
    np.testing.assert_array_equal(sto["time"], run.t)
    for joint in JOINTS:
        name, s_os = OSIM[joint]
        for side in ("r", "l"):
            i = _col(run, f"{'right' if side == 'r' else 'left'}_{joint}")
            off = ANKLE_OFFSET if joint == "ankle" else 0.0
            # coordinate = s_os * anatomical = s_os * SIGN * (q - off); for this biped the
            # knee's two minus signs cancel: knee_angle = q_knee [deg]
            coord = np.degrees(s_os * SIGN[joint] * (run.q[:, i] - off))
            np.testing.assert_allclose(sto[f"{name}_{side}"], coord, atol=6e-3)
            # the generalised force of the coordinate: tau * dq/dcoord = s_os * SIGN * tau
            expected = s_os * SIGN[joint] * run.tau[:, i]
            np.testing.assert_allclose(sto[f"{name}_{side}_moment"], expected, atol=1e-12)
            np.testing.assert_allclose(sto[f"{name}_{side}_power"], run.power[:, i], atol=1e-12)
    np.testing.assert_array_equal(
        sto["knee_angle_r"], np.degrees(run.q[:, _col(run, "right_knee")])
    )
    _, mot = _read_sto(run.export(tmp_path / "r.mot"))
    assert sorted(mot) == sorted(["time", *(f"{OSIM[j][0]}_{s}" for j in JOINTS for s in "rl")])
    np.testing.assert_array_equal(mot["hip_flexion_l"], sto["hip_flexion_l"])


def test_csv_round_trip_with_the_csv_module(tmp_path, run: SimulationResult) -> None:
    path = run.export(tmp_path / "r.csv")
    with path.open(newline="") as fh:
        lines = list(csv.reader(fh))
    header = [row for row in lines if row and row[0].startswith("#")]
    table = [row for row in lines if row and not row[0].startswith("#")]
    names = table[0]
    data = np.array(table[1:], dtype=float)
    units_line = next(",".join(r) for r in header if r[0].startswith("# units = "))
    units = units_line.removeprefix("# units = ").split(",")
    assert len(units) == len(names) and units[0] == "s"
    assert dict(zip(names, units, strict=True))["right_knee_moment"] == "N m"
    assert dict(zip(names, units, strict=True))["right_knee_velocity"] == "deg/s"
    col = {n: data[:, k] for k, n in enumerate(names)}
    np.testing.assert_array_equal(col["time"], run.t)
    k = _col(run, "right_knee")
    np.testing.assert_array_equal(col["right_knee_angle"], np.degrees(-run.q[:, k]))
    np.testing.assert_array_equal(col["right_knee_moment"], run.tau[:, k])  # extensor +
    h = _col(run, "right_hip")
    np.testing.assert_array_equal(col["right_hip_moment"], -run.tau[:, h])
    np.testing.assert_allclose(col["right_hip_moment_per_kg"], -run.tau[:, h] / 75.0, rtol=1e-15)
    err = col["right_knee_angle_desired"] - col["right_knee_angle"]
    np.testing.assert_allclose(col["right_knee_error"], err, atol=1e-12)


def test_cli_formats_default_and_bad(tmp_path, capsys) -> None:
    out = tmp_path / "a"
    base = ["simulate", "--cycles", "1", "--quiet", "--no-report", "--no-figures"]
    assert main([*base, "--out", str(out)]) == 0
    assert not list(out.glob("results.[smc]*"))  # default: npz only, as before
    assert main([*base, "--format", "sto,xls", "--out", str(tmp_path / "b")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "choose from npz,sto,mot,mat,csv" in err
    with pytest.raises(ConfigError, match="export format = 'xls' is unknown"):
        SimulationResult.from_npz(out / "results.npz").export(out / "r.xls")


# -- the app ------------------------------------------------------------------------------


def test_the_app_runs_an_uploaded_gait_file_with_zoh_control() -> None:
    pytest.importorskip("panel")
    from biped_pin.app import BipedApp
    from biped_pin.app.runner import simulate_form

    motion = Path(example_paths()[0])
    app = BipedApp(fps=10.0)
    app.upload.filename = "patient.mot"
    app.upload.value = motion.read_bytes()
    kept = Path(app.widgets["gait.file"].value)
    assert kept.name == "patient.mot" and kept.read_bytes() == motion.read_bytes()
    app.set(gait__file_mode="trial", simulation__control="zoh",
            simulation__control_period=0.002, run__duration=1.0)  # fmt: skip
    out = app.run()
    assert out is not None, app.status_text
    config = RunConfig().with_overrides(
        gait={"file": str(motion), "file_mode": "trial"},
        simulation={"control": "zoh", "control_period": 0.002},
    )
    direct = simulate_form(config, 1.0)
    np.testing.assert_array_equal(out.result.tau, direct.tau)
    assert out.result.info.control == "zoh" and out.result.info.control_period == 0.002
    # zero-order hold at 2 ms on the 1 ms grid: the torque changes at most every other sample
    changes = np.any(np.diff(out.result.tau, axis=0) != 0, axis=1)
    assert changes.sum() <= changes.size // 2 + 1
    assert "fit RMS at the file's samples [deg]: right hip" in html.unescape(app.summary.object)
    app.set(gait__heel_strikes="0.5, x")
    assert app.run() is None and "heel_strikes" in app.status_text
    app.upload.filename = "notes.txt"
    app.upload.value = b"1,2,3"
    assert app.status_text.startswith("error: gait file 'notes.txt'")
