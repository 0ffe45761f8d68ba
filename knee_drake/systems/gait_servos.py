"""Drake systems that pull the full body along its recorded gait: the pelvis "trajectory marker"
(LifeMOD's weak spring towards the recorded pelvis path) and the detailed knee's flexion servo.
SI units (m, rad, N, N·m); used by :mod:`knee_drake.gait.tracking`."""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem
from scipy.interpolate import CubicSpline

from knee_drake.systems.gait_kernel import pelvis_marker_kernel


#: OpenSim ground -> Drake world (see tools/make_full_body.py).
R_DO = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pelvis_pose(p0_world, coords6) -> RigidTransform:
    """World pose of the pelvis frame from the six pelvis coordinates (model convention: tx, ty,
    tz along world x, z, −y from the standing position ``p0_world``; then tilt (z), list (x),
    rotation (y) body-fixed, in OpenSim's pelvis axes)."""
    tx, ty, tz, tilt, lst, rot = coords6
    R = R_DO @ _rot("z", tilt) @ _rot("x", lst) @ _rot("y", rot)
    return RigidTransform(RotationMatrix(R), np.asarray(p0_world) + np.array([tx, -tz, ty]))


class PelvisMarker(LeafSystem):
    """LifeMOD's pelvis "trajectory marker": a weak 6-DOF spring-damper pulling the pelvis centre of
    mass towards its recorded trajectory. Output ``spatial_forces`` (to the plant) and ``wrench``
    = [force (3, N, world), torque (3, N·m), power (W) done on the pelvis]."""

    def __init__(self, plant, pelvis_body, t_grid, coords_grid, p0_world, k_lin, d_lin, k_rot, d_rot):
        super().__init__()
        self._body = pelvis_body
        self._i = int(pelvis_body.index())
        self._com = np.asarray(pelvis_body.default_com(), dtype=float)
        self._k, self._d, self._kr, self._dr = k_lin, d_lin, k_rot, d_rot
        # Desired COM position and rotation on a fine grid, interpolated with cubic splines.
        X = [pelvis_pose(p0_world, c) for c in coords_grid]
        self._p = CubicSpline(t_grid, np.array([x.multiply(self._com) for x in X]), axis=0)
        self._v = self._p.derivative()
        self._coords = CubicSpline(t_grid, coords_grid, axis=0)
        self._p0 = np.asarray(p0_world)
        self._t0 = float(t_grid[0])
        self._t1 = float(t_grid[-1])
        # the splines' breakpoints and PPoly coefficients for the compiled law
        self._x = np.ascontiguousarray(self._p.x, dtype=float)
        self._cp, self._cv, self._cq = (np.ascontiguousarray(sp.c, dtype=float) for sp in (self._p, self._v, self._coords))
        assert np.array_equal(self._v.x, self._x) and np.array_equal(self._coords.x, self._x)
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._vels = self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_forces)
        self.DeclareVectorOutputPort("wrench", 7, self._calc_wrench)

    def _wrench(self, context):
        """(F (3, N, world), tau (3, N·m, world), power (W)) at the pelvis COM: the compiled law."""
        X = self.get_input_port(0).Eval(context)[self._i]
        V = self.get_input_port(1).Eval(context)[self._i]
        F, tau, power = pelvis_marker_kernel(context.get_time(), self._t0, self._t1, X.rotation().matrix(),
                                             X.translation(), V.rotational(), V.translational(), self._com, R_DO,
                                             self._x, self._cp, self._cv, self._cq, self._k, self._d, self._kr,
                                             self._dr)
        return F, tau, float(power)

    def wrench_reference(self, context):
        """The numpy law (reference of the compiled kernel), same return as ``_wrench``."""
        t = min(max(context.get_time(), self._t0), self._t1)
        X = self.get_input_port(0).Eval(context)[self._i]
        V = self.get_input_port(1).Eval(context)[self._i]
        p_com = X.multiply(self._com)
        w = V.rotational()
        v_com = V.translational() + np.cross(w, X.rotation().multiply(self._com))
        dt = 1e-3
        c12 = self._coords([t, min(t + dt, self._t1 + dt)])  # one spline call for both times
        Xd, Xd2 = pelvis_pose(self._p0, c12[0]), pelvis_pose(self._p0, c12[1])
        w_des = (Xd2.rotation() @ Xd.rotation().inverse()).ToAngleAxis()
        w_des = w_des.axis() * w_des.angle() / dt
        F = -self._k * (p_com - self._p(t)) - self._d * (v_com - self._v(t))
        err = (X.rotation() @ Xd.rotation().inverse()).ToAngleAxis()
        tau = -self._kr * err.axis() * err.angle() - self._dr * (w - w_des)
        power = float(F @ v_com + tau @ w)
        return F, tau, power

    def _calc_forces(self, context, output):
        F, tau, _ = self._wrench(context)
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body.index()
        f.p_BoBq_B = self._com
        f.F_Bq_W = SpatialForce(tau, F)
        output.set_value([f])

    def _calc_wrench(self, context, output):
        F, tau, power = self._wrench(context)
        output.SetFromVector(np.concatenate([F, tau, [power]]))


class KneeFlexionServo(LeafSystem):
    """Explicit PD on the detailed knee's JCS flexion towards the recorded knee angle (flexion =
    −knee_angle_r) and its rate; the five other knee coordinates stay free (ligaments, contact).
    Output: the plant's applied generalized force (only the flexion entry) and the torque (N·m)."""

    def __init__(self, plant, iq, iv, t_grid, flexion, kp, kd, feedforward=None):
        super().__init__()
        self._ff = feedforward  # (times, torque) or None
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._iq, self._iv = iq, iv
        self._f = CubicSpline(t_grid, flexion)
        self._df = self._f.derivative()
        self._t1 = float(t_grid[-1])
        self._kp, self._kd = kp, kd
        self.DeclareVectorInputPort("state", self._nq + self._nv)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc)
        self.DeclareVectorOutputPort("torque", 1, self._calc_torque)

    def torque(self, context):
        t = min(context.get_time(), self._t1)
        x = self.get_input_port(0).Eval(context)
        tau = -self._kp * (x[self._iq] - self._f(t)) - self._kd * (x[self._nq + self._iv] - self._df(t))
        if self._ff is not None:
            tau += float(np.interp(context.get_time(), self._ff[0], self._ff[1]))
        return tau

    def _calc(self, context, output):
        tau = np.zeros(self._nv)
        tau[self._iv] = self.torque(context)
        output.SetFromVector(tau)

    def _calc_torque(self, context, output):
        output.SetFromVector([self.torque(context)])


class KneeFlexionServoDrive:
    """:class:`KneeFlexionServo` as Drake primitives (issue #18: no Python on the stepping path).

    The servo's law tau = -kp (q - f(t)) - kd (v - f'(t)) + ff(t) is affine in the plant state:
    a ``TrajectoryAffineSystem`` with the constant row [-kp on q, -kd on v] and the offset
    y1(t) = kp f(t) + kd f'(t). f is the same not-a-knot cubic spline (scipy's ``CubicSpline``);
    y1 is cubic on each grid interval with a continuous slope kp f' + kd f'' (a C2 spline), so a
    cubic Hermite through its values and slopes at the grid times reproduces it to round-off; Drake
    holds it at its end value after ``t_grid[-1]``, as the Python servo clamps its time there
    (before ``t_grid[0]``, where no run starts, Drake holds and the Python servo extrapolates). The
    feed-forward (times s, torque N·m), linearly interpolated and held at its ends like ``np.interp``,
    is a ``FirstOrderHold`` trajectory source summed by an ``Adder``; a ``MatrixGain`` places the
    torque (N·m) on the flexion velocity ``iv`` of the plant's generalized force.
    Same ports as the Python servo: ``get_input_port(0)`` (plant state), ``get_output_port(0)``
    (generalized force, nv), ``get_output_port(1)`` (torque, 1). Gains in N·m/rad, N·m·s/rad."""

    def __init__(self, builder, plant, iq, iv, t_grid, flexion, kp, kd, feedforward=None,
                 name: str = "knee_flexion_servo"):
        from pydrake.systems.primitives import Adder, MatrixGain, TrajectoryAffineSystem, TrajectorySource
        from pydrake.trajectories import PiecewisePolynomial

        nq, nv = plant.num_positions(), plant.num_velocities()
        nx = nq + nv
        t_grid = np.asarray(t_grid, dtype=float)
        f = CubicSpline(t_grid, np.asarray(flexion, dtype=float))
        df, d2f = f.derivative(), f.derivative(2)
        kp, kd = float(kp), float(kd)
        y1 = (kp * f(t_grid) + kd * df(t_grid)).reshape(1, -1)
        y1_dot = (kp * df(t_grid) + kd * d2f(t_grid)).reshape(1, -1)
        D = np.zeros((1, nx))
        D[0, iq] = -kp
        D[0, nq + iv] = -kd
        const = lambda m, n: PiecewisePolynomial(np.zeros((m, n)))  # noqa: E731
        self.pd = builder.AddNamedSystem(name, TrajectoryAffineSystem(
            const(0, 0), const(0, nx), const(0, 1), const(1, 0), PiecewisePolynomial(D),
            PiecewisePolynomial.CubicHermite(t_grid, y1, y1_dot), 0.0))
        torque = self.pd.get_output_port()
        self.feedforward = None
        if feedforward is not None:
            t_ff, v_ff = (np.asarray(a, dtype=float) for a in feedforward)
            self.feedforward = builder.AddNamedSystem(f"{name}_feedforward", TrajectorySource(
                PiecewisePolynomial.FirstOrderHold(t_ff, v_ff.reshape(1, -1))))
            adder = builder.AddNamedSystem(f"{name}_sum", Adder(2, 1))
            builder.Connect(torque, adder.get_input_port(0))
            builder.Connect(self.feedforward.get_output_port(), adder.get_input_port(1))
            torque = adder.get_output_port()
        place = np.zeros((nv, 1))
        place[iv, 0] = 1.0
        self.spread = builder.AddNamedSystem(f"{name}_generalized_force", MatrixGain(place))
        builder.Connect(torque, self.spread.get_input_port())
        self._torque = torque

    def get_input_port(self, index: int = 0):
        return self.pd.get_input_port()

    def get_output_port(self, index: int):
        return self.spread.get_output_port() if index == 0 else self._torque
