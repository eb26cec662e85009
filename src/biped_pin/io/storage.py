"""OpenSim Storage files (``.mot``, ``.sto``): read and write, header kept.

An OpenSim Storage file is a text file: a header (an optional first line naming the table,
``key=value`` lines such as ``version=1``, ``nRows``, ``nColumns``, ``inDegrees=yes|no``,
free-text lines), the line ``endheader``, a line of tab-separated column names (the first
one ``time``), then one row of numbers per sample. Angles are in degrees when the header says
``inDegrees=yes``; lengths [m], forces [N], moments [N m] (S.I. otherwise).

The reader keeps the numbers exactly as written (no unit conversion: the caller converts
angles with :meth:`StorageTable.radians`) and checks what a reader must rely on: an
``endheader`` line, a ``time`` column, strictly increasing times, as many values in every row
as there are column names, finite numbers.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType

import numpy as np

from biped_pin._files import atomic_write_text
from biped_pin.errors import DataFileError

__all__ = [
    "StorageTable",
    "check_samples",
    "degrees_flag",
    "numeric_rows",
    "read_storage",
    "sample_table",
    "write_storage",
]


@dataclass(frozen=True)
class StorageTable:
    """A table of samples: ``time`` [s] plus named columns, as in an OpenSim Storage file.

    ``data`` has one row per sample and one column per name in ``columns`` (``time`` is not
    among them). ``in_degrees`` tells whether angle columns hold degrees (OpenSim's
    ``inDegrees``); ``units_stated`` whether the file said so (``inDegrees`` / ``in_degrees``
    present: without it ``in_degrees`` is the reader's default, radians). ``index_name`` is the
    first column's name: ``time`` [s] (``time`` holds its values), or in a gait CSV ``percent``
    [% of the gait cycle]. ``header`` keeps the other ``key=value`` lines; ``comments`` the
    free text.
    """

    name: str
    time: np.ndarray
    columns: tuple[str, ...]
    data: np.ndarray
    in_degrees: bool = False
    header: Mapping[str, str] = field(default_factory=lambda: MappingProxyType({}))
    comments: tuple[str, ...] = ()
    source: str = ""
    units_stated: bool = True
    index_name: str = "time"

    def __post_init__(self) -> None:
        time = np.asarray(self.time, float)
        data = np.asarray(self.data, float).reshape(time.size, len(self.columns))
        time.setflags(write=False)
        data.setflags(write=False)
        object.__setattr__(self, "time", time)
        object.__setattr__(self, "data", data)
        object.__setattr__(self, "header", MappingProxyType(dict(self.header)))

    def has(self, name: str) -> bool:
        """Whether the table has a column ``name``."""
        return name in self.columns

    def column(self, name: str) -> np.ndarray:
        """One column as written (degrees stay degrees)."""
        if name not in self.columns:
            raise DataFileError(
                f"column {name!r} is not in {self.source or self.name!r}; "
                f"its columns are {list(self.columns)}"
            )
        return self.data[:, self.columns.index(name)]

    def radians(self, name: str) -> np.ndarray:
        """An angle column in [rad], converted from degrees when ``in_degrees``."""
        x = self.column(name)
        return np.radians(x) if self.in_degrees else np.array(x)


def read_storage(path: str | Path) -> StorageTable:
    """Read an OpenSim ``.mot`` / ``.sto`` file (see the module docstring for the format)."""
    path = Path(path)
    try:
        lines = path.read_text(encoding="utf-8", errors="strict").splitlines()
    except (OSError, UnicodeDecodeError) as exc:
        raise DataFileError(f"cannot read storage file {str(path)!r}: {exc}") from exc
    try:
        end = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    except StopIteration:
        raise DataFileError(
            f"{str(path)!r} has no 'endheader' line: not an OpenSim .mot/.sto file"
        ) from None
    header: dict[str, str] = {}
    comments: list[str] = []
    name = ""
    for i, line in enumerate(lines[:end]):
        text = line.strip()
        if "=" in text:
            key, _, value = text.partition("=")
            header[key.strip()] = value.strip()
        elif i == 0 and text:
            name = text
        elif text:
            comments.append(text)
    rows = [line for line in lines[end + 1 :] if line.strip()]
    if not rows:
        raise DataFileError(f"{str(path)!r} has no column names after 'endheader'")
    names = rows[0].split("\t") if "\t" in rows[0] else rows[0].split()
    names = [n.strip() for n in names]
    while names and not names[-1]:
        names.pop()
    if not names or names[0].lower() != "time":
        raise DataFileError(
            f"{str(path)!r}: the first column is {names[:1]!r}, not 'time'; "
            "an OpenSim storage file starts with a time column"
        )
    table = numeric_rows(enumerate(rows[1:], start=end + 3), names, path, None)
    stated, in_degrees = degrees_flag(header, "inDegrees", path)
    for key in ("nRows", "nColumns", "datarows", "datacolumns"):
        header.pop(key, None)
    return StorageTable(
        name=name or path.stem,
        time=table[:, 0],
        columns=tuple(names[1:]),
        data=table[:, 1:],
        in_degrees=in_degrees,
        header=header,
        comments=tuple(comments),
        source=str(path),
        units_stated=stated,
    )


def numeric_rows(
    lines: Iterable[tuple[int, str]], names: Sequence[str], path: Path, sep: str | None
) -> np.ndarray:
    """The samples of a table file: one row per non-blank line of ``lines`` ((line number,
    text) pairs), split at ``sep`` (None: whitespace), as many numbers as ``names``, checked
    by :func:`check_samples`; a bad line is a :class:`DataFileError` naming it."""
    values = []
    for k, line in lines:
        if not line.strip():
            continue
        try:
            numbers = [float(x) for x in line.split(sep)]
        except ValueError as exc:
            raise DataFileError(f"{str(path)!r} line {k}: {exc}") from exc
        if len(numbers) != len(names):
            raise DataFileError(
                f"{str(path)!r} line {k} has {len(numbers)} values for {len(names)} columns"
            )
        values.append(numbers)
    table = np.array(values, float).reshape(-1, len(names))
    check_samples(table, str(path), names)
    return table


def degrees_flag(header: dict[str, str], key: str, path: Path) -> tuple[bool, bool]:
    """(stated, in degrees) of a table's unit flag ``key`` (``inDegrees`` in OpenSim's header,
    ``in_degrees`` in the CSV's), removed from ``header``; unstated: radians."""
    stated = key in header
    value = header.pop(key, "no").lower()
    if value not in ("yes", "no"):
        raise DataFileError(f"{str(path)!r}: {key} = {value!r}; write 'yes' or 'no'")
    return stated, value == "yes"


def check_samples(table: np.ndarray, source: str, names: Sequence[str] | None = None) -> None:
    """The checks every table reader and writer makes: at least 2 samples, finite numbers
    (the first non-finite one named by sample and column), strictly increasing first column;
    :class:`DataFileError` otherwise. ``names``: the column names (the first is time)."""
    index = names[0] if names else "time"
    if table.shape[0] < 2:
        raise DataFileError(f"{source!r} holds {table.shape[0]} sample(s); at least 2 are needed")
    if not np.all(np.isfinite(table)):
        row, col = np.argwhere(~np.isfinite(table))[0]
        label = repr(names[col]) if names and col < len(names) else str(col)
        raise DataFileError(
            f"{source!r}: sample {row} (row {row + 1} of the data) column {label} is "
            f"{float(table[row, col])}, not a finite number; fill or cut the gap"
        )
    steps = np.diff(table[:, 0])
    if np.any(steps <= 0.0):
        k = int(np.argmax(steps <= 0.0))
        raise DataFileError(
            f"{source!r}: {index} does not increase at sample {k + 1} "
            f"({table[k, 0]!r} -> {table[k + 1, 0]!r}); sort or de-duplicate the rows"
        )


def sample_table(
    time: Sequence[float] | np.ndarray, columns: Mapping[str, Sequence[float] | np.ndarray]
) -> np.ndarray:
    """The (samples, 1 + columns) array of a table to write: time [s] first, then each column
    in order; :class:`DataFileError` naming the columns without one value per sample."""
    t = np.asarray(time, float).reshape(-1)
    body = [t] + [np.asarray(v, float).reshape(-1) for v in columns.values()]
    bad = [n for n, v in zip(columns, body[1:], strict=True) if v.size != t.size]
    if bad:
        raise DataFileError(f"columns {bad} do not have one value per time sample ({t.size})")
    return np.column_stack(body)


def write_storage(
    path: str | Path,
    time: Sequence[float] | np.ndarray,
    columns: Mapping[str, Sequence[float] | np.ndarray],
    *,
    name: str = "biped_pin",
    in_degrees: bool = False,
    comments: Sequence[str] = (),
) -> Path:
    """Write an OpenSim Storage file (tab-separated, ``version=1``) atomically.

    Args:
        path: the ``.sto`` / ``.mot`` file.
        time: sample times [s], strictly increasing.
        columns: column name -> values, one per sample (written in the given order).
        name: the first header line (OpenSim shows it as the table's name).
        in_degrees: the ``inDegrees`` flag: whether the angle columns given are in degrees.
        comments: free-text header lines (units, sign conventions, provenance), without
            ``=`` (a header line with ``=`` reads as ``key=value``).
    """
    unreadable = [c for c in comments if "=" in c or c.strip().lower() == "endheader"]
    if unreadable:
        raise DataFileError(
            f"header comments {unreadable} would read back as 'key=value' or end the header; "
            "write them without '=' (and not 'endheader')"
        )
    table = sample_table(time, columns)
    check_samples(table, str(path), ["time", *columns])
    lines = [
        name,
        "version=1",
        f"nRows={table.shape[0]}",
        f"nColumns={table.shape[1]}",
        f"inDegrees={'yes' if in_degrees else 'no'}",
        *[c for c in comments if c.strip()],
        "endheader",
        "\t".join(["time", *columns]),
    ]
    lines += ["\t".join(repr(float(x)) for x in row) for row in table]
    return atomic_write_text(path, "\n".join(lines) + "\n")
