"""Our static optimization vs OpenSim's on subject01's walk, on the same musculoskeletal geometry.

    python benchmarks/static_optimization_subject01.py [--osim-python /work/osim_venv/bin/python]

The geometry and the required generalised forces come from OpenSim 4.6 on gait2354 scaled to
subject01 with the same reserves as ``opensim_static_optimization.py``: MuscleAnalysis (muscle
lengths and moment arms about all 23 coordinates, on the 6 Hz filtered IK) and InverseDynamicsTool
(the same filter, external loads). Our half (``knee_drake.model.static_optimization`` with
``knee_drake.laws.muscle``'s curves and a rigid tendon) solves every frame: min Σa² + Σρ² with each
reserve ρ scaled by the same optimal force as OpenSim's (pelvis 100, others 10 N·m), i.e. OpenSim's
cost. Our muscle forces then go back to OpenSim's JointReaction for the knee reaction, compared with
the one from OpenSim's own static optimization (``tests/references/opensim_so_subject01.csv``).
Differences come from the curves (De Groote 2016 shapes vs OpenSim's Thelen 2003) and from the
muscle-speed estimate (finite differences of the analysed lengths). Writes
``benchmarks/static_optimization_subject01.md`` and ``tests/references/so_subject01_ours.csv``.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
sys.path.insert(0, str(HERE))
from opensim_static_optimization import MASS_KG, G, Setup, read_sto  # noqa: E402

OSIM_REF = REPO / "tests" / "references" / "opensim_so_subject01.csv"
OURS_CSV = REPO / "tests" / "references" / "so_subject01_ours.csv"
OUT_MD = HERE / "static_optimization_subject01.md"
# subject01's right-leg events (sdf/fullbody/README.md, measured GRF): heel strikes, toe-off (s)
RIGHT_HS, RIGHT_HS_NEXT, RIGHT_TO = 0.618, 1.853, 1.410
TIMING_MUSCLES = ("vas_int_r", "rect_fem_r", "bifemlh_r", "med_gas_r", "soleus_r", "tib_ant_r")
TIMING_THRESHOLD = 0.2  # "active": activation above 20 % of the muscle's own peak over the cycle
INPUTS_JSON = REPO / "tests" / "references" / "so_subject01_inputs.json"


def sparse_inputs(d: dict) -> dict:
    """OpenSim's prepared inputs, rounded (1e-7 m, 1e-4 N·m) and with only the moment arms of the
    muscles that cross each coordinate (the committed reference ``so_subject01_inputs.json``)."""
    arms = {}
    for c, A in d["moment_arms"].items():
        A = np.round(np.array(A), 7)
        cols = [k for k in range(A.shape[1]) if np.any(A[:, k] != 0.0)]
        if cols:
            arms[c] = {d["muscles"][k]["name"]: A[:, k].tolist() for k in cols}
    return {"source": f"OpenSim {d['version']} MuscleAnalysis + InverseDynamicsTool on subject01_walk1 (gait2354 "
                      "scaled to subject01, 6 Hz filtered IK, grf.xml loads); benchmarks/static_optimization_subject01.py",
            "time": d["time"], "muscles": d["muscles"], "reserves": d["reserves"],
            "lengths": np.round(np.array(d["lengths"]), 7).tolist(), "moment_arms": arms,
            "tau": {c: np.round(np.array(v), 4).tolist() for c, v in d["tau"].items()}}


def run_ours(inp: dict, solver: str = "daqp") -> dict:
    """Our static optimization on the prepared inputs: per frame muscle forces (N), activations,
    reserve torques (N·m, in ``coords`` order), solve times (s), and the constraint residual (N·m)."""
    from knee_drake.laws.muscle import MuscleParams
    from knee_drake.model.static_optimization import StaticOptimizer, muscle_force_capacity

    t = np.array(inp["time"])
    params = [MuscleParams(**p) for p in inp["muscles"]]
    names = [p.name for p in params]
    L = np.array(inp["lengths"])
    V = np.gradient(L, t, axis=0)
    res_coord = [r["coordinate"] for r in inp["reserves"]]
    coords = [c for c in inp["tau"] if c in res_coord]  # the unlocked coordinates (each has a reserve)
    T_res = np.array([next(r["optimal_force"] for r in inp["reserves"] if r["coordinate"] == c) for c in coords])
    so = StaticOptimizer(len(params), len(coords), reserve_torque_Nm=T_res, reserve_weight=1.0, solver=solver)
    F = np.zeros((len(t), len(params)))
    act, rho, resid = np.zeros_like(F), np.zeros((len(t), len(coords))), np.zeros(len(t))
    solve = []
    for i in range(len(t)):
        R = np.zeros((len(coords), len(params)))
        for j, c in enumerate(coords):
            for n, col in inp["moment_arms"].get(c, {}).items():
                R[j, names.index(n)] = col[i]
        Fa, Fp = muscle_force_capacity(params, L[i], V[i])
        tau = np.array([inp["tau"][c][i] for c in coords])
        r = so.solve(R, Fa, Fp, tau)
        if not r.success:
            raise RuntimeError(f"static optimization failed at t = {t[i]:.3f} s")
        F[i], act[i], rho[i] = r.muscle_force_N, r.activation, r.reserve_torque_Nm
        resid[i] = float(np.max(np.abs(R @ F[i] + rho[i] - tau)))
        solve.append(r.solve_time_s)
    return {"time": t, "names": names, "coords": coords, "force": F, "activation": act, "reserve": rho,
            "solve_s": np.array(solve), "residual": resid}


# ---------------------------------------------------------------------------
# OpenSim half (numpy + opensim only)
# ---------------------------------------------------------------------------


def osim_prepare(shared: str, out_json: str) -> None:
    import opensim as osim

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        setup = Setup(Path(shared) / "data", tmp)
        model = osim.Model(str(setup.model_file))
        model.initSystem()
        muscles = [model.getMuscles().get(i) for i in range(model.getMuscles().getSize())]
        coords = [model.getCoordinateSet().get(i).getName() for i in range(model.getCoordinateSet().getSize())]
        params = [{"name": m.getName(), "max_isometric_force_N": m.getMaxIsometricForce(),
                   "optimal_fiber_length_m": m.getOptimalFiberLength(),
                   "tendon_slack_length_m": m.getTendonSlackLength(),
                   "pennation_angle_at_optimal_rad": m.getPennationAngleAtOptimalFiberLength(),
                   "max_contraction_velocity_per_s": m.getMaxContractionVelocity()} for m in muscles]
        reserves = []
        for i in range(model.getForceSet().getSize()):
            f = model.getForceSet().get(i)
            if f.getName().startswith("reserve_"):
                ca = osim.CoordinateActuator.safeDownCast(f)
                reserves.append({"name": f.getName(), "coordinate": ca.get_coordinate(),
                                 "optimal_force": ca.getOptimalForce()})
        ma = osim.MuscleAnalysis()
        ma.setName("MuscleAnalysis")
        ma.setComputeMoments(True)
        ma.setStartTime(setup.t0)
        ma.setEndTime(setup.t1)
        setup.run("ma", ma)
        lc, ld = read_sto(tmp / "ma_MuscleAnalysis_Length.sto")
        names = [p["name"] for p in params]
        t = ld[:, 0]
        lengths = ld[:, [lc.index(n) for n in names]]
        arms = {}
        for c in coords:
            f = tmp / f"ma_MuscleAnalysis_MomentArm_{c}.sto"
            if f.is_file():
                ac, ad = read_sto(f)
                arms[c] = ad[:, [ac.index(n) for n in names]].tolist()
        idt = osim.InverseDynamicsTool()
        idt.setModelFileName(str(setup.model_file))
        idt.setCoordinatesFileName(str(setup.ik))
        idt.setLowpassCutoffFrequency(6.0)
        idt.setExternalLoadsFileName(str(setup.ext_file))
        idt.setStartTime(setup.t0)
        idt.setEndTime(setup.t1)
        idt.setResultsDir(str(tmp))
        idt.setOutputGenForceFileName("id.sto")
        excl = osim.ArrayStr()
        excl.append("Actuators")
        idt.setExcludedForces(excl)
        idt.run()
        ic, idd = read_sto(tmp / "id.sto")
        tau = {}
        for c in coords:
            col = next((k for k in (f"{c}_moment", f"{c}_force") if k in ic), None)
            if col is not None:
                tau[c] = np.interp(t, idd[:, 0], idd[:, ic.index(col)]).tolist()
    Path(out_json).write_text(json.dumps({"time": t.tolist(), "muscles": params, "reserves": reserves,
                                          "lengths": lengths.tolist(), "moment_arms": arms, "tau": tau,
                                          "version": osim.__version__}))


def osim_joint_reaction(shared: str, forces_sto: str, out_json: str) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        setup = Setup(Path(shared) / "data", Path(tmp))
        t, F = setup.knee_reaction(Path(forces_sto))
    Path(out_json).write_text(json.dumps({"time": t.tolist(), "F": F.tolist()}))


# ---------------------------------------------------------------------------
# Drake-environment half
# ---------------------------------------------------------------------------


def write_forces_sto(path: Path, t, names, F) -> None:
    lines = ["ours_static_optimization_force", "version=1", f"nRows={len(t)}", f"nColumns={len(names) + 1}",
             "inDegrees=no", "endheader", "\t".join(["time", *names])]
    lines += ["\t".join([f"{t[i]:.8f}", *[f"{v:.6f}" for v in F[i]]]) for i in range(len(t))]
    path.write_text("\n".join(lines) + "\n")


def cycle_pct(t: float) -> float:
    """% of subject01's right gait cycle (0 = right heel strike) at time t (s)."""
    T = RIGHT_HS_NEXT - RIGHT_HS
    return 100.0 * (((t - RIGHT_HS) % T) / T)


def active_windows(pct: np.ndarray, a: np.ndarray, threshold: float = TIMING_THRESHOLD) -> list[tuple[float, float]]:
    """Windows (% cycle, start-end) where a > threshold x max(a), the frames taken in cycle order."""
    o = np.argsort(pct)
    p, x = pct[o], a[o] > threshold * np.max(a)
    out, start = [], None
    for k in range(len(p)):
        if x[k] and start is None:
            start = p[k]
        if start is not None and (not x[k] or k == len(p) - 1):
            out.append((start, p[k - 1] if not x[k] else p[k]))
            start = None
    return out


def peaks(t, mag, stance):
    ts, m = t[stance], mag[stance]
    mid = 0.5 * (ts[0] + ts[-1])
    a, b = ts <= mid, ts > mid
    return (float(m[a].max()), float(ts[a][np.argmax(m[a])])), (float(m[b].max()), float(ts[b][np.argmax(m[b])]))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default="/work/shared")
    ap.add_argument("--osim-python", default=None, help="Python with opensim (default: knee_drake.paths.osim_python's lookup)")
    ap.add_argument("--osim-prepare")
    ap.add_argument("--osim-jr", nargs=2)
    a = ap.parse_args(argv)
    if a.osim_prepare:
        osim_prepare(a.shared, a.osim_prepare)
        return 0
    if a.osim_jr:
        osim_joint_reaction(a.shared, *a.osim_jr)
        return 0
    sys.path.insert(0, str(REPO))
    from knee_drake.paths import osim_python

    a.osim_python = osim_python(a.osim_python) or sys.exit("no OpenSim interpreter (--osim-python, $KNEE_DRAKE_OSIM_PYTHON)")
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        prep = tmp / "prep.json"
        subprocess.run([a.osim_python, __file__, "--shared", a.shared, "--osim-prepare", str(prep)], check=True,
                       capture_output=True, cwd=tmp)
        INPUTS_JSON.write_text(json.dumps(sparse_inputs(json.loads(prep.read_text()))))
        inp = json.loads(INPUTS_JSON.read_text())
        ours = run_ours(inp)
        t, F, rho, coords, solve = ours["time"], ours["force"], ours["reserve"], ours["coords"], ours["solve_s"]
        params = inp["muscles"]
        names = [p["name"] for p in params] + [f"reserve_{c}" for c in coords]
        forces = tmp / "ours_force.sto"
        write_forces_sto(forces, t, names, np.hstack([F, rho]))
        jr = tmp / "jr.json"
        subprocess.run([a.osim_python, __file__, "--shared", a.shared, "--osim-jr", str(forces), str(jr)], check=True,
                       capture_output=True, cwd=tmp)
        j = json.loads(jr.read_text())
    bw = MASS_KG * G
    tj, Fj = np.array(j["time"]), np.array(j["F"])
    mag = np.linalg.norm(Fj, axis=1) / bw
    with OSIM_REF.open() as f:
        ref = list(csv.DictReader(line for line in f if not line.startswith("#")))
    rt = np.array([float(r["time_s"]) for r in ref])
    rmag = np.array([float(r["knee_reaction_BW"]) for r in ref])
    stance = np.array([float(r["right_grf_vy_N"]) for r in ref]) > 20.0
    mag_r = np.interp(rt, tj, mag)
    (o1, to1), (o2, to2) = peaks(rt, rmag, stance)
    (u1, tu1), (u2, tu2) = peaks(rt, mag_r, stance)
    ix = {p["name"]: k for k, p in enumerate(params)}
    ki = coords.index("knee_angle_r")
    with OURS_CSV.open("w", newline="") as f:
        f.write("# Our static optimization (knee_drake.model.static_optimization, laws.muscle curves, rigid tendon) on "
                "OpenSim's subject01 geometry and inverse dynamics; knee reaction by OpenSim JointReaction from our "
                "forces; written by benchmarks/static_optimization_subject01.py\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["time_s", "gait_cycle_pct", "knee_reaction_BW", "reserve_knee_angle_r_Nm", "vas_int_r_N",
                    "rect_fem_r_N", "med_gas_r_N", "bifemlh_r_N", "soleus_r_N",
                    *[f"{n}_activation" for n in TIMING_MUSCLES]])
        for i in range(len(t)):
            w.writerow([f"{t[i]:.4f}", f"{cycle_pct(t[i]):.1f}", f"{np.interp(t[i], tj, mag):.4f}", f"{rho[i, ki]:.3f}",
                        *[f"{F[i, ix[n]]:.1f}" for n in ("vas_int_r", "rect_fem_r", "med_gas_r", "bifemlh_r",
                                                          "soleus_r")],
                        *[f"{ours['activation'][i, ix[n]]:.4f}" for n in TIMING_MUSCLES]])
    lines = ["# Our static optimization vs OpenSim's on subject01 (same geometry, same inverse dynamics)", "",
             "Generated by `benchmarks/static_optimization_subject01.py` (protocol in its docstring).", "",
             f"- Frames: {len(t)} ({t[0]:.3f}-{t[-1]:.3f} s); {len(params)} muscles, {len(coords)} coordinates with "
             f"reserves; DAQP median solve {1000 * np.median(solve):.3f} ms, max {1000 * np.max(solve):.3f} ms; max "
             f"|R·F + reserves - τ| {ours['residual'].max():.1e} N·m.",
             f"- Knee reaction (magnitude, right stance halves): OpenSim SO **{o1:.2f} BW** at {to1:.3f} s and "
             f"**{o2:.2f} BW** at {to2:.3f} s; ours **{u1:.2f} BW** at {tu1:.3f} s ({100 * (u1 / o1 - 1):+.1f} %) and "
             f"**{u2:.2f} BW** at {tu2:.3f} s ({100 * (u2 / o2 - 1):+.1f} %).",
             f"- RMS difference of the knee reaction over the window: {np.sqrt(np.mean((mag_r - rmag) ** 2)):.3f} BW; "
             f"swing max ours {mag_r[~stance & (rt > rt[stance][-1])].max():.2f} vs OpenSim "
             f"{rmag[~stance & (rt > rt[stance][-1])].max():.2f} BW.",
             f"- Max |reserve| (N·m): knee {np.abs(rho[:, ki]).max():.2f}, hip "
             f"{np.abs(rho[:, coords.index('hip_flexion_r')]).max():.2f}, ankle "
             f"{np.abs(rho[:, coords.index('ankle_angle_r')]).max():.2f}.",
             "", "## Activation timing (our static optimization on subject01's geometry)", "",
             f"% of the right gait cycle (heel strike {RIGHT_HS} s = 0 %, toe-off {RIGHT_TO} s = "
             f"{cycle_pct(RIGHT_TO):.0f} %; the IK window 0.4-1.6 s covers the cycle with frames from two cycles); "
             f"'active' = activation above {TIMING_THRESHOLD:.0%} of the muscle's own peak. Published windows of "
             "healthy walking, for comparison (surface EMG): vasti from terminal swing through loading response, the "
             "one activation present in 100 % of strides (Di Nardo et al. 2015, statistical gait analysis of vastus "
             "medialis / lateralis in 30 young women, PubMed 26198265); rectus femoris at the start of the cycle, "
             "around foot-off and in terminal swing (Di Nardo & Fioretti 2013, J Electromyogr Kinesiol 23:56-61); "
             "lateral gastrocnemius in mid-stance and silent in early swing, tibialis anterior around toe-off and "
             "before heel strike ('Electric discharge patterns of ankle muscles during the normal gait cycle', 147 "
             "healthy adults). Static optimization has no activation dynamics and no EMG-like pre-activation, so it "
             "is expected to miss activity that anticipates a moment.", "",
             "| muscle | peak activation | active (% cycle) |", "|---|---|---|"]
    pct = np.array([cycle_pct(x) for x in t])
    for n in TIMING_MUSCLES:
        a_n = ours["activation"][:, ix[n]]
        win = ", ".join(f"{a0:.0f}-{a1:.0f}" for a0, a1 in active_windows(pct, a_n))
        lines.append(f"| {n} | {a_n.max():.2f} | {win} |")
    knee_muscles = ("vas_int_r", "rect_fem_r", "bifemlh_r", "bifemsh_r", "med_gas_r", "grac_r", "sar_r", "tfl_r")
    swing = ~stance & (rt > rt[stance][-1])
    i_sw = int(np.flatnonzero(swing)[np.argmax(mag_r[swing])])
    lines += ["", "## Knee-crossing muscle forces, ours vs OpenSim's static optimization (N)", "",
              f"Peak over the right stance, and at the frame of our largest late-swing knee reaction (t = {rt[i_sw]:.3f} s, "
              f"{cycle_pct(rt[i_sw]):.0f} % cycle: ours {mag_r[i_sw]:.2f} BW, OpenSim {rmag[i_sw]:.2f} BW).", "",
              "| muscle | stance peak ours | stance peak OpenSim | late swing ours | late swing OpenSim |",
              "|---|---|---|---|---|"]
    for n in knee_muscles:
        o_n = np.array([float(r[f"{n}_N"]) for r in ref])
        u_n = np.interp(rt, t, F[:, ix[n]])
        lines.append(f"| {n} | {u_n[stance].max():.0f} | {o_n[stance].max():.0f} | {u_n[i_sw]:.0f} | {o_n[i_sw]:.0f} |")
    lines += ["", "Per-frame values: `tests/references/so_subject01_ours.csv`."]
    OUT_MD.write_text("\n".join(lines) + "\n")
    print(OUT_MD.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
