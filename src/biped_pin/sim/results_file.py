"""The results file of a run (``results.npz``): the checks that read it without trusting it.

A zip of ``.npy`` members (no pickle): ``format`` (:data:`FORMAT`), ``info`` (the run
information as JSON), the arrays of :data:`~biped_pin.sim.result.ARRAY_KEYS` and the
environment record's. Every way a file can be damaged, foreign or too large is one
:class:`~biped_pin.errors.ResultsFileError` naming the file and the fix.
"""

from __future__ import annotations

import json
import os
import struct
import tokenize
import zipfile
import zlib
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin.errors import ResultsFileError
from biped_pin.sim.environment_record import RECORD_KEYS, EnvironmentRecord

__all__ = ["FORMAT", "MAX_RESULTS_BYTES", "read_results", "unreadable"]

FORMAT = "biped_pin.result/1"
"""The file format tag, kept from the first release on: files of every release read."""


def read_results(
    path: str | Path, *, expect_fingerprint: str | None = None
) -> tuple[dict[str, np.ndarray], Any, EnvironmentRecord | None]:
    """The arrays, :class:`~biped_pin.sim.result.RunInfo` and environment record of the
    results file ``path``, each checked (members, sizes, shapes, dtypes, time grid); with
    ``expect_fingerprint`` a result of another model is refused."""
    from biped_pin.sim.result import ARRAY_KEYS, RunInfo

    path = Path(path)
    try:
        exists = path.is_file()
    except OSError as exc:  # a name too long for the file system
        raise ResultsFileError(
            f"results file path {str(path)[:60]!r}... cannot be looked up ({exc.strerror}); "
            "give a shorter path"
        ) from exc
    if not exists:
        raise ResultsFileError(
            f"results file {str(path)!r} does not exist; give the results.npz of a run"
        )
    name = str(path)
    try:
        # our own handle: np.load leaks the one it opens when the zip is bad
        with open(path, "rb") as fh:
            _check_members(fh, name)
            fh.seek(0)
            with np.load(fh, allow_pickle=False) as npz:
                if str(npz["format"]) != FORMAT:
                    raise ResultsFileError(
                        f"{name!r} has format {str(npz['format'])!r}, expected "
                        f"{FORMAT!r}; it is not a biped_pin results file"
                    )
                info_text = str(npz["info"])
                arrays = {k: npz[k] for k in ARRAY_KEYS}
                env_arrays = {f"env_{k}": npz[f"env_{k}"] for k in RECORD_KEYS if f"env_{k}" in npz}
        info = RunInfo.from_json(info_text)
        record = None
        if info.environment is not None:
            record = EnvironmentRecord.from_arrays(info.environment["record"], env_arrays)
    except ResultsFileError as exc:
        if name in str(exc):
            raise
        raise ResultsFileError(f"{name!r}: {exc}; re-run the simulation") from exc
    except ValueError as exc:
        if "pickle" not in str(exc):
            raise unreadable(name, exc) from exc
        raise ResultsFileError(
            f"{name!r} holds pickled Python objects (or is no npz file at all); biped_pin "
            "never unpickles (allow_pickle=False) and writes none, so it is not a results "
            "file of biped_pin: re-run the simulation"
        ) from exc
    except (
        OSError,
        KeyError,
        EOFError,
        zipfile.BadZipFile,
        zlib.error,
        json.JSONDecodeError,
        TypeError,
        OverflowError,
        struct.error,
        # zipfile: unsupported compression, flag bits 5/6, version (NotImplementedError),
        # an encrypted member (RuntimeError "password required")
        RuntimeError,
        # numpy filters each member's .npy header with tokenize: a damaged header
        tokenize.TokenError,
    ) as exc:
        raise unreadable(name, exc) from exc
    if expect_fingerprint is not None and info.model_fingerprint != expect_fingerprint:
        raise ResultsFileError(
            f"{name!r} comes from model {info.model_name!r} "
            f"(fingerprint {info.model_fingerprint}), not the loaded one "
            f"({expect_fingerprint}); load the model it was made with"
        )
    nq = len(info.joint_names)
    for key, arr in arrays.items():
        ok = arr.ndim == 1 if key in _SCALAR_KEYS else arr.shape[1:] == (nq,)
        if not ok or arr.dtype.kind not in "fiu":
            expected = "(N,)" if key in _SCALAR_KEYS else f"(N, {nq})"
            raise ResultsFileError(
                f"{name!r}: array {key!r} has shape {arr.shape} and dtype {arr.dtype}; "
                f"expected {expected} floats for joints {list(info.joint_names)}: the file "
                "is corrupt, re-run the simulation"
            )
    _check_time(arrays["t"], name)
    return arrays, info, record


_SCALAR_KEYS = frozenset({"t", "V", "Vdot", "kinetic", "potential"})
MAX_RESULTS_BYTES = 8 * 2**30
"""Uncompressed size of a results file at most [bytes]: the simulation records at most 1e7
samples (``simulation.MAX_SAMPLES``), 4.7 GB for six joints; and at most half the memory
available when it is read."""


def _memory_limit() -> int:
    try:
        available = os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE")
    except (ValueError, OSError, AttributeError):  # pragma: no cover (not POSIX)
        return MAX_RESULTS_BYTES
    return int(min(MAX_RESULTS_BYTES, available // 2))


def _check_members(fh: Any, name: str) -> None:
    from biped_pin.sim.result import ARRAY_KEYS

    """From the zip directory and the arrays' .npy headers, before inflating anything:
    the total uncompressed size fits in memory and every array has t's number of rows
    (no zip at all is left to ``np.load``, which names what it is)."""
    if not zipfile.is_zipfile(fh):
        return
    fh.seek(0)
    with zipfile.ZipFile(fh) as zf:
        members = {i.filename: i for i in zf.infolist()}
        total = sum(i.file_size for i in members.values())
        limit = _memory_limit()
        if total > limit:
            raise ResultsFileError(
                f"{name!r} would inflate to {total / 1e9:.3g} GB (sizes in its zip directory), "
                f"more than the {limit / 1e9:.3g} GB allowed (half the free memory, at most "
                f"{MAX_RESULTS_BYTES / 2**30:g} GiB); it is not a results file biped_pin wrote"
            )
        rows: dict[str, int] = {}
        sizes: dict[str, int] = {}
        for key in ARRAY_KEYS:
            member = members.get(f"{key}.npy")
            if member is None:
                continue  # reported when the arrays are read
            with zf.open(member) as npy:
                version = np.lib.format.read_magic(npy)
                if version == (1, 0):
                    shape = np.lib.format.read_array_header_1_0(npy)[0]
                else:
                    shape = np.lib.format.read_array_header_2_0(npy)[0]
            rows[key] = int(shape[0]) if shape else -1
            sizes[key] = member.file_size
    n = rows.get("t")
    # small odd arrays are read and reported with their dtype; big ones are never inflated
    odd = {k: r for k, r in rows.items() if r != n and sizes[k] > 2**20}
    if n is not None and odd:
        raise ResultsFileError(
            f"{name!r}: arrays {sorted(odd)} declare {sorted(set(odd.values()))} rows, t has "
            f"{n} samples: the file is corrupt, re-run the simulation"
        )


def _check_time(t: np.ndarray, name: str) -> None:
    """Sample times must be finite and strictly increasing."""
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise ResultsFileError(
            f"{name!r}: sample time t[{bad[0]}] = {t[bad[0]]} is not finite: the file is "
            "corrupt, re-run the simulation"
        )
    back = np.flatnonzero(np.diff(t) <= 0)
    if back.size:
        i = int(back[0]) + 1
        raise ResultsFileError(
            f"{name!r}: time runs backwards (or stands still) at sample {i}: t[{i}] = "
            f"{t[i]:.6g} s after t[{i - 1}] = {t[i - 1]:.6g} s; sample times must increase: "
            "the file is corrupt, re-run the simulation"
        )


def unreadable(name: str, exc: BaseException) -> ResultsFileError:
    return ResultsFileError(
        f"{name!r} is not a readable biped_pin results file (corrupt or truncated: {exc}); "
        "re-run the simulation"
    )
