"""Live meshcat viewer of a biped: show poses, play a run in (scaled) real time, record it.

Example::

    with Player(bm) as player:          # starts a server on 127.0.0.1, stops it on exit
        print(player.url)               # open in a browser tab, or player.jupyter_cell()
        player.play(result, speed=0.5)  # half real time
        player.record(result, AnimationOptions(fps=30))  # play/pause/scrub in the page

Nothing here blocks without a browser: meshcat's ``wait()`` and ``get_image()`` are refused
(they never return headless), and every server call times out.
"""

from __future__ import annotations

import contextlib
import math
import time
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from biped_pin.errors import ConfigError, VisualizationError
from biped_pin.model.loader import BipedModel
from biped_pin.sim.result import SimulationResult
from biped_pin.viz._deps import require
from biped_pin.viz.animation import (
    AnimationInfo,
    AnimationOptions,
    check_model,
    frame_times,
    record_animation,
    sample,
    write_text,
)
from biped_pin.viz.scene import BipedScene, SceneStyle
from biped_pin.viz.server import MeshcatServer

__all__ = ["Player"]

_BLOCKS = (
    "meshcat's {what} blocks the server forever when no browser is connected (and a "
    "timed-out request leaves it stuck), so it is refused; open Player.url in a browser, or "
    "export the animation as static HTML and screenshot that"
)


def _live_window(server: MeshcatServer, timeout: float) -> Any:
    """A meshcat ViewerWindow on ``server`` whose socket calls time out instead of hanging."""
    visualizer = require("meshcat.visualizer")
    zmq = require("zmq", package="pyzmq")

    class _Window(visualizer.ViewerWindow):  # type: ignore[name-defined]
        def __init__(self) -> None:
            self.server_proc = None
            self.zmq_url, self.web_url = server.zmq_url, server.web_url
            self.connect_zmq()

        def connect_zmq(self) -> None:
            self.zmq_socket = self.context.socket(zmq.REQ)
            ms = int(1000 * timeout)
            for opt, value in ((zmq.RCVTIMEO, ms), (zmq.SNDTIMEO, ms), (zmq.LINGER, 0)):
                self.zmq_socket.setsockopt(opt, value)
            self.zmq_socket.connect(self.zmq_url)

        def _call(self, frames: list[bytes]) -> bytes:
            try:
                self.zmq_socket.send_multipart(frames)
                return bytes(self.zmq_socket.recv())
            except zmq.error.Again as exc:
                self.close()
                self.connect_zmq()
                raise VisualizationError(
                    f"the meshcat server at {self.web_url} did not answer within {timeout:g} s"
                ) from exc

        def send(self, command: Any) -> None:
            umsgpack = require("umsgpack", package="u-msgpack-python")
            data = command.lower()
            self._call([data["type"].encode(), data["path"].encode(), umsgpack.packb(data)])

        def get_scene(self) -> str:
            return self._call([b"get_scene"]).decode("utf-8")

        def wait(self) -> str:
            raise VisualizationError(_BLOCKS.format(what="wait()"))

        def get_image(self, *_: Any) -> Any:
            raise VisualizationError(_BLOCKS.format(what="get_image()/captureImage()"))

        def close(self) -> None:
            with contextlib.suppress(zmq.ZMQError):
                self.zmq_socket.close(linger=0)

    return _Window()


class Player:
    """A model in a live meshcat viewer (its own server unless ``server`` is given).

    ``ghost``: also show a translucent copy at the desired pose. ``timeout`` [s]: longest wait
    for the server to answer one command.
    """

    def __init__(
        self,
        model: BipedModel,
        *,
        server: MeshcatServer | None = None,
        port: int | None = None,
        ghost: bool = True,
        style: SceneStyle | None = None,
        timeout: float = 10.0,
    ) -> None:
        meshcat = require("meshcat")
        self.model = model
        self._owns_server = server is None
        self.server = server if server is not None else MeshcatServer(port=port)
        try:
            self.server.start()
            self._window = _live_window(self.server, timeout)
            self.vis = meshcat.Visualizer(window=self._window)
            self.scene = BipedScene(self.vis, model, ghost=ghost, style=style)
        except BaseException:
            self.close()
            raise

    @property
    def url(self) -> str:
        """Address of the viewer page (on 127.0.0.1)."""
        return self.server.web_url

    def jupyter_cell(self, height: int = 400) -> Any:
        """The live viewer in a notebook cell (an IFrame on :attr:`url`; never blocks)."""
        return self.vis.jupyter_cell(height=height)

    def display(self, q: Any, q_des: Any = None) -> None:
        """Show the pose q [rad] (and the ghost at q_des [rad])."""
        self.scene.display(q, q_des)

    def play(self, result: SimulationResult, *, speed: float = 1.0, fps: float = 30.0) -> int:
        """Play ``result`` live at ``speed`` x real time, at most ``fps`` frames per second.

        Frames are dropped when the viewer cannot keep up, so the run lasts
        ``result.duration / speed`` [s] of wall time. Returns the number of frames shown.
        """
        check_model(result, self.model)
        if isinstance(speed, bool) or not (math.isfinite(speed) and speed > 0):
            raise ConfigError(f"speed = {speed!r} must be finite and > 0 (1 = real time)")
        AnimationOptions(fps=fps)
        times = frame_times(result.duration, fps)
        q, q_des = sample(result, times, "q"), sample(result, times, "q_des")
        start, shown, k = time.perf_counter(), 0, 0
        while k < len(times):
            self.scene.display(q[k], q_des[k])
            shown += 1
            if k == len(times) - 1:
                break
            now = (time.perf_counter() - start) * speed
            k_next = max(k + 1, int(np.searchsorted(times, now, side="right")) - 1)
            k = min(k_next, len(times) - 1)
            delay = (times[k] - now) / speed
            if delay > 0:
                time.sleep(delay)
        return shown

    def record(
        self, result: SimulationResult, options: AnimationOptions | None = None
    ) -> AnimationInfo:
        """Send ``result`` as a meshcat Animation (play / pause / scrub in the page)."""
        options = options or AnimationOptions(ghost=self.scene.ghost is not None)
        check_model(result, self.model)
        anim, info = record_animation(self.scene, result, options)
        self.vis.set_animation(anim, play=options.play, repetitions=options.repetitions)
        return info

    def static_html(self) -> str:
        """The current scene as standalone HTML (meshcat's ``static_html()``)."""
        return str(self.vis.static_html())

    def save_html(self, out_path: str | Path) -> Path:
        """Write :meth:`static_html` to ``out_path`` atomically."""
        return write_text(out_path, self.static_html())

    def close(self) -> None:
        """Close the socket and stop the server if this player started it (idempotent)."""
        window = getattr(self, "_window", None)
        if window is not None:
            window.close()
        if self._owns_server:
            self.server.stop()

    def __enter__(self) -> Player:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
