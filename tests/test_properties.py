"""Property tests: any input that is not valid raises a BipedError subclass and nothing else;
valid inputs never crash and give what they promise.

In CI (``CI=true``) Hypothesis runs derandomized (the examples are the same on every run; the
profiles are in conftest.py), locally it explores at random; ``max_examples`` is bounded (300,
or 80 for the slower properties); the file runs in well under 30 s.
A ``RuntimeWarning`` (a silent overflow) or an unclosed file counts as a crash too.
"""

from __future__ import annotations

import dataclasses
import io
import json
import math
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

import biped_pin
from biped_pin import dynamics
from biped_pin.config import RunConfig
from biped_pin.control.laws import as_gain_matrix
from biped_pin.dynamics import paper
from biped_pin.errors import (
    BipedError,
    ConfigError,
    JointMapError,
    ResultsFileError,
    TrajectoryError,
)
from biped_pin.gait.normative import gait_reference
from biped_pin.gait.spline import QuinticSpline
from biped_pin.model.joint_map import ROLES, JointMap
from biped_pin.model.loader import default_urdf_path
from biped_pin.model.urdf_check import check_urdf
from biped_pin.sim.result import SimulationResult

# Any RuntimeWarning (numpy overflow, invalid value) or unclosed file is a failure here.
pytestmark = [
    pytest.mark.filterwarnings("error::RuntimeWarning"),
    pytest.mark.filterwarnings("error::ResourceWarning"),
]

FAST = settings(deadline=None, max_examples=300)
SLOW = settings(
    deadline=None,
    max_examples=80,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)

_MODEL: list[biped_pin.BipedModel] = []


def _biped() -> biped_pin.BipedModel:
    """The shipped model, loaded once (not a fixture: Hypothesis would print its repr)."""
    if not _MODEL:
        _MODEL.append(biped_pin.load_model())
    return _MODEL[0]


# -- values: anything a TOML file, a dict or a careless caller can hold ------------------

finite = st.floats(-1e6, 1e6, allow_nan=False)
weird_floats = st.sampled_from([math.nan, math.inf, -math.inf, 0.0, -0.0, 1e-320, 1e308, -1e308])
scalars = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    weird_floats,
    st.integers(-(10**20), 10**20),
    st.sampled_from([10**400, -(10**400), True, False, None]),
    st.text(max_size=8),
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=8,
)

SECTIONS = {
    "model": ("robot", "urdf", "joint_map", "armature"),
    "gait": ("source", "period", "cycles", "waypoints", "phase_shift", "transition_time"),
    "controller": ("kind", "kp", "kv"),
    "simulation": (
        "dt", "integrator", "control", "control_period", "saturate", "record_every", "rtol",
        "atol", "kernel",
    ),
}  # fmt: skip


@st.composite
def any_config(draw: st.DrawFn) -> dict[str, Any]:
    """A run table: known or unknown sections and keys, any values."""
    data: dict[str, Any] = {}
    for section in draw(st.lists(st.sampled_from([*SECTIONS, "solver"]), unique=True, max_size=4)):
        keys = SECTIONS.get(section, ("x",))
        chosen = draw(st.lists(st.sampled_from([*keys, "bogus"]), unique=True, max_size=4))
        data[section] = {k: draw(values) for k in chosen}
    if draw(st.booleans()):
        data[draw(st.sampled_from(["gait", "model"]))] = draw(values)  # a section not a table
    return data


@st.composite
def valid_config(draw: st.DrawFn) -> dict[str, Any]:
    pos = st.floats(1e-4, 1e2)
    gait = {
        "source": draw(st.sampled_from(["opensim", "schwartz2008", "winter2009"])),
        "period": draw(st.floats(0.2, 5.0)),
        "cycles": draw(st.integers(1, 20)),
        "waypoints": draw(st.sampled_from([2.0, 4, 10, 20, "events", [0, 20, 40, 60]])),
        "phase_shift": draw(st.floats(0.0, 0.99)),
        "transition_time": draw(st.floats(0.05, 3.0)),
    }
    # a valid run records at least two samples and at most a million (check_run_size)
    duration = 2.0 * gait["transition_time"] + gait["cycles"] * gait["period"]
    dt = draw(st.floats(max(1e-5, duration / 1e6), 1e-2))
    steps = max(1, math.floor(duration / dt))
    return {
        "gait": gait,
        "controller": {
            "kind": draw(st.sampled_from(["pd-gravity", "pd", "computed-torque"])),
            "kp": draw(st.one_of(pos, st.lists(pos, min_size=6, max_size=6))),
            "kv": draw(pos),
        },
        "simulation": {
            "dt": dt,
            "integrator": draw(st.sampled_from(["rk4", "rk45", "dop853"])),
            "record_every": draw(st.integers(1, min(100, steps))),
            "saturate": draw(st.booleans()),
        },
    }


@st.composite
def mutated_config(draw: st.DrawFn) -> dict[str, Any]:
    """A valid run table with one or two keys given odd values."""
    data = draw(valid_config())
    for _ in range(draw(st.integers(1, 2))):
        section = draw(st.sampled_from(sorted(SECTIONS)))
        data.setdefault(section, {})[draw(st.sampled_from(SECTIONS[section]))] = draw(values)
    return data


@FAST
@given(data=st.one_of(any_config(), mutated_config()))
def test_any_config_table_is_a_config_or_a_config_error(data: dict[str, Any]) -> None:
    try:
        config = RunConfig.from_dict(data)
    except ConfigError as exc:
        event("ConfigError")
        assert str(exc)
        return
    event("valid")
    assert RunConfig.from_dict(config.to_dict()) == config


@FAST
@given(data=valid_config())
def test_valid_config_tables_load_and_round_trip(data: dict[str, Any]) -> None:
    config = RunConfig.from_dict(data)
    again = RunConfig.from_dict(json.loads(json.dumps(config.to_dict())))
    assert again == config and again.digest() == config.digest()


@SLOW
@given(data=valid_config())
def test_valid_configs_prepare_a_run(data: dict[str, Any]) -> None:
    biped = _biped()
    from biped_pin.run import prepare

    run = prepare(RunConfig.from_dict(data), biped)
    q, v, a = run.reference(np.linspace(0.0, run.reference.duration, 7))
    assert q.shape == (7, 6) and np.all(np.isfinite(q) & np.isfinite(v) & np.isfinite(a))
    run.controller.bind(biped)


@SLOW
@given(gait=st.fixed_dictionaries({}, optional={
    "source": st.one_of(st.sampled_from(["opensim", "winter2009"]), values),
    "period": st.one_of(st.floats(0.3, 3.0), values),
    "cycles": st.one_of(st.integers(1, 5), values),
    "waypoints": st.one_of(st.sampled_from([4.0, "events", [0, 30, 60]]), values),
    "phase_shift": st.one_of(st.floats(0.0, 0.9), values),
    "transition_time": st.one_of(st.floats(0.1, 2.0), values),
    "t0": st.one_of(finite, values),
}))  # fmt: skip
def test_gait_reference_arguments(gait: dict[str, Any]) -> None:
    biped = _biped()
    try:
        ref = gait_reference(biped, **gait)
    except BipedError as exc:
        event(type(exc).__name__)
        assert isinstance(exc, TrajectoryError | JointMapError), exc
        return
    event("valid")
    q = ref(np.linspace(ref.t0, ref.t_end, 11))[0]
    assert np.all(np.isfinite(q))


# -- trajectories ------------------------------------------------------------------------


@st.composite
def knots(draw: st.DrawFn) -> tuple[np.ndarray, np.ndarray]:
    """Strictly increasing knot times (gaps 1e-3..10 s) and finite positions (K, n)."""
    k, n = draw(st.integers(2, 8)), draw(st.integers(1, 3))
    gaps = draw(st.lists(st.floats(1e-3, 10.0), min_size=k - 1, max_size=k - 1))
    t0 = draw(st.floats(-100.0, 100.0))
    times = t0 + np.concatenate([[0.0], np.cumsum(gaps)])
    pos = draw(st.lists(st.lists(st.floats(-1e3, 1e3), min_size=n, max_size=n), min_size=k,
                        max_size=k))  # fmt: skip
    return times, np.array(pos)


@FAST
@given(knots=knots(), mode=st.sampled_from(["smooth", "matlab"]), periodic=st.booleans())
def test_valid_knots_give_a_spline_through_them(
    knots: tuple[np.ndarray, np.ndarray], mode: str, periodic: bool
) -> None:
    times, pos = knots
    if periodic:
        pos[-1] = pos[0]
    spline = QuinticSpline(times, pos, periodic=periodic, mode=mode)
    q, v, a = spline(times)
    scale = 1.0 + np.abs(pos).max()
    np.testing.assert_allclose(q, pos, atol=1e-11 * scale)
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(a))
    if mode == "matlab":  # MATLAB's default: the curve stops at every knot
        np.testing.assert_allclose(v, 0.0, atol=1e-6 * scale / np.diff(times).min())


@st.composite
def mutated_knots(draw: st.DrawFn) -> tuple[Any, Any, Any]:
    """Valid knots with one defect: a repeated or swapped time, an odd value, a lost row..."""
    times, pos = draw(knots())
    t, p = times.tolist(), pos.tolist()
    vel: Any = None
    kind = draw(st.sampled_from(["dup", "swap", "time", "pos", "drop", "vel", "scale", "none"]))
    i = draw(st.integers(0, len(t) - 1))
    if kind == "dup":
        t[i] = t[i - 1]
    elif kind == "swap":
        t[i], t[i - 1] = t[i - 1], t[i]
    elif kind == "time":
        t[i] = draw(st.one_of(weird_floats, values))
    elif kind == "pos":
        p[i][0] = draw(st.one_of(weird_floats, values))
    elif kind == "drop":
        del p[i]
    elif kind == "vel":
        vel = draw(st.one_of(st.lists(st.one_of(finite, weird_floats), max_size=9), values))
    elif kind == "scale":
        t = (np.array(t) * draw(st.sampled_from([1e-300, 1e-200, 1e200, 1e300]))).tolist()
    return t, p, vel


@FAST
@given(knots=mutated_knots(), periodic=st.booleans(), mode=st.sampled_from(["smooth", "matlab"]))
def test_defective_knots_are_a_spline_or_a_trajectory_error(
    knots: tuple[Any, Any, Any], periodic: bool, mode: str
) -> None:
    times, positions, velocities = knots
    try:
        spline = QuinticSpline(times, positions, velocities, periodic=periodic, mode=mode)
    except TrajectoryError as exc:
        event("TrajectoryError")
        assert str(exc)
        return
    event("valid")
    q = spline(np.linspace(spline.t0, spline.t_end, 5))[0]
    assert np.all(np.isfinite(q))


@FAST
@given(
    times=st.one_of(st.lists(st.one_of(finite, weird_floats), max_size=6), values),
    positions=st.one_of(st.lists(st.one_of(finite, weird_floats), max_size=6), values),
    velocities=st.one_of(st.none(), st.lists(st.one_of(finite, weird_floats), max_size=6)),
    periodic=st.booleans(),
    mode=st.sampled_from(["smooth", "matlab", "other"]),
)
def test_any_knots_are_a_spline_or_a_trajectory_error(
    times: Any, positions: Any, velocities: Any, periodic: bool, mode: str
) -> None:
    try:
        spline = QuinticSpline(times, positions, velocities, periodic=periodic, mode=mode)
    except TrajectoryError as exc:
        event("TrajectoryError")
        assert str(exc)
        return
    event("valid")
    q = spline(np.linspace(spline.t0, spline.t_end, 5))[0]
    assert np.all(np.isfinite(q))


# -- physical parameters -----------------------------------------------------------------

LEG_FIELDS = ("l1", "l2", "l3", "lc1", "lc2", "lc3", "m1", "m2", "m3", "I1", "I2", "I3")
plausible = st.floats(1e-3, 1e2)

SHANK = dict(l1=0.43, l2=0.43, l3=0.27, lc1=0.19, lc2=0.19, lc3=0.13)
LEG = {**SHANK, "m1": 7.5, "m2": 3.5, "m3": 1.1, "I1": 0.14, "I2": 0.06, "I3": 0.005}


@FAST
@given(
    params=st.fixed_dictionaries({f: plausible for f in LEG_FIELDS}),
    odd=st.dictionaries(st.sampled_from([*LEG_FIELDS, "g"]), scalars, max_size=2),
    theta=st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
)
def test_leg_params_are_valid_with_an_spd_mass_matrix_or_a_config_error(
    params: dict[str, Any], odd: dict[str, Any], theta: list[float]
) -> None:
    for i in (1, 2, 3):  # plausible COMs lie on their link
        params[f"lc{i}"] = min(params[f"lc{i}"], params[f"l{i}"])
    try:
        leg = paper.LegParams(**{**params, **odd})
    except ConfigError as exc:
        event("ConfigError")
        assert str(exc)
        return
    event("valid")
    M = paper.mass_matrix(leg, np.array(theta))
    eig = np.linalg.eigvalsh(M)
    assert np.all(np.isfinite(M)) and np.array_equal(M, M.T)
    assert eig[0] > -1e-12 * eig[-1]  # positive definite up to rounding (inertias 1e-3..1e22)


def test_leg_params_with_a_huge_integer_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="I3"):
        paper.LegParams(**{**LEG, "I3": 10**400})


def test_leg_params_with_a_huge_length_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match="l1"):
        paper.mass_matrix(paper.LegParams(**{**LEG, "l1": 1e200, "lc1": 0.2}), np.zeros(3))


def _robot(mass: str, inertia: dict[str, str]) -> str:
    attrs = " ".join(f'{k}="{v}"' for k, v in inertia.items())
    return (
        '<robot name="r"><link name="base"/><link name="a"><inertial>'
        f'<mass value="{mass}"/><inertia {attrs}/></inertial></link>'
        '<joint name="j" type="revolute"><parent link="base"/><child link="a"/>'
        '<axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="10" velocity="10"/></joint>'
        "</robot>"
    )


numbers_as_text = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["", "abc", "1e999", "-0", "0x10", "1,5", " 2 "]),
)


@FAST
@given(
    mass=numbers_as_text,
    inertia=st.dictionaries(
        st.sampled_from(["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]), numbers_as_text, max_size=6
    ),
)
def test_any_inertial_is_accepted_or_named(mass: str, inertia: dict[str, str]) -> None:
    try:
        links = check_urdf(_robot(mass, inertia))
    except BipedError as exc:
        event(type(exc).__name__)
        assert "'a'" in str(exc), exc
        return
    event("valid")
    inertial = links["a"]
    assert inertial is None or inertial.mass > 0.0


@FAST
@given(
    mass=st.floats(1e-3, 1e3),
    moments=st.tuples(st.floats(1e-3, 10.0), st.floats(1e-3, 10.0), st.floats(0.0, 1.0)),
    angles=st.tuples(*[st.floats(-math.pi, math.pi)] * 3),
)
def test_physical_inertias_are_always_accepted(
    mass: float, moments: tuple[float, float, float], angles: tuple[float, float, float]
) -> None:
    a, b, u = moments
    c = abs(a - b) + u * (a + b - abs(a - b))  # |a - b| <= c <= a + b: a rigid body
    from scipy.spatial.transform import Rotation

    R = Rotation.from_euler("xyz", angles).as_matrix()
    inertia = R @ np.diag([a, b, c]) @ R.T
    if np.linalg.eigvalsh(inertia)[0] <= 1e-9 * max(a, b, c):
        return  # numerically singular (c ~ 0): the strict check rightly refuses it
    keys = {
        "ixx": (0, 0),
        "ixy": (0, 1),
        "ixz": (0, 2),
        "iyy": (1, 1),
        "iyz": (1, 2),
        "izz": (2, 2),
    }
    links = check_urdf(_robot(repr(mass), {k: repr(float(inertia[ij])) for k, ij in keys.items()}))
    assert links["a"] is not None and links["a"].mass == mass


# -- joint maps and gains ----------------------------------------------------------------

role_specs = st.one_of(
    st.sampled_from([*ROLES, "right_hip"]),
    st.fixed_dictionaries(
        {"joint": st.one_of(st.sampled_from(ROLES), values)},
        optional={"sign": st.one_of(st.sampled_from([1, -1, 1.0]), values),
                  "offset": st.one_of(finite, values), "extra": values},
    ),
    values,
)  # fmt: skip


@FAST
@given(
    roles=st.dictionaries(st.sampled_from([*ROLES, "right_elbow"]), role_specs, max_size=6),
    extra=st.dictionaries(
        st.sampled_from(["name", "urdf", "armature", "feet", "lenient_inertials", "colour"]),
        values,
        max_size=3,
    ),
    wrap=st.booleans(),
)
def test_any_joint_map_table_is_a_map_or_a_joint_map_error(
    roles: dict[str, Any], extra: dict[str, Any], wrap: bool
) -> None:
    data: Any = {"roles": roles, **extra} if wrap else roles
    try:
        jm = JointMap.from_dict(data)
    except JointMapError as exc:
        event("JointMapError")
        assert str(exc)
        return
    event("valid")
    assert set(jm.roles) <= set(ROLES)
    joints = [r.joint for r in jm.roles.values()]
    assert len(joints) == len(set(joints)) and all(r.sign in (1.0, -1.0) for r in jm.roles.values())


@SLOW
@given(
    roles=st.lists(st.sampled_from(ROLES), min_size=1, max_size=6, unique=True),
    signs=st.lists(st.sampled_from([1, -1]), min_size=6, max_size=6),
    offsets=st.lists(st.floats(-1.0, 1.0), min_size=6, max_size=6),
)
def test_valid_joint_maps_load_the_shipped_urdf(
    roles: list[str], signs: list[int], offsets: list[float]
) -> None:
    table = {
        r: {"joint": r, "sign": s, "offset": o}
        for r, s, o in zip(roles, signs, offsets, strict=False)
    }
    bm = biped_pin.load_model(default_urdf_path(), joint_map={"roles": table})
    assert set(bm.roles) == set(roles) and bm.nq == len(roles)
    assert np.linalg.eigvalsh(dynamics.mass_matrix(bm, bm.q_rest))[0] > 0.0


@FAST
@given(gain=st.one_of(
    values,
    st.lists(st.one_of(st.floats(-10.0, 1e4), weird_floats), min_size=6, max_size=6),
    st.lists(st.lists(st.floats(-10.0, 10.0), min_size=6, max_size=6), min_size=6, max_size=6),
))  # fmt: skip
def test_any_gain_is_an_spd_matrix_or_a_config_error(gain: Any) -> None:
    biped = _biped()
    try:
        K = as_gain_matrix(gain, biped, "kp")
    except ConfigError as exc:
        event("ConfigError")
        assert "gain kp" in str(exc), exc
        return
    event("valid")
    assert K.shape == (6, 6) and np.allclose(K, K.T) and np.linalg.eigvalsh(K)[0] > 0.0


# -- results files and sweep specs -------------------------------------------------------


@pytest.fixture(scope="module")
def good_bytes(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    from biped_pin.control.laws import PDGravity
    from biped_pin.sim.closed_loop import simulate

    bm = biped_pin.load_model()
    r = simulate(bm, bm.q_rest, PDGravity(100.0, 10.0), duration=0.01, kernel="pinocchio")
    # the same bytes on every run (derandomized flips must hit the same file): no wall time,
    # and every zip member stamped 1980-01-01 (np.savez stamps the current time)
    r = dataclasses.replace(r, info=dataclasses.replace(r.info, wall_time=0.0))
    written = zipfile.ZipFile(
        io.BytesIO(r.to_npz(tmp_path_factory.mktemp("npz") / "r.npz").read_bytes())
    )
    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as out:
        for member in written.infolist():
            out.writestr(
                zipfile.ZipInfo(member.filename), written.read(member), zipfile.ZIP_DEFLATED
            )
    return buf.getvalue()


@SLOW
@given(
    cut=st.one_of(st.none(), st.integers(0, 4000)),
    flips=st.lists(st.tuples(st.integers(0, 4000), st.integers(1, 255)), max_size=4),
)
def test_damaged_results_files_load_or_are_refused(
    good_bytes: bytes, tmp_path: Path, cut: int | None, flips: list[tuple[int, int]]
) -> None:
    data = bytearray(good_bytes if cut is None else good_bytes[:cut])
    for pos, mask in flips:
        if pos < len(data):
            data[pos] ^= mask
    path = tmp_path / "damaged.npz"
    path.write_bytes(bytes(data))
    try:
        result = SimulationResult.from_npz(path)
    except ResultsFileError as exc:
        event("ResultsFileError")
        assert str(path) in str(exc), exc
        return
    event("valid")
    assert len(result.t) == result.q.shape[0] and result.q.shape[1] == len(result.joint_names)


@SLOW
@given(
    axes=st.dictionaries(
        st.sampled_from(["controller.kp", "controller.kpp", "gait.period", "scale.mass.all",
                         "solver.dt", "simulation.dt"]),
        st.one_of(st.lists(st.one_of(st.floats(0.5, 2.0), scalars), max_size=3), values),
        max_size=3,
    ),
    mode=st.sampled_from(["grid", "random", "lhs", "sobol"]),
    count=st.one_of(st.none(), st.integers(-1, 3), values),
)  # fmt: skip
def test_any_sweep_spec_is_a_spec_or_a_sweep_error(
    axes: dict[str, Any], mode: str, count: Any
) -> None:
    batch = pytest.importorskip("biped_pin.batch")
    sweep: dict[str, Any] = {"name": "p", "mode": mode, "seed": 0}
    if count is not None:
        sweep["count"] = count
    try:
        spec = batch.SweepSpec.from_dict({"sweep": sweep, "axes": axes})
    except BipedError as exc:
        event(type(exc).__name__)
        assert type(exc).__name__ == "SweepError", exc
        return
    event("valid")
    assert spec.runs and len({r.key for r in spec.runs}) == len(spec.runs)
