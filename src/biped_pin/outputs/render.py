"""One drawing of a matplotlib Figure, written as PNG and SVG.

``savefig`` twice (PNG, then SVG) walks the figure's artists twice, and the second walk at
72 dpi measures every text again: about a third of a figure's rendering time here.
:func:`png_and_svg` walks them once with a renderer that hands every drawing call to
matplotlib's Agg renderer (the PNG, the same pixels as ``savefig(format="png")``) and to its
SVG renderer. The SVG therefore has the PNG's layout exactly; its coordinates are the PNG's
pixels (``viewBox``), its ``width``/``height`` the figure's size in points as in matplotlib's
own SVG, and line widths, dash patterns and font sizes, which matplotlib gives in points,
are scaled to those pixels (``dpi / 72``). Text stays text (``svg.fonttype = "none"``).

The PNG holds the Agg drawing's pixels exactly, as ``savefig(format="png")`` would, but is
encoded here (:func:`_png`): RGB when every pixel is opaque (a run's figures always are),
rows unfiltered, one zlib stream at ``png_level``. Pillow's encoder, which matplotlib uses,
filters every row of the RGBA image and took 22 ms a figure here, this one 10 ms (the files
are about 10 % smaller).
"""

from __future__ import annotations

import io
import struct
import zlib
from typing import Any

import numpy as np

__all__ = ["png_and_svg", "warm_up"]


def _renderers() -> tuple[type, type]:
    """The two renderer classes (defined on first use: matplotlib is imported only to draw)."""
    global _CLASSES
    if _CLASSES is not None:
        return _CLASSES
    from matplotlib.backends.backend_agg import RendererAgg
    from matplotlib.backends.backend_svg import RendererSVG

    class ScaledGC:
        """A graphics context whose line width and dashes [pt] are in pixels."""

        def __init__(self, gc: Any, scale: float) -> None:
            self._gc, self._scale = gc, scale

        def __getattr__(self, name: str) -> Any:
            return getattr(self._gc, name)

        def get_linewidth(self) -> float:
            return float(self._gc.get_linewidth()) * self._scale

        def get_dashes(self) -> tuple[Any, Any]:
            offset, seq = self._gc.get_dashes()
            if seq is None:
                return offset, seq
            return (offset or 0.0) * self._scale, [v * self._scale for v in seq]

    class PixelSVG(RendererSVG):
        """matplotlib's SVG renderer fed the Agg drawing's pixel coordinates."""

        def __init__(self, width: float, height: float, fh: Any, dpi: float, meta: Any) -> None:
            # images come in the drawing's pixels, which are the user units: 72 "dpi"
            super().__init__(width, height, fh, image_dpi=72, metadata=meta)
            self._scale = dpi / 72.0

        def _get_style_dict(self, gc: Any, rgbFace: Any) -> Any:
            return super()._get_style_dict(ScaledGC(gc, self._scale), rgbFace)

        def draw_text(self, gc: Any, x: float, y: float, s: str, prop: Any, angle: float,
                      ismath: Any = False, mtext: Any = None) -> None:  # fmt: skip
            prop = prop.copy()
            prop.set_size(prop.get_size_in_points() * self._scale)
            super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)

    class Tee(RendererAgg):
        """The Agg renderer (it answers every layout question), each drawing call also sent
        to the SVG renderer; a rasterised artist (``rasterized=True``) goes to the SVG as an
        image of the same pixels, as matplotlib's mixed-mode renderer does."""

        def __init__(self, width: float, height: float, dpi: float, svg: Any) -> None:
            super().__init__(width, height, dpi)
            self.svg = svg
            self.raster: Any = None  # while rasterising: the SVG's image

        def vector(self) -> Any:
            """Where the SVG's share of a drawing call goes."""
            return self.svg if self.raster is None else self.raster

        def _update_methods(self) -> None:  # Agg binds its C++ methods on the instance
            super()._update_methods()
            for name in ("draw_gouraud_triangles", "draw_image", "draw_markers",
                         "draw_path_collection", "draw_quad_mesh"):  # fmt: skip
                setattr(self, name, _both(getattr(self, name), name, self))

        def draw_path(self, gc: Any, path: Any, transform: Any, rgbFace: Any = None) -> None:
            super().draw_path(gc, path, transform, rgbFace)
            self.vector().draw_path(gc, path, transform, rgbFace)

        def draw_text(self, gc: Any, x: float, y: float, s: str, prop: Any, angle: float,
                      ismath: Any = False, mtext: Any = None) -> None:  # fmt: skip
            super().draw_text(gc, x, y, s, prop, angle, ismath, mtext)
            self.vector().draw_text(gc, x, y, s, prop, angle, ismath, mtext)

        def open_group(self, s: str, gid: Any = None) -> None:
            self.vector().open_group(s, gid)

        def close_group(self, s: str) -> None:
            self.vector().close_group(s)

        def start_rasterizing(self) -> None:
            self.raster = RendererAgg(self.width, self.height, self.dpi)

        def stop_rasterizing(self) -> None:
            import numpy as np
            from matplotlib.cbook import _get_nonzero_slices  # type: ignore[attr-defined]

            image = np.asarray(self.raster.buffer_rgba())
            self.raster = None
            rows, cols = _get_nonzero_slices(image[..., 3])
            cropped = image[rows, cols]
            if cropped.size:
                gc = self.svg.new_gc()
                self.svg.draw_image(gc, cols.start, self.height - rows.stop, cropped[::-1])
                gc.restore()

    _CLASSES = (Tee, PixelSVG)
    return _CLASSES


_CLASSES: tuple[type, type] | None = None


def _both(agg_method: Any, name: str, tee: Any) -> Any:
    def call(*args: Any, **kwargs: Any) -> Any:
        agg_method(*args, **kwargs)
        getattr(tee.vector(), name)(*args, **kwargs)

    return call


def png_and_svg(fig: Any, *, dpi: float, salt: str, png_level: int = 1) -> tuple[bytes, bytes]:
    """PNG (``dpi`` [1/in], zlib level ``png_level``: :func:`_png`) and SVG bytes of
    ``fig`` from one walk of its artists. ``salt``: the SVG's id salt (``svg.hashsalt``: the
    same figure gives the same bytes). The figure must have no layout engine (its margins
    fixed, as every figure of a run: :func:`biped_pin.outputs.time_figure.fixed_margins`)."""
    import matplotlib as mpl

    tee_cls, svg_cls = _renderers()
    fig.set_dpi(dpi)
    width, height = fig.bbox.size  # [px]
    w_pt, h_pt = (float(v) * 72.0 for v in fig.get_size_inches())
    text = io.StringIO()
    with mpl.rc_context({"svg.fonttype": "none", "svg.hashsalt": salt}):
        svg = svg_cls(width, height, text, dpi, {"Date": None})
        renderer = tee_cls(width, height, dpi, svg)
        fig.draw(renderer)
        svg.finalize()
    png = _png(np.asarray(renderer.buffer_rgba()), dpi=dpi, level=png_level)
    page = text.getvalue()
    from matplotlib.backends.backend_svg import _short_float_fmt as fmt

    size = f'width="{fmt(width)}pt" height="{fmt(height)}pt"'
    if size not in page[:1000]:  # pragma: no cover - matplotlib changed its header
        raise RuntimeError("unexpected SVG header from matplotlib")
    page = page.replace(size, f'width="{fmt(w_pt)}pt" height="{fmt(h_pt)}pt"', 1)
    return png, page.encode("utf-8")


def _chunk(tag: bytes, data: bytes) -> bytes:
    crc = zlib.crc32(tag + data) & 0xFFFFFFFF
    return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)


def _png(rgba: np.ndarray, *, dpi: float, level: int) -> bytes:
    """A PNG file of an ``(height, width, 4)`` uint8 image (rows top first): 8-bit RGB
    (colour type 2) when every alpha is 255, else RGBA (6); filter 0 on every row, the rows
    deflated at zlib ``level``; the resolution ``dpi`` [1/in] in a pHYs chunk [1/m] and
    matplotlib's Software text chunk, as matplotlib writes them (PNG specification, ISO/IEC
    15948, sections 11.2.2, 11.3.5.3, 11.3.4.3)."""
    import matplotlib

    height, width, _ = rgba.shape
    opaque = bool(rgba[..., 3].min() == 255)
    pixels = rgba[..., :3] if opaque else rgba
    rows = np.empty((height, 1 + width * pixels.shape[2]), np.uint8)
    rows[:, 0] = 0  # filter type 0 (none) before each row
    np.copyto(rows[:, 1:].reshape(pixels.shape), pixels)
    header = struct.pack(">IIBBBBB", width, height, 8, 2 if opaque else 6, 0, 0, 0)
    per_metre = round(dpi / 0.0254)
    software = b"Software\0Matplotlib version" + matplotlib.__version__.encode("latin-1")
    software += b", https://matplotlib.org/"
    return b"".join((
        b"\x89PNG\r\n\x1a\n",
        _chunk(b"IHDR", header),
        _chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),
        _chunk(b"tEXt", software),
        _chunk(b"IDAT", zlib.compress(rows.data, level)),
        _chunk(b"IEND", b""),
    ))  # fmt: skip


def warm_up(dpi: float) -> None:
    """Draw one small figure with a line, a legend and labels through :func:`png_and_svg`
    (loads the fonts, the glyph caches and the renderers), so that processes forked after
    this start their first figure warm."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2.0, 1.5))
    ax = fig.subplots()
    ax.plot([0.0, 1.0], [0.0, 1.0], "--", label="x")
    ax.set_xlabel("time [s]")
    ax.legend(fontsize=8, loc="upper left")
    ax.set_title("warm-up", fontsize=9)
    fig.subplots_adjust(left=0.25, right=0.95, bottom=0.25, top=0.85)
    png_and_svg(fig, dpi=dpi, salt="warm-up")
