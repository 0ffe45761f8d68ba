#!/usr/bin/env python
"""Crop the rigid femoral contact meshes to the patches that can touch the tibial cartilage over a
traced motion (issue #18 item 3: "articular meshes cropped to the surfaces that can touch").

    python tools/crop_contact_meshes.py trace --states RUN_states.npz --scenario scenarios/passive_flexion_mesh.yaml \
        --source "benchmarks/contact_speed.py run mesh_fine_1ms (2026-12-20)"
    python tools/crop_contact_meshes.py crop [--margin-mm 3]

``trace`` turns the plant states of a passive-flexion run (``benchmarks/contact_speed.py`` writes
them, one per logged sample) into the tibia's pose in the femur frame per sample and writes
``sdf/lenhart2015/meshes/traced_tibia_poses.csv`` (header: the run it came from). ``crop`` keeps
every femoral triangle with a vertex within ``--margin-mm`` of a boundary vertex of a tibial
cartilage tet mesh at any traced pose, writes ``femur_articular_cropped[_coarse].obj`` and the
manifest ``cropped_meshes.yaml`` (faces before / after, margin, poses, what the SDF names).

Only the rigid femoral surface is cropped. The compliant tibial meshes are not: Drake's pressure
field there is E_h * (distance to the mesh boundary) / H, so removing tetrahedra would make new
boundary and change the pressure (the contact law); removing rigid triangles that never come
within the margin changes nothing while the motion stays in the traced range (a pose outside it
can lose contact: the cropped meshes are for the traced passive flexion only).
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
MESHES = REPO / "sdf" / "lenhart2015" / "meshes"
POSES_CSV = MESHES / "traced_tibia_poses.csv"
#: femur mesh -> cropped file, per resolution of tools/make_articular_meshes.py
CROP = {"medium": ("femur_articular.obj", "femur_articular_cropped.obj"),
        "coarse": ("femur_articular_coarse.obj", "femur_articular_cropped_coarse.obj")}
TIBIA = ("tibia_cartilage_medial.vtk", "tibia_cartilage_lateral.vtk")


def trace(states_npz: Path, scenario: Path, source: str) -> None:
    """States of a run -> tibia pose in the femur frame (quaternion wxyz, translation m) per sample."""
    from pydrake.systems.framework import DiagramBuilder

    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.build.knee import add_knee

    s = load_and_validate(scenario, ["output.plots=false"])
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = knee.plant.GetMyMutableContextFromRoot(ctx)
    data = np.load(states_npz)
    rows = []
    for t, x in zip(data["times"], data["state"]):
        knee.plant.SetPositionsAndVelocities(pc, x)
        X = knee.X_FT(pc)
        q = X.rotation().ToQuaternion()
        rows.append([t, np.degrees(knee.jcs(pc)[0]), q.w(), q.x(), q.y(), q.z(), *X.translation()])
    header = (f"tibia pose in the femur frame per logged sample of: {source}\n"
              f"scenario {scenario.name}; written by tools/crop_contact_meshes.py trace\n"
              "time_s,flexion_deg,qw,qx,qy,qz,x_m,y_m,z_m")
    np.savetxt(POSES_CSV, np.array(rows), delimiter=",", header=header, fmt="%.9g")
    print(f"{POSES_CSV}: {len(rows)} poses, flexion {rows[0][1]:.1f}..{max(r[1] for r in rows):.1f} deg")


def read_obj(path: Path):
    v, f = [], []
    for line in path.read_text().splitlines():
        p = line.split()
        if p and p[0] == "v":
            v.append([float(t) for t in p[1:4]])
        elif p and p[0] == "f":
            f.append([int(t.split("/")[0]) - 1 for t in p[1:4]])
    return np.array(v), np.array(f)


def write_obj(path: Path, v, f, header: str) -> None:
    used = np.unique(f)
    remap = -np.ones(len(v), int)
    remap[used] = np.arange(len(used))
    lines = [f"# {h}" for h in header.splitlines()]
    lines += [f"v {a:.9g} {b:.9g} {c:.9g}" for a, b, c in v[used]]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in remap[f]]
    path.write_text("\n".join(lines) + "\n")


def tibia_boundary_points() -> np.ndarray:
    from knee_drake.data.meshes import read_vtk_tets

    pts = []
    for name in TIBIA:
        p, tets, _ = read_vtk_tets(MESHES / name)
        faces = np.sort(np.concatenate([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]],
                                        tets[:, [1, 2, 3]]]), axis=1)
        uniq, count = np.unique(faces, axis=0, return_counts=True)
        pts.append(p[np.unique(uniq[count == 1])])
    return np.concatenate(pts)


def crop(margin_mm: float) -> None:
    import yaml
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.math import RotationMatrix
    from scipy.spatial import cKDTree

    poses = np.loadtxt(POSES_CSV, delimiter=",")
    source = POSES_CSV.read_text().splitlines()[0].lstrip("# ")
    tib = tibia_boundary_points()
    manifest = {"generated_by": "tools/crop_contact_meshes.py crop",
                "traced_poses": f"{POSES_CSV.name} ({len(poses)} poses, flexion {poses[:, 1].min():.1f}.."
                                f"{poses[:, 1].max():.1f} deg; {source})",
                "margin_mm": margin_mm,
                "rule": "keep a femoral triangle if one of its vertices lies within margin_mm of a boundary "
                        "vertex of a tibial cartilage tet mesh at one of the traced poses",
                "replace": {}, "meshes": {}}
    for res, (src, dst) in CROP.items():
        v, f = read_obj(MESHES / src)
        tree = cKDTree(v)
        near = np.zeros(len(v), bool)
        for row in poses:
            R = RotationMatrix(Quaternion(row[2:6] / np.linalg.norm(row[2:6]))).matrix()
            p_F = tib @ R.T + row[6:9]
            for idx in tree.query_ball_point(p_F, r=1e-3 * margin_mm):
                near[idx] = True
        keep = near[f].any(axis=1)
        write_obj(MESHES / dst, v, f[keep],
                  f"{src} cropped to the faces within {margin_mm:g} mm of the tibial cartilage over the traced poses\n"
                  f"({POSES_CSV.name}); written by tools/crop_contact_meshes.py; metres, femur_distal_r frame")
        manifest["meshes"][dst] = {"from": src, "faces_before": int(len(f)), "faces_after": int(keep.sum())}
        manifest["replace"][res] = {f"meshes/{src}</uri></mesh></geometry>\n        <drake:proximity_properties>":
                                    f"meshes/{dst}</uri></mesh></geometry>\n        <drake:proximity_properties>"}
        print(res, src, "->", dst, f"{keep.sum()} / {len(f)} faces")
    (MESHES / "cropped_meshes.yaml").write_text("# generated by tools/crop_contact_meshes.py; do not edit by hand\n"
                                                + yaml.safe_dump(manifest, sort_keys=False))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="command", required=True)
    t = sub.add_parser("trace")
    t.add_argument("--states", type=Path, required=True)
    t.add_argument("--scenario", type=Path, default=REPO / "scenarios" / "passive_flexion_mesh.yaml")
    t.add_argument("--source", required=True)
    c = sub.add_parser("crop")
    c.add_argument("--margin-mm", type=float, default=3.0)
    a = ap.parse_args()
    if a.command == "trace":
        trace(a.states, a.scenario, a.source)
    else:
        crop(a.margin_mm)


if __name__ == "__main__":
    main()
