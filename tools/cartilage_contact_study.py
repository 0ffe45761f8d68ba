#!/usr/bin/env python
"""Rigid or compliant femoral cartilage? Measure both against the Lenhart elastic foundation.

Lenhart's tf_contact (lenhart2015.osim) is a lumped linear elastic foundation (Bei & Fregly 2003):
p = K d, K = (1-nu) E / ((1+nu)(1-2nu)(h_f + h_t)), E = 10 MPa, nu = 0.45, h_f = h_t = 3 mm,
d = overlap of the femoral and tibial cartilage surfaces. Two Drake mappings give that law for
small d:

* rigid: femoral cartilage surface rigid, tibial 3 mm layer compliant with E_h,t = K H_t
  (the `cartilage` knee as committed: knee_cartilage.sdf);
* compliant: both layers compliant and in series, each with pressure slope 2K
  (E_h,i = 2 K H_i); the femoral layer is the cartilage surface closed by a copy moved
  radially inward by 3 mm normal thickness (Lenhart: uniform 3 mm, use_variable_thickness false; close_radially), one
  tet mesh per condyle (TetGen, then Drake's RefineVolumeMesh).

For each: press the tibia up with 300 N (tools/mesh_resolution_study.static_load, the set-up of
docs/mesh_resolution.md), then at the settled pose evaluate the elastic foundation directly
(K times the overlap of the two STL surfaces, per tibial STL face, integrated) and compare force,
contact area and peak pressure. Also the wall time of the 0.4 s static-load run.

Writes docs/cartilage_contact.md. Needs the `tools` extra (tetgen) for the compliant meshes,
which go to a temporary folder (not committed: the measurement chose the rigid mapping).

Run:  python tools/cartilage_contact_study.py
"""
from __future__ import annotations

import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import trimesh

sys.path.insert(0, str(Path(__file__).resolve().parent))
import make_articular_meshes as mam  # noqa: E402
from mesh_resolution_study import static_load  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
SDF_DIR = REPO / "sdf" / "lenhart2015"
MESH_DIR = SDF_DIR / "meshes"
K = mam.K_FOUNDATION
H_FEMUR = 3.0e-3  # m, lenhart2015.osim femur_cartilage thickness (uniform)
LOAD_N = 300.0


def close_radially(top: trimesh.Trimesh, centre: np.ndarray, thickness: float) -> trimesh.Trimesh:
    """Open condylar cap (normals outward) -> closed solid of normal thickness ~`thickness`: each
    vertex copied towards the condyle's sphere centre (contact.yaml) by thickness / (u.n), u the
    radial direction (capped at u.n >= 0.3), and a radial side wall on the boundary loop. The cap
    is star-shaped about the centre, so the radial rays do not cross (an offset along the vertex
    normals self-intersects at the curled rim: TetGen refuses it)."""
    v = np.asarray(top.vertices)
    r = v - centre
    u = r / np.linalg.norm(r, axis=1, keepdims=True)
    n = np.asarray(top.vertex_normals)
    c = np.clip(np.einsum("ij,ij->i", u, n), 0.3, 1.0)
    nv = len(v)
    faces = [top.faces, top.faces[:, ::-1] + nv]
    loop = mam.boundary_loop(top)
    faces.append(np.array([(b, a, a + nv) for a, b in loop] + [(b, a + nv, b + nv) for a, b in loop]))
    solid = trimesh.Trimesh(np.vstack([v, v - u * (thickness / c)[:, None]]), np.vstack(faces), process=False)
    assert solid.is_watertight, "femoral layer not watertight"
    if solid.volume < 0:
        solid.invert()
    return solid


def compliant_femur_meshes(out: Path, maxvol_mm3: float = 1.0) -> dict:
    import yaml
    spheres = yaml.safe_load((SDF_DIR / "contact.yaml").read_text())
    # the coarse surface: TetGen leaves slivers (1e-8 mm^3) under the medium surface's skinny
    # triangles, which Drake rejects ("mesh field element was degenerate")
    cond = trimesh.load(str(MESH_DIR / "femur_cartilage_coarse.obj"), process=True)
    res = {}
    for part in cond.split(only_watertight=False):
        name = "medial" if part.triangles_center[:, 2].mean() < 0 else "lateral"
        centre = np.asarray(spheres["condyles"][name]["centre_mm"]) * 1e-3
        solid = close_radially(part, centre, H_FEMUR)
        cwd = os.getcwd()
        os.chdir(out)  # TetGen writes _skipped.* files into the working directory
        try:
            pts, tets = mam.tetrahedralise(solid, maxvol_mm3)
        finally:
            os.chdir(cwd)
        pts, tets = mam.drake_refine(pts, tets)
        H, _ = mam.foundation_depth(pts, tets)
        f = out / f"femur_cartilage_{name}.vtk"
        mam.write_vtk(f, pts, tets, f"femoral cartilage {name} 3 mm layer (study only)")
        res[name] = dict(file=str(f), tets=int(len(tets)), H_m=float(H),
                         volume_mm3=float(mam.signed_volumes(pts, tets).sum() * 1e9))
        print("femur", name, res[name])
    return res


def compliant_sdf(fem: dict) -> str:
    """knee_cartilage.sdf with the femoral collision compliant (slope 2K) and the tibial meshes'
    moduli doubled (slope 2K each): in series p = K d."""
    import re
    text = (SDF_DIR / "knee_cartilage.sdf").read_text().replace('uri>meshes/', f'uri>{MESH_DIR.as_uri()}/')
    start = text.index('<collision name="femur_cartilage">')
    end = text.index("</collision>", start) + len("</collision>")
    cols = []
    for name, m in fem.items():
        cols.append(f"""<collision name="femur_cartilage_{name}">
        <geometry><mesh><uri>{Path(m['file']).as_uri()}</uri></mesh></geometry>
        <drake:proximity_properties>
          <drake:compliant_hydroelastic/>
          <drake:hydroelastic_modulus>{2 * K * m['H_m']:.6e}</drake:hydroelastic_modulus>
          <drake:relaxation_time>{mam.RELAXATION_TIME}</drake:relaxation_time>
          <drake:mu_dynamic>0.0</drake:mu_dynamic><drake:mu_static>0.0</drake:mu_static>
        </drake:proximity_properties>
      </collision>""")
    text = text[:start] + "\n      ".join(cols) + text[end:]
    return re.sub(r"<drake:hydroelastic_modulus>([0-9.e+-]+)</drake:hydroelastic_modulus>(\s*<drake:relaxation_time>0.01</drake:relaxation_time>\s*<drake:hunt)",
                  lambda mo: f"<drake:hydroelastic_modulus>{2 * float(mo.group(1)):.6e}</drake:hydroelastic_modulus>{mo.group(2)}",
                  text)


def elastic_foundation(q_m: float) -> dict:
    """Direct lumped-EF evaluation with the tibia raised q_m along femur +y: per tibial STL face,
    overlap d = depth of the face centroid inside the femoral cartilage surface, p = K d,
    force = sum p A (n_y component), area = sum A where d > 0, peak p."""
    geo = mam.DEFAULT_GEOMETRY
    fem = mam.load_stl(MESH_DIR / "lenhart2015-R-femur-cartilage.stl")
    fem = fem.submesh([np.where(fem.triangles_center[:, 0] <= 0.015)[0]], append=True)
    comps = mam.tibia_compartments(mam.load_stl(geo / "lenhart2015-R-tibia-cartilage.stl"))
    out = {}
    for name, tib in comps.items():
        c = tib.triangles_center + np.array([0.0, q_m, 0.0])
        cp, dist, tri = trimesh.proximity.closest_point(fem, c)
        s = np.einsum("ij,ij->i", c - cp, fem.face_normals[tri])
        # inside the femoral surface = behind it along its outward normal; keep only points whose
        # closest point is along the normal (not on the rim)
        d = np.where((s < 0) & (np.abs(s) > 0.98 * dist), dist, 0.0)
        p = K * d
        A = tib.area_faces
        ny = np.abs(tib.face_normals[:, 1])
        out[name] = dict(force_N=float(np.sum(p * A * ny)), area_mm2=float(np.sum(A[d > 0]) * 1e6),
                         peak_MPa=float(p.max() * 1e-6), max_overlap_mm=float(d.max() * 1e3))
    return out


def drake_case(label: str, sdf) -> dict:
    t = time.perf_counter()
    r = static_load(sdf, LOAD_N)
    r["wall_s"] = time.perf_counter() - t
    r["ef"] = elastic_foundation(r["q_mm"] * 1e-3)
    print(label, {k: v for k, v in r.items() if k not in ("compartments", "ef")})
    print("  drake", r["compartments"])
    print("  EF   ", r["ef"])
    return r


def main():
    rows = {}
    rows["rigid femur (committed, medium)"] = drake_case("rigid", SDF_DIR / "knee_cartilage.sdf")
    coarse = (SDF_DIR / "knee_cartilage.sdf").read_text().replace(
        "uri>meshes/femur_cartilage.obj", "uri>meshes/femur_cartilage_coarse.obj").replace(
        "uri>meshes/", f"uri>{MESH_DIR.as_uri()}/")
    rows["rigid femur (coarse surface)"] = drake_case("rigid coarse", coarse)
    with tempfile.TemporaryDirectory() as d:
        fem = compliant_femur_meshes(Path(d))
        rows["compliant femur (coarse surface, 3 mm) + tibia"] = drake_case("compliant", compliant_sdf(fem))
    lines = ["# Femoral cartilage: rigid or compliant (measured against the Lenhart elastic foundation)",
             "",
             "Generated by `tools/cartilage_contact_study.py`. Tibia pressed up along femur +y with "
             f"{LOAD_N:.0f} N from the 0° (MRI) pose, gravity off, SAP 1 ms, 0.4 s "
             "(`tools/mesh_resolution_study.static_load`). At the settled pose the Lenhart lumped "
             f"elastic foundation is evaluated directly: p = K d, K = {K:.4e} Pa/m, d = overlap of "
             "the femoral cartilage STL (condylar region) and the tibial cartilage STL, per tibial "
             "face. q = tibial approach beyond the MRI pose (the surfaces already overlap there by "
             "up to 0.4 mm).", "",
             "| femoral layer | q (mm) | compartment | Drake force (N) | EF force (N) | Drake area (mm²) | EF area (mm²) | EF peak (MPa) | EF max overlap (mm) | static-load wall (s) |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for label, r in rows.items():
        for comp in ("medial", "lateral"):
            c, e = r["compartments"][comp], r["ef"][comp]
            lines.append(f"| {label} | {r['q_mm']:.3f} | {comp} | {-c['force_y_N']:.1f} | {e['force_N']:.1f} | "
                         f"{c['area_mm2']:.0f} | {e['area_mm2']:.0f} | {e['peak_MPa']:.2f} | {e['max_overlap_mm']:.3f} | {r['wall_s']:.0f} |")
    (REPO / "docs" / "cartilage_contact.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()
