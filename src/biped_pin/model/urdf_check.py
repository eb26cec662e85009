"""Check a URDF's tree and inertials before Pinocchio sees it; list its mesh references.

The URDF is read by :func:`biped_pin.model.urdf_read.read_urdf` (yourdfpy: structure, finite
numbers). This module adds what neither yourdfpy nor Pinocchio checks, each error naming the
element and the value: joint limits (lower <= upper), non-zero axes, the tree (unique names,
a joint's links exist, a link has one parent) and the physics of each inertial: a mass in
[0, :data:`MAX_MASS`], a symmetric inertia whose principal moments are >= 0 (within
:data:`SINGULAR_RTOL`), at most :data:`MAX_MOMENT`, and obey the triangle inequality.
Massless moving bodies are refused when the model is built (:func:`biped_pin.load_model`),
from the inertials returned here. :func:`mesh_references` lists the mesh files
(:func:`biped_pin.model.robot_files.check_meshes` finds a missing one without loading any).
Both are cached on disk (:mod:`biped_pin._check_cache`). The readers
(:func:`read_description`, :func:`read_urdf`, :func:`build_pinocchio_model`) are
re-exported from :mod:`biped_pin.model.urdf_read`. A xacro file is code (its ``${...}``
expressions are Python evaluated by xacro), so only expand xacro files you trust; a plain URDF
is parsed as data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from biped_pin import _check_cache
from biped_pin.errors import InertiaError, UrdfError
from biped_pin.model.urdf_read import (
    INERTIA_KEYS,
    build_pinocchio_model,
    read_description,
    read_urdf,
)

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
        named = dict(zip(INERTIA_KEYS, vals, strict=True))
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
