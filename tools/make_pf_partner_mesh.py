#!/usr/bin/env python
"""Write the patella's contact partner of ``knee.patellofemoral_partner: lenhart_cartilage``:
Lenhart's whole femoral cartilage (condyles + trochlea), the surface lenhart2015.osim's
``pf_contact`` names as its target (``Smith2018ContactMesh femur_cartilage``).

Input (committed, provenance in sdf/lenhart2015/README_cartilage.md):
  sdf/lenhart2015/meshes/lenhart2015-R-femur-cartilage.stl  (29,782 triangles, m, femur_distal_r)
Outputs (sdf/lenhart2015/meshes/):
  patellofemoral_femur_cartilage.obj       shipped: quadric-decimated to FRACTIONS["shipped"] of
                                           the faces (the TF contact's shipped femoral cartilage
                                           keeps 25 %: README_cartilage.md); deviation in the header
  patellofemoral_femur_cartilage_full.obj  (--full; not committed) every triangle kept (vertices
                                           merged only): the reference the shipped mesh's accuracy
                                           cost is measured against (docs/jam_audit.md)
0.1 um print precision. Deterministic: same input -> byte-identical outputs.
Run:  python tools/make_pf_partner_mesh.py [--out-dir DIR] [--fraction F] [--full]
"""
from __future__ import annotations

import argparse
import hashlib
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import make_articular_meshes as mam  # noqa: E402  (our own tool: STL loader, obj writer, decimation)
from make_cartilage_meshes import deviation_mm  # noqa: E402  (our own tool)

REPO = Path(__file__).resolve().parents[1]
MESHES = REPO / "sdf" / "lenhart2015" / "meshes"
STL = MESHES / "lenhart2015-R-femur-cartilage.stl"
NAME = "patellofemoral_femur_cartilage"
#: fraction of the STL's faces kept in the shipped mesh
FRACTIONS = {"shipped": 0.25}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out-dir", type=Path, default=MESHES)
    ap.add_argument("--fraction", type=float, default=FRACTIONS["shipped"])
    ap.add_argument("--full", action="store_true", help="also write the undecimated reference mesh")
    a = ap.parse_args(argv)
    m = mam.load_stl(STL)
    sha = hashlib.sha256(STL.read_bytes()).hexdigest()
    src = (f"Lenhart 2015 (OpenSim-JAM, Apache-2.0) femoral cartilage, whole (condyles + trochlea); metres, "
           f"femur_distal_r frame\nfrom {STL.relative_to(REPO)} (sha256 {sha}) by tools/make_pf_partner_mesh.py\n"
           "the patella's rigid hydroelastic contact partner of knee.patellofemoral_partner: lenhart_cartilage\n")
    if a.full:
        full = a.out_dir / f"{NAME}_full.obj"
        mam.write_obj(full, m.vertices, m.faces, src + f"all {len(m.faces)} triangles, vertices merged only")
        print(f"{full}: {len(m.faces)} faces")
    d = mam.decimate_open(m, int(round(a.fraction * len(m.faces))))
    dev = deviation_mm(d, m)
    out = a.out_dir / f"{NAME}.obj"
    mam.write_obj(out, d.vertices, d.faces, src + f"quadric-decimated to {len(d.faces)} of {len(m.faces)} triangles "
                  f"(fraction {a.fraction:g}); vertex-to-surface deviation from the STL {dev} mm")
    print(f"{out}: {len(d.faces)} faces, deviation {dev}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
