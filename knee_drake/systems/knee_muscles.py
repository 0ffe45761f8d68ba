"""Forces standing in for the muscles that cross the knee in gait: the knee muscles as LifeMOD-style
trained length servos (``KneeMuscles``) and a central compressive co-contraction
(``KneeCocontraction``), both between the detailed knee's femur and tibia. SI units (m, N);
the muscle lines are in :data:`knee_drake.gait.detailed_knee.KNEE_MUSCLES`."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem

from knee_drake.model.kinematics import JCS_AXES
from knee_drake.systems.gait_kernel import knee_muscle_kernel


def _jcs_flexion(R_FT) -> float:
    """JCS flexion (rad) of one tibia-in-femur rotation (3, 3): jcs_angles(R_FT)[0], without its
    batch handling (called twice per step; the same operations, so the same bits)."""
    M = JCS_AXES.T @ np.asarray(R_FT, dtype=float)[None] @ JCS_AXES
    return float(np.arctan2(M[:, 1, 0], M[:, 0, 0])[0])


def _R_from_jcs_one(flexion: float, adduction: float, internal: float) -> np.ndarray:
    """R_from_jcs for one pose (3, 3) with the matrices written out instead of stacked (the same
    elements and products, so the same bits; its np.stack calls were the largest part of this
    system's step in a profile of gait_acl: 0.13 -> 0.03 ms a call, two calls a step)."""
    cf, sf = np.cos(np.asarray(flexion, dtype=float)), np.sin(np.asarray(flexion, dtype=float))
    ca, sa = np.cos(np.asarray(adduction, dtype=float)), np.sin(np.asarray(adduction, dtype=float))
    ci, si = np.cos(np.asarray(internal, dtype=float)), np.sin(np.asarray(internal, dtype=float))
    rz = np.array([[cf, -sf, 0.0], [sf, cf, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[ca, 0.0, sa], [0.0, 1.0, 0.0], [-sa, 0.0, ca]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, ci, -si], [0.0, si, ci]])
    return JCS_AXES @ (rz @ ry @ rx) @ JCS_AXES.T


#: Short-range stiffness of active muscle, k = gamma * F / l_opt (Rack & Westbury 1974; Cui et
#: al. 2008 fit gamma ~ 23): the stiffness a contracting muscle offers against a length change.
SHORT_RANGE_GAMMA = 23.0


class KneeMuscles(LeafSystem):
    """The muscles crossing the knee as LifeMOD's "trained" muscles: each line (femur point p_F
    -> tibia point p_T) pulls (tension only) with

        F = max(0, T + k (L - L_ref) + c (dL - dL_ref)),   T = a Fmax,  k = gamma T / l_opt,  c = tau k

    T: the co-contraction tone (``a`` = fraction of Fmax); k: the short-range stiffness of the
    active muscle at that force; L_ref: the line's length with the tibia on the knee's passive
    path at the current flexion (same flexion and tibial origin, the intact knee's passive
    adduction and rotation). A length servo on each line, like LifeMOD's trained muscle (which
    reproduces its recorded contraction): the lines do not resist flexion (the knee's flexion
    actuator does) but, being spread medial/lateral and anterior/posterior, they resist varus/valgus
    and axial rotation away from the passive path as co-contracting muscles do (Schipplein &
    Andriacchi 1991: the stance adduction moment needs lateral muscle force to keep the lateral
    condyle loaded). Forces are applied equal and opposite to the knee's femur and tibia.
    Output ``forces`` (N, one per line)."""

    def __init__(self, femur, tibia, geometry, path, tone_fraction, gamma=SHORT_RANGE_GAMMA, tau_s=0.01):
        super().__init__()
        self._f, self._t = femur, tibia
        self._if, self._it = int(femur.index()), int(tibia.index())
        self._pF = geometry["p_F"]
        self._pT = geometry["p_T"]
        # tone_fraction: a number, or (times (s, simulation time), fractions) interpolated in time.
        self._tone = tone_fraction
        self._fmax = geometry["fmax"]
        self._k1 = gamma * geometry["fmax"] / geometry["lopt"]  # stiffness per unit tone fraction
        self._tau = tau_s
        self._path = path
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_spatial)
        self.DeclareVectorOutputPort("forces", len(self._fmax), self._calc_forces)

    def _ref_R(self, R_FT):
        fl = _jcs_flexion(R_FT)
        f, a, i = self._path
        return _R_from_jcs_one(fl, np.interp(fl, f, a), np.interp(fl, f, i))

    def _state(self, context):
        poses = self.get_input_port(0).Eval(context)
        vels = self.get_input_port(1).Eval(context)
        X_WF, X_WT = poses[self._if], poses[self._it]
        V_F, V_T = vels[self._if], vels[self._it]
        X_FT = X_WF.inverse() @ X_WT
        R, p = X_FT.rotation().matrix(), X_FT.translation()
        R_WF = X_WF.rotation().matrix()
        # relative velocities on femur axes
        w_rel = R_WF.T @ (V_T.rotational() - V_F.rotational())
        pT_W = X_WT.translation()
        v_org = R_WF.T @ (V_T.translational() - V_F.translational()
                          - np.cross(V_F.rotational(), pT_W - X_WF.translation()))
        return X_WF, R, p, w_rel, v_org

    def _lengths(self, R, p):
        d = self._pF - (self._pT @ R.T + p)
        return d, np.linalg.norm(d, axis=1)

    def _tone_at(self, context) -> float:
        a = self._tone
        if not np.isscalar(a):
            a = float(np.interp(context.get_time(), a[0], a[1]))
        return a

    def kernel(self, context):
        """The compiled law: (F (N, per line), f_T, m_T, f_F, m_F): the lines' resultant force (N)
        and moment (N·m) about the tibia's and the femur's origin, world axes."""
        poses = self.get_input_port(0).Eval(context)
        vels = self.get_input_port(1).Eval(context)
        X_WF, X_WT = poses[self._if], poses[self._it]
        V_F, V_T = vels[self._if], vels[self._it]
        f, pa, pi = self._path
        return knee_muscle_kernel(X_WF.rotation().matrix(), X_WF.translation(), X_WT.rotation().matrix(),
                                  X_WT.translation(), V_F.rotational(), V_F.translational(), V_T.rotational(),
                                  V_T.translational(), self._pF, self._pT, self._fmax, self._k1, self._tau,
                                  self._tone_at(context), JCS_AXES, f, pa, pi)

    def forces(self, context):
        """Line forces (N), compiled."""
        return self.kernel(context)[0]

    def forces_reference(self, context):
        """The numpy law (reference of the compiled kernel): (F, d, L, X_WF)."""
        X_WF, R, p, w_rel, v_org = self._state(context)
        # (tension only; see the class docstring)
        d, L = self._lengths(R, p)
        Rr = self._ref_R(R)
        _, Lr = self._lengths(Rr, p)
        # rates by a small step along the current relative motion (finite difference, h = 1 ms)
        h = 1e-3
        W = np.array([[0, -w_rel[2], w_rel[1]], [w_rel[2], 0, -w_rel[0]], [-w_rel[1], w_rel[0], 0]])
        R2 = R + h * W @ R
        u, sv, vt = np.linalg.svd(R2)
        R2 = u @ vt
        p2 = p + h * v_org
        _, L2 = self._lengths(R2, p2)
        _, Lr2 = self._lengths(self._ref_R(R2), p2)
        e, de = L - Lr, ((L2 - L) - (Lr2 - Lr)) / h
        a = self._tone_at(context)
        k = a * self._k1
        F = np.maximum(0.0, a * self._fmax + k * e + self._tau * k * de)
        return F, d, L, X_WF

    def spatial_forces_reference(self, context):
        """The numpy law's spatial forces: each line at its two points (reference for the tests)."""
        F, d, L, X_WF = self.forces_reference(context)
        u = d / np.maximum(L, 1e-9)[:, None]  # tibia point -> femur point, femur axes
        f_W = (F[:, None] * u) @ X_WF.rotation().matrix().T
        out = []
        for j in range(len(F)):
            for body, pt, sign in ((self._t, self._pT[j], 1.0), (self._f, self._pF[j], -1.0)):
                s = ExternallyAppliedSpatialForce()
                s.body_index = body.index()
                s.p_BoBq_B = pt
                s.F_Bq_W = SpatialForce(np.zeros(3), sign * f_W[j])
                out.append(s)
        return out

    def _calc_forces(self, context, output):
        output.SetFromVector(self.forces(context))

    def _calc_spatial(self, context, output):
        # one resultant per body at its origin (2 objects instead of 2 per line: the list's
        # construction was a large part of this system's step)
        F, f_T, m_T, f_F, m_F = self.kernel(context)
        out = []
        for body, m, fo in ((self._t, m_T, f_T), (self._f, m_F, f_F)):
            s = ExternallyAppliedSpatialForce()
            s.body_index = body.index()
            s.p_BoBq_B = np.zeros(3)
            s.F_Bq_W = SpatialForce(m, fo)
            out.append(s)
        output.set_value(out)


class KneeCocontraction(LeafSystem):
    """Stand-in for the knee muscles' co-contraction in the detailed knee (the thesis's LifeMOD body
    had trained muscles; this one has none): a constant compressive force ``force_N`` pulling the
    tibia towards the femur along the line from a tibial point (``p_T``, tibia frame, on the shaft)
    to a femoral point (``p_F``, femur frame, on the shaft), i.e. along the limb, loading both
    condyles. Applied only while ``active(t)``."""

    def __init__(self, femur, tibia, p_F, p_T, force_N):
        super().__init__()
        self._f, self._t = femur, tibia
        self._if, self._it = int(femur.index()), int(tibia.index())
        self._pF, self._pT = np.asarray(p_F, float), np.asarray(p_T, float)
        self._F = float(force_N)
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc)

    def _calc(self, context, output):
        poses = self.get_input_port(0).Eval(context)
        a = poses[self._if].multiply(self._pF)
        b = poses[self._it].multiply(self._pT)
        u = (a - b) / max(np.linalg.norm(a - b), 1e-9)
        out = []
        for body, p, sign in ((self._t, self._pT, 1.0), (self._f, self._pF, -1.0)):
            f = ExternallyAppliedSpatialForce()
            f.body_index = body.index()
            f.p_BoBq_B = p
            f.F_Bq_W = SpatialForce(np.zeros(3), sign * self._F * u)
            out.append(f)
        output.set_value(out)
