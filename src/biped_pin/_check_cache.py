"""The on-disk cache of checks whose outcome depends only on content: the URDF validation
(yourdfpy) and the compiled kernels' verification against Pinocchio.

A fresh ``biped-pin simulate`` process re-checks the same shipped URDF and re-verifies the same
compiled model every time; each check is a pure function of its input text or numbers, of
biped_pin's own code and of the library versions that do the checking. This cache stores such
an outcome under a SHA-256 of all of them (:func:`key`): the caller's content (the URDF text,
the bytes of the Pinocchio model) plus :func:`stamp` (the package version, a SHA-256 of every
``.py`` file of ``biped_pin``, Python's version and the versions the caller names). It is never
keyed by an object's identity or a path and its modification time: a URDF that differs by one
digit, or any edit of the package, misses and is checked again.

Where: ``$BIPED_PIN_CACHE_DIR`` when set (``off`` disables the cache), else
``$XDG_CACHE_HOME/biped_pin/checks`` or ``~/.cache/biped_pin/checks``. One JSON file per entry,
written atomically (a temporary file renamed); only successful checks are stored (a failed
check raises its error every time). An unreadable, truncated or foreign file is ignored and the
check runs again (and rewrites it). A folder that cannot be written only costs the speed-up.
:func:`clear` (also called by :func:`biped_pin.fast.clear_cache`) deletes every entry.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import sys
import tempfile
from functools import lru_cache
from pathlib import Path
from typing import Any

__all__ = ["FORMAT", "cache_dir", "clear", "key", "load", "stamp", "store"]

FORMAT = "biped_pin.check_cache/1"
"""The format tag of every entry; a file without it is ignored."""
_PACKAGE_DIR = Path(__file__).resolve().parent


def cache_dir() -> Path | None:
    """The cache folder (not created here), or ``None`` when ``BIPED_PIN_CACHE_DIR=off``."""
    given = os.environ.get("BIPED_PIN_CACHE_DIR")
    if given is not None and given.strip().lower() == "off":
        return None
    if given:
        return Path(given)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "biped_pin" / "checks"


@lru_cache(maxsize=1)
def _package_hash() -> str:
    from biped_pin import __version__

    h = hashlib.sha256(f"{__version__}\0{sys.version}\0".encode())
    for path in sorted(_PACKAGE_DIR.rglob("*.py")):
        h.update(path.relative_to(_PACKAGE_DIR).as_posix().encode() + b"\0")
        h.update(path.read_bytes() + b"\0")
    return h.hexdigest()


def stamp(*versions: str) -> str:
    """The package's version, the hash of its sources and Python's version, plus ``versions``
    (e.g. ``pinocchio.__version__``): a change of any of them changes every key."""
    return _package_hash() + "\0" + "\0".join(versions)


def key(kind: str, *parts: bytes | str) -> str:
    """Hex SHA-256 of ``kind`` and the content ``parts`` (include :func:`stamp` in them)."""
    h = hashlib.sha256(kind.encode() + b"\0")
    for part in parts:
        data = part.encode() if isinstance(part, str) else bytes(part)
        h.update(len(data).to_bytes(8, "little") + data)
    return h.hexdigest()


def _path(kind: str, digest: str) -> Path | None:
    folder = cache_dir()
    return None if folder is None else folder / f"{kind}-{digest}.json"


def load(kind: str, digest: str) -> Any | None:
    """The value stored for ``(kind, digest)``, or ``None`` (absent, unreadable or foreign)."""
    path = _path(kind, digest)
    if path is None:
        return None
    try:
        entry = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):  # absent, truncated, not UTF-8 or not JSON
        return None
    if not (
        isinstance(entry, dict)
        and entry.get("format") == FORMAT
        and entry.get("kind") == kind
        and entry.get("key") == digest
        and "value" in entry
    ):
        return None
    return entry["value"]


def store(kind: str, digest: str, value: Any) -> None:
    """Write ``value`` (JSON-serialisable) for ``(kind, digest)``; silently skipped when the
    folder cannot be written (the check simply runs again next time)."""
    path = _path(kind, digest)
    if path is None:
        return
    text = json.dumps({"format": FORMAT, "kind": kind, "key": digest, "value": value})
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{kind}-", suffix=".tmp", dir=path.parent)
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(text)
        os.replace(tmp, path)  # atomic: a reader sees the old entry or the whole new one
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None:
            with contextlib.suppress(OSError):
                os.unlink(tmp)


def clear() -> int:
    """Delete every entry of the cache folder; returns how many were deleted."""
    folder = cache_dir()
    if folder is None or not folder.is_dir():
        return 0
    n = 0
    for path in folder.glob("*.json"):
        with contextlib.suppress(OSError):
            path.unlink()
            n += 1
    return n
