"""Why the quadriceps' pull turns the preset's tibia internally (docs/jam_protocols.md 2d).

    python tools/jam_quadriceps_rotation.py [--angles 30 45 60] [--set KEY=VALUE ...]

Runs ``passive_flexion_jam_preset`` (JAM's protocol, 2 % tone, implicit PT) to the largest angle
and, at each angle of the sweep, measures on the simulated state:

- the patellar tendon on the tibia: our three elements (the implicit constraints' k (L - L0) +
  c dL/dt, ``build.equilibrium``) — total force (N), moment about the tibial long axis through the
  tibia origin (N·m, + internal), and that moment per newton of tendon force (the PT's axial lever,
  mm); beside it Lenhart's six PT fibres (lenhart2015.osim PT1-6, Blankevoort law, its slack
  lengths, straight lines; PatTen_r wrap not modelled) at the *same* patella and tibia pose: their
  force, axial moment and lever;
- each quadriceps muscle: musculotendon length, normalised fibre length (rigid tendon), our force
  (De Groote 2016 curves) and the force with Millard 2012's default curves (the curves
  lenhart2015.osim's Millard2012EquilibriumMuscle evaluates; OpenSim's own ``FiberForceLengthCurve``
  / ``ActiveForceLengthCurve``, run in the interpreter of ``knee_drake.paths.osim_python``) at the same
  fibre length, activation and pennation;
- the patella's position relative to its MRI pose (femur axes, mm; + lateral) and its rotation/tilt.

Prints markdown tables. Nothing is changed in the model.
"""

import argparse
import csv
import json
import subprocess
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.app.scenarios import load_and_validate  # noqa: E402
from knee_drake.build.equilibrium import _implicit_pt_wrench  # noqa: E402
from knee_drake.build.rig_muscles import add_rig_muscles, tibia_wrench_per_muscle  # noqa: E402
from knee_drake.build.simulation import build_knee_sim, simulate  # noqa: E402
from knee_drake.experiments.passive_flexion import schedule_for  # noqa: E402
from knee_drake.laws.muscle import rigid_tendon_state, rigid_tendon_force  # noqa: E402
from knee_drake.model import patellofemoral as pfm  # noqa: E402
from knee_drake.model.rig_muscles import QUADRICEPS  # noqa: E402
from knee_drake.paths import osim_python  # noqa: E402

OSIM_PYTHON = osim_python()  # knee_drake.paths: --, $KNEE_DRAKE_OSIM_PYTHON, this one, /work/osim_venv


def blankevoort(eps, k, e1):
    """Blankevoort 1991 ligament force (N) at strain ``eps`` (toe region below 2 e1), no damping."""
    if eps <= 0:
        return 0.0
    return k * eps * eps / (4 * e1) if eps < 2 * e1 else k * (eps - e1)


def lenhart_pt_fibres():
    """PT1-6 from sdf/lenhart2015/ligament_fibres.csv: (name, patella point m, tibia point m, slack m, k N, eps1)."""
    out = []
    with open(REPO / "sdf/lenhart2015/ligament_fibres.csv", newline="") as f:
        for r in csv.DictReader(f):
            if r["name"].startswith("PT"):
                out.append((r["name"], 1e-3 * np.array([float(r[f"femur_{a}_mm"]) for a in "xyz"]),
                            1e-3 * np.array([float(r[f"tibia_{a}_mm"]) for a in "xyz"]),
                            1e-3 * float(r["slack_length_mm"]), float(r["k_N_per_strain"]), float(r["eps1"])))
    return out


def millard_curves(l_norm):
    """Millard 2012 default passive and active force-length values at ``l_norm`` (OpenSim)."""
    code = ("import json,sys,opensim as o; fp=o.FiberForceLengthCurve(); fa=o.ActiveForceLengthCurve();"
            "l=json.loads(sys.argv[1]); print(json.dumps([[fp.calcValue(x) for x in l],[fa.calcValue(x) for x in l]]))")
    if OSIM_PYTHON is None:
        raise SystemExit("no OpenSim interpreter: set KNEE_DRAKE_OSIM_PYTHON (knee_drake.paths.osim_python)")
    out = subprocess.run([OSIM_PYTHON, "-c", code, json.dumps([float(x) for x in l_norm])], capture_output=True,
                         text=True, check=True)
    return [np.asarray(v) for v in json.loads(out.stdout)]


def measure(sim, context, ms, activation):
    knee = sim.knee
    plant = knee.plant
    pc = plant.GetMyContextFromRoot(context)
    X_WT = knee.tibia.EvalPoseInWorld(pc)
    X_WP = knee.patella.EvalPoseInWorld(pc)
    o = X_WT.translation()
    axis = X_WT.rotation().matrix()[:, 1]  # tibial long axis (+ internal, as muscle_summary)
    f_pt, m_pt = _implicit_pt_wrench(knee, pc, X_WT, o, knee.bodies.parts["patellar_tendon_constraints"])
    ours = {"force_N": float(np.linalg.norm(f_pt)), "axial_N_m": float(m_pt @ axis)}
    ours["lever_mm"] = 1e3 * ours["axial_N_m"] / max(ours["force_N"], 1e-9)
    # Lenhart's six fibres on the same poses
    f = np.zeros(3)
    m = np.zeros(3)
    for _, pp, pt, L0, k, e1 in lenhart_pt_fibres():
        a, b = X_WT.multiply(pt), X_WP.multiply(pp)
        d = b - a
        L = float(np.linalg.norm(d))
        F = blankevoort(L / L0 - 1.0, k, e1) * d / L  # pulls the tibial end towards the patella
        f += F
        m += np.cross(a - o, F)
    jam = {"force_N": float(np.linalg.norm(f)), "axial_N_m": float(m @ axis)}
    jam["lever_mm"] = 1e3 * jam["axial_N_m"] / max(jam["force_N"], 1e-9)
    # the PT force direction in tibial axes (x anterior, y proximal, z lateral)
    R_TW = X_WT.rotation().inverse().matrix()
    ours["direction_T"] = (R_TW @ f_pt / max(np.linalg.norm(f_pt), 1e-9)).round(3).tolist()
    jam["direction_T"] = (R_TW @ f / max(np.linalg.norm(f), 1e-9)).round(3).tolist()
    # quadriceps: our forces and Millard's at the same fibre length
    L_mt = ms.GetOutputPort("length").Eval(ms.GetMyContextFromRoot(context))
    F_ms = ms.GetOutputPort("force").Eval(ms.GetMyContextFromRoot(context))
    quad = {}
    for k_, n in enumerate(ms.muscle_names):
        if n not in QUADRICEPS:
            continue
        p = ms.params[k_]
        ln, _, cos_a = rigid_tendon_state(p, float(L_mt[k_]))
        quad[n] = {"length_mm": 1e3 * float(L_mt[k_]), "l_norm": float(ln), "cos_a": float(cos_a),
                   "F_max": p.max_isometric_force_N, "ours_N": float(F_ms[k_]),
                   "ours_static_N": float(rigid_tendon_force(p, activation, float(L_mt[k_])))}
    pa, pt_ = pfm.patella_coordinates(knee.patella_joint, pc)
    _, m_mus = tibia_wrench_per_muscle(ms, knee, pc, F_ms)
    return {"pt": ours, "jam_pt": jam, "quadriceps": quad,
            "patella_deg": np.degrees(pa).round(2).tolist(), "patella_mm": (1e3 * pt_).round(2).tolist(),
            "muscles_on_tibia_axial_N_m": float(np.sum(m_mus @ axis)),
            "ir_deg": float(np.degrees(knee.jcs(pc)[2])), "flexion_deg": float(np.degrees(knee.jcs(pc)[0]))}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--angles", type=float, nargs="+", default=[30.0, 45.0, 60.0])
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    top = max(args.angles)
    s = load_and_validate(str(REPO / "scenarios/passive_flexion_jam_preset.yaml"),
                          [f"passive_flexion.target_flexion_deg={top}"] + args.set)
    cfg = s.passive_flexion
    schedule, _ = schedule_for(cfg)
    holder = {}

    def extra(builder, knee):
        ms, logs = add_rig_muscles(builder, knee, cfg.muscle_activation, knee.spare_force_inputs[0], 0.01)
        holder["ms"] = ms
        return logs

    sim = build_knee_sim(s, schedule=schedule, extra_systems=extra, num_extra_force_inputs=1)
    sim.extra["rig_muscles"] = holder["ms"]
    context = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(context))
    simulate(sim, context, cfg.settle_time_s, s.simulator_config)
    rows = []
    for a in sorted(args.angles):
        t_at = cfg.settle_time_s + a / cfg.sweep_rate_deg_per_s
        simulate(sim, context, t_at - context.get_time(), s.simulator_config)
        rows.append(measure(sim, context, holder["ms"], cfg.muscle_activation))
    l_all = [q["l_norm"] for r in rows for q in r["quadriceps"].values()]
    fp, fa = millard_curves(l_all)
    i = 0
    print("| flexion | IR | PT force ours / Lenhart fibres (N) | PT axial moment ours / fibres (N·m, + int.) | "
          "axial lever ours / fibres (mm) | PT direction ours / fibres (tibial x ant, y prox, z lat) | "
          "muscles' own axial moment on the tibia (N·m) | patella from MRI pose: ant/prox/lat (mm) | patella flex/rot/tilt (deg) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(f"| {r['flexion_deg']:.1f}° | {r['ir_deg']:+.1f}° | {r['pt']['force_N']:.0f} / {r['jam_pt']['force_N']:.0f} | "
              f"{r['pt']['axial_N_m']:+.2f} / {r['jam_pt']['axial_N_m']:+.2f} | {r['pt']['lever_mm']:+.1f} / "
              f"{r['jam_pt']['lever_mm']:+.1f} | {r['pt']['direction_T']} / {r['jam_pt']['direction_T']} | "
              f"{r['muscles_on_tibia_axial_N_m']:+.2f} | {r['patella_mm']} | {r['patella_deg']} |")
    print()
    print("| flexion | muscle | MT length (mm) | l̃ fibre | ours, De Groote (N): passive + active | Millard 2012 (N): passive + active | Millard / ours |")
    print("|---|---|---|---|---|---|---|")
    act = cfg.muscle_activation
    from knee_drake.laws.muscle import active_force_length, passive_force_length
    for r in rows:
        tot_o = tot_m = 0.0
        for n, q in r["quadriceps"].items():
            scale = q["F_max"] * q["cos_a"]
            p_o, a_o = scale * float(passive_force_length(q["l_norm"])), scale * act * float(active_force_length(q["l_norm"]))
            p_m, a_m = scale * fp[i], scale * act * fa[i]
            i += 1
            tot_o += p_o + a_o
            tot_m += p_m + a_m
            print(f"| {r['flexion_deg']:.1f}° | {n} | {q['length_mm']:.1f} | {q['l_norm']:.3f} | {p_o:.0f} + {a_o:.0f} = "
                  f"{p_o + a_o:.0f} (system {q['ours_N']:.0f}) | {p_m:.0f} + {a_m:.0f} = {p_m + a_m:.0f} | "
                  f"{(p_m + a_m) / max(p_o + a_o, 1e-9):.2f} |")
        print(f"| {r['flexion_deg']:.1f}° | **all four** | | | **{tot_o:.0f}** | **{tot_m:.0f}** | **{tot_m / max(tot_o, 1e-9):.2f}** |")


if __name__ == "__main__":
    main()
