"""The knee-crossing muscles' forces at OpenSim-JAM's passive-flexion states, three ways:

- JAM's ForceReporter (its run: constant control 0.02, rigid tendons, no activation dynamics);
- OpenSim 4.6's own Millard2012EquilibriumMuscle on lenhart2015.osim at the same states (an
  independent implementation: coordinates and speeds from JAM's states file, the muscles set as
  forsim_settings.xml sets them), split along the tendon into active, passive elastic and fibre
  damping force;
- ours: the rig muscles of passive_flexion_jam_release at JAM's state (the audit model,
  experiments.jam_audit), with fibre damping 0 (before) and 0.1 (the .osim's: it sets no
  ``fiber_damping``, so OpenSim's default 0.1 applies), and our law at OpenSim's own lengths and
  speeds (the law alone, without our paths).

    python tools/quad_force_opensim.py [--osim-python /work/osim_venv/bin/python] [--md OUT.md]
        [--write-reference]

``--write-reference`` writes OpenSim's values to tests/references/quad_force_opensim.csv (the table
tests/test_muscle_fiber_damping.py checks our law against where opensim is not importable).
Needs the JAM mirror (knee_drake.data.jam_release) and the OpenSim venv. Units: N, mm, mm/s.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
OSIM = "/work/shared/data/lenhart2015/lenhart2015.osim"
REFERENCE_CSV = REPO / "tests" / "references" / "quad_force_opensim.csv"
ANGLES_DEG = (0, 15, 30, 45, 60, 75, 90)
ACTIVATION = 0.02  # forsim_settings.xml constant_muscle_control (ignore_activation_dynamics: a = u)


# ---------------------------------------------------------------------------
# OpenSim half (numpy + opensim only)
# ---------------------------------------------------------------------------


def osim_child(job: dict) -> dict:
    """OpenSim's muscle quantities at each state of ``job`` ({"osim", "muscles", "states": [{coordinate
    path column: value}]}): per state and muscle a dict (SI)."""
    import opensim as osim

    sys.path.insert(0, str(REPO / "benchmarks"))
    from muscle_paths_opensim import open_model

    model, state = open_model(job["osim"])
    ms = model.getMuscles()
    for n in job["muscles"]:  # forsim_settings.xml: ignore_tendon_compliance, ignore_activation_dynamics
        ms.get(n).set_ignore_tendon_compliance(True)
        ms.get(n).set_ignore_activation_dynamics(True)
    state = model.initSystem()
    cs = model.getCoordinateSet()
    out = []
    for st in job["states"]:
        for col, v in st.items():
            name, kind = col.split("/")[-2:]
            if kind == "value":
                cs.get(name).setValue(state, v, False)
        for col, v in st.items():
            name, kind = col.split("/")[-2:]
            if kind == "speed":
                cs.get(name).setSpeedValue(state, v)
        model.realizeVelocity(state)
        ctrl = model.updControls(state)
        for i in range(ctrl.size()):
            ctrl.set(i, 0.0)
        for n in job["muscles"]:
            ms.get(n).setControls(osim.Vector(1, ACTIVATION), ctrl)
        model.setControls(state, ctrl)
        model.realizeDynamics(state)
        row = {}
        for n in job["muscles"]:
            m = osim.Millard2012EquilibriumMuscle.safeDownCast(ms.get(n))
            row[n] = {"length_m": m.getLength(state), "speed_m_s": m.getLengtheningSpeed(state),
                      "activation": m.getActivation(state), "tendon_N": m.getTendonForce(state),
                      "active_N": m.getActiveFiberForceAlongTendon(state),
                      "elastic_N": m.getPassiveFiberElasticForceAlongTendon(state),
                      "damping_N": m.getPassiveFiberDampingForceAlongTendon(state),
                      "norm_fiber_length": m.getNormalizedFiberLength(state),
                      "norm_fiber_velocity": m.getNormalizedFiberVelocity(state),
                      "cos_pennation": m.getCosPennationAngle(state),
                      "fv": m.getForceVelocityMultiplier(state), "fiber_damping": m.getFiberDamping()}
        out.append(row)
    return {"rows": out, "version": osim.__version__}


# ---------------------------------------------------------------------------
# Drake-environment half
# ---------------------------------------------------------------------------


def jam_states_at(states, t: float) -> dict:
    """Every coordinate value and speed column of JAM's states table at ``t`` (s, interpolated)."""
    return {c: float(np.interp(t, states.time, states[c])) for c in states.columns
            if c.endswith(("/value", "/speed"))}


def run_opensim(osim_python: str, muscles: list, states: list) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        job, out = Path(tmp) / "job.json", Path(tmp) / "out.json"
        job.write_text(json.dumps({"osim": OSIM, "muscles": muscles, "states": states}))
        subprocess.run([osim_python, __file__, "--osim-child", str(job), "--child-out", str(out)], check=True,
                       cwd=tmp, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return json.loads(out.read_text())


def ours_at(model, jam, t: float, dampings=(0.0, 0.1)) -> dict:
    """Our rig muscles at JAM's state and speeds at ``t``: {muscle: {"length_m", "speed_m_s",
    "F_<beta>" (N) per fibre damping}} (our paths, our law)."""
    import knee_drake.experiments.jam_audit as ja
    from knee_drake.laws.muscle import rigid_tendon_force

    ja.audit_at(model, ja.jam_coordinates_at(jam.states, t), speeds=ja.jam_speeds_at(jam.states, t))
    ms = model.muscles
    ctx = ms.GetMyContextFromRoot(model.context)
    L = np.array(ms.GetOutputPort("length").Eval(ctx), float)
    V = np.array(ms.GetOutputPort("lengthening_speed").Eval(ctx), float)
    F_sys = np.array(ms.GetOutputPort("force").Eval(ctx), float)
    out = {}
    for i, (n, p) in enumerate(zip(ms.muscle_names, ms.params)):
        e = {"length_m": float(L[i]), "speed_m_s": float(V[i]), "F_system": float(F_sys[i])}
        for b in dampings:
            e[f"F_{b:g}"] = float(rigid_tendon_force(dataclasses.replace(p, fiber_damping=b), ACTIVATION, L[i], V[i]))
        out[n] = e
    return out


def law_at(params, length_m: float, speed_m_s: float, beta: float) -> dict:
    """Our law's parts along the tendon (N) at a given length and lengthening speed (m, m/s)."""
    from knee_drake.laws.muscle import (active_force_length, force_velocity, passive_force_length,
                                        rigid_tendon_force, rigid_tendon_state)

    p = dataclasses.replace(params, fiber_damping=beta)
    ln, vn, cos_a = rigid_tendon_state(p, length_m, speed_m_s)
    Fm = p.max_isometric_force_N
    return {"active_N": float(Fm * ACTIVATION * active_force_length(ln, p.curves) * force_velocity(vn, p.curves) * cos_a),
            "elastic_N": float(Fm * passive_force_length(ln, p.curves, p.passive_strain_at_one_norm_force) * cos_a),
            "tendon_N": float(rigid_tendon_force(p, ACTIVATION, length_m, speed_m_s)),
            "norm_fiber_length": float(ln), "norm_fiber_velocity": float(vn), "cos_pennation": float(cos_a)}


def collect(osim_python: str) -> dict:
    sys.path.insert(0, str(REPO / "tools"))
    import jam_state_audit as jsa

    model, jam = jsa.build("passive_flexion", None)
    muscles = list(model.muscles.muscle_names)
    times = [jsa.time_at_flexion(jam.states, a) for a in ANGLES_DEG]
    res = run_opensim(osim_python, muscles, [jam_states_at(jam.states, t) for t in times])
    params = dict(zip(muscles, model.muscles.params))
    rows = []
    for a, t, osr in zip(ANGLES_DEG, times, res["rows"]):
        ours = ours_at(model, jam, t)
        for n in muscles:
            o = osr[n]
            rows.append({"angle_deg": a, "t_s": t, "muscle": n,
                         "jam_N": float(np.interp(t, jam.forces.time, jam.forces[n])), "osim": o, "ours": ours[n],
                         "law0": law_at(params[n], o["length_m"], o["speed_m_s"], 0.0),
                         "law": law_at(params[n], o["length_m"], o["speed_m_s"], o["fiber_damping"])})
    return {"rows": rows, "version": res["version"], "muscles": muscles}


def write_reference(data: dict, path: Path = REFERENCE_CSV) -> None:
    with path.open("w", newline="") as f:
        f.write(f"# OpenSim {data['version']} Millard2012EquilibriumMuscle of lenhart2015.osim (rigid tendon, "
                f"activation {ACTIVATION}, fiber_damping as the file leaves it) at OpenSim-JAM's passive-flexion "
                "states (github clnsmith/opensim-jam fb77705, opensim-jam-release/examples/passive_flexion/"
                "results/forsim/passive_flexion_states.sto, interpolated at the times knee_flex_r passes "
                "angle_deg); written by tools/quad_force_opensim.py. Forces along the tendon.\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["angle_deg", "t_s", "muscle", "length_mm", "speed_mm_s", "tendon_N", "active_N", "elastic_N",
                    "damping_N", "fiber_damping"])
        for r in data["rows"]:
            o = r["osim"]
            w.writerow([r["angle_deg"], f"{r['t_s']:.6f}", r["muscle"], f"{1e3 * o['length_m']:.6f}",
                        f"{1e3 * o['speed_m_s']:.6f}", f"{o['tendon_N']:.6f}", f"{o['active_N']:.6f}",
                        f"{o['elastic_N']:.6f}", f"{o['damping_N']:.6f}", o["fiber_damping"]])


def markdown(data: dict) -> str:
    from knee_drake.model.rig_muscles import QUADRICEPS

    lines = ["| angle | muscle | JAM (N) | OpenSim: total = active + elastic + damping (N) | ours β=0 | ours β=0.1 "
             "| our law at OpenSim's L, v: β=0 / β=0.1 | ΔL ours−OpenSim (mm) | Δv (mm/s) |",
             "|---|---|---|---|---|---|---|---|---|"]
    sums = {}
    for r in data["rows"]:
        o, u = r["osim"], r["ours"]
        lines.append(f"| {r['angle_deg']}° | {r['muscle']} | {r['jam_N']:.2f} | {o['tendon_N']:.2f} = "
                     f"{o['active_N']:.2f} + {o['elastic_N']:.2f} + {o['damping_N']:+.2f} | {u['F_0']:.2f} | "
                     f"{u['F_0.1']:.2f} | {r['law0']['tendon_N']:.2f} / {r['law']['tendon_N']:.2f} | "
                     f"{1e3 * (u['length_m'] - o['length_m']):+.3f} | {1e3 * (u['speed_m_s'] - o['speed_m_s']):+.2f} |")
        if r["muscle"] in QUADRICEPS:
            s = sums.setdefault(r["angle_deg"], np.zeros(5))
            s += [r["jam_N"], o["tendon_N"], o["damping_N"], u["F_0"], u["F_0.1"]]
    lines += ["", "| quadriceps | JAM (N) | OpenSim | of which damping | ours β=0 | ours β=0.1 |", "|---|---|---|---|---|---|"]
    for a, s in sums.items():
        lines.append(f"| {a}° | {s[0]:.1f} | {s[1]:.1f} | {s[2]:+.1f} | {s[3]:.1f} | {s[4]:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--osim-python", default="/work/osim_venv/bin/python")
    ap.add_argument("--md", help="write the tables here (markdown); default: print")
    ap.add_argument("--json", help="write every value here")
    ap.add_argument("--write-reference", action="store_true", help=f"write {REFERENCE_CSV.relative_to(REPO)}")
    ap.add_argument("--osim-child", help=argparse.SUPPRESS)
    ap.add_argument("--child-out", help=argparse.SUPPRESS)
    a = ap.parse_args(argv)
    if a.osim_child:
        Path(a.child_out).write_text(json.dumps(osim_child(json.loads(Path(a.osim_child).read_text()))))
        return 0
    sys.path.insert(0, str(REPO))
    from knee_drake.data import jam_release as jr

    if jr.mirror() is None:
        print("quad_force_opensim: the JAM mirror is absent (knee_drake.data.jam_release)", file=sys.stderr)
        return 2
    data = collect(a.osim_python)
    md = markdown(data)
    if a.md:
        Path(a.md).write_text(md)
    else:
        print(md)
    if a.json:
        Path(a.json).write_text(json.dumps(data, indent=1))
    if a.write_reference:
        write_reference(data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
