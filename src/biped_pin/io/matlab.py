"""MATLAB ``.mat`` files (v5, ``scipy.io.savemat``), written atomically: the one ``.mat``
writer of every export (simulation runs, inverse dynamics)."""

from __future__ import annotations

import io
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal

from biped_pin._files import atomic_write_bytes

__all__ = ["write_mat"]


def write_mat(
    path: str | Path, data: Mapping[str, Any], *, oned_as: Literal["row", "column"] = "column"
) -> Path:
    """Write ``data`` (name -> array, string, or dict: a MATLAB struct) to ``path``,
    compressed, atomically (temporary file, then rename). ``oned_as``: a 1-D array becomes
    an N x 1 column (default) or a 1 x N row. Field names up to 63 characters."""
    from scipy.io import savemat

    buf = io.BytesIO()
    savemat(buf, dict(data), do_compression=True, oned_as=oned_as, long_field_names=True)
    return atomic_write_bytes(path, buf.getvalue())
