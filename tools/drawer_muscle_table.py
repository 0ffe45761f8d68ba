"""Static muscle table at a drawer state saved by tools/drawer_lever.py (its unloaded pose): each rig
muscle's MTU length and tendon force (N) at 2 % for hip 0 / 25 deg, rigid / elastic-equilibrium
tendon, De Groote / Millard curves, beside JAM's healthy_meniscus plot (docs/jam_protocols.md 1c).

    python tools/drawer_muscle_table.py /tmp/base_short.npz
"""
import dataclasses, sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's knee_drake first
import numpy as np
from knee_drake.app.scenarios import load_and_validate
from knee_drake.build.rig_muscles import rig_body_frames
from knee_drake.experiments.drawer import subtest as st
from knee_drake.experiments.drawer.protocol import protocol, scenario_for, subtests
from knee_drake.laws.muscle import MuscleParams, rigid_tendon_force, elastic_tendon_force
from knee_drake.model.rig_muscles import JAM_PASSIVE_FLEXION_POSE, rig_path_set

npz = sys.argv[1]
sc = load_and_validate("scenarios/drawer_jam_preset.yaml", ["drawer.settle_s=0.5", "drawer.hold_s=0.3"])
test = subtests(sc.drawer)[0]
s2, na = scenario_for(sc, "intact")
run = st.SubtestRun(sc=s2, cfg=sc.drawer, test=test, pr=protocol(sc.drawer, 25.0, 0.0), displacement=False, progress=None)
st.build(run)
knee = run.knee; plant = knee.plant
pc = plant.GetMyMutableContextFromRoot(run.context)
x = np.load(npz)["x_ref"]
plant.SetPositionsAndVelocities(pc, x)
paths = rig_path_set(patella=True)
JAM = {"vasmed_r": 22, "vaslat_r": 40, "vasint_r": 20, "recfem_r": 15, "bfsh_r": 25, "bflh_r": 17,
       "semimem_r": 17, "semiten_r": 16, "gasmed_r": 28, "gaslat_r": 20}
def lengths(hip_deg):
    pose = {**JAM_PASSIVE_FLEXION_POSE, "hip_flex_r": np.radians(hip_deg)}
    fr = rig_body_frames(knee, pose)
    X = {b: body.EvalPoseInWorld(pc).GetAsMatrix4() @ X_BL.GetAsMatrix4() for b, (body, X_BL) in fr.items()}
    return {p.name: paths.path_length(p, X) for p in paths.paths}
L0, L25 = lengths(0.0), lengths(25.0)
a = 0.02
cols = ["hip0 rig DG", "hip25 rig DG", "hip25 rig Mil", "hip25 ela Mil", "hip0 ela Mil", "JAM"]
print(f"{'muscle':10s} {'L0mm':>7s} {'dL25':>6s} " + " ".join(f"{c:>13s}" for c in cols))
tot = np.zeros(len(cols) - 1)
for p in paths.paths:
    n = p.name
    dg = MuscleParams.from_record(paths.params[n]); mi = dataclasses.replace(dg, curves="millard2012")
    v = [rigid_tendon_force(dg, a, L0[n]), rigid_tendon_force(dg, a, L25[n]), rigid_tendon_force(mi, a, L25[n]),
         elastic_tendon_force(mi, a, L25[n]), elastic_tendon_force(mi, a, L0[n])]
    tot += v
    print(f"{n:10s} {1e3*L0[n]:7.1f} {1e3*(L25[n]-L0[n]):6.1f} " + " ".join(f"{float(f):13.1f}" for f in v) + f" {JAM.get(n, float('nan')):13.0f}")
print("total", " ".join(f"{t:.0f}" for t in tot))
