"""Where the robot files are: the shipped model folder and joint maps, example-robot-data's
robots folder, the URDF a joint map names and the mesh files a URDF names.

The lowest layer of the model: :mod:`biped_pin.model.loader` (the loader) and
:mod:`biped_pin.model.robots`
(the catalogue of shipped robots, built on the loader) both read it, so neither imports the
other's internals and the two do not import each other in a circle.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

from biped_pin.errors import JointMapError, ModelError
from biped_pin.model.joint_map import JointMap
from biped_pin.model.urdf_check import mesh_references

__all__ = [
    "check_meshes",
    "default_package_dirs",
    "default_urdf_path",
    "example_robot_data_dir",
    "list_robots",
    "resolve_map_urdf",
    "shipped_joint_map_path",
    "urdf_dir",
]


def urdf_dir() -> Path:
    """Folder of the shipped model files (``biped.urdf``, ``biped.urdf.xacro``, params)."""
    here = Path(__file__).resolve().parents[1]  # the biped_pin package folder
    installed = here / "_urdf"
    return installed if installed.is_dir() else here.parents[1] / "urdf"


def default_urdf_path() -> Path:
    """Path of the shipped, generated ``biped.urdf``."""
    return urdf_dir() / "biped.urdf"


def _maps_dir() -> Path:
    return Path(str(resources.files("biped_pin") / "data" / "robots"))


def list_robots() -> tuple[str, ...]:
    """Names accepted by :func:`load_robot` (``"biped"`` is the shipped model)."""
    return tuple(sorted(p.stem for p in _maps_dir().glob("*.toml")))


def shipped_joint_map_path(name: str) -> Path:
    """Path of the shipped joint map of robot ``name``."""
    path = _maps_dir() / f"{name}.toml"
    if not path.is_file():
        raise JointMapError(f"robot {name!r} is not shipped; choose one of {list(list_robots())}")
    return path


def example_robot_data_dir() -> Path:
    """example-robot-data's ``robots`` folder (where its URDFs live)."""
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as exc:
        raise ModelError(
            "example-robot-data is not installed; pip install example-robot-data"
        ) from exc
    path = Path(str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots")))
    if not path.is_dir():
        raise ModelError(
            f"example-robot-data is installed but {str(path)!r} is missing; "
            "reinstall it (pip install --force-reinstall example-robot-data)"
        )
    return path


def default_package_dirs() -> tuple[Path, ...]:
    """Folders resolving ``package://`` URIs of example-robot-data meshes, if installed."""
    try:
        robots = example_robot_data_dir()
    except ModelError:
        return ()
    return (robots, robots.parent.parent)


def resolve_map_urdf(jm: JointMap) -> Path:
    """The URDF a joint map names: relative to the map file, else to example-robot-data."""
    assert jm.urdf is not None
    candidates = []
    if jm.source is not None and not jm.source.startswith("<"):
        candidates.append(Path(jm.source).parent / jm.urdf)
    if jm.name == "biped" or jm.urdf.startswith("biped"):
        candidates.append(urdf_dir() / jm.urdf)
    with contextlib.suppress(ModelError):
        candidates.append(example_robot_data_dir() / jm.urdf)
    for c in candidates:
        if c.is_file():
            return c
    raise JointMapError(
        f"joint map {jm.source!r} names urdf {jm.urdf!r}, found in none of "
        f"{[str(c) for c in candidates]}"
    )


def check_meshes(
    xml: str, *, source: str, package_dirs: Sequence[str | Path] = ()
) -> tuple[Path, ...]:
    """The files of every visual mesh (:func:`mesh_references`), none loaded; ModelError
    naming the missing ones. ``package://P`` is found as ``D/P`` for a folder D of
    ``package_dirs`` (Pinocchio's rule), ``file://`` and absolute paths as they are, relative
    paths from the URDF's folder."""
    base = Path(source).parent
    found, missing = [], []
    for link, name in mesh_references(xml, source=source):
        if name.startswith("package://"):
            rest = name[len("package://") :]
            hits = [Path(d) / rest for d in package_dirs if (Path(d) / rest).is_file()]
            path = hits[0] if hits else None
        else:
            p = Path(name.removeprefix("file://"))
            p = p if p.is_absolute() else base / p
            path = p if p.is_file() else None
        if path is None:
            missing.append(f"{name!r} (link {link!r})")
        else:
            found.append(path)
    if missing:
        more = f" and {len(missing) - 3} more" if len(missing) > 3 else ""
        shown = ", ".join(missing[:3]) + more
        raise ModelError(
            f"{source}: mesh files not found: {shown}; searched package dirs "
            f"{[str(d) for d in package_dirs]}; install the meshes, pass package_dirs, or "
            "skip what shows the model (the report: --no-report)"
        )
    return tuple(found)
