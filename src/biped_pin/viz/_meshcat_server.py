"""The meshcat server process started by :class:`biped_pin.viz.server.MeshcatServer`.

``python -m biped_pin.viz._meshcat_server --port P --zmq-port Z`` runs meshcat 0.3.2's
zmq/websocket bridge with two changes:

* its web server listens on 127.0.0.1 only (meshcat's ``app.listen(port)`` binds every
  interface);
* it exits as soon as its owner is gone: on end of file on stdin (the owner holds the only
  write end, which the kernel closes however the owner dies, SIGKILL included) or when it is
  re-parented. It never outlives the process that started it.

A port of 0 means "the first free one from meshcat's default" (7000 web, 6000 zmq). It prints
``zmq_url=...`` and ``web_url=...`` (or one ``error=...`` line and exits 3) on stdout.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
from typing import Any

__all__ = ["HOST", "main"]

HOST = "127.0.0.1"
_EXIT_BIND = 3


def _bridge_class() -> Any:
    import tornado.web
    from meshcat.servers import zmqserver as zs

    class _LocalApp(tornado.web.Application):
        def listen(self, port: int, address: str | None = None, **kwargs: Any) -> Any:
            return super().listen(port, address=HOST, **kwargs)

    class _LocalBridge(zs.ZMQWebSocketBridge):
        def make_app(self) -> Any:
            static = {"path": zs.VIEWER_ROOT, "default_filename": zs.VIEWER_HTML}
            return _LocalApp(
                [
                    (r"/static/(.*)", zs.StaticFileHandlerNoCache, static),
                    (r"/", zs.WebSocketHandler, {"bridge": self}),
                ]
            )

    return _LocalBridge


def _watch_owner(loop: Any, owner: int) -> None:
    import tornado.ioloop

    def on_stdin(fd: int, _events: int) -> None:
        if not os.read(fd, 4096):
            loop.stop()

    def check_parent() -> None:
        if os.getppid() != owner:
            loop.stop()

    loop.add_handler(sys.stdin.fileno(), on_stdin, tornado.ioloop.IOLoop.READ)
    tornado.ioloop.PeriodicCallback(check_parent, 250).start()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--port", type=int, default=0, help="web port (0: first free >= 7000)")
    parser.add_argument("--zmq-port", type=int, default=0, help="zmq port (0: first free >= 6000)")
    args = parser.parse_args(argv)
    owner = os.getppid()
    import zmq

    bridge_cls = _bridge_class()
    zmq_url = f"tcp://{HOST}:{args.zmq_port}" if args.zmq_port else None
    try:
        bridge = bridge_cls(zmq_url=zmq_url, host=HOST, port=args.port or None)
    except (OSError, zmq.ZMQError) as exc:
        what = f"web port {args.port}" if args.port else "a web port"
        if args.zmq_port and isinstance(exc, zmq.ZMQError):
            what = f"zmq port {args.zmq_port}"
        print(f"error=cannot bind {what} on {HOST}: {exc}", flush=True)
        return _EXIT_BIND
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, sys.stdout.fileno())
    _watch_owner(bridge.ioloop, owner)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()
    return 0


if __name__ == "__main__":
    sys.exit(main())
