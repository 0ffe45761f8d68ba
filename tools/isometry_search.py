"""Isometry search for the constraint-based knee (M2): choose, per thesis bundle, the most
isometric fibre (femoral point, tibial point) of the Lenhart 2015 attachment footprints.

Method (documented in the output CSV, column ``method``):

1. Reference path: the spherical model's passive flexion, computed kinematically with
   :mod:`knee_drake.model.mechanism` — both condyle spheres on their plateau planes (2 sphere–plane
   constraints from ``contact.yaml``) and the 3 remaining DOF at each flexion chosen by minimum
   potential energy of all 12 bundles (Eq. 3.2 law, ``ligaments.csv``) plus gravity on the tibia
   (4 kg, COM (6, −173, 0) mm, supine: gravity along femur −x); SLSQP; 0→90° in 2° steps.
2. Candidates per bundle: femoral points = the bundle's Lenhart fibre ends, all pairwise convex
   combinations at t = 0.25, 0.5, 0.75 and the centroid; tibial points likewise; every
   femoral × tibial pair is a candidate fibre.
3. Criterion: relative length L(θ)/L(0°) along the reference path, range = max − min over 0–90°;
   the candidate with the smallest range is chosen (the thesis's isometry criterion is
   |L/L0 − 1| ≤ 0.05; we report the range and whether it passes).
4. Check: the 4 chosen links (aACL, aPCL, aMCL, dMCL) + minimum energy of the other 8 bundles and
   gravity are solved 0→90° (no contact: the condyles are what M2 generates); optionally with the
   5th link pACL or pPCL, reporting whether the mechanism locks.

Usage::

    python tools/isometry_search.py [--fibres sdf/lenhart2015/ligament_fibres.csv]
        [--bundles sdf/lenhart2015/ligaments.csv] [--contact sdf/lenhart2015/contact.yaml]
        [--out sdf/lenhart2015/isometric_fibres.csv]
"""

from __future__ import annotations

import argparse
import csv
import itertools
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from knee_drake.errors import KneeDrakeError  # noqa: E402
from knee_drake.model import mechanism as mech  # noqa: E402

BUNDLE_FIBRES = {
    "aACL": [f"ACLam{i}" for i in range(1, 7)],
    "aPCL": [f"PCLal{i}" for i in range(1, 6)],
    "aMCL": [f"MCLs{i}" for i in range(1, 7)],
    "dMCL": [f"MCLd{i}" for i in range(1, 6)],
    "pACL": [f"ACLpl{i}" for i in range(1, 7)],
    "pPCL": [f"PCLpm{i}" for i in range(1, 6)],
}
PRIMARY = ["aACL", "aPCL", "aMCL", "dMCL"]
OPTIONAL = ["pACL", "pPCL"]
METHOD = ("min range of L/L(0) over 0-90 deg along the spherical-contact minimum-energy path "
          "(2 sphere-plane contacts + 12 bundles + gravity, SLSQP); candidates = fibre ends, "
          "pairwise convex combinations t=0.25/0.5/0.75 and centroid on femur and tibia separately")


def footprint_candidates(points: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """Fibre ends, pairwise convex combinations (t = 0.25, 0.5, 0.75) and the centroid."""
    pts, labels = [], []
    for i, p in enumerate(points):
        pts.append(p)
        labels.append(f"{i}")
    for i, j in itertools.combinations(range(len(points)), 2):
        for t in (0.25, 0.5, 0.75):
            pts.append((1 - t) * points[i] + t * points[j])
            labels.append(f"{1 - t:g}*{i}+{t:g}*{j}")
    pts.append(points.mean(axis=0))
    labels.append("centroid")
    return np.array(pts), labels


def reference_path(contact_yaml, bundles_csv, flexion_deg):
    contacts = mech.spherical_contacts_from_yaml(contact_yaml)
    energy = mech.SumEnergy([mech.BundleEnergy(mech.bundles_from_csv(bundles_csv)), mech.GravityEnergy()])
    return mech.solve_path(contacts, flexion_deg, energy=energy, tol_m=1e-9), contacts


def lengths_along(path: mech.Path, pf: np.ndarray, pt: np.ndarray) -> np.ndarray:
    """(n_poses, n_fem, n_tib) lengths of all femoral × tibial candidate pairs."""
    out = np.empty((len(path.q), len(pf), len(pt)))
    for k, q in enumerate(path.q):
        R, t = mech.pose(q)
        ptF = pt @ R.T + t
        out[k] = np.linalg.norm(ptF[None, :, :] - pf[:, None, :], axis=2)
    return out


def search(fibres_csv, path: mech.Path, bundles=BUNDLE_FIBRES, fmax=90.0):
    rows = mech.load_fibres_csv(fibres_csv)
    sel = path.flexion_deg <= fmax + 1e-9
    chosen = {}
    for b, names in bundles.items():
        missing = [n for n in names if n not in rows]
        if missing:
            raise KneeDrakeError(f"{fibres_csv}: fibres {missing} of bundle {b} missing")
        PF = np.array([rows[n]["p_femur_m"] for n in names])
        PT = np.array([rows[n]["p_tibia_m"] for n in names])
        pf, lf = footprint_candidates(PF)
        pt, lt = footprint_candidates(PT)
        L = lengths_along(path, pf, pt)[sel]
        rel = L / L[0]
        rng = rel.max(axis=0) - rel.min(axis=0)
        i, j = np.unravel_index(np.argmin(rng), rng.shape)
        # the Lenhart fibres themselves, for comparison
        fib_rng = [float(rng[k, k]) for k in range(len(names))]
        chosen[b] = dict(
            name=b, p_femur_m=pf[i], p_tibia_m=pt[j], length_m=float(L[0, i, j]),
            rel_min=float(rel[:, i, j].min()), rel_max=float(rel[:, i, j].max()), rel_range=float(rng[i, j]),
            source=f"femur {_label(lf[i], names)}; tibia {_label(lt[j], names)}",
            best_lenhart_fibre=names[int(np.argmin(fib_rng))], best_lenhart_range=float(min(fib_rng)),
            n_candidates=int(rng.size),
        )
    return chosen


def _label(lab: str, names: list[str]) -> str:
    if lab == "centroid":
        return "centroid(" + ",".join(names) + ")"
    parts = []
    for term in lab.split("+"):
        if "*" in term:
            w, i = term.split("*")
            parts.append(f"{w}*{names[int(i)]}")
        else:
            parts.append(names[int(term)])
    return "+".join(parts)


def links_from(chosen: dict, which) -> list[mech.Link]:
    return [mech.Link(b, chosen[b]["p_femur_m"], chosen[b]["p_tibia_m"], chosen[b]["length_m"]) for b in which]


def constraint_energy(bundles_csv, exclude):
    return mech.SumEnergy([mech.BundleEnergy(mech.bundles_from_csv(bundles_csv, exclude=exclude)),
                           mech.GravityEnergy()])


def write_csv(chosen: dict, out: Path, ref_note: str):
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["name", "femur_x_mm", "femur_y_mm", "femur_z_mm", "tibia_x_mm", "tibia_y_mm", "tibia_z_mm",
                    "length_mm", "rel_length_min", "rel_length_max", "rel_length_range", "isometric_5pct",
                    "role", "source_fibres", "best_single_lenhart_fibre", "best_single_lenhart_range",
                    "n_candidates", "reference_path", "method"])
        for b, c in chosen.items():
            w.writerow([b, *np.round(c["p_femur_m"] * 1000, 3), *np.round(c["p_tibia_m"] * 1000, 3),
                        round(c["length_m"] * 1000, 3), round(c["rel_min"], 4), round(c["rel_max"], 4),
                        round(c["rel_range"], 4), bool(c["rel_min"] >= 0.95 and c["rel_max"] <= 1.05),
                        "link" if b in PRIMARY else "optional 5th link", c["source"], c["best_lenhart_fibre"],
                        round(c["best_lenhart_range"], 4), c["n_candidates"], ref_note, METHOD])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--fibres", default=str(ROOT / "sdf/lenhart2015/ligament_fibres.csv"))
    ap.add_argument("--bundles", default=str(ROOT / "sdf/lenhart2015/ligaments.csv"))
    ap.add_argument("--contact", default=str(ROOT / "sdf/lenhart2015/contact.yaml"))
    ap.add_argument("--out", default=str(ROOT / "sdf/lenhart2015/isometric_fibres.csv"))
    ap.add_argument("--step", type=float, default=2.0)
    ap.add_argument("--fmax", type=float, default=90.0)
    a = ap.parse_args(argv)
    grid = np.arange(0.0, a.fmax + 1e-9, a.step)
    ref, _ = reference_path(a.contact, a.bundles, grid)
    A = ref.angles_deg()
    print(f"reference path (spherical contacts + min energy): IR {A[-1, 2]:+.1f} deg, "
          f"add {A[-1, 1]:+.1f} deg at {grid[-1]:.0f} deg")
    chosen = search(a.fibres, ref, fmax=a.fmax)
    for b, c in chosen.items():
        print(f"{b:5s} range {c['rel_range']:.4f} [{c['rel_min']:.3f},{c['rel_max']:.3f}] L {c['length_m']*1000:.1f} mm "
              f"<- {c['source']} (best single Lenhart fibre {c['best_lenhart_fibre']} {c['best_lenhart_range']:.3f})")
    write_csv(chosen, Path(a.out), f"spherical contacts ({Path(a.contact).name}) + min energy, 0-{a.fmax:g} deg")
    # check the 4-link mechanism
    links = links_from(chosen, PRIMARY)
    energy = constraint_energy(a.bundles, exclude=PRIMARY)
    path = mech.solve_path(links, grid, energy=energy)
    A = path.angles_deg()
    print("4-link + min-energy mechanism solved 0-%g deg; IR max %.1f, add range [%.1f, %.1f]"
          % (a.fmax, A[:, 2].max(), A[:, 1].min(), A[:, 1].max()))
    for extra in OPTIONAL:
        try:
            mech.solve_path(links_from(chosen, PRIMARY + [extra]), grid, energy=constraint_energy(
                a.bundles, exclude=PRIMARY + [extra]))
            print(f"with 5th link {extra}: no locking 0-{a.fmax:g} deg")
        except KneeDrakeError as e:
            print(f"with 5th link {extra}: {e}")
    return chosen, ref, path


if __name__ == "__main__":
    main()
