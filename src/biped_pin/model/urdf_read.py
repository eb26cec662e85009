"""Read a robot description: file -> URDF text (xacro expanded) -> yourdfpy or Pinocchio.

yourdfpy reads the URDF (links, joints, limits, inertials, mesh references; no mesh is loaded)
and checks its structure (required elements and attributes, joint types); :func:`read_urdf`
adds, before yourdfpy, that the XML is well formed, the root is ``<robot>``, every link and
joint has a name and every number yourdfpy reads is there and finite, each error naming the
element and the value. :func:`build_pinocchio_model` puts urdfdom's messages (printed by C++
on stderr) into the error instead of the terminal. The physical checks of what is read are
:mod:`biped_pin.model.urdf_check`.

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
from pathlib import Path
from typing import Any
from xml.parsers.expat import ExpatError

import numpy as np

from biped_pin.errors import UrdfError

__all__ = ["INERTIA_KEYS", "build_pinocchio_model", "read_description", "read_urdf"]

INERTIA_KEYS = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
"""The attributes of ``<inertia>``, in the order of
:attr:`biped_pin.model.urdf_check.LinkInertial.inertia`."""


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


_NUMBERS = (  # (element, sub-element, attributes, what, unit hint) yourdfpy reads as floats
    ("link", "inertial/mass", ("value",), "mass", ""),
    ("link", "inertial/inertia", INERTIA_KEYS, "inertia", ""),  # finite: urdf_check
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
