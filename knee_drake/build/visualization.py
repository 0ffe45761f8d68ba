"""Meshcat: bones and cartilage, ligament bundles drawn as cylinders coloured by tension, and
contact forces as arrows; all of it recordable into an offline HTML replay."""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (Cylinder, GeometryInstance, IllustrationProperties, Mesh, Meshcat, MeshcatParams,
                              MeshcatVisualizer, MeshcatVisualizerParams, Rgba, Role)
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.meshcat import ContactVisualizer, ContactVisualizerParams
from pydrake.systems.framework import LeafSystem

#: Bundle radius drawn (m) and the force (N) at which a bundle is drawn fully red.
BUNDLE_RADIUS_M = 1.2e-3
FULL_RED_N = 150.0
#: Default camera (world frame, m): anterolateral and slightly above the knee, looking at the
#: joint line, so the whole 0-90° fall stays in view (the femur is welded supine at the origin).
CAMERA_POSITION_M = (0.1, -0.17, 0.045)
CAMERA_TARGET_M = (0.03, 0.0, -0.035)


def make_meshcat() -> Meshcat:
    """A Meshcat server bound to localhost only (Drake binds all interfaces by default)."""
    return Meshcat(MeshcatParams(host="localhost"))


class LigamentVisualizer(LeafSystem):
    """Draws each bundle as a cylinder between its attachments, scaled to its length and coloured
    from grey (slack) to red (``FULL_RED_N``); during a Meshcat recording the poses are recorded."""

    def __init__(self, meshcat: Meshcat, plant, bundles, ligament_system, period_s: float = 1 / 30,
                 prefix: str = "ligaments"):
        super().__init__()
        self._meshcat = meshcat
        self._prefix = prefix
        self._names = [b.name for b in bundles]
        self._ia = [int(plant.GetBodyByName(b.body_a).index()) for b in bundles]
        self._ib = [int(plant.GetBodyByName(b.body_b).index()) for b in bundles]
        self._pa = [np.asarray(b.p_a_m) for b in bundles]
        self._pb = [np.asarray(b.p_b_m) for b in bundles]
        self._force = self.DeclareVectorInputPort("force", len(self._names))
        self._poses = self.DeclareAbstractInputPort("body_poses", ligament_system.GetInputPort("body_poses").Allocate())
        self.DeclarePeriodicPublishEvent(period_s, 0.0, self._publish)
        self.DeclareForcedPublishEvent(self._publish)
        for name in self._names:
            meshcat.SetObject(f"{prefix}/{name}", Cylinder(BUNDLE_RADIUS_M, 1.0), Rgba(0.7, 0.7, 0.7, 1.0))

    def _publish(self, context):
        poses = self._poses.Eval(context)
        force = self._force.Eval(context)
        t = context.get_time()
        for i, name in enumerate(self._names):
            pa = poses[self._ia[i]].multiply(self._pa[i])
            pb = poses[self._ib[i]].multiply(self._pb[i])
            d = pb - pa
            length = float(np.linalg.norm(d))
            if length < 1e-9:
                continue
            z = d / length
            R = _rotation_z_to(z)
            X = RigidTransform(R, (pa + pb) / 2)
            path = f"{self._prefix}/{name}"
            self._meshcat.SetTransform(path, X, t)
            self._meshcat.SetProperty(path, "scale", [1.0, 1.0, length], t)
            red = min(1.0, max(0.0, force[i] / FULL_RED_N))
            self._meshcat.SetProperty(path, "color", [0.7 + 0.3 * red, 0.7 * (1 - red), 0.7 * (1 - red), 1.0], t)


def finish_replay(meshcat: Meshcat | None) -> str | None:
    """Stop a recording started with ``meshcat.StartRecording`` and return the self-contained
    offline replay (HTML), or None without Meshcat."""
    if meshcat is None:
        return None
    meshcat.StopRecording()
    meshcat.PublishRecording()
    return meshcat.StaticHtml()


def _rotation_z_to(z: np.ndarray) -> RotationMatrix:
    """A rotation whose z axis is the unit vector ``z``."""
    helper = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, z)
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return RotationMatrix(np.column_stack([x, y, z]))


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
