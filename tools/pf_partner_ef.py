#!/usr/bin/env python
"""The patellofemoral contact at OpenSim-JAM's passive-flexion states by the .osim's own law, evaluated
directly (docs/jam_audit.md "The patella's partner", item 3): lenhart2015.osim's pf_contact is a
lumped linear elastic foundation, p = K d with K = (1-nu) E / ((1+nu)(1-2nu)(h_p + h_f)), E 10 MPa,
nu 0.45, 3 + 3 mm. Per patella face centroid, d = its depth behind Lenhart's femoral cartilage
surface along that surface's normal; the force on the patella is sum K d A n_femur.

Evaluated on (a) Lenhart's patella cartilage surface (meshes/patella_cartilage.obj, the STL) and (b)
the articular boundary of a compliant patella tet mesh (default: ours, meshes/patella_cartilage.vtk;
faces within 0.25 mm of the STL), beside JAM's ForceReporter pf_contact. A measurement tool (trimesh
closest points), not the simulator's contact; needs the mirror of clnsmith/opensim-jam (exits 2).

    python tools/pf_partner_ef.py [--vtk meshes/patella_cartilage_coarse.vtk] [--angles 0 30 60 90]
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import trimesh

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "tools"))
from jam_state_audit import time_at_flexion  # noqa: E402
from knee_drake.data import jam_release as jr  # noqa: E402
from knee_drake.data.meshes import boundary_faces, read_vtk_tets  # noqa: E402
from knee_drake.experiments import jam_audit as ja  # noqa: E402
from knee_drake.laws.elastic_foundation import lumped_stiffness  # noqa: E402
from knee_drake.model.knee_r_coordinates import joint_pose  # noqa: E402

MESHES = REPO / "sdf" / "lenhart2015" / "meshes"
E_PA, NU, H_M = 10e6, 0.45, 3e-3  # lenhart2015.osim Smith2018ContactMesh patella/femur_cartilage
K_PA_PER_M = lumped_stiffness(H_M, H_M, E_PA, NU, E_PA, NU)  # the lumped foundation's K = c / (h_p + h_f)


def vtk_boundary(path: Path) -> trimesh.Trimesh:
    """The boundary triangles of a legacy ASCII VTK tet mesh (m)."""
    pts, tets, _ = read_vtk_tets(path)
    m = trimesh.Trimesh(pts, boundary_faces(tets), process=True)
    m.fix_normals()
    return m


def ef_force(patella: trimesh.Trimesh, femur: trimesh.Trimesh, R, p) -> tuple[np.ndarray, float]:
    """(force on the patella in femur_distal_r, N; largest overlap, m) with the patella at (R, p)."""
    c = patella.triangles_center @ R.T + p
    n_p = patella.face_normals @ R.T
    q, _, tri = trimesh.proximity.closest_point(femur, c)
    n_f = femur.face_normals[tri]
    s = np.einsum("ij,ij->i", c - q, n_f)
    d = np.where((s < 0) & (np.einsum("ij,ij->i", n_p, n_f) < 0), -s, 0.0)  # facing faces behind the surface
    return ((K_PA_PER_M * d * patella.area_faces)[:, None] * n_f).sum(0), float(d.max())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--vtk", default="patella_cartilage.vtk", help="patella tet mesh under sdf/lenhart2015/meshes")
    ap.add_argument("--angles", type=float, nargs="*", default=[0, 30, 60, 90])
    a = ap.parse_args(argv)
    states, forces = jr.read_sto(jr.PASSIVE_FLEXION_STATES), jr.read_sto(jr.PASSIVE_FLEXION_FORCES)
    if states is None:
        print("no mirror of clnsmith/opensim-jam at fb77705: nothing to evaluate", file=sys.stderr)
        return 2
    femur = trimesh.load(MESHES / "lenhart2015-R-femur-cartilage.stl", process=True)
    stl = trimesh.load(MESHES / "patella_cartilage.obj", process=True)
    layer = vtk_boundary(MESHES / a.vtk)
    cp, _, tri = trimesh.proximity.closest_point(stl, layer.triangles_center)
    near = np.linalg.norm(layer.triangles_center - cp, axis=1) < 0.25e-3
    art = layer.submesh([np.where(near)[0]], append=True)
    cp, _, tri = trimesh.proximity.closest_point(stl, art.triangles_center)
    off = np.einsum("ij,ij->i", art.triangles_center - cp, stl.face_normals[tri]) * 1e3
    print(f"{a.vtk}: {len(art.faces)} articular faces, offset from the STL (mm, + outside): mean {off.mean():+.3f}, "
          f"p05 {np.percentile(off, 5):+.3f}, p95 {np.percentile(off, 95):+.3f}; K = {K_PA_PER_M:.4e} Pa/m")
    print("| at JAM's state | JAM's pf_contact (N) | EF on the patella STL (N; max overlap mm) | EF on the layer (N; mm) |")
    print("|---|---|---|---|")
    for angle in a.angles:
        t = time_at_flexion(states, angle) if angle > 0 else 0.5
        R, p = joint_pose("pf_r", ja.jam_coordinates_at(states, t))
        jam = np.linalg.norm([np.interp(t, forces.time, forces[f"pf_contact.casting.total.contact_force_{c}"]) for c in "xyz"])
        (fs, ds), (fl, dl) = ef_force(stl, femur, R, p), ef_force(art, femur, R, p)
        print(f"| {angle:g}° | {jam:.1f} | {np.linalg.norm(fs):.1f}; {ds * 1e3:.2f} | {np.linalg.norm(fl):.1f}; {dl * 1e3:.2f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
