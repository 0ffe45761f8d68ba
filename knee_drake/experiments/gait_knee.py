"""E6 with the detailed right knee: diagnostics, knee muscles, gait-cycle outputs (thesis §4.4).

(Module docstring completed below, after the diagnosis.)
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LogVectorOutput

G = 9.81


class KneeLoads(LeafSystem):
    """The external knee moments of the right leg from the right foot's ground reaction (the
    clinical "external knee adduction moment"): M = sum over the right foot's contact points of
    (p - p_knee) x f, about the knee centre (origin of ``knee_frame``: the Lenhart femur frame of
    the detailed knee, or the tibia_r origin of the revolute), expressed on the tibia's axes
    (x anterior, y superior, z lateral). Right knee: +x = adduction (varus), +y = internal
    rotation, −z = flexion. Segment weight and inertia below the knee are left out (the usual
    GRF-only approximation). If ``reaction_joint`` is given (the revolute knee) also the joint's
    constraint moment on the tibia on the same axes: what a revolute carries that the detailed knee
    must carry with contact, ligaments and muscles. Output: [M_ext (3), M_reaction (3)] N·m."""

    def __init__(self, plant, fullbody, knee_body, tibia_body, reaction_joint=None):
        super().__init__()
        self._plant = plant
        self._feet = {plant.GetBodyByName(n, fullbody.model).index() for n in ("calcn_r", "toes_r")}
        self._iknee = int(knee_body.index())
        self._itib = int(tibia_body.index())
        self._joint = reaction_joint
        self.DeclareAbstractInputPort("contact_results", plant.get_contact_results_output_port().Allocate())
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        if reaction_joint is not None:
            self.DeclareAbstractInputPort("reaction_forces", plant.get_reaction_forces_output_port().Allocate())
            self._X_TJc = reaction_joint.frame_on_child().GetFixedPoseInBodyFrame()
        self.DeclareVectorOutputPort("moments", 6, self._calc)

    def _calc(self, context, output):
        cr = self.get_input_port(0).Eval(context)
        poses = self.get_input_port(1).Eval(context)
        p_knee = poses[self._iknee].translation()
        R_WT = poses[self._itib].rotation()
        m = np.zeros(3)
        for i in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(i)
            f = info.contact_force()
            for body, sign in ((info.bodyB_index(), 1.0), (info.bodyA_index(), -1.0)):
                if body in self._feet:
                    m += np.cross(info.contact_point() - p_knee, sign * f)
        out = np.zeros(6)
        out[:3] = R_WT.inverse().multiply(m)
        if self._joint is not None:
            F = self.get_input_port(2).Eval(context)[int(self._joint.index())]
            # F_CJc_Jc: on the child (tibia) at Jc, on Jc's axes -> tibia axes.
            out[3:] = self._X_TJc.rotation().multiply(F.rotational())
        output.SetFromVector(out)


def knee_loads_instrument(builder, fb, info):
    """``run_tracking`` instrument: logs :class:`KneeLoads` as knee_ext_*/knee_reaction_* columns."""
    plant = fb.plant
    if fb.knee is not None:
        knee_body, tibia, joint = fb.knee.femur, fb.knee.tibia, None
        # the knee centre: the Lenhart femur frame origin
    else:
        tibia = plant.GetBodyByName("tibia_r", fb.model)
        knee_body, joint = tibia, plant.GetJointByName("knee_angle_r", fb.model)
    sys_ = builder.AddNamedSystem("knee_loads", KneeLoads(plant, fb, knee_body, tibia, joint))
    builder.Connect(plant.get_contact_results_output_port(), sys_.get_input_port(0))
    builder.Connect(plant.get_body_poses_output_port(), sys_.get_input_port(1))
    if joint is not None:
        builder.Connect(plant.get_reaction_forces_output_port(), sys_.get_input_port(2))
    log = LogVectorOutput(sys_.get_output_port(0), builder, 0.01)
    cols = ["knee_ext_adduction_moment_N_m", "knee_ext_internal_moment_N_m", "knee_ext_z_moment_N_m",
            "knee_reaction_adduction_N_m", "knee_reaction_internal_N_m", "knee_reaction_z_N_m"]
    return {"knee_loads": (log, cols)}
