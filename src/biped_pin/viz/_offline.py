"""A meshcat scene kept in memory: meshcat's ``Visualizer`` API with no server at all.

``meshcat.Visualizer()`` always starts a zmq/web server subprocess, although its
``static_html()`` only needs the scene tree the server keeps. :class:`OfflineWindow` stands in
for meshcat's ``ViewerWindow``: it records every command exactly as the server's scene tree
does (same msgpack bytes, same caching and replacement rules), and :func:`scene_page` packs
them with meshcat's own viewer script into one HTML file, like ``static_html()``.

One difference from meshcat's page: the commands are decoded synchronously, in order
(``atob`` + ``handle_command_bytearray``) instead of by one ``fetch(data:...)`` promise each,
so the scene is complete when the page's scripts have run, and nothing is fetched.
"""

from __future__ import annotations

import base64
import html
from typing import Any

from biped_pin.errors import VisualizationError
from biped_pin.viz._deps import meshcat_viewer_js, require

__all__ = ["OfflineWindow", "offline_visualizer", "scene_page"]

_NO_BROWSER = (
    "this meshcat scene has no server and no browser: {what} would block forever; "
    "export it with static_html() or use a Player (live server) instead"
)


class OfflineWindow:
    """Stand-in for ``meshcat.visualizer.ViewerWindow`` that keeps the scene tree in memory."""

    server_proc = None
    zmq_url = ""
    web_url = ""

    def __init__(self, title: str = "biped_pin") -> None:
        tree = require("meshcat.servers.tree")
        self._umsgpack = require("umsgpack", package="u-msgpack-python")
        self._pack = _packer(self._umsgpack)
        self._tree_mod = tree
        self.tree: Any = tree.SceneTree()
        self.title = title
        self.n_commands = 0

    def send(self, command: Any) -> None:
        """Record one meshcat command (``SetObject``, ``SetTransform``, ...)."""
        data = command.lower()
        kind = str(data["type"])
        packed = self._pack(data)
        path = [p for p in str(data.get("path", "")).split("/") if p]
        node = self._tree_mod.find_node(self.tree, path)
        self.n_commands += 1
        if kind == "set_transform":
            node.transform = packed
        elif kind == "set_object":
            node.object = packed
            node.properties = []
        elif kind == "set_property":
            node.properties.append(packed)
        elif kind == "set_animation":
            node.animation = packed
        elif kind == "delete":
            self._delete(path)
        else:
            raise VisualizationError(f"meshcat command {kind!r} cannot be kept in a static scene")

    def _delete(self, path: list[str]) -> None:
        if not path:
            self.tree = self._tree_mod.SceneTree()
            return
        parent = self._tree_mod.find_node(self.tree, path[:-1])
        parent.pop(path[-1], None)

    def commands(self) -> list[bytes]:
        """The scene as msgpack commands: objects, properties, transforms, then animations."""
        out: list[bytes] = []
        animations: list[bytes] = []
        for node in self._tree_mod.walk(self.tree):
            if node.object is not None:
                out.append(node.object)
            out.extend(node.properties)
            if node.transform is not None:
                out.append(node.transform)
            if node.animation is not None:
                animations.append(node.animation)
        return out + animations

    def get_scene(self) -> str:
        """The standalone HTML of the scene (what meshcat's ``static_html()`` returns)."""
        return scene_page(self.commands(), title=self.title)

    def request_web_url(self) -> str:
        return ""

    def open(self) -> OfflineWindow:
        raise VisualizationError(_NO_BROWSER.format(what="open()"))

    def wait(self) -> str:
        raise VisualizationError(_NO_BROWSER.format(what="wait()"))

    def get_image(self, *_: Any) -> Any:
        raise VisualizationError(_NO_BROWSER.format(what="get_image()/captureImage()"))

    def close(self) -> None:
        """Nothing to close (no sockets, no process)."""


def _packer(umsgpack: Any) -> Any:
    """``packb`` giving meshcat's bytes: msgpack's C encoder where installed (the same bytes
    as meshcat's pure-Python u-msgpack for these commands: maps, arrays, str, bin, int,
    float64 and meshcat's numpy Ext; 2 ms instead of 41 ms for a run's animation), else
    u-msgpack itself; a command msgpack refuses is packed by u-msgpack."""
    try:
        import msgpack
    except ImportError:
        return umsgpack.packb

    def ext(obj: Any) -> Any:
        if isinstance(obj, umsgpack.Ext):
            return msgpack.ExtType(obj.type, obj.data)
        raise TypeError(type(obj).__name__)

    def packb(data: Any) -> bytes:
        try:
            return bytes(msgpack.packb(data, default=ext, use_bin_type=True))
        except (TypeError, ValueError, OverflowError):
            return bytes(umsgpack.packb(data))

    return packb


def offline_visualizer(title: str = "biped_pin") -> Any:
    """A ``meshcat.Visualizer`` on an :class:`OfflineWindow` (no server is started)."""
    meshcat = require("meshcat")
    return meshcat.Visualizer(window=OfflineWindow(title))


_PAGE = """<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>{title}</title>
<style>body {{margin: 0;}} #meshcat-pane {{width: 100vw; height: 100vh; overflow: hidden;}}
</style></head>
<body>
<div id="meshcat-pane"></div>
<script>
{viewer_js}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
(function () {{
  var commands = [
{commands}
  ];
  for (var k = 0; k < commands.length; k++) {{
    var s = atob(commands[k]);
    var bytes = new Uint8Array(s.length);
    for (var i = 0; i < s.length; i++) {{ bytes[i] = s.charCodeAt(i); }}
    viewer.handle_command_bytearray(bytes);
  }}
  window.meshcatCommandCount = commands.length;
}})();
</script>
</body>
</html>
"""


def scene_page(commands: list[bytes], *, title: str = "biped_pin") -> str:
    """One HTML page: meshcat's viewer script inlined, then the scene commands in order."""
    viewer_js = meshcat_viewer_js().read_text(encoding="utf-8")
    if "</script" in viewer_js.lower():
        raise VisualizationError("meshcat's viewer script contains '</script': cannot inline it")
    lines = ",\n".join(f'    "{base64.b64encode(c).decode("ascii")}"' for c in commands)
    return _PAGE.format(title=html.escape(title), viewer_js=viewer_js, commands=lines)
