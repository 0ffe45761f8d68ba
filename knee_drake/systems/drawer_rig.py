"""The drawer rigs' Drake parts: the thesis's foot hold (``FootHold``, a ``LinearBushingRollPitchYaw``
from a ground-fixed frame to the ankle, engaged at the settled pose) and the displacement-controlled
drawer of sequential sectioning (``DisplacementDrawer``, a PID servo on the load point's
displacement). SI units (m, N, N·m, rad). Why these values (none tuned to a result):
docs/drawer_findings.md."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import FixedOffsetFrame, LinearBushingRollPitchYaw

from knee_drake.systems.loading import TibialLoad, _servo_generalized_force, servo_error


#: Foot hold: the ankle's distance below the knee over the tibia COM's, from the repository's
#: full-body model (sdf/fullbody/fullbody.sdf, gait2354 scaled): tibia_r at z = 0.519258 m,
#: talus_r at z = 0.0580148 m (knee→ankle 0.4612432 m), tibia COM 0.200265 m below the knee.
ANKLE_OVER_COM = (0.519258 - 0.0580148) / 0.200265
#: Foot hold damping, ~0.7 of critical: translation on the ~1.2 kg effective mass of the tibia at
#: the ankle (2 x 0.7 x sqrt(1e5 x 1.2) ≈ 490), rotation on the 0.0053 kg·m² axial inertia
#: (2 x 0.7 x sqrt(1440 x 0.0053) ≈ 3.9). Both well inside the explicit limit at a 1 ms step.
FOOT_FORCE_DAMPING_N_S_PER_M = 500.0
FOOT_TORQUE_DAMPING_N_M_S_PER_RAD = 4.0
#: Foot hold: viscous damping (no stiffness) of the two free ankle rotations (flexion, ab/adduction),
#: the flexion rig's own damping (loading.DEFAULT_KD_N_M_S_PER_RAD): with the rig released the
#: knee's rotation about the held ankle is otherwise damped only by the joint and the ligaments and
#: settles slowly. It exerts no moment at rest, so it does not change the static results.
FOOT_FREE_ROTATION_DAMPING_N_M_S_PER_RAD = 40.0
#: The step those dampings were chosen at. The bushing is an explicit force, so its damping's
#: stability margin is h·c/m: at a longer step h the three dampings scale by this / h (the same
#: margin). Measured: at 2 ms with the 1 ms values the foot-held battery diverges 0.08 s after
#: the hold engages; scaled, it runs within 0.01 mm of the 1 ms results (docs/battery_speed.md).
FOOT_DAMPING_DESIGN_STEP_S = 1e-3


def foot_damping(time_step_s: float) -> dict:
    """The foot hold's dampings at plant step ``time_step_s`` (s): translation N·s/m, axial and
    free-rotation N·m·s/rad (the 1 ms values, scaled by 1 ms / step above 1 ms)."""
    scale = min(1.0, FOOT_DAMPING_DESIGN_STEP_S / time_step_s) if time_step_s > 0 else 1.0
    return {"force_N_s_per_m": FOOT_FORCE_DAMPING_N_S_PER_M * scale,
            "axial_N_m_s_per_rad": FOOT_TORQUE_DAMPING_N_M_S_PER_RAD * scale,
            "free_rotation_N_m_s_per_rad": FOOT_FREE_ROTATION_DAMPING_N_M_S_PER_RAD * scale}
#: Rotation of the bushing frame C in the tibia frame: C x = tibia z (lateral; roll ≈ flexion),
#: C y = tibia x (anterior; pitch ≈ ab/adduction), C z = tibia y (long axis; yaw = axial rotation).
R_TIBIA_FOOT = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def ankle_point_m(tibia, distance_m: float | None = None) -> np.ndarray:
    """The ankle in the tibia frame (m): on the long axis (the tibia COM's x and z) at
    ``distance_m`` below the tibia origin (default ``ANKLE_OVER_COM`` x the COM's depth)."""
    com = np.asarray(tibia.default_com(), dtype=float).reshape(3)
    d = float(distance_m) if distance_m else ANKLE_OVER_COM * abs(com[1])
    return np.array([com[0], -d, com[2]])


class FootHold:
    """The thesis's foot hold: a ``LinearBushingRollPitchYaw`` from a ground-fixed frame to the
    ankle (docs/drawer_findings.md). Built disengaged (zero stiffness); :meth:`engage` places
    the ground frame at the ankle's current pose and switches the stiffness on."""

    def __init__(self, cfg):
        self.distance_m = 1e-3 * float(cfg.foot_ankle_distance_mm) if cfg.foot_ankle_distance_mm else None
        self.k_force = float(cfg.foot_stiffness_N_per_m)
        self.k_axial = float(cfg.foot_axial_stiffness_N_m_per_rad)
        self.hold_long_axis = bool(cfg.foot_hold_long_axis)
        self.bushing = self.frame_ground = self.frame_ankle = self.point_T = None
        self.engaged_at_s = None

    def add(self, plant, femur, tibia):
        """``before_finalize`` hook of :func:`knee_drake.build.knee.add_knee`."""
        self.point_T = ankle_point_m(tibia, self.distance_m)
        X_TC = RigidTransform(RotationMatrix(R_TIBIA_FOOT), self.point_T)
        self.frame_ankle = plant.AddFrame(FixedOffsetFrame("foot_ankle", tibia.body_frame(), X_TC))
        self.frame_ground = plant.AddFrame(FixedOffsetFrame("foot_ground", plant.world_frame(), RigidTransform()))
        z = np.zeros(3)
        self.bushing = plant.AddForceElement(LinearBushingRollPitchYaw(self.frame_ground, self.frame_ankle, z, z, z, z))

    def engage(self, plant, plant_context, X_WA=None):
        """Tie the ankle to the ground where it is now (the bushing starts unstretched), or at the
        world pose ``X_WA`` (RigidTransform; sequential sectioning: where the intact knee's ankle
        was tied, the specimen staying clamped while a ligament is cut)."""
        X_WC = self.frame_ankle.CalcPoseInWorld(plant_context) if X_WA is None else X_WA
        self.frame_ground.SetPoseInParentFrame(plant_context, X_WC)
        axes = np.array([1.0, 1.0, 1.0 if self.hold_long_axis else 0.0])  # C z = the tibial long axis
        self.bushing.SetForceStiffnessConstants(plant_context, self.k_force * axes)
        c = foot_damping(plant.time_step())
        self.bushing.SetForceDampingConstants(plant_context, c["force_N_s_per_m"] * axes)
        self.bushing.SetTorqueStiffnessConstants(plant_context, np.array([0.0, 0.0, self.k_axial]))
        self.bushing.SetTorqueDampingConstants(plant_context, np.array(
            [c["free_rotation_N_m_s_per_rad"], c["free_rotation_N_m_s_per_rad"], c["axial_N_m_s_per_rad"]]))
        self.engaged_at_s = float(plant_context.get_time())
        return X_WC

    def wrench_on_tibia_W(self, plant, plant_context, origin_W):
        """(force N, moment about ``origin_W`` N·m) of the bushing on the tibia, world."""
        F_C_C = self.bushing.CalcBushingSpatialForceOnFrameC(plant_context)
        X_WC = self.frame_ankle.CalcPoseInWorld(plant_context)
        R = X_WC.rotation().matrix()
        f = R @ F_C_C.translational()
        m = R @ F_C_C.rotational() + np.cross(X_WC.translation() - origin_W, f)
        return f, m

    def ankle_displacement_m(self, plant, plant_context) -> float:
        """How far the ankle is from where it was tied (m)."""
        X_WA = self.frame_ground.CalcPoseInWorld(plant_context)
        X_WC = self.frame_ankle.CalcPoseInWorld(plant_context)
        return float(np.linalg.norm(X_WC.translation() - X_WA.translation()))


#: Servo gains (derivation: docs/drawer_findings.md, sequential sectioning).
SERVO_KP_N_PER_M = 2.0e4
SERVO_KD_N_S_PER_M = 200.0
SERVO_INTEGRAL_TIME_S = 0.02


class DisplacementDrawer(TibialLoad):
    """A displacement-controlled drawer: a servo force at ``point_T_m`` (tibia frame, m) along a
    world-fixed direction that drives the point's displacement along that direction from a zero
    position. Disengaged (zero force) until :meth:`engage` sets the zero, the direction and the
    ramp of the target. Same ports and logging as :class:`~knee_drake.systems.loading.TibialLoad`
    (``load`` = [force along the direction x ``sign`` N, 0, force_x_W, force_y_W, force_z_W])
    plus the input ``body_spatial_velocities``. ``weight_support``: as in ``TibialLoad``."""

    def __init__(self, plant, tibia, point_T_m, period_s: float, sign: float = 1.0,
                 kp=SERVO_KP_N_PER_M, kd=SERVO_KD_N_S_PER_M, integral_time_s=SERVO_INTEGRAL_TIME_S,
                 weight_support: bool = False, knee_joint=None, femur=None):
        # weight_support as in TibialLoad: the same rig as the force test it is compared with.
        # knee_joint/femur as in TibialLoad: the compiled path (generalized_force output, state input;
        # the servo's force and its integral's update compiled from the plant state).
        super().__init__(plant, tibia, point_T_m, weight_support=weight_support, knee_joint=knee_joint, femur=femur)
        from pydrake.common.value import AbstractValue
        from pydrake.multibody.math import SpatialVelocity
        from pydrake.systems.framework import BasicVector

        if not period_s > 0:
            raise ValueError("DisplacementDrawer needs a discrete plant (plant_config.time_step > 0)")
        self._sign = float(sign)
        self._kp, self._kd, self._ki = float(kp), float(kd), float(kp) / float(integral_time_s)
        self._dt = float(period_s)
        self._gains = np.array([self._kp, self._kd])
        self._velocities = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        # [integral of the error (N)]
        self._integral = self.DeclareDiscreteState(1)
        # [engaged 0/1, p0_W (3, m), n_W (3), d_start m, d_end m, t_start s, t_end s]
        self._param = self.DeclareNumericParameter(BasicVector(np.zeros(11)))
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)

    def get_body_spatial_velocities_input_port(self):
        return self._velocities

    def engage(self, context, X_WT, d_end_m: float, t_start_s: float, t_end_s: float,
               p0_W=None, n_W=None):
        """Start the servo with the tibia at pose ``X_WT`` (RigidTransform). The displacement is
        measured from ``p0_W`` (world, m; default: the load point now) along ``n_W`` (default:
        the tibia's anterior axis now, times ``sign``); the target ramps linearly from the
        displacement now to ``d_end_m`` between ``t_start_s`` and ``t_end_s``, then holds."""
        p_now = X_WT.multiply(self._point)
        n = self._sign * X_WT.rotation().matrix()[:, 0] if n_W is None else np.asarray(n_W, dtype=float)
        n = n / np.linalg.norm(n)
        p0 = p_now if p0_W is None else np.asarray(p0_W, dtype=float)
        d_start = float(n @ (p_now - p0))
        context.get_mutable_numeric_parameter(0).SetFromVector(
            np.r_[1.0, p0, n, d_start, float(d_end_m), float(t_start_s), float(t_end_s)])
        context.get_mutable_discrete_state(0).SetFromVector([0.0])
        return d_start

    @staticmethod
    def _target(prm, t):
        d0, d1, t0, t1 = prm[7:11]
        return float(d0 + (d1 - d0) * min(1.0, max(0.0, (t - t0) / (t1 - t0)))) if t1 > t0 else float(d1)

    def _error(self, context):
        """(engaged, target m, displacement m, point velocity along the direction m/s,
        direction, X_WT)."""
        prm = context.get_numeric_parameter(0).get_value()
        X_WT = self._poses.Eval(context)[self._tibia_i]
        if prm[0] < 0.5:
            return False, 0.0, 0.0, 0.0, None, X_WT
        p0, n = prm[1:4], prm[4:7]
        R = X_WT.rotation().matrix()
        r_W = R @ self._point
        d = float(n @ (X_WT.translation() + r_W - p0))
        V = self._velocities.Eval(context)[self._tibia_i]
        w, v = V.rotational(), V.translational()
        v_p = v + np.array([w[1] * r_W[2] - w[2] * r_W[1], w[2] * r_W[0] - w[0] * r_W[2],
                            w[0] * r_W[1] - w[1] * r_W[0]])  # v + w x r
        return True, self._target(prm, context.get_time()), d, float(n @ v_p), n, X_WT

    def displacement_m(self, context) -> float:
        """The load point's displacement from the zero along the servo direction now (m; 0
        before engage)."""
        return self._error(context)[2]

    def _update(self, context, discrete_state):
        if self.compiled:
            prm = context.get_numeric_parameter(0).get_value()
            i = 0.0
            if prm[0] >= 0.5:
                target, d, _ = servo_error(self._state.EvalBasicVector(context).get_value(), context.get_time(),
                                           self._ints, self._consts, prm)
                i = context.get_discrete_state(0).get_value()[0] + self._ki * self._dt * (target - d)
            discrete_state.get_mutable_vector(0).SetAtIndex(0, i)
            return
        on, target, d, _, _, _ = self._error(context)
        i = context.get_discrete_state(0).get_value()[0]
        discrete_state.get_mutable_vector(0).SetFromVector([i + self._ki * self._dt * (target - d) if on else 0.0])

    def _calc_generalized_force(self, context, output):
        _servo_generalized_force(self._state.EvalBasicVector(context).get_value(), context.get_time(), self._ints,
                                 self._consts, context.get_numeric_parameter(0).get_value(), self._gains,
                                 context.get_discrete_state(0).get_value()[0], output.get_mutable_value())

    def _hand(self, context):
        on, target, d, v, n, X_WT = self._error(context)
        if not on:
            return 0.0, 0.0, np.zeros(3), np.zeros(3), X_WT
        f_mag = self._kp * (target - d) - self._kd * v + context.get_discrete_state(0).get_value()[0]
        # Reported with the load's sign convention (+ = along the tibia's +x).
        return self._sign * f_mag, 0.0, f_mag * n, np.zeros(3), X_WT
