"""Generate the constraint-based (M2) femoral condyles of the Lenhart 2015 knee.

1. reads the isometric fibres chosen by ``tools/isometry_search.py``
   (``sdf/lenhart2015/isometric_fibres.csv``) and builds the 4-link mechanism aACL, aPCL, aMCL, dMCL;
2. solves its passive path 0→90° (1° steps): minimum energy of the other 8 bundles
   (``ligaments.csv``) + gravity (supine), SLSQP subject to the links;
3. maps Table 3.1 contact points onto the plateaus (``contact.yaml``: 0° point = sphere centre
   projected on its plane), traces them in the femur frame and writes profiles, the 1 mm sphere
   chain and closed .obj meshes to ``sdf/lenhart2015/constraint_based/`` plus the path itself
   (``mechanism_path.csv``: JCS angles and reference-point translations vs flexion);
4. writes the derived model ``sdf/lenhart2015/knee_constraint_based.sdf``: knee_spherical.sdf with the
   condyle spheres replaced by the two sphere chains (point contact with the same plateau boxes).

``--condyle-method envelope`` (with ``--reference thesis_4link | mesh_isometric | sancisi2017``)
writes the structural alternative whose condyles are the envelope of the plateau plane along the
traced path (``knee_drake.model.condyles.generate_envelope_condyles``, trimmed where the plateau cuts the
fold) to ``constraint_based[/<reference>]/envelope/`` and ``knee_constraint_based[_<reference>]_envelope.sdf``;
``--reference sancisi2017`` first chooses the isometric fibres along the Sancisi et al. 2017 knee's
motion mapped onto the Lenhart frames (``isometric_fibres_sancisi2017.csv``, ``sdf/sancisi2017/README.md``)
and writes that mechanism's path and Table 3.1 condyles to ``constraint_based/sancisi2017/``.

``--project-reference OUT`` (exploration, writes under OUT only): the ``sancisi2017`` links with
the two free DOF taken as the pose closest to the mapped Sancisi motion (instead of minimum energy),
the bundle + gravity energies along both paths, and the derived model of that path's envelope
condyles in quasi-static passive flexion (a copy of the anatomy folder under OUT).

``--iterate N`` (exploration, writes to --iterate-out only): runs quasi-static passive flexion on the
derived model, re-traces the Table 3.1 points along the *simulated* motion, rewrites the sphere
chains and repeats N times, printing how far the motion moved per iteration.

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

from knee_drake.model import mechanism as mech  # noqa: E402
from knee_drake.model.condyles import generate_condyles, table_3_1_contact_points  # noqa: E402
from knee_drake.model.constraint_model import write_constraint_sdf  # noqa: E402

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
    ap.add_argument("--iterate", type=int, default=0)
    ap.add_argument("--mesh-reference", default="", help="run folder of scenarios/passive_flexion_mesh.yaml")
    ap.add_argument("--skip-main", action="store_true", help="only the --mesh-reference alternative")
    ap.add_argument("--iterate-out", default="/tmp/constraint_iterate")
    ap.add_argument("--reference", default="", help="only this variant: thesis_4link | mesh_isometric | sancisi2017")
    ap.add_argument("--condyle-method", default="table_3_1", help="table_3_1 (the thesis's) | envelope")
    ap.add_argument("--project-reference", default="", help="exploration output folder (see the docstring)")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "tools"))
    if a.project_reference:
        return project_reference(Path(a.project_reference), a.fmax)
    if a.reference:
        return variant(a.reference, a.condyle_method, a.fmax)
    if a.skip_main and a.mesh_reference:
        return mesh_reference(a.mesh_reference, a.fmax)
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
    sdf = write_constraint_sdf({k: c.sphere_centres_m for k, c in geo.compartments.items()}, geo.sphere_radius_m,
                               ROOT / "sdf/lenhart2015/knee_constraint_based.sdf",
                               note="mechanism: " + ", ".join(path.names) + " (rigid links) + minimum energy;")
    files.append(sdf)
    for f in files:
        print("wrote", f)
    if a.iterate:
        iterate(cp, a.iterate, Path(a.iterate_out))
    if a.mesh_reference:
        mesh_reference(a.mesh_reference, a.fmax)
    return path, geo


def mesh_reference(run_dir, fmax=90.0):
    """Structural alternative ``mesh_isometric``: choose the isometric fibres along the *mesh-contact*
    knee's quasi-static passive flexion (real femoral subchondral surface + cartilage vs tibial
    cartilage, hydroelastic; a run folder of scenarios/passive_flexion_mesh.yaml) instead of the
    spherical (circular) path, with the same candidate set and criterion as tools/isometry_search.py;
    then the thesis's 4-link mechanism with these fibres, traced as before."""
    import isometry_search as iso

    from knee_drake.model import constraint_model as cm
    from knee_drake.data.anatomy import load_anatomy
    from knee_drake.experiments.common import analysis_on_flexion_grid
    from knee_drake.model.ligament_resolve import resolve_ligaments
    from knee_drake.app.scenarios import LigamentsConfig

    rows = list(csv.DictReader(open(Path(run_dir) / "timeseries.csv")))
    table = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    table = {k: v[table["time_s"] >= 0] for k, v in table.items()}
    mask = np.zeros(len(table["flexion_deg"]), bool)
    mask[: int(np.argmax(table["flexion_deg"])) + 1] = True
    grid = analysis_on_flexion_grid(table, mask, step_deg=2.0, max_deg=fmax)
    ref_path = cm.path_from_motion(grid, resolve_ligaments(load_anatomy("lenhart2015"), LigamentsConfig()).bundles)
    chosen = iso.search(ROOT / "sdf/lenhart2015/ligament_fibres.csv", ref_path, fmax=fmax)
    out = ROOT / "sdf/lenhart2015" / cm.ISOMETRIC_CSV["mesh_isometric"]
    iso.write_csv(chosen, out, "mesh-contact knee quasi-static passive flexion (scenarios/passive_flexion_mesh.yaml), 0-90 deg")
    print("wrote", out)
    for b, c in chosen.items():
        print(f"  {b}: range {c['rel_range']:.4f} ({c['rel_min']:.3f}..{c['rel_max']:.3f}) {c['source']}")
    mech_ = cm.build_mechanism("mesh_isometric", "", "lenhart2015", fmax)
    path = cm.solve(mech_, fmax, 1.0)
    geo = cm.trace(mech_, path)
    folder = ROOT / "sdf/lenhart2015" / cm.OUT_DIR["mesh_isometric"]
    files = geo.write(folder)
    write_path_csv(path, cm.reference_point_m(), folder / "mechanism_path.csv", mech_.links)
    files.append(write_constraint_sdf({k: c.sphere_centres_m for k, c in geo.compartments.items()},
                                      geo.sphere_radius_m, ROOT / "sdf/lenhart2015" / cm.SDF_NAME["mesh_isometric"],
                                      note="mechanism: isometric fibres chosen along the mesh-contact knee's path;"))
    A = path.angles_deg()
    T = path.translations_mm(cm.reference_point_m())
    for i in range(0, len(A), 10):
        print(f"{A[i,0]:5.0f} add {A[i,1]:6.2f} IR {A[i,2]:6.2f} ref ant {T[i,0]:6.1f} prox {T[i,1]:5.1f} med {T[i,2]:5.1f}")
    for f in files:
        print("wrote", f)


def sancisi_isometric_fibres(fmax=90.0, step=2.0):
    """Isometric fibres of the ``sancisi2017`` mechanism: tools/isometry_search.py's candidates and
    criterion along the Sancisi 2017 knee's passive motion mapped onto the Lenhart frames."""
    import isometry_search as iso

    from knee_drake.model import constraint_model as cm

    ref = cm.sancisi2017_reference_path(np.arange(0.0, fmax + 1e-9, step))
    chosen = iso.search(ROOT / "sdf/lenhart2015/ligament_fibres.csv", ref, fmax=fmax)
    out = ROOT / "sdf/lenhart2015" / cm.ISOMETRIC_CSV["sancisi2017"]
    iso.write_csv(chosen, out, f"Sancisi et al. 2017 knee passive motion mapped onto the Lenhart frames "
                               f"(scale {ref.scale:.4f}), 0-{fmax:g} deg")
    print("wrote", out)
    for b, c in chosen.items():
        print(f"  {b}: range {c['rel_range']:.4f} ({c['rel_min']:.3f}..{c['rel_max']:.3f}) {c['source']}")
    return out


def variant(reference, condyle_method, fmax=90.0):
    """One structural variant: mechanism ``reference`` solved 0-fmax, condyles by ``condyle_method``,
    written with its derived model (see the module docstring)."""
    from knee_drake.model import constraint_model as cm

    if reference == "sancisi2017" and condyle_method == "table_3_1":
        sancisi_isometric_fibres(fmax)
    mech_ = cm.build_mechanism(reference, "", "lenhart2015", fmax)
    path = cm.solve(mech_, fmax, 1.0)
    geo = cm.trace(mech_, path, condyle_method)
    folder = ROOT / "sdf/lenhart2015" / cm.out_dir(reference, condyle_method)
    files = geo.write(folder)
    if condyle_method == "table_3_1":
        write_path_csv(path, cm.reference_point_m(), folder / "mechanism_path.csv", mech_.links)
        files.append(folder / "mechanism_path.csv")
    files.append(write_constraint_sdf({k: c.sphere_centres_m for k, c in geo.compartments.items()},
                                      geo.sphere_radius_m, ROOT / "sdf/lenhart2015" / cm.sdf_name(reference, condyle_method),
                                      note=f"mechanism: {reference} ({', '.join(path.names)} rigid links + minimum energy); "
                                           f"condyles: {condyle_method};"))
    A = path.angles_deg()
    T = path.translations_mm(cm.reference_point_m())
    for i in range(0, len(A), 10):
        print(f"{A[i,0]:5.0f} add {A[i,1]:6.2f} IR {A[i,2]:6.2f} ref ant {T[i,0]:6.1f} prox {T[i,1]:5.1f} med {T[i,2]:5.1f}")
    if "trimmed" in geo.meta:
        print("trimmed:", geo.meta["trimmed"])
    for f in files:
        print("wrote", f)
    return path, geo


def project_reference(out_dir: Path, fmax=90.0, step=2.0):
    """Exploration ``--project-reference`` (module docstring): does the 4-link manifold allow the
    reference's internal rotation, what does the minimum energy prefer, and does a derived model
    whose condyles are conjugate to an internally rotating path rotate internally?"""
    import shutil

    from knee_drake.model import constraint_model as cm
    from knee_drake.experiments import passive_flexion
    from knee_drake.experiments.common import analysis_on_flexion_grid
    from knee_drake.app.scenarios import load_and_validate

    grid = np.arange(0.0, fmax + 1e-9, step)
    ref = cm.sancisi2017_reference_path(grid)
    m = cm.build_mechanism("sancisi2017", "", "lenhart2015", fmax)

    def distance(q):  # squared distance to the reference pose at this flexion (20 mm ~ 1 rad)
        d = q - ref.q[int(np.argmin(np.abs(np.radians(grid) - q[0])))]
        return float(d[1] ** 2 + d[2] ** 2 + np.sum((d[3:] * 50.0) ** 2))

    proj = mech.solve_path(m.constraints, grid, energy=distance)
    mine = cm.solve(m, fmax, step)
    bundles = mech.bundles_from_csv(ROOT / "sdf/lenhart2015/ligaments.csv", exclude=m.names)
    grav = mech.GravityEnergy()
    for f in (20.0, 40.0, 60.0, 90.0):
        i = int(np.argmin(np.abs(grid - f)))
        line = [f"{f:4.0f} deg: IR reference {ref.angles_deg()[i, 2]:5.1f}"]
        for name, path in (("closest on the links", proj), ("minimum energy", mine)):
            R, t = mech.pose(path.q[i])
            e = {b.name: b.energy(float(np.linalg.norm(R @ b.p_tibia_m + t - b.p_femur_m))) for b in bundles}
            big = ", ".join(f"{k} {v:.3f}" for k, v in sorted(e.items(), key=lambda kv: -kv[1])[:2])
            line.append(f"{name}: IR {path.angles_deg()[i, 2]:5.1f}, add {path.angles_deg()[i, 1]:5.1f}, "
                        f"bundles {sum(e.values()):.3f} J ({big}), gravity {grav(path.q[i]):.3f} J")
        print(" | ".join(line))
    geo = cm.trace(m, proj, "envelope")
    print("envelope trimmed:", {k: v["removed"] for k, v in geo.meta["trimmed"].items()})
    out_dir.mkdir(parents=True, exist_ok=True)
    anat = out_dir / "lenhart2015_projected"
    if anat.exists():
        shutil.rmtree(anat)
    shutil.copytree(ROOT / "sdf/lenhart2015", anat, ignore=shutil.ignore_patterns("*.vtk"))
    write_constraint_sdf({k: c.sphere_centres_m for k, c in geo.compartments.items()}, geo.sphere_radius_m,
                         anat / cm.sdf_name("sancisi2017", "envelope"), note="exploration: projected reference;")
    import knee_drake.data.anatomy as anatomy_mod
    import knee_drake.app.scenarios as sc_mod

    anatomy_mod.SDF_ROOT = out_dir
    sc_mod.SDF_DIR = out_dir
    sc = load_and_validate(ROOT / "scenarios/passive_flexion_constraint.yaml",
                           ["knee.anatomy=lenhart2015_projected", "knee.constraint_reference=sancisi2017",
                            "knee.condyle_method=envelope", "output.plots=false"])
    res = passive_flexion.run(sc)
    g = analysis_on_flexion_grid(res.timeseries, passive_flexion.analysis_window(res.timeseries, "quasi_static"),
                                 step_deg=1.0, max_deg=fmax)
    for i in range(0, len(g["flexion_deg"]), 10):
        print(f"derived {g['flexion_deg'][i]:4.0f} deg: IR {g['internal_rotation_deg'][i]:5.1f} "
              f"(its trace {np.interp(g['flexion_deg'][i], grid, proj.angles_deg()[:, 2]):5.1f}), "
              f"add {g['adduction_deg'][i]:5.1f}, contact {g['contact_medial_N'][i]:4.0f} / {g['contact_lateral_N'][i]:4.0f} N")
    return proj, g


def iterate(cp, n, out_dir: Path):
    """Re-trace along the derived model's simulated motion (see module docstring)."""
    import shutil

    from knee_drake.data.anatomy import load_anatomy
    from knee_drake.experiments import passive_flexion
    from knee_drake.experiments.common import analysis_on_flexion_grid
    from knee_drake.model.constraint_model import reconstruct_poses
    from knee_drake.model.ligament_resolve import resolve_ligaments
    from knee_drake.app.scenarios import load_and_validate

    out_dir.mkdir(parents=True, exist_ok=True)
    anat = out_dir / "lenhart2015_iter"
    if anat.exists():
        shutil.rmtree(anat)
    shutil.copytree(ROOT / "sdf/lenhart2015", anat, ignore=shutil.ignore_patterns("*.vtk"))
    import knee_drake.data.anatomy as anatomy_mod

    anatomy_mod.SDF_ROOT = out_dir  # load the copy
    import knee_drake.app.scenarios as sc_mod

    sc_mod.SDF_DIR = out_dir
    prev = None
    for it in range(n + 1):
        sc = load_and_validate(ROOT / "scenarios/passive_flexion_constraint.yaml",
                               # the documented iteration (constraint_based/README.md) was measured
                               # with the Lenhart link bundles
                               ["knee.anatomy=lenhart2015_iter", "output.plots=false",
                                "knee.constraint_bundles=lenhart"])
        res = passive_flexion.run(sc)
        g = analysis_on_flexion_grid(res.timeseries, passive_flexion.analysis_window(res.timeseries, "quasi_static"),
                                     step_deg=1.0, max_deg=90.0)
        cur = np.column_stack([g["internal_rotation_deg"], g["adduction_deg"], g["ref_anterior_mm"],
                               g["ref_proximal_mm"], g["ref_medial_mm"]])
        msg = (f"iteration {it}: IR {g['internal_rotation_deg'][0]:.2f} -> {g['internal_rotation_deg'][-1]:.2f} deg, "
               f"peak |IR| {np.max(np.abs(g['internal_rotation_deg'])):.2f}, max contact "
               f"{np.max(g['contact_medial_N'] + g['contact_lateral_N']):.0f} N")
        if prev is not None:
            m = min(len(prev), len(cur))
            msg += f"; change vs previous (max |d| IR, add deg; ant, prox, med mm): {np.round(np.max(np.abs(cur[:m] - prev[:m]), axis=0), 2)}"
        print(msg, flush=True)
        prev = cur
        if it == n:
            break
        poses = reconstruct_poses(g, resolve_ligaments(load_anatomy("lenhart2015_iter"), sc.knee.ligaments, sc.knee).bundles)
        from knee_drake.model.kinematics import jcs_angles

        q = np.array([[*jcs_angles(R), *t] for R, t in poses])
        p = mech.Path(g["flexion_deg"], q, np.zeros((len(q), 1)), ["simulated"], np.zeros(len(q)), np.zeros(len(q)),
                      "derived-model motion")
        geo = generate_condyles(p, cp)
        write_constraint_sdf({k: c.sphere_centres_m for k, c in geo.compartments.items()}, geo.sphere_radius_m,
                             anat / "knee_constraint_based.sdf", note=f"iteration {it + 1}")


if __name__ == "__main__":
    main()
