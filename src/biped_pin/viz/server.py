"""A meshcat server that listens on 127.0.0.1 only and never outlives its owner.

meshcat 0.3.2's own ``Visualizer()`` starts a server that listens on every interface and is
killed only by an ``atexit`` hook, so it survives SIGTERM or SIGKILL of its owner. Here:

* the server (:mod:`biped_pin.viz._meshcat_server`) binds 127.0.0.1 and exits by itself when
  its owner dies, however it dies (end of file on its stdin, re-parenting);
* :class:`MeshcatServer` is a context manager; ``stop()`` is idempotent; an ``atexit`` hook
  and SIGTERM/SIGHUP handlers (installed from the main thread, chaining to the previous
  handler) stop every live server; SIGINT unwinds ``with`` blocks as KeyboardInterrupt;
* a port in use is a :class:`VisualizationError` naming it, and no process is left behind.

Never call meshcat's ``wait()`` or ``get_image()`` without a browser: they block forever.
"""

from __future__ import annotations

import atexit
import contextlib
import os
import re
import selectors
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from types import FrameType, TracebackType
from typing import Any

from biped_pin.errors import VisualizationError

__all__ = ["HOST", "MeshcatServer", "live_servers", "server_processes", "stop_all"]

HOST = "127.0.0.1"
_MODULE = "biped_pin.viz._meshcat_server"
_PATTERN = re.compile(r"meshcat\.servers\.zmqserver|meshcat-server|biped_pin\.viz\._meshcat_server")
_LIVE: set[MeshcatServer] = set()
_LOCK = threading.RLock()  # re-entrant: signal handlers run stop() on the main thread
_HANDLED = (signal.SIGTERM, signal.SIGHUP)
_previous: dict[int, Any] = {}


def _port(name: str, value: int | None) -> int:
    if value is None:
        return 0
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value <= 65535:
        raise VisualizationError(f"{name} = {value!r} must be a port number 1..65535 (or None)")
    return value


class MeshcatServer:
    """One meshcat server subprocess on 127.0.0.1.

    ``port``/``zmq_port``: fixed ports, or ``None`` for the first free ones (7000+/6000+).
    ``timeout`` [s]: how long to wait for the server to come up.
    """

    def __init__(
        self, *, port: int | None = None, zmq_port: int | None = None, timeout: float = 20.0
    ) -> None:
        self.port = _port("port", port)
        self.zmq_port = _port("zmq_port", zmq_port)
        self.timeout = float(timeout)
        self.proc: subprocess.Popen[bytes] | None = None
        self.zmq_url = ""
        self.web_url = ""

    # -- lifecycle -------------------------------------------------------------------------

    def start(self) -> MeshcatServer:
        """Start the server; raise VisualizationError (nothing left running) if it fails."""
        if self.proc is not None:
            return self
        _install_handlers()
        cmd = [sys.executable, "-u", "-m", _MODULE, "--port", str(self.port)]
        cmd += ["--zmq-port", str(self.zmq_port)]
        env = dict(os.environ)
        src = str(Path(__file__).resolve().parents[2])
        env["PYTHONPATH"] = os.pathsep.join(p for p in (src, env.get("PYTHONPATH", "")) if p)
        self.proc = subprocess.Popen(
            cmd,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.DEVNULL,
            env=env,
            start_new_session=True,
        )
        with _LOCK:
            _LIVE.add(self)
        try:
            self._handshake()
        except BaseException:
            self.stop()
            raise
        return self

    def _handshake(self) -> None:
        assert self.proc is not None and self.proc.stdout is not None
        lines: dict[str, str] = {}
        deadline = time.monotonic() + self.timeout
        buf = b""
        with selectors.DefaultSelector() as sel:
            sel.register(self.proc.stdout, selectors.EVENT_READ)
            while "web_url" not in lines:
                left = deadline - time.monotonic()
                if left <= 0 or not sel.select(timeout=left):
                    raise VisualizationError(
                        f"the meshcat server did not start within {self.timeout:g} s"
                    )
                chunk = os.read(self.proc.stdout.fileno(), 4096)
                if not chunk:
                    break
                buf += chunk
                *done, rest = buf.split(b"\n")
                buf = rest
                for line in done:
                    key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                    lines[key] = value
                if "error" in lines:
                    break
        if "error" in lines or "web_url" not in lines:
            reason = lines.get("error", f"it exited with code {self.proc.poll()}")
            raise VisualizationError(
                f"cannot start the meshcat server: {reason}; choose another port "
                "(or none, for the first free one)"
            )
        self.zmq_url, self.web_url = lines["zmq_url"], lines["web_url"]

    @property
    def pid(self) -> int | None:
        """Process id of the running server (None when stopped)."""
        return None if self.proc is None else self.proc.pid

    @property
    def running(self) -> bool:
        return self.proc is not None and self.proc.poll() is None

    def stop(self, timeout: float = 5.0) -> None:
        """Stop the server and reap it (idempotent; safe from signal handlers and atexit)."""
        proc, self.proc = self.proc, None
        with _LOCK:
            _LIVE.discard(self)
        if proc is None:
            return
        for stream in (proc.stdin, proc.stdout):
            if stream is not None:
                with contextlib.suppress(OSError):
                    stream.close()
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                proc.terminate()
            try:
                proc.wait(timeout)
            except subprocess.TimeoutExpired:
                with contextlib.suppress(ProcessLookupError):
                    proc.kill()
                proc.wait(timeout)

    def __enter__(self) -> MeshcatServer:
        return self.start()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.stop()

    def __repr__(self) -> str:
        state = f"pid {self.pid}, {self.web_url}" if self.running else "stopped"
        return f"<MeshcatServer {state}>"


def live_servers() -> tuple[MeshcatServer, ...]:
    """Servers started by this process and not yet stopped."""
    with _LOCK:
        return tuple(_LIVE)


def stop_all() -> None:
    """Stop every live server of this process."""
    for server in live_servers():
        server.stop()


def _on_signal(signum: int, frame: FrameType | None) -> None:
    stop_all()
    previous = _previous.get(signum, signal.SIG_DFL)
    if callable(previous):
        previous(signum, frame)
    elif previous == signal.SIG_DFL:
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)


def _install_handlers() -> None:
    """Once, from the main thread: SIGTERM/SIGHUP stop the servers, then act as before."""
    if _previous or threading.current_thread() is not threading.main_thread():
        return
    for sig in _HANDLED:
        current = signal.getsignal(sig)
        if current is signal.SIG_IGN:
            continue
        _previous[sig] = current
        signal.signal(sig, _on_signal)


atexit.register(stop_all)


def server_processes() -> list[tuple[int, str]]:
    """(pid, command line) of every meshcat server process on this machine (Linux /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            raw = (entry / "cmdline").read_bytes()
            status = (entry / "stat").read_text()
        except OSError:
            continue
        cmd = raw.replace(b"\0", b" ").decode("utf-8", "replace").strip()
        zombie = status.rsplit(")", 1)[-1].split()[:1] == ["Z"]
        if cmd and not zombie and _PATTERN.search(cmd):
            out.append((int(entry.name), cmd))
    return out
