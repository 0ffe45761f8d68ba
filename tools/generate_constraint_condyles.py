"""Generate the constraint-based (M2) femoral condyles of the Lenhart 2015 knee.

1. reads the isometric fibres chosen by ``tools/isometry_search.py``
   (``sdf/lenhart2015/isometric_fibres.csv``) and builds the 4-link mechanism aACL, aPCL, aMCL, dMCL;
2. solves its passive path 0→90° (1° steps): minimum energy of the other 8 bundles
   (``ligaments.csv``) + gravity (supine), SLSQP subject to the links;
3. maps Table 3.1 contact points onto the plateaus (``contact.yaml``: 0° point = sphere centre
   projected on its plane), traces them in the femur frame and writes profiles, the 1 mm sphere
   chain and closed .obj meshes to ``sdf/lenhart2015/constraint_based/`` plus the path itself
   (``mechanism_path.csv``: JCS angles and reference-point translations vs flexion).

Usage: python tools/generate_constraint_condyles.py [--isometric ...] [--bundles ...] [--contact ...] [--out ...]
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from knee_drake import mechanism as mech  # noqa: E402
from knee_drake.condyles import generate_condyles, table_3_1_contact_points  # noqa: E402

LINKS = ["aACL", "aPCL", "aMCL", "dMCL"]


def load_links(path, names=LINKS):
    rows = mech.load_fibres_csv(path)
    return [mech.Link(n, rows[n]["p_femur_m"], rows[n]["p_tibia_m"], float(rows[n]["length_mm"]) / 1000) for n in names]


def solve_constraint_mechanism(isometric_csv, bundles_csv, fmax=90.0, step=1.0, names=LINKS):
    links = load_links(isometric_csv, names)
    energy = mech.SumEnergy([mech.BundleEnergy(mech.bundles_from_csv(bundles_csv, exclude=names)),
                             mech.GravityEnergy()])
    return mech.solve_path(links, np.arange(0.0, fmax + 1e-9, step), energy=energy), links


def reference_point_m(contact_yaml, bundles_csv):
    import yaml

    d = yaml.safe_load(open(contact_yaml))
    if isinstance(d, dict) and "reference_point_mm" in d:
        return np.asarray(d["reference_point_mm"], float) / 1000
    return mech.load_fibres_csv(bundles_csv)["pACL"]["p_tibia_m"]


def write_path_csv(path: mech.Path, ref_m, out: Path, links):
    A = path.angles_deg()
    T = path.translations_mm(ref_m)
    L = path.link_lengths_m(links) * 1000
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["flexion_deg", "adduction_deg", "internal_rotation_deg", "tx_mm", "ty_mm", "tz_mm",
                    "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm", "max_abs_residual_mm", "energy_J"]
                   + [f"length_{l.name}_mm" for l in links])
        for i in range(len(A)):
            w.writerow([round(A[i, 0], 3), round(A[i, 1], 4), round(A[i, 2], 4),
                        *np.round(path.q[i, 3:] * 1000, 4), *np.round(T[i], 4),
                        f"{np.abs(path.residuals[i]).max() * 1000:.2e}", round(float(path.energy[i]), 5),
                        *np.round(L[i], 6)])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--isometric", default=str(ROOT / "sdf/lenhart2015/isometric_fibres.csv"))
    ap.add_argument("--bundles", default=str(ROOT / "sdf/lenhart2015/ligaments.csv"))
    ap.add_argument("--contact", default=str(ROOT / "sdf/lenhart2015/contact.yaml"))
    ap.add_argument("--out", default=str(ROOT / "sdf/lenhart2015/constraint_based"))
    ap.add_argument("--fmax", type=float, default=90.0)
    a = ap.parse_args(argv)
    path, links = solve_constraint_mechanism(a.isometric, a.bundles, a.fmax)
    cp = table_3_1_contact_points(mech.spherical_contacts_from_yaml(a.contact), a.fmax)
    geo = generate_condyles(path, cp)
    out = Path(a.out)
    files = geo.write(out)
    write_path_csv(path, reference_point_m(a.contact, a.bundles), out / "mechanism_path.csv", links)
    files.append(out / "mechanism_path.csv")
    A = path.angles_deg()
    T = path.translations_mm(reference_point_m(a.contact, a.bundles))
    for i in range(0, len(A), 10):
        print(f"{A[i,0]:5.0f} add {A[i,1]:6.2f} IR {A[i,2]:6.2f} ref ant {T[i,0]:6.1f} prox {T[i,1]:5.1f} med {T[i,2]:5.1f}")
    for f in files:
        print("wrote", f)
    return path, geo


if __name__ == "__main__":
    main()
