"""Millard, Uchida, Seth & Delp (2013) J Biomech Eng 135(2):021005 muscle curves, as lenhart2015.osim's
Millard2012EquilibriumMuscle evaluates them: piecewise quintic Bezier "corner" sections (C2 where they
join), each placed between two points with given values and slopes, with linear extrapolation outside
the curve's domain. Written from the paper and OpenSim's documented curve definitions
(FiberForceLengthCurve, ActiveForceLengthCurve, ForceVelocityCurve, SmoothSegmentedFunctionFactory);
checked against OpenSim 4.6 in tests/test_muscle_millard2012.py. Dimensionless (normalised fibre
length and speed in, fraction of max isometric force or multiplier out).

Parameters: OpenSim's defaults, except the active curve's ``minimum_value`` = 0, which every muscle
of lenhart2015.osim sets (OpenSim's default is 0.1); the .osim sets no other curve property away
from the default (its force-velocity entries are the defaults).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numba.extending import register_jitable

__all__ = ["ACTIVE_FL", "PASSIVE_FL", "FORCE_VELOCITY", "millard_active_force_length",
           "millard_passive_force_length", "millard_force_velocity", "corner_control_points"]

# lenhart2015.osim / OpenSim 4.6 curve parameters (see the module docstring)
ACTIVE_FL = dict(min_norm_active_fiber_length=0.4441, transition_norm_fiber_length=0.73,
                 max_norm_active_fiber_length=1.8123, shallow_ascending_slope=0.8616, minimum_value=0.0)
PASSIVE_FL = dict(strain_at_zero_force=0.0, strain_at_one_norm_force=0.7, stiffness_at_low_force=0.2,
                  curviness=0.75)  # stiffness at one norm force: 2 / (e_iso - e_zero) (OpenSim's default)
FORCE_VELOCITY = dict(concentric_slope_at_vmax=0.0, concentric_slope_near_vmax=0.25, isometric_slope=5.0,
                      eccentric_slope_at_vmax=0.0, eccentric_slope_near_vmax=0.15,
                      max_eccentric_velocity_force_multiplier=1.4, concentric_curviness=0.6,
                      eccentric_curviness=0.9)


def _curviness(c):
    """User curviness (0-1) to the fraction along the corner's tangent lines the middle points sit."""
    return 0.1 + 0.8 * c


def corner_control_points(x0, y0, dydx0, x1, y1, dydx1, c):
    """Six x and six y control points of one quintic Bezier corner from (x0, y0) with slope dydx0 to
    (x1, y1) with slope dydx1: the two tangent lines meet at a corner point; control points 1-2 sit
    a fraction ``c`` (scaled curviness) of the way from the start to it, 3-4 from the end to it."""
    if abs(dydx0 - dydx1) > np.sqrt(np.finfo(float).eps):
        xc = (y1 - y0 - x1 * dydx1 + x0 * dydx0) / (dydx0 - dydx1)
    else:
        xc = 0.5 * (x0 + x1)
    yc = (xc - x1) * dydx1 + y1
    xa, ya = x0 + c * (xc - x0), y0 + c * (yc - y0)
    xb, yb = x1 + c * (xc - x1), y1 + c * (yc - y1)
    return np.array([x0, xa, xa, xb, xb, x1]), np.array([y0, ya, ya, yb, yb, y1])


def _curve(corners, x_lo, x_hi, y_lo, y_hi, s_lo, s_hi):
    """Stack the corners into (n, 6) x and y tables plus the end data (domain, values, slopes)."""
    cx = np.ascontiguousarray(np.array([c[0] for c in corners]))
    cy = np.ascontiguousarray(np.array([c[1] for c in corners]))
    return cx, cy, np.array([x_lo, x_hi, y_lo, y_hi, s_lo, s_hi], float)


def _active_curve(p):
    x0, x1, x2, x3 = (p["min_norm_active_fiber_length"], p["transition_norm_fiber_length"], 1.0,
                      p["max_norm_active_fiber_length"])
    ylow, dydx, c = p["minimum_value"], p["shallow_ascending_slope"], _curviness(1.0)
    dx = 0.05 * x2                     # half width of the plateau around optimal length
    xs = x2 - dx                       # shoulder: end of the shallow ascending limb
    y1 = 1.0 - dydx * (xs - x1)
    x01, y01, dydx01 = x0 + 0.5 * (x1 - x0), 0.5 * y1, 1.25 * y1 / (x1 - x0)
    x1s, y1s = x1 + 0.5 * (xs - x1), y1 + 0.5 * (1.0 - y1)
    x23, y23 = (x2 + dx) + 0.5 * (x3 - (x2 + dx)), 0.5
    dydx23 = -1.0 / ((x3 - dx) - (x2 + dx))
    corners = [corner_control_points(x0, ylow, 0.0, x01, y01, dydx01, c),
               corner_control_points(x01, y01, dydx01, x1s, y1s, dydx, c),
               corner_control_points(x1s, y1s, dydx, x2, 1.0, 0.0, c),
               corner_control_points(x2, 1.0, 0.0, x23, y23, dydx23, c),
               corner_control_points(x23, y23, dydx23, x3, ylow, 0.0, c)]
    return _curve(corners, x0, x3, ylow, ylow, 0.0, 0.0)


def _passive_curve(p):
    e0, e1, klow, c = (p["strain_at_zero_force"], p["strain_at_one_norm_force"], p["stiffness_at_low_force"],
                       _curviness(p["curviness"]))
    kiso = 2.0 / (e1 - e0)
    x0, x1 = 1.0 + e0, 1.0 + e1
    xlow = x0 + min(0.1 / kiso, 0.1 * (x1 - x0))
    ylow = klow * (xlow - (x0 + 0.5 * (xlow - x0)))  # the low-force line passes through its "foot"
    corners = [corner_control_points(x0, 0.0, 0.0, xlow, ylow, klow, c),
               corner_control_points(xlow, ylow, klow, x1, 1.0, kiso, c)]
    return _curve(corners, x0, x1, 0.0, 1.0, 0.0, kiso)


def _fv_curve(p):
    fmax, sc, snc, siso, se, sne = (p["max_eccentric_velocity_force_multiplier"], p["concentric_slope_at_vmax"],
                                    p["concentric_slope_near_vmax"], p["isometric_slope"],
                                    p["eccentric_slope_at_vmax"], p["eccentric_slope_near_vmax"])
    cc, ce = _curviness(p["concentric_curviness"]), _curviness(p["eccentric_curviness"])
    xnc, xne = -0.9, 0.9
    ync = 0.5 * (snc + sc) * (xnc + 1.0)            # mean of the two slopes over the last 0.1 vmax
    yne = fmax + 0.5 * (sne + se) * (xne - 1.0)
    corners = [corner_control_points(-1.0, 0.0, sc, xnc, ync, snc, cc),
               corner_control_points(xnc, ync, snc, 0.0, 1.0, siso, cc),
               corner_control_points(0.0, 1.0, siso, xne, yne, sne, ce),
               corner_control_points(xne, yne, sne, 1.0, fmax, se, ce)]
    return _curve(corners, -1.0, 1.0, 0.0, fmax, sc, se)


_AX, _AY, _AE = _active_curve(ACTIVE_FL)
_PX, _PY, _PE = _passive_curve(PASSIVE_FL)
_VX, _VY, _VE = _fv_curve(FORCE_VELOCITY)


@register_jitable
def _bez(u, p):
    """Quintic Bezier value and d/du at u for six control values p."""
    v = 1.0 - u
    val = (v ** 5 * p[0] + 5.0 * u * v ** 4 * p[1] + 10.0 * u * u * v ** 3 * p[2]
           + 10.0 * u ** 3 * v * v * p[3] + 5.0 * u ** 4 * v * p[4] + u ** 5 * p[5])
    der = 5.0 * (v ** 4 * (p[1] - p[0]) + 4.0 * u * v ** 3 * (p[2] - p[1]) + 6.0 * u * u * v * v * (p[3] - p[2])
                 + 4.0 * u ** 3 * v * (p[4] - p[3]) + u ** 4 * (p[5] - p[4]))
    return val, der


@register_jitable
def _eval_one(x, cx, cy, ends):
    """One curve at scalar x: linear outside [ends[0], ends[1]], else the Bezier section holding x,
    its parameter u solved from x(u) = x (x(u) increases on each corner) by Newton's method kept in a
    shrinking bisection bracket."""
    if x < ends[0]:
        return ends[2] + ends[4] * (x - ends[0])
    if x > ends[1]:
        return ends[3] + ends[5] * (x - ends[1])
    n = cx.shape[0]
    k = n - 1
    for i in range(n):
        if cx[i, 0] <= x < cx[i, 5]:
            k = i
            break
    px = cx[k]
    lo, hi = 0.0, 1.0
    u = (x - px[0]) / (px[5] - px[0])
    for _ in range(100):
        f, df = _bez(u, px)
        f -= x
        if f == 0.0:
            break
        if f > 0.0:
            hi = u
        else:
            lo = u
        if hi - lo < 1e-15:
            break
        un = u - f / df if df > 0.0 else -1.0
        if not lo < un < hi:
            un = 0.5 * (lo + hi)
        if abs(un - u) < 1e-16:
            u = un
            break
        u = un
    return _bez(u, cy[k])[0]


@register_jitable
def _eval(x, cx, cy, ends):
    out = np.empty(x.size)
    flat = x.ravel()
    for i in range(x.size):
        out[i] = _eval_one(flat[i], cx, cy, ends)
    return out


@register_jitable
def fl_active_m(x):
    return _eval(x, _AX, _AY, _AE)


@register_jitable
def fl_passive_m(x):
    return _eval(x, _PX, _PY, _PE)


@register_jitable
def fv_m(v):
    return _eval(v, _VX, _VY, _VE)


_fl_active_jit, _fl_passive_jit, _fv_jit = (njit(cache=True)(f) for f in (fl_active_m, fl_passive_m, fv_m))


def _call(f, x):
    a = np.asarray(x, float)
    return f(np.ascontiguousarray(a.reshape(-1))).reshape(a.shape)


def millard_active_force_length(l_norm):
    """Millard 2012 active force-length multiplier at normalised fibre length (0 outside
    [0.4441, 1.8123], 1 at 1)."""
    return _call(_fl_active_jit, l_norm)


_eval_jit = njit(cache=True)(_eval)
_PASSIVE_TABLES: dict = {}


def millard_passive_force_length(l_norm, strain_at_one_norm_force: float = 0.0):
    """Millard 2012 passive fibre force (fraction of max isometric force): 0 at l̃ ≤ 1, 1 at l̃ = 1.7,
    linear (slope 2/0.7) beyond. ``strain_at_one_norm_force`` > 0 replaces the 0.7 (OpenSim's
    FiberForceLengthCurve property; its stiffness at one norm force follows, 2 / strain, the
    low-force stiffness 0.2 and curviness 0.75 stay, as OpenSim builds it); 0 = the default."""
    e1 = float(strain_at_one_norm_force)
    if e1 <= 0.0 or e1 == PASSIVE_FL["strain_at_one_norm_force"]:
        return _call(_fl_passive_jit, l_norm)
    tab = _PASSIVE_TABLES.get(e1)
    if tab is None:
        tab = _PASSIVE_TABLES[e1] = _passive_curve(dict(PASSIVE_FL, strain_at_one_norm_force=e1))
    a = np.asarray(l_norm, float)
    return _eval_jit(np.ascontiguousarray(a.reshape(-1)), *tab).reshape(a.shape)


def millard_force_velocity(v_norm):
    """Millard 2012 force-velocity multiplier at normalised fibre speed (lengthening +): 0 at ≤ -1, 1
    at 0, 1.4 at ≥ +1."""
    return _call(_fv_jit, v_norm)
