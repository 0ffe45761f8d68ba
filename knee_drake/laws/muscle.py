"""Hill-type muscle law: force-length (active, passive), force-velocity, tendon force-strain, a rigid
tendon (default) and the equilibrium elastic tendon (pure numpy functions; SI: m, m/s, N, rad).

Curve shapes: the smooth analytic approximations of De Groote, Kinney, Rao & Fregly (2016) Ann Biomed
Eng 44(10):2922-2936 (supplement; the constants as published with OpenSim's DeGrooteFregly2016Muscle,
b11 adjusted there so that f_L(1) = 1), NOT the quintic-Bezier curves of Millard et al. (2013) J
Biomech Eng 135(2):021005 that lenhart2015.osim's Millard2012EquilibriumMuscle evaluates. Both are fits
of the same Gordon / Joyce experimental data and reach the same landmarks (f_L(1) = 1, f_V(0) = 1,
f_V(-1) = 0, f_V(+1) ≈ 1.8 vs Millard's 1.4 eccentric plateau, tendon force 1 at 4.9 % strain);
their shapes differ (e.g. the active curve's width on the descending limb). They are the default
because they are smooth everywhere (static optimization and gradients) and short to state.
``curves="millard2012"`` (a MuscleParams field; :mod:`knee_drake.laws.muscle_millard2012`) selects
Millard's curves instead, as lenhart2015.osim's muscles evaluate them (force-length and
force-velocity; the tendon curve stays this module's exponential).

Normalisation: l̃ = fibre length / optimal fibre length; ṽ = fibre lengthening speed /
(v_max · optimal fibre length), v_max in optimal lengths per second (negative = shortening);
tendon strain = tendon length / slack length - 1. Forces are fractions of the max isometric force.
Pennation: constant-thickness parallelogram, l_M sin α = l_opt sin α_opt.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba.extending import register_jitable

from knee_drake.errors import KneeDrakeError
from knee_drake.laws.muscle_millard2012 import (ACTIVE_FL, fl_active_m, fl_passive_m, fv_m, millard_active_force_length,
                                                millard_force_velocity, millard_passive_force_length)

__all__ = ["MuscleParams", "MuscleArrays", "active_force_length", "passive_force_length", "force_velocity",
           "tendon_force_strain", "rigid_tendon_state", "rigid_tendon_force", "equilibrium_fiber_length",
           "elastic_tendon_force", "rigid_tendon_force_arrays", "TENDON_STRAIN_AT_FMAX", "CURVES",
           "check_curves"]

CURVES = ("de_groote2016", "millard2012")  # the curve sets; their index is the kernel's curve id


def check_curves(curves, field: str = "curves") -> str:
    """``curves`` if it names a curve set of :data:`CURVES`, else a KneeDrakeError naming ``field``."""
    if curves not in CURVES:
        raise KneeDrakeError(f"{field}: unknown muscle curves {curves!r}; expected one of {', '.join(CURVES)}")
    return curves

# De Groote et al. 2016: three Gaussian-like terms b1·exp(-½ (l - b2)² / (b3 + b4 l)²)
_B = ((0.8150671134243542, 1.055033428970575, 0.162384573599574, 0.063303448465465),
      (0.433004984392647, 0.716775413397760, -0.029947116970696, 0.200356847296188),
      (0.1, 1.0, 0.353553390593274, 0.0))
_D1, _D2, _D3, _D4 = -0.3211346127989808, -8.149, -0.374, 0.8825327733249912
_KPE, _E0 = 4.0, 0.6          # passive exponential: shape factor, strain at one max isometric force
_LMIN_PASSIVE = 0.2           # the passive curve is offset to be zero at l̃ = 0.2
_C1, _C2, _C3 = 0.2, 1.0, 0.2  # tendon: c1·exp(kT (l̃T - c2)) - c3
TENDON_STRAIN_AT_FMAX = 0.049  # tendon strain at one max isometric force (Zajac 1989; Millard's default)
_KT = float(np.log((1.0 + _C3) / _C1) / (1.0 + TENDON_STRAIN_AT_FMAX - _C2))


@dataclass(frozen=True)
class MuscleParams:
    """One muscle's parameters: max isometric force (N), optimal fibre length (m), tendon slack
    length (m), pennation at optimal fibre length (rad), max contraction velocity (optimal fibre
    lengths per second), the force-length/velocity curve set (:data:`CURVES`) and the passive
    fibre curve's strain at one max isometric force (0 = the curve set's own: De Groote 0.6,
    Millard 0.7; OpenSim's FiberForceLengthCurve ``strain_at_one_norm_force``) and the fibre
    damping β (dimensionless; Millard2012EquilibriumMuscle's ``fiber_damping``: β ṽ is added to the
    normalised fibre force; 0 = none, as before; docs/jam_audit.md "The quadriceps' force")."""

    name: str
    max_isometric_force_N: float
    optimal_fiber_length_m: float
    tendon_slack_length_m: float
    pennation_angle_at_optimal_rad: float
    max_contraction_velocity_per_s: float = 10.0
    curves: str = "de_groote2016"
    passive_strain_at_one_norm_force: float = 0.0
    fiber_damping: float = 0.0

    def __post_init__(self):
        for field in ("max_isometric_force_N", "optimal_fiber_length_m", "tendon_slack_length_m",
                      "max_contraction_velocity_per_s"):
            if not getattr(self, field) > 0:
                raise KneeDrakeError(f"muscle {self.name}: {field} must be positive, got {getattr(self, field)}")
        if not 0.0 <= self.pennation_angle_at_optimal_rad < np.pi / 2:
            raise KneeDrakeError(f"muscle {self.name}: pennation_angle_at_optimal_rad must be in [0, pi/2), "
                                 f"got {self.pennation_angle_at_optimal_rad}")
        check_curves(self.curves, f"muscle {self.name}: curves")
        if not self.passive_strain_at_one_norm_force >= 0.0:
            raise KneeDrakeError(f"muscle {self.name}: passive_strain_at_one_norm_force must be >= 0 (0 = the "
                                 f"curve default), got {self.passive_strain_at_one_norm_force}")
        if not self.fiber_damping >= 0.0:
            raise KneeDrakeError(f"muscle {self.name}: fiber_damping must be >= 0, got {self.fiber_damping}")

    @classmethod
    def from_record(cls, m: dict, curves: str = "de_groote2016") -> "MuscleParams":
        """From one ``muscles`` entry of ``sdf/lenhart2015/right_leg_muscles.yaml``."""
        return cls(m["name"], m["max_isometric_force_N"], m["optimal_fiber_length_m"], m["tendon_slack_length_m"],
                   m["pennation_angle_at_optimal_rad"], m["max_contraction_velocity_per_s"], curves,
                   float(m.get("passive_strain_at_one_norm_force", 0.0)))


@dataclass(frozen=True)
class MuscleArrays:
    """Several muscles' parameters as arrays (the fields of :class:`MuscleParams`, same units), for
    the vectorised laws: ``rigid_tendon_state`` and ``rigid_tendon_force`` accept it in place of one
    MuscleParams and return arrays. One curve set for all (``curves``)."""

    names: tuple
    max_isometric_force_N: np.ndarray
    optimal_fiber_length_m: np.ndarray
    tendon_slack_length_m: np.ndarray
    pennation_angle_at_optimal_rad: np.ndarray
    max_contraction_velocity_per_s: np.ndarray
    curves: str = "de_groote2016"

    @classmethod
    def stack(cls, params) -> "MuscleArrays":
        """From a sequence of (validated) :class:`MuscleParams`."""
        params = list(params)
        sets = {p.curves for p in params}
        if len(sets) > 1:
            raise KneeDrakeError(f"MuscleArrays: one curve set for all muscles, got {sorted(sets)}")
        f = lambda k: np.array([getattr(p, k) for p in params], float)  # noqa: E731
        return cls(tuple(p.name for p in params), f("max_isometric_force_N"), f("optimal_fiber_length_m"),
                   f("tendon_slack_length_m"), f("pennation_angle_at_optimal_rad"), f("max_contraction_velocity_per_s"),
                   sets.pop() if sets else "de_groote2016")


# The curve bodies below (``_fl_active`` ... ``rigid_tendon_force_arrays``) use only operations numpy
# and numba both provide; ``register_jitable`` leaves them plain Python functions here and lets the
# compiled muscle kernel (model.muscle_kernel) compile these very functions: the law is written once.
(_B10, _B20, _B30, _B40), (_B11, _B21, _B31, _B41), (_B12, _B22, _B32, _B42) = _B
_OFF_PASSIVE = float(np.exp(_KPE * (_LMIN_PASSIVE - 1.0) / _E0))
_DEN_PASSIVE = float(np.exp(_KPE)) - _OFF_PASSIVE


@register_jitable
def _fl_active(x):
    return (_B10 * np.exp(-0.5 * (x - _B20) ** 2 / (_B30 + _B40 * x) ** 2)
            + _B11 * np.exp(-0.5 * (x - _B21) ** 2 / (_B31 + _B41 * x) ** 2)
            + _B12 * np.exp(-0.5 * (x - _B22) ** 2 / (_B32 + _B42 * x) ** 2))


@register_jitable
def _fl_passive(x):
    return (np.exp(_KPE * (np.maximum(x, _LMIN_PASSIVE) - 1.0) / _E0) - _OFF_PASSIVE) / _DEN_PASSIVE


@register_jitable
def _fv(v):
    return np.maximum(_D1 * np.arcsinh(_D2 * np.minimum(np.maximum(v, -1.0), 1.0) + _D3) + _D4, 0.0)


@register_jitable
def rigid_tendon_force_arrays(f_max, l_opt, l_ts, alpha_opt, v_max, activation, mt_length_m, mt_speed_m_s,
                              curve_id=0):
    """:func:`rigid_tendon_force` on float arrays of one length (the parameter fields of
    :class:`MuscleArrays`, same units; activation, length m, speed m/s): tendon force (N).
    ``curve_id``: index of the curve set in :data:`CURVES`."""
    h = l_opt * np.sin(alpha_opt)
    along = np.maximum(mt_length_m - l_ts, 1e-6)
    lm = np.sqrt(along * along + h * h)
    cos_a = along / lm
    ln = lm / l_opt
    vn = (mt_speed_m_s * cos_a) / (v_max * l_opt)
    if curve_id == 1:
        return f_max * (activation * fl_active_m(ln) * fv_m(vn) + fl_passive_m(ln)) * cos_a
    return f_max * (activation * _fl_active(ln) * _fv(vn) + _fl_passive(ln)) * cos_a


def active_force_length(l_norm, curves: str = "de_groote2016"):
    """Active force-length multiplier f_L(l̃) (dimensionless; 1 at l̃ = 1, → 0 far from it).
    ``curves="millard2012"``: :func:`~knee_drake.laws.muscle_millard2012.millard_active_force_length`."""
    if check_curves(curves) == "millard2012":
        return millard_active_force_length(l_norm)
    return _fl_active(np.asarray(l_norm, float))


def passive_force_length(l_norm, curves: str = "de_groote2016", strain_at_one_norm_force: float = 0.0):
    """Passive fibre force f_P(l̃) (fraction of max isometric force): 0 at l̃ ≤ 0.2 (clamped below),
    1 at l̃ = 1.6 (strain e0 = 0.6), exponential with shape factor 4. ``curves="millard2012"``: 0 at
    l̃ ≤ 1, 1 at l̃ = 1.7 (:mod:`knee_drake.laws.muscle_millard2012`). ``strain_at_one_norm_force``
    > 0 replaces the strain at one max isometric force (0.6 / 0.7): for De Groote the exponential's
    e0, for Millard OpenSim's curve property (a muscle's own passive stiffness, e.g. 2.0 for the
    quadriceps in jam-resources' lenhart2015.osim)."""
    if check_curves(curves) == "millard2012":
        return millard_passive_force_length(l_norm, strain_at_one_norm_force)
    x = np.asarray(l_norm, float)
    e0 = float(strain_at_one_norm_force)
    if e0 <= 0.0 or e0 == _E0:
        return _fl_passive(x)
    off = np.exp(_KPE * (_LMIN_PASSIVE - 1.0) / e0)
    return (np.exp(_KPE * (np.maximum(x, _LMIN_PASSIVE) - 1.0) / e0) - off) / (np.exp(_KPE) - off)


def force_velocity(v_norm, curves: str = "de_groote2016"):
    """Force-velocity multiplier f_V(ṽ) (dimensionless): 0 at ṽ = -1 (max shortening speed), 1 at
    0, 1.79 at ṽ = +1 (lengthening). ``ṽ`` is clipped to [-1, 1]. ``curves="millard2012"``: 1.4 at
    ṽ ≥ +1 (:mod:`knee_drake.laws.muscle_millard2012`)."""
    if check_curves(curves) == "millard2012":
        return millard_force_velocity(v_norm)
    return _fv(np.asarray(v_norm, float))


def tendon_force_strain(strain):
    """Tendon force f_T(ε) (fraction of max isometric force) at strain ε = l_T / l_Ts - 1: 0 at ε ≤ 0,
    1 at ε = 0.049."""
    e = np.asarray(strain, float)
    return np.maximum(_C1 * np.exp(_KT * e) - _C3, 0.0)


def rigid_tendon_state(p: MuscleParams, mt_length_m, mt_speed_m_s=0.0):
    """Fibre state with a rigid tendon: (normalised fibre length l̃, normalised fibre speed ṽ, cos α)
    for musculotendon length (m) and lengthening speed (m/s)."""
    lopt, a0 = p.optimal_fiber_length_m, p.pennation_angle_at_optimal_rad
    h = lopt * np.sin(a0)  # constant fibre-bundle height
    along = np.maximum(np.asarray(mt_length_m, float) - p.tendon_slack_length_m, 1e-6)
    lm = np.sqrt(along * along + h * h)
    cos_a = along / lm
    vm = np.asarray(mt_speed_m_s, float) * cos_a  # d(lm)/dt = (along/lm) d(along)/dt
    return lm / lopt, vm / (p.max_contraction_velocity_per_s * lopt), cos_a


def rigid_tendon_force(p: MuscleParams, activation, mt_length_m, mt_speed_m_s=0.0):
    """Tendon force (N) of a rigid-tendon muscle: F_max (a f_L f_V + f_P) cos α; with a fibre damping
    β > 0, F_max max(a f_L f_V + f_P + β ṽ, 0) cos α (OpenSim's Millard2012EquilibriumMuscle)."""
    ln, vn, cos_a = rigid_tendon_state(p, mt_length_m, mt_speed_m_s)
    c = p.curves
    e_p = getattr(p, "passive_strain_at_one_norm_force", 0.0)  # MuscleArrays: the curve default
    f = (np.asarray(activation, float) * active_force_length(ln, c) * force_velocity(vn, c)
         + passive_force_length(ln, c, e_p))
    beta = getattr(p, "fiber_damping", 0.0)
    if beta > 0.0:
        # as OpenSim's Millard2012EquilibriumMuscle: a fibre at its minimum length (Millard: the
        # active curve's lower end) is clamped there, at rest; the fibre force never pulls negative
        if c == "millard2012":
            vn = np.where(ln > ACTIVE_FL["min_norm_active_fiber_length"], vn, 0.0)
        f = np.maximum(f + beta * vn, 0.0)
    return p.max_isometric_force_N * f * cos_a


def _fiber_residual(p: MuscleParams, a: float, lmt: float, lm: float) -> float:
    """Fibre force along the tendon minus tendon force (fractions of F_max) at fibre length lm (m),
    isometric fibre (f_V = 1)."""
    lopt = p.optimal_fiber_length_m
    h = lopt * np.sin(p.pennation_angle_at_optimal_rad)
    along = np.sqrt(max(lm * lm - h * h, 0.0))
    cos_a = along / lm
    lt = lmt - along
    fm = (a * active_force_length(lm / lopt, p.curves)
          + passive_force_length(lm / lopt, p.curves, p.passive_strain_at_one_norm_force)) * cos_a
    return float(fm - tendon_force_strain(lt / p.tendon_slack_length_m - 1.0))


def equilibrium_fiber_length(p: MuscleParams, activation: float, mt_length_m: float, tol_m: float = 1e-9) -> float:
    """Fibre length (m) at which fibre and elastic tendon carry the same force (static equilibrium,
    zero fibre speed), by bisection on [fibre-height, mt_length]: the residual fibre − tendon force
    decreases from + (tendon slack) to − (tendon stretched far) along it."""
    lopt = p.optimal_fiber_length_m
    h = lopt * np.sin(p.pennation_angle_at_optimal_rad)
    lo = max(h * 1.000001, 0.05 * lopt)
    hi = np.sqrt(max(mt_length_m - p.tendon_slack_length_m, 0.0) ** 2 + h * h)  # tendon at slack length
    if hi <= lo or _fiber_residual(p, activation, mt_length_m, hi) <= 0.0:
        return float(hi)  # tendon slack: the fibre takes the whole length
    # at lo the tendon is stretched by (hi-lo)·cos: the residual is negative unless the fibre is huge
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if _fiber_residual(p, activation, mt_length_m, mid) > 0.0:
            hi = mid
        else:
            lo = mid
        if hi - lo < tol_m:
            break
    return float(0.5 * (lo + hi))


def elastic_tendon_force(p: MuscleParams, activation: float, mt_length_m: float) -> float:
    """Tendon force (N) with the elastic tendon in static equilibrium (the Millard equilibrium
    model's isometric state, with this module's curves)."""
    lm = equilibrium_fiber_length(p, activation, mt_length_m)
    lopt = p.optimal_fiber_length_m
    h = lopt * np.sin(p.pennation_angle_at_optimal_rad)
    lt = mt_length_m - np.sqrt(max(lm * lm - h * h, 0.0))
    return float(p.max_isometric_force_N * tendon_force_strain(lt / p.tendon_slack_length_m - 1.0))
