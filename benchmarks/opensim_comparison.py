"""Side-by-side: the same passive-flexion fall in Drake (knee_drake) and in OpenSim 4.x (the model
written by ``knee-drake export-osim``).

    python benchmarks/opensim_comparison.py [--osim-python /tmp/venv_osim/bin/python] [--scenario passive_flexion]

OpenSim lives in its own environment (``pip install opensim`` into a separate venv keeps the Drake
environment clean; the ``knee-drake[opensim]`` extra installs it into the same one). This script runs
in the Drake environment; the OpenSim half runs in ``--osim-python`` (default: this interpreter if it
can ``import opensim``, else ``$KNEE_DRAKE_OSIM_PYTHON`` or ``/tmp/venv_osim/bin/python``) as
``opensim_comparison.py --osim-child JOB.json``; that half imports only numpy and opensim.

Protocol (both programs): the 0° equilibrium pose is Drake's (phase 1 of the experiment: flexion held
at 0° for ``settle_time_s``, the other five coordinates free); OpenSim starts from that pose with
flexion locked for the same settle time, then both release the tibia and integrate the fall for
``duration_s``. Compared: wall time of the two simulations (Drake: the experiment's two simulate
phases; OpenSim: Manager.integrate), and the maximum differences of flexion vs time, and of internal
rotation, adduction and reference-point translation vs flexion over the first fall 0→peak.
Writes ``benchmarks/opensim_comparison.md`` and ``.json``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
DEFAULT_OSIM_PYTHON = "/tmp/venv_osim/bin/python"
SAMPLE_S = 0.01


# ---------------------------------------------------------------------------
# OpenSim half (numpy + opensim only)
# ---------------------------------------------------------------------------


def osim_child(job_path: str) -> dict:
    import opensim as osim

    job = json.loads(Path(job_path).read_text())
    model = osim.Model(job["osim"])
    state = model.initSystem()
    cs = model.getCoordinateSet()
    names = job["coordinates"]
    coords = [cs.get(n) for n in names]
    femur = model.getBodySet().get("femur")
    tibia = model.getBodySet().get("tibia")
    ref = osim.Vec3(*job["reference_point_m"])

    # 1. Joint convention check: the tibia pose for given coordinates vs Drake's.
    checks = []
    for q, X in zip(job["check_q"], job["check_X_FT"]):
        for c, v in zip(coords, q):
            c.setValue(state, float(v), False)
        model.realizePosition(state)
        T = tibia.findTransformBetween(state, femur)  # tibia frame in femur frame
        R = np.array([[T.R().get(i, j) for j in range(3)] for i in range(3)])
        p = np.array([T.p().get(i) for i in range(3)])
        checks.append({"rotation_err": float(np.max(np.abs(R - np.array(X["R"])))),
                       "translation_err_m": float(np.max(np.abs(p - np.array(X["p"]))))})

    # 2. The fall.
    state = model.initSystem()
    for c, v in zip(coords, job["q0"]):
        c.setValue(state, float(v), False)
        c.setSpeedValue(state, 0.0)
    coords[0].setLocked(state, True)
    model.realizeVelocity(state)

    def record(s, rows):
        model.realizePosition(s)
        q = [c.getValue(s) for c in coords]
        pr = tibia.findStationLocationInAnotherFrame(s, ref, femur)
        rows.append([s.getTime()] + q + [pr.get(0), pr.get(1), pr.get(2)])

    rows = []
    wall = cpu = 0.0
    steps = 0
    settle, duration = job["settle_time_s"], job["duration_s"]
    for phase, (t_end, locked) in enumerate(((settle, True), (settle + duration, False))):
        coords[0].setLocked(state, locked)
        manager = osim.Manager(model)
        manager.setIntegratorMethod(getattr(osim.Manager, "IntegratorMethod_" + job["integrator"]))
        manager.setIntegratorAccuracy(job["accuracy"])
        manager.setIntegratorMaximumStepSize(job.get("max_step_s", SAMPLE_S))
        state.setTime(state.getTime())
        manager.initialize(state)
        t = state.getTime()
        if phase == 0:
            record(state, rows)
        n = int(round((t_end - t) / SAMPLE_S))
        for k in range(1, n + 1):
            w, c = time.perf_counter(), time.process_time()
            state = manager.integrate(t + k * SAMPLE_S)
            wall += time.perf_counter() - w
            cpu += time.process_time() - c
            record(state, rows)
        try:
            steps += int(manager.getIntegrator().getNumStepsTaken())
        except Exception:
            pass
        state = osim.State(state)
    return {"wall_s": wall, "cpu_s": cpu, "rows": rows, "checks": checks, "opensim_version": osim.__version__, "steps": steps}


# ---------------------------------------------------------------------------
# Drake half
# ---------------------------------------------------------------------------


def drake_run(scenario_path: Path) -> dict:
    import warnings

    warnings.filterwarnings("ignore")
    import matplotlib

    matplotlib.use("Agg")
    import knee_drake.build.simulation as simulation
    from knee_drake.experiments import get_experiment
    from knee_drake.experiments.passive_flexion import schedule_for
    from knee_drake.app.scenarios import load_scenario

    scenario = load_scenario(scenario_path)
    scenario.output.plots = False
    if scenario.passive_flexion.mode != "gravity":
        raise SystemExit("opensim_comparison: needs a gravity-mode passive_flexion scenario")
    # Wall time of the stepping itself (the two simulate phases), best of 3.
    timing = {"simulate_wall_s": 0.0, "simulate_cpu_s": 0.0}
    original = simulation.simulate

    def timed(*a, **k):
        t, c = time.perf_counter(), time.process_time()
        out = original(*a, **k)
        timing["simulate_wall_s"] += time.perf_counter() - t
        timing["simulate_cpu_s"] += time.process_time() - c
        return out

    import knee_drake.experiments.passive_flexion as pf

    pf.simulate = timed
    best, result, best_cpu = None, None, float("inf")
    for _ in range(3):
        timing["simulate_wall_s"] = timing["simulate_cpu_s"] = 0.0
        t = time.perf_counter()
        result = get_experiment(scenario.experiment)(scenario)
        total = time.perf_counter() - t
        if best is None or timing["simulate_wall_s"] < best[0]:
            best = (timing["simulate_wall_s"], total)
        best_cpu = min(best_cpu, timing["simulate_cpu_s"])
    pf.simulate = original
    # The 0° equilibrium pose (phase 1 alone).
    schedule, _ = schedule_for(scenario.passive_flexion)
    sim = simulation.build_knee_sim(scenario, schedule=schedule)
    context = sim.diagram.CreateDefaultContext()
    pc = sim.knee.plant.GetMyMutableContextFromRoot(context)
    sim.knee.set_jcs(pc)
    simulation.simulate(sim, context, scenario.passive_flexion.settle_time_s, scenario.simulator_config)
    flex, add, internal = sim.knee.jcs(pc)
    X = sim.knee.X_FT(pc)
    q0 = [flex, add, internal, *X.translation()]
    # Convention-check poses: a few JCS states with translations.
    rng = np.random.default_rng(0)
    check_q, check_X = [], []
    ctx = sim.knee.plant.CreateDefaultContext()
    for _ in range(5):
        q = np.concatenate([rng.uniform([-0.1, -0.3, -0.5], [1.8, 0.3, 0.5]), rng.uniform(-0.01, 0.01, 3)])
        sim.knee.set_jcs(ctx, flexion=q[0], adduction=q[1], internal=q[2], translation_m=q[3:])
        Xc = sim.knee.X_FT(ctx)
        check_q.append(q.tolist())
        check_X.append({"R": Xc.rotation().matrix().tolist(), "p": Xc.translation().tolist()})
    return {"scenario": scenario, "table": result.timeseries, "simulate_wall_s": best[0], "simulate_cpu_s": best_cpu, "experiment_wall_s": best[1],
            "q0": [float(v) for v in q0], "check_q": check_q, "check_X_FT": check_X,
            "reference_point_m": sim.knee.anatomy.reference_point_m.tolist(),
            "time_step_s": scenario.plant_config.time_step}


def _grid_compare(flex_a, cols_a, flex_b, cols_b, top):
    grid = np.arange(1.0, top + 1e-9, 0.5)

    def on(fl, col):
        i = int(np.argmax(fl))
        f = np.maximum.accumulate(fl[: i + 1])
        keep = np.concatenate([[True], np.diff(f) > 1e-6])
        return np.interp(grid, f[keep], np.asarray(col)[: i + 1][keep], left=np.nan, right=np.nan)

    return grid, {k: on(flex_a, cols_a[k]) - on(flex_b, cols_b[k]) for k in cols_a}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="passive_flexion")
    ap.add_argument("--osim-python", default=None)
    ap.add_argument("--integrator", default="RungeKuttaMerson",
                    help="OpenSim Manager integrator (RungeKuttaMerson, CPodes, SemiExplicitEuler2, ...)")
    ap.add_argument("--accuracy", type=float, default=1e-4)
    ap.add_argument("--out", default=str(HERE))
    ap.add_argument("--osim-child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.osim_child:
        print("@@RESULT@@" + json.dumps(osim_child(args.osim_child)))
        return 0

    path = Path(args.scenario)
    if not path.is_file():
        path = REPO / "scenarios" / f"{args.scenario}.yaml"
    out = Path(args.out)
    osim_python = args.osim_python or os.environ.get("KNEE_DRAKE_OSIM_PYTHON")
    if osim_python is None:
        try:
            import opensim  # noqa: F401

            osim_python = sys.executable
        except ImportError:
            osim_python = DEFAULT_OSIM_PYTHON
    if not Path(osim_python).exists():
        msg = (f"OpenSim comparison skipped: no OpenSim interpreter ({osim_python} missing). Install with "
               f"`python3.12 -m venv /tmp/venv_osim && /tmp/venv_osim/bin/pip install opensim numpy`.")
        (out / "opensim_comparison.md").write_text(f"# Drake vs OpenSim\n\n{msg}\n")
        print(msg, file=sys.stderr)
        return 0

    from knee_drake.app.opensim_export import COORDINATES, export_osim

    print("[opensim] Drake run ...", file=sys.stderr, flush=True)
    d = drake_run(path)
    scenario = d["scenario"]
    osim_file = out / "opensim_comparison_knee.osim"
    export_osim(scenario, osim_file, source=str(path.relative_to(REPO) if path.is_relative_to(REPO) else path))
    job = {"osim": str(osim_file), "coordinates": list(COORDINATES), "q0": d["q0"],
           "settle_time_s": scenario.passive_flexion.settle_time_s, "duration_s": scenario.passive_flexion.duration_s,
           "reference_point_m": d["reference_point_m"], "check_q": d["check_q"], "check_X_FT": d["check_X_FT"],
           "integrator": args.integrator, "accuracy": args.accuracy}
    job_path = out / ".opensim_job.json"
    job_path.write_text(json.dumps(job))
    print(f"[opensim] OpenSim run ({osim_python}) ...", file=sys.stderr, flush=True)
    t = time.perf_counter()
    import tempfile

    with tempfile.TemporaryDirectory() as scratch:  # OpenSim writes opensim.log into its working directory
        proc = subprocess.run([osim_python, str(Path(__file__).resolve()), "--osim-child", str(job_path.resolve())],
                              capture_output=True, text=True, timeout=900, cwd=scratch)
    child_total = time.perf_counter() - t
    job_path.unlink(missing_ok=True)
    marker = [ln for ln in proc.stdout.splitlines() if ln.startswith("@@RESULT@@")]
    if not marker:
        raise SystemExit(f"OpenSim run failed:\n{proc.stderr[-3000:]}")
    o = json.loads(marker[-1][len("@@RESULT@@"):])
    rows = np.array(o["rows"])
    settle = scenario.passive_flexion.settle_time_s
    ref = np.array(d["reference_point_m"])
    o_t = rows[:, 0] - settle
    o_tab = {"time_s": o_t, "flexion_deg": np.degrees(rows[:, 1]), "adduction_deg": np.degrees(rows[:, 2]),
             "internal_rotation_deg": np.degrees(rows[:, 3])}
    disp = (rows[:, 7:10] - ref) * np.array([1.0, 1.0, -1.0]) * 1e3
    o_tab.update({"ref_anterior_mm": disp[:, 0], "ref_proximal_mm": disp[:, 1], "ref_medial_mm": disp[:, 2]})
    keep = o_t >= -1e-9
    o_tab = {k: v[keep] for k, v in o_tab.items()}
    dt = d["table"]
    cols = ("internal_rotation_deg", "adduction_deg", "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm")
    top = min(90.0, float(np.max(dt["flexion_deg"])), float(np.max(o_tab["flexion_deg"])))
    grid, diff = _grid_compare(np.asarray(o_tab["flexion_deg"]), {c: o_tab[c] for c in cols},
                               np.asarray(dt["flexion_deg"]), {c: dt[c] for c in cols}, top)
    dtrans = np.sqrt(diff["ref_anterior_mm"] ** 2 + diff["ref_proximal_mm"] ** 2 + diff["ref_medial_mm"] ** 2)
    f_o = np.interp(dt["time_s"], o_tab["time_s"], o_tab["flexion_deg"])
    both = dt["time_s"] <= o_tab["time_s"][-1]
    sim_time = settle + scenario.passive_flexion.duration_s

    def peak(tab, col):
        i = int(np.argmax(tab["flexion_deg"]))
        return float(np.max(np.abs(np.asarray(tab[col])[: i + 1])))

    res = {
        "scenario": str(path.relative_to(REPO) if path.is_relative_to(REPO) else path),
        "opensim_version": o["opensim_version"], "opensim_integrator": f"{args.integrator}, accuracy {args.accuracy:g}",
        "drake_time_step_s": d["time_step_s"], "simulated_s": sim_time,
        "drake_simulate_wall_s": d["simulate_wall_s"], "drake_experiment_wall_s": d["experiment_wall_s"],
        "opensim_integrate_wall_s": o["wall_s"], "opensim_process_wall_s": child_total,
        "wall_ratio_opensim_over_drake": o["wall_s"] / d["simulate_wall_s"],
        "drake_simulate_cpu_s": d["simulate_cpu_s"], "opensim_integrate_cpu_s": o.get("cpu_s"),
        "cpu_ratio_opensim_over_drake": o["cpu_s"] / d["simulate_cpu_s"] if o.get("cpu_s") else None,
        "drake_rtf": sim_time / d["simulate_wall_s"], "opensim_rtf": sim_time / o["wall_s"],
        "convention_check": o["checks"],
        "max_diff": {"flexion_vs_time_deg": float(np.max(np.abs(f_o - dt["flexion_deg"])[both])),
                     "internal_rotation_deg": float(np.nanmax(np.abs(diff["internal_rotation_deg"]))),
                     "adduction_deg": float(np.nanmax(np.abs(diff["adduction_deg"]))),
                     "translation_mm": float(np.nanmax(dtrans)), "grid_top_deg": top},
        "reached_flexion_deg": {"drake": float(np.max(dt["flexion_deg"])), "opensim": float(np.max(o_tab["flexion_deg"]))},
        "final_flexion_deg": {"drake": float(dt["flexion_deg"][-1]), "opensim": float(o_tab["flexion_deg"][-1])},
        "peak_abs_internal_rotation_deg": {"drake": peak(dt, "internal_rotation_deg"), "opensim": peak(o_tab, "internal_rotation_deg")},
        "posterior_shift_at_top_mm": {"drake": float(-np.interp(top, np.maximum.accumulate(dt["flexion_deg"]), dt["ref_anterior_mm"])),
                                      "opensim": float(-np.interp(top, np.maximum.accumulate(o_tab["flexion_deg"]), o_tab["ref_anterior_mm"]))},
        "q0": d["q0"],
    }
    (out / "opensim_comparison.json").write_text(json.dumps(res, indent=2))
    write_markdown(res, out / "opensim_comparison.md")
    print(json.dumps({k: res[k] for k in ("wall_ratio_opensim_over_drake", "cpu_ratio_opensim_over_drake", "max_diff")}, indent=1), file=sys.stderr)
    return 0


def write_markdown(r: dict, path: Path) -> None:
    m = r["max_diff"]
    cc = r["convention_check"]
    lines = [
        "# Drake vs OpenSim: the same spherical knee, passive flexion under gravity", "",
        f"Generated by `python benchmarks/opensim_comparison.py` (scenario `{r['scenario']}`). The OpenSim model is "
        "the one `knee-drake export-osim` writes (mapping: `knee_drake/app/opensim_export.py` docstring): same bodies, "
        "12 `Blankevoort1991Ligament`s, the same 6-DOF Grood–Suntay joint (`CustomJoint`), sphere/half-space "
        "`HuntCrossleyForce` contact matched to our linear contact at 100 N per condyle, joint damping as "
        "`ExpressionBasedCoordinateForce`s. Both start from Drake's 0° equilibrium pose, hold flexion for the settle "
        "time (Drake: PD hold; OpenSim: locked coordinate), then release the tibia.", "",
        f"- OpenSim {r['opensim_version']} ({r['opensim_integrator']}); Drake SAP, time step {1e3 * r['drake_time_step_s']:g} ms.",
        f"- Joint-convention check (5 random JCS poses, tibia pose in the femur frame, OpenSim vs Drake): max rotation-matrix "
        f"error {max(c['rotation_err'] for c in cc):.1e}, translation error {max(c['translation_err_m'] for c in cc):.1e} m.", "",
        "## Speed", "",
        "| | simulated (s) | wall (s) | real-time factor |", "|---|---:|---:|---:|",
        f"| Drake (knee_drake, the experiment's two simulate phases, best of 3) | {r['simulated_s']:.2f} | {r['drake_simulate_wall_s']:.2f} | {r['drake_rtf']:.2f} |",
        f"| OpenSim (Manager.integrate, one run) | {r['simulated_s']:.2f} | {r['opensim_integrate_wall_s']:.2f} | {r['opensim_rtf']:.2f} |",
        "", f"OpenSim / Drake wall-time ratio: **{r['wall_ratio_opensim_over_drake']:.2f}**"
        + (f"; process CPU time ratio (the machine is shared: the stable one): **{r['cpu_ratio_opensim_over_drake']:.2f}** "
           f"(OpenSim {r['opensim_integrate_cpu_s']:.2f} s, Drake best of 3 {r['drake_simulate_cpu_s']:.2f} s)"
           if r.get("cpu_ratio_opensim_over_drake") else "") + ".", "",
        "## Agreement (first fall 0→peak)", "",
        "| quantity | max |OpenSim − Drake| |", "|---|---:|",
        f"| flexion vs time (deg) | {m['flexion_vs_time_deg']:.2f} |",
        f"| internal rotation vs flexion (deg, 1°…{m['grid_top_deg']:.0f}°) | {m['internal_rotation_deg']:.2f} |",
        f"| adduction vs flexion (deg) | {m['adduction_deg']:.2f} |",
        f"| reference-point translation vs flexion (mm, 3D) | {m['translation_mm']:.2f} |", "",
        "| | Drake | OpenSim |", "|---|---:|---:|",
        f"| reached flexion (deg) | {r['reached_flexion_deg']['drake']:.2f} | {r['reached_flexion_deg']['opensim']:.2f} |",
        f"| final flexion (deg) | {r['final_flexion_deg']['drake']:.2f} | {r['final_flexion_deg']['opensim']:.2f} |",
        f"| peak |internal rotation| in the fall (deg) | {r['peak_abs_internal_rotation_deg']['drake']:.2f} | {r['peak_abs_internal_rotation_deg']['opensim']:.2f} |",
        f"| posterior shift of the reference point at {m['grid_top_deg']:.0f}° (mm) | {r['posterior_shift_at_top_mm']['drake']:.2f} | {r['posterior_shift_at_top_mm']['opensim']:.2f} |",
        "", "Known modelling differences: Hertzian (OpenSim) vs linear (Drake) contact law, matched at 100 N; the "
        "plateaus are unbounded half-spaces in OpenSim and bounded boxes in Drake; joint damping acts on coordinate "
        "rates in OpenSim and on the angular-velocity vector in Drake; the 0° hold is a locked coordinate in "
        "OpenSim and a stiff PD hold in Drake.", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
