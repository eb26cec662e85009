"""Sweep specification (TOML) and its expansion into runs: grid, random, Latin hypercube.

A spec is a base run (the ``biped-pin simulate`` run TOML under ``[base]``) plus axes::

    [sweep]
    name = "gains"
    mode = "grid"              # grid | random | lhs
    seed = 0                   # random / lhs: required
    count = 20                 # random / lhs: samples (per case)
    trajectories = 0           # 0: none; k: keep every k-th recorded sample per run (npz)

    [base.gait]                # any RunConfig table: model, gait, controller, simulation
    cycles = 1
    [base.scale.mass]          # optional perturbation applied to every run
    all = 1.0

    [axes]                     # dotted paths into RunConfig, or scale.<kind>.<target>
    "controller.kp" = [400.0, 900.0, 1600.0]            # a list: grid values / choices
    "controller.kv" = { low = 20.0, high = 80.0, num = 3 }   # grid: linspace (log: geomspace)
    "scale.mass.shank" = { low = 0.8, high = 1.2 }      # random / lhs: uniform (log = true)

    [[cases]]                  # zipped overrides; every case is crossed with the axes
    label = "bolt"
    "model.robot" = "bolt"
    "controller.kp" = 20.0

Every run is built with :meth:`RunConfig.from_dict` when the spec is loaded, so a bad value
stops the sweep before any run starts (:class:`~biped_pin.errors.SweepError` naming it).
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from biped_pin.batch.perturb import SCALE_KINDS, check_scale_target
from biped_pin.config import RunConfig, load_config
from biped_pin.errors import ConfigError, SweepError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["MODES", "Axis", "RunSpec", "SweepSpec", "load_spec"]

MODES: tuple[str, ...] = ("grid", "random", "lhs")
_SWEEP_KEYS = ("name", "mode", "seed", "count", "trajectories", "config")
_RANGE_KEYS = frozenset({"low", "high", "num", "log"})
_PATH_KEYS = ("urdf", "joint_map")


@dataclass(frozen=True)
class Axis:
    """One sweep axis: ``values`` (grid values / random choices) or a ``[low, high]`` range."""

    name: str
    values: tuple[Any, ...] | None = None
    low: float | None = None
    high: float | None = None
    log: bool = False

    def sample(self, u: np.ndarray) -> list[Any]:
        """Map uniform numbers ``u`` in [0, 1) to values (stratified choice for a list)."""
        if self.values is not None:
            idx = np.minimum((u * len(self.values)).astype(int), len(self.values) - 1)
            return [self.values[i] for i in idx]
        assert self.low is not None and self.high is not None
        if self.log:
            lo, hi = math.log(self.low), math.log(self.high)
            return [float(math.exp(lo + x * (hi - lo))) for x in u]
        return [float(self.low + x * (self.high - self.low)) for x in u]


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One expanded run: its config, perturbation, table parameters and identity ``key``."""

    index: int
    case: str
    config: RunConfig
    scale: Mapping[str, Mapping[str, float]]
    params: Mapping[str, Any]

    @property
    def key(self) -> str:
        """Hash of the run's config (and scale factors): ``config.digest()`` if unperturbed."""
        if not self.scale:
            return self.config.digest()
        data = {"config": self.config.to_dict(), "scale": self.scale}
        text = json.dumps(data, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def config_json(self) -> str:
        """The run's full definition (config tables plus ``scale``) as JSON."""
        return json.dumps({**self.config.to_dict(), "scale": self.scale}, sort_keys=True)


@dataclass(frozen=True, eq=False)
class SweepSpec:
    """A validated sweep: base run, axes, cases, expansion mode; ``runs`` are built eagerly."""

    name: str
    mode: str
    seed: int | None
    count: int | None
    trajectories: int
    base: RunConfig
    axes: tuple[Axis, ...]
    runs: tuple[RunSpec, ...]
    normalized: Mapping[str, Any]

    def digest(self) -> str:
        """Hash of the normalized spec: tells two sweeps apart when resuming."""
        text = json.dumps(self.normalized, sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @classmethod
    def from_toml(cls, text: str, *, base_dir: str | Path = ".", source: str = "spec") -> SweepSpec:
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise SweepError(f"{source} is not valid TOML: {exc}") from exc
        return cls.from_dict(data, base_dir=base_dir, source=source)

    @classmethod
    def from_dict(
        cls, data: Mapping[str, Any], *, base_dir: str | Path = ".", source: str = "spec"
    ) -> SweepSpec:
        """Validate a parsed spec and expand it; raise SweepError naming the bad value."""
        if not isinstance(data, Mapping):
            raise SweepError(f"{source}: expected a table, got {type(data).__name__}")
        unknown = set(data) - {"sweep", "base", "axes", "cases"}
        if unknown:
            raise SweepError(
                f"{source}: unknown table(s) {sorted(unknown)}; use sweep, base, axes, cases"
            )
        sweep = _table(data.get("sweep", {}), f"{source}: [sweep]")
        bad = set(sweep) - set(_SWEEP_KEYS)
        if bad:
            raise SweepError(
                f"{source}: [sweep] unknown key(s) {sorted(bad)}; valid: {_SWEEP_KEYS}"
            )
        base_dir = Path(base_dir)
        name = _typed(sweep, "name", str, "sweep", source)
        mode = _typed(sweep, "mode", str, "grid", source)
        if mode not in MODES:
            raise SweepError(f"{source}: [sweep] mode = {mode!r} is unknown; choose one of {MODES}")
        seed = _typed(sweep, "seed", int, None, source)
        count = _typed(sweep, "count", int, None, source)
        traj = _typed(sweep, "trajectories", int, 0, source)
        if traj < 0:
            raise SweepError(f"{source}: [sweep] trajectories = {traj} must be >= 0")
        if mode != "grid" and (seed is None or count is None or count < 1):
            raise SweepError(
                f"{source}: mode {mode!r} needs [sweep] seed (an integer) and count (>= 1); "
                f"got seed = {seed!r}, count = {count!r}"
            )
        base_tab = dict(_table(data.get("base", {}), f"{source}: [base]"))
        base_scale = _flatten(base_tab.pop("scale", {}), "scale", f"{source}: [base.scale]")
        if "config" in sweep:
            cfg_path = _resolve(str(sweep["config"]), base_dir)
            base_tab = _merge(load_config(cfg_path).to_dict(), base_tab)
        base_tab = _resolve_paths(base_tab, base_dir)
        base = _config(base_tab, f"{source}: [base]")
        axes = tuple(
            _axis(k, v, mode, source)
            for k, v in _flatten(data.get("axes", {}), "", f"{source}: [axes]").items()
        )
        cases = _cases(data.get("cases", []), source, base_dir)
        for path, value in base_scale.items():
            _check_path(path, f"{source}: [base.scale]")
            _check_scale(path, value, f"{source}: [base.scale]")
        normalized = {
            "mode": mode,
            "seed": seed,
            "count": count,
            "trajectories": traj,
            "base": base.to_dict(),
            "base_scale": base_scale,
            "axes": [_axis_dict(a) for a in axes],
            "cases": cases,
        }
        points = _points(axes, mode, seed, count)
        runs = _expand(base_tab, base_scale, axes, cases, points, source)
        return cls(name, mode, seed, count, traj, base, axes, runs, normalized)


def load_spec(path: str | Path) -> SweepSpec:
    """Read a sweep spec TOML file; relative model paths resolve against its folder."""
    path = Path(path)
    if not path.is_file():
        raise SweepError(f"sweep spec {str(path)!r} does not exist")
    text = path.read_text(encoding="utf-8")
    return SweepSpec.from_toml(text, base_dir=path.parent, source=str(path))


# -- validation helpers ------------------------------------------------------------------


def _table(value: Any, where: str) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise SweepError(f"{where} must be a table, got {value!r}")
    return value


def _typed(table: Mapping[str, Any], key: str, kind: type, default: Any, source: str) -> Any:
    value = table.get(key, default)
    if value is default:
        return value
    if isinstance(value, bool) or not isinstance(value, kind):
        raise SweepError(f"{source}: [sweep] {key} = {value!r} must be {kind.__name__}")
    return value


def _resolve(text: str, base_dir: Path) -> str:
    p = Path(text)
    return str(p if p.is_absolute() else (base_dir / p).resolve())


def _resolve_paths(table: Mapping[str, Any], base_dir: Path) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in table.items()}
    model = out.get("model")
    if isinstance(model, dict):
        for key in _PATH_KEYS:
            if isinstance(model.get(key), str):
                model[key] = _resolve(model[key], base_dir)
    return out


def _merge(low: Mapping[str, Any], high: Mapping[str, Any]) -> dict[str, Any]:
    out = {k: dict(v) if isinstance(v, Mapping) else v for k, v in low.items()}
    for k, v in high.items():
        out[k] = {**out.get(k, {}), **v} if isinstance(v, Mapping) else v
    return out


def _config(table: Mapping[str, Any], where: str) -> RunConfig:
    try:
        return RunConfig.from_dict(table, source=where)
    except ConfigError as exc:
        raise SweepError(str(exc)) from exc


def _check_path(path: str, where: str) -> None:
    parts = path.split(".")
    if parts[0] == "scale":
        if len(parts) != 3 or parts[1] not in SCALE_KINDS:
            raise SweepError(
                f"{where}: unknown axis {path!r}; perturbations are scale.<kind>.<target> "
                f"with kind in {list(SCALE_KINDS)}"
            )
        try:
            check_scale_target(parts[2])
        except ConfigError as exc:
            raise SweepError(f"{where}: axis {path!r}: {exc}") from exc
        return
    sections = {f.name: f.type for f in fields(RunConfig)}
    if len(parts) != 2 or parts[0] not in sections:
        raise SweepError(
            f"{where}: unknown axis {path!r}; use <table>.<key> with table in "
            f"{sorted(sections)} (e.g. controller.kp) or scale.<kind>.<target>"
        )
    keys = [f.name for f in fields(getattr(RunConfig(), parts[0]))]
    if parts[1] not in keys:
        raise SweepError(f"{where}: unknown axis {path!r}; keys of [{parts[0]}] are {keys}")


def _check_scale(path: str, value: Any, where: str) -> None:
    ok = isinstance(value, int | float) and not isinstance(value, bool)
    if not ok or not math.isfinite(value) or value <= 0:
        raise SweepError(f"{where}: {path} = {value!r} must be a finite number > 0")


def _flatten(table: Any, prefix: str, where: str) -> dict[str, Any]:
    """Nested or dotted keys -> ``{"section.key": leaf}`` (``scale.kind.target`` for scale)."""
    out: dict[str, Any] = {}
    for key, value in _table(table, where).items():
        path = f"{prefix}.{key}" if prefix else str(key)
        depth = 3 if path.split(".")[0] == "scale" else 2
        n = len(path.split("."))
        if n < depth and isinstance(value, Mapping) and not (_RANGE_KEYS & set(value)):
            out.update(_flatten(value, path, where))
        else:
            out[path] = value
    return out


def _axis(name: str, value: Any, mode: str, source: str) -> Axis:
    where = f"{source}: [axes]"
    _check_path(name, where)
    if isinstance(value, list):
        if not value:
            raise SweepError(f"{where} axis {name!r} is empty; give at least one value")
        return Axis(name, values=tuple(_plain(v) for v in value))
    if not isinstance(value, Mapping) or not {"low", "high"} <= set(value):
        raise SweepError(
            f"{where} axis {name!r} = {value!r} must be a list of values or a table "
            "{ low, high [, num, log] }"
        )
    extra = set(value) - _RANGE_KEYS
    if extra:
        raise SweepError(f"{where} axis {name!r}: unknown key(s) {sorted(extra)}")
    lo, hi, log = value["low"], value["high"], value.get("log", False)
    for k, x in (("low", lo), ("high", hi)):
        if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
            raise SweepError(f"{where} axis {name!r}: {k} = {x!r} must be a finite number")
    if not isinstance(log, bool) or not lo < hi or (log and lo <= 0):
        raise SweepError(
            f"{where} axis {name!r}: need low < high (and low > 0 with log = true); "
            f"got low = {lo!r}, high = {hi!r}, log = {log!r}"
        )
    if mode != "grid":
        if "num" in value:
            raise SweepError(f"{where} axis {name!r}: num applies to grid mode only")
        return Axis(name, low=float(lo), high=float(hi), log=log)
    num = value.get("num")
    if isinstance(num, bool) or not isinstance(num, int) or num < 1:
        raise SweepError(f"{where} axis {name!r}: a grid range needs num >= 1, got {num!r}")
    grid = np.geomspace(lo, hi, num) if log else np.linspace(lo, hi, num)
    return Axis(name, values=tuple(float(x) for x in grid))


def _axis_dict(a: Axis) -> dict[str, Any]:
    if a.values is not None:
        return {"name": a.name, "values": list(a.values)}
    return {"name": a.name, "low": a.low, "high": a.high, "log": a.log}


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    return value


def _cases(raw: Any, source: str, base_dir: Path) -> list[dict[str, Any]]:
    if not isinstance(raw, list) or not all(isinstance(c, Mapping) for c in raw):
        raise SweepError(f"{source}: cases must be an array of tables ([[cases]])")
    out = []
    for i, case in enumerate(raw):
        where = f"{source}: [[cases]] #{i + 1}"
        case = dict(case)
        label = case.pop("label", f"case{i + 1}")
        if not isinstance(label, str):
            raise SweepError(f"{where}: label = {label!r} must be a string")
        flat = _flatten(case, "", where)
        for path, value in flat.items():
            _check_path(path, where)
            if path.startswith("scale."):
                _check_scale(path, value, where)
            elif path.split(".")[1] in _PATH_KEYS and isinstance(value, str):
                flat[path] = _resolve(value, base_dir)
        out.append({"label": label, "values": {k: _plain(v) for k, v in flat.items()}})
    labels = [c["label"] for c in out]
    if len(set(labels)) != len(labels):
        raise SweepError(f"{source}: case labels repeat: {labels}; give each a unique label")
    return out


def _points(
    axes: tuple[Axis, ...], mode: str, seed: int | None, count: int | None
) -> list[tuple[Any, ...]]:
    """The axis value tuples: grid product, or ``count`` seeded random / LHS samples."""
    if not axes:
        return [()]
    if mode == "grid":
        return list(itertools.product(*(a.values or () for a in axes)))
    assert count is not None
    rng = np.random.default_rng(seed)
    if mode == "random":
        u = rng.random((count, len(axes)))
    else:
        from scipy.stats import qmc

        u = qmc.LatinHypercube(d=len(axes), rng=rng).random(count)
    columns = [a.sample(u[:, j]) for j, a in enumerate(axes)]
    return list(zip(*columns, strict=True))


def _expand(
    base: Mapping[str, Any],
    base_scale: Mapping[str, Any],
    axes: tuple[Axis, ...],
    cases: list[dict[str, Any]],
    points: list[tuple[Any, ...]],
    source: str,
) -> tuple[RunSpec, ...]:
    names = [a.name for a in axes]
    for axis in axes:  # one value at a time first: the error names the axis
        for value in axis.values or ():
            _build(base, base_scale, {axis.name: value}, f"{source}: axis {axis.name!r}")
    columns = list(dict.fromkeys([*names, *(k for c in cases for k in c["values"])]))
    runs: list[RunSpec] = []
    seen: set[str] = set()
    for case in cases or [{"label": "", "values": {}}]:
        for point in points:
            values = {**case["values"], **dict(zip(names, point, strict=True))}
            where = f"{source}: run #{len(runs)} (case {case['label']!r}, {values})"
            config, scale = _build(base, base_scale, values, where)
            params = {c: _lookup(config, scale, c) for c in columns}
            run = RunSpec(len(runs), case["label"], config, scale, params)
            if run.key not in seen:  # a repeated run (e.g. a random choice drawn twice)
                seen.add(run.key)
                runs.append(run)
    return tuple(runs)


def _build(
    base: Mapping[str, Any], base_scale: Mapping[str, Any], values: Mapping[str, Any], where: str
) -> tuple[RunConfig, dict[str, dict[str, float]]]:
    tables = {k: dict(v) for k, v in base.items()}
    flat_scale = dict(base_scale)
    for path, value in values.items():
        if path.startswith("scale."):
            _check_scale(path, value, where)
            flat_scale[path] = float(value)
            continue
        section, key = path.split(".")
        tables.setdefault(section, {})[key] = value
    scale: dict[str, dict[str, float]] = {}
    for path, value in sorted(flat_scale.items()):
        _, kind, target = path.split(".")
        if float(value) != 1.0:
            scale.setdefault(kind, {})[target] = float(value)
    return _config(tables, where), scale


def _lookup(config: RunConfig, scale: Mapping[str, Mapping[str, float]], path: str) -> Any:
    parts = path.split(".")
    if parts[0] == "scale":
        return scale.get(parts[1], {}).get(parts[2], 1.0)
    value = getattr(getattr(config, parts[0]), parts[1])
    return _plain(value)
