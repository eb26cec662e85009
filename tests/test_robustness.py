"""The bad-input corpus: every case raises one BipedError subclass whose message names the bad
value (and the fix, where there is one); from the CLI it is one line on stderr and exit code 2.

``CASES`` is the corpus, one entry per case. Each entry is run through the Python API and, when
it has ``cli`` arguments, through ``biped_pin.cli.main``; a few also through a real
``python -m biped_pin.cli`` subprocess, with and without ``--debug``. ``docs/robustness.md``
holds the same table (group, id, exception), checked by ``test_doc_lists_every_case``.
Message fragments may hold ``<tmp>`` (the case's folder) and ``<port>`` (a free port).
"""

from __future__ import annotations

import importlib
import importlib.util
import json
import re
import socket
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pytest

import biped_pin
from biped_pin import _files, errors, gait
from biped_pin.cli import main
from biped_pin.config import RunConfig, load_config
from biped_pin.control.laws import PDGravity
from biped_pin.gait import outputs as gait_outputs
from biped_pin.gait import spline, trajectory
from biped_pin.model import urdf_check
from biped_pin.model.loader import default_urdf_path
from biped_pin.sim.closed_loop import simulate
from biped_pin.sim.result import SimulationResult

ROOT = Path(__file__).resolve().parents[1]
GOOD = default_urdf_path().read_text()
FINGERPRINT = "0123456789abcdef"  # of no model


@dataclass(frozen=True)
class Ctx:
    """What a case may use: its own folder, a free TCP port, a valid results file."""

    tmp: Path
    port: int
    good: Path

    def write(self, name: str, text: str | bytes) -> Path:
        path = self.tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(text, bytes):
            path.write_bytes(text)
        else:
            path.write_text(text)
        return path

    def sub(self, text: str) -> str:
        return text.replace("<tmp>", str(self.tmp)).replace("<port>", str(self.port))


Provoke = Callable[[Ctx], Any]
Argv = Callable[[Ctx], list[str]]


@dataclass(frozen=True)
class Case:
    """One bad input: how to provoke it (API and CLI), the exception and message fragments."""

    id: str
    group: str
    how: str
    error: type[BaseException]
    fragments: tuple[str, ...]
    api: Provoke | None = None
    cli: Argv | None = None
    cli_fragments: tuple[str, ...] | None = None
    needs: str | None = None  # a module both paths need (skip while it is absent)
    cli_needs: str | None = None


# -- builders ------------------------------------------------------------------------------


def _shank_inertial(new: str) -> str:
    """The shipped URDF with the right shank's <inertial> replaced by ``new``."""
    start = GOOD.index("<inertial>", GOOD.index('<link name="right_shank">'))
    end = GOOD.index("</inertial>", start) + len("</inertial>")
    return GOOD[:start] + new + GOOD[end:]


def _inertial(mass: str, ixx: str = "1", iyy: str = "1", izz: str = "1") -> str:
    return _shank_inertial(
        f'<inertial><mass value="{mass}"/><inertia ixx="{ixx}" iyy="{iyy}" izz="{izz}"/></inertial>'
    )


def _xacro(body: str) -> str:
    return f'<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro">{body}</robot>'


def _urdf_case(text: str, name: str = "robot.urdf") -> tuple[Provoke, Argv]:
    def api(c: Ctx) -> Any:
        return biped_pin.load_model(c.write(name, text))

    def cli(c: Ctx) -> list[str]:
        return _sim(c, "--urdf", str(c.write(name, text)))

    return api, cli


def _map_case(body: str) -> tuple[Provoke, Argv]:
    def api(c: Ctx) -> Any:
        return biped_pin.load_model(default_urdf_path(), joint_map=c.write("map.toml", body))

    def cli(c: Ctx) -> list[str]:
        path = c.write("map.toml", body)
        return ["check", "--urdf", str(default_urdf_path()), "--joint-map", str(path)]

    return api, cli


def _sim(c: Ctx, *extra: str) -> list[str]:
    out = str(c.tmp / "out")
    return ["simulate", *extra, "--out", out, "--quiet", "--no-figures", "--no-report"]


def _cfg_case(toml: str, *, run: bool = False) -> tuple[Provoke, Argv]:
    """A run TOML: API = load_config (and prepare the run), CLI = simulate --config."""

    def api(c: Ctx) -> Any:
        config = load_config(c.write("run.toml", toml))
        if run:
            from biped_pin.run import run_config

            return run_config(config)
        return config

    def cli(c: Ctx) -> list[str]:
        return _sim(c, "--config", str(c.write("run.toml", toml)))

    return api, cli


def _config(data: dict[str, Any]) -> Provoke:
    return lambda c: RunConfig.from_dict(data)


def _bind(kp: Any) -> Provoke:
    return lambda c: PDGravity(kp, 10.0).bind(_biped())


def _biped() -> biped_pin.BipedModel:
    global _BIPED
    if _BIPED is None:
        _BIPED = biped_pin.load_model()
    return _BIPED


_BIPED: biped_pin.BipedModel | None = None


def _module(name: str) -> Any:
    return importlib.import_module(name)


def _gait(**kwargs: Any) -> Provoke:
    return lambda c: gait.gait_reference(_biped(), **kwargs)


def _spline(*args: Any, **kwargs: Any) -> Provoke:
    return lambda c: spline.QuinticSpline(*args, **kwargs)


def _npz_variant(c: Ctx, name: str, **changes: Any) -> Path:
    """A copy of the valid results file with arrays replaced (None: removed)."""
    with np.load(c.good) as npz:
        data = {k: npz[k] for k in npz.files}
    data.update(changes)
    path = c.tmp / name
    np.savez(path, **{k: v for k, v in data.items() if v is not None})
    return path


def _tampered(c: Ctx) -> Path:
    with np.load(c.good) as npz:
        info = json.loads(str(npz["info"]))
    info["model_fingerprint"] = FINGERPRINT
    return _npz_variant(c, "results.npz", info=np.array(json.dumps(info)))


def _flipped(c: Ctx) -> Path:
    data = bytearray(c.good.read_bytes())
    mid = len(data) // 2
    data[mid : mid + 8] = bytes(b ^ 0xFF for b in data[mid : mid + 8])
    return c.write("flipped.npz", bytes(data))


def _results_case(make: Callable[[Ctx], Path], **kwargs: Any) -> tuple[Provoke, Argv]:
    def api(c: Ctx) -> Any:
        return SimulationResult.from_npz(make(c), **{k: v() for k, v in kwargs.items()})

    def cli(c: Ctx) -> list[str]:
        return ["animate", str(make(c)), "-o", str(c.tmp / "a.html")]

    return api, cli


SWEEP_BASE = (
    "[sweep]\nname = 'corpus'\n"
    "[base.gait]\ncycles = 1\nperiod = 0.6\ntransition_time = 0.1\n"
    "[base.simulation]\ndt = 0.002\nrecord_every = 5\nkernel = 'pinocchio'\n"
)


def _spec_text(axes: str, sweep: str = "") -> str:
    return SWEEP_BASE.replace("name = 'corpus'\n", f"name = 'corpus'\n{sweep}") + f"[axes]\n{axes}"


def _sweep_case(axes: str, sweep: str = "") -> tuple[Provoke, Argv]:
    def api(c: Ctx) -> Any:
        from biped_pin.batch import load_spec

        return load_spec(c.write("spec.toml", _spec_text(axes, sweep)))

    def cli(c: Ctx) -> list[str]:
        spec = c.write("spec.toml", _spec_text(axes, sweep))
        return ["sweep", str(spec), "--out", str(c.tmp / "sweep"), "--quiet", "--workers", "1"]

    return api, cli


def _finished_sweep(c: Ctx) -> tuple[Path, Path]:
    """A spec and the folder of its finished one-run sweep (serial)."""
    from biped_pin.batch import run_sweep

    spec = c.write("done.toml", _spec_text("'controller.kp' = [900.0]"))
    out = c.tmp / "sweep"
    run_sweep(spec, out, backend="serial")
    return spec, out


def _rerun_case(axes: str, *, resume: bool) -> tuple[Provoke, Argv]:
    def api(c: Ctx) -> Any:
        from biped_pin.batch import run_sweep

        _, out = _finished_sweep(c)
        spec = c.write("again.toml", _spec_text(axes))
        return run_sweep(spec, out, backend="serial", resume=resume)

    def cli(c: Ctx) -> list[str]:
        _, out = _finished_sweep(c)
        spec = c.write("again.toml", _spec_text(axes))
        argv = ["sweep", str(spec), "--out", str(out), "--quiet", "--workers", "1"]
        return [*argv, "--resume"] if resume else argv

    return api, cli


def _unreachable() -> tuple[Provoke, Argv]:
    def api(c: Ctx) -> Any:
        from biped_pin.batch import run_sweep

        spec = c.write("spec.toml", _spec_text("'controller.kp' = [900.0]"))
        return run_sweep(spec, scheduler=f"tcp://127.0.0.1:{c.port}", timeout=1.0)

    def cli(c: Ctx) -> list[str]:
        spec = c.write("spec.toml", _spec_text("'controller.kp' = [900.0]"))
        out, address = str(c.tmp / "sweep"), f"tcp://127.0.0.1:{c.port}"
        return ["sweep", str(spec), "--out", out, "--scheduler", address, "--timeout", "1"]

    return api, cli


def _case(
    id: str,
    group: str,
    how: str,
    error: type[BaseException],
    fragments: tuple[str, ...],
    paths: tuple[Provoke | None, Argv | None] | Provoke,
    **kw: Any,
) -> Case:
    api, cli = paths if isinstance(paths, tuple) else (paths, None)
    if "cli" in kw:
        cli = kw.pop("cli")
    return Case(id, group, how, error, fragments, api=api, cli=cli, **kw)


E = errors
M, JM, CF, US, TR, RS, SW = (
    "Model: URDF and xacro",
    "Model: joint maps and robots",
    "Config and CLI options",
    "CLI usage",
    "Trajectories and gaits",
    "Results files",
    "Sweeps",
)

# fmt: off
CASES: tuple[Case, ...] = (
    # -- URDF / xacro ------------------------------------------------------------------------
    _case("urdf-malformed-xml", M, "unclosed tag", E.UrdfError,
          ("is not well-formed XML (no element found: line 1, column 31)", "fix the file"),
          _urdf_case("<robot name='x'><link name='a'>")),
    _case("urdf-missing-file", M, "path that does not exist", E.UrdfError,
          ("'<tmp>/nope.urdf' does not exist", "give the path of a .urdf or .xacro file"),
          (lambda c: biped_pin.load_model(c.tmp / "nope.urdf"),
           lambda c: _sim(c, "--urdf", str(c.tmp / "nope.urdf")))),
    _case("urdf-bad-suffix", M, "robot.sdf", E.UrdfError,
          ("has suffix '.sdf'", "expected '.urdf' or '.xacro'"),
          _urdf_case(GOOD, "robot.sdf")),
    _case("urdf-not-utf8", M, "Latin-1 bytes", E.UrdfError,
          ("is not UTF-8 text (invalid start byte at byte 0)", "save it as UTF-8 XML"),
          (lambda c: biped_pin.load_model(c.write("r.urdf", b"\xff<robot/>")),
           lambda c: _sim(c, "--urdf", str(c.write("r.urdf", b"\xff<robot/>"))))),
    _case("urdf-not-robot", M, "root element model", E.UrdfError,
          ("root element is <model>, expected <robot>",), _urdf_case("<model/>")),
    _case("urdf-no-inertial", M, "right shank without inertial", E.ModelError,
          ("joint 'right_knee' (role right_knee) moves a body of zero mass",
           "give them a mass and an inertia"), _urdf_case(_shank_inertial(""))),
    _case("urdf-negative-mass", M, "mass -1", E.InertiaError,
          ("link 'right_shank' has mass -1 kg", "a mass must be > 0"),
          _urdf_case(_inertial("-1"))),
    _case("urdf-zero-mass", M, "mass 0 with inertia", E.InertiaError,
          ("link 'right_shank' has mass 0 kg but inertia [1.0, 0.0, 0.0, 1.0, 0.0, 1.0]",
           "a body with inertia needs a mass > 0", "lenient_inertials"),
          _urdf_case(_inertial("0"))),
    _case("urdf-inertia-not-pd", M, "izz = -1", E.InertiaError,
          ("inertia of link 'right_shank' is not positive definite (principal moments "
           "[-1.0, 1.0, 1.0] kg m^2)", "each must be > 0"),
          _urdf_case(_inertial("1", izz="-1"))),
    _case("urdf-inertia-triangle", M, "moments 1, 1, 3", E.InertiaError,
          ("violates the triangle inequality (principal moments [1.0, 1.0, 3.0] kg m^2)",
           "each moment must be <= the sum of the other two"),
          _urdf_case(_inertial("1", izz="3"))),
    _case("urdf-nan-mass", M, "mass NaN", E.UrdfError,
          ("mass of link 'right_shank' must be finite, got 'nan'", "replace NaN/inf"),
          _urdf_case(_inertial("nan"))),
    _case("urdf-nan-inertia", M, "ixx NaN", E.InertiaError,
          ("inertia of link 'right_shank' is not finite: {'ixx': nan", "give numbers"),
          _urdf_case(_inertial("1", ixx="nan"))),
    _case("urdf-inf-length", M, "knee origin z = inf", E.UrdfError,
          ("origin xyz of joint 'right_knee' must be finite, got '0 0 inf'",
           "replace NaN/inf by a length"),
          _urdf_case(GOOD.replace('xyz="0 0 -0.42874999999999996"', 'xyz="0 0 inf"', 1))),
    _case("urdf-zero-axis", M, "axis 0 0 0", E.UrdfError,
          ("joint 'right_hip' has a zero axis", "give a unit vector"),
          _urdf_case(GOOD.replace('<axis xyz="1 0 0"/>', '<axis xyz="0 0 0"/>', 1))),
    _case("urdf-duplicate-link", M, "two links right_thigh", E.UrdfError,
          ("link 'right_thigh' is defined twice", "give each link a unique name"),
          _urdf_case(GOOD.replace('<link name="right_shank">', '<link name="right_thigh">', 1))),
    _case("urdf-dangling-joint", M, "parent link 'nowhere'", E.UrdfError,
          ("joint 'right_knee' has parent link 'nowhere'", "add the link or fix the name"),
          _urdf_case(GOOD.replace('<parent link="right_thigh"/>', '<parent link="nowhere"/>', 1))),
    _case("urdf-prismatic-mapped", M, "knee made prismatic", E.JointMapError,
          ("role 'right_knee' maps joint 'right_knee' of type JointModelPX",
           "only 1-DOF revolute joints can play a role"),
          _urdf_case(GOOD.replace('name="right_knee" type="revolute"',
                                  'name="right_knee" type="prismatic"'))),
    _case("urdf-continuous-mapped", M, "knee made continuous", E.JointMapError,
          ("joint 'right_knee' of type JointModelRUBX", "only 1-DOF revolute joints"),
          _urdf_case(GOOD.replace('name="right_knee" type="revolute"',
                                  'name="right_knee" type="continuous"'))),
    _case("xacro-undefined-macro", M, "call of an undefined macro", E.UrdfError,
          ("xacro expansion of '<tmp>/r.urdf.xacro' failed", "undefined_macro",
           "fix the macro or its arguments"),
          _urdf_case(_xacro("<xacro:undefined_macro/>"), "r.urdf.xacro")),
    _case("xacro-bad-expression", M, "${1/0}", E.UrdfError,
          ("division by zero when evaluating expression '1/0'", "fix the macro"),
          _urdf_case(_xacro('<xacro:property name="a" value="${1/0}"/><link name="${a}"/>'),
                     "r.urdf.xacro")),
    _case("xacro-missing-parameter", M, "macro called without its parameter", E.UrdfError,
          ("Undefined parameters [a]", "fix the macro or its arguments"),
          _urdf_case(_xacro('<xacro:macro name="m" params="a"><link name="${a}"/>'
                            "</xacro:macro><xacro:m/>"), "r.urdf.xacro")),
    _case("xacro-missing-include", M, "include of a missing file", E.UrdfError,
          ("No such file or directory", "missing.xacro"),
          _urdf_case(_xacro('<xacro:include filename="missing.xacro"/>'), "r.urdf.xacro")),
    _case("xacro-malformed-xml", M, "unclosed tag in a xacro", E.UrdfError,
          ("xacro expansion of", "unclosed token: line 1"),
          _urdf_case('<robot name="x" xmlns:xacro="http://www.ros.org/wiki/xacro"><link',
                     "r.urdf.xacro")),
    _case("xacro-python-escape", M, "${__import__('os')...}", E.UrdfError,
          ("Use of invalid name(s): __import__",),
          _urdf_case(_xacro("<link name=\"${__import__('os').getcwd()}\"/>"), "r.urdf.xacro")),
    # -- joint maps, robots ------------------------------------------------------------------
    _case("map-missing-joint", JM, "role names joint hip_r", E.JointMapError,
          ("names joints absent from", "right_hip='hip_r'", "joints available:"),
          _map_case('[roles]\nright_hip = { joint = "hip_r" }\n')),
    _case("map-joint-twice", JM, "one joint for two roles", E.JointMapError,
          ("joint 'right_hip' is mapped twice (roles 'right_hip' and 'left_hip')",
           "give each role its own joint"),
          _map_case('[roles]\nright_hip = "right_hip"\nleft_hip = "right_hip"\n')),
    _case("map-role-twice", JM, "[roles.right_hip] twice", E.JointMapError,
          ("is not valid TOML", "right_hip", "fix the syntax"),
          _map_case('[roles.right_hip]\njoint = "right_hip"\n[roles.right_hip]\njoint = "x"\n')),
    _case("map-unknown-role", JM, "role right_elbow", E.JointMapError,
          ("unknown role 'right_elbow'", "valid roles are"),
          _map_case('[roles]\nright_elbow = "right_hip"\n')),
    _case("map-bad-sign", JM, "sign = 2", E.JointMapError,
          ("role 'right_hip' has sign 2; use 1 or -1",),
          _map_case('[roles]\nright_hip = { joint = "right_hip", sign = 2 }\n')),
    _case("map-nan-offset", JM, "offset = nan", E.JointMapError,
          ("role 'right_hip' has offset nan", "give a finite angle in radians"),
          _map_case('[roles]\nright_hip = { joint = "right_hip", offset = nan }\n')),
    _case("map-unknown-key", JM, "colour = 'red'", E.JointMapError,
          ("unknown key(s) ['colour']", "valid keys are"),
          _map_case('colour = "red"\n[roles]\nright_hip = "right_hip"\n')),
    _case("map-no-roles", JM, "empty [roles]", E.JointMapError,
          ("needs a [roles] table naming at least one of",), _map_case("[roles]\n")),
    _case("map-missing-file", JM, "path that does not exist", E.JointMapError,
          ("joint map '<tmp>/none.toml' does not exist", "give a TOML file"),
          (lambda c: biped_pin.load_model(default_urdf_path(), joint_map=c.tmp / "none.toml"),
           lambda c: ["check", "--urdf", str(default_urdf_path()),
                      "--joint-map", str(c.tmp / "none.toml")])),
    _case("map-missing-foot", JM, "[feet] right = 'right_heel_pad'", E.JointMapError,
          ("foot frame 'right_heel_pad' (right) is not in", "name a link or frame of the URDF"),
          _map_case('[roles]\nright_hip = "right_hip"\n[feet]\nright = "right_heel_pad"\n')),
    _case("map-bad-armature", JM, "armature {right_knee = 'x'}", E.JointMapError,
          ("armature {'right_knee': 'x'} holds 'x'", "give a number >= 0 [kg m^2]"),
          lambda c: biped_pin.load_model(armature={"right_knee": "x"})),
    _case("robot-unknown", JM, "robot atlas", E.JointMapError,
          ("robot 'atlas' is not shipped; choose one of ['biped', 'bolt', 'human', 'talos']",),
          (lambda c: biped_pin.load_robot("atlas"), lambda c: _sim(c, "--robot", "atlas"))),
    # -- configuration -----------------------------------------------------------------------
    _case("config-unknown-table", CF, "[simulaton]", E.ConfigError,
          ("unknown table(s) ['simulaton']", "valid tables are"),
          _cfg_case("[simulaton]\ndt = 0.001\n")),
    _case("config-unknown-key", CF, "[simulation] dtt", E.ConfigError,
          ("[simulation]: unknown key(s) ['dtt']", "valid keys are"),
          _cfg_case("[simulation]\ndtt = 0.001\n")),
    _case("config-wrong-type", CF, "dt = 'fast'", E.ConfigError,
          ("[simulation] dt = 'fast' must be float/int",),
          _cfg_case("[simulation]\ndt = 'fast'\n")),
    _case("config-wrong-type-bool", CF, "saturate = 1", E.ConfigError,
          ("[simulation] saturate = 1 must be bool",), _cfg_case("[simulation]\nsaturate = 1\n")),
    _case("config-nan", CF, "dt = nan", E.ConfigError,
          ("[simulation] dt = nan must be finite",), _cfg_case("[simulation]\ndt = nan\n")),
    _case("config-inf-gain", CF, "kp = inf", E.ConfigError,
          ("[controller] kp = inf must be finite",), _cfg_case("[controller]\nkp = inf\n")),
    _case("config-huge-int", CF, "dt = 10**400", E.ConfigError,
          ("[simulation] dt is an integer of 401 digits, too large for a float",
           "give a finite number"), _cfg_case(f"[simulation]\ndt = {10**400}\n")),
    _case("config-dt-zero", CF, "--dt 0", E.ConfigError,
          ("[simulation] dt = 0.0 must be finite and > 0",),
          (_config({"simulation": {"dt": 0.0}}), lambda c: _sim(c, "--dt", "0"))),
    _case("config-dt-negative", CF, "--dt -0.001", E.ConfigError,
          ("[simulation] dt = -0.001 must be finite and > 0",),
          (_config({"simulation": {"dt": -0.001}}), lambda c: _sim(c, "--dt", "-0.001"))),
    _case("config-dt-unstable", CF, "--dt 0.01 (RK4 unstable)", E.StepSizeError,
          ("dt = 0.01 s is outside RK4's stability region", "use dt <= 0.0025 s",
           "(estimated torque error", "or an adaptive integrator (rk45, dop853)"),
          _cfg_case("[simulation]\ndt = 0.01\n[gait]\ncycles = 1\n", run=True)),
    _case("config-dt-too-small", CF, "--dt 1e-12", E.ConfigError,
          ("= 3.3e+12 steps, more than 1e+09", "raise dt or split the run"),
          _cfg_case("[simulation]\ndt = 1e-12\n[gait]\ncycles = 1\n", run=True)),
    _case("config-duration-zero", CF, "simulate(duration=0)", E.ConfigError,
          ("duration = 0.0 must be finite and > 0",),
          lambda c: simulate(_biped(), _biped().q_rest, PDGravity(100.0, 10.0), duration=0.0)),
    _case("config-record-every", CF, "record_every = 0", E.ConfigError,
          ("[simulation] record_every = 0 must be >= 1",),
          _cfg_case("[simulation]\nrecord_every = 0\n")),
    _case("config-gain-negative", CF, "--kp -3", E.ConfigError,
          ("[controller] kp = -3.0 must be > 0 (positive definite)",),
          (_config({"controller": {"kp": -3.0}}), lambda c: _sim(c, "--kp", "-3"))),
    _case("config-gain-not-pd", CF, "--kp 1,1,1,1,1,-1", E.ConfigError,
          ("gain kp must be positive definite; its smallest eigenvalue is -1",),
          (_bind([1.0, 1, 1, 1, 1, -1]), lambda c: _sim(c, "--kp", "1,1,1,1,1,-1"))),
    _case("config-gain-shape", CF, "--kp 1,2", E.ConfigError,
          ("gain kp has shape (2,); expected a scalar, (6,) or (6, 6) for joints",),
          (_bind([1.0, 2.0]), lambda c: _sim(c, "--kp", "1,2"))),
    _case("config-gain-asymmetric", CF, "upper-triangular Kp", E.ConfigError,
          ("gain kp must be symmetric, got [[1.0, 1.0",), _bind(np.triu(np.ones((6, 6))))),
    _case("config-gain-missing-role", CF, "kp = {right_hip = 1}", E.ConfigError,
          ("gain kp: unknown names [], missing joints ['left_hip'",
           "give one value per role of"), _bind({"right_hip": 1.0})),
    _case("config-unknown-controller", CF, "kind = 'lqr'", E.ConfigError,
          ("[controller] kind = 'lqr' is unknown; choose one of "
           "['pd-gravity', 'pd', 'computed-torque']",), _cfg_case("[controller]\nkind = 'lqr'\n")),
    _case("config-unknown-integrator", CF, "integrator = 'euler'", E.ConfigError,
          ("[simulation] integrator = 'euler' is unknown; choose one of "
           "['rk4', 'rk45', 'dop853']",),
          _cfg_case("[simulation]\nintegrator = 'euler'\n")),
    _case("config-unknown-kernel", CF, "kernel = 'gpu'", E.ConfigError,
          ("[simulation] kernel = 'gpu' is unknown; choose one of",),
          _cfg_case("[simulation]\nkernel = 'gpu'\n")),
    _case("config-robot-and-urdf", CF, "robot and urdf", E.ConfigError,
          ("give either robot or urdf/joint_map, not both",),
          _cfg_case("[model]\nrobot = 'bolt'\nurdf = 'x.urdf'\n")),
    _case("config-file-missing", CF, "--config none.toml", E.ConfigError,
          ("config file '<tmp>/none.toml' does not exist", "examples/run.toml"),
          (lambda c: load_config(c.tmp / "none.toml"),
           lambda c: _sim(c, "--config", str(c.tmp / "none.toml")))),
    _case("config-file-bad-toml", CF, "[simulation without ]", E.ConfigError,
          ("is not valid TOML", "fix the syntax"), _cfg_case("[simulation\ndt = 1\n")),
    _case("config-output-is-file", CF, "--out FILE", E.ConfigError,
          ("output path '<tmp>/file' is a file, not a folder; choose a folder",),
          (lambda c: _files.ensure_output_dir(c.write("file", "keep me")),
           lambda c: ["simulate", "--out", str(c.write("file", "keep me")), "--quiet"])),
    _case("config-output-unwritable", CF, "--out FILE/sub", E.ConfigError,
          ("cannot create output folder '<tmp>/file/sub': Not a directory",
           "choose another output folder"),
          (lambda c: _files.ensure_output_dir(c.write("file", "x") / "sub"),
           lambda c: ["simulate", "--out", str(c.write("file", "x") / "sub"), "--quiet"])),
    _case("config-gait-output-is-file", CF, "gait --out FILE", E.ConfigError,
          ("output path '<tmp>/file' is a file, not a folder",),
          (lambda c: gait_outputs.write_gait_outputs(c.write("file", "x"), model=_biped()),
           lambda c: ["gait", "--out", str(c.write("file", "x"))])),
    # -- CLI usage (argparse) ----------------------------------------------------------------
    _case("cli-bad-number", US, "--dt abc", SystemExit,
          ("argument --dt: invalid float value: 'abc'", "see 'biped-pin simulate --help'"),
          (None, lambda c: _sim(c, "--dt", "abc"))),
    _case("cli-unknown-controller", US, "--controller lqr", SystemExit,
          ("argument --controller: invalid choice: 'lqr'", "'pd-gravity'"),
          (None, lambda c: _sim(c, "--controller", "lqr"))),
    _case("cli-unknown-integrator", US, "--integrator euler", SystemExit,
          ("argument --integrator: invalid choice: 'euler'", "'rk4'"),
          (None, lambda c: _sim(c, "--integrator", "euler"))),
    _case("cli-unknown-command", US, "biped-pin simulat", SystemExit,
          ("argument command: invalid choice: 'simulat'", "see 'biped-pin --help'"),
          (None, lambda c: ["simulat"])),
    _case("cli-bad-gain-list", US, "--kp 1,x", SystemExit,
          ("argument --kp: '1,x' is not a number or a comma list",),
          (None, lambda c: _sim(c, "--kp", "1,x"))),
    # -- trajectories, gaits -----------------------------------------------------------------
    _case("traj-knots-decreasing", TR, "times 0, 1, 0.5", E.TrajectoryError,
          ("times must be strictly increasing: times[2] = 0.5 <= times[1] = 1.0",
           "sort them"), _spline([0, 1, 0.5], [0, 1, 2])),
    _case("traj-knots-duplicate", TR, "times 0, 1, 1", E.TrajectoryError,
          ("times[2] = 1.0 <= times[1] = 1.0", "drop duplicates"), _spline([0, 1, 1], [0, 1, 2])),
    _case("traj-shape-mismatch", TR, "3 times, 2 positions", E.TrajectoryError,
          ("positions has shape (2, 1); expected (3, n)",), _spline([0, 1, 2], [0, 1])),
    _case("traj-velocity-shape", TR, "2 velocities for 3 knots", E.TrajectoryError,
          ("velocities has shape (2, 1); expected (3, 1) (knots x joints)",),
          _spline([0, 1, 2], [0, 1, 2], velocities=[0, 1])),
    _case("traj-nan-knot", TR, "position NaN", E.TrajectoryError,
          ("positions[1, 0] = nan is not finite", "give finite values"),
          _spline([0, 1, 2], [0, float("nan"), 2])),
    _case("traj-not-numeric", TR, "times 'a', 'b'", E.TrajectoryError,
          ("times = ['a', 'b'] is not an array of real numbers", "give numbers"),
          _spline(["a", "b"], [0, 1])),
    _case("traj-one-knot", TR, "one knot", E.TrajectoryError,
          ("times has shape (1,); give at least 2 knot times",), _spline([0.0], [1.0])),
    _case("traj-periodic-open", TR, "periodic, ends differ", E.TrajectoryError,
          ("periodic spline: positions[-1, 0] = 2.0 != positions[0, 0] = 0.0",
           "close the loop first"), _spline([0, 1, 2], [0, 1, 2], periodic=True)),
    _case("traj-overflow", TR, "knots 0, 1e-300, 1e300", E.TrajectoryError,
          ("knot times from 0.0 to 1e+300 s with gaps down to 1e-300 s overflow",
           "rescale time"), _spline([0, 1e-300, 1e300], [0, 1, 2])),
    _case("traj-segment-times", TR, "segment t1 < t0", E.TrajectoryError,
          ("segment times t0=1.0, t1=0.0 [s]: need finite t1 > t0",),
          lambda c: trajectory.QuinticSegment(1, 0, 0, 0, 0, 1, 0, 0)),
    _case("traj-concatenate-gap", TR, "pieces 0..1 and 2..3", E.TrajectoryError,
          ("piece 1 starts at t = 2.0 s", "piece 0 ends at 1.0 s", "shift the pieces to abut"),
          lambda c: trajectory.concatenate([
              trajectory.QuinticSegment(0, 1, 0, 0, 0, 1, 0, 0),
              trajectory.QuinticSegment(2, 3, 1, 0, 0, 0, 0, 0)])),
    _case("gait-period-zero", TR, "gait --period 0", E.TrajectoryError,
          ("period=0.0: give a finite value > 0 [s]",),
          (_gait(period=0.0), lambda c: ["gait", "--period", "0", "--out", str(c.tmp)])),
    _case("gait-period-negative", TR, "gait --period -1.1", E.TrajectoryError,
          ("period=-1.1: give a finite value > 0 [s]",),
          (_gait(period=-1.1), lambda c: ["gait", "--period", "-1.1", "--out", str(c.tmp)])),
    _case("gait-period-huge", TR, "gait --period 1e300", E.TrajectoryError,
          ("period=1e+300: give a value in [0.001, 10000] s",),
          (_gait(period=1e300), lambda c: ["gait", "--period", "1e300", "--out", str(c.tmp)])),
    _case("gait-unknown-source", TR, "--source moon", E.TrajectoryError,
          ("unknown gait source 'moon'; valid names: ['opensim', 'schwartz2008', 'winter2009']",),
          (_gait(source="moon"), lambda c: _sim(c, "--source", "moon"))),
    _case("gait-bad-waypoints", TR, "waypoints = ['a']", E.TrajectoryError,
          ("waypoints ['a']", "flat list of cycle percentages"),
          _cfg_case("[gait]\nwaypoints = ['a']\n", run=True)),
    _case("gait-too-many-cycles", TR, "--cycles 20000", E.TrajectoryError,
          ("cycles=20000: give an integer in [1, 10000] (split longer runs)",),
          (_gait(cycles=20000), lambda c: _sim(c, "--cycles", "20000"))),
    _case("gait-phase-shift", TR, "phase_shift = 'x'", E.TrajectoryError,
          ("phase_shift='x': give a fraction in [0, 1)",), _gait(phase_shift="x")),
    # -- results files -----------------------------------------------------------------------
    _case("results-missing", RS, "path that does not exist", E.ResultsFileError,
          ("'<tmp>/none.npz' does not exist",),
          _results_case(lambda c: c.tmp / "none.npz"), cli_needs="biped_pin.viz.commands"),
    _case("results-truncated", RS, "first half of a results file", E.ResultsFileError,
          ("is not a readable biped_pin results file (corrupt or truncated",
           "re-run the simulation"),
          _results_case(lambda c: c.write("t.npz", c.good.read_bytes()[:2000])),
          cli_needs="biped_pin.viz.commands"),
    _case("results-bit-flip", RS, "8 bytes inverted mid-file", E.ResultsFileError,
          ("'<tmp>/flipped.npz' is not a readable biped_pin results file", "re-run the simulation"),
          _results_case(_flipped), cli_needs="biped_pin.viz.commands"),
    _case("results-not-npz", RS, "a text file named .npz", E.ResultsFileError,
          ("holds pickled Python objects (or is no npz file at all)", "never unpickles"),
          _results_case(lambda c: c.write("text.npz", "just text\n")),
          cli_needs="biped_pin.viz.commands"),
    _case("results-object-array", RS, "an object array (pickle)", E.ResultsFileError,
          ("holds pickled Python objects", "never unpickles (allow_pickle=False)"),
          _results_case(lambda c: _npz_variant(c, "obj.npz",
                                               info=np.array([{"a": 1}], dtype=object))),
          cli_needs="biped_pin.viz.commands"),
    _case("results-wrong-format", RS, "format 'other/1'", E.ResultsFileError,
          ("has format 'other/1', expected 'biped_pin.result/1'",),
          _results_case(lambda c: _npz_variant(c, "f.npz", format=np.array("other/1"))),
          cli_needs="biped_pin.viz.commands"),
    _case("results-missing-array", RS, "no array q", E.ResultsFileError,
          ("'q is not a file in the archive'", "re-run the simulation"),
          _results_case(lambda c: _npz_variant(c, "noq.npz", q=None)),
          cli_needs="biped_pin.viz.commands"),
    _case("results-bad-array", RS, "q holds text", E.ResultsFileError,
          ("array 'q' has shape (3,) and dtype <U1; expected (N, 6) floats",),
          _results_case(lambda c: _npz_variant(c, "qs.npz", q=np.array(["a", "b", "c"]))),
          cli_needs="biped_pin.viz.commands"),
    _case("results-other-model", RS, "fingerprint of another model", E.ResultsFileError,
          ("fingerprint 0123456789abcdef", "the model it was made with"),
          _results_case(_tampered, expect_fingerprint=lambda: _biped().fingerprint),
          cli_needs="biped_pin.viz.commands"),
    _case("animate-missing", RS, "animate missing.npz", E.ResultsFileError,
          ("results file or folder '<tmp>/missing.npz' does not exist",),
          (lambda c: _module("biped_pin.viz.results").find_results_file(c.tmp / "missing.npz"),
           lambda c: ["animate", str(c.tmp / "missing.npz"), "-o", str(c.tmp / "x.html")]),
          needs="biped_pin.viz.commands"),
    # -- sweeps ------------------------------------------------------------------------------
    _case("sweep-spec-missing", SW, "spec that does not exist", E.SweepError,
          ("sweep spec '<tmp>/none.toml' does not exist",),
          (lambda c: _module("biped_pin.batch").load_spec(c.tmp / "none.toml"),
           lambda c: ["sweep", str(c.tmp / "none.toml"), "--out", str(c.tmp / "s")]),
          needs="biped_pin.batch"),
    _case("sweep-not-toml", SW, "spec with a syntax error", E.SweepError,
          ("sweep spec", "spec.toml' is not valid TOML", "fix the syntax"),
          _sweep_case("'controller.kp' = [900.0"),
          needs="biped_pin.batch"),
    _case("sweep-unknown-axis", SW, "axis controller.kpp", E.SweepError,
          ("unknown axis 'controller.kpp'", "keys of [controller] are"),
          _sweep_case("'controller.kpp' = [900.0]"), needs="biped_pin.batch"),
    _case("sweep-unknown-table", SW, "axis solver.dt", E.SweepError,
          ("unknown axis 'solver.dt'", "use <table>.<key>"),
          _sweep_case("'solver.dt' = [0.001]"), needs="biped_pin.batch"),
    _case("sweep-empty-axis", SW, "axis with no value", E.SweepError,
          ("axis 'controller.kp' is empty; give at least one value",),
          _sweep_case("'controller.kp' = []"), needs="biped_pin.batch"),
    _case("sweep-bad-value", SW, "axis value kp = -1", E.SweepError,
          ("axis 'controller.kp'", "[controller] kp = -1.0 must be > 0"),
          _sweep_case("'controller.kp' = [900.0, -1.0]"), needs="biped_pin.batch"),
    _case("sweep-bad-mode", SW, "mode = 'sobol'", E.SweepError,
          ("[sweep] mode = 'sobol' is unknown; choose one of",),
          _sweep_case("'controller.kp' = [900.0]", "mode = 'sobol'\n"), needs="biped_pin.batch"),
    _case("sweep-exists", SW, "same --out again, no --resume", E.SweepError,
          ("already holds sweep 'corpus'", "pass --resume (resume=True) to continue it"),
          _rerun_case("'controller.kp' = [900.0]", resume=False), needs="biped_pin.batch"),
    _case("sweep-resume-other-spec", SW, "--resume with another spec", E.SweepError,
          ("cannot resume", "differs in: axes", "use the original spec or another --out"),
          _rerun_case("'controller.kp' = [901.0]", resume=True), needs="biped_pin.batch"),
    _case("sweep-unreachable-scheduler", SW, "--scheduler at a port nobody listens on",
          E.SweepError,
          ("cannot reach the Dask scheduler at 'tcp://127.0.0.1:<port>' within 1 s",
           "check the address"), _unreachable(), needs="biped_pin.batch"),
)
# fmt: on

API_CASES = [c for c in CASES if c.api is not None]
CLI_CASES = [c for c in CASES if c.cli is not None]


# -- running the corpus ---------------------------------------------------------------------


def _free_port() -> int:
    with socket.socket() as s:  # bound then closed: nobody listens on it
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture(scope="module")
def good_npz(tmp_path_factory: pytest.TempPathFactory) -> Path:
    bm = _biped()
    result = simulate(bm, bm.q_rest, PDGravity(100.0, 10.0), duration=0.01, kernel="pinocchio")
    return result.to_npz(tmp_path_factory.mktemp("good") / "results.npz")


@pytest.fixture
def ctx(tmp_path: Path, good_npz: Path) -> Ctx:
    return Ctx(tmp_path, _free_port(), good_npz)


def _skip_unless(module: str | None) -> None:
    if module is not None and importlib.util.find_spec(module) is None:
        pytest.skip(f"{module} is not built yet")


def _run_cli(argv: list[str]) -> int:
    try:
        return main(argv)
    except SystemExit as exc:  # argparse usage errors
        return int(exc.code or 0)


def test_corpus_is_large_grouped_and_unique() -> None:
    ids = [c.id for c in CASES]
    assert len(ids) == len(set(ids)) >= 40
    assert all(re.fullmatch(r"[a-z0-9]+(-[a-z0-9]+)+", i) for i in ids)
    for case in CASES:
        assert case.fragments and (case.api or case.cli), case.id
        assert issubclass(case.error, errors.BipedError) or case.group == US, case.id


@pytest.mark.parametrize("case", API_CASES, ids=[c.id for c in API_CASES])
def test_api_raises_the_class_and_message(case: Case, ctx: Ctx) -> None:
    _skip_unless(case.needs)
    assert case.api is not None
    with pytest.raises(errors.BipedError) as info:
        case.api(ctx)
    assert type(info.value) is case.error, f"{type(info.value).__name__}: {info.value}"
    message = str(info.value)
    for fragment in case.fragments:
        assert ctx.sub(fragment) in message, message


@pytest.mark.parametrize("case", CLI_CASES, ids=[c.id for c in CLI_CASES])
def test_cli_prints_one_line_and_exits_2(
    case: Case, ctx: Ctx, capfd: pytest.CaptureFixture[str]
) -> None:
    _skip_unless(case.needs or case.cli_needs)
    assert case.cli is not None
    argv = case.cli(ctx)
    capfd.readouterr()
    code = _run_cli(argv)
    _, err = capfd.readouterr()  # file-descriptor level: C++ messages are caught too
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1, lines
    assert "Traceback" not in err
    prefix = f"biped-pin {argv[0]}: error: " if case.group != US else ""
    assert lines[0].startswith(prefix or "biped-pin"), lines[0]
    for fragment in case.cli_fragments or case.fragments:
        assert ctx.sub(fragment) in lines[0], lines[0]


def test_output_file_survives_a_refused_run(ctx: Ctx, capfd: pytest.CaptureFixture[str]) -> None:
    target = ctx.write("file", "keep me")
    assert _run_cli(["simulate", "--out", str(target), "--quiet"]) == 2
    capfd.readouterr()
    assert target.read_text() == "keep me"


# -- through a real process ----------------------------------------------------------------


def _subprocess(*argv: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "biped_pin.cli", *argv],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )


def test_subprocess_bad_model_is_one_line_and_debug_adds_the_traceback(ctx: Ctx) -> None:
    urdf = ctx.write(
        "robot.urdf", GOOD.replace('<link name="right_shank">', '<link name="right_thigh">', 1)
    )
    argv = ["simulate", "--urdf", str(urdf), "--out", str(ctx.tmp / "o"), "--quiet"]
    plain = _subprocess(*argv)
    assert plain.returncode == 2 and plain.stdout == ""
    assert plain.stderr.splitlines() == [
        f"biped-pin simulate: error: {urdf}: link 'right_thigh' is defined twice; give each "
        "link a unique name"
    ]
    debug = _subprocess("--debug", *argv)
    assert debug.returncode == 1
    assert "Traceback (most recent call last)" in debug.stderr
    assert debug.stderr.strip().splitlines()[-1] == (
        f"biped_pin.errors.UrdfError: {urdf}: link 'right_thigh' is defined twice; give each "
        "link a unique name"
    )


def test_subprocess_usage_error_is_one_line(ctx: Ctx) -> None:
    proc = _subprocess("simulate", "--integrator", "euler")
    assert proc.returncode == 2
    assert proc.stderr.splitlines() == [
        "biped-pin simulate: error: argument --integrator: invalid choice: 'euler' (choose from "
        "'rk4', 'rk45', 'dop853'); see 'biped-pin simulate --help'"
    ]


def test_subprocess_xacro_error_folds_into_one_line(ctx: Ctx) -> None:
    xacro = ctx.write(
        "r.urdf.xacro", _xacro('<xacro:property name="a" value="${1/0}"/><link name="${a}"/>')
    )
    proc = _subprocess("check", "--urdf", str(xacro))
    assert proc.returncode == 2
    (line,) = proc.stderr.splitlines()
    assert line.startswith(f"biped-pin check: error: xacro expansion of '{xacro}' failed: ")
    assert "division by zero when evaluating expression '1/0'" in line


# -- security ------------------------------------------------------------------------------


class _Payload:
    """Unpickling this touches a marker file: proof that something was unpickled."""

    def __init__(self, marker: Path) -> None:
        self.marker = marker

    def __reduce__(self) -> tuple[Any, tuple[Any, ...]]:
        return (Path.touch, (self.marker,))


def _booby_trapped(c: Ctx, marker: Path) -> Path:
    trap = np.array([_Payload(marker)], dtype=object)
    return _npz_variant(c, "trap.npz", format=trap, info=trap, q=trap)


def test_results_are_loaded_without_ever_unpickling(
    ctx: Ctx, capfd: pytest.CaptureFixture[str]
) -> None:
    marker = ctx.tmp / "unpickled"
    path = _booby_trapped(ctx, marker)
    with np.load(path, allow_pickle=True) as npz:  # the trap works when pickles are allowed
        npz["info"]
    assert marker.exists()
    marker.unlink()
    with pytest.raises(errors.ResultsFileError, match="never unpickles"):
        SimulationResult.from_npz(path)
    if importlib.util.find_spec("biped_pin.viz.commands") is not None:
        assert _run_cli(["animate", str(path), "-o", str(ctx.tmp / "a.html")]) == 2
        assert _run_cli(["report", str(path), "-o", str(ctx.tmp / "r.html")]) == 2
        assert "never unpickles" in capfd.readouterr().err
    assert not marker.exists()


_FORBIDDEN = ("shell=True", "os.system(", "os.popen(", "pickle.load", "allow_pickle=True")


def _sources() -> list[Path]:
    return sorted((ROOT / "src" / "biped_pin").rglob("*.py"))


def test_no_shell_no_pickle_in_the_package() -> None:
    import ast

    for path in _sources():
        text = path.read_text()
        for needle in _FORBIDDEN:
            assert needle not in text, f"{path.relative_to(ROOT)} holds {needle!r}"
        for node in ast.walk(ast.parse(text)):
            if not isinstance(node, ast.Call):
                continue
            name = ast.unparse(node.func)
            if name in ("eval", "exec") or name.startswith(("pickle.", "marshal.", "shelve.")):
                raise AssertionError(f"{path.relative_to(ROOT)}:{node.lineno} calls {name}")
            if name.startswith("subprocess.") or name.endswith("Popen"):
                assert node.args and isinstance(node.args[0], ast.List | ast.Name), (
                    f"{path.relative_to(ROOT)}:{node.lineno}: {name} needs an argument list"
                )
                shell = [k for k in node.keywords if k.arg == "shell"]
                assert not shell, f"{path.relative_to(ROOT)}:{node.lineno}: shell= given"
    assert len(_sources()) > 20


def test_every_np_load_refuses_pickles() -> None:
    import ast

    loads = 0
    for path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call) and ast.unparse(node.func) in ("np.load", "numpy.load"):
                loads += 1
                flag = [k.value for k in node.keywords if k.arg == "allow_pickle"]
                assert len(flag) == 1 and isinstance(flag[0], ast.Constant), path
                assert flag[0].value is False, f"{path.relative_to(ROOT)}:{node.lineno}"
    assert loads >= 1


# -- the report ----------------------------------------------------------------------------

_ROW = re.compile(r"^\| `(?P<id>[a-z0-9-]+)` \| .+? \| `(?P<error>\w+)` \| .+ \|$")


def render_corpus_table() -> str:
    """The corpus as the Markdown of docs/robustness.md (``python tests/test_robustness.py``)."""
    lines: list[str] = []
    for group in dict.fromkeys(c.group for c in CASES):
        lines += [
            f"### {group}",
            "",
            "| case | provoked by | exception | the message holds | paths |",
            "|---|---|---|---|---|",
        ]
        for c in (c for c in CASES if c.group == group):
            via = "API + CLI" if c.api and c.cli else ("CLI" if c.cli else "API")
            message = " … ".join(f"`{f}`" for f in c.fragments).replace("|", "\\|")
            how = c.how.replace("|", "\\|")
            lines.append(f"| `{c.id}` | {how} | `{c.error.__name__}` | {message} | {via} |")
        lines.append("")
    return "\n".join(lines)


def _doc_rows() -> dict[str, tuple[str, str]]:
    rows: dict[str, tuple[str, str]] = {}
    group = ""
    for line in (ROOT / "docs" / "robustness.md").read_text().splitlines():
        if line.startswith("## Round two"):  # tests/test_robustness2.py's corpus
            break
        if line.startswith("### "):
            group = line[4:].strip()
        m = _ROW.match(line)
        if m:
            assert m["id"] not in rows, f"{m['id']} twice in docs/robustness.md"
            rows[m["id"]] = (group, m["error"])
    return rows


def test_doc_lists_every_case() -> None:
    text = (ROOT / "docs" / "robustness.md").read_text()
    assert f"## The corpus ({len(CASES)} cases)" in text
    doc = _doc_rows()
    corpus = {c.id: (c.group, c.error.__name__) for c in CASES}
    missing = sorted(set(corpus) - set(doc))
    assert not missing, "add to docs/robustness.md:\n" + render_corpus_table()
    assert not set(doc) - set(corpus), f"not in the corpus: {sorted(set(doc) - set(corpus))}"
    wrong = {i: (doc[i], corpus[i]) for i in corpus if doc[i] != corpus[i]}
    assert not wrong, wrong


def test_doc_says_a_xacro_file_is_code() -> None:
    text = " ".join((ROOT / "docs" / "robustness.md").read_text().split())
    assert "a xacro file is code" in text.lower()
    assert "allow_pickle=False" in text
    assert "xacro file is code" in " ".join(urdf_check.__doc__.split())


if __name__ == "__main__":
    print(render_corpus_table())
