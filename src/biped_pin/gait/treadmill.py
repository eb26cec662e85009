"""A treadmill-consistent gait reference: the stance foot moves back at the belt speed.

On a treadmill with the pelvis held, legs replaying overground joint angles do not move the
stance foot at the belt's speed: relative to the hip, the foot of a normative gait moves back
faster at loading and push-off than in mid-stance (1.5 / 1.1 / 1.5 m/s for the shipped
biped against a 1.15 m/s belt), so it slips and the belt's friction loads the legs. Gait
trainers therefore adapt the reference to the treadmill (the Lokomat's trajectories are
recorded on a treadmill; Colombo et al. 2000, J Rehabil Res Dev 37:693).
:func:`adapt_to_belt` does it by inverse kinematics, per leg (docs/environment.md,
"A treadmill-consistent reference"):

- the knee angle and the foot's sagittal angle phi = q_hip + q_knee + q_ankle [rad] stay the
  normative ones; the whole leg turns about the hip by delta(t) [rad] (hip + delta, ankle -
  delta), which moves the ankle along the arc A = R(delta) A_normative. A horizontal shift at
  the normative ankle height cannot work: in mid-stance the knee is almost straight (2.4 deg
  at 40 % of the OpenSim cycle) and the leg would have to grow;
- in stance (0 to ``stance_end`` of the leg's cycle) the foot's material point at the pivot
  c(sigma) = heel + sigma (mtp - heel) moves back at the belt speed, u_y = y_A' - phi' r_z =
  -v_belt with r = R(phi) c(sigma) the pivot from the ankle, which is the ODE
  delta' = ([R(delta) A_n']_y - phi' r_z + v_belt) / [R(delta) A_n]_z (RK4 on 1/400 of a
  cycle; A_z is about -0.85 m, never near 0). The pivot rolls from the heel (foot toes-up,
  tilt psi = phi - phi_flat >= ``pivot_band``) to the metatarsal head (psi <=
  -``pivot_band``) by a quintic smoothstep in psi; in between the foot is flat and the pivot
  hardly matters. delta's start makes its mean over stance zero (the smallest adaptation);
- in swing delta fades to zero over ``blend`` of the cycle after toe-off and before heel
  strike (its second-order Taylor extension times a quintic smoothstep: C2 joins), so the
  angles equal the normative ones in the rest of swing, and the foot nears the belt already
  moving at its speed. delta fades in and out with the reference's rest transitions the same
  way;
- options for double support (off by default; :data:`DOUBLE_SUPPORT_WALK`): the stance law
  from ``pre_strike`` of the cycle before heel strike (the heel lands moving with the belt
  when it lands early), and the trailing leg's lift: its metatarsal head raised by
  ``double_support`` times its gap to the leading heel (the reference's two feet disagree by
  about 14 mm at heel strike, so the load jumps between the legs when they cross), from the
  leading heel strike to where they cross, faded in over ``lead_in`` before the strike; its
  horizontal position kept (so its velocity along the belt), the joint change J0^T lambda
  (J0 its Jacobian at the adapted angles: the smallest to first order), v and a by central
  differences;
- the rest transitions (default ``transition_lift`` = 1): the faded gait's feet disagree in the
  transition's double support (the leading heel up to 24 mm above the trailing metatarsal
  head for the shipped gait), so the body, free vertically, dropped onto the leading foot
  as the trailing one lifted (2.07 body weights). At each heel strike inside a transition the
  trailing metatarsal head is raised to the leading heel's height (the same joint change),
  from 10 % of the cycle before the strike until the feet cross, faded out over the next
  10 %: the body is lowered onto both feet and handed over (docs/environment.md, "The start
  transition").

The result is a :class:`~biped_pin.gait.normative.GaitReference` whose trajectory is a C2
quintic Hermite curve through the exact adapted (q, v, a) at the normative curve's breaks and
every 1/400 of a cycle (the compiled kernels read it like any gait reference).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from types import MappingProxyType

import numpy as np
from numpy.typing import NDArray

from biped_pin._checks import non_negative
from biped_pin.choices import ENVIRONMENT_REFERENCES
from biped_pin.errors import ConfigError
from biped_pin.gait._double_support import double_support_lift, lift
from biped_pin.gait._double_support import transition_lift as _transition_lift
from biped_pin.gait._leg_chain import Leg, ankle, leg_chain, rot, smooth
from biped_pin.gait.normative import GaitReference
from biped_pin.gait.spline import QuinticSpline
from biped_pin.model.joint_map import JOINT_KINDS, SIDES
from biped_pin.model.loader import BipedModel

__all__ = [
    "BELT_LEAD_IN",
    "BELT_PRESETS",
    "BELT_STANCE_END",
    "DOUBLE_SUPPORT_WALK",
    "REFERENCES",
    "BeltAdaptation",
    "adapt_to_belt",
    "check_belt_options",
]

FloatArray = NDArray[np.float64]

BELT_STANCE_END = 0.6
"""Default end of stance [fraction of the cycle]: toe-off at 60 % (Perry 1992, *Gait
Analysis*: 60-62 % of the cycle at normal speed)."""

REFERENCES = ENVIRONMENT_REFERENCES
"""Gait references of an environment run (:data:`biped_pin.choices.ENVIRONMENT_REFERENCES`)."""

DOUBLE_SUPPORT_WALK = MappingProxyType({"pre_strike": 0.02, "blend": 0.15, "double_support": 0.5})
"""The measured choice of the double-support options for walking with the softer heel strike
(docs/environment.md, "The feet in double support"; not the default): the stance law from 2 %
of the cycle before heel strike (the heel meets the belt up to 3.3 % early), the swing fade
over 15 %, the trailing foot lifted by half of its gap to the leading heel. Loading F_z
1.53 -> 1.26 W, band fractions kept, the hip's terminal-swing peak 145 -> 281 N m."""

BELT_LEAD_IN = 0.2
"""Default fade-in of the double-support lift before the other leg's heel strike [fraction
of the cycle]: over terminal stance (30-50 %), so the body is lowered slowly (measured:
0.05 raises the push-off hump to 1.7 W)."""

BELT_PRESETS: Mapping[str, Mapping[str, float]] = MappingProxyType(
    {"none": MappingProxyType({}), "walk": DOUBLE_SUPPORT_WALK}
)
"""The named option sets of the belt reference (``[environment] belt_preset``; names in
:data:`biped_pin.choices.BELT_PRESETS`): ``none``, :func:`adapt_to_belt`'s defaults;
``walk``, :data:`DOUBLE_SUPPORT_WALK`."""

_OPTIONS = ("stance_end", "blend", "pivot_band", "pre_strike", "double_support", "lead_in",
            "transition_lift")  # fmt: skip
_KNOTS_PER_CYCLE = 400


@dataclass(frozen=True)
class BeltAdaptation:
    """What :func:`adapt_to_belt` built: the adapted ``reference``, the ``belt_speed`` [m/s],
    ``stance_end`` and ``blend`` [fraction of the cycle], ``pivot_band`` [rad], the size of
    the adaptation: ``max_change_deg`` per role (largest |adapted - normative| angle [deg];
    the knee's is 0 without the double-support lift), ``pre_strike`` [fraction],
    ``double_support`` [share of the gap], ``lead_in`` [fraction] and ``max_lift_mm``, the
    largest lift of a trailing metatarsal head in the cycles [mm]; ``transition_lift`` [share of
    the gap] and ``transition_lift_mm``, the same in the rest transitions."""

    reference: GaitReference
    belt_speed: float
    stance_end: float
    blend: float
    pivot_band: float
    max_change_deg: MappingProxyType[str, float]
    pre_strike: float = 0.0
    double_support: float = 0.0
    lead_in: float = 0.0
    max_lift_mm: float = 0.0
    transition_lift: float = 0.0
    transition_lift_mm: float = 0.0


def check_belt_options(
    *,
    stance_end: float = BELT_STANCE_END,
    blend: float = 0.1,
    pivot_band: float = math.radians(3.0),
    pre_strike: float = 0.0,
    double_support: float = 0.0,
    lead_in: float = BELT_LEAD_IN,
    transition_lift: float = 1.0,
    where: str = "",
    names: Mapping[str, str] | None = None,
) -> None:
    """The one check of :func:`adapt_to_belt`'s options (ConfigError naming the value and the
    range); ``where`` prefixes the message and ``names`` renames the options in it (the run
    TOML's ``[environment]`` keys)."""
    n = {**{k: k for k in _OPTIONS}, **(names or {})}
    if not (0.3 <= stance_end <= 0.8 and 0.0 <= pre_strike <= 0.1
            and 0.0 < blend <= 0.5 * (1.0 - stance_end - pre_strike)):  # fmt: skip
        raise ConfigError(
            f"{where}{n['stance_end']} = {stance_end!r}, {n['pre_strike']} = {pre_strike!r}, "
            f"{n['blend']} = {blend!r}: need 0.3 <= {n['stance_end']} <= 0.8, 0 <= "
            f"{n['pre_strike']} <= 0.1 and 0 < {n['blend']} <= (1 - {n['stance_end']} - "
            f"{n['pre_strike']}) / 2 (fractions of the cycle)"
        )
    if not (0.0 <= double_support <= 1.0 and 0.0 < lead_in <= 0.4
            and 0.0 <= transition_lift <= 1.0):  # fmt: skip
        raise ConfigError(
            f"{where}{n['double_support']} = {double_support!r}, {n['lead_in']} = {lead_in!r}, "
            f"{n['transition_lift']} = {transition_lift!r}: give {n['double_support']} and "
            f"{n['transition_lift']} as shares of the gap in [0, 1] and {n['lead_in']} in "
            "(0, 0.4] (fraction of the cycle)"
        )
    if not 0.0 < pivot_band < 0.5:
        raise ConfigError(f"{where}{n['pivot_band']} = {pivot_band!r} rad: give a tilt in (0, 0.5)")


def _rhs(leg: Leg, belt: float, band: float, q: FloatArray, v: FloatArray, a: FloatArray,
         delta: FloatArray) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """delta' and delta'' [rad/s, rad/s^2] of the stance law at normative leg states q, v, a
    (N, 3) of hip, knee, ankle with the hip turned by ``delta`` (N,) [rad]."""
    phi, dphi, ddphi = q.sum(1), v.sum(1), a.sum(1)
    sig, ds, _ = smooth((band - (phi - leg.phi_flat)) / (2 * band))
    dsig = ds * (-dphi / (2 * band))
    r = rot(phi, leg.heel + sig[:, None] * (leg.mtp - leg.heel))
    dr_z = dphi * r[:, 0] + rot(phi, leg.mtp - leg.heel)[:, 1] * dsig
    p, dp, ddp = (rot(delta, x) for x in ankle(leg, q[:, :2], v[:, :2], a[:, :2]))
    num = dp[:, 0] - dphi * r[:, 1] + belt
    d1 = num / p[:, 1]
    dnum = ddp[:, 0] - d1 * dp[:, 1] - ddphi * r[:, 1] - dphi * dr_z
    dden = dp[:, 1] + d1 * p[:, 0]
    return d1, (dnum - d1 * dden) / p[:, 1]


def _stance_shift(ref: GaitReference, leg: Leg, side: str, belt: float, end: float,
                  band: float, pre: float) -> tuple[FloatArray, FloatArray]:  # fmt: skip
    """Leg phases u_k of the stance law (-``pre`` to ``end``), k / 400 of a cycle, and (3, K)
    delta [rad], delta', delta'' there: RK4 on the grid, the start chosen so that delta's
    mean over it is 0."""
    period = ref.period
    shift = 0.0 if side == "right" else ref.phase_shift
    n = math.ceil((end + pre) * _KNOTS_PER_CYCLE)
    u = np.linspace(-pre, end, 2 * n + 1)  # grid and midpoints
    t = ref.cycle_start + np.mod(u + shift, 1.0) * period
    q, v, a = (x[:, list(leg.idx)] for x in ref(t))
    h = (u[2] - u[0]) * period

    def f(k: int, d: float) -> float:
        return float(_rhs(leg, belt, band, q[k : k + 1], v[k : k + 1], a[k : k + 1],
                          np.array([d]))[0][0])  # fmt: skip

    def solve(d0: float) -> FloatArray:
        d = np.empty(n + 1)
        d[0] = d0
        for k in range(n):
            i = 2 * k
            k1 = f(i, d[k])
            k2 = f(i + 1, d[k] + 0.5 * h * k1)
            k3 = f(i + 1, d[k] + 0.5 * h * k2)
            k4 = f(i + 2, d[k] + h * k3)
            d[k + 1] = d[k] + h * (k1 + 2 * k2 + 2 * k3 + k4) / 6
        return d

    def mean(d: FloatArray) -> float:  # over stance, trapezoid on the grid
        return float(np.sum(0.5 * (d[1:] + d[:-1])) / n)

    x0, x1 = 0.0, 0.05
    m0, m1 = mean(solve(x0)), mean(solve(x1))
    for _ in range(6):  # secant on the (nearly linear) mean
        x0, x1 = x1, x1 - m1 * (x1 - x0) / (m1 - m0)
        m0, m1 = m1, mean(solve(x1))
        if abs(m1) < 1e-14 or m1 == m0:
            break
    delta = solve(x1)
    grid = slice(0, None, 2)
    d1, d2 = _rhs(leg, belt, band, q[grid], v[grid], a[grid], delta)
    return u[grid], np.stack([delta, d1, d2])


def _leg_shift(u: FloatArray, stance: tuple[FloatArray, FloatArray], end: float, blend: float,
               period: float) -> FloatArray:  # fmt: skip
    """Delta, Delta', Delta'' (3, N) at leg phases u (N,) in [0, 1)."""
    grid, d = stance
    out = np.zeros((3, u.size))
    pre = -float(grid[0])
    # phases of the stance law on its grid (clipped: u - 1 may round below -pre)
    us = np.clip(np.where(u >= 1.0 - pre, u - 1.0, u), grid[0], grid[-1])
    ins = (u <= end) | (u >= 1.0 - pre)
    # stance: the knot values are exact at the grid's phases; elsewhere quintic Hermite
    if np.any(ins):
        sp = QuinticSpline(grid * period, d[0], d[1], d[2], mode="matlab")
        out[:, ins] = np.stack(sp(us[ins] * period, 2))[:, :, 0]
    for lo, anchor, rising in ((end, d[:, -1], False), (1.0 - pre - blend, d[:, 0], True)):
        sel = (u > lo) & (u < lo + blend) if not rising else (u >= lo) & (u < 1.0 - pre)
        if not np.any(sel):
            continue
        tau = (u[sel] - (lo if not rising else 1.0 - pre)) * period
        # Taylor terms of order 1 and 2, fading over half the blend: g = 1 - S(|tau| / tg)
        tg = 0.5 * blend * period
        g0, g1, g2 = smooth(np.abs(tau) / tg)
        g = (1.0 - g0, -g1 * np.sign(tau) / tg, -g2 / tg**2)
        poly = (anchor[1] * tau + 0.5 * anchor[2] * tau**2, anchor[1] + anchor[2] * tau, anchor[2])
        taylor = np.stack([
            anchor[0] + g[0] * poly[0],
            g[1] * poly[0] + g[0] * poly[1],
            g[2] * poly[0] + 2 * g[1] * poly[1] + g[0] * poly[2],
        ])  # fmt: skip
        s, s1, s2 = smooth((u[sel] - lo) / blend)
        k = 1.0 / (blend * period)
        w = (s, s1 * k, s2 * k**2) if rising else (1 - s, -s1 * k, -s2 * k**2)
        out[0, sel] = w[0] * taylor[0]
        out[1, sel] = w[1] * taylor[0] + w[0] * taylor[1]
        out[2, sel] = w[2] * taylor[0] + 2 * w[1] * taylor[1] + w[0] * taylor[2]
    return out


def _fade(ref: GaitReference, t: FloatArray) -> FloatArray:
    """The rest transitions' fade (3, N): 0 at rest, 1 over the cycles, quintic smoothstep."""
    ttr = ref.transition_time
    k = 1.0 / ttr
    up = smooth((t - ref.t0) / ttr)
    down = smooth((ref.t_end - t) / ttr)
    k2 = k * k
    return np.stack([
        up[0] * down[0],
        k * (up[1] * down[0] - up[0] * down[1]),
        k2 * (up[2] * down[0] - 2 * up[1] * down[1] + up[0] * down[2]),
    ])  # fmt: skip


def adapt_to_belt(
    bm: BipedModel,
    ref: GaitReference,
    belt_speed: float,
    *,
    stance_end: float = BELT_STANCE_END,
    blend: float = 0.1,
    pivot_band: float = math.radians(3.0),
    pre_strike: float = 0.0,
    double_support: float = 0.0,
    lead_in: float = BELT_LEAD_IN,
    transition_lift: float = 1.0,
) -> BeltAdaptation:
    """The gait reference ``ref`` of model ``bm`` adapted to a belt at ``belt_speed`` [m/s]
    (module docstring). ``stance_end``: toe-off [fraction of the cycle]; ``blend``: the
    swing fade after toe-off and before the stance law [fraction]; ``pivot_band`` [rad]: the
    foot tilt over which the pivot rolls from heel to metatarsal head; ``pre_strike``: the
    stance law's start before heel strike [fraction]; ``double_support``: the share of the
    double-support gap the trailing leg's lift closes (0: none, 1: both feet at one
    height); ``lead_in``: the lift's fade-in before the other leg's heel strike
    [fraction]. ``pre_strike`` and ``double_support`` are 0 by default (the adaptation
    alone); :data:`DOUBLE_SUPPORT_WALK` holds the measured walking choice. ``transition_lift``:
    the share of the gap closed at the heel strikes inside the rest transitions (1, the
    default: both feet at one height there, so the body is lowered onto both before the
    trailing foot lifts off; 0: the faded gait as it is)."""
    if type(ref) is not GaitReference or ref.left_cycle is not None:
        raise ConfigError(
            "the belt reference adapts a symmetric gait reference (gait_reference of a "
            "table, the left leg the right one delayed); give one, or reference = 'normative'"
        )
    belt = non_negative("belt speed [m/s]", belt_speed)
    check_belt_options(stance_end=stance_end, blend=blend, pivot_band=pivot_band,
                       pre_strike=pre_strike, double_support=double_support, lead_in=lead_in,
                       transition_lift=transition_lift)  # fmt: skip
    T = ref.period
    legs = {side: leg_chain(bm, side) for side in SIDES}
    stance = {s: _stance_shift(ref, legs[s], s, belt, stance_end, pivot_band, pre_strike)
              for s in SIDES}  # fmt: skip
    dense = ref.t0 + np.arange(0, round(ref.duration / T * _KNOTS_PER_CYCLE) + 1) * (
        T / _KNOTS_PER_CYCLE
    )
    # the normative breaks and the dense knots not within 1e-6 cycles of one: every piece then
    # lies inside one normative piece, equal to it wherever the adaptation is zero
    breaks = np.asarray(ref.trajectory.breaks)
    near = np.abs(dense[:, None] - breaks[None]).min(1) < 1e-6 * T
    t = np.unique(np.concatenate([breaks, dense[~near]]))
    q, v, a = (np.array(x) for x in ref(t))
    fade = _fade(ref, t)
    for side, leg in legs.items():
        ph = 0.0 if side == "right" else ref.phase_shift
        u = np.mod((t - ref.cycle_start) / T - ph, 1.0)
        d = _leg_shift(u, stance[side], stance_end, blend, T)
        d = np.stack([fade[0] * d[0], fade[1] * d[0] + fade[0] * d[1],
                      fade[2] * d[0] + 2 * fade[1] * d[1] + fade[0] * d[2]])  # fmt: skip
        hip, ankle = leg.idx[0], leg.idx[2]
        for k, x in enumerate((q, v, a)):
            x[:, hip] += d[k]
            x[:, ankle] -= d[k]
    lift_mm = settle_mm = 0.0
    lifts = {s: np.zeros((3, t.size)) for s in SIDES}
    if double_support > 0.0:
        lifts = double_support_lift(ref, legs, t, q, v, a, fade, double_support, lead_in)
        lift_mm = 1e3 * max(float(np.abs(h[0]).max()) for h in lifts.values())
    if transition_lift > 0.0:
        settle = _transition_lift(ref, legs, t, q, v, a, transition_lift)
        settle_mm = 1e3 * max(float(np.abs(h[0]).max()) for h in settle.values())
        lifts = {s: lifts[s] + settle[s] for s in SIDES}
    if lift_mm > 0.0 or settle_mm > 0.0:
        belt_spline = QuinticSpline(t, q, v, a, mode="matlab").to_piecewise()
        for side, leg in legs.items():
            lift(leg, t, q, v, a, lifts[side], belt_spline)
    spline = QuinticSpline(t, q, v, a, mode="matlab").to_piecewise()
    normative = ref(t)[0]
    change = {
        role: float(np.degrees(np.abs(q[:, bm.index(role)] - normative[:, bm.index(role)]).max()))
        for role in ref.roles
    }
    right = [bm.index(f"right_{j}") for j in JOINT_KINDS]
    c = ref.cycle_start + np.linspace(0.0, T, _KNOTS_PER_CYCLE + 1)
    cq, cv, ca = spline(c)
    sign = np.array([bm.roles[f"right_{j}"].sign for j in JOINT_KINDS])
    off = np.array([bm.roles[f"right_{j}"].offset for j in JOINT_KINDS])
    cq, cv, ca = (cq[:, right] - off) / sign, cv[:, right] / sign, ca[:, right] / sign
    cq[-1] = cq[0]
    cycle = QuinticSpline(c - ref.cycle_start, cq, cv, ca, periodic=True, mode="matlab")
    largest = ", ".join(f"{r} {c:.2f}" for r, c in change.items() if c > 0.0) or "none"
    faded = f", swing fades {blend:.2g} of the cycle" if blend != 0.1 else ""
    early = f" from {pre_strike:.2g} of the cycle before heel strike" if pre_strike > 0 else ""
    lifted = (
        f"; in double support the trailing leg changed so its metatarsal head rises by "
        f"{double_support:.2g} of its gap to the leading heel (up to {lift_mm:.1f} mm, faded "
        f"in over {lead_in:.2g} of the cycle)"
        if lift_mm > 0.0 else ""
    )  # fmt: skip
    if settle_mm > 0.0:
        lifted += (
            f"; at the heel strikes of the rest transitions the trailing foot raised by "
            f"{transition_lift:.2g} of its gap to the leading heel (up to {settle_mm:.1f} mm), "
            "so the body is lowered onto both feet"
        )
    note = (
        f"gait reference adapted to the belt ({belt:.3g} m/s): in stance{early} each leg turned "
        f"about the hip so the foot moves with the belt (knee and foot angle kept{faded})"
        f"{lifted}; "
        f"largest change [deg]: {largest}"
    )
    adapted = dataclasses.replace(ref, trajectory=spline, cycle=cycle, adaptation=note)
    return BeltAdaptation(adapted, belt, float(stance_end), float(blend), float(pivot_band),
                          MappingProxyType(change), float(pre_strike), float(double_support),
                          float(lead_in), lift_mm, float(transition_lift), settle_mm)  # fmt: skip
