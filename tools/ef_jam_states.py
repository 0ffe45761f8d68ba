"""OpenSim-JAM's elastic-foundation contact, our own implementation, at JAM's own states, beside JAM's
ForceReporter and beside our hydroelastic contact (docs/jam_audit.md item 8; docs/contact_law.md).

    python tools/ef_jam_states.py [--csv FILE] [--table FILE] [--no-hydro] [--no-variable]

For each audited JAM sample (passive flexion at 0/30/45/60/75/90° of knee_flex_r; the anterior
laxity drawers, healthy and ACL-deficient, at 2.0/2.5/3.0 s) the casting meshes (tibial, patellar
cartilage) are put at JAM's knee_r / pf_r pose in femur_distal_r and evaluated with
knee_drake.model.ef_contact:
  ef      lenhart2015.osim's law as the file sets it (E 10 MPa, nu 0.45, 3 mm on each mesh, uniform,
          lumped, linear, proximity 0-20 mm) on the file's own STL meshes;
  ef_var  the same with use_variable_thickness (layer = cartilage to bone along -n, 1-10 mm): what
          the file does NOT set, a sensitivity;
  ef_ours the same law on OUR collision surfaces (femur_cartilage_coarse.obj, the condylar crop the
          cartilage knee ships; tibia_cartilage.obj = the STL);
  hydro   our hydroelastic contact (the drawer_jam_release knee, ComputeContactSurfacesWithFallback
          at the same pose; per tibial geometry medial / lateral);
  jam     JAM's ForceReporter tf_contact / pf_contact (casting.total: force, area, max pressure).
Prints markdown tables; ``--csv`` writes the per-sample numbers; ``--table`` writes the small
committed check table (tests/data/jam_ef_states.csv). Needs the mirror of clnsmith/opensim-jam
(knee_drake.data.jam_release) and /work/shared/data/lenhart2015/geometry (bones, STL); exits 2
without the mirror.
"""

from __future__ import annotations

import argparse
import csv
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.data import jam_release as jr  # noqa: E402
from knee_drake.errors import KneeDrakeError  # noqa: E402
from knee_drake.model import ef_contact as ec  # noqa: E402
from knee_drake.model.knee_r_coordinates import joint_pose  # noqa: E402

SHARED_GEOMETRY = Path("/work/shared/data/lenhart2015/geometry")
MESHES = REPO / "sdf" / "lenhart2015" / "meshes"
RUNS = {"passive_flexion": (jr.PASSIVE_FLEXION_STATES, jr.PASSIVE_FLEXION_FORCES),
        "drawer_intact": (jr.ANTERIOR_LAXITY_STATES, jr.ANTERIOR_LAXITY_FORCES),
        "drawer_acld": (jr.ANTERIOR_LAXITY_ACLD_STATES, jr.ANTERIOR_LAXITY_ACLD_FORCES)}
KNEE_R = ("knee_flex_r", "knee_add_r", "knee_rot_r", "knee_tx_r", "knee_ty_r", "knee_tz_r")
PF_R = ("pf_flex_r", "pf_rot_r", "pf_tilt_r", "pf_tx_r", "pf_ty_r", "pf_tz_r")
#: the rows of the committed check table (run, time s)
TABLE_ROWS = (("passive_flexion", 0.5), ("passive_flexion", 2.5), ("drawer_intact", 2.0), ("drawer_intact", 3.0),
              ("drawer_acld", 0.0), ("drawer_acld", 2.0), ("drawer_acld", 2.5), ("drawer_acld", 3.0))


def file_meshes() -> dict:
    """The .osim's meshes: the shared STL files when present, else the committed copies (sdf/)."""
    g = SHARED_GEOMETRY
    fem = g / "lenhart2015-R-femur-cartilage.stl"
    return {"femur": ec.read_mesh(fem if fem.exists() else MESHES / "lenhart2015-R-femur-cartilage.stl"),
            "tibia": ec.read_mesh(g / "lenhart2015-R-tibia-cartilage.stl" if g.exists() else MESHES / "tibia_cartilage.obj"),
            "patella": ec.read_mesh(g / "lenhart2015-R-patella-cartilage.stl" if g.exists() else MESHES / "patella_cartilage.obj")}


def samples(runs=RUNS, angles=(0, 30, 45, 60, 75, 90), times=(0.0, 2.0, 2.5, 3.0)):
    """[(run, t s, JAM coordinates {name: rad or m}, its ForceReporter table)] of the audited samples."""
    from knee_drake.experiments import jam_audit as ja
    sys.path.insert(0, str(REPO / "tools"))
    from jam_state_audit import time_at_flexion

    out = []
    for run, (sp, fp) in runs.items():
        st, fo = jr.read_sto(sp), jr.read_sto(fp)
        ts = [time_at_flexion(st, a) for a in angles] if run == "passive_flexion" else list(times)
        out.extend((run, float(t), ja.jam_coordinates_at(st, t), fo) for t in ts)
    return out


def jam_contact(forces, t: float, label: str) -> dict:
    col = lambda k: float(np.interp(t, forces.time, forces[f"{label}_contact.casting.total.{k}"]))  # noqa: E731
    return {"force_C": np.array([col(f"contact_force_{a}") for a in "xyz"]), "area_m2": col("contact_area"),
            "max_pressure_Pa": col("max_pressure"), "max_depth_m": col("max_proximity")}


def hydro_model():
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.experiments import jam_audit as ja

    sc = load_and_validate(REPO / "scenarios" / "drawer_jam_release.yaml", [])
    return ja.build_audit_model(sc.knee, sc.plant_config, None, muscle_activation=None)


def hydro_at(model, coordinates: dict) -> dict:
    """Our hydroelastic TF / PF contact at JAM's pose, per tibial geometry: {"tf": {"total", "medial",
    "lateral"}, "pf": {"total"}}, each {"force_C" (3,) N on the tibia / patella in its own frame,
    "area_m2", "max_pressure_Pa"}."""
    from pydrake.geometry import HydroelasticContactRepresentation

    from knee_drake.experiments import jam_audit as ja

    ja.set_jam_pose(model, coordinates)
    plant, pc = model.plant, model.plant_context
    qo = plant.get_geometry_query_input_port().Eval(pc)
    ins = qo.inspector()
    surfaces, pairs = qo.ComputeContactSurfacesWithFallback(HydroelasticContactRepresentation.kTriangle)
    if pairs:
        raise KneeDrakeError(f"ef_jam_states: {len(pairs)} point-contact pairs at a JAM state (not counted)")
    bodies = {"tibia": model.knee.tibia, "patella": model.knee.patella}
    R_BW = {n: b.EvalPoseInWorld(pc).rotation().matrix().T for n, b in bodies.items()}
    out = {"tf": {}, "pf": {}}
    for s in surfaces:
        mesh, fld = s.tri_mesh_W(), s.tri_e_MN()
        vals = np.array([fld.EvaluateAtVertex(v) for v in range(mesh.num_vertices())])
        tri = np.array([[t.vertex(0), t.vertex(1), t.vertex(2)] for t in mesh.triangles()], int).reshape(-1, 3)
        nrm = np.array([mesh.face_normal(i) for i in range(mesh.num_triangles())]).reshape(-1, 3)
        a = np.array([mesh.area(i) for i in range(mesh.num_triangles())])
        p = vals[tri].mean(axis=1)
        fW = ((p * a)[:, None] * nrm).sum(axis=0)
        for sign, gid in ((1.0, s.id_M()), (-1.0, s.id_N())):
            body = plant.GetBodyFromFrameId(ins.GetFrameId(gid))
            name = next((n for n, b in bodies.items() if b.index() == body.index()), None)
            if name is None:
                continue
            gname = ins.GetName(gid)
            label = "tf" if name == "tibia" else "pf"
            part = "medial" if "medial" in gname else "lateral" if "lateral" in gname else "total"
            for key in {part, "total"}:
                e = out[label].setdefault(key, {"force_C": np.zeros(3), "area_m2": 0.0, "max_pressure_Pa": 0.0})
                e["force_C"] += sign * (R_BW[name] @ fW)
                e["area_m2"] += float(a[p > 0].sum())
                e["max_pressure_Pa"] = max(e["max_pressure_Pa"], float(vals.max()))
    return out


def fmt(e: dict | None, parts=True) -> str:
    if e is None:
        return "—"
    return f"{np.linalg.norm(e['force_C']):.1f} N, {1e-6 * e['max_pressure_Pa']:.2f} MPa, {1e6 * e['area_m2']:.0f} mm²"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--csv")
    ap.add_argument("--table")
    ap.add_argument("--no-hydro", action="store_true")
    ap.add_argument("--no-variable", action="store_true")
    args = ap.parse_args(argv)
    if jr.mirror() is None:
        print("ef_jam_states: no mirror of clnsmith/opensim-jam at fb77705 ($KNEE_DRAKE_JAM_MIRROR)", file=sys.stderr)
        return 2
    t0 = time.process_time()
    m = file_meshes()
    ours = {"femur": ec.read_mesh(MESHES / "femur_cartilage_coarse.obj"), "tibia": ec.read_mesh(MESHES / "tibia_cartilage.obj"),
            "patella": ec.read_mesh(MESHES / "patella_cartilage.obj")}
    var = None
    if not args.no_variable:
        g = SHARED_GEOMETRY
        bones = {k: ec.read_mesh(g / f"lenhart2015-R-{k}-bone.stl") for k in ("femur", "tibia", "patella")}
        h = {k: ec.layer_thickness(m[k], bones[k], 1e-3, 1e-2, 3e-3) for k in ("femur", "tibia", "patella")}
        for k, v in h.items():
            print(f"variable thickness {k}: median {1e3 * np.median(v):.2f} mm, 10/90 % {1e3 * np.percentile(v, 10):.2f} / "
                  f"{1e3 * np.percentile(v, 90):.2f} mm", flush=True)
        var = {k: ec.EFSettings(h_cast_faces=h[k], h_target_faces=h["femur"]) for k in ("tibia", "patella")}
    model = None if args.no_hydro else hydro_model()
    rows, table = [], []
    groups = {"tibia": ec.medial_lateral(m["tibia"]), "patella": {}}
    groups_ours = {"tibia": ec.medial_lateral(ours["tibia"]), "patella": {}}
    print("\n| run | t (s) | flex (°) | contact | JAM | EF (.osim) | EF / JAM | EF medial / lateral | EF variable h | "
          "EF on our surfaces | hydroelastic | hydro medial / lateral |\n|---|---|---|---|---|---|---|---|---|---|---|---|")
    for run, t, q, fo in samples():
        hyd = None if model is None else hydro_at(model, q)
        for label, cast, joint in (("tf", "tibia", "knee_r"), ("pf", "patella", "pf_r")):
            R, p = joint_pose(joint, q)
            e = ec.evaluate(m[cast], m["femur"], R, p, groups=groups[cast])
            eo = ec.evaluate(ours[cast], ours["femur"], R, p, groups=groups_ours[cast])
            ev = None if var is None else ec.evaluate(m[cast], m["femur"], R, p, var[cast], groups=groups[cast])
            j = jam_contact(fo, t, label)
            ratio = np.linalg.norm(e["total"]["force_C"]) / max(np.linalg.norm(j["force_C"]), 1e-9)
            h = None if hyd is None else hyd[label]
            ml = lambda r: (f"{np.linalg.norm(r['medial']['force_C']):.0f} / {np.linalg.norm(r['lateral']['force_C']):.0f} N; "  # noqa: E731
                            f"{1e-6 * r['medial']['max_pressure_Pa']:.1f} / {1e-6 * r['lateral']['max_pressure_Pa']:.1f} MPa"
                            if "medial" in r else "")
            print(f"| {run} | {t:.3f} | {np.degrees(q['knee_flex_r']):.1f} | {label} | {fmt(j)} | {fmt(e['total'])} | {ratio:.4f} | "
                  f"{ml(e)} | {fmt(None if ev is None else ev['total'])} | {fmt(eo['total'])} | "
                  f"{fmt(None if h is None else h.get('total'))} | {ml(h) if h else ''} |", flush=True)
            row = {"run": run, "t_s": t, "contact": label, "jam_force_N": np.linalg.norm(j["force_C"]),
                   "jam_area_mm2": 1e6 * j["area_m2"], "jam_max_pressure_MPa": 1e-6 * j["max_pressure_Pa"],
                   "jam_max_proximity_mm": 1e3 * j["max_depth_m"], "ef_force_N": np.linalg.norm(e["total"]["force_C"]),
                   "ef_area_mm2": 1e6 * e["total"]["area_m2"], "ef_max_pressure_MPa": 1e-6 * e["total"]["max_pressure_Pa"],
                   "ef_max_proximity_mm": 1e3 * e["total"]["max_depth_m"], "ef_over_jam": ratio,
                   "ef_ours_force_N": np.linalg.norm(eo["total"]["force_C"])}
            if ev is not None:
                row["ef_var_force_N"] = np.linalg.norm(ev["total"]["force_C"])
            for part in ("medial", "lateral"):
                if part in e:
                    row[f"ef_{part}_N"] = np.linalg.norm(e[part]["force_C"])
                    row[f"ef_{part}_max_pressure_MPa"] = 1e-6 * e[part]["max_pressure_Pa"]
                    row[f"ef_ours_{part}_N"] = np.linalg.norm(eo[part]["force_C"])
                if h and part in h:
                    row[f"hydro_{part}_N"] = np.linalg.norm(h[part]["force_C"])
                    row[f"hydro_{part}_max_pressure_MPa"] = 1e-6 * h[part]["max_pressure_Pa"]
            if h and "total" in h:
                row["hydro_force_N"] = np.linalg.norm(h["total"]["force_C"])
                row["hydro_area_mm2"] = 1e6 * h["total"]["area_m2"]
            rows.append(row)
            if any(run == r and abs(t - tt) < 1e-6 for r, tt in TABLE_ROWS):
                table.append({"run": run, "t_s": t, "contact": label,
                              **{f"{n}_{'m' if n.split('_')[1] in ('tx', 'ty', 'tz') else 'rad'}": q[n]
                                 for n in KNEE_R + PF_R},
                              **{f"jam_force_{a}_N": v for a, v in zip("xyz", j["force_C"])},
                              "jam_area_mm2": 1e6 * j["area_m2"], "jam_max_proximity_mm": 1e3 * j["max_depth_m"]})
    print(f"\nCPU {time.process_time() - t0:.1f} s", flush=True)
    if args.csv:
        keys = sorted({k for r in rows for k in r}, key=lambda k: list(rows[0]).index(k) if k in rows[0] else 99)
        with open(args.csv, "w", newline="") as f:
            w = csv.DictWriter(f, keys)
            w.writeheader()
            w.writerows(rows)
    if args.table:
        write_table(args.table, table)
    return 0


def write_table(path, table) -> None:
    head = ("# JAM states for the elastic-foundation check (tests/test_ef_contact.py), written by tools/ef_jam_states.py.\n"
            f"# Source: {jr.REPOSITORY} commit {jr.COMMIT}: the states (knee_r / pf_r coordinate values, rad or m)\n"
            "# and ForceReporter tf_contact / pf_contact casting.total contact_force (N, in the casting body: tibia_proximal_r /\n"
            "# patella_r), contact_area (mm^2) and max_proximity (mm), linear between samples at t_s, from\n"
            "# opensim-jam-release/examples/passive_flexion/results/forsim/passive_flexion_{states,ForceReporter_forces}.sto and\n"
            "# opensim-jam-release/examples/anterior_laxity/results/forsim{,_acld}/anterior_laxity{,_acld}_{states,ForceReporter_forces}.sto.\n"
            "# Apache-2.0 (OpenSim-JAM). A few extracted values, not the files.\n")
    keys = list(table[0])
    with open(path, "w", newline="") as f:
        f.write(head)
        w = csv.DictWriter(f, keys)
        w.writeheader()
        for r in table:
            w.writerow({k: (f"{v:.10g}" if isinstance(v, float) else v) for k, v in r.items()})


if __name__ == "__main__":
    sys.exit(main())
