"""Atomic file writes: a temporary file in the target folder, fsync, then os.replace.

A reader never sees a half-written file, and an earlier file survives a crash mid-write.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from biped_pin.errors import ConfigError

__all__ = ["atomic_write_bytes", "atomic_write_text", "ensure_output_dir"]


def ensure_output_dir(path: str | Path) -> Path:
    """Create (if needed) and return a writable output folder, or raise ConfigError."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"output path {str(path)!r} is a file, not a folder; choose a folder")
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(
            f"cannot create output folder {str(path)!r}: {exc.strerror}; choose another "
            "output folder (--out)"
        ) from exc
    if not os.access(path, os.W_OK | os.X_OK):
        raise ConfigError(f"output folder {str(path)!r} is not writable; choose another --out")
    return path


def _umask() -> int:
    """The process umask, read without changing it where Linux tells it (thread-safe)."""
    try:
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    except OSError:
        pass
    mask = os.umask(0o022)  # elsewhere: read by setting, then restore at once
    os.umask(mask)
    return mask


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; return the path."""
    path = Path(path)
    folder = path.parent if str(path.parent) else Path(".")
    if path.is_dir():
        raise ConfigError(f"cannot write {str(path)!r}: it is a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)
    except OSError as exc:
        raise ConfigError(
            f"cannot write {str(path)!r}: {exc.strerror}; check the folder exists and is writable"
        ) from exc
    try:
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), 0o666 & ~_umask())  # mkstemp's 0600 -> the usual mode
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:  # disk full, quota, I/O error: the earlier file is untouched
        Path(tmp).unlink(missing_ok=True)
        raise ConfigError(
            f"cannot write {str(path)!r}: {exc.strerror or exc}; free some space or choose "
            "another output folder (an earlier file of that name is intact)"
        ) from exc
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically; return the path."""
    return atomic_write_bytes(path, text.encode("utf-8"))
