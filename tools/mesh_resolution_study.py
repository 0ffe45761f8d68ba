#!/usr/bin/env python
"""Static compressive load on the `mesh` knee (hydroelastic contact) at coarse/medium/fine mesh
resolution; writes docs/mesh_resolution.md.

Set-up (same as tests/test_mesh_knee.py): femur welded to the world at identity (world = femur
frame), no gravity, the tibia on ONE PrismaticJoint along femur +y (superior) with an actuator
pushing it up with a constant force (default 300 N) and joint damping (quasi-static settling).
Start 0.5 mm below the 0 deg reference pose (the femoral layer just touches at q = 0), simulate
0.4 s with discrete SAP at 1 ms, read the hydroelastic contact results per compartment.

Run: python tools/mesh_resolution_study.py [--load 300] [--no-write]
"""
from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
SDF_DIR = REPO / "sdf" / "lenhart2015"
MESH_DIR = SDF_DIR / "meshes"

PLANT_CONFIG = dict(time_step=1e-3, contact_model="hydroelastic_with_fallback",
                    discrete_contact_approximation="sap", adjacent_bodies_collision_filters=False)


def sdf_for_resolution(resolution: str) -> str:
    """knee_mesh.sdf text for one resolution (absolute mesh URIs), from the committed manifest."""
    import yaml
    sys.path.insert(0, str(REPO / "tools"))
    from make_articular_meshes import sdf_text
    manifest = yaml.safe_load((MESH_DIR / "articular_meshes.yaml").read_text())
    return sdf_text(manifest, resolution, mesh_dir=MESH_DIR.as_uri())


def static_load(sdf: str | Path, load_N: float = 300.0, duration_s: float = 0.4,
                q0_m: float = -0.5e-3, damping_Ns_per_m: float = 5000.0) -> dict:
    """Press the tibia up against the femur with `load_N`; return the settled state.

    `sdf` is a path to an SDF file or SDF text."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import (AddMultibodyPlant, MultibodyPlantConfig)
    from pydrake.multibody.tree import PrismaticJoint
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    t_start = time.perf_counter()
    builder = DiagramBuilder()
    plant, scene_graph = AddMultibodyPlant(MultibodyPlantConfig(**PLANT_CONFIG), builder)
    parser = Parser(plant)
    if isinstance(sdf, Path) or (isinstance(sdf, str) and not sdf.lstrip().startswith("<")):
        parser.AddModels(str(sdf))
    else:
        with tempfile.TemporaryDirectory() as d:
            p = Path(d) / "knee_mesh.sdf"
            p.write_text(sdf)
            parser.AddModels(str(p))
    femur = plant.GetBodyByName("femur")
    tibia = plant.GetBodyByName("tibia")
    plant.WeldFrames(plant.world_frame(), femur.body_frame(), RigidTransform())
    joint = plant.AddJoint(PrismaticJoint("knee_superior", femur.body_frame(), tibia.body_frame(),
                                          [0.0, 1.0, 0.0], damping=damping_Ns_per_m))
    act = plant.AddJointActuator("push", joint)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    plant.Finalize()
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pctx = plant.GetMyMutableContextFromRoot(ctx)
    u = np.zeros(plant.num_actuated_dofs())
    u[act.input_start()] = load_N
    plant.get_actuation_input_port().FixValue(pctx, u)
    joint.set_translation(pctx, q0_m)
    t_build = time.perf_counter() - t_start
    sim = Simulator(diagram, ctx)
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(duration_s)
    t_sim = time.perf_counter() - t0

    q = joint.get_translation(pctx)
    v = joint.get_translation_rate(pctx)
    res = plant.get_contact_results_output_port().Eval(pctx)
    insp = scene_graph.model_inspector()
    tib_geoms = {g: insp.GetName(g) for g in plant.GetCollisionGeometriesForBody(tibia)}
    comp = {}
    for i in range(res.num_hydroelastic_contacts()):
        info = res.hydroelastic_contact_info(i)
        s = info.contact_surface()
        if s.id_M() in tib_geoms:
            name, sign = tib_geoms[s.id_M()], 1.0
        elif s.id_N() in tib_geoms:
            name, sign = tib_geoms[s.id_N()], -1.0
        else:
            continue
        F = info.F_Ac_W()
        # F_Ac_W acts on the body of geometry M at the surface centroid C.
        f = sign * F.translational()
        tau = sign * F.rotational()
        C = s.centroid()
        cop = C + np.cross(f, tau) / max(f @ f, 1e-30)  # point of the line of action nearest C
        key = "medial" if "medial" in name else "lateral"
        comp[key] = dict(force_N=f.tolist(), force_y_N=float(f[1]), area_mm2=float(s.total_area() * 1e6),
                         cop_tibia_mm=((cop - np.array([0.0, q, 0.0])) * 1e3).tolist(),
                         faces=int(s.num_faces()))
    for key in ("medial", "lateral"):
        comp.setdefault(key, dict(force_N=[0.0, 0.0, 0.0], force_y_N=0.0, area_mm2=0.0,
                                  cop_tibia_mm=[np.nan] * 3, faces=0))
    total_y = comp["medial"]["force_y_N"] + comp["lateral"]["force_y_N"]
    # Drake reports the contact force on the tibia; it pushes the tibia down (-y).
    return dict(load_N=load_N, q_mm=q * 1e3, v_mm_s=v * 1e3, contact_force_y_N=-total_y,
                balance_error=abs(-total_y - load_N) / load_N, compartments=comp,
                penetration_mm=q * 1e3, build_s=t_build, sim_s=t_sim, sim_duration_s=duration_s)


def tibia_probe(sdf: str | Path):
    """(plant, scene graph, tibia body, prismatic joint, diagram context): the knee SDF ``sdf`` (a
    path or SDF text) with the femur welded to the world and the tibia on a joint along the femur's
    +y (superior) axis, for geometry-only contact queries at a set translation (m)."""
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.multibody.tree import PrismaticJoint
    from pydrake.systems.framework import DiagramBuilder
    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlant(MultibodyPlantConfig(**PLANT_CONFIG), builder)
    if isinstance(sdf, Path) or not sdf.lstrip().startswith("<"):
        Parser(plant).AddModels(str(sdf))
    else:
        with tempfile.TemporaryDirectory() as d:
            (Path(d) / "k.sdf").write_text(sdf)
            Parser(plant).AddModels(str(Path(d) / "k.sdf"))
    femur, tibia = plant.GetBodyByName("femur"), plant.GetBodyByName("tibia")
    plant.WeldFrames(plant.world_frame(), femur.body_frame(), RigidTransform())
    j = plant.AddJoint(PrismaticJoint("y", femur.body_frame(), tibia.body_frame(), [0, 1, 0]))
    plant.Finalize()
    diagram = builder.Build()
    return plant, sg, tibia, j, diagram.CreateDefaultContext()


def pressure_integral_force(sdf: str | Path, q_m: float) -> dict:
    """Compressive force (N, +: femur pushes tibia down) per compartment from integrating Drake's
    hydroelastic pressure over the contact surfaces (SceneGraph query, no dynamics) with the tibia
    translated q_m superiorly from the 0 deg pose. (The plant's contact-results port of a discrete
    plant reports the SAP *step* impulse / dt instead, which includes dissipation.)"""
    from pydrake.geometry import HydroelasticContactRepresentation
    plant, sg, tibia, j, ctx = tibia_probe(sdf)
    j.set_translation(plant.GetMyMutableContextFromRoot(ctx), q_m)
    qo = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(ctx))
    insp = sg.model_inspector()
    out = {"medial": 0.0, "lateral": 0.0}
    for srf in qo.ComputeContactSurfaces(HydroelasticContactRepresentation.kPolygon):
        mesh, e = srf.poly_mesh_W(), srf.poly_e_MN()
        F = np.zeros(3)
        for f in range(mesh.num_faces()):
            c = mesh.element_centroid(f)
            F += e.EvaluateCartesian(f, c) * mesh.area(f) * mesh.face_normal(f)
        tib_id = srf.id_M() if plant.GetBodyFromFrameId(insp.GetFrameId(srf.id_M())) == tibia \
            else srf.id_N()
        key = "medial" if "medial" in insp.GetName(tib_id) else "lateral"
        out[key] += abs(F[1])  # the normal points from one body into the other; magnitude
    return out


def main():
    import yaml
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--load", type=float, default=300.0)
    ap.add_argument("--no-write", action="store_true")
    a = ap.parse_args()
    manifest = yaml.safe_load((MESH_DIR / "articular_meshes.yaml").read_text())
    K = manifest["material"]["K_foundation_Pa_per_m"]
    rows = []
    for res in ("coarse", "medium", "fine"):
        r = static_load(sdf_for_resolution(res), a.load)
        m = manifest["resolutions"][res]
        r["res"] = res
        r["tets"] = m["tibia"]["medial"]["tets"] + m["tibia"]["lateral"]["tets"]
        r["femur_faces"] = m["femur"]["faces"]
        r["spacing"] = m["tibia"]["medial"]["surface_spacing_mm"]
        rows.append(r)
        print(res, {k: v for k, v in r.items() if k != "compartments"})
        for k, c in r["compartments"].items():
            print("   ", k, c)
    lines = [
        "# Mesh resolution study: static compressive load on the `mesh` knee",
        "",
        "Generated by `tools/mesh_resolution_study.py` (do not edit by hand). Meshes from",
        "`tools/make_articular_meshes.py` (`sdf/lenhart2015/meshes/articular_meshes.yaml`).",
        "",
        f"Set-up: femur welded, gravity off, tibia on one prismatic joint along femur +y (superior),",
        f"constant {a.load:.0f} N push up, joint damping 5000 N s/m, start 0.5 mm below the 0 deg pose,",
        "0.4 s of discrete SAP at 1 ms, `hydroelastic_with_fallback`, frictionless. The femoral layer",
        "just touches each tibial compartment at q = 0, so the settled superior displacement q is the",
        "approach (penetration measured along +y; the plateaus are tilted ~15 deg, so the normal",
        "penetration is ~q cos 15 deg). Hydroelastic modulus per mesh E_h = K H with",
        f"K = {K:.4e} Pa/m (Lenhart lumped elastic foundation), H = the mesh's foundation depth.",
        "CoP = point of the contact force's line of action nearest the contact-surface centroid,",
        "tibia frame (x anterior, y superior, z lateral), mm. Wall time = simulation only",
        "(build/parse time separately).",
        "",
        "| resolution | tibial surface spacing (mm) | tets (M+L) | femur triangles | contact force (N) | balance error | q = penetration (mm) | medial force (N) | lateral force (N) | medial CoP (mm) | lateral CoP (mm) | medial / lateral area (mm²) | sim wall (s) | build (s) |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        cm, cl = r["compartments"]["medial"], r["compartments"]["lateral"]
        fmt = lambda p: "(" + ", ".join(f"{x:.1f}" for x in p) + ")"
        lines.append(
            f"| {r['res']} | {r['spacing']} | {r['tets']} | {r['femur_faces']} | {r['contact_force_y_N']:.2f} | "
            f"{100 * r['balance_error']:.3f} % | {r['q_mm']:.4f} | {-cm['force_y_N']:.1f} | {-cl['force_y_N']:.1f} | "
            f"{fmt(cm['cop_tibia_mm'])} | {fmt(cl['cop_tibia_mm'])} | {cm['area_mm2']:.1f} / {cl['area_mm2']:.1f} | "
            f"{r['sim_s']:.2f} | {r['build_s']:.2f} |")
    lines += ["", "Simulated duration 0.4 s (400 SAP steps) per row; wall times were measured on a shared "
              "machine and vary with its load (up to ~2x between runs). Residual tibial speed at the end: " +
              ", ".join(f"{r['res']} {r['v_mm_s']:.2e} mm/s" for r in rows) + ".", ""]
    lines += ["## Force-approach curve (default = medium meshes)", "",
              "Compressive force from integrating Drake's hydroelastic pressure over the contact",
              "surfaces (SceneGraph query, no dynamics) with the tibia translated q superiorly from",
              "the 0 deg pose. For scale: the foundation slope",
              f"K = {K:.4e} Pa/m means 1 MPa per {1e6 / K * 1e3:.3f} mm of approach.", "",
              "| q (mm) | medial (N) | lateral (N) | total (N) |", "|---|---|---|---|"]
    default_sdf = sdf_for_resolution("medium")
    for qmm in (0.0, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0):
        f = pressure_integral_force(default_sdf, qmm * 1e-3)
        lines.append(f"| {qmm:.1f} | {f['medial']:.1f} | {f['lateral']:.1f} | {f['medial'] + f['lateral']:.1f} |")
    lines.append("")
    text = "\n".join(lines)
    print(text)
    if not a.no_write:
        (REPO / "docs" / "mesh_resolution.md").write_text(text)


if __name__ == "__main__":
    main()
