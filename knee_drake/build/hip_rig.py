"""OpenSim-JAM's hip ramp on the knee-alone rig (``drawer.hip_ramp``): the femur on a hip joint
that follows a prescribed hip_flex_r(t), instead of welded to the world.

lenhart2015.osim's hip_r turns femur_r about its own origin and the pelvis' z axis (hip adduction
and rotation 0; checked with :class:`knee_drake.model.lenhart_leg.LenhartLeg`). Here the pelvis is
the world at ``pelvis_tilt`` (JAM's release anterior_laxity: 0, upright and fixed): a body
``rig_pelvis`` welded to the world carries the muscles' pelvis points, a revolute joint world ->
``rig_hip`` (femur_r's frame) carries the femur link. The joint is driven by a stiff implicit PD
(SAP's joint-actuator gains) tracking [q, q'] of the profile (0.001° static; the desired
state is sampled at each step's start, one 3 ms step of lag, <= 0.08°, during the ramp),
while the knee's own dynamics (gravity, the femur's rotation) are the full ones. The world layout
puts femur_distal_r where :func:`knee_drake.build.knee.femur_pose_jam` puts it at the profile's
final hip angle, so after the ramp the rig is the welded one. SI units (m, rad, s)."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.tree import FixedOffsetFrame, PdControllerGains, RevoluteJoint, SpatialInertia
from pydrake.systems.primitives import TrajectorySource
from pydrake.trajectories import PiecewisePolynomial

from knee_drake.build.knee import R_WORLD_OSIM_GROUND
from knee_drake.model.lenhart_leg import LenhartLeg, load_leg_data
from knee_drake.model.rig_muscles import JAM_PASSIVE_FLEXION_POSE

__all__ = ["HipRamp", "HIP_KP_N_M_PER_RAD", "HIP_KD_N_M_S_PER_RAD"]

#: The hip PD (N·m/rad, N·m·s/rad): the leg's ~25 N·m of gravity moment gives ~0.001° of static
#: error; the damping is ~critical for the leg's ~1 kg·m² about the hip. Implicit in SAP (stable at
#: any step), so stiffness costs nothing; not a model parameter (the hip is prescribed in JAM).
HIP_KP_N_M_PER_RAD = 1.0e6
HIP_KD_N_M_S_PER_RAD = 2.0e3


class HipRamp:
    """The hip joint of the rig. ``femur_parent(plant)`` is the ``X_WF`` hook of
    :func:`knee_drake.build.knee.add_knee` (adds the bodies, joint and actuator; returns the femur's
    parent frame and pose in it); :meth:`connect` feeds the profile ``knots`` [(t s, hip rad)]
    (piecewise linear, as the knee's flexion schedule) after ``Finalize``; :meth:`body_frames`
    puts the muscles' pelvis points on ``rig_pelvis``."""

    def __init__(self, pelvis_tilt_rad: float, knots, data: dict | None = None):
        self.knots = [(float(t), float(q)) for t, q in knots]
        leg = LenhartLeg(data if data is not None else load_leg_data())
        X0 = leg.poses(dict(JAM_PASSIVE_FLEXION_POSE))  # OpenSim ground, hip 0
        inv = np.linalg.inv
        self.X_femur_r_fd = inv(X0["femur_r"]) @ X0["femur_distal_r"]  # rigid: the hip does not change it
        q_end = self.knots[-1][1]
        R_WG = R_WORLD_OSIM_GROUND @ RotationMatrix.MakeZRotation(pelvis_tilt_rad)
        # femur_distal_r at the final hip angle: rotation R_WG Rz(q_end), at the world origin
        p_fd_end = (X0["femur_r"][:3, :3] @ RotationMatrix.MakeZRotation(q_end).matrix()
                    @ self.X_femur_r_fd[:3, 3] + X0["femur_r"][:3, 3])
        self.X_WG = RigidTransform(R_WG, -(R_WG.matrix() @ p_fd_end))
        self.X_W_pelvis = self.X_WG @ RigidTransform(X0["pelvis"])
        self.X_W_hip0 = self.X_WG @ RigidTransform(X0["femur_r"])
        self.instance = self.joint = self.pelvis = None

    def femur_parent(self, plant):
        """Add ``rig_pelvis`` (welded), ``rig_hip`` on the revolute ``hip_flex_r`` (z of the
        pelvis) with its PD actuator; returns (rig_hip's frame, femur_distal_r in it)."""
        self.instance = plant.AddModelInstance("hip_rig")
        inertia = SpatialInertia.SolidSphereWithMass(0.1, 0.05)  # carrier bodies; the femur link has the mass
        self.pelvis = plant.AddRigidBody("rig_pelvis", self.instance, inertia)
        plant.WeldFrames(plant.world_frame(), self.pelvis.body_frame(), self.X_W_pelvis)
        hip = plant.AddRigidBody("rig_hip", self.instance, inertia)
        parent = plant.AddFrame(FixedOffsetFrame("hip_r_parent", plant.world_frame(), self.X_W_hip0))
        self.joint = plant.AddJoint(RevoluteJoint("hip_flex_r", parent, hip.body_frame(), [0.0, 0.0, 1.0]))
        self.joint.set_default_angle(self.knots[0][1])
        act = plant.AddJointActuator("hip_flex_r_pd", self.joint)
        act.set_controller_gains(PdControllerGains(p=HIP_KP_N_M_PER_RAD, d=HIP_KD_N_M_S_PER_RAD))
        return hip.body_frame(), RigidTransform(self.X_femur_r_fd)

    def connect(self, builder, plant) -> None:
        """The profile's [q, q'] into the plant's desired-state input of the hip."""
        t = np.array([k[0] for k in self.knots])
        q = np.array([[k[1] for k in self.knots]])
        src = builder.AddNamedSystem("hip_profile", TrajectorySource(PiecewisePolynomial.FirstOrderHold(t, q),
                                                                     output_derivative_order=1))
        builder.Connect(src.get_output_port(), plant.get_desired_state_input_port(self.instance))

    def body_frames(self, frames: dict) -> dict:
        """MuscleSystem ``body_frames`` with the pelvis points on the world-fixed ``rig_pelvis``."""
        return {**frames, "pelvis": (self.pelvis, RigidTransform())}

    def angle(self, plant, plant_context) -> float:
        """The hip angle (rad) in ``plant_context``."""
        return float(self.joint.get_angle(plant_context))

