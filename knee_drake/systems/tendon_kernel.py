"""Compiled tendon path (issue #18): the patellar tendon (3 elements, tibia -> patella) and the
quadriceps tendon (3 elements wrapping the groove cylinder to the quadriceps bar) of
:class:`knee_drake.systems.tendons.TendonSystem` as one numba kernel that reads the plant's state
vector and writes the generalized forces of the knee joint and the patellofemoral joint. SI units.

Why this is exact: the tibia hangs on the knee joint and the patella on its RpyFloatingJoint, both
from the femur; every pose and velocity is taken relative to the femur, and a force f at a point x
of the tibia (patella) has the generalized force [(x - o) x f, f] on that body's joint, expressed in
the joint's femur-side frame (o the body's origin; the joints' child frames are rotated from the
bodies, not offset). The patellar tendon's pair of forces (tibia, patella) does no work through the
femur's own motion, and neither does the quadriceps tendon's: the reference ``TendonSystem`` puts the
opposite of the QT force on the patella on the femur at the same point (the muscles' origin and the
groove are on the femur), a balanced pair. So the generalized force is zero on every coordinate
above the femur and the kernel is exact with the femur welded (the knee alone) or moving (the full
body; tests/test_tendon_kernel.py checks both against J^T F of the reference's spatial forces).

The law and the path geometry are those of :mod:`knee_drake.model.patellofemoral` (``qt_paths``,
``solve_bar``), ported; the numpy ``TendonSystem`` is the reference (tests/test_tendon_kernel.py).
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
from knee_drake.model.patellofemoral import TENDON_NAMES, PatellofemoralData, qt_slack_lengths
from knee_drake.systems.tendons import PatellarTendonSlack, QuadricepsForce
from knee_drake.model.joint_kernels import cross3 as _cross, mm as _mm, mtv as _mtv, mv as _mv, rpy_matrix as _rpy

__all__ = ["CompiledTendonSystem", "CompiledQuadricepsForce", "tendon_kernel", "quadriceps_kernel"]


@numba.njit(cache=True)
def tendon_kernel(x, ints, frames, pt_pat, pt_tib, qt_pat, par, F_quad, slack_scale, out_el, out_gen, out_body):
    """One evaluation. ``ints`` = [nq, knee q start, knee v start, pf q start, pf v start];
    ``frames`` (4, 3, 3): the knee joint frames' rotation RJ, the patellofemoral joint's femur-side
    frame rotation (in the femur) and its patella-side frame rotation (in the patella), and row 0 of
    frames[3] = that femur-side frame's origin (m, femur frame). Attachments (3, 3) m in the body
    frames: ``pt_pat``, ``pt_tib`` (PT), ``qt_pat`` (QT). ``par`` = [PT stiffness N/m, PT damping
    N·s/m, QT stiffness N/m, groove centre x, y (m, femur), groove radius (m), PT reference
    lengths (3, m), QT slack lengths (3, m)]. ``F_quad`` N, ``slack_scale`` (PT slack / reference).
    Writes ``out_el`` (3, 6) = length (m), force (N), QT wrapped (first 3); ``out_gen`` (12) = the
    knee joint's then the patellofemoral joint's generalized force; ``out_body`` (2, 6) = the
    patella's and the tibia's wrench (torque about the body origin N·m, force N; femur frame)."""
    nq, qk, vk, qp, vp = ints[0], ints[1], ints[2], ints[3], ints[4]
    RJ, RFp, RPp = frames[0], frames[1], frames[2]
    o_pf = frames[3, 0]
    # tibia and patella poses and velocities in the femur frame
    R_t = _mm(_mm(RJ, _rpy(x[qk], x[qk + 1], x[qk + 2])), RJ.T)
    o_t = _mv(RJ, x[qk + 3:qk + 6])
    w_t = _mv(RJ, x[nq + vk:nq + vk + 3])
    v_t = _mv(RJ, x[nq + vk + 3:nq + vk + 6])
    R_p = _mm(_mm(RFp, _rpy(x[qp], x[qp + 1], x[qp + 2])), RPp.T)
    o_p = o_pf + _mv(RFp, x[qp + 3:qp + 6])
    w_p = _mv(RFp, x[nq + vp:nq + vp + 3])
    v_p = _mv(RFp, x[nq + vp + 3:nq + vp + 6])
    k_pt, c_pt, k_qt, cx, cy, Rw = par[0], par[1], par[2], par[3], par[4], par[5]
    tq_t = np.zeros(3)  # tibia: torque about its origin, force
    f_t = np.zeros(3)
    tq_p = np.zeros(3)
    f_p = np.zeros(3)
    for i in range(3):  # patellar tendon
        rA = _mv(R_p, pt_pat[i])
        rB = _mv(R_t, pt_tib[i])
        d = (o_p + rA) - (o_t + rB)
        dv = (v_p + _cross(w_p, rA)) - (v_t + _cross(w_t, rB))
        L = math.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        u = d / L
        rate = u[0] * dv[0] + u[1] * dv[1] + u[2] * dv[2]
        slack = slack_scale * par[6 + i]
        f = 0.0
        if L > slack:
            f = k_pt * (L - slack)
            if rate > 0.0:
                f = f + c_pt * rate
        out_el[0, i] = L
        out_el[1, i] = f
        fa = -f * u  # on the patella; the tibia gets -fa
        f_p += fa
        tq_p += _cross(rA, fa)
        f_t -= fa
        tq_t -= _cross(rB, fa)
    # quadriceps tendon: sagittal wrap on the groove circle to the bar (model.patellofemoral.qt_paths)
    offset = np.empty(3)
    dirs = np.zeros((3, 3))
    rQs = np.empty((3, 3))
    for i in range(3):
        rQ = _mv(R_p, qt_pat[i])
        rQs[i] = rQ
        px, py = o_p[0] + rQ[0], o_p[1] + rQ[1]
        dx, dy = px - cx, py - cy
        dist = max(math.hypot(dx, dy), Rw * (1.0 + 1e-12))
        alpha = math.atan2(dy, dx)
        phi_t = alpha + math.acos(Rw / dist)
        wrapped = phi_t < 0.0
        seg = math.sqrt(dist * dist - Rw * Rw)
        out_el[2, i] = 1.0 if wrapped else 0.0
        if wrapped:
            offset[i] = seg + -Rw * phi_t - cy
            if seg > 1e-6:
                dirs[i, 0] = (cx + Rw * math.cos(phi_t) - px) / seg
                dirs[i, 1] = (cy + Rw * math.sin(phi_t) - py) / seg
            else:  # on (or inside) the cylinder: along the circle's tangent
                dirs[i, 0] = -math.sin(alpha)
                dirs[i, 1] = math.cos(alpha)
        else:
            offset[i] = -py
            dirs[i, 1] = 1.0
    # the massless bar (model.patellofemoral.solve_bar): sum k max(0, Y - e_i) = F
    e = np.empty(3)
    for i in range(3):
        e[i] = par[9 + i] - offset[i]
    F = max(F_quad, 0.0)
    es = np.sort(e)
    Y = es[0]
    csum = 0.0
    for m in range(1, 4):
        csum += es[m - 1]
        Y = (F / k_qt + csum) / m
        if m == 3 or Y <= es[m]:
            break
    for i in range(3):
        f = k_qt * max(Y - e[i], 0.0)
        out_el[0, 3 + i] = Y + offset[i]
        out_el[1, 3 + i] = f
        fq = f * dirs[i]
        f_p += fq
        tq_p += _cross(rQs[i], fq)
    out_gen[0:3] = _mtv(RJ, tq_t)
    out_gen[3:6] = _mtv(RJ, f_t)
    out_gen[6:9] = _mtv(RFp, tq_p)
    out_gen[9:12] = _mtv(RFp, f_p)
    out_body[0, :3] = tq_p
    out_body[0, 3:] = f_p
    out_body[1, :3] = tq_t
    out_body[1, 3:] = f_t


class _State:
    """Per-context analysis results: ``length`` (m, 6), ``force`` (N, 6), ``wrapped`` (3),
    ``pt_total`` (N, |PT force on the patella|), ``qt_force_on_patella_W`` (N, world),
    ``spatial_forces`` (patella, tibia; world)."""

    __slots__ = ("out_el", "out_gen", "out_body", "spatial_forces", "pt_total", "qt_force_on_patella_W")

    def __init__(self):
        self.out_el = np.zeros((3, 6))
        self.out_gen = np.zeros(12)
        self.out_body = np.zeros((2, 6))
        self.spatial_forces = []
        self.pt_total = 0.0
        self.qt_force_on_patella_W = np.zeros(3)

    length = property(lambda self: self.out_el[0])
    force = property(lambda self: self.out_el[1])
    wrapped = property(lambda self: self.out_el[2, :3])


class CompiledTendonSystem(PatellarTendonSlack, LeafSystem):
    """Drop-in for :class:`knee_drake.systems.tendons.TendonSystem` (the femur welded or moving).
    Inputs: ``state`` (the plant's [q; v]), ``quadriceps_force`` (N, 1-vector),
    ``body_poses`` (for the analysis outputs only). Numeric parameter 0: the PT slack scale.
    Outputs: ``generalized_force`` (plant.num_velocities(); nonzero on the knee and patellofemoral
    joints; to the plant's applied generalized force), ``length`` (m, 6), ``force`` (N, 6),
    ``qt_wrapped`` (3) as TendonSystem, and ``spatial_forces`` (the same forces on patella and
    tibia, world; for analysis, not for the plant)."""

    def __init__(self, plant, femur, tibia, patella, knee_joint, pf_joint, data: PatellofemoralData,
                 pt_slack_scale: float):
        super().__init__()
        if not (math.isfinite(pt_slack_scale) and pt_slack_scale > 0):
            raise KneeDrakeError(f"patellar tendon: slack scale must be > 0, got {pt_slack_scale}")
        for what, k in (("patellar tendon stiffness", data.pt_k_N_per_m), ("quadriceps tendon stiffness", data.qt_k_N_per_m)):
            if not (math.isfinite(k) and k > 0):
                raise KneeDrakeError(f"{what} must be > 0 N/mm, got {k / 1e3}")
        for j, parent, child in ((knee_joint, femur, tibia), (pf_joint, femur, patella)):
            if (j.parent_body().index() != femur.index() or j.child_body().index() != child.index()
                    or j.type_name() != "rpy_floating"
                    or np.any(j.frame_on_child().GetFixedPoseInBodyFrame().translation() != 0.0)):
                raise KneeDrakeError(f"CompiledTendonSystem: joint {j.name()} must be an RpyFloatingJoint from "
                                     f"{femur.name()} to {child.name()} without a child-side offset")
        RJ = knee_joint.frame_on_parent().GetFixedPoseInBodyFrame()
        if (np.any(RJ.translation() != 0.0)
                or np.any(RJ.rotation().matrix() != knee_joint.frame_on_child().GetFixedPoseInBodyFrame().rotation().matrix())):
            raise KneeDrakeError("CompiledTendonSystem: the knee joint's frames must be equally rotated, not offset")
        self.data = data
        self.names = list(TENDON_NAMES)
        self._if, self._it, self._ip = int(femur.index()), int(tibia.index()), int(patella.index())
        self._L_ref = data.pt_reference_lengths_m()
        X_Fpf = pf_joint.frame_on_parent().GetFixedPoseInBodyFrame()
        self._frames = np.zeros((4, 3, 3))
        self._frames[0] = RJ.rotation().matrix()
        self._frames[1] = X_Fpf.rotation().matrix()
        self._frames[2] = pf_joint.frame_on_child().GetFixedPoseInBodyFrame().rotation().matrix()
        self._frames[3, 0] = X_Fpf.translation()
        self._pt_pat = np.ascontiguousarray(data.pt_patella_m, float)
        self._pt_tib = np.ascontiguousarray(data.pt_tibia_m, float)
        self._qt_pat = np.ascontiguousarray(data.qt_patella_m, float)
        self._par = np.concatenate([[data.pt_k_N_per_m, data.pt_damping_N_s_per_m, data.qt_k_N_per_m],
                                    np.asarray(data.wrap_centre_m, float)[:2], [data.wrap_radius_m],
                                    self._L_ref, qt_slack_lengths(data)]).astype(float)
        nq, nv = int(plant.num_positions()), int(plant.num_velocities())
        self._nv = nv
        self._ints = np.array([nq, knee_joint.position_start(), knee_joint.velocity_start(),
                               pf_joint.position_start(), pf_joint.velocity_start()], dtype=np.int64)
        self._vk, self._vp = int(knee_joint.velocity_start()), int(pf_joint.velocity_start())
        self._state = self.DeclareVectorInputPort("state", nq + nv)
        self._quad = self.DeclareVectorInputPort("quadriceps_force", 1)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._param = self.DeclareNumericParameter(BasicVector([float(pt_slack_scale)]))
        tickets = {self._state.ticket(), self._quad.ticket(), self.all_parameters_ticket()}
        self._scratch = _State()
        self.DeclareVectorOutputPort("generalized_force", BasicVector(nv), self._calc_generalized_force,
                                     prerequisites_of_calc=tickets)
        self._cache = self.DeclareCacheEntry(
            "tendon_state", ValueProducer(allocate=lambda: AbstractValue.Make(_State()), calc=self._calc), tickets)
        prereq = {self._cache.ticket()}
        for name, n in (("length", 6), ("force", 6), ("qt_wrapped", 3)):
            attr = {"qt_wrapped": "wrapped"}.get(name, name)
            self.DeclareVectorOutputPort(name, BasicVector(n), self._vector_calc(attr), prerequisites_of_calc=prereq)
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_spatial_forces,
                                       prerequisites_of_calc={self._cache.ticket(), self._poses.ticket()})

    def _vector_calc(self, attr):
        def calc(context, output):
            output.SetFromVector(getattr(self._cache.Eval(context), attr))
        return calc

    # -- helpers (as TendonSystem) ---------------------------------------------------------------
    def eval_state(self, context) -> _State:
        """The cached per-context results (``length``, ``force``, ``wrapped``, ``pt_total``,
        ``qt_force_on_patella_W`` (world; needs ``body_poses`` connected))."""
        st = self._cache.Eval(context)
        pt_on_patella = -st.out_body[1, 3:]
        st.pt_total = float(np.linalg.norm(pt_on_patella))
        if self._poses.HasValue(context):
            R_WF = self._poses.Eval(context)[self._if].rotation().matrix()
            st.qt_force_on_patella_W = R_WF @ (st.out_body[0, 3:] - pt_on_patella)
        return st

    # -- computation -----------------------------------------------------------------------------
    def _run(self, context, st):
        tendon_kernel(self._state.Eval(context), self._ints, self._frames, self._pt_pat, self._pt_tib, self._qt_pat,
                      self._par, float(self._quad.Eval(context)[0]), self.pt_slack_scale(context),
                      st.out_el, st.out_gen, st.out_body)

    def _calc_generalized_force(self, context, output):
        tau = output.get_mutable_value()
        tau[:] = 0.0
        st = self._scratch
        self._run(context, st)
        tau[self._vk:self._vk + 6] = st.out_gen[:6]
        tau[self._vp:self._vp + 6] = st.out_gen[6:]

    def _calc(self, context, value):
        self._run(context, value.get_mutable_value())

    def _calc_spatial_forces(self, context, output):
        st = self._cache.Eval(context)
        R_WF = self._poses.Eval(context)[self._if].rotation().matrix()
        out = []
        for row, bi in ((0, self._ip), (1, self._it)):
            ext = ExternallyAppliedSpatialForce()
            ext.body_index = BodyIndex(bi)
            ext.p_BoBq_B = np.zeros(3)
            ext.F_Bq_W = SpatialForce(R_WF @ st.out_body[row, :3], R_WF @ st.out_body[row, 3:])
            out.append(ext)
        output.set_value(out)


# ------------------------------------------------------------------------------------------------
# the quadriceps forcing function, compiled
# ------------------------------------------------------------------------------------------------
_Q_NONE, _Q_POLY, _Q_LINEAR, _Q_PCHIP = 0, 1, 2, 3


@numba.njit(cache=True)
def quadriceps_kernel(t, flexion_rad, fpar, x, f, coef):
    """The quadriceps force (N) of :class:`knee_drake.model.patellofemoral.QuadricepsProfile` at time
    ``t`` (s) and knee flexion ``flexion_rad``: ``fpar`` = [kind (0 none, 1 polynomial, 2 linear, 3
    pchip), mode (0 time, 1 flexion), t_start (s), u0, u scale (polynomial)], ``x`` the table's
    abscissae (s or deg), ``f`` its forces (N), ``coef`` the polynomial's coefficients (highest power
    first, as np.polyfit) or the pchip pieces (4, n - 1; scipy's PPoly ``c``). The same arithmetic
    as the profile (np.polyval's Horner scheme, np.interp's slope form, PPoly's power sum); end values
    hold outside."""
    kind = int(fpar[0])
    if kind == _Q_NONE:
        return 0.0
    if fpar[1] == 1.0:
        u = math.degrees(flexion_rad)
    else:
        u = max(t - fpar[2], 0.0)
    n = x.shape[0]
    xc = min(max(u, x[0]), x[n - 1])
    if kind == _Q_POLY:
        y = (xc - fpar[3]) / fpar[4]
        val = 0.0
        for k in range(coef.shape[1]):
            val = val * y + coef[0, k]
    else:
        j = 0  # the piece: x[j] <= xc < x[j + 1] (the last piece at the right end)
        while j < n - 2 and xc >= x[j + 1]:
            j += 1
        if kind == _Q_LINEAR:
            if xc == x[n - 1]:
                val = f[n - 1]
            else:
                val = (f[j + 1] - f[j]) / (x[j + 1] - x[j]) * (xc - x[j]) + f[j]
        else:
            dx = xc - x[j]  # scipy PPoly's sum from the lowest power up
            val, z = 0.0, 1.0
            for k in range(coef.shape[0] - 1, -1, -1):
                val += coef[k, j] * z
                z *= dx
    return max(val, 0.0)


def quadriceps_tables(profile, t_start_s: float):
    """(fpar, x, f, coef) of ``profile`` (a QuadricepsProfile or None) for :func:`quadriceps_kernel`."""
    if profile is None:
        return np.zeros(5), np.zeros(2), np.zeros(2), np.zeros((1, 1))
    kind = {"polynomial": _Q_POLY, "linear": _Q_LINEAR, "pchip": _Q_PCHIP}[profile.interpolation]
    u0 = us = 0.0
    if kind == _Q_POLY:
        u0, us = profile._u0, profile._us
        coef = np.asarray(profile._poly, float).reshape(1, -1)
    elif kind == _Q_PCHIP:
        pp = profile._pchip
        if not np.array_equal(pp.x, profile.x):
            raise KneeDrakeError("quadriceps table: the pchip pieces do not match the table")
        coef = np.asarray(pp.c, float)
    else:
        coef = np.zeros((1, 1))
    fpar = np.array([kind, 1.0 if profile.mode == "flexion" else 0.0, float(t_start_s), u0, us])
    return (fpar, np.ascontiguousarray(profile.x, float), np.ascontiguousarray(profile.force, float),
            np.ascontiguousarray(coef))


class CompiledQuadricepsForce(QuadricepsForce):
    """:class:`knee_drake.systems.tendons.QuadricepsForce` (same ports and methods) whose output is
    one compiled call (:func:`quadriceps_kernel`) on tables packed at :meth:`set_profile`; the
    Python ``force_at`` stays the reference (tests/test_tendon_kernel.py)."""

    def __init__(self, plant, flexion_q_index: int, profile=None, t_start_s: float = 0.0):
        super().__init__(plant, flexion_q_index, profile, t_start_s)
        self._tables = quadriceps_tables(profile, t_start_s)

    def set_profile(self, profile, t_start_s: float = 0.0):
        super().set_profile(profile, t_start_s)
        self._tables = quadriceps_tables(profile, t_start_s)

    def _calc(self, context, output):
        fpar, x, f, coef = self._tables
        flex = self._state.EvalBasicVector(context).get_value()[self._iq] if fpar[1] == 1.0 else 0.0
        output.get_mutable_value()[0] = quadriceps_kernel(context.get_time(), flex, fpar, x, f, coef)
