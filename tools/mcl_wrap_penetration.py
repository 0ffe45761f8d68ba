"""How deep the straight MCL lines cut into Lenhart's MCL wrap ellipsoids along a passive-flexion run.

Usage: python tools/mcl_wrap_penetration.py RUN_FOLDER [RUN_FOLDER ...] [--json OUT]

For each run (a ``knee_drake run`` output folder of a passive-flexion scenario) the tibia pose in
the femur frame is rebuilt from the recorded JCS angles and reference-point translations
(``knee_drake.model.kinematics``), and every MCL element's straight line (fibres MCLs*/MCLd* and the bundles
aMCL/dMCL against ``Med_Lig_r``; MCLp* and oMCL against ``Med_LigP_r``) is tested against the
ellipsoid: maximum depth below the surface (mm) and the length of line inside (mm), printed on a
flexion grid. The attachment points are the lenhart_fibres / bundles12 points of the anatomy.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's package, not an installed one

from knee_drake.data.anatomy import load_anatomy  # noqa: E402
from knee_drake.model.kinematics import R_from_jcs  # noqa: E402
from knee_drake.model.wrap_ellipsoid import LENHART_WRAP_ELLIPSOIDS, segment_penetration  # noqa: E402
from knee_drake.model.ligament_set import anatomy_bundles, ligament_set

GRID_DEG = (0, 15, 30, 45, 60, 75, 90)
ELEMENT_WRAP = {"MCLs": "Med_Lig_r", "MCLd": "Med_Lig_r", "MCLp": "Med_LigP_r",
                "aMCL": "Med_Lig_r", "dMCL": "Med_Lig_r", "oMCL": "Med_LigP_r"}


def tibia_poses(table: dict, p_T_ref_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R_FT (n,3,3), p_FT (n,3) m) from the run's JCS angles (deg) and reference-point shifts (mm)."""
    R = R_from_jcs(np.radians(table["flexion_deg"]), np.radians(table["adduction_deg"]),
                   np.radians(table["internal_rotation_deg"]))
    shift = np.stack([table["ref_anterior_mm"], table["ref_proximal_mm"], -table["ref_medial_mm"]], axis=1) * 1e-3
    p = p_T_ref_m + shift - R @ p_T_ref_m
    return R, p


def measure(run: Path) -> dict:
    """Per group: flexion grid, max depth (mm) and inside length (mm) of its worst element."""
    with open(run / "timeseries.csv", newline="") as handle:
        rows = list(csv.DictReader(handle))
    table = {k: np.array([float(r[k]) for r in rows]) for k in
             ("flexion_deg", "adduction_deg", "internal_rotation_deg", "ref_anterior_mm",
              "ref_proximal_mm", "ref_medial_mm")}
    rising = slice(0, int(np.argmax(table["flexion_deg"])) + 1)
    table = {k: v[rising] for k, v in table.items()}
    anatomy = load_anatomy("lenhart2015")
    R, p = tibia_poses(table, anatomy.reference_point_m)
    fibres, _ = ligament_set(anatomy, "lenhart_fibres")
    elements = [f for f in fibres if f.name.rstrip("0123456789") in ELEMENT_WRAP]
    elements += [b for b in anatomy_bundles(anatomy) if b.name in ELEMENT_WRAP]
    flex = table["flexion_deg"]
    picks = [int(np.argmin(np.abs(flex - g))) for g in GRID_DEG if flex.max() >= g - 1.0]
    out = {"run": str(run), "flexion_deg": [float(flex[i]) for i in picks], "groups": {}}
    for el in elements:
        group = el.name.rstrip("0123456789")
        ell = LENHART_WRAP_ELLIPSOIDS[ELEMENT_WRAP[group]]
        depths, lengths = [], []
        for i in picks:
            p_femur_in_T = R[i].T @ (el.p_a_m - p[i])  # femoral attachment in the tibia frame
            d, ln = segment_penetration(ell, p_femur_in_T, el.p_b_m)
            depths.append(1e3 * d)
            lengths.append(1e3 * ln)
        g = out["groups"].setdefault(group, {"ellipsoid": ell.name, "depth_mm": [0.0] * len(picks),
                                             "inside_mm": [0.0] * len(picks), "worst": [""] * len(picks),
                                             "tibial_point_level": []})
        for j in range(len(picks)):
            if depths[j] > g["depth_mm"][j]:
                g["depth_mm"][j], g["inside_mm"][j], g["worst"][j] = depths[j], lengths[j], el.name
        g["tibial_point_level"].append(float(ell.level(el.p_b_m)))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", type=Path)
    ap.add_argument("--json", type=Path, default=None, help="write the numbers here")
    args = ap.parse_args(argv)
    results = []
    for run in args.runs:
        res = measure(run)
        results.append(res)
        print(f"== {run}")
        print("group  ellipsoid    " + "  ".join(f"{f:9.0f}°" for f in res["flexion_deg"]))
        for group, g in res["groups"].items():
            print(f"{group:6s} {g['ellipsoid']:11s}  "
                  + "  ".join(f"{d:4.1f}/{ln:4.1f}" for d, ln in zip(g["depth_mm"], g["inside_mm"]))
                  + f"   (max depth / length inside, mm; tibial points' level "
                    f"{min(g['tibial_point_level']):.2f}..{max(g['tibial_point_level']):.2f})")
    if args.json:
        args.json.write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
