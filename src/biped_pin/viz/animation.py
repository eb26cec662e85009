"""Record a run as a meshcat ``Animation`` and export it as one standalone HTML file.

The animation samples the run at a chosen frame rate, t_k = k / fps, plus a last frame at the
end of the run, so the clip's duration equals the simulated time exactly. The HTML file holds
meshcat's viewer script and the scene; it plays from ``file://`` with no server and no
network, with meshcat's play / pause / reset buttons and time scrubber (Open Controls ->
Animations).

Memory and file size are bounded whatever the run's length: a recording holds at most
:data:`MAX_FRAMES` frames and about :data:`MAX_ANIMATION_BYTES` of tracks; a longer run is
decimated (a lower frame rate, stated in :class:`AnimationInfo` and in the CLI's output).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin._checks import is_finite
from biped_pin._files import atomic_write_text
from biped_pin.errors import ConfigError, ResultsFileError, VisualizationError
from biped_pin.model.loader import BipedModel
from biped_pin.sim.result import SimulationResult
from biped_pin.viz._deps import require
from biped_pin.viz.scene import LEG_COLOUR_NAMES, LEG_COLOURS, BipedScene, SceneStyle

__all__ = [
    "MAX_ANIMATION_BYTES",
    "MAX_FRAMES",
    "AnimationInfo",
    "AnimationOptions",
    "build_pose_html",
    "build_scene_html",
    "capped_fps",
    "check_model",
    "check_writable",
    "export_animation_html",
    "frame_times",
    "legend_text",
    "notebook_iframe",
    "preload",
    "record_animation",
    "sample",
]


MAX_FRAMES = 5000
"""Frames of one recording at most: 2 min 47 s at 30 frames/s; a longer run is decimated."""
MAX_ANIMATION_BYTES = 25_000_000
"""Approximate size of the recorded tracks at most [bytes] (the viewer script adds ~0.9 MB)."""
_BYTES_PER_NODE_FRAME = 150
"""Measured: 3.7 kB per frame for the shipped biped's 26 animated nodes (robot and ghost)."""


@dataclass(frozen=True)
class AnimationOptions:
    """How a run is recorded: ``fps`` [1/s], ghost of q_des, foot traces, autoplay."""

    fps: float = 30.0
    ghost: bool = True
    traces: bool = True
    play: bool = True
    repetitions: int = 1
    style: SceneStyle = field(default_factory=SceneStyle)

    def __post_init__(self) -> None:
        fps = self.fps
        if not isinstance(fps, int | float) or not is_finite(fps):
            raise ConfigError(f"fps = {fps!r} must be a finite number [1/s]")
        if not 1.0 <= float(fps) <= 240.0:
            raise ConfigError(f"fps = {fps!r} must lie in [1, 240] frames per second")
        if type(self.repetitions) is not int or self.repetitions < 1:
            raise ConfigError(f"repetitions = {self.repetitions!r} must be an integer >= 1")


@dataclass(frozen=True)
class AnimationInfo:
    """What was recorded: ``duration`` [s] (== the run's), frames, ``fps`` [1/s], meshes."""

    duration: float
    n_frames: int
    fps: float
    n_meshes: int
    n_ghost_meshes: int
    n_traces: int
    requested_fps: float = 0.0

    @property
    def decimated(self) -> bool:
        """True if the frame cap lowered the frame rate below the requested one."""
        return self.fps < self.requested_fps

    def describe(self) -> str:
        """One sentence: duration, frame rate and frames, and the decimation if any."""
        text = f"{self.duration:.3f} s at {self.fps:.4g} frames/s ({self.n_frames} frames)"
        if self.decimated:
            text += (
                f", decimated from {self.requested_fps:g} frames/s to stay within "
                f"{MAX_FRAMES} frames and about {MAX_ANIMATION_BYTES / 1e6:g} MB"
            )
        return text


def capped_fps(duration: float, fps: float, n_nodes: int) -> float:
    """The frame rate [1/s] of a recording of ``duration`` [s]: ``fps``, or lower so that
    it holds at most MAX_FRAMES frames and about MAX_ANIMATION_BYTES for ``n_nodes``."""
    by_size = MAX_ANIMATION_BYTES // max(1, n_nodes * _BYTES_PER_NODE_FRAME)
    cap = max(2, min(MAX_FRAMES, int(by_size)))
    if not math.isfinite(duration) or duration <= 0 or duration * fps + 2 <= cap:
        return fps
    return (cap - 2) / duration


def check_model(result: SimulationResult, model: BipedModel) -> None:
    """Raise :class:`ResultsFileError` unless ``result`` was made with ``model``."""
    if result.info.model_fingerprint != model.fingerprint:
        raise ResultsFileError(
            f"the result comes from model {result.info.model_name!r} (fingerprint "
            f"{result.info.model_fingerprint}), not from the given model {model.name!r} "
            f"(fingerprint {model.fingerprint}); load the model the result was made with"
        )
    if result.q.shape[1:] != (model.nq,):
        raise ResultsFileError(
            f"the result has {result.q.shape[1:]} joints, model {model.name!r} has {model.nq}"
        )


def check_writable(out_path: str | Path) -> Path:
    """Fail early (VisualizationError) if ``out_path`` cannot be written as a file."""
    path = Path(out_path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise VisualizationError(f"cannot write {str(path)!r}: it is a folder; name a file")
    if not folder.is_dir():
        raise VisualizationError(
            f"cannot write {str(path)!r}: folder {str(folder)!r} does not exist; create it first"
        )
    if not os.access(folder, os.W_OK | os.X_OK) or (path.exists() and not os.access(path, os.W_OK)):
        raise VisualizationError(f"cannot write {str(path)!r}: permission denied")
    return path


def write_text(out_path: str | Path, text: str) -> Path:
    """Atomic write (a reader never sees half a file), errors as VisualizationError."""
    path = check_writable(out_path)
    try:
        return atomic_write_text(path, text)
    except (ConfigError, OSError) as exc:
        raise VisualizationError(f"cannot write {str(path)!r}: {exc}") from exc


def frame_times(duration: float, fps: float) -> np.ndarray:
    """Frame times [s] from 0: k / fps for k / fps < duration, then ``duration`` itself."""
    n = math.floor(duration * fps * (1 + 1e-12))
    t = np.arange(n + 1) / fps
    if duration - t[-1] > 1e-9 / fps:
        t = np.append(t, duration)
    else:
        t[-1] = duration
    return t


def sample(result: SimulationResult, times: np.ndarray, key: str = "q") -> np.ndarray:
    """``result.<key>`` linearly interpolated at ``times`` [s] from the run's start: (K, nq)."""
    x = getattr(result, key)
    tt = result.t[0] + np.asarray(times, dtype=float)
    return np.stack([np.interp(tt, result.t, x[:, j]) for j in range(x.shape[1])], axis=1)


def _tracks(paths: list[Any], frames: np.ndarray, pos: np.ndarray, quat: np.ndarray) -> Any:
    anim_mod = require("meshcat.animation")
    frames_list = [float(f) for f in frames]
    clips = {}
    for g, path in enumerate(paths):
        tracks = {
            "position": anim_mod.AnimationTrack(
                "position", "vector3", list(frames_list), pos[:, g].tolist()
            ),
            "quaternion": anim_mod.AnimationTrack(
                "quaternion", "quaternion", list(frames_list), quat[:, g].tolist()
            ),
        }
        clips[path] = tracks
    return clips


def record_animation(
    scene: BipedScene, result: SimulationResult, options: AnimationOptions
) -> tuple[Any, AnimationInfo]:
    """A meshcat ``Animation`` of ``result`` on ``scene`` (robot q, ghost q_des) and its info."""
    anim_mod = require("meshcat.animation")
    if len(result.t) == 0:
        raise ResultsFileError("the result holds no samples: nothing to animate")
    if not math.isfinite(result.duration) or result.duration < 0:
        raise ResultsFileError(f"the result spans {result.duration} s: nothing to animate")
    n_nodes = len(scene.node_paths(ghost=False))
    if scene.ghost is not None:
        n_nodes *= 2
    fps = capped_fps(result.duration, float(options.fps), n_nodes)
    times = frame_times(result.duration, fps)
    q = sample(result, times, "q")
    q_des = sample(result, times, "q_des")
    frames = times * fps
    anim = anim_mod.Animation(default_framerate=fps)
    groups = [(scene.node_paths(ghost=False), q)]
    if scene.ghost is not None:
        groups.append((scene.node_paths(ghost=True), q_des))
    for paths, qs in groups:
        pos, quat = scene.placements(qs)
        for path, tracks in _tracks(paths, frames, pos, quat).items():
            anim.clips[path] = anim_mod.AnimationClip(tracks=tracks, fps=fps)
    n_traces = scene.add_traces(q) if options.traces else 0
    scene.display(q[0], q_des[0])
    info = AnimationInfo(
        duration=float(times[-1]),
        n_frames=len(times),
        fps=fps,
        n_meshes=scene.n_meshes,
        n_ghost_meshes=scene.n_meshes if scene.ghost is not None else 0,
        n_traces=n_traces,
        requested_fps=float(options.fps),
    )
    return anim, info


def preload() -> None:
    """Import meshcat's scene and animation modules (once in a parent process before it
    forks the scene's builder: :func:`biped_pin.outputs._parallel.run_tasks`)."""
    require("meshcat.animation")
    require("meshcat.geometry")


def build_scene_html(
    result: SimulationResult, model: BipedModel, options: AnimationOptions | None = None
) -> tuple[str, AnimationInfo]:
    """Standalone HTML (no server, no network) of the recorded run, and what it holds."""
    from biped_pin.viz._offline import offline_visualizer

    options = options or AnimationOptions()
    check_model(result, model)
    vis = offline_visualizer(title=f"biped_pin: {model.name}, {result.duration:.3f} s")
    scene = BipedScene(vis, model, ghost=options.ghost, style=options.style)
    anim, info = record_animation(scene, result, options)
    vis.set_animation(anim, play=options.play, repetitions=options.repetitions)
    page = str(vis.static_html())
    return page.replace(
        '<div id="meshcat-pane">', _legend(options) + '<div id="meshcat-pane">', 1
    ), info


def legend_text(ghost: bool = True) -> str:
    """What the animation's colours mean, e.g. 'right leg blue, left leg orange, ...'."""
    legs = ", ".join(f"{side} leg {LEG_COLOUR_NAMES[side]}" for side in ("right", "left"))
    return legs + (", translucent grey: desired pose (q_des)" if ghost else "")


def _legend(options: AnimationOptions) -> str:
    """A fixed overlay naming the leg colours, in the leg colours."""

    def chip(side: str) -> str:
        r, g, b = (round(255 * c) for c in LEG_COLOURS[side])
        return (f'<span style="color:rgb({r},{g},{b})">&#9632; {side} leg '
                f"({LEG_COLOUR_NAMES[side]})</span>")  # fmt: skip

    ghost = " &nbsp;<span style='color:#888'>&#9632; desired pose</span>" if options.ghost else ""
    return (
        '<div id="legend" style="position:fixed;left:8px;bottom:8px;z-index:10;'
        'font:13px system-ui,sans-serif;background:rgba(255,255,255,.75);padding:3px 8px">'
        f"{chip('right')} &nbsp;{chip('left')}{ghost}</div>"
    )


def export_animation_html(
    result: SimulationResult,
    model: BipedModel,
    out_path: str | Path,
    *,
    fps: float = 30,
    ghost: bool = True,
    traces: bool = True,
) -> Path:
    """Write the standalone animation HTML of ``result`` to ``out_path`` atomically.

    ``fps`` [1/s]: frame rate of the recording; the clip lasts the simulated time. Raises
    ResultsFileError (result of another model), VisualizationError (path not writable).
    """
    check_writable(out_path)
    page, _ = build_scene_html(result, model, AnimationOptions(fps=fps, ghost=ghost, traces=traces))
    return write_text(out_path, page)


def build_pose_html(
    model: BipedModel, q: Any = None, *, style: SceneStyle | None = None, title: str = ""
) -> str:
    """Standalone HTML (no server, no network) of the model at pose q [rad] (default: rest)."""
    from biped_pin.viz._offline import offline_visualizer

    vis = offline_visualizer(title=title or f"biped_pin: {model.name}")
    scene = BipedScene(vis, model, style=style)
    scene.display(model.q_rest if q is None else q)
    return str(vis.static_html())


def notebook_iframe(page: str, height: int = 420) -> Any:
    """A standalone page in a notebook cell: an ``<iframe srcdoc>`` (IPython HTML object).

    Unlike a live viewer it never blocks, needs no server and survives in the saved notebook.
    """
    display = require("IPython.display", package="ipython")
    import html

    if isinstance(height, bool) or not isinstance(height, int) or not 50 <= height <= 4000:
        raise ConfigError(f"height = {height!r} must be an integer in 50..4000 [px]")
    doc = html.escape(page, quote=True)
    return display.HTML(
        f'<div style="width: 100%; height: {height}px">'
        f'<iframe srcdoc="{doc}" style="width: 100%; height: 100%; border: none"></iframe></div>'
    )
