#!/usr/bin/env python
"""Structured (layered) tibial cartilage meshes for the hydroelastic knees (issue #18 item 3).

    python tools/mesh_layered_tibia.py [--geometry DIR] [--out DIR] [--spacing MM ...]

The committed tibial layers (tools/make_articular_meshes.py) are TetGen meshes of the closed 3 mm
layer, refined by Drake's RefineVolumeMesh because many of TetGen's tets have all four vertices on
the layer's boundary (zero pressure): the refinement fills the layer's top with slivers, and the
contact polygons follow them. Here the same remeshed top surface (make_articular_meshes'
remesh_height_field) is swept along the compartment's mean normal d (the same direction and
per-vertex depth as close_layer) into LAYERS = 2 levels of prisms (top, mid-depth, bottom), each
prism split into three tetrahedra with the diagonal rule of the global vertex index (a < b: the
quad's diagonal joins a's lower-level copy to b's upper-level copy), so neighbouring prisms share
faces. Every mid-depth vertex off the rim is interior, so only the rim's prisms have all-boundary
tets; Drake's RefineVolumeMesh splits those (as before).

The law is unchanged: Drake's pressure is E_h * phi / H (phi = distance to the mesh boundary at the
vertices, linear in each tet); the mid-depth vertices sit at phi ~ 1.5 mm, so phi is exactly
linear in depth in each upper-layer tet (p = K * depth), and E_h = K * H per mesh as in
make_articular_meshes. Deterministic: no random numbers (scipy Delaunay of a fixed point set,
Drake's refinement).

Depth (docs/contact_law.md, "The layer's depth"): Drake's field is the distance to the NEAREST
boundary, so in a closed layer of depth D it rises only to mid-depth, H ~ D/2, and falls again
below: the pressure saturates at E_h = K H once the overlap passes D/2. The 3 mm layer (the
tibia_cartilage's own thickness, the mesh knee's `layered16`) saturates at 1.51 mm, where the
file's linear foundation p = K d keeps rising (JAM's ACL-deficient drawer reaches 1.76 mm). The
`layered16_6mm` variant sweeps the lumped foundation's whole thickness h_t + h_f = 3 + 3 mm (the
.osim's two layers; with the femoral cartilage rigid the tibial mesh carries both) in 2 x LAYERS
levels, the same 1.5 mm level spacing: its top levels are the 3 mm layer's vertex for vertex, with
the same distance to the top, so with E_h = K H (H ~ 3 mm) the pressure is K * depth as before up to
1.5 mm and keeps rising to ~3 mm of overlap. The cartilage knee ships it (make_cartilage_meshes).

Outputs (sdf/lenhart2015/meshes/ unless --out): tibia_cartilage_{medial,lateral}_layered<h>[_6mm].vtk
(h = spacing in tenths of a mm, e.g. 16 = 1.6 mm) and layered_meshes.yaml (manifest: sizes, H, E_h).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import make_articular_meshes as mam  # noqa: E402

LAYERS = 2
DEFAULT_SPACINGS_MM = (1.6,)
#: layer depths (m) -> (prism levels, tag suffix): the tibial cartilage's 3 mm (the mesh knee) and
#: the lumped foundation's h_t + h_f = 6 mm (the cartilage knee; module docstring)
DEPTHS = {mam.H_TIBIA: (LAYERS, ""), mam.H_TIBIA + mam.H_FEMUR_LENHART: (2 * LAYERS, "_6mm")}


def layer_direction(top, depth: float = mam.H_TIBIA) -> tuple[np.ndarray, np.ndarray]:
    """close_layer's sweep at layer depth ``depth`` (m): direction d and per-vertex depth s (m)."""
    return mam.sweep_direction(top, depth)


def prism_tets(faces: np.ndarray, nv: int, layers: int = LAYERS) -> np.ndarray:
    """Tetrahedra of the prism layers over the triangles ``faces`` (vertex i of level k has index
    k * nv + i). Each prism (a < b < c by index; level k below, k+1 above in the index sense) is
    (a_k b_k c_k a_k1), (b_k c_k a_k1 b_k1), (c_k a_k1 b_k1 c_k1): the diagonal of every quad face
    depends only on its edge's two indices, so shared faces match."""
    f = np.sort(np.asarray(faces, np.int64), axis=1)
    out = []
    for k in range(layers):
        a, b, c = (f[:, j] + k * nv for j in range(3))
        a1, b1, c1 = a + nv, b + nv, c + nv
        out += [np.c_[a, b, c, a1], np.c_[b, c, a1, b1], np.c_[c, a1, b1, c1]]
    return np.vstack(out)


def layered_mesh(top, layers: int = LAYERS, depth: float = mam.H_TIBIA) -> tuple[np.ndarray, np.ndarray]:
    """Points (m) and positively oriented tets of the layered solid of depth ``depth`` (m) under the top surface."""
    v = np.asarray(top.vertices)
    d, s = layer_direction(top, depth)
    pts = np.vstack([v - (k / layers) * s[:, None] * d for k in range(layers + 1)])
    tets = prism_tets(top.faces, len(v), layers)
    vol = mam.signed_volumes(pts, tets)
    tets[vol < 0] = tets[vol < 0][:, [0, 2, 1, 3]]
    return pts, tets


def tag(spacing_mm: float, depth: float = mam.H_TIBIA) -> str:
    return f"layered{int(round(spacing_mm * 10))}{DEPTHS[depth][1]}"


def build(geometry: Path, out: Path, spacings_mm=DEFAULT_SPACINGS_MM) -> dict:
    import yaml
    comps = mam.tibia_compartments(mam.load_stl(geometry / "lenhart2015-R-tibia-cartilage.stl"))
    manifest = dict(source="Lenhart et al. 2015 (OpenSim-JAM), Apache-2.0; tools/mesh_layered_tibia.py",
                    layers=LAYERS, K_foundation_Pa_per_m=float(mam.K_FOUNDATION), meshes={})
    for h, depth in ((h, depth) for h in spacings_mm for depth in DEPTHS):
        entry = {}
        layers = DEPTHS[depth][0]
        for name, top in comps.items():
            t = mam.remesh_height_field(top, h * 1e-3)
            pts, tets = layered_mesh(t, layers, depth)
            n_all_b = mam.tets_all_on_boundary(pts, tets)
            pts, tets = mam.drake_refine(pts, tets)
            vol = mam.signed_volumes(pts, tets)
            assert vol.min() > 0, f"{name} {h} mm: non-positive tet volume {vol.min()}"
            H, _ = mam.foundation_depth(pts, tets)
            vfile = f"tibia_cartilage_{name}_{tag(h, depth)}.vtk"
            mam.write_vtk(out / vfile, pts, tets,
                          f"Lenhart 2015 tibial cartilage {name}, {depth * 1e3:g} mm layer, {layers} prism layers at "
                          f"{h} mm; metres; tools/mesh_layered_tibia.py")
            entry[name] = dict(file=vfile, depth_mm=round(depth * 1e3, 6), layers=layers,
                               surface_faces_top=int(len(t.faces)),
                               surface_spacing_mm=round(t.metadata["spacing_m"] * 1e3, 4),
                               vertices=int(len(pts)), tets=int(len(tets)),
                               tets_all_vertices_on_boundary_before_refine=n_all_b,
                               tets_all_vertices_on_boundary=mam.tets_all_on_boundary(pts, tets),
                               volume_mm3=round(float(vol.sum() * 1e9), 3),
                               min_tet_volume_mm3=float(vol.min() * 1e9),
                               H_m=float(H), H_mm=round(H * 1e3, 4),
                               hydroelastic_modulus_Pa=float(mam.K_FOUNDATION * H),
                               bytes=(out / vfile).stat().st_size)
            print(h, name, entry[name])
        manifest["meshes"][tag(h, depth)] = entry
    (out / "layered_meshes.yaml").write_text(
        "# generated by tools/mesh_layered_tibia.py\n" + yaml.safe_dump(manifest, sort_keys=False))
    return manifest


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--geometry", type=Path, default=mam.DEFAULT_GEOMETRY)
    ap.add_argument("--out", type=Path, default=mam.DEFAULT_OUT)
    ap.add_argument("--spacing", type=float, nargs="+", default=list(DEFAULT_SPACINGS_MM), help="mm")
    a = ap.parse_args()
    build(a.geometry, a.out, a.spacing)


if __name__ == "__main__":
    main()
