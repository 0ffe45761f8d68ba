"""One drawer sub-test (intact by default; COND=no_acl for another) of a scenario with --set-style
overrides, for lever runs (docs/jam_protocols.md 1c): prints the key numbers and writes
<out>/<tag>.json and <out>/<tag>.npz (plant states at the unloaded / loaded reference times).

    python tools/drawer_lever.py TAG scenarios/drawer_jam_preset.yaml drawer.settle_s=0.5 drawer.hold_s=0.3 [COND=no_acl]

OUT (environment, default /tmp) is where the files go."""
import json, os, resource, sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's knee_drake first
import numpy as np  # noqa: E402
from knee_drake.app.scenarios import load_and_validate
from knee_drake.build.simulation import logged, timeseries_table
from knee_drake.experiments.drawer import subtest as st
from knee_drake.experiments.drawer.protocol import protocol, scenario_for, subtests

OUT = os.environ.get("OUT", "/tmp")
tag, path, *ovr = sys.argv[1:]
cond = "intact"
for o in ovr:
    if o.startswith("COND="):
        cond = o[5:]
ovr = [o for o in ovr if not o.startswith("COND=")]
sc = load_and_validate(path, ovr)
test = [t for t in subtests(sc.drawer) if t["condition"] == cond][0]
cpu0 = resource.getrusage(resource.RUSAGE_SELF).ru_utime
s2, na = scenario_for(sc, cond)
run = st.SubtestRun(sc=s2, cfg=sc.drawer, test=test, pr=protocol(sc.drawer, test["flexion_deg"], 0.0),
                    displacement=False, progress=None, edits_not_applied=na)
st.build(run)
phases = st.run_phases(run)
times, logs = logged(run.sim, run.context)
table = timeseries_table(run.sim, times, logs)
table["load_N"] = logs["load"][:, 0]
table["axial_torque_N_m"] = logs["load"][:, 1]
if "rig_muscles" in run.sim.extra:
    table.update(st.muscle_columns(run.sim, logs))
row = st.measure(run, phases, table, logs)
cpu = resource.getrusage(resource.RUSAGE_SELF).ru_utime - cpu0
pr = run.pr
iref = int(np.argmin(np.abs(times - pr["t_ref"]))); ihold = int(np.argmin(np.abs(times - pr["t_hold"])))
np.savez(f"{OUT}/{tag}.npz", x_ref=logs["state"][iref], x_hold=logs["state"][ihold], t=times)
names = run.knee.ligaments.bundle_names
acl = sum(v for n, v in row["bundle_forces_N"].items() if n.startswith("ACL"))
acl0 = sum(v for n, v in row["bundle_forces_unloaded_N"].items() if n.startswith("ACL"))
out = {"tag": tag, "overrides": ovr, "condition": cond, "translation_mm": row["translation_mm"],
       "ir_change_deg": row["internal_rotation_change_deg"], "unloaded": row["unloaded"],
       "acl_unloaded_N": acl0, "acl_loaded_N": acl, "acl_share": row["acl_load_share"], "settled": row["settled"],
       "drift_loaded_mm": row["drift_loaded_mm"], "muscles": row.get("muscle_forces_N"), "cpu_s": cpu,
       "contact_unloaded_N": row["contact_unloaded_N"], "steps": len(times)}
json.dump(out, open(f"{OUT}/{tag}.json", "w"), indent=1)
print(json.dumps({k: out[k] for k in ("tag", "translation_mm", "ir_change_deg", "acl_unloaded_N", "acl_loaded_N", "cpu_s", "settled")}))
