"""Read a URDF or xacro description and check it before Pinocchio sees it.

yourdfpy reads the URDF (links, joints, limits, inertials, mesh references; no mesh is loaded)
and checks its structure (required elements and attributes, joint types). This module adds
what neither yourdfpy nor Pinocchio checks, each error naming the element and the value:
finite numbers, joint limits (lower <= upper), the tree (unique names, a joint's links exist,
a link has one parent) and the physics of each inertial: a mass in [0, :data:`MAX_MASS`],
a symmetric inertia whose principal moments are >= 0 (within :data:`SINGULAR_RTOL`), at most
:data:`MAX_MOMENT`, and obey the triangle inequality. Massless moving bodies are refused when
the model is built (:func:`biped_pin.load_model`), from the inertials returned here.
:func:`mesh_references` lists the mesh files (:func:`biped_pin.model.robot_files.check_meshes`
finds a missing one without loading any), and :func:`build_pinocchio_model` puts urdfdom's
messages (printed by C++ on stderr) into the error instead of the terminal.

A xacro file is code (its ``${...}`` expressions are Python evaluated by xacro), so only
expand xacro files you trust; a plain URDF is parsed as data.
"""

from __future__ import annotations

import contextlib
import io
import math
import os
import sys
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any
from xml.parsers.expat import ExpatError

import numpy as np

from biped_pin import _check_cache
from biped_pin.errors import InertiaError, UrdfError

__all__ = [
    "MAX_MASS",
    "MAX_MOMENT",
    "SINGULAR_RTOL",
    "LinkInertial",
    "build_pinocchio_model",
    "check_urdf",
    "mesh_references",
    "read_description",
    "read_urdf",
]

MAX_MASS = 1e6
"""Largest accepted link mass [kg]: 1000 t, 200 times the heaviest industrial robot arm
(KUKA KR 1000 titan, 4.7 t). Larger values are typing errors; 1e308 overflows the dynamics."""
MAX_MOMENT = 1e6
"""Largest accepted principal moment of inertia [kg m^2] (a 1000 t body of radius 1.7 m)."""
SINGULAR_RTOL = 1e-12
"""Principal moments within this fraction of the largest one of zero count as zero (rounding
of published URDFs: iCub's reduced head has -2.4e-35 kg m^2), not as negative."""
_LENIENT = "for a published URDF you trust, set lenient_inertials = true in its joint map"


@dataclass(frozen=True)
class LinkInertial:
    """The inertial of one URDF link: mass [kg] and inertia about the COM [kg m^2]."""

    link: str
    mass: float
    inertia: tuple[float, float, float, float, float, float]  # ixx ixy ixz iyy iyz izz


def read_description(path: str | Path, *, subargs: dict[str, str] | None = None) -> str:
    """Return the URDF XML text of ``path``, expanding it first when it is a ``.xacro`` file.

    ``subargs`` are xacro arguments (``<xacro:arg>``). Raises :class:`UrdfError` for a missing
    file, a folder, an unknown suffix or a xacro expansion error.
    """
    path = Path(path)
    if path.is_dir():
        raise UrdfError(
            f"robot description {str(path)!r} is a folder; give the path of a .urdf or "
            ".xacro file in it"
        )
    if not path.is_file():
        raise UrdfError(
            f"robot description {str(path)!r} does not exist; give the path of a "
            ".urdf or .xacro file"
        )
    if path.suffix == ".urdf":
        try:
            return path.read_text(encoding="utf-8")
        except UnicodeDecodeError as exc:
            raise UrdfError(
                f"robot description {str(path)!r} is not UTF-8 text ({exc.reason} at byte "
                f"{exc.start}); save it as UTF-8 XML"
            ) from exc
    if path.suffix != ".xacro":
        raise UrdfError(
            f"robot description {str(path)!r} has suffix {path.suffix!r}; "
            "expected '.urdf' or '.xacro'"
        )
    import xacro  # heavy: imported only for xacro input
    from xacrodoc import XacroDoc

    try:
        doc = XacroDoc.from_file(str(path), subargs=dict(subargs or {}), resolve_packages=False)
        return doc.to_urdf_string()
    except (
        xacro.XacroException,
        ET.ParseError,
        ExpatError,
        UnicodeDecodeError,
        OSError,
        KeyError,
        TypeError,
        RuntimeError,  # e.g. "xacro:arg: missing attribute 'default'"
    ) as exc:
        reason = " ".join(str(exc).split())  # xacro's messages span several lines
        raise UrdfError(
            f"xacro expansion of {str(path)!r} failed: {reason}; fix the macro or "
            "its arguments (give every <xacro:arg> a default or pass it; run 'xacro' on "
            "the file to see the full trace)"
        ) from exc


def read_urdf(xml: str, *, source: str = "<string>") -> Any:
    """The ``yourdfpy.Robot`` of URDF text, structure checked by yourdfpy (no mesh loaded).

    Raises :class:`UrdfError` for malformed XML, a root that is not ``<robot>``, a value
    that is not a number, and yourdfpy's validation errors (each naming its element).
    """
    import yourdfpy

    try:
        root = ET.fromstring(xml)  # strict: yourdfpy would recover a broken file silently
    except ET.ParseError as exc:
        raise UrdfError(f"{source} is not well-formed XML ({exc}); fix the file") from exc
    if root.tag != "robot":
        raise UrdfError(f"{source}: root element is <{root.tag}>, expected <robot>")
    for tag in ("link", "joint"):
        if any(not el.get("name") for el in root.findall(tag)):
            raise UrdfError(f"{source}: a <{tag}> has no name attribute")
    _check_numbers(root)
    try:
        with np.errstate(all="ignore"):  # trimesh on degenerate origins
            urdf = yourdfpy.URDF.load(
                io.BytesIO(xml.encode("utf-8")),
                build_scene_graph=False,
                build_collision_scene_graph=False,
                load_meshes=False,
                load_collision_meshes=False,
            )
    except (ValueError, KeyError, AttributeError, IndexError, TypeError) as exc:
        raise UrdfError(f"{source}: yourdfpy cannot read it ({exc}); fix the file") from exc
    errors = _validation_errors(urdf)
    if errors:
        raise UrdfError(f"{source}: {_invalid_element(urdf.robot) or errors[0]}; fix the file")
    return urdf.robot


def _validation_errors(urdf: Any) -> list[Any]:
    """yourdfpy's validation errors of ``urdf`` (empty: valid)."""
    errors: list[Any] = []

    def collect(found: list[Any]) -> bool:
        errors.extend(found)
        return not found

    urdf.validate(validation_fn=collect)
    return errors


_MOMENTS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
_NUMBERS = (  # (element, sub-element, attributes, what, unit hint) yourdfpy reads as floats
    ("link", "inertial/mass", ("value",), "mass", ""),
    ("link", "inertial/inertia", _MOMENTS, "inertia", ""),  # finite: _check_inertial
    ("link", "inertial/origin", ("xyz", "rpy"), "inertial origin", "a length"),
    ("joint", "origin", ("xyz", "rpy"), "origin", "a length"),
    ("joint", "axis", ("xyz",), "axis", "a unit vector"),
    ("joint", "limit", ("lower", "upper", "effort", "velocity"), "limit", "a number"),
)


def _check_numbers(root: ET.Element) -> None:
    """Every number yourdfpy reads is there and finite (it would raise a bare ValueError, or
    turn an infinite origin into NaN); the error names the attribute and quotes it."""
    for tag, sub, keys, what, hint in _NUMBERS:
        for el in root.findall(tag):
            for part in el.findall(sub):
                for key in keys:
                    text = part.get(key)
                    if text is None:
                        continue
                    n = 3 if key in ("xyz", "rpy") else 1
                    label = what if what == "mass" else f"{what} {key}"
                    name = f"{label} of {tag} {el.get('name')!r}"
                    try:
                        values = [float(x) for x in text.split()]
                    except ValueError:
                        values = []
                    if len(values) != n:
                        raise UrdfError(f"{name} must hold {n} number(s), got {text!r}")
                    if what != "inertia" and not all(math.isfinite(v) for v in values):
                        raise UrdfError(
                            f"{name} must be finite, got {text!r}; replace NaN/inf by "
                            f"{hint or 'a mass [kg]'}"
                        )


def _invalid_element(robot: Any) -> str | None:
    """yourdfpy's first validation error with the element it concerns."""
    import yourdfpy

    for kind, items in (("link", robot.links), ("joint", robot.joints)):
        for item in items:
            one = yourdfpy.Robot(name=robot.name, **{kind + "s": [item]})
            errors = _validation_errors(
                yourdfpy.URDF(robot=one, build_scene_graph=False, load_meshes=False)
            )
            if errors:
                return f"{kind} {item.name!r}: {errors[0]}"
    return None


def check_urdf(
    xml: str, *, source: str = "<string>", lenient_inertials: bool = False
) -> dict[str, LinkInertial | None]:
    """Read (yourdfpy) and check URDF text; return each link's inertial (``None`` if none).

    A link of mass 0 with zero inertia is a massless frame (``None``). Mass 0 with a non-zero
    inertia, negative principal moments and triangle-inequality violations are errors unless
    ``lenient_inertials`` (sloppy published URDFs; the model's mass matrix is still checked
    when it is built); a mass or moment above :data:`MAX_MASS` / :data:`MAX_MOMENT` always is.

    Raises :class:`UrdfError` for malformed XML, a broken tree or non-finite geometry, and
    :class:`InertiaError` for impossible inertials.

    A text checked before (the same bytes, ``lenient_inertials``, biped_pin sources and
    yourdfpy version) is not read again: its inertials come from the on-disk cache of checks
    (:mod:`biped_pin._check_cache`); only successful checks are stored.
    """
    digest = _check_cache.key("urdf", _cache_stamp(), str(bool(lenient_inertials)), xml)
    hit = _cached_inertials(_check_cache.load("urdf", digest))
    if hit is not None:
        return hit
    links = _check_urdf(xml, source, lenient_inertials)
    _check_cache.store(
        "urdf",
        digest,
        [[name, None if i is None else [i.mass, *i.inertia]] for name, i in links.items()],
    )
    return links


def _cache_stamp() -> str:
    import importlib.metadata

    try:
        checker = importlib.metadata.version("yourdfpy")
    except importlib.metadata.PackageNotFoundError:  # pragma: no cover - a dependency
        checker = "?"
    return _check_cache.stamp(f"yourdfpy {checker}")


def _cached_inertials(value: Any) -> dict[str, LinkInertial | None] | None:
    """The inertials of a cache entry, or ``None`` when it is absent or not well-formed."""
    if not isinstance(value, list):
        return None
    links: dict[str, LinkInertial | None] = {}
    try:
        for name, nums in value:
            if nums is None:
                links[str(name)] = None
                continue
            mass, *moments = (float(x) for x in nums)
            if len(moments) != 6 or not all(math.isfinite(x) for x in (mass, *moments)):
                return None
            links[str(name)] = LinkInertial(str(name), mass, tuple(moments))  # type: ignore[arg-type]
    except (TypeError, ValueError):
        return None
    return links or None


def _check_urdf(xml: str, source: str, lenient_inertials: bool) -> dict[str, LinkInertial | None]:
    robot = read_urdf(xml, source=source)
    if not robot.links:
        raise UrdfError(f"{source}: the robot has no <link>")
    _check_tree(robot, source)
    links = {
        link.name: None if link.inertial is None else _check_inertial(link, lenient_inertials)
        for link in robot.links
    }
    for joint in robot.joints:
        _check_joint(joint)
    return links


def _check_tree(robot: Any, source: str) -> None:
    """Unique names; every joint's parent and child is a link; a link has one parent."""
    names: set[str] = set()
    for link in robot.links:
        if link.name in names:
            raise UrdfError(
                f"{source}: link {link.name!r} is defined twice; give each link a unique name"
            )
        names.add(link.name)
    joints: set[str] = set()
    parent_of: dict[str, str] = {}
    for joint in robot.joints:
        if joint.name in joints:
            raise UrdfError(
                f"{source}: joint {joint.name!r} is defined twice; give each joint a unique name"
            )
        joints.add(joint.name)
        for end in ("parent", "child"):
            link = getattr(joint, end)
            if link not in names:
                raise UrdfError(
                    f"{source}: joint {joint.name!r} has {end} link {link!r}, which is not a "
                    "<link> of the robot; add the link or fix the name"
                )
        if joint.child in parent_of:
            raise UrdfError(
                f"{source}: link {joint.child!r} is the child of joints "
                f"{parent_of[joint.child]!r} and {joint.name!r}; a link has one parent "
                "(a URDF is a tree): remove one of the joints or give it another child"
            )
        parent_of[joint.child] = joint.name


def _check_joint(joint: Any) -> None:
    name = joint.name  # its numbers are finite (read_urdf)
    moving = joint.type not in ("fixed", "floating", "planar")
    if moving and float(np.linalg.norm(np.asarray(joint.axis, dtype=float))) == 0.0:
        raise UrdfError(f"joint {name!r} has a zero axis; give a unit vector")
    limit = joint.limit
    if limit is None:
        return
    if limit.lower is not None and limit.upper is not None and limit.lower > limit.upper:
        raise UrdfError(
            f"joint {name!r} has limit lower = {limit.lower:g} > upper = {limit.upper:g}; "
            "swap them (lower <= upper)"
        )


def _check_inertial(link: Any, lenient_inertials: bool) -> LinkInertial | None:
    """Check one inertial; ``None`` for an explicit massless frame (mass 0, inertia 0)."""
    name, inertial = link.name, link.inertial
    if inertial.mass is None:
        raise InertiaError(f"link {name!r} has an <inertial> without <mass value=...>; add it")
    mass = float(inertial.mass)  # finite (read_urdf)
    if mass < 0.0:
        raise InertiaError(f"link {name!r} has mass {mass:g} kg; a mass must be > 0")
    if mass > MAX_MASS:
        raise InertiaError(
            f"link {name!r} has mass {mass:g} kg, more than {MAX_MASS:g} kg (1000 t); give "
            "its mass in kg"
        )
    if inertial.inertia is None:
        raise InertiaError(f"link {name!r} has an <inertial> without <inertia>; add ixx..izz")
    tensor = np.asarray(inertial.inertia, dtype=float)
    vals = (float(tensor[0, 0]), float(tensor[0, 1]), float(tensor[0, 2]),
            float(tensor[1, 1]), float(tensor[1, 2]), float(tensor[2, 2]))  # fmt: skip
    if not all(math.isfinite(v) for v in vals):
        named = dict(zip(_MOMENTS, vals, strict=True))
        raise InertiaError(f"inertia of link {name!r} is not finite: {named}; give numbers")
    if mass == 0.0:
        if any(vals) and not lenient_inertials:
            raise InertiaError(
                f"link {name!r} has mass 0 kg but inertia {list(vals)}; a body with "
                "inertia needs a mass > 0 (a massless frame has all zeros; "
                "set lenient_inertials = true in the joint map to accept it)"
            )
        return None
    eig = np.linalg.eigvalsh(tensor)
    if eig[-1] > MAX_MOMENT:
        raise InertiaError(
            f"inertia of link {name!r} has a principal moment of {eig[-1]:g} kg m^2, more "
            f"than {MAX_MOMENT:g}; give it in kg m^2"
        )
    tol = SINGULAR_RTOL * max(float(abs(eig).max()), 1e-300)
    a, b, c = eig
    if not lenient_inertials and a < -tol:
        raise InertiaError(
            f"inertia of link {name!r} is not positive definite (principal "
            f"moments {eig.tolist()} kg m^2); each must be > 0 (or zero to within "
            f"{SINGULAR_RTOL:g} of the largest; {_LENIENT} to accept it)"
        )
    if not lenient_inertials and (a + b < c - tol or a + c < b - tol or b + c < a - tol):
        raise InertiaError(
            f"inertia of link {name!r} violates the triangle inequality "
            f"(principal moments {eig.tolist()} kg m^2): no rigid body has it; "
            f"each moment must be <= the sum of the other two ({_LENIENT} to accept it)"
        )
    return LinkInertial(link=name, mass=mass, inertia=vals)


def mesh_references(xml: str, *, source: str = "<string>") -> tuple[tuple[str, str], ...]:
    """(link, filename) of every visual mesh of the URDF, as written (``package://...``);
    cached on disk like :func:`check_urdf` (the same text is not read again)."""
    digest = _check_cache.key("meshes", _cache_stamp(), xml)
    hit = _check_cache.load("meshes", digest)
    if isinstance(hit, list) and all(
        isinstance(r, list) and len(r) == 2 and all(isinstance(x, str) for x in r) for r in hit
    ):
        return tuple((r[0], r[1]) for r in hit)
    robot = read_urdf(xml, source=source)
    refs = tuple(
        (link.name, visual.geometry.mesh.filename)
        for link in robot.links
        for visual in link.visuals
        if visual.geometry is not None and visual.geometry.mesh is not None
    )
    _check_cache.store("meshes", digest, [list(r) for r in refs])
    return refs


@contextlib.contextmanager
def _stderr_into(lines: list[str]) -> Iterator[None]:
    """Capture what C++ code writes on file descriptor 2 into ``lines``."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", errors="replace")
            lines.extend(line.strip() for line in text.splitlines() if line.strip())


def build_pinocchio_model(xml: str, *, source: str) -> Any:
    """``pinocchio.buildModelFromXML`` with urdfdom's messages (C++, on stderr) in the error
    instead of on the terminal: :class:`UrdfError` naming the file when Pinocchio fails or
    when urdfdom reports an error (it may drop the element and Pinocchio build on without
    it, e.g. an inertial lacking ``ixy``)."""
    import pinocchio as pin

    said: list[str] = []
    failure: Exception | None = None
    try:
        with _stderr_into(said):
            model = pin.buildModelFromXML(xml)
    except (ValueError, RuntimeError) as exc:
        failure = exc
    errors = [line for line in said if not line.startswith("at line")]
    if failure is not None or any(line.startswith("Error:") for line in errors):
        detail = " ".join(" ".join(errors).split()) or str(failure)
        raise UrdfError(f"Pinocchio cannot build {source!r}: {detail}; fix the URDF") from failure
    return model
