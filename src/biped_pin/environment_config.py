"""The ``[environment]`` table of a run TOML: pelvis mode, contact, support, resistance.

Every key is optional; with none set (the default) the run is the paper's, the pelvis fixed
and nothing acting on the legs, bit for bit as without the table::

    [environment]
    pelvis = "treadmill"        # fixed | treadmill | planar
    contact = true              # foot-ground contact; default: on with a free pelvis
    foot_points = ["heel", "mtp", "toe"]   # sole contact points (heel and mtp at least)
    belt_speed = 1.15           # [m/s]; default: stride length / gait period (0: stopped)
    reference = "normative"     # normative | belt (stance foot moved back at the belt speed)
    belt_preset = "walk"        # belt reference: none | walk (DOUBLE_SUPPORT_WALK's options)
    pre_strike = 0.02           # belt reference: stance law from before heel strike [cycle]
    belt_blend = 0.15           # belt reference: swing fades [fraction of the cycle]
    double_support = 0.5        # belt reference: share of the double-support gap lifted
    lead_in = 0.2               # belt reference: the lift's fade-in [fraction of the cycle]
    transition_lift = 1.0       # belt reference: share lifted in the rest transitions
    support = 0.3               # body-weight support, fraction of body weight [0, 1)
    support_stiffness = 0.0     # [N/m]; 0: a constant force, > 0: a spring (harness)
    guidance_stiffness = 0.0    # [N/m] horizontal pelvis spring (planar only)
    guidance_damping = 0.0      # [N s/m]
    guidance_tilt_stiffness = 0.0   # [N m/rad] holds the pelvis level (planar only)
    guidance_tilt_damping = 0.0     # [N m s/rad]
    passive = false             # passive joint moments (Riener & Edrich 1999)
    passive_scale = 1.0         # [-] x the healthy-adult mean (contracture > 1)
    friction_viscous = 0.0      # [N m s/rad] exoskeleton joint friction, every joint
    friction_coulomb = 0.0      # [N m]
    spasticity_gain = 2.0       # [N m s/rad] stretch reflex (with spasticity_threshold)
    spasticity_threshold = 1.0  # [rad/s]
    spasticity_joints = ["right_ankle", "left_ankle"]   # roles; default: every mapped joint
    spasticity_direction = "positive"                   # both | positive | negative

:meth:`EnvironmentConfig.build` turns it into the :class:`biped_pin.environment.Environment`
that :func:`biped_pin.simulate` takes; the laws and their sources: docs/environment.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from biped_pin._checks import non_negative, positive
from biped_pin.choices import BELT_PRESETS, ENVIRONMENT_REFERENCES, PELVIS_MODES, check_choice
from biped_pin.errors import ConfigError

if TYPE_CHECKING:
    from biped_pin.environment import Environment
    from biped_pin.model.loader import BipedModel

__all__ = ["ENVIRONMENT_TYPES", "EnvironmentConfig"]

_W = "[environment]"
_BELT_KEYS = {
    "pre_strike": "pre_strike",
    "belt_blend": "blend",
    "double_support": "double_support",
    "lead_in": "lead_in",
    "transition_lift": "transition_lift",
}
"""The belt reference's option keys and their ``adapt_to_belt`` names."""


@dataclass(frozen=True)
class EnvironmentConfig:
    """The environment of a run (module docstring); the defaults are the paper's setting.

    ``contact`` None: on with a free pelvis (``treadmill``, ``planar``), off with the fixed
    one (legs hanging in the air). ``belt_speed`` None: stride length / gait period of the
    run's gait (:func:`biped_pin.environment.gait_belt_speed`). Spasticity acts when
    ``spasticity_gain`` is set (``spasticity_threshold`` then required: both are the
    patient's, no default)."""

    pelvis: str = "fixed"
    contact: bool | None = None
    foot_points: tuple[str, ...] | None = None
    belt_speed: float | None = None
    support: float = 0.0
    support_stiffness: float = 0.0
    guidance_stiffness: float = 0.0
    guidance_damping: float = 0.0
    guidance_tilt_stiffness: float = 0.0
    guidance_tilt_damping: float = 0.0
    passive: bool = False
    passive_scale: float = 1.0
    friction_viscous: float = 0.0
    friction_coulomb: float = 0.0
    spasticity_gain: float | None = None
    spasticity_threshold: float | None = None
    spasticity_joints: tuple[str, ...] | None = None
    spasticity_direction: str = "both"
    reference: str = "normative"
    """``"normative"`` (default): the gait's joint angles as prescribed, the clinician's
    reference; ``"belt"``: adapted by :func:`biped_pin.gait.treadmill.adapt_to_belt` so that
    the stance foot moves back at the belt speed (hip and ankle changed by up to 3.5 deg for
    the shipped gait; docs/environment.md). Not the default: it changes the prescribed
    angles, which is the user's choice to make."""
    belt_preset: str | None = None
    """The belt reference's named options (:data:`biped_pin.choices.BELT_PRESETS`; None:
    ``none``); the keys below override it."""
    pre_strike: float | None = None
    """The belt reference's ``adapt_to_belt`` options (None: the preset's or the function's
    default): ``pre_strike``, ``belt_blend`` (its ``blend``), ``double_support``, ``lead_in``,
    ``transition_lift`` [fractions of the cycle, shares of the gap]."""
    belt_blend: float | None = None
    double_support: float | None = None
    lead_in: float | None = None
    transition_lift: float | None = None

    @property
    def free_pelvis(self) -> bool:
        """True for a pelvis that moves (``treadmill``, ``planar``)."""
        return self.pelvis != "fixed"

    @property
    def has_contact(self) -> bool:
        """Whether the feet touch the belt (``contact``; default: with a free pelvis)."""
        return self.free_pelvis if self.contact is None else self.contact

    @property
    def active(self) -> bool:
        """False when nothing acts: the paper's run, no environment passed to simulate."""
        return self != EnvironmentConfig()

    def validate(self) -> None:
        """Check every key (ConfigError naming it and the fix)."""
        check_choice(f"{_W} pelvis", self.pelvis, PELVIS_MODES)
        if self.belt_speed is not None:
            non_negative(f"{_W} belt_speed [m/s]", self.belt_speed)
        for key in (
            "support_stiffness",
            "guidance_stiffness",
            "guidance_damping",
            "guidance_tilt_stiffness",
            "guidance_tilt_damping",
            "passive_scale",
            "friction_viscous",
            "friction_coulomb",
        ):
            non_negative(f"{_W} {key}", getattr(self, key))
        s = non_negative(f"{_W} support", self.support)
        if s >= 1.0:
            raise ConfigError(
                f"{_W} support = {self.support!r} must be a fraction of body weight in [0, 1) "
                "(0.3 = 30 %)"
            )
        if (s > 0 or self.support_stiffness > 0) and not self.free_pelvis:
            raise ConfigError(
                f"{_W} support = {self.support!r} needs a free pelvis; set pelvis = "
                "'treadmill' or 'planar'"
            )
        if self._guided and self.pelvis != "planar":
            raise ConfigError(
                f"{_W} guidance_* keys guide a planar pelvis; set pelvis = 'planar' (is "
                f"{self.pelvis!r}) or drop them"
            )
        if self.foot_points is not None:
            from biped_pin.environment.scenario import check_foot_points

            try:
                check_foot_points(self.foot_points)
            except ConfigError as exc:
                raise ConfigError(f"{_W} {exc}") from exc
        self._check_spasticity()
        check_choice(f"{_W} reference", self.reference, ENVIRONMENT_REFERENCES)
        if self.reference == "belt" and not (self.free_pelvis and self.has_contact):
            raise ConfigError(
                f"{_W} reference = 'belt' adapts the gait to a moving belt under the feet; set "
                "pelvis = 'treadmill' or 'planar' with contact, or reference = 'normative'"
            )
        self._check_belt_options()

    def belt_options(self) -> dict[str, float]:
        """The keyword options of :func:`biped_pin.gait.treadmill.adapt_to_belt` these keys
        set: the preset's, then each key given."""
        from biped_pin.gait.treadmill import BELT_PRESETS

        out = dict(BELT_PRESETS[self.belt_preset or "none"])
        for key, option in _BELT_KEYS.items():
            value = getattr(self, key)
            if value is not None:
                out[option] = float(value)
        return out

    def _check_belt_options(self) -> None:
        given = [k for k in ("belt_preset", *_BELT_KEYS) if getattr(self, k) is not None]
        if not given:
            return
        if self.reference != "belt":
            raise ConfigError(
                f"{_W} {', '.join(given)} set the belt reference's options; set reference = "
                "'belt' too, or drop them"
            )
        if self.belt_preset is not None:
            check_choice(f"{_W} belt_preset", self.belt_preset, BELT_PRESETS)
        from biped_pin.gait.treadmill import check_belt_options

        names = {option: key for key, option in _BELT_KEYS.items()}
        check_belt_options(**self.belt_options(), where=f"{_W} ", names=names)

    @property
    def _guided(self) -> bool:
        keys = ("stiffness", "damping", "tilt_stiffness", "tilt_damping")
        return any(getattr(self, f"guidance_{k}") > 0 for k in keys)

    def _check_spasticity(self) -> None:
        given = {k: getattr(self, f"spasticity_{k}") for k in ("gain", "threshold", "joints")}
        if given["gain"] is None:
            extra = [f"spasticity_{k}" for k in ("threshold", "joints") if given[k] is not None]
            if extra or self.spasticity_direction != "both":
                raise ConfigError(
                    f"{_W} {', '.join(extra) or 'spasticity_direction'} without "
                    "spasticity_gain; give spasticity_gain [N m s/rad] too"
                )
            return
        non_negative(f"{_W} spasticity_gain [N m s/rad]", given["gain"])
        if given["threshold"] is None:
            raise ConfigError(
                f"{_W} spasticity_gain needs spasticity_threshold [rad/s] (the patient's "
                "catch velocity, no default)"
            )
        non_negative(f"{_W} spasticity_threshold [rad/s]", given["threshold"])
        joints = given["joints"]
        if joints is not None and (not joints or not all(isinstance(j, str) for j in joints)):
            raise ConfigError(
                f"{_W} spasticity_joints = {list(joints)!r}; give a non-empty list of roles "
                "(e.g. ['right_ankle', 'left_ankle'])"
            )
        from biped_pin.environment import Spasticity

        try:  # the law's own checks (direction)
            Spasticity(
                given["gain"], given["threshold"], joints or ("right_ankle",),
                self.spasticity_direction,  # type: ignore[arg-type]
            )  # fmt: skip
        except ConfigError as exc:
            raise ConfigError(f"{_W} {exc}") from exc

    def build(
        self, bm: BipedModel, *, period: float, source: str = "opensim"
    ) -> Environment | None:
        """The :class:`~biped_pin.environment.Environment` for model ``bm`` walking a gait of
        ``period`` [s] from table ``source``; None when nothing acts (:attr:`active`)."""
        self.validate()
        if not self.active:
            return None
        from biped_pin.environment import (
            FOOT_GROUND,
            BodyWeightSupport,
            Environment,
            GuidanceSpring,
            JointFriction,
            PassiveMoments,
            Spasticity,
            gait_belt_speed,
        )

        belt = self.belt_speed
        if belt is None:  # the gait's stride / period; irrelevant without contact
            belt = 0.0
            if self.has_contact:
                belt = gait_belt_speed(bm, positive("[gait] period", period), source)
        spastic = None
        if self.spasticity_gain is not None:
            joints = self.spasticity_joints or tuple(bm.roles)
            unknown = [j for j in joints if j not in bm.roles]
            if unknown:
                raise ConfigError(
                    f"{_W} spasticity_joints {unknown} are not roles of {bm.name!r}; "
                    f"its roles: {list(bm.roles)}"
                )
            assert self.spasticity_threshold is not None  # validate() checked it
            spastic = Spasticity(
                self.spasticity_gain, self.spasticity_threshold, joints,
                self.spasticity_direction,  # type: ignore[arg-type]
            )  # fmt: skip
        friction = None
        if self.friction_viscous > 0 or self.friction_coulomb > 0:
            friction = JointFriction(self.friction_viscous, self.friction_coulomb)
        support = None
        if self.free_pelvis and (self.support > 0 or self.support_stiffness > 0):
            support = BodyWeightSupport(self.support, self.support_stiffness)
        guidance = None
        if self._guided:
            guidance = GuidanceSpring(
                self.guidance_stiffness,
                self.guidance_damping,
                self.guidance_tilt_stiffness,
                self.guidance_tilt_damping,
            )
        extra = {} if self.foot_points is None else {"foot_points": self.foot_points}
        return Environment(
            pelvis=self.pelvis,
            contact=FOOT_GROUND if self.has_contact else None,
            belt_speed=belt,
            support=support,
            guidance=guidance,
            passive=PassiveMoments(self.passive_scale) if self.passive else None,
            friction=friction,
            spasticity=spastic,
            **extra,
        )


ENVIRONMENT_TYPES: dict[str, tuple[type, ...]] = {
    "pelvis": (str,),
    "contact": (bool,),
    "belt_speed": (float, int),
    "support": (float, int),
    "support_stiffness": (float, int),
    "guidance_stiffness": (float, int),
    "guidance_damping": (float, int),
    "guidance_tilt_stiffness": (float, int),
    "guidance_tilt_damping": (float, int),
    "foot_points": (list, tuple),
    "passive": (bool,),
    "passive_scale": (float, int),
    "friction_viscous": (float, int),
    "friction_coulomb": (float, int),
    "spasticity_gain": (float, int),
    "spasticity_threshold": (float, int),
    "spasticity_joints": (list, tuple),
    "spasticity_direction": (str,),
    "reference": (str,),
    "belt_preset": (str,),
    "pre_strike": (float, int),
    "belt_blend": (float, int),
    "double_support": (float, int),
    "lead_in": (float, int),
    "transition_lift": (float, int),
}
"""TOML types of every ``[environment]`` key (the run TOML's type check)."""
