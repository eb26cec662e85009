"""Joint-space controllers: the paper's PD + gravity compensation (eq. 27), PD, computed torque.

A controller is bound to a model before a run (:meth:`bind`), which checks and expands the
gains to matrices; the bound controller maps ``(t, q, v, q_des, v_des, a_des)`` to torque
[N m]. Any object with a ``bind(bm)`` method returning such a callable, or a plain callable
with that signature, can be passed to :func:`biped_pin.simulate`.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np
import pinocchio as pin

from biped_pin._checks import non_negative
from biped_pin.choices import CONTROLLERS, FEEDFORWARDS, check_choice
from biped_pin.errors import ConfigError
from biped_pin.model.loader import BipedModel

__all__ = [
    "PD",
    "BoundController",
    "ComputedTorque",
    "Controller",
    "GainLaw",
    "PDGravity",
    "TorqueLaw",
    "as_gain_matrix",
    "bind_controller",
    "builtin_law",
    "make_controller",
    "stance_feedforward",
    "uses_stance_feedforward",
]

TorqueLaw = Callable[
    [float, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray
]
"""``tau = law(t [s], q [rad], v [rad/s], q_des, v_des, a_des)`` [N m]."""


@runtime_checkable
class Controller(Protocol):
    """Anything that can be bound to a model, returning a torque law."""

    def bind(self, bm: BipedModel) -> BoundController: ...


def as_gain_matrix(gain: Any, bm: BipedModel, name: str) -> np.ndarray:
    """Expand a gain to an (nq, nq) symmetric positive-definite matrix.

    Accepts a scalar, a per-joint vector (model order), a mapping role/joint name -> value
    (every joint must be given), or a matrix. Raises :class:`ConfigError` naming the gain.
    """
    n = bm.nq
    if isinstance(gain, Mapping):
        missing = [
            j
            for j in bm.joint_names
            if j not in gain and bm.role_of(bm.joint_names.index(j)).role not in gain
        ]
        unknown = [k for k in gain if k not in bm.roles and k not in bm.joint_names]
        if unknown or missing:
            raise ConfigError(
                f"gain {name}: unknown names {unknown}, missing joints {missing};"
                f" give one value per role of {list(bm.roles)}"
            )
        vec = np.zeros(n)
        for key, value in gain.items():
            vec[bm.index(key)] = _finite_float(value, name)
        gain = vec
    try:
        arr = np.array(gain, dtype=float)
    except (TypeError, ValueError, OverflowError) as exc:
        raise ConfigError(
            f"gain {name} = {gain!r} is not numeric; give a number, a vector "
            f"of {n} or a {n}x{n} matrix"
        ) from exc
    if not np.all(np.isfinite(arr)):
        raise ConfigError(f"gain {name} = {arr.tolist()} must be finite")
    if (arr.ndim == 0 or arr.shape == (n,)) and 1e-100 <= np.abs(arr).max() <= 1e100:
        # a diagonal matrix: symmetric, its eigenvalues are its sorted entries (those of
        # eigvalsh, exactly, within the range where LAPACK does not rescale the matrix); every
        # run binds its gains, so the general test is not paid here
        diag = np.full(n, float(arr)) if arr.ndim == 0 else arr
        arr, eig = np.diag(diag), np.sort(diag)
    elif arr.ndim == 0 or arr.shape == (n,):
        arr = float(arr) * np.eye(n) if arr.ndim == 0 else np.diag(arr)
        eig = np.linalg.eigvalsh(arr)
    elif arr.shape != (n, n):
        raise ConfigError(
            f"gain {name} has shape {arr.shape}; expected a scalar, ({n},) or "
            f"({n}, {n}) for joints {list(bm.joint_names)}"
        )
    else:
        if not np.allclose(arr, arr.T, rtol=0, atol=1e-12 * max(1.0, abs(arr).max())):
            raise ConfigError(f"gain {name} must be symmetric, got {arr.tolist()}")
        eig = np.linalg.eigvalsh(arr)
    if eig[0] <= 0.0:
        raise ConfigError(
            f"gain {name} must be positive definite; its smallest eigenvalue is "
            f"{eig[0]:g} (values {[float(f'{e:.6g}') for e in eig]})"
        )
    return arr


def _finite_float(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise ConfigError(f"gain {name} entry {value!r} is not a number")
    try:
        return float(value)
    except OverflowError as exc:
        raise ConfigError(
            f"gain {name} entry {value!r} is too large; give a finite number"
        ) from exc


@dataclass(frozen=True, eq=False)
class BoundController:
    """A controller bound to a model: ``__call__`` is the torque law; gains are matrices.

    ``kind`` names the law (``"pd-gravity"``, ``"pd"``, ``"computed-torque"`` or
    ``"custom"``); ``kp``/``kv`` are ``None`` for a custom law without gains.
    """

    kind: str
    law: TorqueLaw
    kp: np.ndarray | None = None
    kv: np.ndarray | None = None

    def __call__(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        q_des: np.ndarray,
        v_des: np.ndarray,
        a_des: np.ndarray,
    ) -> np.ndarray:
        return self.law(t, q, v, q_des, v_des, a_des)


@dataclass(frozen=True, eq=False)
class GainLaw(BoundController):
    """A law of this module bound to a model: the torque is a function of ``kind``, ``kp``,
    ``kv`` and ``bm`` alone. :meth:`__call__` evaluates it with Pinocchio; the compiled kernels
    (:mod:`biped_pin.fast`) evaluate it from the same fields (:func:`builtin_law`), so both
    compute one law. ``kind``: ``"pd-gravity"``, ``"pd"`` or ``"computed-torque"``; the gains
    are checked and expanded by :func:`as_gain_matrix` (read-only copies).

    ``feedforward`` (:data:`~biped_pin.choices.FEEDFORWARDS`): ``"none"``; ``"stance"``: the
    integration adds :func:`stance_feedforward` of the ground reaction to the law's torque (a
    run with foot contact only; the law itself is unchanged); ``"stance+inertial"``: that plus
    the swing leg's inertial feedforward of the reference. ``stance_lag`` [s]: the stance
    feedforward builds up as a first-order lag of this time constant from each stance onset
    (0: at once). Both follow the gait's clock (:mod:`biped_pin.control.feedforward`)."""

    law: TorqueLaw = field(init=False, repr=False)
    bm: BipedModel | None = field(default=None, repr=False)
    feedforward: str = "none"
    stance_lag: float = 0.0

    def __post_init__(self) -> None:
        check_choice("feedforward", self.feedforward, FEEDFORWARDS)
        object.__setattr__(self, "stance_lag", non_negative("stance_lag", self.stance_lag))
        if self.stance_lag > 0.0 and self.feedforward == "none":
            raise ConfigError(
                f"stance_lag = {self.stance_lag:g} s delays the stance feedforward, but "
                "feedforward='none'; use feedforward='stance' or 'stance+inertial'"
            )
        if self.kind == "computed-torque" and self.feedforward == "stance+inertial":
            raise ConfigError(
                "feedforward='stance+inertial' adds M a_ref + C v_ref, which computed torque "
                "already applies; use feedforward='stance' with computed-torque"
            )
        make = _LAWS.get(self.kind)
        if make is None or self.bm is None:
            raise ConfigError(
                f"GainLaw needs a kind of {list(_LAWS)} and a model, got {self.kind!r} and "
                f"{self.bm!r}; use PDGravity(kp, kv).bind(model)"
            )
        kp = as_gain_matrix(self.kp, self.bm, "kp")
        kv = as_gain_matrix(self.kv, self.bm, "kv")
        for arr in (kp, kv):
            arr.setflags(write=False)
        object.__setattr__(self, "kp", kp)
        object.__setattr__(self, "kv", kv)
        object.__setattr__(self, "law", make(kp, kv, self.bm))


def _pd_gravity(kp: np.ndarray, kv: np.ndarray, bm: BipedModel) -> TorqueLaw:
    model, data = bm.model, bm.data

    def law(t, q, v, q_des, v_des, a_des):
        return kp @ (q_des - q) + kv @ (v_des - v) + pin.computeGeneralizedGravity(model, data, q)

    return law


def _pd(kp: np.ndarray, kv: np.ndarray, bm: BipedModel) -> TorqueLaw:
    def law(t, q, v, q_des, v_des, a_des):
        return kp @ (q_des - q) + kv @ (v_des - v)

    return law


def _computed_torque(kp: np.ndarray, kv: np.ndarray, bm: BipedModel) -> TorqueLaw:
    model, data = bm.model, bm.data

    def law(t, q, v, q_des, v_des, a_des):
        return pin.rnea(model, data, q, v, a_des + kv @ (v_des - v) + kp @ (q_des - q))

    return law


def stance_feedforward(contact_legs: np.ndarray) -> np.ndarray:
    """The stance-load feedforward [N m] on the leg joints: ``-contact_legs``.

    ``contact_legs`` [N m] is the ground reaction's generalised force on the leg joints,
    sum_i J_i^T F_i over the contact points (bm order), as insole or force-plate sensors
    measure it. Adding its negative to a law's torque balances the stance loads the way the
    inverse dynamics of walking does (moment = g - J^T F + inertia): the legs then track as if
    unloaded while the ground carries the body through the actuators. It changes no gain and
    no reference; the contact force depends on the state, so the loop is no longer the one
    eq. 29 certifies (neither is any loop with contact).
    """
    return -np.asarray(contact_legs, dtype=float)


def uses_stance_feedforward(bound: Any) -> bool:
    """Whether a bound law adds :func:`stance_feedforward` (``feedforward`` ``"stance"`` or
    ``"stance+inertial"``)."""
    return getattr(bound, "feedforward", "none") in FEEDFORWARDS[1:]


_LAWS: dict[str, Callable[[np.ndarray, np.ndarray, BipedModel], TorqueLaw]] = dict(
    zip(CONTROLLERS, (_pd_gravity, _pd, _computed_torque), strict=True)
)


def builtin_law(bound: BoundController, bm: BipedModel) -> GainLaw | None:
    """``bound`` when it is a :class:`GainLaw` (exact type) bound to ``bm``: a law the
    compiled kernels may run from its fields; else None (a user law, or a law bound to
    another model, takes the general path)."""
    if type(bound) is GainLaw and bound.bm is bm:
        return bound
    return None


@dataclass(frozen=True)
class _Gains:
    """Gains Kp [N m/rad], Kv [N m s/rad] (:func:`as_gain_matrix`), the ``feedforward``
    (:data:`~biped_pin.choices.FEEDFORWARDS`) and ``stance_lag`` [s] of :class:`GainLaw`."""

    kp: Any
    kv: Any
    feedforward: str = "none"
    stance_lag: float = 0.0

    def _bind(self, kind: str, bm: BipedModel) -> GainLaw:
        return GainLaw(kind, self.kp, self.kv, bm, feedforward=self.feedforward,
                       stance_lag=self.stance_lag)  # fmt: skip


@dataclass(frozen=True)
class PDGravity(_Gains):
    """The paper's eq. 27: tau = Kp e + Kv de/dt + g(q), e = q_des - q [N m]."""

    def bind(self, bm: BipedModel) -> BoundController:
        return self._bind("pd-gravity", bm)


@dataclass(frozen=True)
class PD(_Gains):
    """Plain PD: tau = Kp e + Kv de/dt [N m]; leaves a steady-state sag under gravity."""

    def bind(self, bm: BipedModel) -> BoundController:
        return self._bind("pd", bm)


@dataclass(frozen=True)
class ComputedTorque(_Gains):
    """Computed torque: tau = M(q) (a_des + Kv de/dt + Kp e) + C(q, v) v + g(q) [N m] (v = dq/dt).

    The closed loop is linear in the error: e'' + Kv e' + Kp e = 0.
    """

    def bind(self, bm: BipedModel) -> BoundController:
        return self._bind("computed-torque", bm)


_CONTROLLERS: dict[str, type[_Gains]] = dict(
    zip(CONTROLLERS, (PDGravity, PD, ComputedTorque), strict=True)
)


def make_controller(
    name: str, kp: Any, kv: Any, feedforward: str = "none", stance_lag: float = 0.0
) -> PDGravity | PD | ComputedTorque:
    """Controller by name: ``"pd-gravity"`` (the paper's), ``"pd"``, ``"computed-torque"``;
    ``feedforward`` of :data:`~biped_pin.choices.FEEDFORWARDS`, ``stance_lag`` [s]
    (:class:`GainLaw`)."""
    cls = _CONTROLLERS[check_choice("controller", name, CONTROLLERS)]
    ff = check_choice("feedforward", feedforward, FEEDFORWARDS)
    return cls(kp, kv, ff, non_negative("stance_lag", stance_lag))  # type: ignore[return-value]


def bind_controller(controller: Any, bm: BipedModel) -> BoundController:
    """Bind a controller object, or wrap a plain torque-law callable."""
    if isinstance(controller, BoundController):
        return controller
    if isinstance(controller, Controller):
        return controller.bind(bm)
    if callable(controller):
        return BoundController("custom", controller)
    raise ConfigError(
        f"controller {controller!r} is neither a Controller (with bind(model)) "
        "nor a callable tau = f(t, q, v, q_des, v_des, a_des)"
    )
