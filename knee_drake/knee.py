"""Builders: the knee as a Drake diagram fragment.

``add_knee`` loads ``sdf/<anatomy>/knee_<articular>.sdf`` into a ``MultibodyPlant``, welds the femur
supine (horizontal, anterior up, so gravity pulls the tibia into flexion), connects femur→tibia with
a 6-DOF ``RpyFloatingJoint`` whose coordinates are the Grood–Suntay angles (see
:mod:`knee_drake.kinematics`), adds the ligament bundles as one :class:`LigamentSystem`, and returns
handles. Frames and conventions: ``docs/architecture.md``.
"""

from __future__ import annotations

import copy
import dataclasses
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import AddMultibodyPlant, ExternallyAppliedSpatialForceMultiplexer
from pydrake.multibody.tree import FixedOffsetFrame, RpyFloatingJoint

from knee_drake.anatomy import Anatomy, load_anatomy
from knee_drake.contact import ContactReporter
from knee_drake.errors import KneeDrakeError
from knee_drake.kinematics import JCS_FRAME_ROTATION
from knee_drake.ligaments import Bundle, LigamentSystem, apply_edits

#: Femur pose in world (supine): femur +x (anterior) → world +z (up), femur +y (towards the hip)
#: → world −x, femur +z (lateral) → world −y. Gravity (−z world) then points along the femur's
#: posterior axis, the thesis's supine passive-flexion set-up.
R_WORLD_FEMUR_SUPINE = RotationMatrix(np.array([[0.0, -1.0, 0.0],
                                                [0.0, 0.0, -1.0],
                                                [1.0, 0.0, 0.0]]))

#: Contact model each articular variant needs.
CONTACT_MODEL = {"spherical": "point", "constraint_based": "point", "mesh": "hydroelastic_with_fallback"}

#: Indices of the JCS coordinates within the joint's 6 positions / velocities.
#: positions q = [internal, adduction, flexion, tx, ty, tz] (rpy angles, then translation in the
#: joint frame); velocities v = [w_x, w_y, w_z, v_x, v_y, v_z] in the femoral joint frame, so a
#: generalized force on v[2] is a torque about the femoral medial (flexion) axis.
IDX_INTERNAL, IDX_ADDUCTION, IDX_FLEXION = 0, 1, 2


@dataclass
class KneeModel:
    """Handles of a built knee. ``plant`` is finalized; ``ligaments`` is the bundle system."""

    plant: object
    scene_graph: object
    anatomy: Anatomy
    articular: str
    femur: object
    tibia: object
    joint: RpyFloatingJoint
    bundles: list[Bundle]
    ligaments: LigamentSystem
    contact_reporter: ContactReporter
    force_mux: object
    #: Free inputs of ``force_mux`` that extra force systems (drawer loads, tendons) connect to.
    spare_force_inputs: list = field(default_factory=list)

    @property
    def q_start(self) -> int:
        return self.joint.position_start()

    @property
    def v_start(self) -> int:
        return self.joint.velocity_start()

    def set_jcs(self, plant_context, flexion=0.0, adduction=0.0, internal=0.0, translation_m=(0.0, 0.0, 0.0)):
        """Set the knee pose in a plant context (rad; translation of the tibia frame origin in the
        femur frame, m)."""
        pc = plant_context
        self.joint.set_angles(pc, [internal, adduction, flexion])
        # The joint translation is expressed in the femoral joint frame.
        p_J = JCS_FRAME_ROTATION.inverse().multiply(np.asarray(translation_m, dtype=float))
        self.joint.SetTranslation(pc, p_J)

    def jcs(self, plant_context) -> np.ndarray:
        """(flexion, adduction, internal) in rad."""
        r, p, y = self.joint.get_angles(plant_context)
        return np.array([y, p, r])

    def X_FT(self, plant_context) -> RigidTransform:
        """Pose of the tibia frame in the femur frame."""
        X_WF = self.femur.EvalPoseInWorld(plant_context)
        X_WT = self.tibia.EvalPoseInWorld(plant_context)
        return X_WF.inverse() @ X_WT


def knee_plant_config(plant_config, articular: str):
    """A copy of ``plant_config`` with what the knee needs: the variant's contact model and
    ``adjacent_bodies_collision_filters = False`` (True silently removes femur–tibia contact once
    the joint connects them: MISSION.md §7)."""
    cfg = copy.deepcopy(plant_config)
    cfg.contact_model = CONTACT_MODEL[articular]
    cfg.adjacent_bodies_collision_filters = False
    return cfg


def build_bundles(anatomy: Anatomy, ligaments_config) -> list[Bundle]:
    """The anatomy's bundles after the scenario's condition and surgery edits, with the scenario's
    damping applied to every bundle."""
    bundles = apply_edits(anatomy.bundles(), list(ligaments_config.edits), condition=ligaments_config.condition)
    damping = float(ligaments_config.damping_N_s_per_m)
    if damping:
        bundles = [dataclasses.replace(b, damping_N_s_per_m=damping) for b in bundles]
    return bundles


def add_knee(builder, knee_config, plant_config, num_extra_force_inputs: int = 0) -> KneeModel:
    """Add the knee (plant, scene graph, ligament system, contact reporter) to ``builder``.

    ``knee_config`` is a :class:`knee_drake.scenarios.KneeConfig`; ``plant_config`` a
    ``MultibodyPlantConfig``. ``num_extra_force_inputs`` reserves inputs on the spatial-force
    multiplexer for other force systems (drawer load, tendons)."""
    if knee_config.patella:
        raise KneeDrakeError("knee.patella: the patellofemoral knee is not available yet in this version")
    anatomy = load_anatomy(knee_config.anatomy)
    articular = knee_config.articular
    sdf = anatomy.sdf_path(articular)
    plant, scene_graph = AddMultibodyPlant(knee_plant_config(plant_config, articular), builder)
    parser = Parser(plant)
    parser.package_map().PopulateFromFolder(str(anatomy.folder))
    parser.AddModels(str(sdf))
    femur = plant.GetBodyByName("femur")
    tibia = plant.GetBodyByName("tibia")
    plant.WeldFrames(plant.world_frame(), femur.body_frame(), RigidTransform(R_WORLD_FEMUR_SUPINE, [0.0, 0.0, 0.0]))
    X_J = RigidTransform(JCS_FRAME_ROTATION, [0.0, 0.0, 0.0])
    frame_f = plant.AddFrame(FixedOffsetFrame("femur_jcs", femur.body_frame(), X_J))
    frame_t = plant.AddFrame(FixedOffsetFrame("tibia_jcs", tibia.body_frame(), X_J))
    joint = plant.AddJoint(RpyFloatingJoint("knee_jcs", frame_f, frame_t,
                                            angular_damping=float(knee_config.joint_angular_damping_N_m_s),
                                            translational_damping=0.0))
    plant.Finalize()

    bundles = build_bundles(anatomy, knee_config.ligaments)
    ligaments = builder.AddNamedSystem("ligaments", LigamentSystem(plant, bundles))
    builder.Connect(plant.get_body_poses_output_port(), ligaments.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    ligaments.GetInputPort("body_spatial_velocities"))
    mux = builder.AddNamedSystem("spatial_forces", ExternallyAppliedSpatialForceMultiplexer(1 + num_extra_force_inputs))
    builder.Connect(ligaments.GetOutputPort("spatial_forces"), mux.get_input_port(0))
    builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())
    reporter = builder.AddNamedSystem("contact_reporter", ContactReporter(plant, scene_graph))
    builder.Connect(plant.get_contact_results_output_port(), reporter.get_input_port())
    return KneeModel(plant=plant, scene_graph=scene_graph, anatomy=anatomy, articular=articular, femur=femur,
                     tibia=tibia, joint=joint, bundles=bundles, ligaments=ligaments, contact_reporter=reporter,
                     force_mux=mux, spare_force_inputs=[mux.get_input_port(i + 1) for i in range(num_extra_force_inputs)])

