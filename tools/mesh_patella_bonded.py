"""The patella cartilage as a layer BONDED to bone for the hydroelastic PF contact (issue #17;
docs/gait.md "Round 7").

    python tools/mesh_patella_bonded.py [--dry-run]

Why: Drake's pressure field of a compliant tet mesh is zero on the mesh's whole boundary, so the
standard 3 mm layer (``patella_cartilage.vtk``) has p = 0 on its bone side too: the pressure rises
from the articular surface to mid-layer (H = 1.55 mm) and falls below it. Measured in the walk: the
elastic PF force then peaks at ~1.5 kN and falls as the femur presses deeper, and the patella snaps
out of the groove (docs/gait.md "Round 7"). lenhart2015.osim's cartilage is bonded (its elastic
foundation's pressure rises through the whole thickness). This variant closes the same trimmed,
remeshed articular surface into a 6 mm solid (the standard recipe of
``tools/derive_patellofemoral.py patella_tet_mesh``, its helpers read-only, with twice the
thickness), so its field's maximum lies at ~3 mm, the cartilage's bone side; the lower half lies
inside the patella bone, which the femur never reaches. E_h = K·H with the same lumped foundation K
(so the pressure per mm of penetration near the surface is unchanged). Writes
``sdf/lenhart2015/meshes/patella_cartilage_bonded.vtk`` and ``sdf/lenhart2015/patella_bonded.sdf``
(``knee.patella_contact_mesh: bonded``). TetGen runs in a temporary folder (it writes _skipped.*).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tools"))

import derive_patellofemoral as dp  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--dry-run", action="store_true")
    a = ap.parse_args()
    from make_articular_meshes import (close_layer, drake_refine, foundation_depth, remesh_height_field,
                                      tetrahedralise, write_vtk)

    cwd = os.getcwd()
    with tempfile.TemporaryDirectory() as tmp:
        os.chdir(tmp)
        try:
            top = remesh_height_field(dp.trimmed_patella_surface(), dp.PATELLA_SPACING_M)
            solid = close_layer(top, 2.0 * dp.PATELLA_CARTILAGE_THICKNESS_M)
            pts, tets = tetrahedralise(solid, maxvol_mm3=dp.PATELLA_MAXVOL_MM3)
            pts, tets = drake_refine(pts, tets)
        finally:
            os.chdir(cwd)
    H, _ = foundation_depth(pts, tets)
    E = dp.K_FOUNDATION * H
    print(f"{len(pts)} vertices, {len(tets)} tets, H {1e3 * H:.4f} mm, E_h {E:.6e} Pa")
    if a.dry_run:
        return
    write_vtk(dp.MESHES / "patella_cartilage_bonded.vtk", pts, tets,
              "Lenhart 2015 patella cartilage closed to a 6 mm solid: the 3 mm layer bonded, its field's "
              "maximum at the bone side (tools/mesh_patella_bonded.py)")
    sdf = (dp.DATA / "patella.sdf").read_text()
    std = (f"<drake:hydroelastic_modulus>"
           f"{float(dp.yaml.safe_load((dp.DATA / 'patellofemoral.yaml').read_text())['patella']['collision']['hydroelastic_modulus_Pa']):.6e}"
           f"</drake:hydroelastic_modulus>")
    assert std in sdf and "meshes/patella_cartilage.vtk" in sdf, "patella.sdf changed its layout"
    sdf = sdf.replace("meshes/patella_cartilage.vtk", "meshes/patella_cartilage_bonded.vtk")
    sdf = sdf.replace(std, f"<drake:hydroelastic_modulus>{E:.6e}</drake:hydroelastic_modulus>")
    sdf = sdf.replace("<!-- Patella", "<!-- BONDED contact mesh variant (knee.patella_contact_mesh: bonded), written by\n"
                      f"     tools/mesh_patella_bonded.py: the 3 mm layer closed to 6 mm, {len(tets)} tets, "
                      f"H {1e3 * H:.4f} mm, E_h = K H.\n     Patella", 1)
    (dp.DATA / "patella_bonded.sdf").write_text(sdf)


if __name__ == "__main__":
    main()
