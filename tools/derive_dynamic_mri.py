#!/usr/bin/env python
"""Derive the Lenhart 2015 subject's measured knee kinematics (dynamic MRI) in our conventions.

Lenhart et al. 2015 (Ann Biomed Eng 43:2675) validated their knee model against dynamic MRI of the
same subject flexing and extending the knee under three loads: ``passive``, ``elastic`` (active,
against an elastic band) and ``inertia`` (active, against an inertial load). OpenSim-JAM publishes
the tracked bone poses as ``*_body_transformations.sto`` (jam-resources,
``models/knee_healthy/experimental_data/dynamic_mri/``, Apache-2.0, the licence of the
``lenhart2015`` data we already ship: ``sdf/lenhart2015/LICENSE``). Each row holds the 4x4 ground
poses of ``femur_distal_r``, ``tibia_proximal_r`` and ``patella_r`` (row-major T11..T44); the two knee
frames coincide at the static MRI pose, which is our 0° (MISSION.md §4).

This tool reduces every frame to the quantities our passive-flexion runs report, with our own
functions (``knee_drake.model.kinematics``): Grood & Suntay flexion / adduction / internal rotation, and
the displacement of the thesis's reference point (tibial pACL attachment,
``sdf/lenhart2015/contact.yaml`` ``reference_point_mm``) from its 0° position, on femur axes
[anterior, proximal, medial]. It writes ``sdf/lenhart2015/dynamic_mri_kinematics.csv``.

Run:  python tools/derive_dynamic_mri.py DIR     (DIR holds passive/elastic/inertia_body_transformations.sto)
"""
from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.data.anatomy import load_anatomy  # noqa: E402
from knee_drake.model.kinematics import jcs_angles, reference_point_translation  # noqa: E402
from knee_drake.model.patellofemoral import load_patellofemoral  # noqa: E402

CONDITIONS = ("passive", "elastic", "inertia")
OUT = REPO / "sdf" / "lenhart2015" / "dynamic_mri_kinematics.csv"
COLUMNS = ("condition", "frame", "flexion_deg", "adduction_deg", "internal_rotation_deg",
           "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm",
           "patellar_flexion_deg", "patellar_rotation_deg", "patellar_tilt_deg",
           "patella_anterior_mm", "patella_proximal_mm", "patella_lateral_mm")
#: A condition's patella poses are unusable when any frame has a patellar rotation or tilt beyond
#: this (deg): in 0-60° of knee flexion the patella rotates and tilts by a few degrees, so such a
#: frame is a tracking failure (the elastic trial's reach ~175°).
PATELLA_PLAUSIBLE_DEG = 45.0


def read_body_transformations(path: Path) -> dict[str, np.ndarray]:
    """Read an OpenSim ``*_body_transformations.sto``: {'time': (n,), body: (n,4,4)} (m)."""
    if not Path(path).is_file():
        raise SystemExit(f"{path}: not found (expected the three *_body_transformations.sto files)")
    lines = Path(path).read_text().splitlines()
    try:
        end = next(i for i, line in enumerate(lines) if line.strip() == "endheader")
    except StopIteration:
        raise SystemExit(f"{path}: no 'endheader' line; not an OpenSim .sto file") from None
    names = lines[end + 1].split("\t")
    data = np.array([[float(x) for x in line.split("\t")] for line in lines[end + 2:] if line.strip()])
    out = {"time": data[:, 0]}
    bodies = sorted({n.rsplit("_T", 1)[0] for n in names[1:]})
    for body in bodies:
        cols = [names.index(f"{body}_T{r}{c}") for r in range(1, 5) for c in range(1, 5)]
        out[body] = data[:, cols].reshape(-1, 4, 4)
    return out


def knee_rows(poses: dict[str, np.ndarray], p_T_ref_m) -> np.ndarray:
    """(n, 6) rows [flexion, adduction, internal rotation (deg), ref. point anterior, proximal,
    medial (mm)] of the tibia relative to the femur for every frame."""
    F, T = poses["femur_distal_r"], poses["tibia_proximal_r"]
    R_FT = np.einsum("nji,njk->nik", F[:, :3, :3], T[:, :3, :3])
    p_FT = np.einsum("nji,nj->ni", F[:, :3, :3], T[:, :3, 3] - F[:, :3, 3])
    angles = np.degrees(jcs_angles(R_FT))
    ref = 1e3 * reference_point_translation((R_FT, p_FT), p_T_ref_m)
    return np.column_stack([angles, ref])


def patella_rows(poses: dict[str, np.ndarray], placement_m) -> np.ndarray:
    """(n, 6) rows [patellar flexion, medial rotation, medial tilt (deg), patella origin anterior,
    proximal, lateral (mm) from its MRI position ``placement_m`` (femur frame)], our patellofemoral
    angles (knee_drake.model.patellofemoral.patella_coordinates: the same Grood & Suntay sequence as the
    tibia's, patella_r relative to femur_distal_r)."""
    F, P = poses["femur_distal_r"], poses["patella_r"]
    R_FP = np.einsum("nji,njk->nik", F[:, :3, :3], P[:, :3, :3])
    p_FP = np.einsum("nji,nj->ni", F[:, :3, :3], P[:, :3, 3] - F[:, :3, 3])
    return np.column_stack([np.degrees(jcs_angles(R_FP)), 1e3 * (p_FP - np.asarray(placement_m))])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path, help="folder with the three *_body_transformations.sto files")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    anatomy = load_anatomy("lenhart2015")
    placement = load_patellofemoral(anatomy.folder).placement_m
    rows, unusable = [], []
    for cond in CONDITIONS:
        poses = read_body_transformations(args.folder / f"{cond}_body_transformations.sto")
        knee = knee_rows(poses, anatomy.reference_point_m)
        pat = patella_rows(poses, placement)
        worst = float(np.max(np.abs(pat[:, 1:3])))
        if worst > PATELLA_PLAUSIBLE_DEG:
            print(f"{cond}: patella poses not usable (rotation/tilt up to {worst:.0f}°): written as nan")
            pat[:] = np.nan
            unusable.append(f"{cond}, up to {worst:.0f} deg")
        for frame, r in zip(poses["time"], np.column_stack([knee, pat])):
            rows.append([cond, int(frame), *(f"{x:.3f}" for x in r)])
    header = [
        "# Lenhart 2015 subject (the knee of sdf/lenhart2015): knee kinematics measured by dynamic MRI",
        "# Source: Lenhart, Kaiser, Smith, Thelen (2015) Ann Biomed Eng 43:2675-2685, validation data as",
        "#   published by OpenSim-JAM: jam-resources models/knee_healthy/experimental_data/dynamic_mri/",
        "#   {passive,elastic,inertia}_body_transformations.sto (Apache-2.0, see LICENSE in this folder).",
        "# Derivation: tools/derive_dynamic_mri.py (ours): tibia_proximal_r relative to femur_distal_r;",
        "#   Grood & Suntay angles (knee_drake.model.kinematics.jcs_angles: internal rotation +, adduction +);",
        "#   ref_* = displacement of the tibial pACL attachment (contact.yaml reference_point_mm) from its",
        "#   position at the static MRI pose (0 deg), on femur axes, mm. frame = the .sto 'time' (frame no.).",
        "# Conditions: passive = knee moved passively; elastic / inertia = active flexion-extension",
        "#   against an elastic band / an inertial load (Lenhart 2015).",
        "# patellar_* = patella_r relative to femur_distal_r, the same angle sequence as the tibia's",
        "#   (flexion, medial rotation +, medial tilt +; knee_drake.model.patellofemoral.patella_coordinates);",
        "#   patella_* = patella_r origin from its MRI position (patellofemoral.yaml placement_in_femur_mm),",
        "#   femur axes, mm. nan = that condition's patella poses are tracking failures (any |rotation| or",
        f"#   |tilt| > {PATELLA_PLAUSIBLE_DEG:g} deg in any frame: {', '.join(unusable) or 'none'}).",
    ]
    with open(args.out, "w", newline="") as f:
        f.write("\n".join(header) + "\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(COLUMNS)
        w.writerows(rows)
    print(f"wrote {args.out} ({len(rows)} frames)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
