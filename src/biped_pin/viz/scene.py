"""The biped in a meshcat scene: visuals through Pinocchio's ``MeshcatVisualizer``, a ghost of
the desired pose, foot traces, background and camera.

Works on any ``meshcat.Visualizer``: a live one (:class:`~biped_pin.viz.player.Player`) or an
offline one (:func:`~biped_pin.viz._offline.offline_visualizer`). Pinocchio's camera helpers
(``setCameraTarget``/``setCameraPosition``) call ``set_cam_target``/``set_cam_pos``, which
meshcat 0.3.2 lacks; the camera is set here with 0.3.2's own commands instead.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_pin.errors import VisualizationError
from biped_pin.model.loader import BipedModel
from biped_pin.viz._deps import require

__all__ = [
    "LEG_COLOURS",
    "LEG_COLOUR_NAMES",
    "BipedScene",
    "SceneStyle",
    "rgb_int",
    "sagittal_axes",
]

LEG_COLOURS: Mapping[str, tuple[float, float, float]] = {
    "right": (0.12, 0.47, 0.85),
    "left": (0.95, 0.50, 0.10),
}
"""Leg colours of the shipped URDF visuals (rgb in 0..1), also used for traces and Fig. 8."""
LEG_COLOUR_NAMES: Mapping[str, str] = {"right": "blue", "left": "orange"}
"""The names of :data:`LEG_COLOURS`, as the animation and the report state them."""


def rgb_int(rgb: tuple[float, ...]) -> int:
    """0xRRGGBB of an rgb triple in 0..1."""
    r, g, b = (round(255 * float(c)) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


def sagittal_axes(bm: BipedModel) -> np.ndarray:
    """The model's body axes in its base frame: rows right, forward, up (unit vectors).

    ``up`` is against the model's gravity (+z when gravity is zero); ``forward`` is the way
    the knee moves when the hip flexes at rest (central difference of the forward
    kinematics, the component normal to ``up``), else the toe's direction from the ankle,
    else the base y axis; ``right = forward x up``. The shipped biped gives the base axes
    (x right, y forward, z up); talos and romeo walk along their base x.
    """
    from biped_pin.dynamics.rigid_body import forward_kinematics

    g = np.asarray(bm.model.gravity.linear, dtype=float)
    up = -g / np.linalg.norm(g) if np.linalg.norm(g) > 0 else np.array([0.0, 0.0, 1.0])
    forward = np.zeros(3)
    for side in ("right", "left"):
        hip, knee = bm.roles.get(f"{side}_hip"), bm.roles.get(f"{side}_knee")
        if hip is None or knee is None:
            continue
        step = 1e-4 * float(hip.sign)
        lo, hi = bm.q_rest.copy(), bm.q_rest.copy()
        lo[hip.index] -= step
        hi[hip.index] += step
        forward += (
            forward_kinematics(bm, hi)[side]["knee"] - forward_kinematics(bm, lo)[side]["knee"]
        )
    if not np.linalg.norm(forward - (forward @ up) * up) > 1e-9:
        pts = forward_kinematics(bm, bm.q_rest)
        forward = sum((p["toe"] - p["ankle"] for p in pts.values() if {"toe", "ankle"} <= set(p)),
                      np.zeros(3))  # fmt: skip
    forward = forward - (forward @ up) * up
    if not np.linalg.norm(forward) > 1e-9:
        forward = np.array([0.0, 1.0, 0.0]) - up[1] * up
    forward /= np.linalg.norm(forward)
    return np.array([np.cross(forward, up), forward, up])


@dataclass(frozen=True)
class SceneStyle:
    """Look of the scene.

    ``camera_offset``: camera position from the target along the model's right, forward and
    up axes (:func:`sagittal_axes`), in leg lengths [-]. ``camera_target``: point [m] of the
    model's base frame the camera orbits; ``None``: the middle of the legs at rest. Colours
    are rgb(a) in 0..1. The model is shown turned so that it walks along the viewer's y
    axis with its up axis up, whatever its base frame.
    """

    root: str = "biped"
    ghost_root: str = "ghost"
    ghost_rgba: tuple[float, float, float, float] = (0.55, 0.57, 0.62, 0.35)
    background_top: tuple[float, float, float] = (0.98, 0.98, 0.98)
    background_bottom: tuple[float, float, float] = (0.80, 0.82, 0.85)
    camera_offset: tuple[float, float, float] = (1.15, 0.75, 0.35)
    camera_target: tuple[float, float, float] | None = None
    show_axes: bool = False
    show_grid: bool = True


def _pinocchio_visualize() -> Any:
    """``pinocchio.visualize``, without the 0.6 s import of trimesh when viser is absent.

    Pinocchio's viser visualizer imports trimesh, then viser, and disables itself when
    either import fails. Without viser installed the outcome is the same whether trimesh
    was imported or not, so ``import trimesh`` is made to fail for the duration of that
    one import (and works normally again afterwards).
    """
    import importlib.util
    import sys

    skip = (
        "pinocchio.visualize" not in sys.modules
        and "trimesh" not in sys.modules
        and importlib.util.find_spec("viser") is None
    )
    if not skip:
        return require("pinocchio.visualize", package="pin")
    sys.modules["trimesh"] = None  # type: ignore[assignment]  # import raises ImportError
    try:
        return require("pinocchio.visualize", package="pin")
    finally:
        if "trimesh" in sys.modules and sys.modules["trimesh"] is None:
            del sys.modules["trimesh"]


def _tip(points: Mapping[str, np.ndarray]) -> np.ndarray | None:
    """The most distal leg point present: toe, else ankle, else knee."""
    for key in ("toe", "ankle", "knee"):
        if key in points:
            return points[key]
    return None


class BipedScene:
    """A model's visuals (and optionally a translucent ghost) loaded in a meshcat Visualizer."""

    def __init__(
        self, vis: Any, bm: BipedModel, *, ghost: bool = False, style: SceneStyle | None = None
    ) -> None:
        self.vis = vis
        self.bm = bm
        self.style = style or SceneStyle()
        self._pin = require("pinocchio", package="pin")
        if len(bm.visual_model.geometryObjects) == 0:
            raise VisualizationError(f"model {bm.name!r} has no visual geometry to show")
        self.robot = self._load(self.style.root, None)
        self.ghost = self._load(self.style.ghost_root, self.style.ghost_rgba) if ghost else None
        self._setup_view()
        self.display(bm.q_rest, bm.q_rest if ghost else None)

    def _load(self, root: str, rgba: tuple[float, ...] | None) -> Any:
        visualize = _pinocchio_visualize()
        pv = visualize.MeshcatVisualizer(self.bm.model, None, self.bm.visual_model)
        pv.initViewer(viewer=self.vis, open=False, loadModel=False)
        colour = None if rgba is None else list(rgba)
        pv.loadViewerModel(rootNodeName=root, visual_color=colour)
        return pv

    @property
    def n_meshes(self) -> int:
        """Visual geometries of one copy of the robot."""
        return len(self.bm.visual_model.geometryObjects)

    def node_paths(self, ghost: bool = False) -> list[Any]:
        """meshcat ``Path`` of every visual geometry node (robot, or ghost)."""
        pv = self.ghost if ghost else self.robot
        if pv is None:
            return []
        out = []
        for g in self.bm.visual_model.geometryObjects:
            out.append(self.vis[pv.getViewerNodeName(g, self._pin.GeometryType.VISUAL)].path)
        return out

    def _setup_view(self) -> None:
        st = self.style
        self.vis["/Background"].set_property("top_color", list(st.background_top))
        self.vis["/Background"].set_property("bottom_color", list(st.background_bottom))
        self.vis["/Axes"].set_property("visible", bool(st.show_axes))
        self.vis["/Grid"].set_property("visible", bool(st.show_grid))
        self.axes = sagittal_axes(self.bm)
        centre, floor, leg = self._rest_geometry()
        target = centre if st.camera_target is None else np.asarray(st.camera_target, float)
        self.set_camera(target, leg * np.asarray(st.camera_offset, dtype=float), floor)

    def _rest_geometry(self) -> tuple[np.ndarray, float, float]:
        """Middle of the legs at rest [m] (base frame, in the sagittal plane), the lowest
        foot point's height along the up axis [m], leg length [m]."""
        from biped_pin.dynamics.rigid_body import forward_kinematics

        pts = forward_kinematics(self.bm, self.bm.q_rest)
        hips = [p["hip"] for p in pts.values() if "hip" in p]
        tips = [t for p in pts.values() if (t := _tip(p)) is not None]
        if not hips or not tips:
            return np.zeros(3), -1.0, 1.0
        hip, tip = np.mean(hips, axis=0), np.mean(tips, axis=0)
        leg = float(np.linalg.norm(hip - tip)) or 1.0
        up, right = self.axes[2], self.axes[0]
        floor = float(min(t @ up for t in tips))
        centre = 0.5 * (hip + tip)
        return centre - (centre @ right) * right, floor, leg

    def set_camera(
        self, target: np.ndarray, offset: np.ndarray, floor: float | None = None
    ) -> None:
        """Look at ``target`` [m] (model base frame) from ``offset`` [m] along the model's
        right, forward and up axes; the grid at height ``floor`` [m] along up.

        meshcat 0.3.2's orbit controls always look at the world origin, so the model root
        (``/meshcat``) is moved instead: turned so that the model's (right, forward, up)
        become the viewer's (x, y, z), and shifted by ``-target``.
        """
        rot = getattr(self, "axes", np.eye(3))
        tgt = rot @ np.asarray(target, dtype=float)
        shift = np.eye(4)
        shift[:3, :3] = rot
        shift[:3, 3] = -tgt
        self.vis.set_transform(shift)
        if floor is not None:
            # meshcat's 20 m grid, scaled to 2 m: lines never pass behind the camera (which
            # some software renderers clip wrongly).
            grid = np.diag([0.1, 0.1, 0.1, 1.0])
            grid[2, 3] = floor - float(tgt[2])
            self.vis["/Grid"].set_transform(grid)
        x, y, z = (float(c) for c in offset)
        # The camera lives in meshcat's y-up "rotated" frame: world (x, y, z) -> (x, z, -y).
        self.vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])

    def display(self, q: Any, q_des: Any = None) -> None:
        """Place the robot at q [rad] (and the ghost at q_des [rad], if both exist)."""
        self.robot.display(np.asarray(q, dtype=float))
        if self.ghost is not None and q_des is not None:
            self.ghost.display(np.asarray(q_des, dtype=float))

    def placements(self, qs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Positions (K, G, 3) [m] and quaternions (K, G, 4) (x, y, z, w) of the G visual
        geometries for each of the K configurations ``qs`` (K, nq) [rad]."""
        pin = self._pin
        model, gmodel = self.bm.model, self.bm.visual_model
        data, gdata = model.createData(), gmodel.createData()
        n_geom = len(gmodel.geometryObjects)
        pos = np.zeros((len(qs), n_geom, 3))
        quat = np.zeros((len(qs), n_geom, 4))
        for k, q in enumerate(np.asarray(qs, dtype=float)):
            pin.forwardKinematics(model, data, q)
            pin.updateGeometryPlacements(model, data, gmodel, gdata)
            for g in range(n_geom):
                M = gdata.oMg[g]
                pos[k, g] = M.translation
                quat[k, g] = pin.Quaternion(M.rotation).coeffs()
        return pos, quat

    def add_traces(self, qs: np.ndarray, *, name: str = "traces") -> int:
        """Draw each foot's path over the configurations ``qs`` (K, nq) [rad]; return lines."""
        from biped_pin.dynamics.rigid_body import forward_kinematics

        mg = require("meshcat.geometry")
        paths: dict[str, list[np.ndarray]] = {}
        for q in np.asarray(qs, dtype=float):
            for side, pts in forward_kinematics(self.bm, q).items():
                tip = _tip(pts)
                if tip is not None:
                    paths.setdefault(side, []).append(tip)
        for side, tips in paths.items():
            xyz = np.asarray(tips, dtype=np.float32).T
            colour = rgb_int(LEG_COLOURS.get(side, (0.3, 0.3, 0.3)))
            line = mg.Line(mg.PointsGeometry(xyz), mg.LineBasicMaterial(color=colour))
            self.vis[f"{name}/{side}"].set_object(line)
        return len(paths)
