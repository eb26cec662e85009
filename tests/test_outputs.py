"""What a run writes: one drawing per figure (files and report share it), parallel rendering
equal to serial, conventions and units on figures and report, Fig. 8 and the camera in the
model's own sagittal plane."""

from __future__ import annotations

import base64
import dataclasses
import re
from html import escape
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin.config import load_config
from biped_pin.control.laws import PDGravity
from biped_pin.dynamics.rigid_body import forward_kinematics
from biped_pin.errors import ConfigError
from biped_pin.gait.normative import gait_reference
from biped_pin.outputs import figures
from biped_pin.outputs._parallel import run_tasks
from biped_pin.run import write_outputs
from biped_pin.sim.closed_loop import simulate


@pytest.fixture(scope="module")
def gait_run(biped: Any) -> Any:
    ref = gait_reference(biped, period=0.6, cycles=2, transition_time=0.3)
    return simulate(biped, ref, PDGravity(1600.0, 80.0), dt=2e-3, kernel="pinocchio")


def test_each_figure_is_drawn_once_for_files_and_report(gait_run, biped, tmp_path, monkeypatch):
    calls: list[str] = []

    def counted(spec: figures.FigureSpec) -> figures.FigureSpec:
        def draw(r: Any, m: Any, c: Any) -> Any:
            calls.append(spec.stem)
            return spec.draw(r, m, c)

        return dataclasses.replace(spec, draw=draw)

    monkeypatch.setattr(figures, "FIGURES", tuple(counted(f) for f in figures.FIGURES))
    out = tmp_path / "run"
    cfg = load_config(None)
    write_outputs(gait_run, out, config=cfg, report=True, model=biped, parallel=False)
    stems = [f.stem for f in figures.FIGURES if f.applies is None or f.applies(gait_run)]
    assert sorted(calls) == sorted(stems)  # once each, for the files and the report
    html = (out / "report.html").read_text()
    embedded = re.findall(r'src="data:image/png;base64,([^"]+)"', html)
    applied = [f for f in figures.FIGURES if f.applies is None or f.applies(gait_run)]
    images = [f.stem for f in applied if f.plot is None]  # not time plots: PNG in the report
    assert images == ["actuator_envelope", "fig8_sequence", "fig8_strip"]  # a geared biped
    assert len(embedded) == len(images)
    for stem, data in zip(images, embedded, strict=True):  # the report's PNG is the file's
        assert base64.b64decode(data) == (out / f"{stem}.png").read_bytes()
    for stem in stems:
        assert b"<svg" in (out / f"{stem}.svg").read_bytes()[:400]
    # the time figures are data in the page: one host each, drawn by the browser
    data = _page_data(html)
    assert [p["id"] for p in data["plots"]] == [f.stem for f in figures.FIGURES if f.plot]
    # no figure drawn only for the report: without the files, only Fig. 8 is drawn
    calls.clear()
    write_outputs(gait_run, tmp_path / "r2", config=cfg, figures=False, report=True,
                  model=biped, parallel=False)  # fmt: skip
    assert sorted(calls) == images


def _page_data(html: str) -> dict[str, Any]:
    import json

    return json.loads(html.split("window.BIPED_DATA = ", 1)[1].split(";</script>", 1)[0])


def _f32(b64: str) -> np.ndarray:
    return np.frombuffer(base64.b64decode(b64), dtype="<f4")


def test_report_curves_are_the_runs_samples(gait_run, biped) -> None:
    """The page's torque curves are -sign * tau of the run (float32), its angles the
    anatomical degrees, on the run's own time samples; a long run is plotted at every k-th."""
    from biped_pin.viz.plotter import MAX_POINTS
    from biped_pin.viz.report import report_html

    data = _page_data(report_html(gait_run, biped, animation=False))
    t = _f32(data["runs"][0]["t"])
    n = len(gait_run.t)
    k = -(-n // MAX_POINTS)
    np.testing.assert_array_equal(t, gait_run.t[::k].astype(np.float32))
    torques = next(p for p in data["plots"] if p["id"] == "torques")
    right = torques["panels"][0]
    assert right["unit"] == "N m" and right["per_kg"] == 75.0
    curves = {s["label"]: _f32(s["y"]) for s in right["series"]}
    tau = gait_run.tau[::k]
    np.testing.assert_allclose(curves["knee"], tau[:, gait_run.index("right_knee")], rtol=1e-6)
    np.testing.assert_allclose(curves["hip"], -tau[:, gait_run.index("right_hip")], rtol=1e-6)
    fig7 = next(p for p in data["plots"] if p["id"] == "fig7_right")
    assert fig7["panels"][0]["unit"] == "deg" and "flexion +" in fig7["panels"][0]["note"]
    q = gait_run.q[::k, gait_run.index("right_hip")]  # the shipped hip: sign +1
    actual = {s["label"]: _f32(s["y"]) for s in fig7["panels"][0]["series"]}["hip actual"]
    np.testing.assert_allclose(actual, np.degrees(q), rtol=1e-6, atol=1e-5)
    assert fig7["shaded"] and fig7["shaded"][0][0] == pytest.approx(gait_run.t[0])


def test_a_long_run_is_plotted_at_every_kth_sample() -> None:
    from biped_pin.viz.plotter import MAX_POINTS, stride

    sizes = (1, MAX_POINTS, MAX_POINTS + 1, 10 * MAX_POINTS + 1)
    assert [stride(n) for n in sizes] == [1, 1, 2, 11]
    for n in (MAX_POINTS + 1, 5501, 123_457):
        assert len(range(0, n, stride(n))) <= MAX_POINTS


def test_parallel_rendering_gives_the_serial_bytes(gait_run, biped, can_fork_here) -> None:
    if not can_fork_here(6):
        return  # ran alone in a fresh process
    serial = figures.render_figures(gait_run, biped, parallel=False)
    forked = figures.render_figures(gait_run, biped, parallel=True)
    assert [f.spec.stem for f in forked] == [f.spec.stem for f in serial]
    for a, b in zip(serial, forked, strict=True):
        assert a.png == b.png and a.svg == b.svg, a.spec.stem


def _bad(value: int) -> int:
    raise ConfigError(f"bad value {value}; use 8")


def test_a_task_failing_in_a_worker_raises_its_own_error_here() -> None:
    assert run_tasks([(abs, (-1,)), (max, (2, 3))]) == [1, 3]
    # from a thread (a web app's server) nothing is forked: the same results
    import threading

    out: list[Any] = []
    th = threading.Thread(target=lambda: out.append(run_tasks([(abs, (-4,)), (abs, (5,))])))
    th.start()
    th.join()
    assert out == [[4, 5]]
    with pytest.raises(ConfigError, match="bad value 7"):
        run_tasks([(abs, (-1,)), (_bad, (7,))])


def test_figures_state_conventions_and_units(gait_run) -> None:
    fig = figures.plot_tracking(gait_run, "right")
    assert "flexion +" in fig.axes[0].get_ylabel() and "[deg]" in fig.axes[0].get_ylabel()
    fig = figures.plot_torques(gait_run, mass=75.0)
    assert "extensor +" in fig.axes[0].get_title() and "[N m]" in fig.axes[0].get_ylabel()
    (sec,) = fig.axes[0].child_axes  # the secondary axis: N m/kg
    assert sec.get_ylabel() == "[N m/kg]"
    # drawn moments are extensor +: -sign * tau; the shipped knee has sign -1, the hip +1
    lines = {ln.get_label(): ln for ln in fig.axes[0].get_lines()}
    tau = gait_run.tau
    np.testing.assert_array_equal(lines["knee"].get_ydata(), tau[:, gait_run.index("right_knee")])
    np.testing.assert_array_equal(lines["hip"].get_ydata(), -tau[:, gait_run.index("right_hip")])
    # 75 kg: the right axis reads the left one divided by 75
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    np.testing.assert_allclose(sec.get_ylim(), np.array(fig.axes[0].get_ylim()) / 75.0)


def test_time_figures_keep_each_y_label_beside_its_own_axes(gait_run) -> None:
    """Every y label of the time figures, sign note included, lies within the height of its
    axes and inside the figure, as matplotlib measures the drawn text (the torques' label,
    one line of 47 characters, spilled 0.6 in past its axes into the other panel's)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    drawn = [figures.plot_tracking(gait_run, "right"), figures.plot_torques(gait_run, mass=75.0),
             figures.plot_lyapunov(gait_run)]  # fmt: skip
    for fig in drawn:
        fig.set_dpi(120)
        canvas = FigureCanvasAgg(fig)
        canvas.draw()
        renderer = canvas.get_renderer()
        for ax in fig.axes:
            for label in (ax.yaxis.label,):
                if not label.get_text():
                    continue
                box, frame = label.get_window_extent(renderer), ax.get_window_extent(renderer)
                assert box.y0 >= frame.y0 - 1 and box.y1 <= frame.y1 + 1, label.get_text()
                assert box.x0 >= 0 and box.x1 <= fig.bbox.x1, label.get_text()
    assert "extensor +" in drawn[1].axes[0].get_ylabel()  # the sign note is kept


def test_report_states_subject_controller_actuator_and_signs(gait_run, biped) -> None:
    from biped_pin.viz.report import report_html

    html = report_html(gait_run, biped, animation=False)
    assert "extensor + (ankle: plantarflexor +)" in html and "flexion +" in html
    assert "Kp = 1600 I [N m/rad], Kv = 80 I [N m s/rad]" in html
    # the fixture's model carries the geared actuator (conftest): stated with its armature
    assert "right_hip: N = 100, J = 5e-06 kg m^2, efficiency 1" in html and "armature" in html
    assert "Actuators, per cycle" in html
    assert "<td>subject</td><td>75 kg, 1.75 m</td>" in html  # the shipped Subject
    assert "N m/kg" in html
    assert "2 cycle(s) of 0.600 s" in html and "Transitions from rest" in html
    assert escape(figures.LYAPUNOV_NOTE) in html  # the one-sentence explanation


def test_animation_names_the_leg_colours(gait_run, biped) -> None:
    from biped_pin.viz.animation import AnimationOptions, build_scene_html

    page, _ = build_scene_html(gait_run, biped, AnimationOptions(fps=10))
    legend = page.split('<div id="legend"', 1)[1].split("</div>", 1)[0]
    assert "right leg (blue)" in legend and "left leg (orange)" in legend
    assert "desired pose" in legend


@pytest.fixture(scope="module")
def talos() -> Any:
    return biped_pin.load_robot("talos")


def test_talos_is_drawn_in_its_own_sagittal_plane(talos) -> None:
    from biped_pin.viz.scene import sagittal_axes
    from biped_pin.viz.sequence import plot_sequence

    right, forward, up = sagittal_axes(talos)
    # talos walks along its base x with z up (example-robot-data's convention)
    np.testing.assert_allclose(forward, [1, 0, 0], atol=1e-9)
    np.testing.assert_allclose(up, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(right, [0, -1, 0], atol=1e-9)
    # hip flexed 30 deg: Fig. 8 shows the knee forward of the hip by l_thigh sin 30 deg
    q = talos.q_rest.copy()
    hip = talos.roles["right_hip"]
    q[hip.index] += hip.sign * np.radians(30.0)
    r = simulate(talos, q, PDGravity(400.0, 40.0), duration=0.02, dt=1e-3, kernel="pinocchio")
    fig = plot_sequence(r, talos, n_poses=1, spacing=0.0)
    pts = forward_kinematics(talos, r.q[0])["right"]
    thigh = np.linalg.norm(pts["knee"] - pts["hip"])
    drawn = next(
        ln
        for ln in fig.axes[0].get_lines()
        if ln.get_linestyle() == "-" and np.allclose(ln.get_color()[:3], (0.12, 0.47, 0.85))
    )
    x, y = drawn.get_xdata(), drawn.get_ydata()
    assert x[1] - x[0] == pytest.approx(thigh * np.sin(np.radians(30.0)), rel=0.02)
    np.testing.assert_allclose(x, [pts[k][0] for k in ("hip", "knee", "ankle", "toe")])
    np.testing.assert_allclose(y, [pts[k][2] for k in ("hip", "knee", "ankle", "toe")])
    assert fig.axes[0].get_xlabel().startswith("forward +x")


def test_camera_turns_a_model_walking_along_x_to_the_viewers_forward(talos) -> None:
    import umsgpack

    from biped_pin.viz.animation import build_pose_html

    page = build_pose_html(talos)
    block = page.split("var commands = [", 1)[1].split("];", 1)[0]
    cmds = [
        umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', block)
    ]
    root = [c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat"][-1]
    m = np.asarray(root["matrix"], dtype=float).reshape(4, 4).T  # meshcat: column-major
    # the model's forward (+x) shows along the viewer's +y, its up (+z) along +z
    np.testing.assert_allclose(m[:3, :3] @ [1, 0, 0], [0, 1, 0], atol=1e-9)
    np.testing.assert_allclose(m[:3, :3] @ [0, 0, 1], [0, 0, 1], atol=1e-12)
    # the camera target (middle of the legs) has no lateral offset in the viewer
    assert abs(m[0, 3]) < 1e-9


def test_the_subject_is_recorded_and_scales_the_per_kg_columns(gait_run) -> None:
    assert gait_run.info.subject == {"mass": 75.0, "height": 1.75}
    s = gait_run.summary()
    assert s.mass == 75.0
    for row, c in zip(s.as_rows(), s.cycles, strict=True):
        assert row["peak_torque_mean_per_kg"] == pytest.approx(c.peak_torque.mean / 75.0)
        assert row["peak_power_mean_per_kg"] == pytest.approx(c.peak_power.mean / 75.0)
    head = s.to_csv().splitlines()[0]
    assert "peak_torque_mean_per_kg [N m/kg]" in head and "peak_power_mean_per_kg [W/kg]" in head


def test_the_runs_npz_holds_the_deflated_archives_arrays_stored(gait_run, tmp_path) -> None:
    import zipfile

    from biped_pin.io.export import export_run
    from biped_pin.sim.result import SimulationResult

    (ours,) = export_run(gait_run, tmp_path, ["npz"])
    deflated = gait_run.to_npz(tmp_path / "deflated.npz")  # numpy's savez_compressed
    with zipfile.ZipFile(ours) as a, zipfile.ZipFile(deflated) as b:
        assert {i.compress_type for i in a.infolist()} == {zipfile.ZIP_STORED}
        assert {i.compress_type for i in b.infolist()} == {zipfile.ZIP_DEFLATED}
        assert sorted(a.namelist()) == sorted(b.namelist())
    with np.load(ours) as x, np.load(deflated) as y:
        for key in y.files:
            assert x[key].dtype == y[key].dtype and np.array_equal(x[key], y[key]), key
    back = SimulationResult.from_npz(ours)  # the results file reader takes it
    assert np.array_equal(back.tau, gait_run.tau) and back.info == gait_run.info
