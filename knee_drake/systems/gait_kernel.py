"""Compiled (numba) laws of the gait's per-step Python systems: the knee's trained muscle lines
(:class:`knee_drake.systems.knee_muscles.KneeMuscles`) and the pelvis trajectory marker
(:class:`knee_drake.systems.gait_servos.PelvisMarker`). The same operations as the numpy
versions (kept as ``*_reference`` methods for the equality tests), so results agree to round-off.
SI units (m, rad, N, N·m); frames named as in the callers (W world, F femur, T tibia)."""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True)
def _lengths(pF, pT, R, p):
    n = pF.shape[0]
    d = np.empty((n, 3))
    L = np.empty(n)
    for j in range(n):
        s = 0.0
        for r in range(3):
            x = pF[j, r] - (pT[j, 0] * R[r, 0] + pT[j, 1] * R[r, 1] + pT[j, 2] * R[r, 2] + p[r])
            d[j, r] = x
            s += x * x
        L[j] = np.sqrt(s)
    return d, L


@numba.njit(cache=True)
def _ref_R(R, J, pf, pa, pi):
    """The tibia's rotation on the passive path at R's JCS flexion (R_from_jcs(fl, a(fl), i(fl)))."""
    M = J.T @ R @ J
    fl = np.arctan2(M[1, 0], M[0, 0])
    ad = np.interp(fl, pf, pa)
    it = np.interp(fl, pf, pi)
    cf, sf = np.cos(fl), np.sin(fl)
    ca, sa = np.cos(ad), np.sin(ad)
    ci, si = np.cos(it), np.sin(it)
    rz = np.array([[cf, -sf, 0.0], [sf, cf, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ci, -si], [0.0, si, ci]])
    return J @ (rz @ ry @ rx) @ J.T


@numba.njit(cache=True)
def _cross(a, b):
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@numba.njit(cache=True)
def knee_muscle_kernel(R_WF, p_WF, R_WT, p_WT, w_F, v_F, w_T, v_T, pF, pT, fmax, k1, tau_s, a,
                       J, pf, pa, pi):
    """Line forces F (N) of the trained knee muscles and their resultants on the tibia and the
    femur about each body's origin, world axes: (F, f_T, m_T, f_F, m_F). R_W*/p_W*: body poses;
    w_*/v_*: body origin angular (rad/s) / translational (m/s) velocities in world; pF/pT (n, 3):
    line points in femur/tibia frames (m); a: tone fraction; J: JCS axes; pf/pa/pi: passive path
    (flexion -> adduction, internal rotation, rad)."""
    R = R_WF.T @ R_WT
    p = R_WF.T @ (p_WT - p_WF)
    w_rel = R_WF.T @ (w_T - w_F)
    v_org = R_WF.T @ (v_T - v_F - _cross(w_F, p_WT - p_WF))
    d, L = _lengths(pF, pT, R, p)
    _, Lr = _lengths(pF, pT, _ref_R(R, J, pf, pa, pi), p)
    # rates by a small step along the current relative motion (finite difference, h = 1 ms)
    h = 1e-3
    W = np.array([[0.0, -w_rel[2], w_rel[1]], [w_rel[2], 0.0, -w_rel[0]], [-w_rel[1], w_rel[0], 0.0]])
    R2 = R + h * W @ R
    u, sv, vt = np.linalg.svd(R2)
    R2 = u @ vt
    p2 = p + h * v_org
    _, L2 = _lengths(pF, pT, R2, p2)
    _, Lr2 = _lengths(pF, pT, _ref_R(R2, J, pf, pa, pi), p2)
    n = pF.shape[0]
    k = a * k1
    F = np.empty(n)
    f_T = np.zeros(3)
    m_T = np.zeros(3)
    f_F = np.zeros(3)
    m_F = np.zeros(3)
    for j in range(n):
        e = L[j] - Lr[j]
        de = ((L2[j] - L[j]) - (Lr2[j] - Lr[j])) / h
        F[j] = max(0.0, a * fmax[j] + k[j] * e + tau_s * k[j] * de)
        u_F = d[j] / max(L[j], 1e-9)  # tibia point -> femur point, femur axes
        f_W = R_WF @ (F[j] * u_F)
        f_T += f_W
        m_T += _cross(R_WT @ pT[j], f_W)
        f_F -= f_W
        m_F -= _cross(R_WF @ pF[j], f_W)
    return F, f_T, m_T, f_F, m_F


@numba.njit(cache=True)
def _ppoly(x, c, t):
    """scipy PPoly evaluation (extrapolating from the end intervals): c (4, n-1, dims)."""
    n = x.shape[0]
    i = np.searchsorted(x, t, side="right") - 1
    if i < 0:
        i = 0
    elif i > n - 2:
        i = n - 2
    dx = t - x[i]
    out = c[0, i].copy()
    for m in range(1, c.shape[0]):
        out = out * dx + c[m, i]
    return out


@numba.njit(cache=True)
def _pelvis_R(R_DO, c6):
    """pelvis_pose's rotation: R_DO Rz(tilt) Rx(list) Ry(rotation)."""
    c, s = np.cos(c6[3]), np.sin(c6[3])
    rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    c, s = np.cos(c6[4]), np.sin(c6[4])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])
    c, s = np.cos(c6[5]), np.sin(c6[5])
    ry = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])
    return R_DO @ rz @ rx @ ry


@numba.njit(cache=True)
def _rotvec(R):
    """axis * angle of a rotation matrix, as Eigen's AngleAxis(Quaternion(R)) (Drake's ToAngleAxis)."""
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    q = np.empty(4)  # w, x, y, z
    if tr > 0.0:
        t = np.sqrt(tr + 1.0)
        q[0] = 0.5 * t
        t = 0.5 / t
        q[1] = (R[2, 1] - R[1, 2]) * t
        q[2] = (R[0, 2] - R[2, 0]) * t
        q[3] = (R[1, 0] - R[0, 1]) * t
    else:
        i = 0
        if R[1, 1] > R[0, 0]:
            i = 1
        if R[2, 2] > R[i, i]:
            i = 2
        j = (i + 1) % 3
        k = (j + 1) % 3
        t = np.sqrt(R[i, i] - R[j, j] - R[k, k] + 1.0)
        q[1 + i] = 0.5 * t
        t = 0.5 / t
        q[0] = (R[k, j] - R[j, k]) * t
        q[1 + j] = (R[j, i] + R[i, j]) * t
        q[1 + k] = (R[k, i] + R[i, k]) * t
    v = q[1:]
    nv = np.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
    if nv < 2.220446049250313e-16:  # Eigen's epsilon test
        return np.zeros(3)
    ang = 2.0 * np.arctan2(nv, abs(q[0]))
    if q[0] < 0.0:
        return -v / nv * ang
    return v / nv * ang


@numba.njit(cache=True)
def pelvis_marker_kernel(t, t0, t1, R_WP, p_WP, w, v_o, com, R_DO, x, c_p, c_v, c_q, k, d, kr, dr):
    """Pelvis marker wrench (F (3, N, world), tau (3, N·m, world), power (W)) at the pelvis COM.
    R_WP/p_WP: pelvis pose; w/v_o: its angular / origin velocity (world); com: COM in the pelvis
    frame (m); x, c_p, c_v, c_q: spline breakpoints and PPoly coefficients of the desired COM
    position, its velocity and the six pelvis coordinates."""
    t = min(max(t, t0), t1)
    r = R_WP @ com
    p_com = p_WP + r
    v_com = v_o + _cross(w, r)
    dt = 1e-3
    Rd = _pelvis_R(R_DO, _ppoly(x, c_q, t))
    Rd2 = _pelvis_R(R_DO, _ppoly(x, c_q, min(t + dt, t1 + dt)))
    w_des = _rotvec(Rd2 @ Rd.T) / dt
    F = -k * (p_com - _ppoly(x, c_p, t)) - d * (v_com - _ppoly(x, c_v, t))
    tau = -kr * _rotvec(R_WP @ Rd.T) - dr * (w - w_des)
    power = F @ v_com + tau @ w
    return F, tau, power
