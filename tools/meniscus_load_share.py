#!/usr/bin/env python
"""Meniscal load share of the tibiofemoral contact at 0/30/60/90° under an axial compressive load.

The mesh knee with both menisci (scenarios/passive_flexion_menisci.yaml), supine, the leg's weight
carried (TibialLoad weight_support), an axial force along the tibial long axis (tibia +y, pushing
the tibia into the femur; applied at the tibia frame origin, between the plateaus) ramped to
``--load`` N over 0.1 s; flexion held by the rig at 0°, then moved at 60°/s to 30, 60, 90° and held
0.3 s at each (the five other coordinates and both menisci free). At the end of each hold the
femoral load on each compartment is split into the part through the meniscus (femur–meniscus
contact) and the direct femur–tibia cartilage contact. Prints a Markdown table and writes
``docs/menisci_load_share.json``.

Run:  python tools/meniscus_load_share.py [--load 300]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.systems.loading import FlexionSchedule, TibialLoad  # noqa: E402
from knee_drake.app.scenarios import load_scenario  # noqa: E402
from knee_drake.build.simulation import build_knee_sim, logged, simulate, timeseries_table  # noqa: E402

ANGLES = (0.0, 30.0, 60.0, 90.0)
SETTLE_S, RATE_DEG_S, HOLD_S, RAMP_LOAD_S = 0.4, 60.0, 0.3, 0.1


def schedule() -> tuple[FlexionSchedule, list[float]]:
    phases, ends, t = [(SETTLE_S, "hold", 0.0)], [SETTLE_S], SETTLE_S
    for a0, a1 in zip(ANGLES[:-1], ANGLES[1:]):
        t += (a1 - a0) / RATE_DEG_S
        phases.append((t, "ramp", (np.radians(a0), np.radians(RATE_DEG_S), np.radians(a1))))
        t += HOLD_S
        phases.append((t, "hold", np.radians(a1)))
        ends.append(t)
    return FlexionSchedule(phases), ends


def run(load_N: float, articular: str = "mesh") -> dict:
    scenario = load_scenario(REPO / "scenarios" / "passive_flexion_menisci.yaml", [f"knee.articular={articular}"])
    sched, ends = schedule()

    def add_load(builder, knee):
        sys_ = builder.AddNamedSystem("axial_load", TibialLoad(
            knee.plant, knee.tibia, point_T_m=(0.0, 0.0, 0.0), direction_T=(0.0, 1.0, 0.0),
            force_profile=lambda t: load_N * min(1.0, t / RAMP_LOAD_S), weight_support=True))
        builder.Connect(knee.plant.get_body_poses_output_port(), sys_.GetInputPort("body_poses"))
        builder.Connect(sys_.GetOutputPort("spatial_forces"), knee.spare_force_inputs[0])
        return {}

    sim = build_knee_sim(scenario, schedule=sched, extra_systems=add_load, num_extra_force_inputs=1)
    ctx = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(ctx))
    t0 = time.time()
    simulate(sim, ctx, ends[-1], scenario.simulator_config,
             progress=lambda f, _: print(f"  {100 * f:.0f} % (wall {time.time() - t0:.0f} s)", flush=True))
    times, logs = logged(sim, ctx)
    table = timeseries_table(sim, times, logs)
    out = {"load_N": load_N, "articular": articular, "wall_s": round(time.time() - t0, 1),
           "simulated_s": round(ends[-1], 3), "at_deg": {}}
    for angle, t_end in zip(ANGLES, ends):
        i = int(np.searchsorted(table["time_s"], t_end - 1e-9))
        i = min(i, len(table["time_s"]) - 1)
        row = {"flexion_deg": float(table["flexion_deg"][i])}
        men = direct = 0.0
        for side in ("medial", "lateral"):
            f_men = float(table[f"contact_meniscus_{side}_femur_N"][i])
            f_dir = float(table[f"contact_{side}_N"][i])
            men, direct = men + f_men, direct + f_dir
            row[side] = {"femur_meniscus_N": round(f_men, 2), "femur_tibia_direct_N": round(f_dir, 2),
                         "meniscus_tibia_N": round(float(table[f"contact_meniscus_{side}_tibia_N"][i]), 2),
                         "meniscal_share": round(f_men / (f_men + f_dir), 3) if f_men + f_dir > 1 else None,
                         "meniscus_centre_mm": [round(float(table[f"meniscus_{side}_{ax}_mm"][i]), 2)
                                                for ax in ("anterior", "proximal", "lateral")]}
        row["total_femoral_load_N"] = round(men + direct, 2)
        row["total_meniscal_share"] = round(men / (men + direct), 3) if men + direct > 1 else None
        out["at_deg"][f"{angle:g}"] = row
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--load", type=float, default=300.0)
    ap.add_argument("--articular", default="mesh")
    a = ap.parse_args()
    r = run(a.load, a.articular)
    (REPO / "docs" / "menisci_load_share.json").write_text(json.dumps(r, indent=1) + "\n")
    print(f"| flexion | total load N | medial share | lateral share | total share |\n|---|---|---|---|---|")
    for k, row in r["at_deg"].items():
        print(f"| {row['flexion_deg']:.1f} | {row['total_femoral_load_N']:.0f} | {row['medial']['meniscal_share']} | "
              f"{row['lateral']['meniscal_share']} | {row['total_meniscal_share']} |")


if __name__ == "__main__":
    main()
