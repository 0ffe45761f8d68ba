"""Builders: the knee as a Drake diagram fragment.

``add_knee`` loads ``sdf/<anatomy>/knee_<articular>.sdf`` into a ``MultibodyPlant``, welds the femur
supine (horizontal, anterior up, so gravity pulls the tibia into flexion), connects femur→tibia with
a 6-DOF ``RpyFloatingJoint`` whose coordinates are the Grood–Suntay angles (see
:mod:`knee_drake.model.kinematics`), adds the ligament bundles as one :class:`LigamentSystem`, and returns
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

from knee_drake.data.anatomy import Anatomy, load_anatomy
from knee_drake.systems.contact import ContactReporter
from knee_drake.errors import KneeDrakeError
from knee_drake.model.kinematics import IDX_FLEXION, JCS_FRAME_ROTATION
from knee_drake.model.ligaments import LIGAMENT_WRAPPINGS, Bundle, LigamentSystem, apply_edits, lenhart_group, ligament_set
from knee_drake.model import patellofemoral as pf
from knee_drake.model.constraint_model import link_line_bundles, sdf_name
from knee_drake.model.wrap_cylinder import LENHART_ALL_WRAPPED_GROUPS, LENHART_WRAP_OBJECTS
from knee_drake.model.wrap_ellipsoid import LENHART_WRAPPED_GROUPS, wrapped_reference_lengths

#: Femur pose in world (supine): femur +x (anterior) → world +z (up), femur +y (towards the hip)
#: → world −x, femur +z (lateral) → world −y. Gravity (−z world) then points along the femur's
#: posterior axis, the thesis's supine passive-flexion set-up.
R_WORLD_FEMUR_SUPINE = RotationMatrix(np.array([[0.0, -1.0, 0.0],
                                                [0.0, 0.0, -1.0],
                                                [1.0, 0.0, 0.0]]))

#: Contact model each articular variant needs.
CONTACT_MODEL = {"spherical": "point", "constraint_based": "point", "mesh": "hydroelastic_with_fallback",
                 "cartilage": "hydroelastic_with_fallback"}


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
    #: M3 only (``knee.patella: true``), else None: the patella body, the femur→patella joint
    #: (:mod:`knee_drake.model.patellofemoral` conventions), the tendon system, the quadriceps source and
    #: the data/handles (:class:`knee_drake.model.patellofemoral.PatellaHandles`).
    patella: object = None
    patella_joint: object = None
    tendons: object = None
    quadriceps: object = None
    patella_handles: object = None
    #: ``knee.menisci: true`` only, else None: :class:`knee_drake.build.menisci.MenisciHandles`
    #: (bodies, joints, geometries, initial poses) and the meniscus contact reporter.
    menisci: object = None
    meniscus_reporter: object = None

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



def add_jcs_joint(plant, femur, tibia, angular_damping_N_m_s: float) -> RpyFloatingJoint:
    """The 6-DOF femur→tibia joint whose coordinates are the Grood–Suntay angles
    (:data:`knee_drake.model.kinematics.JCS_FRAME_ROTATION` orients both joint frames) and the
    translation of the tibia origin; damping on the angular velocity only."""
    X_J = RigidTransform(JCS_FRAME_ROTATION, [0.0, 0.0, 0.0])
    frame_f = plant.AddFrame(FixedOffsetFrame("femur_jcs", femur.body_frame(), X_J))
    frame_t = plant.AddFrame(FixedOffsetFrame("tibia_jcs", tibia.body_frame(), X_J))
    return plant.AddJoint(RpyFloatingJoint("knee_jcs", frame_f, frame_t,
                                           angular_damping=float(angular_damping_N_m_s),
                                           translational_damping=0.0))

def knee_plant_config(plant_config, articular: str, patella: bool = False):
    """A copy of ``plant_config`` with what the knee needs: the variant's contact model and
    ``adjacent_bodies_collision_filters = False`` (True silently removes femur–tibia contact once
    the joint connects them: MISSION.md §7). With the patella the model is
    ``hydroelastic_with_fallback`` (hydroelastic patellofemoral contact; point-contact geometries
    such as the spherical knee's condyles fall back to point contact, unchanged)."""
    cfg = copy.deepcopy(plant_config)
    cfg.contact_model = "hydroelastic_with_fallback" if patella else CONTACT_MODEL[articular]
    cfg.adjacent_bodies_collision_filters = False
    return cfg


def build_bundles(anatomy: Anatomy, ligaments_config, knee_config=None) -> list[Bundle]:
    """The anatomy's bundles after the scenario's condition and surgery edits, with the scenario's
    damping applied to every bundle. With ``knee_config`` of the constraint-based knee and
    ``constraint_bundles: link_line`` the mechanism's link bundles are first moved onto its links
    (:func:`knee_drake.model.constraint_model.link_line_bundles`), so edits apply to those."""
    elements, groups = ligament_set(anatomy, getattr(ligaments_config, "set", "bundles12"))
    if (knee_config is not None and knee_config.articular == "constraint_based"
            and getattr(knee_config, "constraint_bundles", "lenhart") == "link_line"):
        elements = link_line_bundles(elements, knee_config.constraint_reference, anatomy.name)
    wraps = ligament_wraps(elements, ligaments_config)
    if wraps:
        # A wrapped fibre keeps its Lenhart reference strain at 0°: L0 scales with the wrapped
        # over the straight reference length (k in N/strain kept, K2 = k/L0, K1 = K2/(4 eps1 L0)).
        wrapped = wrapped_reference_lengths(elements, wraps)
        rescaled = []
        for b in elements:
            if b.name in wrapped:
                slack = b.slack_length_m * wrapped[b.name] / b.reference_length_m()
                k2 = b.linear_stiffness_N_per_strain / slack
                b = dataclasses.replace(b, slack_length_m=slack, k2=k2, k1=k2 / (4.0 * b.eps1 * slack))
            rescaled.append(b)
        elements = rescaled
    bundles = apply_edits(elements, list(ligaments_config.edits), condition=ligaments_config.condition,
                          groups=groups)
    damping = float(ligaments_config.damping_N_s_per_m)
    if damping:
        bundles = [dataclasses.replace(b, damping_N_s_per_m=damping) for b in bundles]
    return bundles


def ligament_wraps(bundles, ligaments_config) -> dict:
    """Wrap surfaces of the scenario's wrapping option: ``{bundle name: surface}`` for the bundles
    present (empty for ``none``). ``lenhart_ellipsoids``: each fibre of a Lenhart MCL group gets its
    tibia-fixed ellipsoid (knee_drake.model.wrap_ellipsoid.LENHART_WRAPPED_GROUPS); ``lenhart_all``: also
    each pCAP fibre the femur-fixed cylinder Capsule_r (wrap_cylinder.LENHART_ALL_WRAPPED_GROUPS)."""
    mode = getattr(ligaments_config, "wrapping", "none")
    if mode == "none":
        return {}
    if mode not in LIGAMENT_WRAPPINGS:
        raise KneeDrakeError(f"knee.ligaments.wrapping: unknown option {mode!r}; "
                             f"known: {', '.join(LIGAMENT_WRAPPINGS)}")
    groups = LENHART_ALL_WRAPPED_GROUPS if mode == "lenhart_all" else LENHART_WRAPPED_GROUPS
    out = {}
    for b in bundles:
        group = lenhart_group(b.name)
        if group in groups:
            out[b.name] = LENHART_WRAP_OBJECTS[groups[group]]
    return out


def add_knee(builder, knee_config, plant_config, num_extra_force_inputs: int = 0,
             before_finalize=None) -> KneeModel:
    """Add the knee (plant, scene graph, ligament system, contact reporter) to ``builder``.

    ``knee_config`` is a :class:`knee_drake.app.scenarios.KneeConfig`; ``plant_config`` a
    ``MultibodyPlantConfig``. ``num_extra_force_inputs`` reserves inputs on the spatial-force
    multiplexer for other force systems (drawer load, tendons). ``before_finalize(plant, femur,
    tibia)``, if given, is called just before ``plant.Finalize()`` (after the femur weld and the
    knee joint), so a caller can add frames and force elements (e.g. the drawer's foot-hold
    bushing, :mod:`knee_drake.experiments.drawer`)."""
    with_patella = bool(knee_config.patella)
    anatomy = load_anatomy(knee_config.anatomy)
    articular = knee_config.articular
    sdf = anatomy.sdf_path(articular)
    reference = getattr(knee_config, "constraint_reference", "thesis_4link")
    condyle_method = getattr(knee_config, "condyle_method", "table_3_1")
    if articular == "constraint_based" and (reference, condyle_method) != ("thesis_4link", "table_3_1"):
        sdf = sdf.with_name(sdf_name(reference, condyle_method))
        if not sdf.is_file():
            raise KneeDrakeError(f"knee.constraint_reference / knee.condyle_method: {sdf} missing "
                                 "(tools/generate_constraint_condyles.py)")
    link_boxes = sdf_link_mesh_boxes(sdf)  # also a clear error for a malformed .obj
    pf_data = None
    if with_patella:  # M3: knee_drake.model.patellofemoral
        pf_data = pf.load_patellofemoral(anatomy.folder)
    plant, scene_graph = AddMultibodyPlant(knee_plant_config(plant_config, articular, with_patella), builder)
    parser = Parser(plant)
    try:
        parser.package_map().PopulateFromFolder(str(anatomy.folder))
        parser.AddModels(str(sdf))
    except RuntimeError as e:
        raise KneeDrakeError(f"{sdf}: Drake cannot load the knee model: {_first_lines(e)}") from None
    for link in ("femur", "tibia"):
        if not plant.HasBodyNamed(link):
            raise KneeDrakeError(f"{sdf}: the model has no link named '{link}' (it needs 'femur' and 'tibia')")
    femur = plant.GetBodyByName("femur")
    tibia = plant.GetBodyByName("tibia")
    plant.WeldFrames(plant.world_frame(), femur.body_frame(), RigidTransform(R_WORLD_FEMUR_SUPINE, [0.0, 0.0, 0.0]))
    joint = add_jcs_joint(plant, femur, tibia, knee_config.joint_angular_damping_N_m_s)
    pf_handles = pf.add_patella_bodies(plant, parser, femur, pf_data) if with_patella else None
    menisci = None
    if getattr(knee_config, "menisci", False):
        from knee_drake.build.menisci import add_meniscus_bodies

        menisci = add_meniscus_bodies(plant, tibia, anatomy.folder, articular)
    if before_finalize is not None:
        before_finalize(plant, femur, tibia)
    try:
        plant.Finalize()
    except RuntimeError as e:
        raise KneeDrakeError(f"{sdf}: Drake cannot finalize the knee model: {_first_lines(e)}") from None
    if with_patella:
        pf.filter_patella_collisions(plant, scene_graph, pf_handles, femur, tibia)
        pf.set_default_patella_pose(pf_handles, pt_slack_scale(knee_config, pf_data))
    if menisci is not None:
        from knee_drake.build.menisci import filter_meniscus_collisions

        filter_meniscus_collisions(plant, scene_graph, menisci, femur, tibia,
                                   pf_handles.patella if pf_handles else None)

    for body in (femur, tibia):
        if not plant.GetCollisionGeometriesForBody(body):
            raise KneeDrakeError(
                f"{sdf}: link '{body.name()}' has no <collision> geometry: without the condyle/plateau "
                f"contact the tibia would sink into the femur (restore the collision elements)")

    bundles = build_bundles(anatomy, knee_config.ligaments, knee_config)
    check_attachments(bundles, link_boxes, where=str(anatomy.ligaments_csv))
    wraps = ligament_wraps(bundles, knee_config.ligaments)
    if menisci is not None:  # the meniscal ligaments join the one ligament system (same law)
        bundles = bundles + meniscal_bundles(menisci, knee_config.ligaments)
    ligaments = builder.AddNamedSystem("ligaments", LigamentSystem(plant, bundles, wraps=wraps))
    builder.Connect(plant.get_body_poses_output_port(), ligaments.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    ligaments.GetInputPort("body_spatial_velocities"))
    n_own = 2 if with_patella else 1
    mux = builder.AddNamedSystem("spatial_forces", ExternallyAppliedSpatialForceMultiplexer(n_own + num_extra_force_inputs))
    builder.Connect(ligaments.GetOutputPort("spatial_forces"), mux.get_input_port(0))
    builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())
    tendons = quadriceps = None
    if with_patella:
        scale = pt_slack_scale(knee_config, pf_data)
        tendons = builder.AddNamedSystem("tendons", pf.TendonSystem(plant, femur, tibia, pf_handles.patella, pf_data, scale))
        builder.Connect(plant.get_body_poses_output_port(), tendons.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(), tendons.GetInputPort("body_spatial_velocities"))
        builder.Connect(tendons.GetOutputPort("spatial_forces"), mux.get_input_port(1))
        quadriceps = builder.AddNamedSystem("quadriceps", pf.QuadricepsForce(plant, joint.position_start() + IDX_FLEXION))
        builder.Connect(plant.get_state_output_port(), quadriceps.GetInputPort("state"))
        builder.Connect(quadriceps.GetOutputPort("force"), tendons.GetInputPort("quadriceps_force"))
    reporter = builder.AddNamedSystem("contact_reporter", ContactReporter(plant, scene_graph))
    builder.Connect(plant.get_contact_results_output_port(), reporter.get_input_port())
    meniscus_reporter = None
    if menisci is not None:
        from knee_drake.systems.menisci import MeniscusContactReporter

        meniscus_reporter = builder.AddNamedSystem("meniscus_contact_reporter", MeniscusContactReporter(
            plant, menisci.superior, menisci.inferior))
        builder.Connect(plant.get_contact_results_output_port(), meniscus_reporter.get_input_port())
    return KneeModel(plant=plant, scene_graph=scene_graph, anatomy=anatomy, articular=articular, femur=femur,
                     tibia=tibia, joint=joint, bundles=bundles, ligaments=ligaments, contact_reporter=reporter,
                     force_mux=mux, spare_force_inputs=[mux.get_input_port(i + n_own) for i in range(num_extra_force_inputs)],
                     patella=pf_handles.patella if pf_handles else None,
                     patella_joint=pf_handles.joint if pf_handles else None,
                     tendons=tendons, quadriceps=quadriceps, patella_handles=pf_handles,
                     menisci=menisci, meniscus_reporter=meniscus_reporter)


def meniscal_bundles(menisci, ligaments_config) -> list[Bundle]:
    """The meniscal ligaments (smith2019.osim), with the scenario's ligament damping as every
    other bundle; the ligament condition and edits do not touch them."""
    damping = float(ligaments_config.damping_N_s_per_m)
    return [dataclasses.replace(b, damping_N_s_per_m=damping) if damping else b for b in menisci.bundles]



def pt_slack_scale(knee_config, pf_data) -> float:
    """Patellar-tendon slack / MRI-pose length: ``knee.pt_slack_scale``, or (0) the thesis rule's
    solved value from patellofemoral.yaml (1.0 when it has none)."""
    if knee_config.pt_slack_scale:
        return float(knee_config.pt_slack_scale)
    return pf_data.pt_slack_scale if pf_data.pt_slack_scale is not None else 1.0


# ---------------------------------------------------------------------------
# Data-file checks: meshes referenced by the SDF and ligament attachment points
# ---------------------------------------------------------------------------

#: Attachment points may lie this far outside their bone's mesh bounding box (m): the
#: Lenhart points are up to ~5 mm outside the (partial) distal-femur mesh's box.
ATTACHMENT_MARGIN_M = 0.010

_BOX_CACHE: dict = {}


def _first_lines(error, n: int = 3) -> str:
    lines = [ln for ln in str(error).splitlines() if ln.strip()]
    return " ".join(lines[:n]) or type(error).__name__


def obj_bounding_box(path):
    """(min, max) corners (m) of the vertices of a Wavefront .obj; raises KneeDrakeError
    naming the file and line for a malformed or truncated file (bad vertex line, face index
    beyond the vertices, no vertices or no faces)."""
    from pathlib import Path

    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        raise KneeDrakeError(f"{path}: mesh file not found") from None
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    if key in _BOX_CACHE:
        return _BOX_CACHE[key]
    verts = []
    n_faces = 0
    try:
        with open(path, encoding="utf-8", errors="strict") as handle:
            for lineno, line in enumerate(handle, start=1):
                parts = line.split()
                if not parts:
                    continue
                if parts[0] == "v":
                    try:
                        xyz = [float(t) for t in parts[1:4]]
                    except ValueError:
                        xyz = []
                    if len(xyz) != 3 or not all(np.isfinite(xyz)):
                        raise KneeDrakeError(f"{path}: line {lineno}: malformed vertex {line.strip()[:60]!r} "
                                             f"(truncated or corrupt mesh?)")
                    verts.append(xyz)
                elif parts[0] == "f":
                    try:
                        idx = [int(t.split("/")[0]) for t in parts[1:]]
                    except ValueError:
                        idx = []
                    if len(idx) < 3 or any(i == 0 or abs(i) > len(verts) for i in idx):
                        raise KneeDrakeError(f"{path}: line {lineno}: malformed face {line.strip()[:60]!r} "
                                             f"({len(verts)} vertices read so far; truncated or corrupt mesh?)")
                    n_faces += 1
    except UnicodeDecodeError as e:
        raise KneeDrakeError(f"{path}: not a text .obj mesh ({e})") from None
    if not verts or not n_faces:
        raise KneeDrakeError(f"{path}: mesh has {len(verts)} vertices and {n_faces} faces "
                             f"(empty or truncated file?)")
    v = np.asarray(verts)
    box = (v.min(axis=0), v.max(axis=0))
    _BOX_CACHE[key] = box
    return box


def sdf_link_mesh_boxes(sdf_path) -> dict:
    """``{link name: (min, max)}``: the union of the bounding boxes (link frame, m) of the
    .obj meshes each link of an SDFormat file references (visual and collision; ``<scale>``
    and the geometry ``<pose>`` translation/rotation applied). Links without .obj meshes are
    left out. A malformed .obj raises KneeDrakeError naming it; a malformed SDF is left to
    Drake's parser."""
    import xml.etree.ElementTree as ET
    from pathlib import Path

    from pydrake.math import RollPitchYaw

    sdf_path = Path(sdf_path)
    try:
        root = ET.parse(sdf_path).getroot()
    except (ET.ParseError, OSError):
        return {}
    boxes = {}
    for link in root.iter("link"):
        lo, hi = [], []
        for geom_parent in list(link.iter("visual")) + list(link.iter("collision")):
            mesh = geom_parent.find("geometry/mesh")
            uri = mesh.findtext("uri", "").strip() if mesh is not None else ""
            if not uri.lower().endswith(".obj"):
                continue
            uri = uri.removeprefix("file://")
            if uri.startswith("package://"):
                continue
            mesh_path = (sdf_path.parent / uri) if not Path(uri).is_absolute() else Path(uri)
            b_lo, b_hi = obj_bounding_box(mesh_path)
            scale = np.array([float(t) for t in (mesh.findtext("scale") or "1 1 1").split()][:3])
            corners = np.array([[x, y, z] for x in (b_lo[0], b_hi[0]) for y in (b_lo[1], b_hi[1])
                                for z in (b_lo[2], b_hi[2])]) * scale
            pose = [float(t) for t in (geom_parent.findtext("pose") or "0 0 0 0 0 0").split()]
            pose += [0.0] * (6 - len(pose))
            R = RollPitchYaw(pose[3:6]).ToRotationMatrix().matrix()
            corners = corners @ R.T + np.array(pose[:3])
            lo.append(corners.min(axis=0))
            hi.append(corners.max(axis=0))
        if lo:
            boxes[link.get("name")] = (np.min(lo, axis=0), np.max(hi, axis=0))
    return boxes


def check_attachments(bundles, link_boxes: dict, margin_m: float = ATTACHMENT_MARGIN_M,
                      where: str = "ligaments") -> None:
    """Every bundle's attachment points must lie within their body's mesh bounding box (the
    union of the link's meshes, e.g. tibia + fibula) grown by ``margin_m``; raises one
    KneeDrakeError naming each bundle, the point and how far outside it lies."""
    problems = []
    for b in bundles:
        for body, p, what in ((b.body_a, b.p_a_m, "femoral" if b.body_a == "femur" else b.body_a),
                              (b.body_b, b.p_b_m, "tibial" if b.body_b == "tibia" else b.body_b)):
            box = link_boxes.get(body)
            if box is None:
                continue
            lo, hi = box[0] - margin_m, box[1] + margin_m
            outside = float(np.max(np.concatenate([lo - p, p - hi])))
            if outside > 0.0:
                problems.append(
                    f"bundle {b.name}: {what} attachment ({', '.join(f'{1e3 * v:.1f}' for v in p)}) mm lies "
                    f"{1e3 * outside:.1f} mm outside the {body} meshes' bounding box "
                    f"[{', '.join(f'{1e3 * v:.0f}' for v in box[0])}]..[{', '.join(f'{1e3 * v:.0f}' for v in box[1])}] mm "
                    f"(+ {1e3 * margin_m:.0f} mm margin)")
    if problems:
        raise KneeDrakeError(f"{where}: {len(problems)} attachment point(s) off the bone", problems)


# ---------------------------------------------------------------------------
# The knee inside another model (E6: the detailed right knee in the full body)
# ---------------------------------------------------------------------------


@dataclass
class AttachedKnee:
    """Knee bodies loaded into an existing (not yet finalized) plant by :func:`attach_knee`."""

    anatomy: Anatomy
    articular: str
    femur: object
    tibia: object
    joint: RpyFloatingJoint
    model_instance: object
    link_boxes: dict


def attach_knee(plant, parser, knee_config, parent_frame, X_PF: RigidTransform, child_body=None,
                X_TC: RigidTransform | None = None) -> AttachedKnee:
    """Load the knee's ``femur`` and ``tibia`` links into ``plant`` (before ``Finalize``): the knee
    femur is welded to ``parent_frame`` at ``X_PF`` (pose of the Lenhart femur frame in the parent
    frame), the tibia hangs on the 6-DOF Grood–Suntay ``RpyFloatingJoint`` exactly as in
    :func:`add_knee`, and ``child_body`` (e.g. a body model's shank, which must have no inboard
    joint) is welded to the knee tibia at ``X_TC`` (its pose in the tibia frame). The plant's config
    must use the knee's contact model and ``adjacent_bodies_collision_filters = False``.
    After ``Finalize`` call :func:`add_knee_systems`. The patella is not supported here yet."""
    if knee_config.patella:
        raise KneeDrakeError("knee.patella: the patellofemoral knee cannot be attached to a body model yet")
    anatomy = load_anatomy(knee_config.anatomy)
    sdf = anatomy.sdf_path(knee_config.articular)
    link_boxes = sdf_link_mesh_boxes(sdf)
    try:
        parser.package_map().PopulateFromFolder(str(anatomy.folder))
        (instance,) = parser.AddModels(str(sdf))
    except (RuntimeError, ValueError) as e:
        raise KneeDrakeError(f"{sdf}: Drake cannot load the knee model: {_first_lines(e)}") from None
    femur = plant.GetBodyByName("femur", instance)
    tibia = plant.GetBodyByName("tibia", instance)
    plant.WeldFrames(parent_frame, femur.body_frame(), X_PF)
    joint = add_jcs_joint(plant, femur, tibia, knee_config.joint_angular_damping_N_m_s)
    if child_body is not None:
        plant.WeldFrames(tibia.body_frame(), child_body.body_frame(), X_TC or RigidTransform())
    return AttachedKnee(anatomy=anatomy, articular=knee_config.articular, femur=femur, tibia=tibia, joint=joint,
                        model_instance=instance, link_boxes=link_boxes)


def add_knee_systems(builder, plant, scene_graph, attached: AttachedKnee, knee_config,
                     num_extra_force_inputs: int = 0) -> KneeModel:
    """The ligament system, spatial-force multiplexer (its output drives the plant's applied
    spatial force input; ``num_extra_force_inputs`` spare inputs for other force systems) and the
    contact reporter of an attached knee, after ``plant.Finalize()``."""
    for body in (attached.femur, attached.tibia):
        if not plant.GetCollisionGeometriesForBody(body):
            raise KneeDrakeError(f"knee link '{body.name()}' has no <collision> geometry")
    bundles = build_bundles(attached.anatomy, knee_config.ligaments, knee_config)
    check_attachments(bundles, attached.link_boxes, where=str(attached.anatomy.ligaments_csv))
    ligaments = builder.AddNamedSystem("ligaments", LigamentSystem(plant, bundles, wraps=ligament_wraps(bundles, knee_config.ligaments)))
    builder.Connect(plant.get_body_poses_output_port(), ligaments.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), ligaments.GetInputPort("body_spatial_velocities"))
    mux = builder.AddNamedSystem("spatial_forces", ExternallyAppliedSpatialForceMultiplexer(1 + num_extra_force_inputs))
    builder.Connect(ligaments.GetOutputPort("spatial_forces"), mux.get_input_port(0))
    builder.Connect(mux.get_output_port(), plant.get_applied_spatial_force_input_port())
    reporter = builder.AddNamedSystem("contact_reporter", ContactReporter(plant, scene_graph))
    builder.Connect(plant.get_contact_results_output_port(), reporter.get_input_port())
    return KneeModel(plant=plant, scene_graph=scene_graph, anatomy=attached.anatomy, articular=attached.articular,
                     femur=attached.femur, tibia=attached.tibia, joint=attached.joint, bundles=bundles,
                     ligaments=ligaments, contact_reporter=reporter, force_mux=mux,
                     spare_force_inputs=[mux.get_input_port(i + 1) for i in range(num_extra_force_inputs)])
