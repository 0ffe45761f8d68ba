#!/usr/bin/env python
"""Derive the ``sdf/lenhart2015/`` anatomy data set from the Lenhart et al. 2015 knee.

Run from the repository root::

    python tools/derive_lenhart2015.py --shared /work/shared

Reads (read-only) ``<shared>/data/lenhart2015/``: ``lenhart2015_ligaments.csv``,
``lenhart2015.osim``, ``geometry/*.stl``, ``LICENSE``. Writes into ``sdf/lenhart2015/``:

- ``ligaments.csv``        12 thesis bundles (MISSION.md section 4 rule)
- ``ligament_fibres.csv``  all 76 Lenhart fibres, same columns (+ frame columns)
- ``contact.yaml``         condyle spheres, plateau planes/boxes, fit regions, contact law
- ``body.yaml``            tibia / femur / patella inertial data with sources
- ``meshes/*.obj``         visual meshes (metres, Lenhart frames)
- ``knee_spherical.sdf``   SDFormat 1.9 model ``knee`` (links femur, tibia; no joints)
- ``README.md``, ``LICENSE``

The output is deterministic (fixed float formatting, no timestamps). ``--regions FILE``
replaces the default fit regions by the ``fit_regions`` mapping of a YAML file (e.g. an
edited copy of ``contact.yaml``) so other fit regions can be tried; ``--out DIR``
writes elsewhere.
"""

from __future__ import annotations

import argparse
import csv
import io
import shutil
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import trimesh
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.data.anatomy_fit import (  # noqa: E402
    cartilage_offset,
    face_centroids_normals,
    fit_plane,
    fit_sphere,
    plane_box,
    select_faces,
)

EPS1 = 0.03  # thesis Eq. 3.2 (Wismans / Hefzy): linear region starts at 2*eps1 = 0.06 strain
LIG_CSV = "lenhart2015_ligaments.csv"
OSIM = "lenhart2015.osim"
FEMUR_FRAME = "femur_distal_r"
TIBIA_FRAME = "tibia_proximal_r"

# Thesis bundle -> Lenhart fibres (MISSION.md section 4).
BUNDLES: list[tuple[str, list[str], str]] = [
    ("aACL", [f"ACLam{i}" for i in range(1, 7)], "anterior(-medial) bundle of the ACL"),
    ("pACL", [f"ACLpl{i}" for i in range(1, 7)], "posterior(-lateral) bundle of the ACL"),
    ("aPCL", [f"PCLal{i}" for i in range(1, 6)], "anterior(-lateral) bundle of the PCL"),
    ("pPCL", [f"PCLpm{i}" for i in range(1, 6)], "posterior(-medial) bundle of the PCL"),
    ("aMCL", [f"MCLs{i}" for i in range(1, 7)], "superficial (anterior) MCL"),
    ("dMCL", [f"MCLd{i}" for i in range(1, 6)], "deep MCL"),
    ("oMCL", [f"MCLp{i}" for i in range(1, 6)], "posterior oblique MCL"),
    ("LCL", [f"LCL{i}" for i in range(1, 5)], "lateral collateral ligament"),
    ("pCAPm", ["pCAP1", "pCAP5", "pCAP7"], "medial posterior capsule"),
    ("pCAPl", ["pCAP2", "pCAP6", "pCAP8"], "lateral posterior capsule"),
    ("OPL", ["pCAP3", "pCAP4"], "oblique popliteal ligament (the two capsule fibres crossing the midline)"),
    ("APL", [f"PFL{i}" for i in range(1, 6)], "arcuate popliteal ligament (popliteofibular / arcuate complex)"),
]

COLUMNS = [
    "name", "femur_x_mm", "femur_y_mm", "femur_z_mm", "tibia_x_mm", "tibia_y_mm", "tibia_z_mm",
    "slack_length_mm", "k_N_per_strain", "k1_N_per_mm2", "k2_N_per_mm", "eps1", "reference_strain",
    "fibres", "source", "derivation",
]

# Default fit regions (mm, degrees). MISSION.md section 9. See knee_drake.data.anatomy_fit.select_faces.
DEFAULT_REGIONS = {
    "medial_condyle": {
        "mesh": "lenhart2015-R-femur-subchondral-bone.stl",
        "sagittal_angle_deg": [-15.0, 105.0],
        "min_abs_z_mm": 6.0,
        "max_x_mm": 15.0,
        "side": "medial",
    },
    "lateral_condyle": {
        "mesh": "lenhart2015-R-femur-subchondral-bone.stl",
        "sagittal_angle_deg": [-15.0, 105.0],
        "min_abs_z_mm": 6.0,
        "max_x_mm": 15.0,
        "side": "lateral",
    },
    "medial_plateau": {
        "mesh": "lenhart2015-R-tibia-cartilage.stl",
        "min_normal_y": 0.6,
        "min_abs_z_mm": 6.0,
        "side": "medial",
        "margin_mm": 2.0,
    },
    "lateral_plateau": {
        "mesh": "lenhart2015-R-tibia-cartilage.stl",
        "min_normal_y": 0.6,
        "min_abs_z_mm": 6.0,
        "side": "lateral",
        "margin_mm": 2.0,
    },
}
PLATEAU_BOX_THICKNESS_MM = 10.0

# Contact law: thesis Eq. 3.3-3.6 (ADAMS IMPACT) k = 10000 N/mm, cmax = 100 N s/mm.
CONTACT_STIFFNESS_N_PER_M = 1.0e7
CONTACT_RELAXATION_TIME_S = 0.01  # = cmax / k = (100 N s/mm) / (10000 N/mm)

# Visual meshes: (STL, OBJ, body frame, kind)
MESHES = [
    ("lenhart2015-R-femur-subchondral-bone.stl", "femur_subchondral.obj", FEMUR_FRAME, "bone"),
    ("lenhart2015-R-tibia-bone.stl", "tibia_bone.obj", TIBIA_FRAME, "bone"),
    ("lenhart2015-R-tibia-cartilage.stl", "tibia_cartilage.obj", TIBIA_FRAME, "cartilage"),
    ("lenhart2015-R-fibula-bone.stl", "fibula_bone.obj", TIBIA_FRAME, "bone"),
    ("lenhart2015-R-patella-bone.stl", "patella_bone.obj", "patella_r", "bone"),
    ("lenhart2015-R-patella-cartilage.stl", "patella_cartilage.obj", "patella_r", "cartilage"),
]
MAX_OBJ_BYTES = 1_500_000
BONE_RGBA = "0.89 0.85 0.79 1"
CARTILAGE_RGBA = "0.55 0.70 0.90 0.8"

# Thesis body data (MISSION.md section 3).
THESIS_TIBIA_MASS_KG = 4.0
THESIS_TIBIA_INERTIA_LONG_AXIS_Z = (0.0672, 0.0672, 0.005334)  # Ixx, Iyy, Izz with z along the long axis
THESIS_PATELLA = {"mass_kg": 0.1, "inertia": (1.5625e-6, 3.125e-5, 1.615625e-5)}
FEMUR_NOMINAL_MASS_KG = 10.0


def f3(v: float) -> str:
    return f"{v:.3f}"


def fmt(v: float, d: int) -> str:
    s = f"{v:.{d}f}"
    if s.startswith("-") and float(s) == 0.0:
        s = s[1:]
    return s


def vec(v, d: int = 3) -> str:
    return "[" + ", ".join(fmt(float(x), d) for x in v) + "]"


# --------------------------------------------------------------------------------------
# .osim
# --------------------------------------------------------------------------------------
def read_osim(path: Path) -> dict:
    """The few numbers we take from the .osim (bodies' inertial data, tibia offset)."""
    root = ET.parse(path).getroot()
    bodies = {}
    for b in root.iter("Body"):
        name = b.get("name")
        mass = b.find("mass")
        if mass is None:
            continue
        bodies[name] = {
            "mass": float(mass.text),
            "com": [float(x) for x in b.find("mass_center").text.split()],
            "inertia": [float(x) for x in b.find("inertia").text.split()],
        }
    offsets = {}
    for j in root.iter("WeldJoint"):
        for fr in j.iter("PhysicalOffsetFrame"):
            offsets[(j.get("name"), fr.get("name"))] = (
                fr.find("socket_parent").text,
                [float(x) for x in fr.find("translation").text.split()],
                [float(x) for x in fr.find("orientation").text.split()],
            )
    parent, trans, orient = offsets[("tibia_tibia_proximal_r", "tibia_proximal_r_offset")]
    assert parent.endswith(TIBIA_FRAME), parent
    assert np.allclose(orient, 0.0), orient
    return {"bodies": bodies, "tibia_r_in_tibia_proximal_r_m": trans}


# --------------------------------------------------------------------------------------
# ligaments
# --------------------------------------------------------------------------------------
def read_fibres(path: Path) -> dict[str, dict]:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = {}
    for r in rows:
        out[r["name"]] = {
            "group": r["group"],
            "p1_frame": r["p1_frame"],
            "p1": np.array([float(r[f"p1_{a}_mm"]) for a in "xyz"]),
            "pN_frame": r["pN_frame"],
            "pN": np.array([float(r[f"pN_{a}_mm"]) for a in "xyz"]),
            "k": float(r["linear_stiffness_N_per_unit_strain"]),
            "slack": float(r["slack_length_mm"]),
            "ref_strain": float(r["reference_strain_SIMM_msl"]),
            "wrap": r["wrap_objects"],
        }
    return out


def to_tibia_proximal(frame: str, p_mm: np.ndarray, tibia_r_offset_mm: np.ndarray) -> tuple[str, np.ndarray]:
    """Express a tibia-side point in tibia_proximal_r (tibia_r is welded at +offset, no rotation)."""
    if frame == "tibia_r":
        return TIBIA_FRAME, p_mm + tibia_r_offset_mm
    return frame, p_mm


def law_params(k: float, L0: float) -> tuple[float, float]:
    """K2 = k / L0 (N/mm), K1 = K2 / (4 eps1 L0) (N/mm^2)."""
    k2 = k / L0
    k1 = k2 / (4.0 * EPS1 * L0)
    return k1, k2


def derive_bundles(fibres: dict[str, dict], tibia_r_offset_mm: np.ndarray) -> list[dict]:
    rows = []
    for name, members, desc in BUNDLES:
        fs = [fibres[m] for m in members]
        for m, f in zip(members, fs):
            if f["p1_frame"] != FEMUR_FRAME:
                raise SystemExit(f"{m}: femoral point in {f['p1_frame']}, expected {FEMUR_FRAME}")
            frame, _ = to_tibia_proximal(f["pN_frame"], f["pN"], tibia_r_offset_mm)
            if frame != TIBIA_FRAME:
                raise SystemExit(f"{m}: tibial point in {f['pN_frame']}, cannot express in {TIBIA_FRAME}")
        fem = np.mean([f["p1"] for f in fs], axis=0)
        tib = np.mean([to_tibia_proximal(f["pN_frame"], f["pN"], tibia_r_offset_mm)[1] for f in fs], axis=0)
        k = float(sum(f["k"] for f in fs))
        eps_ref = float(np.mean([f["ref_strain"] for f in fs]))
        length0 = float(np.linalg.norm(fem - tib))  # frames coincide at the reference (0 deg) pose
        L0 = length0 / (1.0 + eps_ref)
        k1, k2 = law_params(k, L0)
        wraps = sorted({f["wrap"] for f in fs if f["wrap"]})
        rows.append({
            "name": name,
            "femur": fem, "tibia": tib, "L0": L0, "k": k, "k1": k1, "k2": k2, "eps_ref": eps_ref,
            "length0": length0, "fibres": members, "desc": desc,
            "source": (f"Lenhart et al. 2015 (OpenSim-JAM) {LIG_CSV} fibres {members[0]}..{members[-1]}"
                       if len(members) > 3 else f"Lenhart et al. 2015 (OpenSim-JAM) {LIG_CSV} fibres "
                       + "+".join(members)) + f"; {desc}"
                      + (f"; Lenhart wraps it over {'/'.join(wraps)} - straight line here" if wraps else ""),
            "derivation": ("femur/tibia point = mean of fibre p1 (femur_distal_r) / pN (tibia_proximal_r); "
                           "k = sum of fibre k; L0 = |femur-tibia| at the 0 deg pose / (1 + mean fibre "
                           "reference strain); K2 = k/L0; K1 = K2/(4 eps1 L0); eps1 = 0.03"),
        })
    return rows


def fibre_rows(fibres: dict[str, dict], tibia_r_offset_mm: np.ndarray) -> list[dict]:
    rows = []
    for name, f in fibres.items():
        frame_n, pn = to_tibia_proximal(f["pN_frame"], f["pN"], tibia_r_offset_mm)
        k1, k2 = law_params(f["k"], f["slack"])
        note = ""
        if f["p1_frame"] != FEMUR_FRAME:
            note += f"; femur_* columns hold p1 in {f['p1_frame']} (see p1_frame)"
        if frame_n != TIBIA_FRAME:
            note += f"; tibia_* columns hold pN in {frame_n} (see pN_frame)"
        if f["pN_frame"] == "tibia_r":
            note += "; pN converted tibia_r -> tibia_proximal_r (+6 mm x; .osim weld tibia_tibia_proximal_r)"
        rows.append({
            "name": name, "femur": f["p1"], "tibia": pn, "L0": f["slack"], "k": f["k"], "k1": k1, "k2": k2,
            "eps_ref": f["ref_strain"], "fibres": [name], "p1_frame": f["p1_frame"], "pN_frame": frame_n,
            "source": f"Lenhart et al. 2015 (OpenSim-JAM) {LIG_CSV} row {name} (group {f['group']})" + note
                      + (f"; wraps {f['wrap']} in Lenhart" if f["wrap"] else ""),
            "derivation": ("points and slack length as in the Lenhart file; K2 = k/L0; K1 = K2/(4 eps1 L0); "
                           "eps1 = 0.03"),
        })
    return rows


def write_lig_csv(path: Path, rows: list[dict], extra_cols: list[str] = ()) -> None:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(COLUMNS + list(extra_cols))
    for r in rows:
        w.writerow(
            [r["name"]] + [fmt(x, 4) for x in r["femur"]] + [fmt(x, 4) for x in r["tibia"]]
            + [fmt(r["L0"], 4), fmt(r["k"], 1), fmt(r["k1"], 6), fmt(r["k2"], 6), fmt(EPS1, 3),
               fmt(r["eps_ref"], 4), ";".join(r["fibres"]), r["source"], r["derivation"]]
            + [r[c] for c in extra_cols]
        )
    path.write_text(buf.getvalue())


# --------------------------------------------------------------------------------------
# meshes
# --------------------------------------------------------------------------------------
def load_stl(path: Path) -> trimesh.Trimesh:
    return trimesh.load(path, force="mesh", process=True)


def obj_text(mesh: trimesh.Trimesh, header: str, decimals: int) -> str:
    out = [f"# {line}" for line in header.splitlines()]
    vf = f"v {{:.{decimals}f}} {{:.{decimals}f}} {{:.{decimals}f}}"
    out += [vf.format(*v) for v in np.asarray(mesh.vertices)]
    out += ["f {} {} {}".format(*(f + 1)) for f in np.asarray(mesh.faces)]
    return "\n".join(out) + "\n"


def write_meshes(geom: Path, out: Path) -> list[dict]:
    (out / "meshes").mkdir(parents=True, exist_ok=True)
    info = []
    for stl, obj, frame, kind in MESHES:
        m = load_stl(geom / stl)
        n_orig = len(m.faces)
        header = (f"{obj}: converted from Lenhart et al. 2015 (OpenSim-JAM, Apache-2.0) geometry/{stl}\n"
                  f"units: metres; frame: {frame} (+x anterior, +y superior, +z lateral)\n"
                  f"written by tools/derive_lenhart2015.py")
        text = obj_text(m, header, 6)
        decimated = False
        if len(text.encode()) > MAX_OBJ_BYTES:
            text = obj_text(m, header + "\nvertex coordinates rounded to 10 um to keep the file small", 5)
        if len(text.encode()) > MAX_OBJ_BYTES:
            target = int(n_orig * MAX_OBJ_BYTES / len(text.encode()) * 0.95)
            m = m.simplify_quadric_decimation(face_count=target)  # needs fast_simplification
            decimated = True
            text = obj_text(m, header + f"\ndecimated from {n_orig} to {len(m.faces)} faces", 5)
        (out / "meshes" / obj).write_text(text)
        info.append({"stl": stl, "obj": obj, "frame": frame, "kind": kind, "faces": len(m.faces),
                     "faces_orig": n_orig, "bytes": len(text.encode()), "decimated": decimated})
    return info


# --------------------------------------------------------------------------------------
# contact fits
# --------------------------------------------------------------------------------------
def fit_contact(geom: Path, regions: dict) -> dict:
    meshes = {}

    def mesh_mm(name):
        if name not in meshes:
            m = load_stl(geom / name)
            meshes[name] = (np.asarray(m.vertices) * 1000.0, np.asarray(m.faces))
        return meshes[name]

    res = {"condyles": {}, "plateaus": {}}
    for side in ("medial", "lateral"):
        reg = regions[f"{side}_condyle"]
        v, f = mesh_mm(reg["mesh"])
        idx = select_faces((v, f), reg)
        cen, _ = face_centroids_normals(v, f)
        c, r, rms = fit_sphere(cen[idx])
        res["condyles"][side] = {"centre": c, "radius": r, "rms": rms, "n": len(idx)}

        reg = regions[f"{side}_plateau"]
        v, f = mesh_mm(reg["mesh"])
        idx = select_faces((v, f), reg)
        cen, _ = face_centroids_normals(v, f)
        p, n, rms = fit_plane(cen[idx])
        axes, box_c, half = plane_box(cen[idx], p, n, float(reg.get("margin_mm", 0.0)))
        res["plateaus"][side] = {"point": p, "normal": n, "rms": rms, "n": len(idx), "axes": axes,
                                 "box_centre": box_c, "half": half}
    for side in ("medial", "lateral"):
        c = res["condyles"][side]
        pl = res["plateaus"][side]
        # Offsets computed from the rounded (as-written) numbers so the committed file is self-consistent.
        c_r = np.round(c["centre"], 3)
        n_r = np.round(pl["normal"], 6)
        n_r = n_r / np.linalg.norm(n_r)
        c["offset"] = cartilage_offset(c_r, round(c["radius"], 3), np.round(pl["point"], 3), n_r)
    return res


# --------------------------------------------------------------------------------------
# writers
# --------------------------------------------------------------------------------------
def region_yaml(reg: dict, indent: str) -> str:
    lines = []
    for k, v in reg.items():
        if isinstance(v, list):
            lines.append(f"{indent}{k}: {vec(v, 1)}")
        elif isinstance(v, float):
            lines.append(f"{indent}{k}: {fmt(v, 3)}")
        else:
            lines.append(f"{indent}{k}: {v}")
    return "\n".join(lines)


def write_contact_yaml(path: Path, fits: dict, regions: dict, ref_point: np.ndarray, com_mm: np.ndarray) -> None:
    L = []
    L.append("# Lenhart 2015 spherical-knee contact primitives (thesis model M1 stand-in).")
    L.append("# Written by tools/derive_lenhart2015.py - do not edit by hand; edit fit_regions in a copy and")
    L.append("# rerun with --regions <copy> instead.")
    L.append("#")
    L.append("# STAND-IN: the thesis took its condyle spheres and plateau planes from Abdel-Rahman & Hefzy (1998),")
    L.append("# which is not public. These are least-squares fits to the Lenhart et al. 2015 (OpenSim-JAM,")
    L.append("# Apache-2.0) meshes: spheres to femur subchondral-bone face centroids")
    L.append("# (geometry/lenhart2015-R-femur-subchondral-bone.stl), planes to superior tibial-cartilage face")
    L.append("# centroids (geometry/lenhart2015-R-tibia-cartilage.stl). Fit functions: knee_drake/data/anatomy_fit.py.")
    L.append("# Frames: centres in femur_distal_r, plateaus in tibia_proximal_r (they coincide at the 0 deg")
    L.append("# reference pose). mm, +x anterior, +y superior, +z lateral; medial is z < 0.")
    L.append("")
    L.append("condyles:")
    for side in ("medial", "lateral"):
        c = fits["condyles"][side]
        L.append(f"  {side}:")
        L.append(f"    centre_mm: {vec(c['centre'])}          # femur_distal_r")
        L.append(f"    radius_mm: {fmt(c['radius'], 3)}      # fitted sphere through the subchondral bone")
        L.append(f"    cartilage_offset_mm: {fmt(c['offset'], 3)}  # radius increase so the sphere just touches "
                 f"its plateau plane at 0 deg (stands in for femoral cartilage); collision radius = "
                 f"{fmt(c['radius'] + c['offset'], 3)} mm")
        L.append(f"    rms_mm: {fmt(c['rms'], 3)}          # rms of |p - c| - R over the fitted face centroids")
        L.append(f"    n_faces: {c['n']}")
        L.append(f"    fit_region: {side}_condyle")
    L.append("")
    L.append("plateaus:")
    L.append("  # point = centroid of the fitted faces (lies in the plane); normal = unit, pointing superior.")
    L.append("  # The collision is a box whose top face lies in the plane: local x = anterior (+x) projected into")
    L.append("  # the plane, local y = normal, local z = x cross normal (~lateral). box_centre_mm (in the plane) and")
    L.append("  # half_extents_mm = the smallest rectangle on those axes covering the fitted face centroids, widened")
    L.append("  # by the region's margin_mm on every side; the box's top face is that rectangle.")
    for side in ("medial", "lateral"):
        p = fits["plateaus"][side]
        L.append(f"  {side}:")
        L.append(f"    point_mm: {vec(p['point'])}            # tibia_proximal_r")
        L.append(f"    normal: {vec(p['normal'], 6)}")
        L.append(f"    axis1: {vec(p['axes'][0], 6)}             # in-plane, ~anterior")
        L.append(f"    axis2: {vec(p['axes'][2], 6)}             # in-plane, ~lateral")
        L.append(f"    box_centre_mm: {vec(p['box_centre'])}       # centre of the box's top face (in the plane)")
        L.append(f"    half_extents_mm: {vec(p['half'])}     # along axis1, axis2")
        L.append(f"    thickness_mm: {fmt(PLATEAU_BOX_THICKNESS_MM, 1)}        # collision box depth below the plane "
                 f"(modelling choice)")
        L.append(f"    rms_mm: {fmt(p['rms'], 3)}              # rms perpendicular distance of the fitted centroids")
        n = p["normal"]
        L.append(f"    posterior_slope_deg: {fmt(np.degrees(np.arctan2(-n[0], n[1])), 2)}   # atan(-n_x/n_y), "
                 "+ = plateau falls posteriorly")
        L.append(f"    n_faces: {p['n']}")
        L.append(f"    fit_region: {side}_plateau")
    L.append("")
    L.append("fit_regions:")
    L.append("  # Face-selection criteria (knee_drake.data.anatomy_fit.select_faces; all AND-ed). Units mm and deg.")
    L.append("  # sagittal_angle_deg: angle of the outward face normal's x-y projection, 0 = distal (-y),")
    L.append("  #   +90 = posterior (-x), -90 = anterior (+x); [-15, 105] = from 15 deg anterior of distal to")
    L.append("  #   15 deg above posterior (MISSION.md section 9: 'between 15 deg distal and 105 deg posterior').")
    L.append("  # side: medial = centroid z < 0, lateral = z > 0. min_abs_z_mm drops the notch / tibial spines;")
    L.append("  # max_x_mm drops the trochlea. The knee's behaviour is very sensitive to these (MISSION.md s. 9).")
    for key in ("medial_condyle", "lateral_condyle", "medial_plateau", "lateral_plateau"):
        L.append(f"  {key}:")
        L.append(region_yaml(regions[key], "    "))
    L.append("")
    L.append("contact_law:")
    L.append("  # Thesis Eq. 3.3-3.6 (ADAMS IMPACT): Fn = k g + STEP(g, 0, 0, dmax, cmax) dg/dt,")
    L.append("  # k = 10000 N/mm, dmax = 1 mm, cmax = 100 N s/mm, frictionless.")
    L.append("  # Drake point contact: stiffness k = 1e4 N/mm = 1e7 N/m. SAP's linear dissipation model uses")
    L.append("  # a relaxation time tau with damping c = tau k, so tau = cmax / k = 100 / 10000 = 0.01 s.")
    L.append("  # (IMPACT ramps the damping in over the first dmax = 1 mm of penetration; Drake applies it fully")
    L.append("  # from first contact - a small difference at this model's penetrations: 200 N / 1e7 N/m = 0.02 mm.)")
    L.append(f"  stiffness_N_per_m: {CONTACT_STIFFNESS_N_PER_M:.1e}")
    L.append(f"  relaxation_time_s: {CONTACT_RELAXATION_TIME_S}")
    L.append("  mu_static: 0.0")
    L.append("  mu_dynamic: 0.0")
    L.append("  dissipation_note: ADAMS IMPACT k=10000 N/mm and cmax=100 N s/mm mapped to Drake point contact "
             "stiffness 1e7 N/m and SAP relaxation time tau = cmax/k = 0.01 s")
    L.append("")
    L.append("# Thesis reference point for translations (MISSION.md s. 3, s. 5): tibial attachment of pACL,")
    L.append("# here the mean of Lenhart ACLpl1-6 pN points (= ligaments.csv pACL tibia_*), tibia_proximal_r, mm.")
    L.append(f"reference_point_mm: {vec(ref_point)}")
    L.append("# Tibia centre of mass in tibia_proximal_r, mm (from body.yaml: Lenhart .osim tibia_r COM + 6 mm x).")
    L.append(f"tibia_com_mm: {vec(com_mm)}")
    path.write_text("\n".join(L) + "\n")


def write_body_yaml(path: Path, osim: dict) -> dict:
    tib = osim["bodies"]["tibia_r"]
    off = np.array(osim["tibia_r_in_tibia_proximal_r_m"])
    com = np.array(tib["com"]) + off
    ixx, iyy, izz = THESIS_TIBIA_INERTIA_LONG_AXIS_Z
    pat = osim["bodies"]["patella_r"]
    fem = osim["bodies"]["femur_r"]
    L = [
        "# Inertial data of the spherical knee (model M1). Written by tools/derive_lenhart2015.py.",
        "# SI units (kg, m, kg m^2). Inertias are about the COM, axes of the named Lenhart frame",
        "# (+x anterior, +y superior, +z lateral).",
        "",
        "tibia:",
        "  frame: tibia_proximal_r",
        f"  mass_kg: {THESIS_TIBIA_MASS_KG}",
        "  mass_source: thesis (Akalan) section 3.1, shank mass 4 kg (MISSION.md s. 3)",
        f"  inertia_kg_m2: {{ixx: {ixx}, iyy: {izz}, izz: {ixx}, ixy: 0.0, ixz: 0.0, iyz: 0.0}}",
        f"  inertia_source: thesis Ixx = Iyy = {ixx}, Izz = {izz} kg m^2 with z along the tibial long axis;",
        f"    the long axis is +y in tibia_proximal_r, so here Ixx = {ixx}, Iyy = {izz}, Izz = {ixx}",
        f"  com_m: {vec(com, 6)}",
        f"  com_source: Lenhart .osim body tibia_r mass_center {vec(tib['com'], 6)} m plus the weld offset "
        f"tibia_r in tibia_proximal_r {vec(off, 6)} m (joint tibia_tibia_proximal_r, no rotation)",
        f"  lenhart_mass_kg: {tib['mass']:.6f}   # .osim tibia_r mass, for reference (not used)",
        f"  lenhart_inertia_kg_m2: {vec(tib['inertia'][:3], 6)}  # .osim tibia_r [Ixx Iyy Izz], not used",
        "",
        "femur:",
        "  frame: femur_distal_r",
        f"  mass_kg: {FEMUR_NOMINAL_MASS_KG}",
        "  mass_source: nominal - the femur is welded to the world in every knee-only experiment",
        "  inertia_kg_m2: {ixx: 0.12, iyy: 0.025, izz: 0.12, ixy: 0.0, ixz: 0.0, iyz: 0.0}",
        f"  inertia_source: nominal, rounded from Lenhart .osim femur_r inertia {vec(fem['inertia'][:3], 4)}",
        "  com_m: [0.0, 0.0, 0.0]",
        "  com_source: nominal (welded)",
        "",
        "patella:",
        "  frame: patella_r",
        f"  mass_kg: {THESIS_PATELLA['mass_kg']}",
        "  mass_source: thesis section 3.3 (after Caruntu & Hefzy 2004), m = 0.1 kg",
        "  inertia_kg_m2: {ixx: %s, iyy: %s, izz: %s, ixy: 0.0, ixz: 0.0, iyz: 0.0}" % THESIS_PATELLA["inertia"],
        "  inertia_source: thesis section 3.3 (Ixx = 1.5625e-6, Iyy = 3.125e-5, Izz = 1.615625e-5 kg m^2);",
        "    the thesis does not state its patella axes - taken as given in patella_r",
        f"  lenhart_mass_kg: {pat['mass']:.6f}   # .osim patella_r mass (alternative)",
        f"  lenhart_inertia_kg_m2: {vec(pat['inertia'][:3], 9)}  # .osim patella_r [Ixx Iyy Izz] about its COM",
        f"  lenhart_com_m: {vec(pat['com'], 6)}",
        "  lenhart_source: lenhart2015.osim body patella_r",
    ]
    path.write_text("\n".join(L) + "\n")
    return {"com_m": com}


def rpy_from_matrix(r: np.ndarray) -> tuple[float, float, float]:
    """SDFormat / Drake roll-pitch-yaw (R = Rz(yaw) Ry(pitch) Rx(roll))."""
    pitch = float(np.arcsin(-np.clip(r[2, 0], -1.0, 1.0)))
    roll = float(np.arctan2(r[2, 1], r[2, 2]))
    yaw = float(np.arctan2(r[1, 0], r[0, 0]))
    return roll, pitch, yaw


def write_sdf(path: Path, fits: dict, com_m: np.ndarray, meshes: list[dict]) -> None:
    ixx, iyy, izz = THESIS_TIBIA_INERTIA_LONG_AXIS_Z
    prox = [
        "  <drake:proximity_properties>",
        f"    <drake:point_contact_stiffness>{CONTACT_STIFFNESS_N_PER_M:.0e}</drake:point_contact_stiffness>",
        f"    <drake:relaxation_time>{CONTACT_RELAXATION_TIME_S}</drake:relaxation_time>",
        "    <drake:mu_dynamic>0</drake:mu_dynamic>",
        "    <drake:mu_static>0</drake:mu_static>",
        "  </drake:proximity_properties>",
    ]

    def visuals(frame: str) -> list[str]:
        out = []
        for m in meshes:
            if m["frame"] != frame:
                continue
            rgba = BONE_RGBA if m["kind"] == "bone" else CARTILAGE_RGBA
            out += [
                f"      <visual name=\"{m['obj'][:-4]}\">",
                f"        <geometry><mesh><uri>meshes/{m['obj']}</uri></mesh></geometry>",
                f"        <material><diffuse>{rgba}</diffuse></material>",
                "      </visual>",
            ]
        return out

    L = [
        '<?xml version="1.0"?>',
        "<!-- Spherical knee (thesis model M1) on the Lenhart et al. 2015 anatomy.",
        "     Written by tools/derive_lenhart2015.py from sdf/lenhart2015/contact.yaml and body.yaml numbers;",
        "     see sdf/lenhart2015/README.md. Link frames = Lenhart femur_distal_r / tibia_proximal_r",
        "     (+x anterior, +y superior, +z lateral), coincident at the 0 deg reference pose.",
        "     No joints: the builder adds the femur->tibia JCS joint and welds the femur. -->",
        '<sdf version="1.9" xmlns:drake="http://drake.mit.edu">',
        '  <model name="knee">',
        '    <link name="femur">',
        "      <pose>0 0 0 0 0 0</pose>",
        "      <inertial>",
        "        <pose>0 0 0 0 0 0</pose>",
        f"        <mass>{FEMUR_NOMINAL_MASS_KG}</mass>",
        "        <inertia><ixx>0.12</ixx><iyy>0.025</iyy><izz>0.12</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz></inertia>",
        "      </inertial>",
    ]
    L += visuals(FEMUR_FRAME)
    for side in ("medial", "lateral"):
        c = fits["condyles"][side]
        cm = np.round(c["centre"], 3) / 1000.0
        rad = (round(c["radius"], 3) + round(c["offset"], 3)) / 1000.0
        L += [
            f'      <collision name="{side}_condyle">',
            f"        <pose>{fmt(cm[0], 6)} {fmt(cm[1], 6)} {fmt(cm[2], 6)} 0 0 0</pose>",
            f"        <geometry><sphere><radius>{fmt(rad, 6)}</radius></sphere></geometry>",
        ]
        L += ["      " + s for s in prox]
        L += ["      </collision>"]
    L += ["    </link>", '    <link name="tibia">', "      <pose>0 0 0 0 0 0</pose>", "      <inertial>",
          f"        <pose>{fmt(com_m[0], 6)} {fmt(com_m[1], 6)} {fmt(com_m[2], 6)} 0 0 0</pose>",
          f"        <mass>{THESIS_TIBIA_MASS_KG}</mass>",
          f"        <inertia><ixx>{ixx}</ixx><iyy>{izz}</iyy><izz>{ixx}</izz><ixy>0</ixy><ixz>0</ixz><iyz>0</iyz>"
          "</inertia>",
          "      </inertial>"]
    L += visuals(TIBIA_FRAME)
    for side in ("medial", "lateral"):
        p = fits["plateaus"][side]
        n = np.round(p["normal"], 6)
        n = n / np.linalg.norm(n)
        a1 = np.array([1.0, 0.0, 0.0]) - n[0] * n
        a1 /= np.linalg.norm(a1)
        a2 = np.cross(a1, n)
        rot = np.column_stack([a1, n, a2])
        half = np.round(p["half"], 3)
        t = PLATEAU_BOX_THICKNESS_MM
        centre = (np.round(p["box_centre"], 3) - n * t / 2.0) / 1000.0
        roll, pitch, yaw = rpy_from_matrix(rot)
        L += [
            f'      <collision name="{side}_plateau">',
            f"        <!-- top face in the fitted plane through point_mm with normal (contact.yaml) -->",
            f"        <pose>{fmt(centre[0], 6)} {fmt(centre[1], 6)} {fmt(centre[2], 6)} "
            f"{fmt(roll, 6)} {fmt(pitch, 6)} {fmt(yaw, 6)}</pose>",
            f"        <geometry><box><size>{fmt(2 * half[0] / 1000.0, 6)} {fmt(t / 1000.0, 6)} "
            f"{fmt(2 * half[1] / 1000.0, 6)}</size></box></geometry>",
        ]
        L += ["      " + s for s in prox]
        L += ["      </collision>"]
    L += ["    </link>", "  </model>", "</sdf>"]
    path.write_text("\n".join(L) + "\n")


def write_readme(path: Path, bundles: list[dict], fits: dict, meshes: list[dict], com_m: np.ndarray) -> None:
    L = [
        "# `sdf/lenhart2015/` — Lenhart 2015 knee as a thesis-style spherical knee",
        "",
        "Generated by `tools/derive_lenhart2015.py --shared <dir with data/lenhart2015>`; do not edit by hand.",
        "",
        "## Provenance and licence",
        "",
        "All anatomy comes from the healthy right knee of **Lenhart, R. L., Kaiser, J., Smith, C. R., & Thelen,",
        "D. G. (2015). Prediction and validation of load-dependent behavior of the tibiofemoral and",
        "patellofemoral joints during movement. Ann Biomed Eng 43(11):2675-2685**, as distributed with",
        "OpenSim-JAM (files `lenhart2015.osim`, `lenhart2015_ligaments.csv`, `geometry/*.stl`), licensed",
        "Apache-2.0: see `LICENSE` (copied verbatim). The numbers were transformed as described below; the",
        "code that transforms them is ours.",
        "",
        "Frames: femur = `femur_distal_r`, tibia = `tibia_proximal_r` (+x anterior, +y superior, +z lateral;",
        "medial is z < 0). They coincide at the Lenhart reference (MRI) pose, which is our 0° flexion.",
        "",
        "## Stand-ins (what the thesis used and we cannot)",
        "",
        "The thesis (Akalan, §3.1) took the 12 bundles' attachments, K1, K2, L0, the condyle spheres and the",
        "plateau planes from Abdel-Rahman & Hefzy (1998), and patella data from Caruntu & Hefzy (2004).",
        "Those tables are not public. **Every ligament, sphere and plane here is a stand-in derived from the",
        "Lenhart knee**:",
        "",
        "- `ligaments.csv` — one straight line element per thesis bundle: femur point = mean of the fibres'",
        "  femoral points (p1, `femur_distal_r`), tibia point = mean of their tibial points (pN,",
        "  `tibia_proximal_r`; every fibre used is already in these two frames, no conversion was needed),",
        "  k = sum of fibre k (N per unit strain), reference strain = mean of the fibres', L0 = straight",
        "  length at the 0° pose / (1 + mean reference strain), K2 = k / L0 (N/mm), K1 = K2 / (4 ε1 L0)",
        "  (N/mm²), ε1 = 0.03 (thesis Eq. 3.2; continuous at ε = 2ε1). Lenhart wraps the MCL fibres over",
        "  ellipsoids; here they are straight, as in the thesis.",
        "- `ligament_fibres.csv` — all 76 Lenhart fibres, same columns plus `p1_frame,pN_frame` (PT fibres start",
        "  on `patella_r`, the lPFL/mPFL end on `patella_r`, ITB1 starts on `pelvis`; ITB1's tibial point was",
        "  converted from `tibia_r` to `tibia_proximal_r` by the .osim weld offset +6 mm x). L0 = the",
        "  Lenhart slack length. The 55 femur-tibia fibres are the scenario option",
        "  `knee.ligaments.set: lenhart_fibres` (with their own L0 rule); findings: `README_fibres.md`.",
        "- `contact.yaml` — spheres least-squares fitted to femur subchondral-bone faces, planes fitted to the",
        "  superior tibial-cartilage faces, per compartment (fit regions stored in the file). Each sphere's",
        "  radius is enlarged by a 'cartilage offset' so that it just touches its plane at 0° (the femoral",
        "  cartilage mesh is not available).",
        "- `body.yaml` — tibia mass and inertia from the thesis (4 kg; long-axis inertia mapped to +y), COM from",
        "  the Lenhart .osim; patella from the thesis with the Lenhart values alongside; femur nominal (welded).",
        "",
        "## The 12 bundles",
        "",
        "| bundle | Lenhart fibres | femur point (mm) | tibia point (mm) | L0 (mm) | length at 0° (mm) | ref. strain |"
        " k (N/strain) | K1 (N/mm²) | K2 (N/mm) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for b in bundles:
        L.append(
            f"| {b['name']} | {', '.join(b['fibres'])} | ({', '.join(fmt(x, 1) for x in b['femur'])}) | "
            f"({', '.join(fmt(x, 1) for x in b['tibia'])}) | {fmt(b['L0'], 2)} | {fmt(b['length0'], 2)} | "
            f"{fmt(b['eps_ref'], 3)} | {fmt(b['k'], 0)} | {fmt(b['k1'], 2)} | {fmt(b['k2'], 2)} |"
        )
    L += ["", "A negative reference strain means the bundle is slack at 0° (MISSION.md §9: the cruciates are).", "",
          "## Contact primitives", "",
          "| compartment | sphere centre (mm) | R fit (mm) | offset (mm) | rms (mm) | faces | plane normal |"
          " plane point (mm) | half extents (mm) | faces |",
          "|---|---|---|---|---|---|---|---|---|---|"]
    for side in ("medial", "lateral"):
        c = fits["condyles"][side]
        p = fits["plateaus"][side]
        L.append(f"| {side} | ({', '.join(fmt(x, 2) for x in c['centre'])}) | {fmt(c['radius'], 2)} | "
                 f"{fmt(c['offset'], 2)} | {fmt(c['rms'], 2)} | {c['n']} | "
                 f"({', '.join(fmt(x, 3) for x in p['normal'])}) | ({', '.join(fmt(x, 1) for x in p['point'])}) | "
                 f"{fmt(p['half'][0], 1)} × {fmt(p['half'][1], 1)} | {p['n']} |")
    L += [
        "",
        "The condyle fit region is the literal reading of MISSION.md §9 (outward sagittal normal from 15°",
        "anterior of distal to 15° above posterior, |z| > 6 mm, x < 15 mm). It does **not** reproduce the",
        "prototype's §9 spheres (medial (5.3, 5.8, −23.7) R 26.6, lateral (3.9, 6.6, 26.1) R 26.4): our",
        "fitted radii are 2.2–2.7 mm smaller, the centres ~2 mm lower and ~1.2 mm closer to the midline, and",
        "the medial cartilage offset is larger (+2.72 vs +2.25 mm; lateral +1.65 vs +1.62). The 0° contact",
        "points on the plateaus agree in height (< 0.1 mm) and lie 1.5 / 1.1 mm more posterior than the",
        "prototype's (medial / lateral; 1.7 / 1.2 mm apart in all); the collision",
        "radii (fit + offset, 26.6 / 25.8 mm) happen to be close to the prototype's fitted radii, but the",
        "prototype's collision spheres (R + offset ≈ 28.9 / 28.0 mm) were flatter. No window of the same kind (lower",
        "bound −60…+30°, upper 60…120°, with or without the x cut, face centroids or vertices, algebraic or",
        "geometric fit) reproduced all of them; the medial centre's z stays at −22.2…−22.5 mm. The",
        "prototype's exact selection is unknown; try others with `--regions`.",
        "",
        f"Reference point (tibial pACL attachment) and tibia COM ({', '.join(fmt(1000 * x, 1) for x in com_m)}) mm"
        " are in `contact.yaml`.",
        "",
        "Contact law: thesis ADAMS IMPACT k = 10 000 N/mm, cmax = 100 N·s/mm → Drake point contact",
        "stiffness 1e7 N/m and SAP relaxation time τ = cmax/k = 0.01 s; frictionless (μ = 0).",
        "",
        "## Files",
        "",
        "- `knee_spherical.sdf` — SDFormat 1.9 model `knee`: links `femur` (10 kg nominal; welded by the",
        "  builder) and `tibia` (body.yaml), both at the origin with the Lenhart frames; collision spheres",
        "  `medial_condyle`, `lateral_condyle` (radius = fit + offset) on the femur and 10 mm boxes",
        "  `medial_plateau`, `lateral_plateau` on the tibia, whose top faces lie in the fitted planes. No joints.",
        "- `meshes/` — visual meshes converted from the Lenhart STLs (metres, same frames):",
        "",
        "| file | from | frame | faces |",
        "|---|---|---|---|",
    ]
    for m in meshes:
        dec = f" (decimated from {m['faces_orig']})" if m["decimated"] else ""
        L.append(f"| `meshes/{m['obj']}` | `geometry/{m['stl']}` | `{m['frame']}` | {m['faces']}{dec} |")
    L += ["", "The patella meshes are in the Lenhart `patella_r` frame (not part of the spherical SDF).", ""]
    path.write_text("\n".join(L) + "\n")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--shared", required=True, type=Path, help="directory holding data/lenhart2015/")
    ap.add_argument("--out", type=Path, default=REPO / "sdf" / "lenhart2015")
    ap.add_argument("--regions", type=Path, default=None,
                    help="YAML file whose fit_regions mapping replaces the default fit regions")
    args = ap.parse_args(argv)

    src = args.shared / "data" / "lenhart2015"
    geom = src / "geometry"
    out = args.out
    out.mkdir(parents=True, exist_ok=True)

    regions = {k: dict(v) for k, v in DEFAULT_REGIONS.items()}
    if args.regions is not None:
        loaded = yaml.safe_load(args.regions.read_text())["fit_regions"]
        for k, v in loaded.items():
            regions[k] = dict(v)

    osim = read_osim(src / OSIM)
    tibia_r_offset_mm = np.array(osim["tibia_r_in_tibia_proximal_r_m"]) * 1000.0

    fibres = read_fibres(src / LIG_CSV)
    if len(fibres) != 76:
        raise SystemExit(f"expected 76 fibres in {LIG_CSV}, found {len(fibres)}")
    bundles = derive_bundles(fibres, tibia_r_offset_mm)
    write_lig_csv(out / "ligaments.csv", bundles)
    write_lig_csv(out / "ligament_fibres.csv", fibre_rows(fibres, tibia_r_offset_mm), ["p1_frame", "pN_frame"])

    body = write_body_yaml(out / "body.yaml", osim)
    fits = fit_contact(geom, regions)
    ref_point = next(b["tibia"] for b in bundles if b["name"] == "pACL")
    write_contact_yaml(out / "contact.yaml", fits, regions, ref_point, body["com_m"] * 1000.0)
    meshes = write_meshes(geom, out)
    write_sdf(out / "knee_spherical.sdf", fits, body["com_m"], meshes)
    write_readme(out / "README.md", bundles, fits, meshes, body["com_m"])
    shutil.copyfile(src / "LICENSE", out / "LICENSE")

    for b in bundles:
        print(f"{b['name']:6s} L0 {b['L0']:7.3f} mm  len0 {b['length0']:7.3f}  eps_ref {b['eps_ref']:+.3f}  "
              f"k {b['k']:7.1f}  K1 {b['k1']:8.3f}  K2 {b['k2']:8.3f}")
    for side in ("medial", "lateral"):
        c, p = fits["condyles"][side], fits["plateaus"][side]
        print(f"{side}: centre {np.round(c['centre'], 2)} R {c['radius']:.2f} off {c['offset']:+.2f} "
              f"rms {c['rms']:.2f} n {c['n']}; plane n {np.round(p['normal'], 3)} p {np.round(p['point'], 2)} "
              f"half {np.round(p['half'], 1)} n {p['n']}")
    for m in meshes:
        print(f"{m['obj']}: {m['faces']} faces, {m['bytes']} bytes")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
