"""A force audit of our knee at OpenSim-JAM's own states (issue #16; docs/jam_audit.md).

JAM's released runs on our model file (github clnsmith/opensim-jam fb77705, read with
:mod:`knee_drake.data.jam_release`) give, per sample, the knee_r and pf_r coordinates and every
force element's force (ForceReporter). Their trajectories differ from ours, so forces compared along
the two runs cannot name the cause of a kinematic difference. Here our knee is put at JAM's pose
(:mod:`knee_drake.model.knee_r_coordinates`'s inverse map; velocities zero: a quasi-static audit)
and each of OUR force elements is evaluated there:

- every ligament fibre (femur-tibia set with its wraps, ITB1, the patellofemoral ligaments), the PT
  elements and each rig muscle (its scenario's activation, curves, passive strain; rigid tendon):
  tension ``F`` (N) and path length ``L`` (m) from the systems' own output ports;
- the articular contact (tibiofemoral, patellofemoral): the hydroelastic contact surfaces of the
  pose (``QueryObject.ComputeContactSurfacesWithFallback``) and their integrated pressure
  ``sum p A n`` over each triangle (the elastic force; no friction, no Hunt-Crossley dissipation,
  which are zero at rest; JAM's elastic foundation has neither);
- gravity on each moving body, and an applied load (the drawer's).

Generalized forces are taken in JAM's own coordinates (the tibia's knee_add/rot/tx/ty/tz_r, the
patella's six pf_*_r, and knee_flex_r, which the rig prescribes) by virtual work: a path element
gives ``-F dL/dq`` (exact for any frictionless path, wraps included), a spatial force on a body
``F . dp/dq + M . dtheta/dq`` with the body's motion per coordinate from central differences of the
pose map. knee_rot_r's generalized force is the moment about the tibia's long axis through its
origin (N·m; + internal); knee_t*_r's the force along the femur_distal_r axes (N). Summed, it is our
model's residual at JAM's state: the direction our knee would move away from JAM's pose.

With JAM's forces on our moment arms (``jam_force * -dL/dq`` per element) the same sum is JAM's
residual in our geometry, so each element's share of the difference is
``(F_ours - F_JAM) * -dL/dq``. SI inside; the tables the tool prints are in N, N·m, mm, deg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import HydroelasticContactRepresentation
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix
from pydrake.systems.framework import DiagramBuilder

from knee_drake.build.knee import add_knee
from knee_drake.build.rig_muscles import add_rig_muscles
from knee_drake.errors import KneeDrakeError
from knee_drake.model.knee_r_coordinates import joint_pose
from knee_drake.systems.coordinate_dampers import JOINT_COORDINATES
from knee_drake.model.patellofemoral import (TENDON_NAMES, PatellarTendonFibres, load_patellar_tendon_fibres,
                                             pt_fibre_lengths)

__all__ = ["TIBIA_COORDINATES", "PATELLA_COORDINATES", "COORDINATES", "FREE_COORDINATES", "AuditModel", "AuditResult",
           "JamContext", "build_audit_model", "jam_coordinates_at", "jam_speeds_at", "set_jam_pose", "audit_at",
           "contact_wrenches", "gravity_wrenches", "jam_element_forces", "element_kind", "group_of", "compare",
           "stiffness", "equilibrium_shift", "patella_on", "osim_bodies", "femur_in_ground",
           "pt_fibres", "pt_generalized", "jam_contact_generalized", "jam_gravity_generalized", "jam_damper_generalized",
           "flexion_drive_generalized"]

#: The tibia's free knee_r coordinates (knee_flex_r is prescribed by the rig; reported apart).
TIBIA_COORDINATES = ("knee_add_r", "knee_rot_r", "knee_tx_r", "knee_ty_r", "knee_tz_r")
#: The patella's six pf_r coordinates.
PATELLA_COORDINATES = ("pf_flex_r", "pf_rot_r", "pf_tilt_r", "pf_tx_r", "pf_ty_r", "pf_tz_r")
#: Every coordinate the audit reports a generalized force on, the prescribed flexion first.
COORDINATES = ("knee_flex_r",) + TIBIA_COORDINATES + PATELLA_COORDINATES
#: Central-difference step of the pose map (rad for angles, m for translations): the path lengths'
#: curvature error is O(step^2), the wrap solvers' noise ~1e-12 m.
FD_STEP = 1e-5


def element_kind(name: str) -> str:
    """The group an element name belongs to (a Lenhart fibre's prefix without its number, the PT,
    a muscle's name)."""
    return name.rstrip("0123456789_") if name[-1:].isdigit() else name


@dataclass
class AuditModel:
    """A built knee for the audit: the diagram and its context, the knee handles, the rig muscles
    (or None) and the force-element systems with their element names."""

    diagram: object
    context: object
    knee: object
    muscles: object | None
    #: [(kind, system, names)] with kind ligament | pf_ligament | tendon | muscle; each system has
    #: vector output ports ``length`` (m) and ``force`` (N) in ``names`` order.
    path_systems: list = field(default_factory=list)
    #: Bodies that move relative to the femur (tibia, patella), by name.
    moving_bodies: dict = field(default_factory=dict)

    @property
    def plant(self):
        return self.knee.plant

    @property
    def plant_context(self):
        return self.knee.plant.GetMyMutableContextFromRoot(self.context)


def build_audit_model(knee_config, plant_config, X_WF: RigidTransform | None = None,
                      muscle_activation: float | None = 0.02, muscle_curves: str = "millard2012",
                      muscle_passive_strain: str = "osim", muscle_pose: dict | None = None,
                      patella_partner: str = "trochlea", muscle_fiber_damping: float = 0.0) -> AuditModel:
    """Our knee of ``knee_config`` (a KneeConfig; the scenario's) with the femur welded at ``X_WF``
    (None: supine as the passive-flexion rig) and, unless ``muscle_activation`` is None, the
    knee-crossing rig muscles at that constant activation (0-1), curve set, passive strain and
    locked hip/ankle ``muscle_pose`` (Lenhart coordinates, rad; None = JAM's passive pose), as
    :func:`knee_drake.build.rig_muscles.add_rig_muscles` adds them to the scenarios.
    ``patella_partner``: the femoral surface the patella touches: ``trochlea`` (our model's,
    sdf/lenhart2015/README_patellofemoral.md), or the path of a triangle mesh (.obj, m, femur frame)
    registered on the femur as a rigid hydroelastic surface for the patella only (an audit-only
    variant; Lenhart's cartilage, the .osim's pf_contact target, is the knee option
    ``knee.patellofemoral_partner: lenhart_cartilage``). ``muscle_fiber_damping``: the rig muscles'
    fibre damping (laws.muscle.MuscleParams.fiber_damping; the scenario's ``muscle_fiber_damping``)."""
    if getattr(knee_config, "menisci", False):
        raise KneeDrakeError("jam audit: knee.menisci must be false (lenhart2015.osim has no menisci, as the "
                             "jam_release scenarios)")
    builder = DiagramBuilder()
    tone = muscle_activation is not None
    extra_geometry = {}

    def register_partner(plant, femur, tibia):
        from pydrake.geometry import AddContactMaterial, AddRigidHydroelasticProperties, Mesh, ProximityProperties
        from pydrake.multibody.plant import CoulombFriction

        props = ProximityProperties()
        AddRigidHydroelasticProperties(0.002, props)
        AddContactMaterial(dissipation=1.0, point_stiffness=1e7, friction=CoulombFriction(0.0, 0.0), properties=props)
        extra_geometry["id"] = plant.RegisterCollisionGeometry(femur, RigidTransform(), Mesh(str(patella_partner)),
                                                               "audit_patella_partner", props)

    hook = None if patella_partner == "trochlea" else register_partner
    knee = add_knee(builder, knee_config, plant_config, num_extra_force_inputs=1 if tone else 0, X_WF=X_WF,
                    before_finalize=hook)
    ms = None
    if tone:
        ms, _ = add_rig_muscles(builder, knee, float(muscle_activation), knee.spare_force_inputs[0], 0.01,
                                curves=muscle_curves, pose=muscle_pose, passive_strain=muscle_passive_strain,
                                fiber_damping=muscle_fiber_damping, check_step=False)  # never stepped
    if hook is not None:
        patella_on(knee, extra_geometry["id"])
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    model = AuditModel(diagram=diagram, context=context, knee=knee, muscles=ms)
    model.path_systems.append(("ligament", knee.ligaments, list(knee.ligaments.bundle_names)))
    pfl = knee.systems.get("patellofemoral_ligaments")
    if pfl is not None:
        model.path_systems.append(("pf_ligament", pfl, list(pfl.bundle_names)))
    if knee.tendons is not None:
        # the tendon system's own element names: the thesis PT + QT, or PT1-PT6 + QT (knee.patellar_tendon_fibres)
        model.path_systems.append(("tendon", knee.tendons, list(getattr(knee.tendons, "names", TENDON_NAMES))))
    if ms is not None:
        model.path_systems.append(("muscle", ms, list(ms.muscle_names)))
    model.moving_bodies = {"tibia": knee.tibia}
    if knee.patella is not None:
        model.moving_bodies["patella"] = knee.patella
    return model


def patella_on(knee, partner_id) -> None:
    """The patella touches the femur's geometry ``partner_id`` instead of the trochlea, which touches
    nothing else (model-level collision filters, before any context exists)."""
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    if knee.patella is None:
        raise KneeDrakeError("jam audit: patella_partner needs knee.patella")
    plant, sg = knee.plant, knee.scene_graph
    pat = GeometrySet(plant.GetCollisionGeometriesForBody(knee.patella))
    partner = GeometrySet([partner_id])
    mgr = sg.collision_filter_manager()
    mgr.Apply(CollisionFilterDeclaration().ExcludeBetween(pat, GeometrySet([knee.patella_handles.partner_id])))
    mgr.Apply(CollisionFilterDeclaration().ExcludeBetween(partner, GeometrySet(plant.GetCollisionGeometriesForBody(knee.tibia))))
    mgr.Apply(CollisionFilterDeclaration().AllowBetween(pat, partner))


def jam_coordinates_at(states, t: float) -> dict:
    """knee_r and pf_r coordinates {name: rad or m} of JAM's states table (read_sto) at time ``t`` (s),
    linear between samples."""
    out = {}
    for joint, names in (("knee_r", ("knee_flex_r",) + TIBIA_COORDINATES), ("pf_r", PATELLA_COORDINATES)):
        for n in names:
            out[n] = float(np.interp(t, states.time, states[f"/jointset/{joint}/{n}/value"]))
    return out


def _set_rpy_joint(joint, plant, plant_context, X_PC: RigidTransform) -> None:
    """Set an RpyFloatingJoint so that its child body is at ``X_PC`` in its parent body."""
    X_PJp = joint.frame_on_parent().GetFixedPoseInBodyFrame()
    X_CJc = joint.frame_on_child().GetFixedPoseInBodyFrame()
    X_JpJc = X_PJp.inverse() @ X_PC @ X_CJc
    joint.set_angles(plant_context, RollPitchYaw(X_JpJc.rotation()).vector())
    joint.SetTranslation(plant_context, X_JpJc.translation())


def set_jam_pose(model: AuditModel, coordinates: dict) -> None:
    """Put our tibia and patella where JAM's knee_r / pf_r ``coordinates`` {name: rad or m} put
    tibia_proximal_r and patella_r in femur_distal_r (our femur, tibia and patella body frames are
    those frames, sdf/lenhart2015/README.md); all velocities zero."""
    knee, pc = model.knee, model.plant_context
    plant = knee.plant
    R, p = joint_pose("knee_r", coordinates)
    _set_rpy_joint(knee.joint, plant, pc, RigidTransform(RotationMatrix(R), p))
    if knee.patella is not None:
        R, p = joint_pose("pf_r", coordinates)
        _set_rpy_joint(knee.patella_joint, plant, pc, RigidTransform(RotationMatrix(R), p))
    plant.SetVelocities(pc, np.zeros(plant.num_velocities()))


def _path_state(model: AuditModel) -> tuple[np.ndarray, np.ndarray]:
    lengths, forces = [], []
    for _, system, _ in model.path_systems:
        sc = system.GetMyContextFromRoot(model.context)
        lengths.append(np.array(system.GetOutputPort("length").Eval(sc), float))
        forces.append(np.array(system.GetOutputPort("force").Eval(sc), float))
    return np.concatenate(lengths), np.concatenate(forces)


def _body_poses(model: AuditModel) -> dict:
    pc = model.plant_context
    X_WF = model.knee.femur.EvalPoseInWorld(pc)
    return {n: X_WF.inverse() @ b.EvalPoseInWorld(pc) for n, b in model.moving_bodies.items()}


def _vee(A: np.ndarray) -> np.ndarray:
    S = 0.5 * (A - A.T)
    return np.array([S[2, 1], S[0, 2], S[1, 0]])


def _jacobians(model: AuditModel, coordinates: dict, step: float = FD_STEP):
    """dL/dq (n_elements, n_coord) and each moving body's twist per coordinate {body: (n_coord, 2, 3)
    [omega, v of its origin] in the femur frame}, by central differences of the pose map."""
    dL, twists = [], {n: [] for n in model.moving_bodies}
    for name in COORDINATES:
        plus, minus = dict(coordinates), dict(coordinates)
        plus[name] += step
        minus[name] -= step
        set_jam_pose(model, plus)
        Lp, Xp = _path_state(model)[0], _body_poses(model)
        set_jam_pose(model, minus)
        Lm, Xm = _path_state(model)[0], _body_poses(model)
        dL.append((Lp - Lm) / (2 * step))
        for n in model.moving_bodies:
            Rp, Rm = Xp[n].rotation().matrix(), Xm[n].rotation().matrix()
            w = _vee(Rp @ Rm.T) / (2 * step)
            v = (Xp[n].translation() - Xm[n].translation()) / (2 * step)
            twists[n].append((w, v))
    set_jam_pose(model, coordinates)
    return np.array(dL).T, {n: np.array(t) for n, t in twists.items()}


def _wrench_generalized(twist: np.ndarray, F_F: np.ndarray, M_F: np.ndarray) -> np.ndarray:
    """Generalized force (n_coord,) of a force ``F_F`` at the body origin plus moment ``M_F`` (femur
    frame) for the body's twists (n_coord, 2, 3)."""
    return twist[:, 1, :] @ F_F + twist[:, 0, :] @ M_F


def contact_wrenches(model: AuditModel) -> dict:
    """The integrated hydroelastic pressure of each contact pair at the current pose: {pair label:
    {"body": moving body name, "force_F" (3,) N on it, "moment_F" (3,) N·m about its origin, in the
    femur frame, "area_m2", "faces"}}; "point_pairs": the number of point-contact (fallback) pairs
    (their force is not included). Pair labels: tf (tibia), pf (patella)."""
    plant, pc = model.plant, model.plant_context
    qo = plant.get_geometry_query_input_port().Eval(pc)
    inspector = qo.inspector()
    surfaces, pairs = qo.ComputeContactSurfacesWithFallback(HydroelasticContactRepresentation.kTriangle)
    X_FW = model.knee.femur.EvalPoseInWorld(pc).inverse()
    R_FW = X_FW.rotation().matrix()
    by_index = {b.index(): n for n, b in model.moving_bodies.items()}
    origins = {n: (X_FW @ b.EvalPoseInWorld(pc)).translation() for n, b in model.moving_bodies.items()}
    out = {}
    for s in surfaces:
        bodies = [plant.GetBodyFromFrameId(inspector.GetFrameId(g)).index() for g in (s.id_M(), s.id_N())]
        mesh, field_ = s.tri_mesh_W(), s.tri_e_MN()
        n_f = mesh.num_triangles()
        vals = np.array([field_.EvaluateAtVertex(v) for v in range(mesh.num_vertices())], float)
        V = np.array(mesh.vertices(), float).reshape(-1, 3)
        tri = np.array([[t.vertex(0), t.vertex(1), t.vertex(2)] for t in mesh.triangles()], int).reshape(-1, 3)
        normal = np.array([mesh.face_normal(i) for i in range(n_f)], float).reshape(-1, 3)
        a = np.array([mesh.area(i) for i in range(n_f)], float)
        p = vals[tri].mean(axis=1)  # the linear field's value at the centroid
        f_W = (p * a)[:, None] * normal
        c_W = V[tri].mean(axis=1)
        area = float(a.sum())
        f_F = f_W @ R_FW.T
        c_F = c_W @ R_FW.T + X_FW.translation()
        # the normals point out of N into M: the pressure pushes M along +n, N along -n
        for sign, bi in ((1.0, bodies[0]), (-1.0, bodies[1])):
            name = by_index.get(bi)
            if name is None:
                continue
            label = "tf" if name == "tibia" else "pf"
            entry = out.setdefault(label, {"body": name, "force_F": np.zeros(3), "moment_F": np.zeros(3),
                                           "area_m2": 0.0, "faces": 0})
            entry["force_F"] += sign * f_F.sum(axis=0)
            entry["moment_F"] += sign * np.cross(c_F - origins[name], f_F).sum(axis=0)
            entry["area_m2"] += area
            entry["faces"] += n_f
    out["point_pairs"] = len(pairs)
    return out


def gravity_wrenches(model: AuditModel) -> dict:
    """Gravity on each moving body: {body: (force_F (3,) N at its origin, moment_F (3,) N·m about
    it)} in the femur frame (the plant's gravity field; the femur's world pose sets its direction)."""
    plant, pc = model.plant, model.plant_context
    g_W = np.asarray(plant.gravity_field().gravity_vector(), float)
    X_FW = model.knee.femur.EvalPoseInWorld(pc).inverse()
    out = {}
    for n, b in model.moving_bodies.items():
        X_FB = X_FW @ b.EvalPoseInWorld(pc)
        m = b.get_mass(pc)
        com_F = X_FB @ np.asarray(b.CalcCenterOfMassInBodyFrame(pc))
        f_F = m * (X_FW.rotation().matrix() @ g_W)
        out[n] = (f_F, np.cross(com_F - X_FB.translation(), f_F))
    return out


@dataclass
class AuditResult:
    """Our forces at one JAM state. ``names``/``kinds``: the path elements; ``force_N`` (n,),
    ``length_m`` (n,), ``dL_dq`` (n, len(COORDINATES)); ``generalized`` {term: (len(COORDINATES),)}
    N or N·m per coordinate for every element (``element:<name>``), contact (``contact:tf``,
    ``contact:pf``), gravity (``gravity:<body>``) and ``load``; ``contact`` and ``twists`` as
    :func:`contact_wrenches` and :func:`_jacobians` give them."""

    coordinates: dict
    names: list
    kinds: list
    force_N: np.ndarray
    length_m: np.ndarray
    dL_dq: np.ndarray
    generalized: dict
    contact: dict
    twists: dict

    def total(self, include=lambda term: True) -> np.ndarray:
        """The sum of the generalized forces of the terms ``include`` accepts (len(COORDINATES),)."""
        return sum((v for k, v in self.generalized.items() if include(k)), np.zeros(len(COORDINATES)))

    def by_group(self) -> dict:
        """Generalized forces summed per element group (:func:`element_kind`), contact, gravity, load."""
        out = {}
        for k, v in self.generalized.items():
            g = element_kind(k.split(":", 1)[1]) if k.startswith("element:") else k
            out[g] = out.get(g, 0.0) + v
        return out


def _set_jam_speeds(model: AuditModel, twists: dict, speeds: dict) -> np.ndarray:
    """Set our tibia's and patella's joint velocities to JAM's coordinate ``speeds`` {name: rad/s or
    m/s} (through each body's twist per coordinate); returns the tibia's angular velocity in the
    femur frame (rad/s)."""
    qd = np.array([float(speeds.get(c, 0.0)) for c in COORDINATES])
    knee, pc = model.knee, model.plant_context
    w_tib = None
    for name, joint in (("tibia", knee.joint), ("patella", knee.patella_joint)):
        if name not in twists:
            continue
        w = qd @ twists[name][:, 0, :]
        v = qd @ twists[name][:, 1, :]
        R_FJ = joint.frame_on_parent().GetFixedPoseInBodyFrame().rotation().matrix()
        joint.set_angular_velocity(pc, R_FJ.T @ w)
        joint.set_translational_velocity(pc, R_FJ.T @ v)
        if name == "tibia":
            w_tib = w
    return w_tib


def audit_at(model: AuditModel, coordinates: dict, load=None, speeds: dict | None = None) -> AuditResult:
    """Evaluate every force element of ``model`` at JAM's ``coordinates`` (knee_r and pf_r, rad / m).
    ``speeds``: JAM's coordinate speeds (rad/s, m/s) to evaluate the velocity-dependent forces with
    (muscle force-velocity, ligament damping, our knee joint's angular damping: term
    ``joint_damping``); None = at rest. ``load``: None or (force (3,) N, point (3,) m), both in the
    tibia frame (a body-fixed force, as JAM's PrescribedForce on tibia_proximal_r)."""
    coordinates = {k: float(coordinates.get(k, 0.0)) for k in COORDINATES}
    dL, twists = _jacobians(model, coordinates)  # leaves the pose set, velocities zero
    X = _body_poses(model)
    R_FT, p_FT = joint_pose("knee_r", coordinates)
    if np.max(np.abs(X["tibia"].rotation().matrix() - R_FT)) > 1e-9 or np.max(np.abs(X["tibia"].translation() - p_FT)) > 1e-9:
        raise KneeDrakeError("jam audit: the tibia is not at JAM's knee_r pose (frames differ)")
    w_tib = _set_jam_speeds(model, twists, speeds) if speeds else None
    L, F = _path_state(model)
    contact = contact_wrenches(model)
    grav = gravity_wrenches(model)
    names, kinds = [], []
    for kind, _, ns in model.path_systems:
        names += ns
        kinds += [kind] * len(ns)
    gen = {f"element:{n}": -F[i] * dL[i] for i, n in enumerate(names)}
    for label in ("tf", "pf"):
        if label in contact:
            c = contact[label]
            gen[f"contact:{label}"] = _wrench_generalized(twists[c["body"]], c["force_F"], c["moment_F"])
    for body, (f, m) in grav.items():
        gen[f"gravity:{body}"] = _wrench_generalized(twists[body], f, m)
    dampers = model.knee.systems.get("coordinate_dampers")
    if w_tib is not None and dampers is not None:
        # knee.coordinate_dampers: -c_i qdot_i per coordinate, JAM's law (tests/test_coordinate_dampers.py)
        c = {}
        for _, d, *_ in dampers.joints:
            rot, trans = JOINT_COORDINATES[d.osim_joint]
            c.update(dict(zip(rot, d.rpy)), **{k: d.translation for k in trans})
        gen["joint_damping"] = np.array([-c.get(k, 0.0) * float(speeds.get(k, 0.0)) for k in COORDINATES])
    elif w_tib is not None:
        c = float(model.knee.joint.default_angular_damping())
        gen["joint_damping"] = _wrench_generalized(twists["tibia"], np.zeros(3), -c * w_tib)
    if load is not None:
        f_T, p_T = (np.asarray(v, float) for v in load)
        R = X["tibia"].rotation().matrix()
        f_F = R @ f_T
        gen["load"] = _wrench_generalized(twists["tibia"], f_F, np.cross(R @ p_T, f_F))
    return AuditResult(coordinates=coordinates, names=names, kinds=kinds, force_N=F, length_m=L, dL_dq=dL,
                       generalized=gen, contact=contact, twists=twists)


def flexion_drive_generalized(model: AuditModel, result: AuditResult, tau_flex: float) -> np.ndarray:
    """The generalized force (len(COORDINATES),) of our flexion drive when it puts ``tau_flex`` on
    knee_flex_r: a torque on the knee joint's flexion velocity (``model.kinematics.IDX_FLEXION`` of
    the RpyFloatingJoint, whose angular velocities are components in the femoral joint frame), i.e. a
    moment about that frame's axis, fixed in the femur."""
    from knee_drake.model.kinematics import IDX_FLEXION

    R_FJ = model.knee.joint.frame_on_parent().GetFixedPoseInBodyFrame().rotation().matrix()
    axis = R_FJ[:, IDX_FLEXION]
    w = result.twists["tibia"][:, 0, :]  # (n_coord, 3) angular velocity per coordinate, femur frame
    per_unit = w @ axis
    k = COORDINATES.index("knee_flex_r")
    return per_unit * (tau_flex / per_unit[k])


def jam_speeds_at(states, t: float) -> dict:
    """knee_r and pf_r coordinate speeds {name: rad/s or m/s} of JAM's states at ``t`` (s)."""
    out = {}
    for joint, names in (("knee_r", ("knee_flex_r",) + TIBIA_COORDINATES), ("pf_r", PATELLA_COORDINATES)):
        for n in names:
            out[n] = float(np.interp(t, states.time, states[f"/jointset/{joint}/{n}/speed"]))
    return out


def jam_element_forces(forces, t: float, names) -> dict:
    """JAM's ForceReporter force (N) of each element in ``names`` at time ``t`` (s): a ligament
    fibre's ``<name>.force_total``, a muscle's ``<name>`` (lenhart2015 names end in ``_r``; ours do
    too). Elements JAM does not have are left out."""
    out = {}
    for n in names:
        for col in (f"{n}.force_total", n):
            if col in forces.columns:
                out[n] = float(np.interp(t, forces.time, forces[col]))
                break
    return out


# ------------------------------------------------------------------------------------------------
# JAM's side: its reported forces on our moment arms
# ------------------------------------------------------------------------------------------------
#: Lenhart bodies whose gravity JAM's model applies on the tibia side (ankle, subtalar, mtp locked)
#: and on the patella (knee_drake.model.rig_muscles.TIBIA_SIDE, patella_r).
JAM_GRAVITY_BODIES = {"tibia": ("tibia_proximal_r", "tibia_r", "talus_r", "calcn_r", "toes_r"), "patella": ("patella_r",)}


def osim_bodies(osim_text: str) -> dict:
    """{body name: (mass kg, mass centre (3,) m in the body frame)} of an .osim file's BodySet."""
    import xml.etree.ElementTree as ET

    root = ET.fromstring(osim_text)
    out = {}
    for b in root.iter("Body"):
        m, c = b.find("mass"), b.find("mass_center")
        if m is not None and c is not None:
            out[b.get("name")] = (float(m.text), np.array([float(v) for v in c.text.split()]))
    return out


def femur_in_ground(pelvis_tilt_rad: float, pelvis_ty_m: float, hip_pose: dict) -> RigidTransform:
    """femur_distal_r in OpenSim's ground for pelvis_tilt (rad), pelvis_ty (m; tx, tz, list, rot 0)
    and the hip coordinates ``hip_pose`` (Lenhart coordinates, rad): gnd_pelvis then the leg's joints."""
    from knee_drake.model.lenhart_leg import LenhartLeg, load_leg_data

    X_P = LenhartLeg(load_leg_data()).poses(hip_pose)["femur_distal_r"]
    X_GP = RigidTransform(RotationMatrix.MakeZRotation(pelvis_tilt_rad), [0.0, pelvis_ty_m, 0.0])
    return X_GP @ RigidTransform(X_P)


def jam_gravity_generalized(result: AuditResult, bodies: dict, gravity_F: np.ndarray, pose: dict | None) -> dict:
    """Gravity of JAM's bodies (``bodies`` = :func:`osim_bodies`; the Lenhart bodies rigid with our
    tibia and patella at the locked ``pose``) as generalized forces on our twists: {"gravity:<body>":
    (len(COORDINATES),)}. ``gravity_F``: the gravity vector in the femur frame (m/s^2)."""
    from knee_drake.model.rig_muscles import rig_body_transforms

    X_link = rig_body_transforms(pose)
    out = {}
    for ours, names in JAM_GRAVITY_BODIES.items():
        if ours not in result.twists:
            continue
        R, p = joint_pose("knee_r" if ours == "tibia" else "pf_r", result.coordinates)
        f_tot, m_tot = np.zeros(3), np.zeros(3)
        for n in names:
            mass, c_B = bodies.get(n, (0.0, np.zeros(3)))
            X = np.asarray(X_link[n][1]) if n in X_link else np.eye(4)
            c_link = X[:3, :3] @ c_B + X[:3, 3]
            f = mass * gravity_F
            f_tot += f
            m_tot += np.cross(R @ c_link, f)
        out[f"gravity:{ours}"] = _wrench_generalized(result.twists[ours], f_tot, m_tot)
    return out


def pt_fibres(anatomy_folder) -> PatellarTendonFibres:
    """lenhart2015.osim's PT1-6 of ``<anatomy_folder>/ligament_fibres.csv``
    (:func:`knee_drake.model.patellofemoral.load_patellar_tendon_fibres`). The audit puts JAM's
    fibre tensions on their straight lines (the .osim wraps them over PatTen_r; the audit reports
    how far JAM's lengths are from the straight ones)."""
    return load_patellar_tendon_fibres(anatomy_folder)


def _pt_lengths(coords: dict, fibres: PatellarTendonFibres) -> np.ndarray:
    R_T, o_T = joint_pose("knee_r", coords)
    R_P, o_P = joint_pose("pf_r", coords)
    return pt_fibre_lengths(fibres, RigidTransform(RotationMatrix(R_P), o_P), RigidTransform(RotationMatrix(R_T), o_T))


def pt_generalized(coordinates: dict, fibres: PatellarTendonFibres, forces_N: dict,
                   step: float = FD_STEP) -> tuple[dict, dict]:
    """Straight-line PT fibres ``fibres`` (:func:`pt_fibres`) with tensions ``forces_N`` {name: N} at
    ``coordinates``: ({"element:<name>": generalized force (len(COORDINATES),)}, {name: length m})."""
    dL = np.zeros((len(fibres.names), len(COORDINATES)))
    for k, c in enumerate(COORDINATES):
        plus, minus = dict(coordinates), dict(coordinates)
        plus[c] += step
        minus[c] -= step
        dL[:, k] = (_pt_lengths(plus, fibres) - _pt_lengths(minus, fibres)) / (2 * step)
    L = _pt_lengths(coordinates, fibres)
    gen = {f"element:{n}": -forces_N[n] * dL[i] for i, n in enumerate(fibres.names) if n in forces_N}
    return gen, {n: float(L[i]) for i, n in enumerate(fibres.names) if n in forces_N}


def jam_contact_generalized(result: AuditResult, forces, t: float, moment_about: str = "none") -> dict:
    """JAM's tf_contact / pf_contact as generalized forces on our twists. Its casting meshes are the
    tibial and patellar cartilage; the reporter's ``contact_force_*``, ``contact_moment_*`` and
    ``center_of_pressure_*`` are the force on the casting body and its centre of pressure in that
    body's frame (tibia_proximal_r, patella_r: at JAM's 0° the force is 556 N along -y of the tibia,
    the centre of pressure 21 mm below its origin). ``moment_about``: "none" (the force through the
    centre of pressure, the reported moment left out: this closes JAM's own balance in our geometry
    best, docs/jam_audit.md), or the point the reported moment is taken about, "cop" or "origin". Returns {"contact:<tf|pf>": generalized (len(COORDINATES),), "contact:<..>:force_F": (3,) N}."""
    out = {}
    for label, body, joint in (("tf", "tibia", "knee_r"), ("pf", "patella", "pf_r")):
        if body not in result.twists:
            continue
        col = lambda q: np.array([float(np.interp(t, forces.time, forces[f"{label}_contact.casting.total.{q}_{a}"]))  # noqa: E731
                                  for a in "xyz"])
        R, _ = joint_pose(joint, result.coordinates)
        F = R @ col("contact_force")
        M = R @ col("contact_moment")
        if moment_about == "none":
            M = np.cross(R @ col("center_of_pressure"), F)
        elif moment_about == "cop":
            M = M + np.cross(R @ col("center_of_pressure"), F)
        elif moment_about != "origin":
            raise KneeDrakeError(f"jam audit: moment_about must be none, cop or origin, got {moment_about!r}")
        out[f"contact:{label}"] = _wrench_generalized(result.twists[body], F, M)
        out[f"contact:{label}:force_F"] = F
    return out


def jam_damper_generalized(forces, t: float) -> np.ndarray:
    """JAM's SpringGeneralizedForce on each coordinate (``<coordinate>_Force``, N or N·m) at ``t``."""
    return np.array([float(np.interp(t, forces.time, forces[f"{c}_Force"])) if f"{c}_Force" in forces.columns else 0.0
                     for c in COORDINATES])


# ------------------------------------------------------------------------------------------------
# Ours against JAM's, per group
# ------------------------------------------------------------------------------------------------
#: Muscle groups of the comparison (lenhart2015.osim names); other rig muscles are "other muscles".
MUSCLE_GROUPS = {"quadriceps": ("recfem_r", "vasint_r", "vaslat_r", "vasmed_r"),
                 "hamstrings": ("bflh_r", "bfsh_r", "semimem_r", "semiten_r"),
                 "gastrocnemii": ("gasmed_r", "gaslat_r")}


def group_of(name: str, kind: str) -> str:
    """The comparison group of an element: a ligament fibre's Lenhart prefix (ACLam, MCLs, ITB, ...),
    ``PT`` for our PT elements and JAM's PT1-6, a muscle group, or the term's own label."""
    if kind == "tendon" or name.startswith("PT"):
        return "PT"
    if kind == "muscle":
        return next((g for g, ms in MUSCLE_GROUPS.items() if name in ms), "other muscles")
    return element_kind(name)


@dataclass
class JamContext:
    """What the JAM side of a comparison needs: its states and ForceReporter tables (read_sto), the
    Lenhart body masses (:func:`osim_bodies`), its PT fibres (:func:`pt_fibres`), the femur in ground
    (:func:`femur_in_ground`) and the locked hip/ankle pose of the rig muscles."""

    states: object
    forces: object
    bodies: dict
    pt: PatellarTendonFibres
    X_GF: RigidTransform
    pose: dict | None = None
    g_ground: tuple = (0.0, -9.80665, 0.0)  # lenhart2015.osim's gravity (m/s^2, ground frame)

    def load(self, t: float):
        """JAM's ExternalForce on tibia_proximal_r at ``t``: (force (3,) N, point (3,) m) in that body's
        frame, or None when the table has no such columns. Its inputs/external_loads.xml expresses
        force and point in tibia_proximal_r; the ForceReporter writes the force in ground (at 3.0 s
        (99.5, -0.4, 9.9) N with the tibia turned -5.7°) and the point in the body, so the force is
        turned back with JAM's own tibia pose."""
        pre = "tibia_proximal_r_AnteriorForce_"
        if f"{pre}Fx" not in self.forces.columns:
            return None
        v = lambda k: np.array([float(np.interp(t, self.forces.time, self.forces[f"{pre}{k}{a}"])) for a in "xyz"])  # noqa: E731
        R_FT, _ = joint_pose("knee_r", jam_coordinates_at(self.states, t))
        R_GT = self.X_GF.rotation().matrix() @ R_FT
        return R_GT.T @ v("F"), v("p")


def compare(model: AuditModel, jam: JamContext, t: float, at_rest: bool = False,
            flexion_drive: str = "femoral_axis") -> dict:
    """Our audit at JAM's state at ``t`` (s; its pose and, unless ``at_rest``, its speeds) beside
    JAM's forces on our moment arms; ``flexion_drive`` our rig as the scenario's
    (systems.flexion_drive: femoral_axis | coordinate). Returns
    {"t_s", "coordinates" (rad, m), "result" (:class:`AuditResult`), "groups": {group: {"ours_N",
    "jam_N" (summed tension or |contact force|, N), "ours", "jam" (generalized forces,
    (len(COORDINATES),) N or N·m)}}, "ours_total", "jam_total" (the residuals), "missing" (our
    elements JAM's file does not report), "jam_only" ({JAM's ligament fibre absent from our model:
    its force N})}."""
    q = jam_coordinates_at(jam.states, t)
    load = jam.load(t)
    r = audit_at(model, q, load=load, speeds=None if at_rest else jam_speeds_at(jam.states, t))
    jf = jam_element_forces(jam.forces, t, r.names)
    groups = {}

    def add(g, side, force, gen):
        e = groups.setdefault(g, {"ours_N": 0.0, "jam_N": 0.0, "ours": np.zeros(len(COORDINATES)),
                                  "jam": np.zeros(len(COORDINATES))})
        e[f"{side}_N"] += force
        e[side] = e[side] + gen

    missing = []
    for i, (n, kind) in enumerate(zip(r.names, r.kinds)):
        if n.startswith("QT_"):
            continue  # the quadriceps-tendon elements carry the (absent) quadriceps source: 0 N
        g = group_of(n, kind)
        add(g, "ours", r.force_N[i], r.generalized[f"element:{n}"])
        # JAM's PT1-6 go on their own moment arms below (pt_generalized), also when our PT is the
        # same six fibres (knee.patellar_tendon_fibres: lenhart): not matched here by name
        if n in jf and kind != "tendon":
            add(g, "jam", jf[n], -jf[n] * r.dL_dq[i])
        elif g != "PT":
            missing.append(n)
    pt_F = {n: float(np.interp(t, jam.forces.time, jam.forces[f"{n}.force_total"])) for n in jam.pt.names
            if f"{n}.force_total" in jam.forces.columns}
    for k, v in pt_generalized(r.coordinates, jam.pt, pt_F)[0].items():
        add("PT", "jam", pt_F[k.split(":", 1)[1]], v)
    con = jam_contact_generalized(r, jam.forces, t)
    for label in ("tf", "pf"):
        c = r.contact.get(label)
        add(f"{label.upper()} contact", "ours", 0.0 if c is None else float(np.linalg.norm(c["force_F"])),
            r.generalized.get(f"contact:{label}", np.zeros(len(COORDINATES))))
        if f"contact:{label}" in con:
            add(f"{label.upper()} contact", "jam", float(np.linalg.norm(con[f"contact:{label}:force_F"])), con[f"contact:{label}"])
    g_F = jam.X_GF.rotation().inverse().matrix() @ np.asarray(jam.g_ground, float)
    for k, v in jam_gravity_generalized(r, jam.bodies, g_F, jam.pose).items():
        add("gravity", "jam", 0.0, v)
    for k, v in r.generalized.items():
        if k.startswith("gravity:"):
            add("gravity", "ours", 0.0, v)
    add("coordinate dampers", "jam", 0.0, jam_damper_generalized(jam.forces, t))
    if "joint_damping" in r.generalized:
        add("coordinate dampers", "ours", 0.0, r.generalized["joint_damping"])
    if load is not None:
        add("load", "ours", float(np.linalg.norm(load[0])), r.generalized["load"])
        add("load", "jam", float(np.linalg.norm(load[0])), r.generalized["load"])
    # The flexion rig holds knee_flex_r against the rest: JAM's prescribed coordinate with a
    # generalized force on knee_flex_r alone; ours (systems.flexion_drive) with a torque on the knee
    # joint's flexion velocity, i.e. a moment about the femoral flexion axis, whose generalized force
    # also has a knee_rot_r part (sin(adduction) of it: knee_r's axes are not orthogonal).
    k = COORDINATES.index("knee_flex_r")
    ours_rest = sum(e["ours"] for e in groups.values())
    jam_rest = sum(e["jam"] for e in groups.values())
    rig_jam = np.zeros(len(COORDINATES))
    rig_jam[k] = -jam_rest[k]
    if flexion_drive == "coordinate":  # the coordinate prescription: knee_flex_r alone, as JAM's
        rig_ours = np.zeros(len(COORDINATES))
        rig_ours[k] = -ours_rest[k]
    elif flexion_drive == "femoral_axis":
        rig_ours = flexion_drive_generalized(model, r, -ours_rest[k])
    else:
        raise KneeDrakeError(f"jam audit: flexion_drive {flexion_drive!r} is not femoral_axis or coordinate")
    add("flexion rig", "ours", 0.0, rig_ours)
    add("flexion rig", "jam", 0.0, rig_jam)
    ours_total = sum(e["ours"] for e in groups.values())
    jam_total = sum(e["jam"] for e in groups.values())
    ours_names = set(r.names) | set(jam.pt.names)
    jam_only = {c[: -len(".force_total")]: float(np.interp(t, jam.forces.time, jam.forces[c]))
                for c in jam.forces.columns if c.endswith(".force_total") and c[: -len(".force_total")] not in ours_names}
    return {"t_s": t, "coordinates": q, "result": r, "groups": groups, "ours_total": ours_total,
            "jam_total": jam_total, "missing": missing, "jam_only": jam_only, "jam_element_forces": jf}


#: The coordinates our knee is free in at a JAM state (the rig prescribes knee_flex_r).
FREE_COORDINATES = TIBIA_COORDINATES + PATELLA_COORDINATES


def stiffness(model: AuditModel, coordinates: dict, load=None, step: float = 2e-5) -> np.ndarray:
    """Our knee's stiffness K = -d(residual)/dq (11 x 11, over :data:`FREE_COORDINATES`, N/m, N,
    N·m/rad, N·m/m mixed as the coordinates) at ``coordinates``, by central differences of
    :func:`audit_at`'s total."""
    idx = [COORDINATES.index(c) for c in FREE_COORDINATES]
    K = np.zeros((len(idx), len(idx)))
    for j, c in enumerate(FREE_COORDINATES):
        plus, minus = dict(coordinates), dict(coordinates)
        plus[c] += step
        minus[c] -= step
        tp = audit_at(model, plus, load=load).total()[idx]
        tm = audit_at(model, minus, load=load).total()[idx]
        K[:, j] = -(tp - tm) / (2 * step)
    set_jam_pose(model, coordinates)
    return K


def equilibrium_shift(K: np.ndarray, generalized: np.ndarray) -> np.ndarray:
    """The linear estimate of how far (rad, m over :data:`FREE_COORDINATES`) a generalized force
    ``generalized`` (len(COORDINATES),) moves our knee's equilibrium: K dq = tau on the free coordinates."""
    idx = [COORDINATES.index(c) for c in FREE_COORDINATES]
    return np.linalg.solve(K, np.asarray(generalized, float)[idx])
