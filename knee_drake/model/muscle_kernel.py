"""Compiled (numba) evaluation of a :class:`~knee_drake.model.muscle_paths.MusclePathSet`: path lengths
with their wraps, lengthening speeds from body velocities, and the muscles' forces on the bodies
(SI: m, m/s, N).

The same algorithms as the Python path module, ported line for line: the straight polyline, the
cylinder wrap of :func:`muscle_paths.cylinder_wrap` (quadrant rules, finite length) and the ellipsoid
wrap of ``wrap_ellipsoid.wrap_path`` (the shortest of the plane-section wraps: 10° coarse search or
±10° around the last plane angle, parabolic refinement, 48-point arc rule), with OpenSim's segment
choice. ``tests/test_muscle_paths.py`` checks it against the Python evaluation (lengths within 1e-9 m
on the OpenSim reference poses). Wrap plane angles are kept per muscle segment between calls, as
the Python module's hints are.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from knee_drake.model.muscle_paths import MusclePathSet
from knee_drake.model.wrap_cylinder import Cylinder

__all__ = ["CompiledPaths"]

_TWO_PI = 2.0 * np.pi
_ARC_K = (np.arange(48) + 0.5) / 48.0
_PHI_COARSE = np.radians(np.arange(0.0, 360.0, 10.0))
_PHI_FINE = np.radians(np.linspace(-10.0, 10.0, 21))
_S65 = np.linspace(0.0, 1.0, 65)


@njit(cache=True)
def _mod2pi(x):
    return x - _TWO_PI * np.floor(x / _TWO_PI)


@njit(cache=True)
def _planar(a, P, Q, e1, w1, w2, L, phi, arc_k, out_T1, out_T2):
    """Length of the planar wrap on the plane turned by phi (nan if invalid); tangent points out."""
    A0, A1, A2 = 1.0 / (a[0] * a[0]), 1.0 / (a[1] * a[1]), 1.0 / (a[2] * a[2])
    cph, sph = np.cos(phi), np.sin(phi)
    e2 = cph * w1 + sph * w2
    m11 = e1[0] * A0 * e1[0] + e1[1] * A1 * e1[1] + e1[2] * A2 * e1[2]
    m12 = e2[0] * A0 * e1[0] + e2[1] * A1 * e1[1] + e2[2] * A2 * e1[2]
    m22 = e2[0] * A0 * e2[0] + e2[1] * A1 * e2[1] + e2[2] * A2 * e2[2]
    b1 = e1[0] * A0 * P[0] + e1[1] * A1 * P[1] + e1[2] * A2 * P[2]
    b2 = e2[0] * A0 * P[0] + e2[1] * A1 * P[1] + e2[2] * A2 * P[2]
    c = P[0] * A0 * P[0] + P[1] * A1 * P[1] + P[2] * A2 * P[2] - 1.0
    det = m11 * m22 - m12 * m12
    z0u = -(m22 * b1 - m12 * b2) / det
    z0v = -(-m12 * b1 + m11 * b2) / det
    r = -(b1 * z0u + b2 * z0v) - c
    if not r > 0.0:
        return np.nan
    tr = m11 + m22
    disc = np.sqrt(max(0.0, (0.5 * (m11 - m22)) ** 2 + m12 * m12))
    lam1, lam2 = 0.5 * tr + disc, 0.5 * tr - disc
    ang = 0.5 * np.arctan2(2.0 * m12, m11 - m22)
    ca, sa = np.cos(ang), np.sin(ang)
    s1, s2 = np.sqrt(r / lam1), np.sqrt(r / lam2)
    g00 = ca * ca * s1 + sa * sa * s2
    g01 = ca * sa * (s1 - s2)
    g11 = sa * sa * s1 + ca * ca * s2
    i00 = ca * ca / s1 + sa * sa / s2
    i01 = ca * sa * (1.0 / s1 - 1.0 / s2)
    i11 = sa * sa / s1 + ca * ca / s2
    wp0, wp1 = i00 * (-z0u) + i01 * (-z0v), i01 * (-z0u) + i11 * (-z0v)
    wq0, wq1 = i00 * (L - z0u) + i01 * (-z0v), i01 * (L - z0u) + i11 * (-z0v)
    rp, rq = np.sqrt(wp0 * wp0 + wp1 * wp1), np.sqrt(wq0 * wq0 + wq1 * wq1)
    if not (rp > 1.0 and rq > 1.0):
        return np.nan
    tp = np.arctan2(wp1, wp0) - np.arccos(1.0 / rp)
    tq = np.arctan2(wq1, wq0) + np.arccos(1.0 / rq)
    span = _mod2pi(tp - tq)
    acc = 0.0
    for k in range(arc_k.shape[0]):
        th = tq + span * arc_k[k]
        t0, t1 = -np.sin(th), np.cos(th)
        u0, u1 = g00 * t0 + g01 * t1, g01 * t0 + g11 * t1
        acc += np.sqrt(u0 * u0 + u1 * u1)
    arc = span * acc / arc_k.shape[0]
    z10 = z0u + g00 * np.cos(tp) + g01 * np.sin(tp)
    z11 = z0v + g01 * np.cos(tp) + g11 * np.sin(tp)
    z20 = z0u + g00 * np.cos(tq) + g01 * np.sin(tq)
    z21 = z0v + g01 * np.cos(tq) + g11 * np.sin(tq)
    length = np.sqrt(z10 * z10 + z11 * z11) + arc + np.sqrt((z20 - L) ** 2 + z21 * z21)
    if not np.isfinite(length):
        return np.nan
    for i in range(3):
        out_T1[i] = P[i] + z10 * e1[i] + z11 * e2[i]
        out_T2[i] = P[i] + z20 * e1[i] + z21 * e2[i]
    return length


@njit(cache=True)
def _ellipsoid_wrap(a, P, Q, hint, arc_k, coarse, fine, s65, T1, T2):
    """(status 0 none / 1 mandatory, length, new hint); tangent points (local) in T1, T2."""
    d = Q - P
    L = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    lp = np.sqrt((P[0] / a[0]) ** 2 + (P[1] / a[1]) ** 2 + (P[2] / a[2]) ** 2)
    lq = np.sqrt((Q[0] / a[0]) ** 2 + (Q[1] / a[1]) ** 2 + (Q[2] / a[2]) ** 2)
    if lp <= 1.0 or lq <= 1.0:
        return 0, L, hint
    cut = False
    for k in range(s65.shape[0]):
        x = P + s65[k] * d
        if np.sqrt((x[0] / a[0]) ** 2 + (x[1] / a[1]) ** 2 + (x[2] / a[2]) ** 2) < 1.0:
            cut = True
            break
    if not cut:
        return 0, L, hint
    e1 = d / L
    j0 = 0
    if abs(e1[1]) < abs(e1[j0]):
        j0 = 1
    if abs(e1[2]) < abs(e1[j0]):
        j0 = 2
    ej = np.zeros(3)
    ej[j0] = 1.0
    w1 = np.cross(e1, ej)
    w1 = w1 / np.sqrt(w1[0] ** 2 + w1[1] ** 2 + w1[2] ** 2)
    w2 = np.cross(e1, w1)
    is_coarse = np.isnan(hint)
    phis = coarse.copy() if is_coarse else hint + fine
    tmp1, tmp2 = np.empty(3), np.empty(3)
    lengths = np.empty(coarse.shape[0])
    j = -1
    n = 0
    for _ in range(4):
        n = phis.shape[0]
        best = np.inf
        j = -1
        for m in range(n):
            lengths[m] = _planar(a, P, Q, e1, w1, w2, L, phis[m], arc_k, tmp1, tmp2)
            if lengths[m] < best:
                best = lengths[m]
                j = m
        if j < 0:
            phis, is_coarse = coarse.copy(), True
            continue
        if is_coarse:
            phis, is_coarse = phis[j] + fine, False
            continue
        if j == 0 or j == n - 1:
            phis, is_coarse = coarse.copy(), True
            continue
        break
    if j < 0:
        return 0, L, hint
    phi_j = phis[j]
    len_j = lengths[j]
    if 0 < j < n - 1 and np.isfinite(lengths[j - 1]) and np.isfinite(lengths[j + 1]):
        y0, y1, y2 = lengths[j - 1], lengths[j], lengths[j + 1]
        h = phis[1] - phis[0]
        den = y0 - 2.0 * y1 + y2
        if den > 0:
            phi = phis[j] + 0.5 * h * (y0 - y2) / den
            l2 = _planar(a, P, Q, e1, w1, w2, L, phi, arc_k, tmp1, tmp2)
            if np.isfinite(l2) and l2 <= len_j:
                T1[:] = tmp1
                T2[:] = tmp2
                return 1, l2, phi
    _planar(a, P, Q, e1, w1, w2, L, phi_j, arc_k, T1, T2)
    return 1, len_j, phi_j


@njit(cache=True)
def _arc_side(px, py, qx, qy, r, side):
    ap, aq = np.arctan2(py, px), np.arctan2(qy, qx)
    bp, bq = np.arccos(r / np.sqrt(px * px + py * py)), np.arccos(r / np.sqrt(qx * qx + qy * qy))
    th1, th2 = ap + side * bp, aq - side * bq
    return th1, th2, _mod2pi(side * (th2 - th1))


@njit(cache=True)
def _cylinder_wrap(r, half, ax, sign, P, Q, T1, T2):
    """(status 0 none / 1 mandatory / 2 wrapped, length); tangent points (local) in T1, T2."""
    d = Q - P
    straight = np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
    if np.hypot(P[0], P[1]) < r or np.hypot(Q[0], Q[1]) < r:
        return 0, straight
    d0, d1 = Q[0] - P[0], Q[1] - P[1]
    dd = d0 * d0 + d1 * d1
    t = 0.0 if dd == 0.0 else -(P[0] * d0 + P[1] * d1) / dd
    crosses = 0.0 < t < 1.0 and np.hypot(P[0] + t * d0, P[1] + t * d1) < r
    if ax < 0:
        if not crosses:
            return 0, straight
        status = 1
    else:
        status = 2
        if np.sign(P[ax]) == sign or np.sign(Q[ax]) == sign:
            if crosses:
                status = 1
            else:
                near = P[ax] + t * (Q[ax] - P[ax])
                if not (np.sign(P[ax]) != np.sign(Q[ax]) and not np.sign(near) == sign):
                    return 0, straight
    best_arc = np.inf
    th1b, th2b = 0.0, 0.0
    found = False
    for k in range(2):
        sd = 1.0 if k == 0 else -1.0
        th1, th2, arc = _arc_side(P[0], P[1], Q[0], Q[1], r, sd)
        ok = True
        if ax >= 0 and ax != 2:
            mid = th1 + sd * 0.5 * arc
            v = np.cos(mid) if ax == 0 else np.sin(mid)
            ok = np.sign(v) == sign
        if ok and arc < best_arc:
            best_arc, th1b, th2b, found = arc, th1, th2, True
    if not found:  # no side allowed: the shorter (as the Python module)
        for k in range(2):
            sd = 1.0 if k == 0 else -1.0
            th1, th2, arc = _arc_side(P[0], P[1], Q[0], Q[1], r, sd)
            if arc < best_arc:
                best_arc, th1b, th2b = arc, th1, th2
    lp = np.sqrt(P[0] * P[0] + P[1] * P[1] - r * r)
    lq = np.sqrt(Q[0] * Q[0] + Q[1] * Q[1] - r * r)
    flat = lp + r * best_arc + lq
    dz = Q[2] - P[2]
    z1 = P[2] + dz * lp / flat
    z2 = P[2] + dz * (lp + r * best_arc) / flat
    if abs(z1) > half and abs(z2) > half:
        return 0, straight
    T1[0], T1[1], T1[2] = r * np.cos(th1b), r * np.sin(th1b), z1
    T2[0], T2[1], T2[2] = r * np.cos(th2b), r * np.sin(th2b), z2
    return status, np.hypot(flat, dz)


@njit(cache=True)
def _geometry(Rb, pb, pt_body, pt_loc, m_start, w_muscle, w_obj, w_first, w_last, o_type, o_body, o_c, o_R, o_dim,
              o_ax, o_sign, hints, arc_k, coarse, fine, s65, lengths, world, seg_wrap, t1w, t2w):
    """Lengths (per muscle), world points, and per wrap: the wrapped segment (-1 none) and its
    tangent points (world). hints: (n_wraps, max_segments) plane angles, updated."""
    npt = pt_body.shape[0]
    for k in range(npt):
        b = pt_body[k]
        for i in range(3):
            world[k, i] = pb[b, i] + Rb[b, i, 0] * pt_loc[k, 0] + Rb[b, i, 1] * pt_loc[k, 1] + Rb[b, i, 2] * pt_loc[k, 2]
    nm = m_start.shape[0] - 1
    T1, T2, P, Q = np.empty(3), np.empty(3), np.empty(3), np.empty(3)
    for m in range(nm):
        s0, s1 = m_start[m], m_start[m + 1]
        total = 0.0
        for k in range(s0, s1 - 1):
            total += np.sqrt((world[k + 1, 0] - world[k, 0]) ** 2 + (world[k + 1, 1] - world[k, 1]) ** 2
                             + (world[k + 1, 2] - world[k, 2]) ** 2)
        lengths[m] = total
    for w in range(w_muscle.shape[0]):
        m = w_muscle[w]
        o = w_obj[w]
        b = o_body[o]
        seg_wrap[w] = -1
        best_add = np.inf
        s0 = m_start[m]
        for i in range(w_first[w], w_last[w]):
            ka, kb = s0 + i, s0 + i + 1
            for c in range(3):  # to the wrap object's frame: R_o^T (R_b^T (x - p_b) - c_o)
                va = 0.0
                vb = 0.0
                for r_ in range(3):
                    va += Rb[b, r_, c] * (world[ka, r_] - pb[b, r_])
                    vb += Rb[b, r_, c] * (world[kb, r_] - pb[b, r_])
                P[c], Q[c] = va, vb
            Pl, Ql = np.empty(3), np.empty(3)
            for c in range(3):
                Pl[c] = o_R[o, 0, c] * (P[0] - o_c[o, 0]) + o_R[o, 1, c] * (P[1] - o_c[o, 1]) + \
                    o_R[o, 2, c] * (P[2] - o_c[o, 2])
                Ql[c] = o_R[o, 0, c] * (Q[0] - o_c[o, 0]) + o_R[o, 1, c] * (Q[1] - o_c[o, 1]) + \
                    o_R[o, 2, c] * (Q[2] - o_c[o, 2])
            straight = np.sqrt((Ql[0] - Pl[0]) ** 2 + (Ql[1] - Pl[1]) ** 2 + (Ql[2] - Pl[2]) ** 2)
            if o_type[o] == 0:
                status, L, h = _ellipsoid_wrap(o_dim[o], Pl, Ql, hints[w, i], arc_k, coarse, fine, s65, T1, T2)
                if status == 1:
                    hints[w, i] = h
            else:
                status, L = _cylinder_wrap(o_dim[o, 0], 0.5 * o_dim[o, 1], o_ax[o], o_sign[o], Pl, Ql, T1, T2)
            if status == 0:
                continue
            if status == 1 or L - straight < best_add:
                best_add = L - straight
                seg_wrap[w] = i
                for c in range(3):  # tangent points to world: p_b + R_b (c_o + R_o T)
                    u1 = o_c[o, c] + o_R[o, c, 0] * T1[0] + o_R[o, c, 1] * T1[1] + o_R[o, c, 2] * T1[2]
                    u2 = o_c[o, c] + o_R[o, c, 0] * T2[0] + o_R[o, c, 1] * T2[1] + o_R[o, c, 2] * T2[2]
                    P[c], Q[c] = u1, u2
                for c in range(3):
                    t1w[w, c] = pb[b, c] + Rb[b, c, 0] * P[0] + Rb[b, c, 1] * P[1] + Rb[b, c, 2] * P[2]
                    t2w[w, c] = pb[b, c] + Rb[b, c, 0] * Q[0] + Rb[b, c, 1] * Q[1] + Rb[b, c, 2] * Q[2]
                if status == 1:
                    break
        if seg_wrap[w] >= 0:
            lengths[m] += best_add
    return lengths


@njit(cache=True)
def _segments_apply(pb, Wb, Vb, world, pt_body, m_start, m_wrap, o_body, w_obj, seg_wrap, t1w, t2w, tension,
                    speed, F):
    """Lengthening speed of every path (point velocities v + w x r, tangent points moving with the
    wrap body) and, if ``tension`` is given (size > 0), the forces (N) and moments about each body's
    origin (N m) of the tensions on the bodies, accumulated into F (nb, 6: moment, force)."""
    nm = m_start.shape[0] - 1
    xa, xb = np.empty(3), np.empty(3)
    for m in range(nm):
        s0, s1 = m_start[m], m_start[m + 1]
        w = m_wrap[m]
        iw = seg_wrap[w] if w >= 0 else -1
        total = 0.0
        for i in range(s1 - s0 - 1):
            n_pieces = 2 if i == iw else 1
            for piece in range(n_pieces):
                if i == iw:
                    if piece == 0:
                        ba, bb = pt_body[s0 + i], o_body[w_obj[w]]
                        xa[:] = world[s0 + i]
                        xb[:] = t1w[w]
                    else:
                        ba, bb = o_body[w_obj[w]], pt_body[s0 + i + 1]
                        xa[:] = t2w[w]
                        xb[:] = world[s0 + i + 1]
                else:
                    ba, bb = pt_body[s0 + i], pt_body[s0 + i + 1]
                    xa[:] = world[s0 + i]
                    xb[:] = world[s0 + i + 1]
                d0, d1, d2 = xb[0] - xa[0], xb[1] - xa[1], xb[2] - xa[2]
                n = np.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
                if n == 0.0:
                    continue
                u0, u1, u2 = d0 / n, d1 / n, d2 / n
                ra0, ra1, ra2 = xa[0] - pb[ba, 0], xa[1] - pb[ba, 1], xa[2] - pb[ba, 2]
                rb0, rb1, rb2 = xb[0] - pb[bb, 0], xb[1] - pb[bb, 1], xb[2] - pb[bb, 2]
                va0 = Vb[ba, 0] + Wb[ba, 1] * ra2 - Wb[ba, 2] * ra1
                va1 = Vb[ba, 1] + Wb[ba, 2] * ra0 - Wb[ba, 0] * ra2
                va2 = Vb[ba, 2] + Wb[ba, 0] * ra1 - Wb[ba, 1] * ra0
                vb0 = Vb[bb, 0] + Wb[bb, 1] * rb2 - Wb[bb, 2] * rb1
                vb1 = Vb[bb, 1] + Wb[bb, 2] * rb0 - Wb[bb, 0] * rb2
                vb2 = Vb[bb, 2] + Wb[bb, 0] * rb1 - Wb[bb, 1] * rb0
                total += u0 * (vb0 - va0) + u1 * (vb1 - va1) + u2 * (vb2 - va2)
                if tension.shape[0] > 0:
                    T = tension[m]
                    f0, f1, f2 = T * u0, T * u1, T * u2  # on the start point's body; minus on the end's
                    F[ba, 0] += ra1 * f2 - ra2 * f1
                    F[ba, 1] += ra2 * f0 - ra0 * f2
                    F[ba, 2] += ra0 * f1 - ra1 * f0
                    F[ba, 3] += f0
                    F[ba, 4] += f1
                    F[ba, 5] += f2
                    F[bb, 0] -= rb1 * f2 - rb2 * f1
                    F[bb, 1] -= rb2 * f0 - rb0 * f2
                    F[bb, 2] -= rb0 * f1 - rb1 * f0
                    F[bb, 3] -= f0
                    F[bb, 4] -= f1
                    F[bb, 5] -= f2
        speed[m] = total


class CompiledPaths:
    """The paths of a :class:`MusclePathSet` for the compiled kernel. Bodies are numbered in
    ``body_names`` order; poses are given as rotation (nb,3,3) and position (nb,3) arrays in one
    common frame. Supports one wrap per muscle (all Lenhart muscles have at most one)."""

    def __init__(self, paths: MusclePathSet):
        self.paths = paths
        bodies = sorted({b for p in paths.paths for b, _ in p.points}
                        | {ws.surface.body for ws in paths.wrap_objects.values()})
        self.body_names = bodies
        bi = {b: i for i, b in enumerate(bodies)}
        self.pt_body = np.array([bi[b] for p in paths.paths for b, _ in p.points], dtype=np.int64)
        self.pt_loc = np.array([loc for p in paths.paths for _, loc in p.points], dtype=float)
        self.m_start = np.cumsum([0] + [len(p.points) for p in paths.paths]).astype(np.int64)
        objs = list(paths.wrap_objects)
        oi = {o: i for i, o in enumerate(objs)}
        wm, wo, wf, wl = [], [], [], []
        for m, p in enumerate(paths.paths):
            if len(p.wraps) > 1:
                raise NotImplementedError(f"{p.name}: more than one wrap per muscle")
            for name, first, last in p.wraps:
                wm.append(m), wo.append(oi[name]), wf.append(first), wl.append(last)
        self.w_muscle, self.w_obj = np.array(wm, np.int64), np.array(wo, np.int64)
        self.m_wrap = np.full(len(paths.paths), -1, np.int64)
        self.m_wrap[self.w_muscle] = np.arange(len(wm))
        self.w_first, self.w_last = np.array(wf, np.int64), np.array(wl, np.int64)
        n_o = len(objs)
        self.o_type = np.zeros(n_o, np.int64)
        self.o_body = np.zeros(n_o, np.int64)
        self.o_c, self.o_R, self.o_dim = np.zeros((n_o, 3)), np.zeros((n_o, 3, 3)), np.zeros((n_o, 3))
        self.o_ax, self.o_sign = -np.ones(n_o, np.int64), np.ones(n_o)
        for i, o in enumerate(objs):
            ws = paths.wrap_objects[o]
            s = ws.surface
            self.o_body[i] = bi[s.body]
            self.o_c[i], self.o_R[i] = s.centre_m, s.R
            if isinstance(s, Cylinder):
                self.o_type[i] = 1
                self.o_dim[i] = (s.radius_m, s.length_m, 0.0)
            else:
                self.o_dim[i] = s.semi_axes_m
            if ws.constraint is not None:
                self.o_ax[i], self.o_sign[i] = ws.constraint
        max_seg = max([1] + [len(p.points) - 1 for p in paths.paths])
        self.hints = np.full((len(wm), max_seg), np.nan)
        self._world = np.zeros((len(self.pt_body), 3))
        self.seg_wrap = np.full(len(wm), -1, np.int64)
        self.t1w, self.t2w = np.zeros((len(wm), 3)), np.zeros((len(wm), 3))

    def poses_arrays(self, X: dict):
        """(R (nb,3,3), p (nb,3)) from {body: 4x4}."""
        M = np.array([X[b] for b in self.body_names])
        return np.ascontiguousarray(M[:, :3, :3]), np.ascontiguousarray(M[:, :3, 3])

    def speeds_and_forces(self, p, W, V, tension=None):
        """After :meth:`lengths` at the same poses: lengthening speeds (m/s) for body angular
        velocities W (nb,3) and origin velocities V (nb,3) (common frame), and, if ``tension`` (N,
        per muscle) is given, the (nb, 6) moments about the body origins and forces on the bodies."""
        speed = np.zeros(len(self.m_start) - 1)
        F = np.zeros((len(self.body_names), 6))
        _segments_apply(p, W, V, self._world, self.pt_body, self.m_start, self.m_wrap, self.o_body, self.w_obj,
                        self.seg_wrap, self.t1w, self.t2w,
                        np.zeros(0) if tension is None else np.asarray(tension, float), speed, F)
        return speed, F

    def lengths(self, R, p) -> np.ndarray:
        """Path lengths (m) for body rotations R (nb,3,3) and positions p (nb,3)."""
        out = np.zeros(len(self.m_start) - 1)
        _geometry(R, p, self.pt_body, self.pt_loc, self.m_start, self.w_muscle, self.w_obj, self.w_first,
                  self.w_last, self.o_type, self.o_body, self.o_c, self.o_R, self.o_dim, self.o_ax, self.o_sign,
                  self.hints, _ARC_K, _PHI_COARSE, _PHI_FINE, _S65, out, self._world, self.seg_wrap, self.t1w,
                  self.t2w)
        return out
