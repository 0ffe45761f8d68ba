#!/usr/bin/env python
"""Per-step cost of the mesh knee alone with and without the menisci, split into the meniscus
contacts and the meniscus bodies (docs/menisci.md "The no_acl walk's missing restraint", Cost).

Set-up: scenario passive_flexion_menisci (mesh knee, femur welded supine), no flexion drive, a
constant force (default 1 kN) on the tibia along its +y (proximal) axis, 0.5 ms SAP step (the muscle
walk's); 0.05 s to load up, then the CPU time of ``--steps`` steps, of the contact-surface query, and
the contact polygons and force per pair. Variants: ``none`` (no menisci), ``menisci``, ``nocontact``
(meniscus bodies and fibres, their contacts filtered out). ``--menisci-folder`` points the builder at
another meniscus folder (e.g. ``tools/derive_menisci.py --collision-faces 600 --out DIR``, with the
shipped settled_pose.yaml copied in). CPU times (time.process_time): compare runs of one session.

Run: python benchmarks/meniscus_contact_cost.py menisci [--load 1000] [--menisci-folder DIR]
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np


def _filter_all_meniscus_contacts():
    """Make the knee builder filter every meniscus geometry out of contact (variant nocontact)."""
    import knee_drake.build.knee as build_knee
    from pydrake.geometry import CollisionFilterDeclaration, GeometrySet

    original = build_knee.filter_meniscus_collisions

    def filtered(plant, scene_graph, handles, femur, tibia, patella=None):
        original(plant, scene_graph, handles, femur, tibia, patella)
        mine = list(handles.superior.values()) + list(handles.inferior.values())
        others = list(plant.GetCollisionGeometriesForBody(femur)) + list(plant.GetCollisionGeometriesForBody(tibia))
        scene_graph.collision_filter_manager().Apply(
            CollisionFilterDeclaration().ExcludeBetween(GeometrySet(mine), GeometrySet(others)))

    build_knee.filter_meniscus_collisions = filtered


def measure(variant: str, load_N: float = 1000.0, steps: int = 40, menisci_folder: Path | None = None) -> dict:
    """CPU s per step and of the contact-surface query, polygons and force (N) per contact pair."""
    from pydrake.common.value import AbstractValue
    from pydrake.multibody.math import SpatialForce
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.primitives import ConstantValueSource

    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.build.simulation import build_knee_sim
    from knee_drake.paths import SCENARIOS_DIR

    if menisci_folder is not None:
        import knee_drake.model.menisci as model_menisci
        model_menisci.menisci_folder = lambda anatomy_folder: Path(menisci_folder)
    if variant == "nocontact":
        _filter_all_meniscus_contacts()
    scenario = load_and_validate(SCENARIOS_DIR / "passive_flexion_menisci.yaml",
                                 [f"knee.menisci={'false' if variant == 'none' else 'true'}",
                                  "plant_config.time_step=0.0005"])

    def load(builder, knee):
        f = ExternallyAppliedSpatialForce()
        f.body_index = knee.tibia.index()
        f.p_BoBq_B = np.zeros(3)
        R_WT = knee.tibia.EvalPoseInWorld(knee.plant.CreateDefaultContext()).rotation().matrix()
        f.F_Bq_W = SpatialForce(np.zeros(3), R_WT @ np.array([0.0, load_N, 0.0]))
        src = builder.AddSystem(ConstantValueSource(AbstractValue.Make([f])))
        builder.Connect(src.get_output_port(0), knee.spare_force_inputs[0])
        return {}

    sim = build_knee_sim(scenario, extra_systems=load, num_extra_force_inputs=1)
    plant, sg = sim.knee.plant, sim.knee.scene_graph
    ctx = sim.diagram.CreateDefaultContext()
    simulator = Simulator(sim.diagram, ctx)
    simulator.Initialize()
    simulator.AdvanceTo(0.05)
    t = time.process_time()
    simulator.AdvanceTo(0.05 + steps * 0.0005)
    step_s = (time.process_time() - t) / steps
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(ctx))
    t = time.process_time()
    for _ in range(10):
        surfaces, _pairs = query.ComputeContactSurfacesWithFallback(plant.get_contact_surface_representation())
    query_s = (time.process_time() - t) / 10
    inspector = query.inspector()

    def pair(srf):
        return " / ".join(sorted(inspector.GetName(g).split("::")[-1] for g in (srf.id_M(), srf.id_N())))

    polygons = {}
    for srf in surfaces:
        polygons[pair(srf)] = polygons.get(pair(srf), 0) + srf.num_faces()
    forces = {}
    results = plant.get_contact_results_output_port().Eval(plant.GetMyContextFromRoot(ctx))
    for i in range(results.num_hydroelastic_contacts()):
        info = results.hydroelastic_contact_info(i)
        k = pair(info.contact_surface())
        forces[k] = forces.get(k, 0.0) + float(np.linalg.norm(info.F_Ac_W().translational()))
    return {"variant": variant, "load_N": load_N, "step_s": step_s, "query_s": query_s,
            "pairs": {k: {"polygons": polygons[k], "force_N": forces.get(k, 0.0)} for k in sorted(polygons)}}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("variant", choices=("none", "menisci", "nocontact"))
    ap.add_argument("--load", type=float, default=1000.0, help="N on the tibia, proximal")
    ap.add_argument("--steps", type=int, default=40)
    ap.add_argument("--menisci-folder", type=Path)
    a = ap.parse_args()
    r = measure(a.variant, a.load, a.steps, a.menisci_folder)
    print(f"{r['variant']}, {r['load_N']:.0f} N: step {1e3 * r['step_s']:.1f} ms CPU, "
          f"contact-surface query {1e3 * r['query_s']:.1f} ms CPU")
    for k, v in r["pairs"].items():
        print(f"  {k}: {v['polygons']} polygons, {v['force_N']:.0f} N")


if __name__ == "__main__":
    main()
