"""CSV tables with a documented header, the plain-text twin of an OpenSim Storage file.

Format (UTF-8, comma-separated)::

    # name = subject01_walk1 inverse dynamics      <- optional ``# key = value`` lines
    # in_degrees = no                              <- angle columns in [deg] (yes) or [rad] (no)
    # right_hip_moment: [N m], extensor +          <- free-text lines: units, signs, provenance
    time,right_hip_moment,...                      <- column names; the first is time [s]
    0.0,12.5,...                                   <- one row per sample

Lines starting with ``#`` before the column names form the header; ``key = value`` lines are
metadata (``in_degrees`` read as the OpenSim flag), other ``#`` lines are comments. It reads
into the same :class:`~biped_pin.io.storage.StorageTable` as a ``.mot``/``.sto`` file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from biped_pin._files import atomic_write_text
from biped_pin.errors import DataFileError
from biped_pin.io.storage import StorageTable, degrees_flag, numeric_rows, sample_table

__all__ = ["read_csv_table", "write_csv_table"]


def read_csv_table(path: str | Path, *, index_names: Sequence[str] = ("time",)) -> StorageTable:
    """Read a CSV table with the documented header (see the module docstring).

    ``index_names``: the names the first column may have (``time`` [s]; a gait file also
    accepts ``percent`` [% of the gait cycle]); the one found is ``StorageTable.index_name``.
    """
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"cannot read CSV table {str(path)!r}: {exc}") from exc
    header: dict[str, str] = {}
    comments: list[str] = []
    k = 0
    while k < len(lines) and (lines[k].startswith("#") or not lines[k].strip()):
        text = lines[k].lstrip("#").strip()
        key, sep, value = text.partition("=")
        if sep and key.strip().isidentifier():
            header[key.strip()] = value.strip()
        elif text:
            comments.append(text)
        k += 1
    if k == len(lines):
        raise DataFileError(f"{str(path)!r} has no column-name line; see the CSV header format")
    names = [n.strip() for n in lines[k].split(",")]
    if names[0].lower() not in index_names:
        raise DataFileError(
            f"{str(path)!r}: the first column is {names[0]!r}, not "
            f"{' or '.join(repr(n) for n in index_names)}; put the sample times [s] first"
        )
    table = numeric_rows(enumerate(lines[k + 1 :], start=k + 2), names, path, ",")
    stated, in_degrees = degrees_flag(header, "in_degrees", path)
    return StorageTable(
        name=header.pop("name", path.stem),
        time=table[:, 0],
        columns=tuple(names[1:]),
        data=table[:, 1:],
        in_degrees=in_degrees,
        header=header,
        comments=tuple(comments),
        source=str(path),
        units_stated=stated,
        index_name=names[0].lower(),
    )


def write_csv_table(
    path: str | Path,
    time: Sequence[float] | np.ndarray,
    columns: Mapping[str, Sequence[float] | np.ndarray],
    *,
    name: str = "biped_pin",
    in_degrees: bool = False,
    comments: Sequence[str] = (),
) -> Path:
    """Write a CSV table with the documented header atomically (arguments as ``write_storage``)."""
    if any("," in c for c in columns):
        raise DataFileError(f"column names {[c for c in columns if ',' in c]} contain ','")
    table = sample_table(time, columns)
    lines = [f"# name = {name}", f"# in_degrees = {'yes' if in_degrees else 'no'}"]
    lines += [f"# {c}" for c in comments]
    lines.append(",".join(["time", *columns]))
    lines += [",".join(repr(float(x)) for x in row) for row in table]
    return atomic_write_text(path, "\n".join(lines) + "\n")
