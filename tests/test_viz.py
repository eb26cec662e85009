"""biped_pin.viz without a browser: offline animation HTML, Fig. 8, report, CLI, bad input."""

from __future__ import annotations

import base64
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.errors import ConfigError, ResultsFileError, VisualizationError
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import ARRAY_KEYS, SimulationResult

DURATION = 1.2  # [s]


class _Sine:
    """Both legs swinging in antiphase about the rest pose, period 0.8 s."""

    duration = DURATION

    def __init__(self, bm: biped_pin.BipedModel) -> None:
        self.rest = bm.q_rest
        amp, phase = np.zeros(bm.nq), np.zeros(bm.nq)
        for role, a in (("hip", 0.45), ("knee", 0.6), ("ankle", 0.2)):
            for side, ph in (("right", 0.0), ("left", np.pi)):
                r = bm.roles[f"{side}_{role}"]
                amp[r.index], phase[r.index] = r.sign * a, ph
        self.amp, self.phase, self.w = amp, phase, 2 * np.pi / 0.8

    def __call__(self, t: object) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        arg = self.w * np.asarray(t, float)[..., None] + self.phase
        q = self.rest + self.amp * (1 - np.cos(arg)) / 2
        return q, self.amp * self.w * np.sin(arg) / 2, self.amp * self.w**2 * np.cos(arg) / 2


@pytest.fixture(scope="module")
def run(biped: biped_pin.BipedModel) -> SimulationResult:
    return simulate(biped, _Sine(biped), PDGravity(kp=400.0, kv=40.0), duration=DURATION, dt=2e-3)


@pytest.fixture(scope="module")
def npz(run: SimulationResult, tmp_path_factory: pytest.TempPathFactory) -> Path:
    return run.to_npz(tmp_path_factory.mktemp("run") / "results.npz")


def _commands(page: str) -> list[dict]:
    import umsgpack

    block = page.split("var commands = [", 1)[1].split("];", 1)[0]
    return [
        umsgpack.unpackb(base64.b64decode(b)) for b in re.findall(r'"([A-Za-z0-9+/=]+)"', block)
    ]


def test_import_is_light_and_needs_no_display() -> None:
    code = (
        "import sys, biped_pin, biped_pin.viz; "
        "print(sorted(m for m in ('meshcat', 'matplotlib', 'zmq', 'IPython') if m in sys.modules))"
    )
    env = {"PATH": "/usr/bin:/bin", "HOME": "/tmp"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_a_scene_does_not_import_ipython_and_meshcat_html_still_works() -> None:
    """meshcat imports IPython.display only for its notebook helpers: the stand-in keeps
    IPython out of a scene's build, and meshcat's HTML is IPython's when called."""
    code = (
        "import sys; from biped_pin.viz._deps import require; require('meshcat.animation'); "
        "print('IPython' in sys.modules, 'IPython.display' in sys.modules); "
        "import meshcat.visualizer as v; h = v.HTML('<b>x</b>'); "
        "print(type(h).__module__, h.data, 'IPython.display' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "False", "IPython.core.display", "<b>x</b>", "True"]


def test_simulate_does_not_import_the_other_commands_packages() -> None:
    """The CLI builds only its own commands for ``simulate`` (the sweep, inverse, app and
    viewer packages cost about 1 s of imports); every command is still listed in --help."""
    code = (
        "import sys; from biped_pin.cli import _parser_for; p = _parser_for(['--debug', "
        "'simulate', '--out', 'x']); a = p.parse_args(['simulate', '--out', 'x']); "
        "print(a.command, sorted(m for m in ('biped_pin.inverse', 'biped_pin.batch', "
        "'biped_pin.app', 'biped_pin.viz.commands', 'scipy.signal') if m in sys.modules)); "
        "print(_parser_for(['report', 'a', 'b', '-o', 'c']).format_help().count('report'))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    first, second = out.stdout.splitlines()
    assert first == "simulate []" and int(second) >= 1


def test_the_simulation_path_imports_no_other_command_and_no_signal_processing() -> None:
    """``simulate`` (its module, which also runs environments) loads neither the inverse
    dynamics solver, the sweeps, the app nor scipy.signal/scipy.stats (about 1.1 s of imports
    when the environment's head-arms-trunk constants pulled in the whole inverse package)."""
    code = (
        "import sys; import biped_pin.sim.closed_loop; print(sorted(m for m in ("
        "'biped_pin.inverse.solve', 'biped_pin.inverse.export', 'biped_pin.batch', "
        "'biped_pin.app', 'scipy.signal', 'scipy.stats') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "[]"


def test_missing_optional_dependency_names_the_extra() -> None:
    from biped_pin.errors import MissingDependencyError
    from biped_pin.viz._deps import require

    with pytest.raises(MissingDependencyError, match=r"pip install 'biped_pin\[viz\]'"):
        require("no_such_module_for_biped_pin")


def test_frame_times_end_exactly_at_the_duration() -> None:
    from biped_pin.viz.animation import frame_times

    t = frame_times(1.2, 30.0)
    assert len(t) == 37 and t[-1] == 1.2 and np.allclose(np.diff(t), 1 / 30)
    t = frame_times(1.25, 30.0)  # 37.5 frames: a last, shorter one
    assert len(t) == 39 and t[-1] == 1.25 and t[-2] == pytest.approx(37 / 30)
    assert list(frame_times(0.0, 30.0)) == [0.0]


def test_offline_html_holds_scene_and_animation(run: SimulationResult, biped) -> None:
    from biped_pin.viz.animation import AnimationOptions, build_scene_html, sample

    page, info = build_scene_html(run, biped, AnimationOptions(fps=25))
    assert info.duration == pytest.approx(DURATION, abs=1e-12)
    assert info.n_frames == 31 and info.n_meshes == 13 and info.n_ghost_meshes == 13
    assert info.n_traces == 2
    # No network: the only URLs are XML namespaces inside meshcat's script.
    urls = set(re.findall(r"https?://[^\s\"'<>)]+", page))
    assert urls <= {"http://www.w3.org/1999/xhtml"}, urls
    cmds = _commands(page)
    objects = [c["path"] for c in cmds if c["type"] == "set_object"]
    assert sum("/meshcat/biped/visuals/" in p for p in objects) == 13
    assert sum("/meshcat/ghost/visuals/" in p for p in objects) == 13
    (anim,) = [c for c in cmds if c["type"] == "set_animation"]
    assert cmds[-1] is anim and len(anim["animations"]) == 26
    clip = anim["animations"][0]["clip"]
    last = max(k["time"] for tr in clip["tracks"] for k in tr["keys"])
    assert last / clip["fps"] == pytest.approx(DURATION, abs=1e-9)
    # A track's key at t = 0.6 s is the geometry placement of q(0.6 s).
    import pinocchio as pin

    q = sample(run, np.array([0.6]))[0]
    data, gdata = biped.model.createData(), biped.visual_model.createData()
    pin.forwardKinematics(biped.model, data, q)
    pin.updateGeometryPlacements(biped.model, data, biped.visual_model, gdata)
    for entry in anim["animations"]:
        name = entry["path"].rsplit("/", 1)[1]
        if not entry["path"].startswith("/meshcat/biped/") or "foot" not in name:
            continue
        gid = biped.visual_model.getGeometryId(name)
        pos = next(tr for tr in entry["clip"]["tracks"] if tr["name"] == ".position")
        key = next(k for k in pos["keys"] if abs(k["time"] - 0.6 * 25) < 1e-9)
        assert np.allclose(key["value"], gdata.oMg[gid].translation, atol=1e-12)


def test_the_scene_holds_meshcats_own_bytes(run: SimulationResult, biped, monkeypatch) -> None:
    """The C msgpack encoder (where installed) writes every command of a run's scene (meshes,
    numpy Ext, transforms, the animation) as the bytes of meshcat's own u-msgpack encoder."""
    pytest.importorskip("msgpack")
    import umsgpack

    from biped_pin.viz import _offline
    from biped_pin.viz.animation import AnimationOptions, build_scene_html

    sent: list[Any] = []
    packb = _offline._packer(umsgpack)

    def record(data: Any) -> bytes:
        sent.append(data)
        return packb(data)

    monkeypatch.setattr(_offline, "_packer", lambda _u: record)
    page, _ = build_scene_html(run, biped, AnimationOptions(fps=25))
    kinds = {c["type"] for c in sent}
    assert {"set_object", "set_transform", "set_animation", "set_property"} <= kinds, kinds
    assert packb is not umsgpack.packb  # the C encoder is the one tested
    theirs = set()
    for data in sent:
        theirs.add(base64.b64encode(umsgpack.packb(data)).decode("ascii"))
        assert packb(data) == umsgpack.packb(data), data["type"]
    block = page.split("var commands = [", 1)[1].split("];", 1)[0]
    on_page = re.findall(r'"([A-Za-z0-9+/=]+)"', block)
    assert on_page and set(on_page) <= theirs  # the page holds u-msgpack's bytes


def test_offline_window_refuses_blocking_calls() -> None:
    from biped_pin.viz._offline import offline_visualizer

    vis = offline_visualizer()
    for call in (vis.wait, vis.get_image, vis.open):
        with pytest.raises(VisualizationError, match="block forever"):
            call()


def test_export_writes_atomically_and_rejects_bad_paths(run, biped, tmp_path, monkeypatch) -> None:
    from biped_pin.viz import animation, export_animation_html

    out = export_animation_html(run, biped, tmp_path / "a.html", fps=20, ghost=False)
    assert out.stat().st_size > 500_000 and out.read_text().startswith("<!DOCTYPE html>")
    with pytest.raises(VisualizationError, match="does not exist"):
        export_animation_html(run, biped, tmp_path / "missing" / "a.html")
    with pytest.raises(VisualizationError, match="is a folder"):
        export_animation_html(run, biped, tmp_path)
    with pytest.raises(ConfigError, match="fps"):
        export_animation_html(run, biped, tmp_path / "b.html", fps=0)
    out.write_text("previous")

    def broken(*args: object, **kw: object) -> None:
        raise VisualizationError("simulated failure")

    monkeypatch.setattr(animation, "build_scene_html", broken)
    with pytest.raises(VisualizationError):
        export_animation_html(run, biped, out)
    assert out.read_text() == "previous"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.html"]


def test_results_of_another_model_are_refused(run, npz, biped, tmp_path) -> None:
    from biped_pin.viz import export_animation_html, load_result_with_model

    bolt = biped_pin.load_robot("bolt")
    with pytest.raises(ResultsFileError, match=f"{biped.fingerprint}.*{bolt.fingerprint}"):
        export_animation_html(run, bolt, tmp_path / "x.html")
    with pytest.raises(ResultsFileError, match="fingerprint"):
        load_result_with_model(npz, bolt)
    result, model = load_result_with_model(npz)
    assert model.fingerprint == biped.fingerprint and result.duration == pytest.approx(DURATION)
    import dataclasses

    info = dataclasses.replace(run.info, model_fingerprint="0123456789abcdef")
    arrays = {k: getattr(run, k) for k in ARRAY_KEYS}
    other = SimulationResult(**arrays, info=info).to_npz(tmp_path / "other.npz")
    with pytest.raises(ResultsFileError, match=f"0123456789abcdef.*{biped.fingerprint}"):
        load_result_with_model(other)
    with pytest.raises(ResultsFileError, match="does not exist"):
        load_result_with_model(tmp_path / "nothing.npz")
    bad = tmp_path / "bad.npz"
    bad.write_bytes(npz.read_bytes()[:300])
    with pytest.raises(ResultsFileError, match="corrupt or truncated"):
        load_result_with_model(bad)
    assert not (tmp_path / "x.html").exists()


def test_sequence_is_drawn_from_forward_kinematics(run, biped, tmp_path) -> None:
    from biped_pin.dynamics.rigid_body import forward_kinematics
    from biped_pin.viz import cycle_window, plot_frame_strip, plot_sequence, save_sequence
    from biped_pin.viz.animation import sample

    assert cycle_window(run) == (0.0, pytest.approx(DURATION))
    assert cycle_window(run, {"cycle_start": 0.2, "period": 0.8}) == (0.2, pytest.approx(1.0))
    with pytest.raises(ConfigError, match="not inside the run"):
        cycle_window(run, (0.5, 3.0))
    fig = plot_sequence(run, biped, cycle=(0.2, 1.0), n_poses=5, spacing=0.3)
    lines = fig.axes[0].get_lines()
    legs = [ln for ln in lines if ln.get_linestyle() == "-" and len(ln.get_xdata()) == 4]
    assert len(legs) == 10  # 5 poses x 2 legs
    # The third pose: t = 0.6 s, shifted forward by 2 x 0.3 m.
    right = forward_kinematics(biped, sample(run, np.array([0.6]))[0])["right"]
    drawn = [ln for ln in legs if np.allclose(ln.get_color()[:3], (0.12, 0.47, 0.85))][2]
    assert np.allclose(
        drawn.get_xdata(), [right[k][1] + 0.6 for k in ("hip", "knee", "ankle", "toe")]
    )
    assert np.allclose(drawn.get_ydata(), [right[k][2] for k in ("hip", "knee", "ankle", "toe")])
    strip = plot_frame_strip(run, biped, n_frames=6)
    assert len(strip.axes) == 6 and strip.axes[-1].get_title().endswith("100 %")
    paths = save_sequence(fig, tmp_path / "figs")
    assert [p.suffix for p in paths] == [".png", ".svg"]
    assert paths[0].read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and paths[0].stat().st_size > 20_000
    assert "<svg" in paths[1].read_text()


def test_report_is_one_self_contained_file(run, biped, tmp_path) -> None:
    from biped_pin.outputs.figures import FIGURES
    from biped_pin.viz import write_report

    out = write_report(run, tmp_path / "report.html", figures_dir=tmp_path / "figs", fps=15)
    text = out.read_text()
    # Fig. 8 and the actuator's operating points (a geared run) as PNG, the four time figures
    # as data drawn in the browser
    plain = [f for f in FIGURES if f.applies is None or f.applies(run)]
    assert text.count('<img alt="" src="data:image/png;base64,') == 3
    assert [f.stem for f in FIGURES if f.plot is None] == [
        "actuator_envelope",
        "ground_forces",
        "fig8_sequence",
        "fig8_strip",
    ]
    for f in plain:
        assert (f'<div class="host" id="host-{f.stem}">' in text) == (f.plot is not None)
    assert text.count('<iframe id="animation" srcdoc="') == 1
    assert '<button id="play"' in text and '<input id="time" type="range"' in text
    for joint in biped.joint_names:
        assert f'<td class="s">{joint}</td>' in text
    assert "peak tau [N m]" in text and "pos W [J]" in text and "whole run" in text
    assert not re.search(r"(src|href)=\"https?:", text)
    figs = sorted(p.name for p in (tmp_path / "figs").iterdir())
    assert figs == sorted(f"{f.stem}.{ext}" for f in plain for ext in ("png", "svg"))
    small = write_report(run, tmp_path / "r2.html", animation=False, model=biped)
    assert '<iframe id="animation"' not in small.read_text()
    assert small.stat().st_size < out.stat().st_size - 500_000


def test_cli_animate_and_report(npz, tmp_path, capsys) -> None:
    from biped_pin.cli import main

    assert main(["animate", str(npz), "-o", str(tmp_path / "a.html"), "--fps", "10"]) == 0
    assert (tmp_path / "a.html").stat().st_size > 500_000
    assert main(["report", str(npz.parent), "-o", str(tmp_path / "r.html")]) == 0
    assert "<iframe" in (tmp_path / "r.html").read_text()
    capsys.readouterr()
    bad = [
        (["animate", str(tmp_path / "none.npz"), "-o", str(tmp_path / "x.html")], "does not exist"),
        (["animate", str(npz), "-o", str(tmp_path / "no" / "x.html")], "does not exist"),
        (["report", str(tmp_path / "empty"), "-o", str(tmp_path / "x.html")], "does not exist"),
    ]
    for argv, message in bad:
        assert main(argv) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0]
    assert not (tmp_path / "x.html").exists()


def test_register_adds_subcommands_with_handlers() -> None:
    import argparse

    from biped_pin.viz.commands import register

    parser = argparse.ArgumentParser()
    register(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["animate", "r.npz", "-o", "a.html", "--no-ghost"])
    assert callable(args.func) and args.no_ghost and args.fps == 30.0
    args = parser.parse_args(["report", "run", "-o", "r.html", "--no-animation"])
    assert callable(args.func) and args.no_animation and args.results == ["run"]
    args = parser.parse_args(["report", "a", "b", "c", "-o", "compare.html"])
    assert args.results == ["a", "b", "c"]
    with pytest.raises(SystemExit):
        parser.parse_args(["animate", "r.npz", "-o", "a.html", "--fps", "0"])


# -- the live server: bound to 127.0.0.1, never orphaned ---------------------------------------

_OWNER = """
import signal, sys, time
from biped_pin.viz.server import MeshcatServer
mode = sys.argv[1]
if mode.startswith("plain"):
    server = MeshcatServer().start()
    print(server.pid, flush=True)
    if mode == "plain-exit":
        sys.exit(0)
    time.sleep(60)
with MeshcatServer() as server:
    print(server.pid, flush=True)
    if mode == "raise":
        raise RuntimeError("boom")
    if mode == "wait":
        time.sleep(60)
"""


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[-1].split()[0] != "Z"


def _wait_gone(pid: int, timeout: float = 8.0) -> bool:
    import time

    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if not _alive(pid):
            return True
        time.sleep(0.05)
    return False


def _listeners(port: int) -> list[str]:
    """Local addresses (hex) listening on ``port``, from /proc/net/tcp and tcp6."""
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        for line in Path(table).read_text().splitlines()[1:]:
            local, state = line.split()[1], line.split()[3]
            addr, hexport = local.rsplit(":", 1)
            if state == "0A" and int(hexport, 16) == port:
                out.append(addr)
    return out


@pytest.mark.parametrize(
    "mode, sig",
    [
        ("exit", None),
        ("raise", None),
        ("wait", "SIGINT"),
        ("wait", "SIGTERM"),
        ("wait", "SIGKILL"),
        ("plain-exit", None),
        ("plain-wait", "SIGINT"),
        ("plain-wait", "SIGTERM"),
        ("plain-wait", "SIGKILL"),
    ],
)
def test_no_server_survives_its_owner(mode: str, sig: str | None, tmp_path: Path) -> None:
    import signal
    import time

    from biped_pin.viz.server import server_processes

    before = {pid for pid, _ in server_processes()}
    script = tmp_path / "owner.py"
    script.write_text(_OWNER)
    owner = subprocess.Popen(
        [sys.executable, str(script), mode], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    assert owner.stdout is not None
    line = owner.stdout.readline().decode().strip()
    assert line.isdigit(), owner.stderr.read().decode() if owner.stderr else line
    server_pid = int(line)
    if sig is not None:
        assert _alive(server_pid)
        time.sleep(0.2)
        owner.send_signal(getattr(signal, sig))
    owner.wait(20)
    if owner.stderr is not None:
        owner.stderr.close()
    owner.stdout.close()
    assert _wait_gone(server_pid), f"meshcat server {server_pid} outlived its owner ({mode}, {sig})"
    assert {pid for pid, _ in server_processes()} <= before


def test_server_binds_loopback_only_and_port_in_use_is_clear() -> None:
    import socket

    from biped_pin.viz import MeshcatServer, server_processes

    before = {pid for pid, _ in server_processes()}
    with MeshcatServer() as server:
        web_port = int(server.web_url.rsplit(":", 1)[1].split("/")[0])
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert server.web_url.startswith("http://127.0.0.1:")
        assert _listeners(web_port) == ["0100007F"] and _listeners(zmq_port) == ["0100007F"]
        with pytest.raises(VisualizationError, match=f"web port {web_port}.*in use"):
            MeshcatServer(port=web_port).start()
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        with pytest.raises(VisualizationError, match=f"cannot bind web port {port}"):
            biped_pin.viz.Player(biped_pin.load_model(), port=port)
    with pytest.raises(VisualizationError, match="port number"):
        MeshcatServer(port=70000)
    assert _wait_gone(server.pid or -1, 0.1) and {p for p, _ in server_processes()} <= before


def test_player_plays_in_real_time_and_records(run: SimulationResult, biped) -> None:
    import time

    from biped_pin.viz import Player, server_processes

    with Player(biped) as player:
        assert player.url.startswith("http://127.0.0.1:")
        start = time.perf_counter()
        shown = player.play(run, speed=2.0, fps=20)
        wall = time.perf_counter() - start
        assert wall == pytest.approx(DURATION / 2.0, abs=0.25) and 5 <= shown <= 25
        info = player.record(run)
        assert info.duration == pytest.approx(DURATION) and info.n_frames == 37
        page = player.static_html()
        assert page.count("fetch(") >= 40 and "set_animation" not in page[:100]
        with pytest.raises(VisualizationError, match="blocks"):
            player.vis.wait()
        with pytest.raises(VisualizationError, match="blocks"):
            player.vis.get_image()
        cell = player.jupyter_cell(height=300)
        assert player.url in cell.data and "300px" in cell.data
        pid = player.server.pid
    assert pid is not None and _wait_gone(pid, 5.0)
    assert pid not in {p for p, _ in server_processes()}
