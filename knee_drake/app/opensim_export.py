"""Export the spherical tibiofemoral knee (model M1) of a scenario to an OpenSim 4.x ``.osim`` model.

The XML is written with ``xml.etree`` (no ``opensim`` import), so export works in the Drake
environment; the ``opensim`` package (``pip install opensim``, extra ``knee-drake[opensim]``) is only
needed to *run* the exported model (``benchmarks/opensim_comparison.py``).

What maps to what (SI throughout, both programs):

- **Bodies.** ``femur`` (frame = Lenhart ``femur_distal_r``) welded to ground in the supine pose;
  ``tibia`` (frame = ``tibia_proximal_r``), mass, COM and inertia (about the COM, body axes) from
  ``sdf/<anatomy>/body.yaml``, which lists the SDF's values (tested against the Drake plant). +x anterior, +y superior, +z lateral in both.
- **Gravity.** OpenSim's ground is y-up (gravity (0, −g, 0)). The weld rotates the femur by +90°
  about ground z (femur +x anterior → ground +y up, femur +y superior → ground −x, femur +z lateral
  → ground +z), so gravity points along the femur's posterior axis, as in Drake (where femur +x →
  world +z).
- **Joint.** ``knee_r``, a ``CustomJoint`` femur → tibia with identity offset frames (so the joint
  frames are the two body frames, coincident at 0°) and a ``SpatialTransform`` whose rotations are
  body-fixed, in order: ``rotation1`` = ``knee_flexion_r`` about the femoral medial axis (0, 0, −1);
  ``rotation2`` = ``knee_adduction_r`` about the floating axis (0 → anterior, (1, 0, 0) after
  rotation1); ``rotation3`` = ``knee_rotation_r`` (internal +) about the tibial long axis (0, 1, 0).
  This is Drake's ``RpyFloatingJoint`` of :mod:`knee_drake.build.knee` (yaw = flexion, pitch = adduction,
  roll = internal, R_FT = R_J Rz Ry Rx R_J^T), coordinate for coordinate. The translations
  ``knee_tx_r`` / ``knee_ty_r`` / ``knee_tz_r`` are the tibia origin in the femur frame (anterior,
  superior, lateral, m); Drake's joint stores the same vector in its joint frame
  (``KneeModel.set_jcs`` converts).
- **Joint damping.** Drake's ``joint_angular_damping_N_m_s`` damps the joint's angular velocity
  vector (−d·ω, i.e. −d JᵀJ q̇ on the angles); here an ``ExpressionBasedCoordinateForce``
  ``-d*qdot`` on each rotational coordinate. JᵀJ − I has only the flexion–internal entry
  −sin(adduction), so the two differ by d·sin(adduction)·(the other angle's rate): ~0.2 N·m on
  internal rotation in the passive-flexion fall, about 1° of internal rotation. OpenSim's coordinate
  forces see one coordinate and a ``BushingForce`` damps its own X–Y–Z angle rates, so the cross
  term is not exported (benchmarks/opensim_comparison.md measures its share).
- **Ligaments.** Every bundle of the scenario (after its condition and surgical edits) as a
  ``Blankevoort1991Ligament``: ``slack_length`` = L0, ``linear_stiffness`` = K2·L0 (N per unit
  strain), ``transition_strain`` = 2ε1 (0.06). OpenSim's toe region is k ε²/(2 ε_t) = K1 (L−L0)²
  with K1 = K2/(4 ε1 L0): the same law. ``damping_coefficient`` (s; OpenSim's damping force is
  k·c·dε/dt while taut) = c·L0/k from our c (N·s/m): 0 when the scenario has no ligament damping
  (OpenSim's default 0.003 s is *not* used, on purpose).
- **Contact.** ``ContactSphere`` per condyle on the femur (centre, collision radius incl. the
  cartilage offset) and a ``ContactHalfSpace`` per plateau on the tibia, through the centre of the
  top face of our bounded box with its outward normal (OpenSim's half-space fills local x > 0, so
  its local −x is the plateau normal). OpenSim has no box (or sphere–mesh Hunt–Crossley) contact: the
  half-space is the nearest equivalent. It is unbounded, so the condyle never slides off it (in
  Drake the box ends ~15–22 mm from its centre). The double counting of MISSION.md §7 (one plane
  touching both condyles) is avoided by one ``HuntCrossleyForce`` per compartment listing only
  that compartment's sphere and half-space: Simbody computes a force only for pairs whose two
  geometries both have parameters in that force.
- **Contact law.** Ours (thesis ADAMS IMPACT, Drake point contact) is linear: F = k g + c ġ. Each
  geometry carries k = 1e7 N/m and τ = 0.01 s (contact.yaml); Drake applies to the pair the two
  stiffnesses in series and the summed relaxation times (:func:`drake_point_contact_pair`), so the
  law matched here is k = 5e6 N/m, c = τ k = 0.02 s · 5e6 N/m = 1e5 N·s/m (measured: the settled
  contact force over penetration, tests/test_opensim_export.py). OpenSim/Simbody Hunt–Crossley is
  Hertzian: with the same ``stiffness`` E on both geometries Simbody combines them to
  E_c = E/2^(3/2) and F = (4/3) E_c √R g^1.5 (1 + 1.5 c_HC ġ) (R = sphere radius against a plane).
  The two laws cannot match at every load; we match force and stiffness magnitude at a reference
  load F_ref (default 100 N per condyle, about the 0° load): g_ref = F_ref/k, K_H = k/√g_ref
  (N/m^1.5, so K_H g_ref^1.5 = F_ref), E = 3 K_H 2^(3/2) / (4 √R); and the damping force
  1.5 c_HC F ġ = c ġ at F_ref: c_HC = c / (1.5 F_ref) (s/m). Above F_ref the Hertz contact is
  stiffer than ours, below it softer; the penetrations differ by hundredths of a millimetre.
  Frictionless in both.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.model.ligament_resolve import resolve_ligaments
from knee_drake.data.anatomy import load_anatomy

#: OpenSim coordinate names of the knee joint, in SpatialTransform order.
COORDINATES = ("knee_flexion_r", "knee_adduction_r", "knee_rotation_r", "knee_tx_r", "knee_ty_r", "knee_tz_r")
#: Axes (femur/tibia body frames) of the SpatialTransform rotations 1–3 and translations 1–3.
ROTATION_AXES = ((0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
TRANSLATION_AXES = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
#: Ground→femur weld orientation (body-fixed XYZ, rad): +90° about ground z.
FEMUR_WELD_ORIENTATION = (0.0, 0.0, math.pi / 2)
GRAVITY_M_S2 = 9.81  # Drake's MultibodyPlant default
DEFAULT_REFERENCE_FORCE_N = 100.0
OPENSIM_DOCUMENT_VERSION = "40000"


def _coordinate_dampers(kc) -> list | None:
    """knee.coordinate_dampers' values in :data:`COORDINATES` order (N·m·s/rad, N·s/m), or None."""
    if getattr(kc, "coordinate_dampers", "none") == "none":
        return None
    from knee_drake.systems.coordinate_dampers import load_coordinate_dampers
    d = load_coordinate_dampers()["knee_r"]
    rot, add, flex = d.rpy  # roll, pitch, yaw = knee_rot_r, knee_add_r, knee_flex_r
    return [flex, add, rot, d.translation, d.translation, d.translation]

def _v(x) -> str:
    return " ".join(repr(float(a)) for a in np.asarray(x, dtype=float).reshape(-1))


def _sub(parent, tag, text=None, **attrib):
    e = ET.SubElement(parent, tag, attrib)
    if text is not None:
        e.text = str(text)
    return e


def drake_point_contact_pair(k_a: float, k_b: float, tau_a: float, tau_b: float) -> tuple[float, float]:
    """The linear Kelvin–Voigt law Drake's SAP applies to a point-contact pair of two geometries
    with ``point_contact_stiffness`` k_a, k_b (N/m) and ``relaxation_time`` tau_a, tau_b (s): the
    stiffnesses in series, k = k_a k_b / (k_a + k_b), and the relaxation times summed, tau = tau_a +
    tau_b, so F = k g + c dg/dt with c = tau k (N·s/m). Returns (k, c). Measured on the spherical
    knee (tests/test_opensim_export.py): its settled contact force over penetration is this k."""
    k_a, k_b, tau_a, tau_b = (float(v) for v in (k_a, k_b, tau_a, tau_b))
    if min(k_a, k_b) <= 0 or min(tau_a, tau_b) < 0:
        raise KneeDrakeError("drake_point_contact_pair: stiffnesses must be > 0 and relaxation times >= 0")
    k = k_a * k_b / (k_a + k_b)
    return k, (tau_a + tau_b) * k


def hunt_crossley_parameters(stiffness_N_per_m: float, damping_N_s_per_m: float, radius_m: float,
                             reference_force_N: float = DEFAULT_REFERENCE_FORCE_N) -> dict:
    """OpenSim ``HuntCrossleyForce`` stiffness (Pa-like, per geometry) and dissipation (s/m) that
    match a linear contact (k, c) at ``reference_force_N`` for a sphere of ``radius_m`` on a plane
    (see the module docstring)."""
    k, c, R, F = float(stiffness_N_per_m), float(damping_N_s_per_m), float(radius_m), float(reference_force_N)
    if min(k, R, F) <= 0 or c < 0:
        raise KneeDrakeError("hunt_crossley_parameters: stiffness, radius and reference force must be > 0")
    g_ref = F / k
    K_H = k / math.sqrt(g_ref)  # N/m^1.5
    E = 3.0 * K_H * 2.0 ** 1.5 / (4.0 * math.sqrt(R))
    return {"stiffness": E, "dissipation": c / (1.5 * F), "hertz_K_N_per_m1_5": K_H,
            "reference_penetration_m": g_ref, "reference_force_N": F}


def hunt_crossley_force(penetration_m, rate_m_per_s, stiffness, dissipation, radius_m):
    """Simbody's Hunt–Crossley normal force (N) for a sphere on a half-space, both geometries with
    ``stiffness``/``dissipation`` (for tests and the mapping check)."""
    g = np.maximum(np.asarray(penetration_m, float), 0.0)
    Ec = stiffness / 2.0 ** 1.5
    fH = 4.0 / 3.0 * Ec * math.sqrt(radius_m) * g ** 1.5
    return np.maximum(fH * (1.0 + 1.5 * dissipation * np.asarray(rate_m_per_s, float)), 0.0)


def _euler_xyz_body_fixed(R: np.ndarray) -> np.ndarray:
    """Body-fixed X–Y–Z angles (OpenSim's ``orientation``) of a rotation matrix R = Rx Ry Rz."""
    from scipy.spatial.transform import Rotation

    return Rotation.from_matrix(R).as_euler("XYZ")


def _plateau_frame(normal, axis1) -> np.ndarray:
    """Rotation (columns = local axes in the tibia frame) with local −x along the plateau normal."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    a = np.asarray(axis1, float)
    a = a - n * (a @ n)
    a = a / np.linalg.norm(a)
    x = -n
    y = a
    z = np.cross(x, y)
    return np.column_stack([x, y, z])


def knee_model_data(scenario, reference_force_N: float = DEFAULT_REFERENCE_FORCE_N) -> dict:
    """Everything the .osim needs, from a :class:`knee_drake.config.scenario.Scenario` (SI)."""
    kc = scenario.knee
    if kc.articular != "spherical":
        raise KneeDrakeError(f"knee.articular: export-osim supports the spherical knee (M1) only, got "
                             f"{kc.articular!r} (OpenSim Hunt–Crossley contact is sphere/plane only)")
    if kc.patella:
        raise KneeDrakeError("knee.patella: export-osim writes the tibiofemoral knee only")
    anatomy = load_anatomy(kc.anatomy)
    bundles = resolve_ligaments(anatomy, kc.ligaments).bundles
    body = anatomy.body
    contact = anatomy.contact
    law = contact.get("contact_law", {})
    # Both geometries of a pair carry the same point_contact_stiffness / relaxation_time (the SDF is
    # written from contact.yaml); what Drake applies to the pair is their combination.
    k_geom = float(law.get("stiffness_N_per_m", 1e7))
    tau_geom = float(law.get("relaxation_time_s", 0.01))
    k, c = drake_point_contact_pair(k_geom, k_geom, tau_geom, tau_geom)
    spheres, planes, params = {}, {}, {}
    for side in ("medial", "lateral"):
        cd = contact["condyles"][side]
        radius = 1e-3 * (float(cd["radius_mm"]) + float(cd.get("cartilage_offset_mm", 0.0)))
        spheres[side] = {"centre_m": 1e-3 * np.asarray(cd["centre_mm"], float), "radius_m": radius}
        pl = contact["plateaus"][side]
        centre = pl.get("box_centre_mm", pl["point_mm"])
        planes[side] = {"point_m": 1e-3 * np.asarray(centre, float), "normal": np.asarray(pl["normal"], float),
                        "R_TH": _plateau_frame(pl["normal"], pl.get("axis1", [1.0, 0.0, 0.0]))}
        params[side] = hunt_crossley_parameters(k, c, radius, reference_force_N)
    tib = body["tibia"]
    fem = body["femur"]

    def inertia(b):
        i = b["inertia_kg_m2"]
        return [i["ixx"], i["iyy"], i["izz"], i.get("ixy", 0.0), i.get("ixz", 0.0), i.get("iyz", 0.0)]

    return {"name": f"knee_drake_{anatomy.name}_{kc.articular}_{kc.ligaments.condition}",
            "anatomy": anatomy.name, "condition": kc.ligaments.condition,
            "femur": {"mass_kg": float(fem["mass_kg"]), "com_m": np.asarray(fem.get("com_m", [0, 0, 0]), float),
                      "inertia": inertia(fem)},
            "tibia": {"mass_kg": float(tib["mass_kg"]), "com_m": np.asarray(tib["com_m"], float),
                      "inertia": inertia(tib)},
            "joint_damping_N_m_s": float(kc.joint_angular_damping_N_m_s),
            "coordinate_dampers": _coordinate_dampers(kc),
            "bundles": bundles, "spheres": spheres, "planes": planes, "contact_params": params,
            "linear_contact": {"stiffness_N_per_m": k, "damping_N_s_per_m": c,
                               "geometry_stiffness_N_per_m": k_geom, "geometry_relaxation_time_s": tau_geom},
            "reference_point_m": anatomy.reference_point_m}


def _body(parent, name, data):
    b = _sub(parent, "Body", name=name)
    _sub(b, "mass", repr(float(data["mass_kg"])))
    _sub(b, "mass_center", _v(data["com_m"]))
    _sub(b, "inertia", _v(data["inertia"]))
    return b


def _offset_frame(parent, name, socket_parent, translation=(0, 0, 0), orientation=(0, 0, 0)):
    f = _sub(parent, "PhysicalOffsetFrame", name=name)
    _sub(f, "socket_parent", socket_parent)
    _sub(f, "translation", _v(translation))
    _sub(f, "orientation", _v(orientation))
    return f


def _coordinate(parent, name, rng, default=0.0):
    c = _sub(parent, "Coordinate", name=name)
    _sub(c, "default_value", repr(float(default)))
    _sub(c, "default_speed_value", "0")
    _sub(c, "range", _v(rng))
    _sub(c, "clamped", "false")
    _sub(c, "locked", "false")
    return c


def _transform_axis(parent, name, coordinate, axis):
    t = _sub(parent, "TransformAxis", name=name)
    _sub(t, "coordinates", coordinate)
    _sub(t, "axis", _v(axis))
    lf = _sub(t, "LinearFunction", name="function")
    _sub(lf, "coefficients", "1 0")
    return t


def osim_tree(data: dict, source: str = "") -> ET.ElementTree:
    """The OpenSim document (an ``ElementTree``) for :func:`knee_model_data` output."""
    doc = ET.Element("OpenSimDocument", Version=OPENSIM_DOCUMENT_VERSION)
    model = _sub(doc, "Model", name=data["name"])
    _sub(model, "credits", "knee_drake (Drake spherical knee, thesis model M1) exported by knee_drake.app.opensim_export; "
                           "anatomy Lenhart et al. 2015 (OpenSim-JAM, Apache-2.0)")
    _sub(model, "publications", f"source scenario: {source}" if source else "")
    _sub(model, "length_units", "meters")
    _sub(model, "force_units", "N")
    _sub(model, "gravity", _v([0.0, -GRAVITY_M_S2, 0.0]))
    _sub(model, "Ground", name="ground")

    bodyset = _sub(model, "BodySet", name="bodyset")
    objs = _sub(bodyset, "objects")
    _body(objs, "femur", data["femur"])
    _body(objs, "tibia", data["tibia"])

    jointset = _sub(model, "JointSet", name="jointset")
    objs = _sub(jointset, "objects")
    weld = _sub(objs, "WeldJoint", name="ground_femur")
    _sub(weld, "socket_parent_frame", "ground_offset")
    _sub(weld, "socket_child_frame", "femur_offset")
    frames = _sub(weld, "frames")
    _offset_frame(frames, "ground_offset", "/ground", orientation=FEMUR_WELD_ORIENTATION)
    _offset_frame(frames, "femur_offset", "/bodyset/femur")

    knee = _sub(objs, "CustomJoint", name="knee_r")
    _sub(knee, "socket_parent_frame", "femur_offset")
    _sub(knee, "socket_child_frame", "tibia_offset")
    coords = _sub(knee, "coordinates")
    rngs = [(-0.35, 2.6), (-0.6, 0.6), (-1.2, 1.2), (-0.1, 0.1), (-0.1, 0.1), (-0.1, 0.1)]
    for name, rng in zip(COORDINATES, rngs):
        _coordinate(coords, name, rng)
    frames = _sub(knee, "frames")
    _offset_frame(frames, "femur_offset", "/bodyset/femur")
    _offset_frame(frames, "tibia_offset", "/bodyset/tibia")
    st = _sub(knee, "SpatialTransform")
    for i, axis in enumerate(ROTATION_AXES):
        _transform_axis(st, f"rotation{i + 1}", COORDINATES[i], axis)
    for i, axis in enumerate(TRANSLATION_AXES):
        _transform_axis(st, f"translation{i + 1}", COORDINATES[3 + i], axis)

    _sub(_sub(model, "ControllerSet", name="controllerset"), "objects")
    forceset = _sub(model, "ForceSet", name="forceset")
    objs = _sub(forceset, "objects")
    for b in data["bundles"]:
        lig = _sub(objs, "Blankevoort1991Ligament", name=b.name)
        path = _sub(lig, "GeometryPath", name="path")
        pps = _sub(_sub(path, "PathPointSet"), "objects")
        for suffix, body, p in (("femur", b.body_a, b.p_a_m), ("tibia", b.body_b, b.p_b_m)):
            pp = _sub(pps, "PathPoint", name=f"{b.name}_{suffix}")
            _sub(pp, "socket_parent_frame", f"/bodyset/{body}")
            _sub(pp, "location", _v(p))
        k_lin = b.k2 * b.slack_length_m
        _sub(lig, "linear_stiffness", repr(float(k_lin)))
        _sub(lig, "transition_strain", repr(float(2.0 * b.eps1)))
        _sub(lig, "damping_coefficient", repr(float(b.damping_N_s_per_m * b.slack_length_m / k_lin)))
        _sub(lig, "slack_length", repr(float(b.slack_length_m)))
    for side in ("medial", "lateral"):
        p = data["contact_params"][side]
        hc = _sub(objs, "HuntCrossleyForce", name=f"contact_{side}")
        cps = _sub(_sub(hc, "HuntCrossleyForce::ContactParametersSet", name="contact_parameters"), "objects")
        cp = _sub(cps, "HuntCrossleyForce::ContactParameters")
        _sub(cp, "geometry", f"{side}_condyle {side}_plateau")
        _sub(cp, "stiffness", repr(float(p["stiffness"])))
        _sub(cp, "dissipation", repr(float(p["dissipation"])))
        for f in ("static_friction", "dynamic_friction", "viscous_friction"):
            _sub(cp, f, "0")
        _sub(hc, "transition_velocity", "0.01")
    for name, c in zip(COORDINATES, data.get("coordinate_dampers") or ()):
        if c > 0:  # knee.coordinate_dampers: the .osim's own per-coordinate law, exactly
            f = _sub(objs, "ExpressionBasedCoordinateForce", name=f"{name}_damper")
            _sub(f, "coordinate", name)
            _sub(f, "expression", f"-{c!r}*qdot")
    if data["joint_damping_N_m_s"] > 0:
        for name in COORDINATES[:3]:
            f = _sub(objs, "ExpressionBasedCoordinateForce", name=f"{name}_damping")
            _sub(f, "coordinate", name)
            _sub(f, "expression", f"-{data['joint_damping_N_m_s']!r}*qdot")

    cgs = _sub(model, "ContactGeometrySet", name="contactgeometryset")
    objs = _sub(cgs, "objects")
    for side in ("medial", "lateral"):
        s = data["spheres"][side]
        e = _sub(objs, "ContactSphere", name=f"{side}_condyle")
        _sub(e, "socket_frame", "/bodyset/femur")
        _sub(e, "location", _v(s["centre_m"]))
        _sub(e, "orientation", "0 0 0")
        _sub(e, "radius", repr(float(s["radius_m"])))
    for side in ("medial", "lateral"):
        pl = data["planes"][side]
        e = _sub(objs, "ContactHalfSpace", name=f"{side}_plateau")
        _sub(e, "socket_frame", "/bodyset/tibia")
        _sub(e, "location", _v(pl["point_m"]))
        _sub(e, "orientation", _v(_euler_xyz_body_fixed(pl["R_TH"])))
    ET.indent(doc, space="  ")
    return ET.ElementTree(doc)


def read_osim(path) -> ET.ElementTree:
    """Parse an .osim file. OpenSim's class-name tags (``HuntCrossleyForce::ContactParametersSet``)
    are legal XML 1.0 names but not namespace-well-formed, so ``ET.parse`` refuses them; this reads
    the document with those tags renamed ``HuntCrossleyForce__ContactParametersSet`` (for inspection
    only; write models with :func:`export_osim`)."""
    text = Path(path).read_text(encoding="utf-8")
    return ET.ElementTree(ET.fromstring(text.replace("::", "__")))


def export_osim(scenario, out_path, source: str = "",
                reference_force_N: float = DEFAULT_REFERENCE_FORCE_N) -> Path:
    """Write ``scenario``'s tibiofemoral knee as an OpenSim 4.x model to ``out_path``."""
    data = knee_model_data(scenario, reference_force_N)
    tree = osim_tree(data, source)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tree.write(out, encoding="UTF-8", xml_declaration=True)
    return out
