"""numba's on-disk cache of the compiled kernels: one folder keyed by the content of their
sources, shared by every process, install and virtual environment, and whether a first call
will compile or load.

Every ``@njit`` of :mod:`biped_pin.fast` has ``cache=True``. numba alone keys a cached function
by the path, modification time and size of *its own* file and keeps it next to that file: a
kernel that inlines functions of another module (``loop.run`` inlines ``kernel.leg``,
``trig.sincos``...) would be served stale after an edit of that module, and every fresh install
(new path, new modification times: ``pip install .``, a new virtual environment, a fresh Dask
worker image) compiles everything again. :func:`seal` (run when :mod:`biped_pin.fast` is
imported; it seals each module of the package right after the module runs, so importing the
package imports neither numba nor a kernel module) moves every kernel's cache to
:func:`cache_folder`, a folder named by
:func:`package_stamp` (SHA-256 of every source file of the package), and keys it by that stamp
alone: any edit of any kernel module recompiles every kernel, and the same sources load from
any path. Under the folder numba still keys each entry by its own version, the Python version,
the function's signature and bytecode, and the CPU (name and features), so one shared folder
serves different machines side by side.
"""

from __future__ import annotations

import hashlib
import importlib
import importlib.abc
import os
import pkgutil
import sys
import tempfile
from pathlib import Path
from typing import Any

__all__ = [
    "KERNELS",
    "cache_folder",
    "dispatchers",
    "first_use",
    "kernel_stamp",
    "load_object",
    "numba_state",
    "package_stamp",
    "seal",
    "store_object",
]

_PACKAGE = "biped_pin.fast"
_DIR = Path(__file__).resolve().parent

KERNELS: dict[str, tuple[str, ...]] = {
    "planar": ("loop.run",),
    "tree": ("_tree_loop.run",),
    "environment": tuple(
        f"_env_laws.{f}"
        for f in (
            "reference",
            "torque",
            "clip",
            "sincos",
            "contact",
            "elastic",
            "passive",
            "friction",
            "reflex",
            "schedule",
        )
    ),
}
"""The numba entry points a single run of each kernel calls first (``module.function``); the
common planar run calls none (generated code, :mod:`biped_pin.fast._planar_code`), its
general runs ``loop.run``."""


_LAWS = ("contact.py", "resistance.py")
"""The modules of :mod:`biped_pin.environment` whose ``njit`` laws the environment kernel
compiles in: part of the stamp of :mod:`biped_pin.fast`."""


def load_object(path: Path, magic: bytes) -> tuple[bytes, bytes] | None:
    """The object code and bitcode :func:`store_object` kept at ``path`` (header ``magic`` and
    checksum verified), or None (missing, damaged, other format)."""
    try:
        blob = path.read_bytes()
    except OSError:
        return None
    n = len(magic)
    head, digest = blob[:n], blob[n : n + 32]
    size = int.from_bytes(blob[n + 32 : n + 40], "little")
    body = blob[n + 40 :]
    if head != magic or hashlib.sha256(body).digest() != digest or size > len(body):
        return None
    return body[:size], body[size:]


def store_object(library: Any, path: Path, magic: bytes) -> None:
    """Keep the finalised code library's object code and bitcode at ``path`` behind ``magic``
    and a SHA-256 checksum (written whole, then renamed; a read-only folder is skipped: the
    next process compiles again)."""
    _, _, (obj, bitcode) = library.serialize_using_object_code()
    body = bytes(obj) + bytes(bitcode)
    blob = magic + hashlib.sha256(body).digest() + len(obj).to_bytes(8, "little") + body
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".code-")
        with os.fdopen(fd, "wb") as f:
            f.write(blob)
        os.replace(tmp, path)
    except OSError:
        pass


def package_stamp(folder: Path = _DIR) -> str:
    """SHA-256 over the name and bytes of every ``.py`` file of ``folder`` (default: the
    package :mod:`biped_pin.fast`)."""
    h = hashlib.sha256()
    for path in sorted(Path(folder).glob("*.py")):
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def kernel_stamp() -> str:
    """The key :func:`seal` adds: :func:`package_stamp` and the environment laws the kernels
    compile in (:data:`_LAWS`)."""
    h = hashlib.sha256(package_stamp().encode())
    for name in _LAWS:
        path = _DIR.parent / "environment" / name
        h.update(name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()


def _module_dispatchers(module: Any) -> list[Any]:
    """The numba dispatchers with an on-disk cache defined in ``module`` (none, and no numba
    import, when numba is not loaded)."""
    if "numba" not in sys.modules:
        return []
    from numba.core.dispatcher import Dispatcher

    return [
        value
        for value in vars(module).values()
        if isinstance(value, Dispatcher)
        and value.py_func.__module__ == module.__name__
        and hasattr(getattr(value, "_cache", None), "_cache_file")
    ]


def dispatchers() -> list[Any]:
    """Every numba dispatcher with an on-disk cache defined in a module of the package (each
    module is imported)."""
    found: list[Any] = []
    for info in pkgutil.iter_modules([str(_DIR)]):
        found += _module_dispatchers(importlib.import_module(f"{_PACKAGE}.{info.name}"))
    return found


def cache_folder(stamp: str) -> Path:
    """The folder of the kernels compiled from the sources of ``stamp``: under
    ``$NUMBA_CACHE_DIR`` when it is set (point it at a shared folder for the workers of
    several machines), else under the user's cache folder (``~/.cache/biped_pin`` on Linux,
    numba's ``appdirs`` elsewhere): ``.../biped_pin-<first 16 hex digits of stamp>``."""
    root = os.environ.get("NUMBA_CACHE_DIR") or cache_root()
    return Path(root) / f"biped_pin-{stamp[:16]}"


def cache_root() -> str:
    """The user's cache folder of the package: ``$XDG_CACHE_HOME/biped_pin`` or
    ``~/.cache/biped_pin`` on Linux, ``~/Library/Caches/biped_pin`` on macOS, numba's
    ``appdirs`` elsewhere (numba's own rule, read here without importing numba)."""
    if sys.platform.startswith("linux"):
        return os.path.join(
            os.getenv("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "biped_pin"
        )
    if sys.platform == "darwin":
        return os.path.join(os.path.expanduser("~/Library/Caches"), "biped_pin")
    from numba.misc.appdirs import AppDirs

    return str(AppDirs(appname="biped_pin", appauthor=False).user_cache_dir)


_SEALED: list[Any] = []  # the finder, once installed


class _SealingLoader(importlib.abc.Loader):
    """A module's own loader that seals the module's dispatchers right after it runs."""

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def create_module(self, spec: Any) -> Any:
        return self._inner.create_module(spec)

    def exec_module(self, module: Any) -> None:
        self._inner.exec_module(module)
        _seal_dispatchers(_module_dispatchers(module))

    def __getattr__(self, name: str) -> Any:  # get_source, get_filename... of the inner one
        return getattr(self._inner, name)


class _SealingFinder:
    """Finds the modules of :mod:`biped_pin.fast` as the path finder does, with a
    :class:`_SealingLoader`."""

    def find_spec(self, name: str, path: Any = None, target: Any = None) -> Any:
        if not name.startswith(_PACKAGE + ".") or name.count(".") != 2:
            return None
        from importlib.machinery import PathFinder

        spec = PathFinder.find_spec(name, path)
        if spec is not None and spec.loader is not None:
            spec.loader = _SealingLoader(spec.loader)
        return spec


def seal() -> None:
    """Cache every kernel of the package in :func:`cache_folder` keyed by :func:`kernel_stamp`:
    the modules imported already now, every other module of the package right after it runs
    (an import hook; no numba import of its own). When that folder cannot be written, each
    kernel stays where numba put it, keyed by numba's stamp and the package stamp together
    (also never stale, but compiled again per install)."""
    if not _SEALED:
        _SEALED.append(_SealingFinder())
        sys.meta_path.insert(0, _SEALED[0])
    for name, module in list(sys.modules.items()):
        if name.startswith(_PACKAGE + ".") and module is not None:
            _seal_dispatchers(_module_dispatchers(module))


_FOLDER: list[tuple[str, Path, bool]] = []


def _seal_dispatchers(found: list[Any]) -> None:
    if not found:
        return
    from numba.core.caching import IndexDataCacheFile, _CacheLocator

    if not _FOLDER:
        stamp = kernel_stamp()
        folder = cache_folder(stamp)
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=folder).close()
        except OSError:
            _FOLDER.append((stamp, folder, False))
        else:
            _FOLDER.append((stamp, folder, True))
    stamp, folder, usable = _FOLDER[0]

    class _Locator(_CacheLocator):  # numba's interface: where, and how fresh
        def __init__(self, disambiguator: str) -> None:
            self._disambiguator = disambiguator

        def get_cache_path(self) -> str:
            return str(folder)

        def get_source_stamp(self) -> str:
            return stamp

        def get_disambiguator(self) -> str:
            return self._disambiguator

        @classmethod
        def from_function(cls, py_func: Any, py_file: str) -> None:  # pragma: no cover
            return None

    for disp in found:
        cache = disp._cache
        impl = cache._impl
        if usable:
            impl._locator = _Locator(impl.locator.get_disambiguator())
            cache._cache_path = str(folder)
            cache._cache_file = IndexDataCacheFile(str(folder), impl.filename_base, stamp)
        elif not isinstance(cache._cache_file._source_stamp, tuple):
            own = impl.locator.get_source_stamp()
            cache._cache_file._source_stamp = (own, stamp)


def first_use(kernel: str) -> str:
    """What the first call of ``kernel`` (a key of :data:`KERNELS`) does in this process:
    ``"ready"`` (compiled or loaded already), ``"load"`` (the cache folder holds it for these
    sources) or ``"compile"``. For ``"planar"``: the run :func:`biped_pin.fast.single.prepare`
    prepared last (its generated code, the step check's region, and numba's loop only for a
    general run: :func:`biped_pin.fast.single.first_use`)."""
    if kernel == "planar":
        from biped_pin.fast import single

        return single.first_use()
    return numba_state(KERNELS[kernel])


def numba_state(names: tuple[str, ...]) -> str:
    """:func:`first_use` of the numba functions ``names`` (``module.function`` of the
    package)."""
    funcs: list[Any] = []
    for name in names:
        module, func = name.split(".")
        found = getattr(sys.modules.get(f"{_PACKAGE}.{module}"), func, None)
        if found is None:  # module not imported yet: nothing of it is in this process
            found = getattr(importlib.import_module(f"{_PACKAGE}.{module}"), func)
        funcs.append(found)
    if all(f.signatures for f in funcs):
        return "ready"
    try:
        cached = all(bool(f._cache._cache_file._load_index()) for f in funcs if not f.signatures)
    except (AttributeError, OSError, EOFError, ValueError):  # numba's private layout changed
        return "compile"
    return "load" if cached else "compile"
