"""Meshcat: bones and cartilage, ligament bundles drawn as cylinders coloured by tension, and
contact forces as arrows; all of it recordable into an offline HTML replay."""

from __future__ import annotations

from pydrake.geometry import (GeometryInstance, IllustrationProperties, Mesh, Meshcat, MeshcatParams, MeshcatVisualizer,
                              MeshcatVisualizerParams, Rgba, Role)
from pydrake.math import RigidTransform
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams

# the drawing system lives in systems/ (a LeafSystem); re-exported for existing imports
from knee_drake.systems.visualizers import BUNDLE_RADIUS_M, FULL_RED_N, LigamentVisualizer, _rotation_z_to  # noqa: F401

#: Default camera (world frame, m): anterolateral and slightly above the knee, looking at the
#: joint line, so the whole 0-90° fall stays in view (the femur is welded supine at the origin).
CAMERA_POSITION_M = (0.1, -0.17, 0.045)
CAMERA_TARGET_M = (0.03, 0.0, -0.035)


def make_meshcat() -> Meshcat:
    """A Meshcat server bound to localhost only (Drake binds all interfaces by default)."""
    return Meshcat(MeshcatParams(host="localhost"))


def finish_replay(meshcat: Meshcat | None) -> str | None:
    """Stop a recording started with ``meshcat.StartRecording`` and return the self-contained
    offline replay (HTML), or None without Meshcat."""
    if meshcat is None:
        return None
    meshcat.StopRecording()
    meshcat.PublishRecording()
    return meshcat.StaticHtml()


#: Femur visual drawn in place of the subchondral condyle shell (an open surface that looks like
#: a cut-off cap): the anatomy's decimated distal femur bone, if it has one.
FEMUR_BONE_VISUAL = "meshes/femur_bone.obj"
BONE_RGBA = (0.89, 0.85, 0.79, 1.0)


def show_whole_femur(knee) -> bool:
    """Swap the femur's ``femur_subchondral`` illustration for the anatomy's whole distal femur
    bone (``meshes/femur_bone.obj``, from tools/make_cartilage_meshes.py), so a viewer sees the bone
    rather than the condyle shell. Only the illustration role changes: contact and proximity are
    untouched. True if swapped (False: no bone file, or the knee already draws the bone)."""
    path = knee.anatomy.folder / FEMUR_BONE_VISUAL
    plant, sg = knee.plant, knee.scene_graph
    inspector = sg.model_inspector()
    frame = plant.GetBodyFrameIdOrThrow(knee.femur.index())
    names = {gid: inspector.GetName(gid) for gid in inspector.GetGeometries(frame, Role.kIllustration)}
    shells = [gid for gid, name in names.items() if name.endswith("femur_subchondral")]
    if not path.is_file() or not shells or any(n.endswith("femur_bone") for n in names.values()):
        return False
    source = plant.get_source_id()
    for gid in shells:
        sg.RemoveRole(source, gid, Role.kIllustration)
    gid = sg.RegisterGeometry(source, frame, GeometryInstance(RigidTransform(), Mesh(str(path)), "femur_bone"))
    props = IllustrationProperties()
    props.AddProperty("phong", "diffuse", Rgba(*BONE_RGBA))
    sg.AssignRole(source, gid, props)
    return True


def add_visualization(builder, knee, meshcat: Meshcat):
    """Bones (illustration geometry; the whole femur bone in place of the condyle shell, see
    :func:`show_whole_femur`), ligaments and contact-force arrows into ``meshcat``."""
    show_whole_femur(knee)
    MeshcatVisualizer.AddToBuilder(builder, knee.scene_graph, meshcat,
                                   MeshcatVisualizerParams(role=Role.kIllustration, prefix="knee"))
    ContactVisualizer.AddToBuilder(builder, knee.plant, meshcat,
                                   ContactVisualizerParams(newtons_per_meter=2000.0, prefix="contact"))
    vis = builder.AddNamedSystem("ligament_visualizer", LigamentVisualizer(meshcat, knee.plant, knee.bundles, knee.ligaments))
    builder.Connect(knee.ligaments.GetOutputPort("force"), vis.GetInputPort("force"))
    builder.Connect(knee.plant.get_body_poses_output_port(), vis.GetInputPort("body_poses"))
    # Look at the knee from the lateral side.
    meshcat.SetProperty("/Background", "visible", False)
    # The grid and axes are metres wide; the knee is 10 cm: hide them and frame the knee.
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    meshcat.SetCameraPose(list(CAMERA_POSITION_M), list(CAMERA_TARGET_M))
    return vis
