"""The app as a user meets it: ``biped-pin app`` in a subprocess, its page in a real headless
Chromium (Debian's, driven by Playwright; no browser download).

Opens the page, changes a gain and the simulation time, presses Run, waits for completion
and checks that the summary shown is the one a direct :func:`biped_pin.simulate` call with
the same inputs gives, that the embedded animation renders (live WebGL context, the model's
meshes, the clip lasts the simulated time), that the page used no network, and that Ctrl-C
stops the server with nothing left behind; and that notebooks/04_app.ipynb, executed, shows
the app and its results offline. Without Chromium these tests skip locally and fail
in CI (as tests/test_browser.py).
"""

from __future__ import annotations

import ctypes
import os
import queue
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

import pytest

import biped_pin
from biped_pin.control.laws import PDGravity
from biped_pin.control.stability import AccuracyWarning
from biped_pin.gait.normative import gait_reference
from biped_pin.outputs.figures import FIGURES

KP, KV, T = 900.0, 20.0, 2.5  # [N m/rad], [N m s/rad] the changed gains, [s] the changed time
FPS = 30.0  # [1/s] the app's animation rate
_READY = "() => window.viewer && viewer.animator && viewer.animator.actions.length > 0"


def _descendants(pid: int) -> set[int]:
    """Every live process below ``pid`` (from /proc)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    out, todo = set(), [pid]
    while todo:
        for child in children.get(todo.pop(), []):
            out.add(child)
            todo.append(child)
    return out


def _alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


def _die_with_parent() -> None:
    """In the server's process before it starts: SIGTERM (a clean stop) when the test process
    dies, even by SIGKILL (Linux ``prctl(PR_SET_PDEATHSIG)``)."""
    if sys.platform.startswith("linux"):
        ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG


class _App:
    """``biped-pin app --port 0`` in a subprocess; ``url`` as it printed it."""

    def __init__(self) -> None:
        env = {**os.environ, "PYTHONUNBUFFERED": "1"}
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "biped_pin.cli", "app", "--port", "0"],
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            text=True,
            env=env,
            preexec_fn=_die_with_parent,
        )
        self.lines: queue.Queue[str] = queue.Queue()
        self.stderr: list[str] = []
        threading.Thread(target=self._pump, args=(self.proc.stdout, True), daemon=True).start()
        threading.Thread(target=self._pump, args=(self.proc.stderr, False), daemon=True).start()
        try:
            try:
                line = self.lines.get(timeout=120)
            except queue.Empty:
                pytest.fail(f"biped-pin app printed no address in 120 s: {self.stderr}")
            match = re.search(r"serving (http://127\.0\.0\.1:(\d+)/)", line)
            assert match, line
        except BaseException:  # never leave the server behind
            self.proc.kill()
            self.proc.wait()
            raise
        self.url, self.port = match.group(1), int(match.group(2))

    def _pump(self, stream: Any, out: bool) -> None:
        for line in stream:
            (self.lines.put if out else self.stderr.append)(line)

    def stop(self) -> tuple[int, set[int]]:
        """Ctrl-C; return the exit code and the processes it had started."""
        below = _descendants(self.proc.pid)
        self.proc.send_signal(signal.SIGINT)
        try:
            code = self.proc.wait(timeout=30)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.wait()
            pytest.fail("biped-pin app did not stop within 30 s of Ctrl-C")
        return code, below


@pytest.fixture(scope="module")
def direct() -> tuple[biped_pin.SimulationResult, list[str]]:
    """The same inputs, straight through the API: the shipped biped, OpenSim gait of the
    config's defaults (period 1.1 s, 3 cycles, transitions of one period), PD + gravity
    Kp = KP, Kv = KV, RK4 dt = 1 ms, for T seconds; and the warnings it raises."""
    bm = biped_pin.load_model()
    ref = gait_reference(bm, period=1.1, cycles=3)
    with pytest.warns(AccuracyWarning) as caught:  # Kv = 20: RK4 at 1 ms is a few % off
        result = biped_pin.simulate(bm, ref, PDGravity(kp=KP, kv=KV), duration=T, dt=1e-3)
    return result, [f"AccuracyWarning: {w.message}" for w in caught]


def _enter(page: Any, name: str, value: str) -> None:
    box = page.locator(f".biped-{name} input")
    box.fill(value)
    box.press("Enter")


def test_the_app_runs_what_the_user_entered_and_stops_cleanly(
    browser: Any, direct: tuple[biped_pin.SimulationResult, list[str]]
) -> None:
    result, notes = direct
    app = _App()
    requests: list[str] = []
    errors: list[str] = []
    try:
        page = browser.new_page(viewport={"width": 1400, "height": 1000})
        page.on("request", lambda r: requests.append(r.url))
        page.on("pageerror", lambda e: errors.append(str(e)))
        page.goto(app.url)
        run = page.locator(".biped-run button")
        run.wait_for(timeout=30_000)
        # the status pane may render after the button: wait for its state, then read it
        page.locator(".biped-status[data-state=ready]").wait_for(timeout=30_000)
        assert page.locator(".biped-status").inner_text().startswith("ready")

        # a bad input: one clear message on the page, and the page goes on working
        _enter(page, "simulation-dt", "0.5")
        run.click()
        page.locator(".biped-status[data-state=error]").wait_for(timeout=60_000)
        assert "dt" in page.locator(".biped-status").inner_text()

        _enter(page, "simulation-dt", "0.001")
        _enter(page, "controller-kp", f"{KP:g}")
        _enter(page, "controller-kv", f"{KV:g}")
        _enter(page, "run-duration", f"{T:g}")
        page.wait_for_timeout(300)  # the last change reaches the server
        bar = page.locator(".biped-progress progress")
        run.click()
        done = page.locator(".biped-status[data-state=done]")
        seen = []  # the progress bar while the run goes on
        deadline = time.monotonic() + 180.0
        while not done.count() and time.monotonic() < deadline:
            seen.append(int(bar.get_attribute("value") or 0))
            page.wait_for_timeout(20)
        done.wait_for(timeout=1_000)
        assert bar.get_attribute("value") == "100"
        assert seen == sorted(seen) and any(0 < v < 100 for v in seen), seen

        shown = page.locator(".biped-summary").inner_text()
        assert shown.rstrip("\n") == result.summary().to_text()
        assert page.locator(".biped-warning").all_inner_texts() == notes
        assert f"{T:.3f} s simulated" in page.locator(".biped-facts").inner_text()
        names = sorted(page.locator(".biped-plot img").evaluate_all("e => e.map(i => i.alt)"))
        assert names == sorted(f.stem for f in FIGURES if f.applies is None or f.applies(result))

        frame = next(f for f in page.frames if f.url == "about:srcdoc")
        frame.wait_for_function(_READY, timeout=60_000)
        info = frame.evaluate(
            """() => {
                const gl = viewer.renderer.getContext();
                let meshes = 0;
                viewer.scene_tree.find(["meshcat", "biped", "visuals"]).object
                    .traverse(o => { if (o.isMesh) meshes++; });
                return {kind: gl.constructor.name, lost: gl.isContextLost(), meshes,
                        duration: viewer.animator.duration};
            }"""
        )
        n = len(biped_pin.load_model().visual_model.geometryObjects)
        assert info["kind"] in ("WebGLRenderingContext", "WebGL2RenderingContext"), info
        assert not info["lost"] and info["meshes"] == n > 0
        assert abs(info["duration"] - T) < 1.0 / FPS, info
        page.close()
        assert errors == []
        local = (app.url, f"ws://127.0.0.1:{app.port}/", "blob:", "data:", "about:")
        assert requests and all(u.startswith(local) for u in requests), requests
    finally:
        code, below = app.stop()
    assert code == 0, app.stderr
    assert any("stopped" in line for line in app.stderr), app.stderr
    deadline = time.monotonic() + 5.0
    while any(_alive(p) for p in below) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [p for p in below if _alive(p)], below
    assert not _alive(app.proc.pid)
    with socket.socket() as s, pytest.raises(ConnectionRefusedError):
        s.connect(("127.0.0.1", app.port))


def _notebook_page(tmp: Path) -> Path:
    """notebooks/04_app.ipynb executed, its outputs laid out as a notebook front end does
    (scripts run, HTML inserted, in order) in one offline HTML file."""
    from test_notebooks import NOTEBOOKS, _require

    nbformat, nbclient = _require("nbformat"), _require("nbclient")
    _require("ipykernel")
    path = next(p for p in NOTEBOOKS if p.stem == "04_app")
    nb = nbformat.read(path, as_version=4)
    nbclient.NotebookClient(nb, timeout=120, kernel_name="python3").execute()
    parts = ["<!DOCTYPE html><html><head><meta charset='utf-8'></head><body>"]
    for cell in nb.cells:
        for out in cell.get("outputs", []):
            data = out.get("data", {})
            if "application/javascript" in data:
                parts.append(f"<script>{data['application/javascript']}</script>")
            elif "text/html" in data:
                parts.append(f"<div>{data['text/html']}</div>")
    page = tmp / "04_app.html"
    page.write_text("\n".join([*parts, "</body></html>"]), encoding="utf-8")
    return page


def test_the_notebook_shows_the_app_inline_and_offline(
    browser: Any, tmp_path: Path, direct: tuple[biped_pin.SimulationResult, list[str]]
) -> None:
    page_file = _notebook_page(tmp_path)
    requests: list[str] = []
    errors: list[str] = []
    page = browser.new_page(viewport={"width": 1400, "height": 1000})
    page.on("request", lambda r: requests.append(r.url))
    page.on("pageerror", lambda e: errors.append(str(e)))
    page.goto(page_file.as_uri())
    page.locator(".biped-run button").first.wait_for(timeout=30_000)
    assert page.locator(".biped-controller-kp input").first.input_value() == ""  # at display
    shown = page.locator(".biped-summary").first.inner_text()
    assert "duration 3.000 s, status complete" in shown
    assert page.locator(".biped-plot img").count() == len(
        [f for f in FIGURES if f.applies is None or f.applies(direct[0])]
    )
    frame = next(f for f in page.frames if f.url == "about:srcdoc")
    frame.wait_for_function(_READY, timeout=60_000)
    duration = frame.evaluate("() => viewer.animator.duration")
    assert abs(duration - 3.0) < 1.0 / 20.0  # the notebook's app records at 20 frames/s
    page.close()
    assert errors == []
    assert all(u.startswith(("file:", "data:", "about:", "blob:")) for u in requests), requests
