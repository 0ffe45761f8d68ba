"""Applied loads and drivers: how an experiment holds or moves the knee.

``FlexionDriver`` is the examiner's (or the quasi-static rig's) hand on the flexion coordinate: a
PD torque about the femoral flexion axis towards a scheduled target angle, or nothing at all when
the schedule says the knee is free. The other five coordinates are never driven.
"""

from __future__ import annotations

from collections.abc import Callable

import numba
import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.framework import LeafSystem

from knee_drake.model.joint_kernels import cross3 as _cross, mtv as _mtv, mv as _mv, tibia_pose_in_femur

#: Default PD gains of the flexion hold: stiff enough to hold the tibia (~7 N·m of gravity torque
#: at 0°) within ~0.2°, well inside the explicit-stability limit at a 1 ms step (the knee's flexion
#: inertia is ~0.19 kg·m²).
DEFAULT_KP_N_M_PER_RAD = 2000.0
DEFAULT_KD_N_M_S_PER_RAD = 40.0


class FlexionSchedule:
    """Piecewise schedule of the flexion target (rad) over time (s).

    ``phases`` is a list of ``(t_end_s, kind, value)``: ``("hold", angle_rad)`` holds an angle,
    ``("ramp", (from_rad, rate_rad_per_s, to_rad))`` moves the target at a constant rate,
    ``("free", None)`` applies no torque. After the last phase the last one continues."""

    def __init__(self, phases: list[tuple[float, str, object]]):
        self.phases = list(phases)
        self._starts = [0.0] + [p[0] for p in self.phases[:-1]]

    def __call__(self, t: float) -> float | None:
        last = len(self.phases) - 1
        for i, (t_end, kind, value) in enumerate(self.phases):
            if t <= t_end or i == last:  # closed on the right: a phase owns its end time
                if kind == "hold":
                    return float(value)
                if kind == "ramp":
                    start, rate, stop = value
                    target = start + rate * (t - self._starts[i])
                    return float(min(target, stop) if rate >= 0 else max(target, stop))
                return None
        return None


class FlexionDriver(LeafSystem):
    """PD torque (N·m) about the femoral flexion axis towards ``schedule(t)``; zero when the
    schedule returns None. Input: plant state; output: the plant's applied generalized force
    (only the flexion entry is non-zero) and the torque itself (for logging)."""

    def __init__(self, plant, flexion_q_index: int, flexion_v_index: int,
                 schedule: Callable[[float], float | None],
                 kp: float = DEFAULT_KP_N_M_PER_RAD, kd: float = DEFAULT_KD_N_M_S_PER_RAD):
        super().__init__()
        self._nq = plant.num_positions()
        self._nv = plant.num_velocities()
        self._iq = flexion_q_index
        self._iv = flexion_v_index
        self._schedule = schedule
        self._kp = float(kp)
        self._kd = float(kd)
        self._state = self.DeclareVectorInputPort("state", self._nq + self._nv)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc_tau)
        self.DeclareVectorOutputPort("torque", 1, self._calc_torque)

    def torque(self, context) -> float:
        target = self._schedule(context.get_time())
        if target is None:
            return 0.0
        x = self._state.Eval(context)
        return -self._kp * (x[self._iq] - target) - self._kd * x[self._nq + self._iv]

    def torque_from_root(self, root_context) -> float:
        """The torque (N·m) at the diagram context ``root_context``."""
        return self.torque(self.GetMyContextFromRoot(root_context))

    def _calc_tau(self, context, output):
        tau = np.zeros(self._nv)
        tau[self._iv] = self.torque(context)
        output.SetFromVector(tau)

    def _calc_torque(self, context, output):
        output.SetFromVector([self.torque(context)])


@numba.njit(cache=True)
def _write_knee_tau(R, RJ, torque_F, force_F, weight_F, com_T, v0, tau):
    """``tau`` (nv, written whole) = the knee joint's generalized force of a wrench on the tibia
    (torque about the tibia origin, force; femur frame) plus the weight support ``weight_F`` (N,
    femur frame) at the tibia COM ``com_T`` (m, tibia frame); R = R_FT. The joint's generalized
    force is [torque, force] in the femur frame rotated by RJ^T (the ligament kernel's mapping)."""
    c = _mv(R, com_T)
    m = torque_F + _cross(c, weight_F)
    f = force_F + weight_F
    for k in range(len(tau)):
        tau[k] = 0.0
    for k in range(3):
        tau[v0 + k] = RJ[0, k] * m[0] + RJ[1, k] * m[1] + RJ[2, k] * m[2]
        tau[v0 + 3 + k] = RJ[0, k] * f[0] + RJ[1, k] * f[1] + RJ[2, k] * f[2]


#: Layout of the compiled hands' ``consts``: load point (tibia frame, m), direction, torque axis
#: (tibia frame), weight support force (N, femur frame), tibia COM (m, tibia frame), RJ (9),
#: R_WF (9), p_WF (3, m); ``ints`` = [q0, v0, nq].
_C_P, _C_D, _C_A, _C_W, _C_COM, _C_RJ, _C_RWF, _C_PWF, _C_N = 0, 3, 6, 9, 12, 15, 24, 33, 36


@numba.njit(cache=True)
def _hand_generalized_force(x, t, ints, consts, fk, tk, tau):
    """The hand load of :class:`TibialLoad` as the plant's generalized force ``tau`` (nv, written
    whole; nonzero on the knee joint only) from the plant state ``x`` at time ``t`` (s), the femur
    welded. ``consts``/``ints`` as ``_C_*``; ``fk``/``tk`` = knot times (s) and values (N / N·m)
    of the force / torque profiles (np.interp: held at the ends, as :class:`LoadProfile`)."""
    RJ = consts[_C_RJ:_C_RJ + 9].reshape(3, 3)
    R, _ = tibia_pose_in_femur(x, ints[0], RJ)
    f_mag = np.interp(t, fk[0], fk[1])
    t_mag = np.interp(t, tk[0], tk[1])
    fT = f_mag * consts[_C_D:_C_D + 3]
    mT = _cross(consts[_C_P:_C_P + 3], fT) + t_mag * consts[_C_A:_C_A + 3]
    _write_knee_tau(R, RJ, _mv(R, mT), _mv(R, fT), consts[_C_W:_C_W + 3], consts[_C_COM:_C_COM + 3], ints[1], tau)


@numba.njit(cache=True)
def servo_error(x, t, ints, consts, prm):
    """The displacement servo's (target m, displacement m, point velocity along the direction m/s)
    from the plant state (systems.drawer_rig.DisplacementDrawer; ``prm`` its numeric parameter)."""
    q0, v0, nq = ints[0], ints[1], ints[2]
    RJ = consts[_C_RJ:_C_RJ + 9].reshape(3, 3)
    R_WF = consts[_C_RWF:_C_RWF + 9].reshape(3, 3)
    R, tF = tibia_pose_in_femur(x, q0, RJ)
    rF = _mv(R, consts[_C_P:_C_P + 3])
    pW = consts[_C_PWF:_C_PWF + 3] + _mv(R_WF, tF + rF)
    n = prm[4:7]
    d = n[0] * (pW[0] - prm[1]) + n[1] * (pW[1] - prm[2]) + n[2] * (pW[2] - prm[3])
    w = _mv(RJ, x[nq + v0:nq + v0 + 3])
    vt = _mv(RJ, x[nq + v0 + 3:nq + v0 + 6])
    vW = _mv(R_WF, vt + _cross(w, rF))
    v = n[0] * vW[0] + n[1] * vW[1] + n[2] * vW[2]
    d0, d1, t0, t1 = prm[7], prm[8], prm[9], prm[10]
    target = d0 + (d1 - d0) * min(1.0, max(0.0, (t - t0) / (t1 - t0))) if t1 > t0 else d1
    return target, d, v


@numba.njit(cache=True)
def _servo_generalized_force(x, t, ints, consts, prm, gains, integral, tau):
    """The displacement servo's force (kp (target - d) - kd v + integral, N, along the world
    direction n at the load point) as the plant's generalized force ``tau`` (and the weight
    support); zero force while not engaged. ``gains`` = [kp N/m, kd N·s/m]."""
    RJ = consts[_C_RJ:_C_RJ + 9].reshape(3, 3)
    R, _ = tibia_pose_in_femur(x, ints[0], RJ)
    fF = np.zeros(3)
    mF = np.zeros(3)
    if prm[0] >= 0.5:
        target, d, v = servo_error(x, t, ints, consts, prm)
        f_mag = gains[0] * (target - d) - gains[1] * v + integral
        fF = f_mag * _mtv(consts[_C_RWF:_C_RWF + 9].reshape(3, 3), prm[4:7])
        mF = _cross(_mv(R, consts[_C_P:_C_P + 3]), fF)
    _write_knee_tau(R, RJ, mF, fF, consts[_C_W:_C_W + 3], consts[_C_COM:_C_COM + 3], ints[1], tau)


class LoadProfile:
    """Piecewise-linear magnitude of a load over time: ``knots`` = [(t_s, value), ...] with
    increasing times; constant before the first and after the last knot."""

    def __init__(self, knots: list[tuple[float, float]]):
        self.knots = [(float(t), float(v)) for t, v in knots] or [(0.0, 0.0)]
        self._t = np.array([k[0] for k in self.knots])
        self._v = np.array([k[1] for k in self.knots])
        if np.any(np.diff(self._t) < 0):
            raise ValueError("LoadProfile: knot times must not decrease")

    def __call__(self, t: float) -> float:
        return float(np.interp(t, self._t, self._v))


class TibialLoad(LeafSystem):
    """The examiner's hand on the tibia (drawer, Lachman, rotational drawer).

    A force of magnitude ``force_profile(t)`` (N) applied at ``point_T_m`` (tibia frame, m; the
    tibial tuberosity by default in :mod:`knee_drake.experiments.drawer`) along the tibia-fixed
    direction ``direction_T`` (unit vector in the tibia frame; +x = anterior, so a negative
    magnitude pulls posteriorly), plus a torque of ``torque_profile(t)`` (N·m) about the tibial
    long axis (tibia +y; + = internal rotation of the right tibia, MISSION.md §5). Both follow the
    tibia as it moves (the hand moves with the leg). Optionally ``weight_support``: a force
    −m g at the tibia centre of mass, i.e. the examiner / table carries the weight of the leg.

    Input ``body_poses`` (the plant's); outputs ``spatial_forces`` (list of
    ``ExternallyAppliedSpatialForce``, for a spare input of ``KneeModel.force_mux``) and
    ``load`` = [force N, torque N·m, force_x_W, force_y_W, force_z_W] for logging."""

    def __init__(self, plant, tibia, point_T_m, direction_T=(1.0, 0.0, 0.0),
                 force_profile=None, torque_profile=None, axis_T=(0.0, 1.0, 0.0),
                 weight_support: bool = False, knee_joint=None, femur=None):
        super().__init__()
        from pydrake.common.value import AbstractValue
        from pydrake.multibody.math import SpatialForce
        from pydrake.multibody.plant import ExternallyAppliedSpatialForce

        self._SpatialForce = SpatialForce
        self._Applied = ExternallyAppliedSpatialForce
        self._tibia_index = tibia.index()
        self._point = np.asarray(point_T_m, dtype=float).reshape(3)
        d = np.asarray(direction_T, dtype=float).reshape(3)
        self._direction = d / np.linalg.norm(d)
        a = np.asarray(axis_T, dtype=float).reshape(3)
        self._axis = a / np.linalg.norm(a)
        self._force = force_profile or (lambda t: 0.0)
        self._torque = torque_profile or (lambda t: 0.0)
        ctx = plant.CreateDefaultContext()
        self._weight = None
        if weight_support:
            mass = tibia.get_mass(ctx)
            self._com_T = np.asarray(tibia.CalcCenterOfMassInBodyFrame(ctx), dtype=float)
            self._weight = -mass * np.asarray(plant.gravity_field().gravity_vector(), dtype=float)
        self._tibia_i = int(self._tibia_index)
        self._weight_force = None  # the constant weight-support force, applied at the COM
        if self._weight is not None:
            w = ExternallyAppliedSpatialForce()
            w.body_index = self._tibia_index
            w.p_BoBq_B = self._com_T
            w.F_Bq_W = SpatialForce(np.zeros(3), self._weight)
            self._weight_force = w
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.compiled = knee_joint is not None and self._compiled_tables(plant, tibia, knee_joint, femur,
                                                                          force_profile, torque_profile)
        if self.compiled:
            # The hand as the knee joint's generalized force, compiled from the plant state: one
            # compiled call per step, no pose objects (see _hand_generalized_force). The spatial
            # output stays for the force multiplexer's reserved input: empty, computed once.
            self._state = self.DeclareVectorInputPort("state", plant.num_positions() + plant.num_velocities())
            # (a subclass's discrete state and parameters too: DisplacementDrawer's servo)
            self.DeclareVectorOutputPort("generalized_force", plant.num_velocities(), self._calc_generalized_force,
                                         prerequisites_of_calc={self.time_ticket(), self._state.ticket(),
                                                                self.xd_ticket(), self.all_parameters_ticket()})
            self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                           lambda context, output: output.set_value([]),
                                           prerequisites_of_calc={self.nothing_ticket()})
        else:
            self.DeclareAbstractOutputPort("spatial_forces",
                                           lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                           self._calc_forces)
        self.DeclareVectorOutputPort("load", 5, self._calc_load)

    def _compiled_tables(self, plant, tibia, joint, femur, force_profile, torque_profile) -> bool:
        """The constant tables of the compiled path, or False when it does not apply: it needs the
        knee joint from the welded femur to the tibia (then the hand's generalized force lives on
        the joint's six velocities only) and piecewise-linear profiles (:class:`LoadProfile`)."""
        from pydrake.multibody.tree import WeldJoint

        from knee_drake.model.kinematics import JCS_FRAME_ROTATION

        profiles = [p if p is not None else LoadProfile([(0.0, 0.0)]) for p in (force_profile, torque_profile)]
        if femur is None or not all(isinstance(p, LoadProfile) for p in profiles):
            return False
        if joint.child_body().index() != tibia.index() or joint.parent_body().index() != femur.index():
            return False
        welded = any(isinstance(plant.get_joint(j), WeldJoint) and plant.get_joint(j).child_body().index() == femur.index()
                     and plant.get_joint(j).parent_body().index() == plant.world_body().index()
                     for j in plant.GetJointIndices())
        if not welded:
            return False
        ctx = plant.CreateDefaultContext()
        R_FW = femur.EvalPoseInWorld(ctx).rotation().matrix().T  # constant: the femur is welded
        weight_F = np.zeros(3) if self._weight is None else R_FW @ self._weight
        com = self._com_T if self._weight is not None else np.zeros(3)
        RJ = np.ascontiguousarray(JCS_FRAME_ROTATION.matrix())
        X_WF = femur.EvalPoseInWorld(ctx)
        self._consts = np.ascontiguousarray(np.concatenate(
            [self._point, self._direction, self._axis, weight_F, com, RJ.reshape(9),
             X_WF.rotation().matrix().reshape(9), X_WF.translation()]))
        assert len(self._consts) == _C_N
        self._ints = np.array([joint.position_start(), joint.velocity_start(), plant.num_positions()], dtype=np.int64)
        self._fk = np.ascontiguousarray(np.vstack([profiles[0]._t, profiles[0]._v]))
        self._tk = np.ascontiguousarray(np.vstack([profiles[1]._t, profiles[1]._v]))
        return True

    def get_state_input_port(self):
        """The plant state input of the compiled path (``knee_joint`` given)."""
        return self._state

    def _calc_generalized_force(self, context, output):
        _hand_generalized_force(self._state.EvalBasicVector(context).get_value(), context.get_time(), self._ints,
                                self._consts, self._fk, self._tk, output.get_mutable_value())

    def get_body_poses_input_port(self):
        return self._poses

    def _hand(self, context):
        """(force magnitude, torque magnitude, force N, torque N·m, X_WT) now: the one
        computation behind both outputs and :meth:`wrench_W`."""
        X_WT = self._poses.Eval(context)[self._tibia_i]
        R = X_WT.rotation().matrix()
        t = context.get_time()
        f_mag = self._force(t)
        tau_mag = self._torque(t)
        return f_mag, tau_mag, f_mag * (R @ self._direction), tau_mag * (R @ self._axis), X_WT

    def wrench_W(self, context):
        """(force N, torque N·m, point of application in world m) of the hand load now (weight
        support excluded)."""
        _, _, f, tau, X_WT = self._hand(context)
        return f, tau, X_WT.multiply(self._point)

    def _calc_forces(self, context, output):
        # Every step. The output port copies the list into a C++ vector, so the constant
        # weight-support force can be one object made in __init__.
        _, _, f, tau, _ = self._hand(context)
        sf = self._Applied()
        sf.body_index = self._tibia_index
        sf.p_BoBq_B = self._point
        sf.F_Bq_W = self._SpatialForce(tau, f)
        output.set_value([sf] if self._weight_force is None else [sf, self._weight_force])

    def _calc_load(self, context, output):
        f_mag, tau_mag, f, _, _ = self._hand(context)
        output.SetFromVector([f_mag, tau_mag, *f])

    def support_wrench_W(self, context):
        """(force N, point in world m) of the weight support, or None."""
        if self._weight is None:
            return None
        X_WT = self._poses.Eval(context)[int(self._tibia_index)]
        return self._weight, X_WT.multiply(self._com_T)
