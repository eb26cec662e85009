"""The generalised force of the environment on the biped, and the ground reaction per foot.

:class:`Environment` collects the options (contact law, belt speed, body-weight support,
horizontal guidance, passive moments, joint friction, spasticity); :func:`environment_forces`
gives at (q, v, t) the generalised forces [N, N m] that a forward simulation adds to the
actuator torques, term by term, with the ground reaction of each foot for recording:

- contact: sum over contact points of J_i^T F_i (J_i the point's world-aligned linear
  Jacobian, F_i = (0, F_y, F_z) from :func:`~biped_pin.environment.contact.contact_forces`);
- support: a vertical force at the mid-hip, a fraction of body weight, constant or a spring
  (F = max(s W + k (z_ref - z), 0): exactly s W at the reference height, a harness never
  pushes down);
- guidance (``planar``): a horizontal spring-damper at the mid-hip, F_y = -k y - d y_dot,
  and optionally a torsional one holding the pelvis level, M = -k_t tilt - d_t tilt_dot;
- resistance: the laws of :mod:`biped_pin.environment.resistance` mapped onto q
  (tau_q = sign * M_anatomical, as q = offset + sign * anatomical).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field, fields, is_dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from biped_pin._checks import finite, non_negative
from biped_pin.environment.contact import FOOT_GROUND, ContactLaw, contact_forces
from biped_pin.environment.resistance import (
    JointFriction,
    PassiveMoments,
    Spasticity,
    joint_friction,
    riener_edrich,
    stretch_reflex,
)
from biped_pin.environment.scenario import (
    FOOT_POINTS,
    PELVIS_MODES,
    Scenario,
    check_foot_points,
)
from biped_pin.errors import ConfigError
from biped_pin.model.joint_map import JOINT_KINDS, SIDES

__all__ = [
    "BodyWeightSupport",
    "Environment",
    "EnvironmentForces",
    "FootReaction",
    "GuidanceSpring",
    "environment_forces",
    "resistance_forces",
]

_WORLD = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class BodyWeightSupport:
    """Body-weight support: ``fraction`` [-] of body weight, upward on the pelvis.

    ``stiffness`` [N/m]: 0 for a constant force, else a spring that carries exactly the
    fraction at pelvis height ``z_ref`` [m] (the root coordinate), more when lower, less when
    higher, never pushing down. Applied at the mid-hip (the pelvis frame's origin).
    """

    fraction: float
    stiffness: float = 0.0
    z_ref: float = 0.0

    def __post_init__(self) -> None:
        if not (isinstance(self.fraction, int | float) and 0.0 <= self.fraction < 1.0):
            raise ConfigError(
                f"support fraction {self.fraction!r} must be in [0, 1) of body weight (0.3 = 30 %)"
            )
        object.__setattr__(self, "stiffness", non_negative("support stiffness", self.stiffness))
        object.__setattr__(self, "z_ref", finite("support z_ref", self.z_ref))


@dataclass(frozen=True)
class GuidanceSpring:
    """Guidance of the pelvis (``planar``): horizontal ``stiffness`` [N/m], ``damping``
    [N s/m] at the mid-hip; ``tilt_stiffness`` [N m/rad], ``tilt_damping`` [N m s/rad] about
    the pelvis pitch (0: pitch free). A gait trainer's pelvis module holds the pelvis level
    and lets it surge a little: no default values, they are the device's."""

    stiffness: float
    damping: float = 0.0
    tilt_stiffness: float = 0.0
    tilt_damping: float = 0.0

    def __post_init__(self) -> None:
        for name in ("stiffness", "damping", "tilt_stiffness", "tilt_damping"):
            object.__setattr__(self, name, non_negative(f"guidance {name}", getattr(self, name)))


@dataclass(frozen=True)
class Environment:
    """What the biped interacts with; every term optional (``None``: absent).

    ``pelvis``: the scenario :func:`biped_pin.simulate` builds (``"fixed"``, ``"treadmill"``,
    ``"planar"``; :func:`~biped_pin.environment.scenario.build_scenario`); the functions that
    take a :class:`~biped_pin.environment.scenario.Scenario` act on that scenario's pelvis.
    ``belt_speed`` [m/s]: the treadmill's speed (the belt surface moves along -y); 0: the
    belt stopped; :func:`~biped_pin.environment.belt.gait_belt_speed` gives the gait's
    stride length / period. ``foot_points``: the sole contact points of each foot
    (:data:`~biped_pin.environment.scenario.FOOT_POINTS`; heel and mtp at least).
    """

    pelvis: str = "fixed"
    contact: ContactLaw | None = FOOT_GROUND
    belt_speed: float = 0.0
    support: BodyWeightSupport | None = None
    guidance: GuidanceSpring | None = None
    passive: PassiveMoments | None = None
    friction: JointFriction | None = None
    spasticity: Spasticity | None = None
    foot_points: tuple[str, ...] = FOOT_POINTS

    def __post_init__(self) -> None:
        if self.pelvis not in PELVIS_MODES:
            raise ConfigError(
                f"pelvis mode {self.pelvis!r} unknown; use one of {list(PELVIS_MODES)}"
            )
        object.__setattr__(self, "belt_speed", finite("belt speed", self.belt_speed))
        object.__setattr__(self, "foot_points", check_foot_points(self.foot_points))

    @property
    def is_empty(self) -> bool:
        """A fixed pelvis and no force at all: the paper's run (simulate treats it as none)."""
        terms = (self.contact, self.support, self.guidance, self.passive, self.friction,
                 self.spasticity)  # fmt: skip
        return self.pelvis == "fixed" and all(x is None for x in terms)

    def to_dict(self) -> dict[str, Any]:
        """Every setting as plain JSON values (None: absent), for the run info."""
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


def _plain(value: Any) -> Any:
    if is_dataclass(value) and not isinstance(value, type):
        return {k: _plain(v) for k, v in asdict(value).items()}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


@dataclass(frozen=True)
class FootReaction:
    """Ground reaction on one foot: ``fy``, ``fz`` [N] (world frame) and the centre of
    pressure ``cop_y`` [m] on the belt plane (NaN without load)."""

    fy: float
    fz: float
    cop_y: float


@dataclass(frozen=True)
class EnvironmentForces:
    """The environment's generalised forces at one state, per term [N, N m] (q order)."""

    contact: np.ndarray
    support: np.ndarray
    resistance: np.ndarray
    point_forces: np.ndarray
    reactions: dict[str, FootReaction] = field(default_factory=dict)
    support_force: float = 0.0
    contact_power: float = 0.0

    @property
    def total(self) -> np.ndarray:
        """Sum of all terms: what the forward dynamics adds to the actuator torques."""
        return self.contact + self.support + self.resistance


def _check(scn: Scenario, env: Environment) -> None:
    if env.support is not None and "pelvis_z" not in scn.root_names:
        raise ConfigError(
            f"body-weight support needs a free pelvis; the scenario is {scn.pelvis!r}: "
            "use pelvis 'treadmill' or 'planar'"
        )
    if env.guidance is not None and "pelvis_y" not in scn.root_names:
        raise ConfigError(f"guidance spring needs pelvis 'planar'; the scenario is {scn.pelvis!r}")


def environment_forces(
    scn: Scenario, env: Environment, q: np.ndarray, v: np.ndarray, t: float = 0.0
) -> EnvironmentForces:
    """Generalised forces of ``env`` on ``scn`` at state (q [m, rad], v [m/s, rad/s]), time t [s].

    Time enters only through future time-dependent terms; today's laws are autonomous.
    """
    _check(scn, env)
    model, data = scn.model, scn.data
    q = np.asarray(q, float)
    v = np.asarray(v, float)
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    pin.computeJointJacobians(model, data, q)
    n = len(scn.contact_frames)
    tau_c = np.zeros(model.nv)
    forces = np.zeros((n, 2))
    power = 0.0
    reactions: dict[str, FootReaction] = {}
    if env.contact is not None and n:
        law = env.contact
        pos = np.array([data.oMf[f].translation for f in scn.contact_frames])
        vel = np.array(
            [pin.getFrameVelocity(model, data, f, _WORLD).linear for f in scn.contact_frames]
        )
        height = pos[:, 2] - scn.ground_z
        stiff = np.array([law.stiffness_of(cp.kind) for cp in scn.contacts])
        contact_forces(
            height, vel[:, 1:], -float(env.belt_speed), stiff, law.exponent, law.dissipation,
            law.mu_static, law.mu_dynamic, law.mu_viscous, law.transition_velocity, forces,
        )  # fmt: skip
        for i, f in enumerate(scn.contact_frames):
            jac = pin.getFrameJacobian(model, data, f, _WORLD)
            tau_c += jac[1] * forces[i, 0] + jac[2] * forces[i, 1]
            power += float(vel[i, 1] * forces[i, 0] + vel[i, 2] * forces[i, 1])
        for side in SIDES:
            rows = [i for i, cp in enumerate(scn.contacts) if cp.side == side]
            fz = float(forces[rows, 1].sum())
            fy = float(forces[rows, 0].sum())
            moment = float(np.sum(pos[rows, 1] * forces[rows, 1] - height[rows] * forces[rows, 0]))
            reactions[side] = FootReaction(fy, fz, moment / fz if fz > 0.0 else math.nan)
    tau_s = np.zeros(model.nv)
    lift = 0.0
    if env.support is not None:
        z = float(q[scn.index("pelvis_z")])
        lift = env.support.fraction * scn.weight + env.support.stiffness * (env.support.z_ref - z)
        lift = max(lift, 0.0)  # a harness pulls up, never down
        tau_s[scn.index("pelvis_z")] += lift
    if env.guidance is not None:
        iy = scn.index("pelvis_y")
        tau_s[iy] += -env.guidance.stiffness * q[iy] - env.guidance.damping * v[iy]
        it = scn.index("pelvis_tilt")
        tau_s[it] += -env.guidance.tilt_stiffness * q[it] - env.guidance.tilt_damping * v[it]
    return EnvironmentForces(
        contact=tau_c,
        support=tau_s,
        resistance=resistance_forces(scn, env, q, v),
        point_forces=forces,
        reactions=reactions,
        support_force=lift,
        contact_power=power,
    )


def resistance_forces(scn: Scenario, env: Environment, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Generalised forces [N m] of the passive moments, joint friction and spasticity."""
    tau = np.zeros(scn.model.nv)
    roles = scn.bm.roles
    if env.passive is not None:
        for side in SIDES:
            names = [f"{side}_{k}" for k in JOINT_KINDS]
            if not all(r in roles for r in names):
                continue
            idx = [scn.index(n) for n in names]
            anat = [
                roles[n].sign * (q[i] - roles[n].offset) for n, i in zip(names, idx, strict=True)
            ]
            moments = riener_edrich(anat[0], anat[1], anat[2])
            for n, i, m in zip(names, idx, moments, strict=True):
                tau[i] += env.passive.scale * roles[n].sign * m
    if env.friction is not None:
        f = env.friction
        for role in roles.values():
            i = scn.index(role.joint)
            tau[i] += joint_friction(float(v[i]), f.viscous, f.coulomb, f.v_eps)
    if env.spasticity is not None:
        s = env.spasticity
        for name in s.joints:
            if name not in roles:
                raise ConfigError(
                    f"spasticity joint {name!r} is not a role of {scn.bm.name!r}; "
                    f"roles: {list(roles)}"
                )
            sign = roles[name].sign
            i = scn.index(name)
            m = stretch_reflex(sign * float(v[i]), s.gain, s.threshold, s.direction_code)
            tau[i] += sign * m
    return tau
