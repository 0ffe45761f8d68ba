"""Compiled ligament path (issue #18): the femur–tibia ligament elements as one numba kernel behind
a thin ``LeafSystem`` that reads the plant's state vector and writes the knee joint's generalized
force. SI throughout (m, N, s, rad).

Why this is exact: every element acts between the femur and the tibia only, so the pair of forces
it applies does work only through the relative motion of the two bones, i.e. through the knee
joint's six generalized velocities. The knee is an ``RpyFloatingJoint`` (femur frame F -> tibia
frame M, both rotated by ``JCS_FRAME_ROTATION`` from their bodies, no offset) whose generalized
velocities are w_FM and v_FM expressed in F (Drake's definition), so the generalized force of the
ligaments is [torque about the tibia origin, force] on the tibia, expressed in F. The kernel
computes the tibia pose in the femur from the joint's six positions (no pose or spatial-force
objects per step), and the femur may move (full body): nothing else enters.

The force law is :mod:`knee_drake.laws.ligament`, compiled as it is. Wrapped elements (Lenhart's
MCL ellipsoids, the pCAP cylinder) use ports of :func:`knee_drake.model.wrap_ellipsoid.wrap_path` and
:func:`knee_drake.model.wrap_cylinder.cylinder_wrap_path` (same algorithm, same search and hints; equal
to round-off). The numpy :class:`knee_drake.model.ligaments.LigamentSystem` is the reference the kernel
is tested against (tests/test_ligament_kernel.py).
"""

from __future__ import annotations

import math

import numba
import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from knee_drake.errors import KneeDrakeError
from knee_drake.model.kinematics import JCS_FRAME_ROTATION
from knee_drake.laws.ligament import elastic_energy, ligament_tension
from knee_drake.model.ligament_set import bundle_arrays
from knee_drake.model.joint_kernels import mm as _mm, mtv as _mtv, mv as _mv, rpy_matrix as _rpy
from knee_drake.model.joint_kernels import tibia_pose_in_femur
from knee_drake.model.wrap_kernels import ellipsoid_wrap_local

__all__ = ["CompiledLigamentSystem", "ligament_kernel", "ligament_step", "pack_step_tables", "tree_kernel", "warm_up"]

_tension = numba.njit(cache=True)(ligament_tension)
_energy = numba.njit(cache=True)(elastic_energy)


@numba.njit(cache=True)
def _total_energy(length, slack, k1, k2, eps1):
    return np.sum(_energy(length, slack, k1, k2, eps1))

_WRAP_NONE, _WRAP_ELLIPSOID, _WRAP_CYLINDER = 0, 1, 2
_TWO_PI = 2.0 * np.pi


# ---------------------------------------------------------------------------------------------
# wrap geometry (ports of model.wrap_ellipsoid.wrap_path and model.wrap_cylinder.cylinder_wrap_path)
# ---------------------------------------------------------------------------------------------


@numba.njit(cache=True)
def ellipsoid_wrap(centre, R, semi, P_b, Q_b, hint):
    """``model.wrap_ellipsoid.wrap_path`` compiled (:func:`knee_drake.model.wrap_kernels.ellipsoid_wrap_local`
    in the surface's frame): (length m, T1 in the body frame, new hint rad or NaN)."""
    dq = Q_b - P_b
    straight = math.sqrt(dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2])
    T1, T2 = np.empty(3), np.empty(3)
    wrapped, length, new_hint = ellipsoid_wrap_local(semi, _mtv(R, P_b - centre), _mtv(R, Q_b - centre), hint, T1, T2)
    if not wrapped:
        return straight, Q_b.copy(), hint
    return length, centre + _mv(R, T1), new_hint


@numba.njit(cache=True)
def _arc_side(p2, q2, r, side):
    ap, aq = math.atan2(p2[1], p2[0]), math.atan2(q2[1], q2[0])
    bp = math.acos(r / math.sqrt(p2[0] * p2[0] + p2[1] * p2[1]))
    bq = math.acos(r / math.sqrt(q2[0] * q2[0] + q2[1] * q2[1]))
    th1, th2 = ap + side * bp, aq - side * bq
    return th1, th2, np.mod(side * (th2 - th1), _TWO_PI)


@numba.njit(cache=True)
def cylinder_wrap(centre, R, radius, P_b, Q_b):
    """``model.wrap_cylinder.cylinder_wrap_path`` compiled: (length m, T1 in the body frame)."""
    dq = Q_b - P_b
    straight = math.sqrt(dq[0] * dq[0] + dq[1] * dq[1] + dq[2] * dq[2])
    P = _mtv(R, P_b - centre)
    Q = _mtv(R, Q_b - centre)
    r = radius
    p2 = P[:2].copy()
    q2 = Q[:2].copy()
    d2 = q2 - p2
    dd = d2[0] * d2[0] + d2[1] * d2[1]
    s = 0.0 if dd == 0.0 else min(max(-(p2[0] * d2[0] + p2[1] * d2[1]) / dd, 0.0), 1.0)
    c2 = p2 + s * d2
    if (math.sqrt(p2[0] ** 2 + p2[1] ** 2) <= r or math.sqrt(q2[0] ** 2 + q2[1] ** 2) <= r
            or math.sqrt(c2[0] ** 2 + c2[1] ** 2) >= r):
        return straight, Q_b.copy()
    lp = math.sqrt(p2[0] * p2[0] + p2[1] * p2[1] - r * r)
    lq = math.sqrt(q2[0] * q2[0] + q2[1] * q2[1] - r * r)
    th1, th2, arc = _arc_side(p2, q2, r, 1.0)
    th1m, th2m, arcm = _arc_side(p2, q2, r, -1.0)
    if arcm < arc:  # counter-clockwise first on a tie, as min() in the numpy version
        th1, arc = th1m, arcm
    flat = lp + r * arc + lq
    dz = Q[2] - P[2]
    t1 = np.array([r * math.cos(th1), r * math.sin(th1), P[2] + dz * lp / flat])
    return math.hypot(flat, dz), centre + _mv(R, t1)


# ---------------------------------------------------------------------------------------------
# the kernel
# ---------------------------------------------------------------------------------------------


#: Columns of the kernel's per-element parameter table (``geom``) and flag table (``flags``).
_G_PA, _G_PB, _G_LAW, _G_WC, _G_WR, _G_WS, _G_COLS = 0, 3, 6, 11, 14, 23, 26
_F_TIBIA_A, _F_TIBIA_B, _F_WRAP_KIND, _F_WRAP_ON_B = 0, 1, 2, 3


@numba.njit(cache=True)
def ligament_kernel(x, ints, RJ, geom, flags, hints, out_el, out_body):
    """The compiled ligament step, packed so that the Python call passes 8 arguments (numba's
    dispatch costs ~0.5 µs per argument): ``ints`` = [nq, q0, v0]; ``geom`` (n, 26) = point a,
    point b (m), L0 (m), K1, K2, eps1, c (SI), wrap centre (m), wrap axes (9, row-major), wrap
    size (m); ``flags`` (n, 4) = point a on the tibia, point b on the tibia, wrap kind, wrap on
    b's body; ``hints`` (n) as :func:`_kernel`. Writes ``out_el`` (4, n) = length (m), strain,
    force (N), rate (m/s) and ``out_body`` (24) = tibia pose in the femur (R row-major, p m),
    the joint's generalized force (6), the tibia wrench (6, femur frame)."""
    n = geom.shape[0]
    wrap_R = np.empty((n, 3, 3))
    for i in range(n):
        for a in range(3):
            for b in range(3):
                wrap_R[i, a, b] = geom[i, _G_WR + 3 * a + b]
    wrench = np.empty(6)
    law = np.ascontiguousarray(geom[:, _G_LAW:_G_LAW + 5].T)  # contiguous rows: one compiled law
    R, t, tau = _kernel(x, ints[0], ints[1], ints[2], RJ, flags[:, _F_TIBIA_A] != 0, geom[:, _G_PA:_G_PA + 3],
                        flags[:, _F_TIBIA_B] != 0, geom[:, _G_PB:_G_PB + 3], law[0], law[1], law[2], law[3], law[4],
                        flags[:, _F_WRAP_KIND],
                        flags[:, _F_WRAP_ON_B] != 0, geom[:, _G_WC:_G_WC + 3], wrap_R, geom[:, _G_WS:_G_WS + 3],
                        hints, out_el[0], out_el[1], out_el[2], out_el[3], wrench)
    for a in range(3):
        for b in range(3):
            out_body[3 * a + b] = R[a, b]
        out_body[9 + a] = t[a]
    out_body[12:18] = tau
    out_body[18:24] = wrench


#: Layout of the prepared tables of :func:`pack_step_tables` / :func:`ligament_step`.
_P_NQ, _P_Q0, _P_V0, _P_N = 0, 1, 2, 3


def pack_step_tables(ints, RJ, geom, flags):
    """The constant tables of :func:`ligament_kernel` rearranged once (per system) for
    :func:`ligament_step`: ``fpack`` = RJ (9), then contiguous blocks of n rows: point a (3n),
    point b (3n), law (5 rows of n: L0, K1, K2, eps1, c), wrap centre (3n), wrap axes (9n),
    wrap size (3n); ``ipack`` = [nq, q0, v0, n], then on_tibia_a (n), on_tibia_b (n), wrap kind
    (n), wrap on b (n). SI as :func:`ligament_kernel`."""
    n = geom.shape[0]
    fpack = np.concatenate([np.ascontiguousarray(RJ, dtype=float).reshape(9),
                            geom[:, _G_PA:_G_PA + 3].reshape(-1), geom[:, _G_PB:_G_PB + 3].reshape(-1),
                            geom[:, _G_LAW:_G_LAW + 5].T.reshape(-1), geom[:, _G_WC:_G_WC + 3].reshape(-1),
                            geom[:, _G_WR:_G_WR + 9].reshape(-1), geom[:, _G_WS:_G_WS + 3].reshape(-1)])
    ipack = np.concatenate([np.asarray(ints, dtype=np.int64)[:3], [n],
                            np.asarray(flags, dtype=np.int64).T.reshape(-1)]).astype(np.int64)
    return np.ascontiguousarray(fpack), np.ascontiguousarray(ipack)


@numba.njit(cache=True)
def ligament_step(x, fpack, ipack, hints, out_el, out_body, tau):
    """:func:`ligament_kernel` on the prepared tables of :func:`pack_step_tables` (views only,
    nothing copied or allocated per call but the kernel's own temporaries), writing also the
    plant's whole generalized force ``tau`` (nv; zero but on the knee joint's six velocities).
    The per-step entry of :class:`CompiledLigamentSystem` (7 arguments: numba's dispatch costs
    ~0.3-0.5 µs per argument)."""
    nq, q0, v0, n = ipack[_P_NQ], ipack[_P_Q0], ipack[_P_V0], ipack[_P_N]
    RJ = fpack[0:9].reshape(3, 3)
    o = 9
    pa = fpack[o:o + 3 * n].reshape(n, 3)
    o += 3 * n
    pb = fpack[o:o + 3 * n].reshape(n, 3)
    o += 3 * n
    law = fpack[o:o + 5 * n].reshape(5, n)
    o += 5 * n
    wc = fpack[o:o + 3 * n].reshape(n, 3)
    o += 3 * n
    wR = fpack[o:o + 9 * n].reshape(n, 3, 3)
    o += 9 * n
    ws = fpack[o:o + 3 * n].reshape(n, 3)
    fl = ipack[4:4 + 4 * n].reshape(4, n)
    wrench = out_body[18:24]
    R, t, tau6 = _kernel(x, nq, q0, v0, RJ, fl[0], pa, fl[1], pb, law[0], law[1], law[2], law[3], law[4],
                         fl[2], fl[3], wc, wR, ws, hints, out_el[0], out_el[1], out_el[2], out_el[3], wrench)
    for a in range(3):
        for b in range(3):
            out_body[3 * a + b] = R[a, b]
        out_body[9 + a] = t[a]
    for k in range(len(tau)):
        tau[k] = 0.0
    for k in range(6):
        out_body[12 + k] = tau6[k]
        tau[v0 + k] = tau6[k]


@numba.njit(cache=True)
def _kernel(x, nq, q0, v0, RJ, on_tibia_a, pa, on_tibia_b, pb, slack, k1, k2, eps1, c,
                    wrap_kind, wrap_on_b, wrap_centre, wrap_R, wrap_size, hints,
                    length, strain, force, rate, wrench):
    """Every femur–tibia element at the plant state ``x`` ([q; v]), knee joint at positions
    ``q0..q0+5`` and velocities ``v0..v0+5`` (Grood–Suntay RpyFloatingJoint, frames rotated by
    ``RJ`` from the bodies). Points ``pa``/``pb`` (m, (n,3)) on the tibia where ``on_tibia_*``,
    else on the femur, in their body frames. Law parameters as :func:`ligament_tension` (SI).
    Wrapped elements: ``wrap_kind`` 1 ellipsoid / 2 cylinder on the body of point b
    (``wrap_on_b``) or of point a, ``wrap_centre`` (m), ``wrap_R`` (axes in the body), ``wrap_size``
    (semi-axes, or the radius first, m); ``hints`` (rad, NaN none) are updated in place.
    Writes ``length`` (m), ``strain`` (-), ``force`` (N), ``rate`` (m/s) and ``wrench`` (6: torque
    about the tibia origin N·m, force N, on the tibia, femur frame); returns the tibia pose in the
    femur frame (R, p) and the joint's generalized force (6, N·m and N)."""
    R, t = tibia_pose_in_femur(x, q0, RJ)
    w = _mv(RJ, x[nq + v0:nq + v0 + 3])
    vt = _mv(RJ, x[nq + v0 + 3:nq + v0 + 6])
    n = len(slack)
    u = np.empty((n, 3))
    rb = np.zeros((n, 3))  # tibia points relative to the tibia origin (femur frame), b then a
    ra = np.zeros((n, 3))
    extra = np.zeros(n)
    for i in range(n):
        qa = pa[i]
        qb = pb[i]
        kind = wrap_kind[i]
        if kind != 0:
            # the free end, expressed in the surface body's frame
            surface_on_tibia = on_tibia_b[i] if wrap_on_b[i] else on_tibia_a[i]
            free_p = qa if wrap_on_b[i] else qb
            free_on_tibia = on_tibia_a[i] if wrap_on_b[i] else on_tibia_b[i]
            free_F = _mv(R, free_p) + t if free_on_tibia else free_p
            p_from = _mtv(R, free_F - t) if surface_on_tibia else free_F
            fixed = qb if wrap_on_b[i] else qa
            if kind == 1:
                wl, t1, hints[i] = ellipsoid_wrap(wrap_centre[i], wrap_R[i], wrap_size[i], p_from, fixed, hints[i])
            else:
                wl, t1 = cylinder_wrap(wrap_centre[i], wrap_R[i], wrap_size[i, 0], p_from, fixed)
            dd = t1 - p_from
            extra[i] = wl - math.sqrt(dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2])
            if wrap_on_b[i]:
                qb = t1
            else:
                qa = t1
        # scalar arithmetic from here (small-array temporaries dominate the kernel's time)
        if on_tibia_a[i]:
            for k in range(3):
                ra[i, k] = R[k, 0] * qa[0] + R[k, 1] * qa[1] + R[k, 2] * qa[2]
            xa0, xa1, xa2 = ra[i, 0] + t[0], ra[i, 1] + t[1], ra[i, 2] + t[2]
            va0 = w[1] * ra[i, 2] - w[2] * ra[i, 1] + vt[0]
            va1 = w[2] * ra[i, 0] - w[0] * ra[i, 2] + vt[1]
            va2 = w[0] * ra[i, 1] - w[1] * ra[i, 0] + vt[2]
        else:
            xa0, xa1, xa2 = qa[0], qa[1], qa[2]
            va0 = va1 = va2 = 0.0
        if on_tibia_b[i]:
            for k in range(3):
                rb[i, k] = R[k, 0] * qb[0] + R[k, 1] * qb[1] + R[k, 2] * qb[2]
            xb0, xb1, xb2 = rb[i, 0] + t[0], rb[i, 1] + t[1], rb[i, 2] + t[2]
            vb0 = w[1] * rb[i, 2] - w[2] * rb[i, 1] + vt[0]
            vb1 = w[2] * rb[i, 0] - w[0] * rb[i, 2] + vt[1]
            vb2 = w[0] * rb[i, 1] - w[1] * rb[i, 0] + vt[2]
        else:
            xb0, xb1, xb2 = qb[0], qb[1], qb[2]
            vb0 = vb1 = vb2 = 0.0
        d0, d1, d2 = xa0 - xb0, xa1 - xb1, xa2 - xb2
        L = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / max(L, 1e-12)
        u[i, 0], u[i, 1], u[i, 2] = d0 * inv, d1 * inv, d2 * inv
        length[i] = L + extra[i]
        rate[i] = u[i, 0] * (va0 - vb0) + u[i, 1] * (va1 - vb1) + u[i, 2] * (va2 - vb2)
    tension, eps = _tension(length, rate, slack, k1, k2, eps1, c)
    torque = np.zeros(3)
    f_sum = np.zeros(3)
    for i in range(n):
        strain[i] = eps[i]
        force[i] = tension[i]
        f0, f1, f2 = tension[i] * u[i, 0], tension[i] * u[i, 1], tension[i] * u[i, 2]  # on b; a gets -f
        if on_tibia_b[i]:
            f_sum[0] += f0
            f_sum[1] += f1
            f_sum[2] += f2
            torque[0] += rb[i, 1] * f2 - rb[i, 2] * f1
            torque[1] += rb[i, 2] * f0 - rb[i, 0] * f2
            torque[2] += rb[i, 0] * f1 - rb[i, 1] * f0
        if on_tibia_a[i]:
            f_sum[0] -= f0
            f_sum[1] -= f1
            f_sum[2] -= f2
            torque[0] -= ra[i, 1] * f2 - ra[i, 2] * f1
            torque[1] -= ra[i, 2] * f0 - ra[i, 0] * f2
            torque[2] -= ra[i, 0] * f1 - ra[i, 1] * f0
    wrench[:3] = torque
    wrench[3:] = f_sum
    tau = np.empty(6)
    tau[:3] = _mtv(RJ, torque)
    tau[3:] = _mtv(RJ, f_sum)
    return R, t, tau


@numba.njit(cache=True)
def tree_kernel(x, ints, tree, RJs, geom, flags, hints, out_el, tau, wrench):
    """The ligament step for elements between any bodies of a small tree rooted at the femur (the
    tibia on the knee joint, e.g. the menisci on RpyFloatingJoints from the tibia). ``ints`` = [nq];
    ``tree`` (nb, 3) int = parent body (row; -1 for the femur, row 0), joint position start,
    joint velocity start; ``RJs`` (nb, 3, 3): both joint frames' rotation from their bodies (no
    offsets); ``geom`` as :func:`ligament_kernel`; ``flags`` (n, 4) = body row of point a, body
    row of point b, wrap kind, wrap on b's body. Writes ``out_el`` (4, n) as :func:`ligament_kernel`
    and ADDS each joint's generalized force (N·m, N) into ``tau`` (nv) at its velocity start;
    ``wrench`` (nb, 6) gets each body's wrench (torque about its origin N·m, force N; femur frame).

    Exact for forces between bodies of the tree: the pair of forces of an element does no work
    through the joints the two bodies share (the knee's parents, the knee for tibia–meniscus
    elements), so with every pose and velocity taken relative to the femur, each force's
    generalized force on a joint is J^T f of its point for the joints between the femur and its
    body: [(x - o_child) x f, f] expressed in the joint's parent-side frame."""
    nq = ints[0]
    nb = tree.shape[0]
    n = geom.shape[0]
    Rb = np.zeros((nb, 3, 3))  # body orientation, origin, angular velocity, origin velocity (femur frame)
    ob = np.zeros((nb, 3))
    wb = np.zeros((nb, 3))
    vb = np.zeros((nb, 3))
    RFJ = np.zeros((nb, 3, 3))  # each joint's parent-side frame in the femur frame
    Rb[0] = np.eye(3)
    for k in range(1, nb):
        par, q0, v0 = tree[k, 0], tree[k, 1], tree[k, 2]
        RJ = RJs[k]
        R_PM = _mm(_mm(RJ, _rpy(x[q0], x[q0 + 1], x[q0 + 2])), RJ.T)
        RFJ[k] = _mm(Rb[par], RJ)
        Rb[k] = _mm(Rb[par], R_PM)
        d = _mv(RFJ[k], x[q0 + 3:q0 + 6])
        ob[k] = ob[par] + d
        wb[k] = wb[par] + _mv(RFJ[k], x[nq + v0:nq + v0 + 3])
        w = wb[par]
        vb[k] = vb[par] + np.array([w[1] * d[2] - w[2] * d[1], w[2] * d[0] - w[0] * d[2], w[0] * d[1] - w[1] * d[0]]) \
            + _mv(RFJ[k], x[nq + v0 + 3:nq + v0 + 6])
    length, strain, force, rate = out_el[0], out_el[1], out_el[2], out_el[3]
    law = np.ascontiguousarray(geom[:, _G_LAW:_G_LAW + 5].T)
    xa = np.empty((n, 3))
    xb = np.empty((n, 3))
    u = np.empty((n, 3))
    extra = np.zeros(n)
    for i in range(n):
        ba, bb = flags[i, _F_TIBIA_A], flags[i, _F_TIBIA_B]
        qa = geom[i, _G_PA:_G_PA + 3].copy()
        qb = geom[i, _G_PB:_G_PB + 3].copy()
        kind = flags[i, _F_WRAP_KIND]
        if kind != 0:
            on_b = flags[i, _F_WRAP_ON_B] != 0
            bs, bf = (bb, ba) if on_b else (ba, bb)
            free_p = qa if on_b else qb
            fixed = qb if on_b else qa
            p_from = _mtv(Rb[bs], _mv(Rb[bf], free_p) + ob[bf] - ob[bs])  # the free end in the surface's body
            wR = np.empty((3, 3))
            for a_ in range(3):
                for b_ in range(3):
                    wR[a_, b_] = geom[i, _G_WR + 3 * a_ + b_]
            wc = geom[i, _G_WC:_G_WC + 3].copy()
            ws = geom[i, _G_WS:_G_WS + 3].copy()
            if kind == 1:
                wl, t1, hints[i] = ellipsoid_wrap(wc, wR, ws, p_from, fixed, hints[i])
            else:
                wl, t1 = cylinder_wrap(wc, wR, ws[0], p_from, fixed)
            dd = t1 - p_from
            extra[i] = wl - math.sqrt(dd[0] * dd[0] + dd[1] * dd[1] + dd[2] * dd[2])
            if on_b:
                qb = t1
            else:
                qa = t1
        xa0 = ob[ba, 0] + Rb[ba, 0, 0] * qa[0] + Rb[ba, 0, 1] * qa[1] + Rb[ba, 0, 2] * qa[2]
        xa1 = ob[ba, 1] + Rb[ba, 1, 0] * qa[0] + Rb[ba, 1, 1] * qa[1] + Rb[ba, 1, 2] * qa[2]
        xa2 = ob[ba, 2] + Rb[ba, 2, 0] * qa[0] + Rb[ba, 2, 1] * qa[1] + Rb[ba, 2, 2] * qa[2]
        xb0 = ob[bb, 0] + Rb[bb, 0, 0] * qb[0] + Rb[bb, 0, 1] * qb[1] + Rb[bb, 0, 2] * qb[2]
        xb1 = ob[bb, 1] + Rb[bb, 1, 0] * qb[0] + Rb[bb, 1, 1] * qb[1] + Rb[bb, 1, 2] * qb[2]
        xb2 = ob[bb, 2] + Rb[bb, 2, 0] * qb[0] + Rb[bb, 2, 1] * qb[1] + Rb[bb, 2, 2] * qb[2]
        xa[i, 0], xa[i, 1], xa[i, 2] = xa0, xa1, xa2
        xb[i, 0], xb[i, 1], xb[i, 2] = xb0, xb1, xb2
        ra0, ra1, ra2 = xa0 - ob[ba, 0], xa1 - ob[ba, 1], xa2 - ob[ba, 2]
        rb0, rb1, rb2 = xb0 - ob[bb, 0], xb1 - ob[bb, 1], xb2 - ob[bb, 2]
        # relative point velocity v_a - v_b (v + w x r of each body)
        dv0 = (vb[ba, 0] + wb[ba, 1] * ra2 - wb[ba, 2] * ra1) - (vb[bb, 0] + wb[bb, 1] * rb2 - wb[bb, 2] * rb1)
        dv1 = (vb[ba, 1] + wb[ba, 2] * ra0 - wb[ba, 0] * ra2) - (vb[bb, 1] + wb[bb, 2] * rb0 - wb[bb, 0] * rb2)
        dv2 = (vb[ba, 2] + wb[ba, 0] * ra1 - wb[ba, 1] * ra0) - (vb[bb, 2] + wb[bb, 0] * rb1 - wb[bb, 1] * rb0)
        d0, d1, d2 = xa0 - xb0, xa1 - xb1, xa2 - xb2
        L = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / max(L, 1e-12)
        u[i, 0], u[i, 1], u[i, 2] = d0 * inv, d1 * inv, d2 * inv
        length[i] = L + extra[i]
        rate[i] = u[i, 0] * dv0 + u[i, 1] * dv1 + u[i, 2] * dv2
    tension, eps = _tension(length, rate, law[0], law[1], law[2], law[3], law[4])
    wrench[:] = 0.0
    for i in range(n):
        strain[i] = eps[i]
        force[i] = tension[i]
        for side in range(2):  # b is pulled towards a (+f), a the opposite way
            k = flags[i, _F_TIBIA_B] if side == 0 else flags[i, _F_TIBIA_A]
            t = tension[i] if side == 0 else -tension[i]
            f0, f1, f2 = t * u[i, 0], t * u[i, 1], t * u[i, 2]
            if side == 0:
                r0, r1, r2 = xb[i, 0] - ob[k, 0], xb[i, 1] - ob[k, 1], xb[i, 2] - ob[k, 2]
            else:
                r0, r1, r2 = xa[i, 0] - ob[k, 0], xa[i, 1] - ob[k, 1], xa[i, 2] - ob[k, 2]
            wrench[k, 0] += r1 * f2 - r2 * f1
            wrench[k, 1] += r2 * f0 - r0 * f2
            wrench[k, 2] += r0 * f1 - r1 * f0
            wrench[k, 3] += f0
            wrench[k, 4] += f1
            wrench[k, 5] += f2
    # each joint carries the wrench of its child body and of that body's descendants, about the
    # child's origin (rows are ordered parents first: accumulate from the leaves)
    sub = wrench.copy()
    for k in range(nb - 1, 0, -1):
        par = tree[k, 0]
        if par > 0:
            dd = ob[k] - ob[par]
            fk = sub[k, 3:]
            sub[par, 0] += sub[k, 0] + (dd[1] * fk[2] - dd[2] * fk[1])
            sub[par, 1] += sub[k, 1] + (dd[2] * fk[0] - dd[0] * fk[2])
            sub[par, 2] += sub[k, 2] + (dd[0] * fk[1] - dd[1] * fk[0])
            sub[par, 3:] += fk
        v0 = tree[k, 2]
        tau[v0:v0 + 3] += _mtv(RFJ[k], sub[k, :3])
        tau[v0 + 3:v0 + 6] += _mtv(RFJ[k], sub[k, 3:])


# ---------------------------------------------------------------------------------------------
# the system
# ---------------------------------------------------------------------------------------------


class _KernelState:
    """Cached per-context results (SI): the kernel's output arrays, and views of them: per-element
    ``length``, ``strain``, ``force``, ``rate``; the tibia pose in the femur ``R``, ``p``; the tibia
    ``wrench`` (torque about its origin, force; femur frame); the plant's generalized force ``tau``.
    (Views made on access: Drake deep-copies cache values, which would cut stored views loose.)"""

    __slots__ = ("out_el", "out_body", "tau", "tree_wrench")

    def __init__(self, n: int, nv: int):
        self.tree_wrench = np.zeros((0, 6))  # tree kernel only: per body row (torque about its origin, force)
        self.out_el = np.zeros((4, n))
        self.out_body = np.zeros(24)
        self.out_body[0:9] = np.eye(3).reshape(9)
        self.tau = np.zeros(nv)

    length = property(lambda self: self.out_el[0])
    strain = property(lambda self: self.out_el[1])
    force = property(lambda self: self.out_el[2])
    rate = property(lambda self: self.out_el[3])
    R = property(lambda self: self.out_body[0:9].reshape(3, 3))
    p = property(lambda self: self.out_body[9:12])
    wrench = property(lambda self: self.out_body[18:24])


class CompiledLigamentSystem(LeafSystem):
    """The femur–tibia ligament elements as one compiled kernel (drop-in for
    :class:`knee_drake.model.ligaments.LigamentSystem` where every element joins ``femur`` and ``tibia``).

    Input:   ``state`` (the plant's [q; v], from ``plant.get_state_output_port()``); optional
             ``body_poses`` (only for the ``spatial_forces`` output, which is for analysis).
    Outputs: ``generalized_force`` (plant.num_velocities(); nonzero on the knee joint only; to
             the plant's applied-generalized-force input, summed with other sources by an
             ``Adder``), ``length`` (m), ``strain`` (-), ``force`` (N), ``lengthening_rate`` (m/s),
             ordered as ``bundle_names``, ``elements`` (length, strain, force concatenated, 3n),
             and ``spatial_forces`` (the same forces as
             ``ExternallyAppliedSpatialForce`` on femur and tibia, world frame; not for the plant).
    One kernel call per context and step (a cache entry on the state)."""

    def __init__(self, plant, bundles, joint, femur, tibia, wraps: dict | None = None, children=()):
        """``children``: further bodies as (body, joint) pairs, each on an ``RpyFloatingJoint`` whose
        frames are its parent's and its own body frames (no offsets) and whose parent is the tibia or
        an earlier child (the menisci). With elements on them the system evaluates
        :func:`tree_kernel` (any pair of these bodies); else :func:`ligament_kernel`."""
        super().__init__()
        bundles = list(bundles)
        wraps = dict(wraps or {})
        self.bundles = bundles
        self.wraps = wraps  # bundle name -> wrap surface (model.wrap_cylinder / wrap_ellipsoid)
        self.bundle_names = [b.name for b in bundles]
        if len(set(self.bundle_names)) != len(self.bundle_names):
            raise KneeDrakeError(f"CompiledLigamentSystem: duplicate bundle names in {self.bundle_names}")
        self._index = {name: i for i, name in enumerate(self.bundle_names)}
        n = len(bundles)
        self._n = n
        femur_name, tibia_name = femur.name(), tibia.name()
        # body rows: 0 femur, 1 tibia, then the children; (parent row, joint q start, v start) each
        self._rows = {femur_name: 0, tibia_name: 1}
        self._row_bodies = [femur, tibia]
        tree = [(-1, 0, 0), (0, int(joint.position_start()), int(joint.velocity_start()))]
        RJs = [np.eye(3), np.ascontiguousarray(JCS_FRAME_ROTATION.matrix())]
        for body, child_joint in children:
            parent = child_joint.parent_body().name()
            if (child_joint.type_name() != "rpy_floating" or parent not in self._rows
                    or child_joint.child_body().index() != body.index()
                    or not child_joint.frame_on_parent().GetFixedPoseInBodyFrame().IsExactlyIdentity()
                    or not child_joint.frame_on_child().GetFixedPoseInBodyFrame().IsExactlyIdentity()):
                raise KneeDrakeError(f"CompiledLigamentSystem: body '{body.name()}' must hang on an RpyFloatingJoint "
                                     f"without frame offsets from the tibia or an earlier child")
            self._rows[body.name()] = len(tree)
            self._row_bodies.append(body)
            tree.append((self._rows[parent], int(child_joint.position_start()), int(child_joint.velocity_start())))
            RJs.append(np.eye(3))

        def row(b, body):
            if body not in self._rows:
                raise KneeDrakeError(f"bundle {b.name}: body '{body}' is none of {sorted(self._rows)}: the compiled "
                                     "ligament path handles elements between these bodies only "
                                     "(knee.force_backend: numpy handles any bodies)")
            return self._rows[body]

        self._row_a = np.array([row(b, b.body_a) for b in bundles], dtype=np.int64)
        self._row_b = np.array([row(b, b.body_b) for b in bundles], dtype=np.int64)
        # the femur–tibia kernel unless an element touches a child body
        self._is_tree = bool(n and max(self._row_a.max(), self._row_b.max()) > 1)
        self._tree = np.array(tree, dtype=np.int64)
        self._RJs = np.ascontiguousarray(np.array(RJs))
        self._tree_wrench = np.zeros((len(tree), 6))
        self._on_tibia_a = self._row_a == 1
        self._on_tibia_b = self._row_b == 1
        self._pa, self._pb, self._slack, self._k1, self._k2, self._eps1, self._c = bundle_arrays(bundles)
        self._wrap_kind = np.zeros(n, dtype=np.int64)
        self._wrap_on_b = np.zeros(n, dtype=np.bool_)
        self._wrap_centre = np.zeros((n, 3))
        self._wrap_R = np.tile(np.eye(3), (n, 1, 1))
        self._wrap_size = np.ones((n, 3))
        from knee_drake.model.wrap_cylinder import Cylinder
        from knee_drake.model.wrap_ellipsoid import Ellipsoid

        for name, surface in wraps.items():
            if name not in self._index:
                raise KneeDrakeError(f"CompiledLigamentSystem: wrap for unknown bundle {name!r}")
            i = self._index[name]
            b = bundles[i]
            if surface.body == b.body_b:
                self._wrap_on_b[i] = True
            elif surface.body != b.body_a:
                raise KneeDrakeError(f"bundle {b.name}: wrap surface {surface.name} is on {surface.body!r}, "
                                     f"neither the bundle's body_a {b.body_a!r} nor body_b {b.body_b!r}")
            if isinstance(surface, Ellipsoid):
                self._wrap_kind[i] = _WRAP_ELLIPSOID
                self._wrap_size[i] = surface.semi_axes_m
            elif isinstance(surface, Cylinder):
                self._wrap_kind[i] = _WRAP_CYLINDER
                self._wrap_size[i, 0] = surface.radius_m
            else:
                raise KneeDrakeError(f"bundle {name}: unknown wrap surface type {type(surface).__name__}")
            self._wrap_centre[i] = surface.centre_m
            self._wrap_R[i] = surface.R
        self._geom = np.zeros((n, _G_COLS))
        self._geom[:, _G_PA:_G_PA + 3] = self._pa
        self._geom[:, _G_PB:_G_PB + 3] = self._pb
        for j, col in enumerate((self._slack, self._k1, self._k2, self._eps1, self._c)):
            self._geom[:, _G_LAW + j] = col
        self._geom[:, _G_WC:_G_WC + 3] = self._wrap_centre
        self._geom[:, _G_WR:_G_WR + 9] = self._wrap_R.reshape(n, 9)
        self._geom[:, _G_WS:_G_WS + 3] = self._wrap_size
        self._law = np.ascontiguousarray(self._geom[:, _G_LAW:_G_LAW + 5].T)
        # point a's / b's body: on the tibia (1) or the femur (0), or in the tree kernel the body row
        self._flags = np.column_stack([self._row_a, self._row_b, self._wrap_kind,
                                       self._wrap_on_b]).astype(np.int64).reshape(n, 4)
        # The ellipsoid search's plane angle per element (rad, NaN = none yet), carried from one
        # evaluation to the next exactly as LigamentSystem's _wrap_hint.
        self._hints = np.full(n, np.nan)
        self._nq = int(plant.num_positions())
        self._nv = int(plant.num_velocities())
        self._q0 = int(joint.position_start())
        self._v0 = int(joint.velocity_start())
        self._RJ = np.ascontiguousarray(JCS_FRAME_ROTATION.matrix())
        self._ints = np.array([self._nq, self._q0, self._v0], dtype=np.int64)
        self._fpack, self._ipack = pack_step_tables(self._ints, self._RJ, self._geom, self._flags)
        self._femur_index = int(femur.index())
        self._tibia_index = int(tibia.index())
        self._state_port = self.DeclareVectorInputPort("state", self._nq + self._nv)
        self._poses_port = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        nv = self._nv
        state_ticket = {self._state_port.ticket()}
        # The stepping path: one callback per step, the kernel writing the knee's generalized force
        # straight into the output (Drake caches the port's value per context).
        self._tau6 = np.zeros(6)
        self._scratch = _KernelState(n, 6)
        self.DeclareVectorOutputPort("generalized_force", BasicVector(nv), self._calc_generalized_force,
                                     prerequisites_of_calc=state_ticket)
        # Per-element results: a separate cache entry, computed only when a logger, monitor or
        # analysis evaluates one of these outputs (the search hints of wrapped elements are read,
        # not advanced, there: the stepping path owns them).
        self._cache = self.DeclareCacheEntry(
            "ligament_state", ValueProducer(allocate=lambda: AbstractValue.Make(_KernelState(n, nv)),
                                            calc=self._calc_state), state_ticket)
        prereq = {self._cache.ticket()}
        for port_name, attr in (("length", "length"), ("strain", "strain"),
                                ("force", "force"), ("lengthening_rate", "rate")):
            self.DeclareVectorOutputPort(port_name, BasicVector(n), self._make_vector_calc(attr),
                                         prerequisites_of_calc=prereq)
        # length (m), strain, force (N) in one vector (3n): one logger and one callback per sample
        self.DeclareVectorOutputPort("elements", BasicVector(3 * n), self._calc_elements, prerequisites_of_calc=prereq)
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_spatial_forces,
                                       prerequisites_of_calc={self._cache.ticket(), self._poses_port.ticket()})

    # -- public helpers (as LigamentSystem) -------------------------------------------------
    def index(self, name: str) -> int:
        """Position of bundle ``name`` in the output vectors."""
        try:
            return self._index[name]
        except KeyError:
            raise KneeDrakeError(f"unknown bundle {name!r}; known: {', '.join(self.bundle_names)}") from None

    def get_state_input_port(self):
        return self._state_port

    def get_generalized_force_output_port(self):
        return self.GetOutputPort("generalized_force")

    def get_spatial_forces_output_port(self):
        """The analysis output (forces on femur and tibia, world frame; not for the plant)."""
        return self.GetOutputPort("spatial_forces")

    def strain_energy(self, context) -> float:
        """Elastic strain energy (J) of all elements at this context (the law's integral,
        :func:`knee_drake.laws.ligament.elastic_energy`, compiled)."""
        if self._n == 0:
            return 0.0
        law = self._law
        return float(_total_energy(self._cache.Eval(context).out_el[0], law[0], law[1], law[2], law[3]))

    def eval_state(self, context) -> _KernelState:
        """The cached per-context results (length, strain, force, rate arrays, SI)."""
        return self._cache.Eval(context)

    def reset_wrap_hints(self):
        """Forget the ellipsoid search hints (the next evaluation searches all planes)."""
        self._hints[:] = np.nan

    # -- computation -------------------------------------------------------------------------
    def _calc_generalized_force(self, context, output):
        # The whole per-step Python: one state read, one view of the output vector, one compiled
        # call on the tables prepared in __init__ (which writes every entry of the output).
        if self._n == 0:
            output.SetZero()
            return
        st = self._scratch
        if self._is_tree:
            tau = output.get_mutable_value()
            tau[:] = 0.0
            tree_kernel(self._state_port.Eval(context), self._ints, self._tree, self._RJs, self._geom, self._flags,
                        self._hints, st.out_el, tau, self._tree_wrench)
            return
        # EvalBasicVector().get_value(): a read-only view of the plant's state output (Eval copies)
        ligament_step(self._state_port.EvalBasicVector(context).get_value(), self._fpack, self._ipack, self._hints, st.out_el, st.out_body,
                      output.get_mutable_value())

    def _calc_state(self, context, abstract_value):
        st = abstract_value.get_mutable_value()
        if self._n == 0:
            return
        hints = self._hints.copy()
        if self._is_tree:
            st.tau[:] = 0.0
            st.tree_wrench = np.zeros_like(self._tree_wrench)
            tree_kernel(self._state_port.Eval(context), self._ints, self._tree, self._RJs, self._geom, self._flags,
                        hints, st.out_el, st.tau, st.tree_wrench)
            return
        ligament_step(self._state_port.EvalBasicVector(context).get_value(), self._fpack, self._ipack, hints, st.out_el, st.out_body, st.tau)

    def _make_vector_calc(self, attr):
        def calc(context, output):
            output.SetFromVector(getattr(self._cache.Eval(context), attr))
        return calc

    def _calc_elements(self, context, output):
        # rows 0-2 of the (4, n) C-ordered table: length, strain, force, one contiguous block
        output.SetFromVector(self._cache.Eval(context).out_el[:3].reshape(-1))

    def _calc_spatial_forces(self, context, output):
        st = self._cache.Eval(context)
        X_WF = self._poses_port.Eval(context)[self._femur_index]
        R_WF = X_WF.rotation().matrix()
        if self._is_tree:
            out = []
            for k, body in enumerate(self._row_bodies):
                bi = int(body.index())
                if bi == 0 or not np.any(self._flags[:, :2] == k):
                    continue
                ext = ExternallyAppliedSpatialForce()
                ext.body_index = BodyIndex(bi)
                ext.p_BoBq_B = np.zeros(3)
                ext.F_Bq_W = SpatialForce(R_WF @ st.tree_wrench[k, :3], R_WF @ st.tree_wrench[k, 3:])
                out.append(ext)
            output.set_value(out)
            return
        torque_T, force_T = st.wrench[:3], st.wrench[3:]
        # the femur gets the opposite force, its moment about the femur origin
        torque_F = -(torque_T + np.cross(st.p, force_T))
        out = []
        for bi, tq, f in ((self._femur_index, torque_F, -force_T), (self._tibia_index, torque_T, force_T)):
            if bi == 0:
                continue
            ext = ExternallyAppliedSpatialForce()
            ext.body_index = BodyIndex(bi)
            ext.p_BoBq_B = np.zeros(3)
            ext.F_Bq_W = SpatialForce(R_WF @ tq, R_WF @ f)
            out.append(ext)
        output.set_value(out)


def warm_up() -> None:
    """Compile (or load from numba's cache) every kernel path once: a straight, an ellipsoid-wrapped
    and a cylinder-wrapped element at a dummy state."""
    n = 3
    geom = np.zeros((n, _G_COLS))
    geom[:, _G_PA:_G_PA + 3] = [[0.0, 0.0, 0.01], [0.01, -0.03, 0.02], [-0.02, 0.0, 0.0]]
    geom[:, _G_PB:_G_PB + 3] = [[0.0, -0.04, 0.01], [0.0, -0.06, 0.02], [-0.02, -0.03, 0.0]]
    geom[:, _G_LAW:_G_LAW + 5] = [0.03, 1e6, 1e4, 0.03, 0.0]
    geom[:, _G_WR:_G_WR + 9] = np.eye(3).reshape(9)
    geom[:, _G_WS:_G_WS + 3] = 0.01
    flags = np.array([[0, 1, 0, 1], [0, 1, 1, 1], [0, 1, 2, 1]], dtype=np.int64)
    out_el = np.zeros((4, n))
    ligament_kernel(np.zeros(12), np.array([6, 0, 0], dtype=np.int64), np.eye(3), geom, flags,
                    np.full(n, np.nan), out_el, np.zeros(24))
    fpack, ipack = pack_step_tables(np.array([6, 0, 0], dtype=np.int64), np.eye(3), geom, flags)
    x = np.zeros(12)
    x.setflags(write=False)  # the systems pass a read-only view of the state (its own specialisation)
    ligament_step(x, fpack, ipack, np.full(n, np.nan), out_el, np.zeros(24), np.zeros(6))
    law = np.ascontiguousarray(geom[:, _G_LAW:_G_LAW + 5].T)
    _total_energy(out_el[0], law[0], law[1], law[2], law[3])
