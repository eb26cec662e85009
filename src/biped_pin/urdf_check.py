"""Read a URDF or xacro description and check it before Pinocchio sees it.

Pinocchio accepts physically impossible inertials silently; this module rejects them with a
message that names the link and the bad value. A xacro file is code (its ``${...}``
expressions are Python evaluated by xacro), so only expand xacro files you trust; a plain
URDF is parsed as data.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from xml.parsers.expat import ExpatError

import numpy as np

from biped_pin.errors import InertiaError, UrdfError

__all__ = ["LinkInertial", "check_urdf", "read_description"]


@dataclass(frozen=True)
class LinkInertial:
    """The inertial of one URDF link: mass [kg] and inertia about the COM [kg m^2]."""

    link: str
    mass: float
    inertia: tuple[float, float, float, float, float, float]  # ixx ixy ixz iyy iyz izz


def read_description(path: str | Path, *, subargs: dict[str, str] | None = None) -> str:
    """Return the URDF XML text of ``path``, expanding it first when it is a ``.xacro`` file.

    ``subargs`` are xacro arguments (``<xacro:arg>``). Raises :class:`UrdfError` for a missing
    file, an unknown suffix or a xacro expansion error.
    """
    path = Path(path)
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
    ) as exc:
        reason = " ".join(str(exc).split())  # xacro's messages span several lines
        raise UrdfError(
            f"xacro expansion of {str(path)!r} failed: {reason}; fix the macro or "
            "its arguments (run 'xacro' on the file to see the full trace)"
        ) from exc


def _floats(text: str | None, n: int, what: str) -> list[float]:
    parts = (text or "").split()
    if len(parts) != n:
        raise UrdfError(f"{what} must hold {n} numbers, got {text!r}")
    try:
        values = [float(p) for p in parts]
    except ValueError as exc:
        raise UrdfError(f"{what} must hold numbers, got {text!r}") from exc
    if not all(math.isfinite(v) for v in values):
        raise UrdfError(f"{what} must be finite, got {text!r}; replace NaN/inf by a length")
    return values


def _check_inertial(link: str, el: ET.Element, lenient_inertials: bool) -> LinkInertial | None:
    """Check one <inertial>; ``None`` for an explicit massless frame (mass 0, inertia 0)."""
    mass_el = el.find("mass")
    if mass_el is None or mass_el.get("value") is None:
        raise InertiaError(f"link {link!r} has an <inertial> without <mass value=...>; add it")
    (mass,) = _floats(mass_el.get("value"), 1, f"mass of link {link!r}")
    if mass < 0.0:
        raise InertiaError(f"link {link!r} has mass {mass:g} kg; a mass must be > 0")
    origin = el.find("origin")
    if origin is not None:
        _floats(origin.get("xyz", "0 0 0"), 3, f"inertial origin xyz of link {link!r}")
        _floats(origin.get("rpy", "0 0 0"), 3, f"inertial origin rpy of link {link!r}")
    ine = el.find("inertia")
    if ine is None:
        raise InertiaError(f"link {link!r} has an <inertial> without <inertia>; add ixx..izz")
    keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
    try:
        vals = [float(ine.get(k, "0")) for k in keys]
    except ValueError as exc:
        raise InertiaError(
            f"inertia of link {link!r} must hold numbers: {ine.attrib}; give ixx..izz in kg m^2"
        ) from exc
    if not all(math.isfinite(v) for v in vals):
        named = dict(zip(keys, vals, strict=True))
        raise InertiaError(f"inertia of link {link!r} is not finite: {named}; give numbers")
    ixx, ixy, ixz, iyy, iyz, izz = vals
    if mass == 0.0:
        if any(vals) and not lenient_inertials:
            raise InertiaError(
                f"link {link!r} has mass 0 kg but inertia {vals}; a body with "
                "inertia needs a mass > 0 (a massless frame has all zeros; "
                "set lenient_inertials = true in the joint map to accept it)"
            )
        return None
    tensor = np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])
    eig = np.linalg.eigvalsh(tensor)
    scale = max(abs(eig).max(), 1e-300)
    if lenient_inertials and eig[0] >= 0.0:
        return LinkInertial(link=link, mass=mass, inertia=(ixx, ixy, ixz, iyy, iyz, izz))
    if eig[0] <= 1e-12 * scale:
        raise InertiaError(
            f"inertia of link {link!r} is not positive definite (principal "
            f"moments {eig.tolist()} kg m^2); each must be > 0"
        )
    a, b, c = eig
    tol = 1e-9 * scale
    if a + b < c - tol or a + c < b - tol or b + c < a - tol:
        raise InertiaError(
            f"inertia of link {link!r} violates the triangle inequality "
            f"(principal moments {eig.tolist()} kg m^2): no rigid body has it; "
            "each moment must be <= the sum of the other two"
        )
    return LinkInertial(link=link, mass=mass, inertia=(ixx, ixy, ixz, iyy, iyz, izz))


def check_urdf(
    xml: str, *, source: str = "<string>", lenient_inertials: bool = False
) -> dict[str, LinkInertial | None]:
    """Parse and check URDF text; return each link's inertial (``None`` if it has none).

    A link of mass 0 with zero inertia is a massless frame (``None``). Two sloppy idioms of
    published URDFs, mass 0 with a non-zero inertia and a point mass (inertia exactly
    singular), are errors unless ``lenient_inertials``; negative moments and triangle-inequality
    violations always are.

    Raises :class:`UrdfError` for malformed XML or non-finite joint geometry and
    :class:`InertiaError` for impossible inertials.
    """
    try:
        root = ET.fromstring(xml)
    except ET.ParseError as exc:
        raise UrdfError(f"{source} is not well-formed XML ({exc}); fix the file") from exc
    if root.tag != "robot":
        raise UrdfError(f"{source}: root element is <{root.tag}>, expected <robot>")
    links: dict[str, LinkInertial | None] = {}
    for link_el in root.iter("link"):
        name = link_el.get("name")
        if not name:
            raise UrdfError(f"{source}: a <link> has no name attribute")
        inertial = link_el.find("inertial")
        links[name] = (
            None if inertial is None else _check_inertial(name, inertial, lenient_inertials)
        )
    if not links:
        raise UrdfError(f"{source}: the robot has no <link>")
    _check_names(root, source)
    for joint_el in root.iter("joint"):
        name = joint_el.get("name", "?")
        limit = joint_el.find("limit")
        if limit is not None:
            for key in ("lower", "upper", "effort", "velocity"):
                if key in limit.attrib:
                    _floats(limit.get(key), 1, f"limit {key} of joint {name!r}")
        origin = joint_el.find("origin")
        if origin is not None:
            _floats(origin.get("xyz", "0 0 0"), 3, f"origin xyz of joint {name!r}")
            _floats(origin.get("rpy", "0 0 0"), 3, f"origin rpy of joint {name!r}")
        axis = joint_el.find("axis")
        if axis is not None and joint_el.get("type") not in ("fixed", "floating"):
            xyz = _floats(axis.get("xyz", "1 0 0"), 3, f"axis of joint {name!r}")
            if math.hypot(*xyz) == 0.0:
                raise UrdfError(f"joint {name!r} has a zero axis; give a unit vector")
    return links


def _check_names(root: ET.Element, source: str) -> None:
    """Unique link and joint names; every joint's parent and child is a link of the robot.

    urdfdom reports these only on stderr; checked here, the error names the element.
    """
    links = [el.get("name") for el in root.findall("link")]  # not <transmission>/<gazebo> ones
    seen: set[str | None] = set()
    for name in links:
        if name in seen:
            raise UrdfError(
                f"{source}: link {name!r} is defined twice; give each link a unique name"
            )
        seen.add(name)
    joints: set[str] = set()
    for joint_el in root.findall("joint"):
        name = joint_el.get("name")
        if not name:
            raise UrdfError(f"{source}: a <joint> has no name attribute")
        if name in joints:
            raise UrdfError(
                f"{source}: joint {name!r} is defined twice; give each joint a unique name"
            )
        joints.add(name)
        for end in ("parent", "child"):
            el = joint_el.find(end)
            link = None if el is None else el.get("link")
            if link not in seen:
                raise UrdfError(
                    f"{source}: joint {name!r} has {end} link {link!r}, which is not a <link> "
                    "of the robot; add the link or fix the name"
                )
