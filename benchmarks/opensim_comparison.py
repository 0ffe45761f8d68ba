"""Side-by-side: the same passive-flexion fall in Drake (knee_drake) and in OpenSim 4.x (the model
written by ``knee-drake export-osim``).

    python benchmarks/opensim_comparison.py [--osim-python /work/osim_venv/bin/python] [--scenario passive_flexion] [--levers]
        [--set KEY=VALUE ...] [--osim-accuracies 1e-3,1e-5]
    python benchmarks/opensim_comparison.py --ratio-rounds 3 [--ratio-steps 0.002,0.0025,0.003] [--osim-accuracies ...]
    python benchmarks/opensim_comparison.py --overhead      # what the Drake timer holds besides the steps

OpenSim lives in its own environment (``pip install opensim`` into a separate venv keeps the Drake
environment clean; the ``knee-drake[opensim]`` extra installs it into the same one). This script runs
in the Drake environment; the OpenSim half runs in ``--osim-python`` (default: the lookup of
:func:`knee_drake.paths.osim_python`: ``$KNEE_DRAKE_OSIM_PYTHON``, else this interpreter if it can
``import opensim``, else ``/work/osim_venv/bin/python``) as
``opensim_comparison.py --osim-child JOB.json``; that half imports only numpy and opensim.

Protocol: Drake runs the experiment (phase 1: flexion held at 0° by the PD rig for ``settle_time_s``,
the other five coordinates free; phase 2: the release and the fall for ``duration_s``). OpenSim starts
the fall from Drake's release state: the six coordinates and their rates (Drake's generalized
velocities are the joint's angular/translational velocity; converted to coordinate rates) at the end
of Drake's phase 1 (``--release locked``: the earlier protocol, Drake's pose at rest with flexion
locked for the settle time in OpenSim, i.e. OpenSim's own 0° equilibrium). Compared: CPU and wall
time of the fall in both programs (Drake: the experiment's fall phase, best of 3; OpenSim:
Manager.integrate), and the maximum differences of flexion vs time (whole run and first fall), and of
internal rotation, adduction and reference-point translation (from the release pose) vs flexion over
the first fall 0→peak. ``--levers`` adds the cause study (:data:`LEVERS`); ``--osim-accuracies`` further OpenSim runs of the
same fall at other accuracies (SimTK's default 1e-3 is what ``Manager`` uses unless set, 1e-5 is
``ForwardTool``'s default). Writes ``benchmarks/opensim_comparison.md`` and ``.json``.
``--ratio-rounds N`` (:func:`interleaved_ratio`): only the ratio, Drake at each ``--ratio-steps`` and
OpenSim at each accuracy interleaved round by round (``OUT/opensim_ratio.json``). ``--overhead``
(:func:`timer_overhead`): the Simulator's construction, ``Initialize``, the first steps and the
chunking inside the Drake timer.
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

    # 2. The fall. release "locked": from q0 at rest, flexion locked for the settle time, then free;
    # "state": free from Drake's release state (q0, qdot0) at t = settle (no OpenSim settle phase).
    settle, duration = job["settle_time_s"], job["duration_s"]
    from_state = job.get("release", "locked") == "state"
    state = model.initSystem()
    for c, v, w in zip(coords, job["q0"], job.get("qdot0", [0.0] * 6) if from_state else [0.0] * 6):
        c.setValue(state, float(v), False)
        c.setSpeedValue(state, float(w))
    if from_state:
        state.setTime(settle)
    model.realizeVelocity(state)

    def record(s, rows):
        model.realizePosition(s)
        q = [c.getValue(s) for c in coords]
        pr = tibia.findStationLocationInAnotherFrame(s, ref, femur)
        rows.append([s.getTime()] + q + [pr.get(0), pr.get(1), pr.get(2)])

    rows = []
    phase_wall, phase_cpu = [], []
    steps = 0
    phases = ((settle + duration, False),) if from_state else ((settle, True), (settle + duration, False))
    for phase, (t_end, locked) in enumerate(phases):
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
        wall = cpu = 0.0
        for k in range(1, n + 1):
            w, c = time.perf_counter(), time.process_time()
            state = manager.integrate(t + k * SAMPLE_S)
            wall += time.perf_counter() - w
            cpu += time.process_time() - c
            record(state, rows)
        phase_wall.append(wall)
        phase_cpu.append(cpu)
        try:
            steps += int(manager.getIntegrator().getNumStepsTaken())
        except Exception:
            pass
        state = osim.State(state)
    # The fall (the last, free phase) is what both programs integrate from the same state.
    return {"wall_s": phase_wall[-1], "cpu_s": phase_cpu[-1], "phase_wall_s": phase_wall, "phase_cpu_s": phase_cpu, "rows": rows, "checks": checks, "opensim_version": osim.__version__, "steps": steps}


# ---------------------------------------------------------------------------
# Drake half
# ---------------------------------------------------------------------------


def _coordinate_rate_damper(d_N_m_s: float):
    """For the cause study only: ``extra_systems`` hook adding OpenSim's form of the joint damping to
    Drake (−d·q̇ on each of the three JCS angles, applied as the power-equivalent generalized force
    τ = −d Nᵀ N w on the joint's angular velocity w, N = ∂(angle rates)/∂w), so that Drake with
    its own angular damping off runs the exported model's damping. A Python callback per step."""
    from pydrake.systems.framework import LeafSystem

    def hook(builder, knee):
        plant = knee.plant
        nq, nv, v0 = plant.num_positions(), plant.num_velocities(), knee.v_start
        scratch = plant.CreateDefaultContext()

        class Damper(LeafSystem):
            def __init__(self):
                super().__init__()
                self.DeclareVectorInputPort("state", nq + nv)
                self.DeclareVectorOutputPort("generalized_force", nv, self._calc)

            def _calc(self, context, output):
                x = self.get_input_port().Eval(context)
                plant.SetPositions(scratch, x[:nq])
                N = np.column_stack([plant.MapVelocityToQDot(scratch, np.eye(nv)[:, v0 + i])[knee.q_start:knee.q_start + 3]
                                     for i in range(3)])  # angle rates per unit angular velocity
                tau = np.zeros(nv)
                tau[v0:v0 + 3] = -d_N_m_s * N.T @ (N @ x[nq + v0:nq + v0 + 3])
                output.SetFromVector(tau)

        damper = builder.AddSystem(Damper())
        builder.Connect(plant.get_state_output_port(), damper.get_input_port())
        knee.connect_generalized_force(builder, damper.get_output_port())
        return {}

    return hook


def drake_run(scenario_path: Path, overrides=(), repeats: int = 3, coordinate_damping_N_m_s: float | None = None) -> dict:
    """The Drake half: the experiment ``repeats`` times (timing), then phase 1 alone for the release
    state. ``coordinate_damping_N_m_s`` (cause study): the joint damping in OpenSim's form instead
    of Drake's (:func:`_coordinate_rate_damper`; Drake's own angular damping is set to 0)."""
    import warnings

    warnings.filterwarnings("ignore")
    import matplotlib

    matplotlib.use("Agg")
    import knee_drake.build.simulation as simulation
    from knee_drake.experiments import get_experiment
    from knee_drake.experiments.passive_flexion import schedule_for
    from knee_drake.app.scenarios import load_scenario

    scenario = load_scenario(scenario_path, overrides)
    scenario.output.plots = False
    import knee_drake.experiments.passive_flexion as pf

    original_build = simulation.build_knee_sim
    build = original_build
    if coordinate_damping_N_m_s is not None:
        scenario.knee.joint_angular_damping_N_m_s = 0.0
        hook = _coordinate_rate_damper(coordinate_damping_N_m_s)

        def build(*a, extra_systems=None, **k):
            def both(builder, knee):
                logs = extra_systems(builder, knee) if extra_systems is not None else {}
                hook(builder, knee)
                return logs

            return original_build(*a, extra_systems=both, **k)

        pf.build_knee_sim = build
    if scenario.passive_flexion.mode != "gravity":
        raise SystemExit("opensim_comparison: needs a gravity-mode passive_flexion scenario")
    # Wall time of the stepping itself (the two simulate phases), best of 3.
    calls = []  # (wall s, CPU s) of each simulate call: the settle, then the fall
    original = simulation.simulate

    def timed(*a, **k):
        t, c = time.perf_counter(), time.process_time()
        out = original(*a, **k)
        calls.append((time.perf_counter() - t, time.process_time() - c))
        return out

    pf.simulate = timed
    best, result = None, None
    fall_wall = fall_cpu = best_cpu = float("inf")
    for _ in range(repeats):
        calls.clear()
        t = time.perf_counter()
        result = get_experiment(scenario.experiment)(scenario)
        total = time.perf_counter() - t
        wall_sum = sum(c[0] for c in calls)
        if best is None or wall_sum < best[0]:
            best = (wall_sum, total)
        best_cpu = min(best_cpu, sum(c[1] for c in calls))
        fall_wall, fall_cpu = min(fall_wall, calls[-1][0]), min(fall_cpu, calls[-1][1])
    pf.simulate = original
    pf.build_knee_sim = original_build
    # The 0° equilibrium pose (phase 1 alone).
    schedule, _ = schedule_for(scenario.passive_flexion)
    sim = build(scenario, schedule=schedule)
    context = sim.diagram.CreateDefaultContext()
    pc = sim.knee.plant.GetMyMutableContextFromRoot(context)
    sim.knee.set_jcs(pc)
    simulation.simulate(sim, context, scenario.passive_flexion.settle_time_s, scenario.simulator_config)
    q0 = _osim_coordinates(sim.knee, pc)
    # The release velocity in OpenSim's coordinate rates (Drake's generalized velocities are the
    # joint's angular and translational velocity, not coordinate rates): central difference of the
    # coordinates along qdot = N(q) v.
    plant = sim.knee.plant
    q, qdot = plant.GetPositions(pc), plant.MapVelocityToQDot(pc, plant.GetVelocities(pc))
    scratch, h = plant.CreateDefaultContext(), 1e-6
    ends = []
    for sign in (1.0, -1.0):
        plant.SetPositions(scratch, q + sign * h * qdot)
        ends.append(_osim_coordinates(sim.knee, scratch))
    qdot0 = (ends[0] - ends[1]) / (2.0 * h)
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
    return {"scenario": scenario, "table": result.timeseries, "simulate_wall_s": best[0], "simulate_cpu_s": best_cpu,
            "fall_wall_s": fall_wall, "fall_cpu_s": fall_cpu, "experiment_wall_s": best[1],
            "q0": [float(v) for v in q0], "qdot0": [float(v) for v in qdot0], "check_q": check_q, "check_X_FT": check_X,
            "reference_point_m": sim.knee.anatomy.reference_point_m.tolist(),
            "time_step_s": scenario.plant_config.time_step}


def interleaved_ratio(path: Path, osim_python: str, out: Path, integrator: str, steps_s, accuracies,
                      rounds: int = 3, overrides=()) -> dict:
    """The ratio measured interleaved in one run: per round, Drake's fall (one run of the experiment,
    the comparison's timer) at each time step of ``steps_s``, then OpenSim's fall at each accuracy of
    ``accuracies`` from the scenario's own release state. CPU s of every run, their minima and
    medians, and OpenSim / Drake of the minima per (step, accuracy); each Drake step's agreement with
    OpenSim at the first accuracy (from its own release state)."""
    from knee_drake.app.opensim_export import DEFAULT_REFERENCE_FORCE_N, export_osim
    from knee_drake.app.scenarios import load_scenario

    scenario = load_scenario(path, overrides)
    osim_file = out / "opensim_comparison_knee.osim"
    source = str(path.relative_to(REPO) if path.is_relative_to(REPO) else path)  # as run_pair writes it
    export_osim(scenario, osim_file, source=source, reference_force_N=DEFAULT_REFERENCE_FORCE_N)
    drake = {dt: [] for dt in steps_s}
    osim = {acc: [] for acc in accuracies}
    runs = {}
    for rnd in range(rounds):
        for dt in steps_s:
            d = drake_run(path, list(overrides) + [f"plant_config.time_step={dt}"], repeats=1)
            drake[dt].append(d["fall_cpu_s"])
            runs.setdefault(dt, d)
            print(f"[ratio] round {rnd} Drake {1e3 * dt:g} ms: {d['fall_cpu_s']:.3f} s CPU", file=sys.stderr, flush=True)
        base = runs[steps_s[0]]
        for acc in accuracies:
            o, _ = run_osim(osim_job(scenario, base, osim_file, integrator, acc, "state"), osim_python, out)
            osim[acc].append(o["cpu_s"])
            print(f"[ratio] round {rnd} OpenSim {acc:g}: {o['cpu_s']:.3f} s CPU", file=sys.stderr, flush=True)
    agreement_by_step = {}
    for dt in steps_s:  # each step's agreement, OpenSim from that step's own release state
        o, _ = run_osim(osim_job(scenario, runs[dt], osim_file, integrator, accuracies[0], "state"), osim_python, out)
        agreement_by_step[dt] = agreement(runs[dt]["table"], osim_table(o, scenario.passive_flexion.settle_time_s,
                                                                        runs[dt]["reference_point_m"]))
    stat = lambda v: {"min": float(np.min(v)), "median": float(np.median(v)), "all": [float(x) for x in v]}  # noqa: E731
    return {"rounds": rounds, "load_average_1min": os.getloadavg()[0], "integrator": integrator,
            "drake_fall_cpu_s": {f"{dt:g}": stat(v) for dt, v in drake.items()},
            "opensim_fall_cpu_s": {f"{a:g}": stat(v) for a, v in osim.items()},
            "cpu_ratio_of_minima": {f"{dt:g}": {f"{a:g}": float(np.min(osim[a]) / np.min(drake[dt])) for a in accuracies}
                                    for dt in steps_s},
            "cpu_ratio_of_medians": {f"{dt:g}": {f"{a:g}": float(np.median(osim[a]) / np.median(drake[dt]))
                                                 for a in accuracies} for dt in steps_s},
            "agreement_by_step": {f"{dt:g}": m for dt, m in agreement_by_step.items()}}


def timer_overhead(scenario_path: Path, overrides=(), repeats: int = 3) -> dict:
    """What the comparison's Drake timer holds besides the fall's steps (#18 item 2), CPU s, minima
    of ``repeats``: the fall's ``simulate()`` as the comparison times it, split into the Simulator's
    construction + ``ApplySimulatorConfig``, ``Initialize`` and the ``AdvanceTo`` chunks; the same
    fall as one ``AdvanceTo``; and the first 10 steps' CPU against the mean step (first-step
    allocations). Every run starts from one copy of the release state (phase 1 run once)."""
    import warnings

    warnings.filterwarnings("ignore")
    import knee_drake.build.simulation as simulation
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
    from knee_drake.app.scenarios import load_scenario
    from knee_drake.experiments.passive_flexion import schedule_for

    scenario = load_scenario(scenario_path, overrides)
    scenario.output.plots = False
    cfg = scenario.passive_flexion
    schedule, _ = schedule_for(cfg)
    sim = simulation.build_knee_sim(scenario, schedule=schedule)
    context = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(context))
    simulation.simulate(sim, context, cfg.settle_time_s, scenario.simulator_config)
    release = context.Clone()
    dt = scenario.plant_config.time_step
    n_steps = int(round(cfg.duration_s / dt))
    cpu = time.process_time
    best = {}

    def keep(key, value):
        best[key] = min(best.get(key, float("inf")), value)

    for _ in range(repeats):
        ctx = release.Clone()
        c = cpu()
        simulation.simulate(sim, ctx, cfg.duration_s, scenario.simulator_config)
        keep("simulate_s", cpu() - c)
        # The same pieces by hand (no health monitor: the bare stepping of the same diagram).
        ctx = release.Clone()
        t0 = ctx.get_time()
        c = cpu()
        simulator = Simulator(sim.diagram, ctx)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        ctx.SetTime(t0)
        keep("construct_s", cpu() - c)
        c = cpu()
        simulator.Initialize()
        keep("initialize_s", cpu() - c)
        c = cpu()
        simulator.AdvanceTo(t0 + 10 * dt)
        first10 = cpu() - c
        keep("first_10_steps_s", first10)
        n_chunks = max(1, int(np.ceil(cfg.duration_s / 0.05)))
        c = cpu()
        for k in range(1, n_chunks + 1):
            simulator.AdvanceTo(max(t0 + 10 * dt, t0 + cfg.duration_s * k / n_chunks))
        keep("chunks_rest_s", cpu() - c)
        ctx = release.Clone()
        simulator = Simulator(sim.diagram, ctx)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        ctx.SetTime(t0)
        simulator.Initialize()
        c = cpu()
        simulator.AdvanceTo(t0 + cfg.duration_s)
        keep("one_advance_s", cpu() - c)
    best["steps"] = n_steps
    best["mean_step_us"] = 1e6 * best["one_advance_s"] / n_steps
    best["first_10_steps_us_each"] = 1e6 * best["first_10_steps_s"] / 10
    best["time_step_s"] = dt
    return best


def _osim_coordinates(knee, plant_context) -> np.ndarray:
    """OpenSim's six knee coordinates (flexion, adduction, internal rad; tibia origin in the femur
    frame, m) of a Drake plant context."""
    return np.concatenate([knee.jcs(plant_context), knee.X_FT(plant_context).translation()])


def _grid_compare(flex_a, cols_a, flex_b, cols_b, top):
    grid = np.arange(1.0, top + 1e-9, 0.5)

    def on(fl, col):
        i = int(np.argmax(fl))
        f = np.maximum.accumulate(fl[: i + 1])
        keep = np.concatenate([[True], np.diff(f) > 1e-6])
        return np.interp(grid, f[keep], np.asarray(col)[: i + 1][keep], left=np.nan, right=np.nan)

    return grid, {k: on(flex_a, cols_a[k]) - on(flex_b, cols_b[k]) for k in cols_a}


def run_osim(job: dict, osim_python: str, scratch_dir: Path) -> tuple[dict, float]:
    """Run :func:`osim_child` on ``job`` in ``osim_python``; its result and the process wall time (s)."""
    import tempfile

    job_path = scratch_dir / ".opensim_job.json"
    job_path.write_text(json.dumps(job))
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as scratch:  # OpenSim writes opensim.log into its working directory
        proc = subprocess.run([osim_python, str(Path(__file__).resolve()), "--osim-child", str(job_path.resolve())],
                              capture_output=True, text=True, timeout=1800, cwd=scratch)
    child_total = time.perf_counter() - t
    job_path.unlink(missing_ok=True)
    marker = [ln for ln in proc.stdout.splitlines() if ln.startswith("@@RESULT@@")]
    if not marker:
        raise SystemExit(f"OpenSim run failed:\n{proc.stderr[-3000:]}")
    return json.loads(marker[-1][len("@@RESULT@@"):]), child_total


def osim_table(o: dict, settle: float, reference_point_m, origin: str = "release") -> dict:
    """OpenSim's rows as a table in the Drake table's columns (time from the release, deg, mm).
    ``origin`` of the reference-point displacement: "release" = its position at the release, as
    the Drake table measures it; "reference" = the MRI reference pose (the measure before 2026-12)."""
    rows = np.array(o["rows"])
    ref = np.asarray(reference_point_m)
    o_t = rows[:, 0] - settle
    tab = {"time_s": o_t, "flexion_deg": np.degrees(rows[:, 1]), "adduction_deg": np.degrees(rows[:, 2]),
           "internal_rotation_deg": np.degrees(rows[:, 3])}
    # Reference-point displacement from its position at the release (OpenSim's own 0° pose), in
    # the femur frame with +z medial as the Drake table.
    disp = rows[:, 7:10]
    keep = o_t >= -1e-9
    disp = (disp - (disp[np.argmax(keep)] if origin == "release" else ref)) * np.array([1.0, 1.0, -1.0]) * 1e3
    tab.update({"ref_anterior_mm": disp[:, 0], "ref_proximal_mm": disp[:, 1], "ref_medial_mm": disp[:, 2]})
    return {k: v[keep] for k, v in tab.items()}


def agreement(dt: dict, o_tab: dict) -> dict:
    """Maximum |OpenSim − Drake| differences: flexion vs time over the whole run and over the first
    fall (release → Drake's first peak), and internal rotation, adduction and reference-point
    translation vs flexion over the first fall 0→peak (1°…min(90°, both peaks))."""
    cols = ("internal_rotation_deg", "adduction_deg", "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm")
    top = min(90.0, float(np.max(dt["flexion_deg"])), float(np.max(o_tab["flexion_deg"])))
    grid, diff = _grid_compare(np.asarray(o_tab["flexion_deg"]), {c: o_tab[c] for c in cols},
                               np.asarray(dt["flexion_deg"]), {c: dt[c] for c in cols}, top)
    dtrans = np.sqrt(diff["ref_anterior_mm"] ** 2 + diff["ref_proximal_mm"] ** 2 + diff["ref_medial_mm"] ** 2)
    f_o = np.interp(dt["time_s"], o_tab["time_s"], o_tab["flexion_deg"])
    both = (dt["time_s"] >= 0.0) & (dt["time_s"] <= o_tab["time_s"][-1])
    err = np.abs(f_o - dt["flexion_deg"])
    err[~both] = 0.0
    i_peak = int(np.argmax(dt["flexion_deg"]))
    fall = both & (np.arange(len(err)) <= i_peak)
    return {"flexion_vs_time_deg": float(np.max(err)), "flexion_vs_time_at_s": float(dt["time_s"][int(np.argmax(err))]),
            "flexion_vs_time_first_fall_deg": float(np.max(err[fall])),
            "internal_rotation_deg": float(np.nanmax(np.abs(diff["internal_rotation_deg"]))),
            "adduction_deg": float(np.nanmax(np.abs(diff["adduction_deg"]))),
            "translation_mm": float(np.nanmax(dtrans)), "grid_top_deg": top}


def _peak(tab, col):
    i = int(np.argmax(tab["flexion_deg"]))
    return float(np.max(np.abs(np.asarray(tab[col])[: i + 1])))


def osim_job(scenario, d: dict, osim_file: Path, integrator: str, accuracy: float, release: str = "locked") -> dict:
    """The OpenSim child's job (JSON-able) for Drake run ``d``; ``release`` as :func:`osim_child`."""
    from knee_drake.app.opensim_export import COORDINATES

    return {"osim": str(osim_file), "coordinates": list(COORDINATES), "q0": d["q0"], "qdot0": d["qdot0"],
            "settle_time_s": scenario.passive_flexion.settle_time_s, "duration_s": scenario.passive_flexion.duration_s,
            "reference_point_m": d["reference_point_m"], "check_q": d["check_q"], "check_X_FT": d["check_X_FT"],
            "integrator": integrator, "accuracy": accuracy, "release": release}


def _find_osim_python(arg, out: Path):
    sys.path.insert(0, str(REPO))
    from knee_drake.paths import DEFAULT_OSIM_PYTHON, osim_python as lookup

    osim_python = lookup(arg)
    if osim_python is None:
        missing = arg or os.environ.get("KNEE_DRAKE_OSIM_PYTHON") or DEFAULT_OSIM_PYTHON
        msg = (f"OpenSim comparison skipped: no OpenSim interpreter ({missing} missing). Install with "
               f"`python3.12 -m venv /work/osim_venv && /work/osim_venv/bin/pip install opensim numpy`.")
        (out / "opensim_comparison.md").write_text(f"# Drake vs OpenSim\n\n{msg}\n")
        print(msg, file=sys.stderr)
        return None
    return osim_python


#: The cause study (``--levers``): each lever changes one thing of the published comparison (the
#: fixed export, Drake's release state, 2 ms SAP, RKM 1e-4) and is run as one Drake + one OpenSim
#: run. ``osim_edit`` names an edit of the exported .osim (:data:`OSIM_EDITS`); ``overrides`` are
#: scenario ``--set`` items for both programs (the export follows the scenario).
LEVERS = [
    {"label": "as published before (ae67aa6): tibia inertia axes swapped, contact matched to one geometry's "
              "stiffness, OpenSim's own locked settle, translation from the MRI pose",
     "osim_edit": ["thesis_axes_inertia", "geometry_stiffness"], "release": "locked", "origin": "reference"},
    {"label": "tibia inertia in the thesis's long-axis-z order (Izz = 0.005334 about the flexion axis)",
     "osim_edit": ["thesis_axes_inertia"]},
    {"label": "Hertz matched to one geometry's k = 1e7 N/m instead of the pair's 5e6 N/m",
     "osim_edit": ["geometry_stiffness"]},
    {"label": "release: OpenSim's own 0° equilibrium (flexion locked for the settle) instead of Drake's release state",
     "release": "locked"},
    {"label": "translation measured from the MRI reference pose instead of the release pose", "origin": "reference"},
    {"label": "Drake time step 0.5 ms (2 ms)", "overrides": ["plant_config.time_step=0.0005"]},
    {"label": "OpenSim accuracy 1e-6 (1e-4)", "accuracy": 1e-6},
    {"label": "Hertz matched to the linear law at 50 N per condyle (100 N)", "reference_force_N": 50.0},
    {"label": "Hertz matched to the linear law at 150 N per condyle (100 N)", "reference_force_N": 150.0},
    {"label": "Drake's joint damping in OpenSim's form (−d·q̇ per angle, a Python damper; its angular damping off)",
     "drake_damping": "coordinate_rates"},
    {"label": "joint damping off on both sides (2 N·m·s)",
     "overrides": ["knee.joint_angular_damping_N_m_s=0", "health.max_strain=10", "health.energy_growth_J=null"]},
]


def _edit_thesis_axes_inertia(text: str, data: dict) -> str:
    i = data["tibia"]["inertia"]
    swapped = [i[0], i[2], i[1], 0.0, 0.0, 0.0]  # the thesis's order: z = long axis
    from knee_drake.app.opensim_export import _v

    return text.replace(f"<inertia>{_v(i)}</inertia>", f"<inertia>{_v(swapped)}</inertia>", 1)


def _edit_geometry_stiffness(text: str, data: dict) -> str:
    from knee_drake.app.opensim_export import hunt_crossley_parameters

    lc = data["linear_contact"]
    for side in ("medial", "lateral"):
        p = data["contact_params"][side]
        old = hunt_crossley_parameters(lc["geometry_stiffness_N_per_m"], lc["damping_N_s_per_m"],
                                       data["spheres"][side]["radius_m"], p["reference_force_N"])
        for key in ("stiffness", "dissipation"):
            text = text.replace(f"<{key}>{float(p[key])!r}</{key}>", f"<{key}>{float(old[key])!r}</{key}>", 1)
    return text


OSIM_EDITS = {"thesis_axes_inertia": _edit_thesis_axes_inertia, "geometry_stiffness": _edit_geometry_stiffness}


def plateau_use(scenario, dt: dict) -> dict:
    """Largest |in-plane coordinate| of Drake's centres of pressure over the plateau box's
    half-extents, per compartment, while it carries > 0.5 N: < 1 means the contact never reaches
    the box's edge, where the bounded box and OpenSim's unbounded half-space would differ."""
    from knee_drake.data.anatomy import load_anatomy

    plates = load_anatomy(scenario.knee.anatomy).contact["plateaus"]
    use = {}
    for side in ("medial", "lateral"):
        pl = plates[side]
        on = np.asarray(dt[f"contact_{side}_N"]) > 0.5
        x, z = np.asarray(dt[f"cop_{side}_anterior_mm"])[on], np.asarray(dt[f"cop_{side}_lateral_mm"])[on]
        n, p0, c = (np.asarray(pl[k], float) for k in ("normal", "point_mm", "box_centre_mm"))
        y = p0[1] - (n[0] * (x - p0[0]) + n[2] * (z - p0[2])) / n[1]  # the point in the plateau plane
        d = np.column_stack([x, y, z]) - c
        h = pl["half_extents_mm"]
        use[side] = float(max(np.max(np.abs(d @ np.asarray(pl["axis1"]))) / h[0],
                              np.max(np.abs(d @ np.asarray(pl["axis2"]))) / h[1])) if on.any() else 0.0
    return use


def run_pair(path: Path, osim_python: str, out: Path, integrator: str, accuracy: float, release: str = "state",
             overrides=(), osim_edit=(), reference_force_N: float | None = None, origin: str = "release",
             repeats: int = 3, drake_damping: str = "angular_velocity", lever: bool = False,
             extra_accuracies=()) -> dict:
    """One Drake run and one OpenSim run of the same fall; the OpenSim result, both tables, the
    agreement and the Drake run. The model is exported to ``out/opensim_comparison_knee.osim``, or
    for a ``lever`` run (cause study) to a scratch file removed afterwards."""
    from knee_drake.app.opensim_export import DEFAULT_REFERENCE_FORCE_N, export_osim, knee_model_data

    F_ref = DEFAULT_REFERENCE_FORCE_N if reference_force_N is None else reference_force_N
    from knee_drake.app.scenarios import load_scenario

    scenario = load_scenario(path, overrides)  # the exported model (the Drake run may change its damping)
    d = drake_run(path, overrides, repeats=repeats,
                  coordinate_damping_N_m_s=scenario.knee.joint_angular_damping_N_m_s if drake_damping == "coordinate_rates" else None)
    source = str(path.relative_to(REPO) if path.is_relative_to(REPO) else path)
    osim_file = out / (".opensim_lever.osim" if lever else "opensim_comparison_knee.osim")
    export_osim(scenario, osim_file, source=source, reference_force_N=F_ref)
    if osim_edit:
        data = knee_model_data(scenario, F_ref)
        text = osim_file.read_text(encoding="utf-8")
        for name in osim_edit:
            edited = OSIM_EDITS[name](text, data)
            if edited == text:
                raise SystemExit(f"opensim_comparison: lever edit {name!r} changed nothing")
            text = edited
        osim_file.write_text(text, encoding="utf-8")
    o, child_total = run_osim(osim_job(scenario, d, osim_file, integrator, accuracy, release), osim_python, out)
    accuracies = []  # OpenSim at other integrator accuracies, from the same Drake run (same release state)
    for acc in extra_accuracies:
        oa, _ = run_osim(osim_job(scenario, d, osim_file, integrator, acc, release), osim_python, out)
        accuracies.append({"accuracy": acc, "cpu_s": oa["cpu_s"], "wall_s": oa["wall_s"],
                           "cpu_ratio": oa["cpu_s"] / d["fall_cpu_s"],
                           "max_diff": agreement(d["table"], osim_table(oa, scenario.passive_flexion.settle_time_s,
                                                                        d["reference_point_m"], origin))})
    if lever:
        osim_file.unlink(missing_ok=True)
    o_tab = osim_table(o, scenario.passive_flexion.settle_time_s, d["reference_point_m"], origin)
    return {"d": d, "o": o, "o_tab": o_tab, "child_total": child_total, "source": source,
            "max_diff": agreement(d["table"], o_tab), "accuracies": accuracies}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="passive_flexion")
    ap.add_argument("--osim-python", default=None)
    ap.add_argument("--integrator", default="RungeKuttaMerson",
                    help="OpenSim Manager integrator (RungeKuttaMerson, CPodes, SemiExplicitEuler2, ...)")
    ap.add_argument("--accuracy", type=float, default=1e-4)
    ap.add_argument("--release", choices=("state", "locked"), default="state",
                    help="state: OpenSim starts the fall from Drake's release state (default); locked: from "
                         "Drake's 0° pose at rest with flexion locked for the settle time (its own equilibrium)")
    ap.add_argument("--levers", action="store_true",
                    help="also run the cause study (LEVERS: one Drake + one OpenSim run each) into the report")
    ap.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                    help="scenario override for both programs (repeatable), e.g. plant_config.time_step=0.003")
    ap.add_argument("--osim-accuracies", default="",
                    help="comma-separated further OpenSim accuracies run from the same Drake run (speed and "
                         "agreement per accuracy), e.g. 1e-3,1e-5 (Manager's and ForwardTool's defaults)")
    ap.add_argument("--ratio-rounds", type=int, default=0,
                    help="only the interleaved ratio study (interleaved_ratio) with this many rounds, written to "
                         "OUT/opensim_ratio.json; --ratio-steps and --osim-accuracies (first = --accuracy) set its runs")
    ap.add_argument("--ratio-steps", default="0.002,0.0025,0.003", help="Drake time steps (s) of --ratio-rounds")
    ap.add_argument("--overhead", action="store_true",
                    help="only the Drake timer's overhead study (timer_overhead), printed as JSON; no OpenSim")
    ap.add_argument("--out", default=str(HERE))
    ap.add_argument("--osim-child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.osim_child:
        print("@@RESULT@@" + json.dumps(osim_child(args.osim_child)))
        return 0

    path = Path(args.scenario)
    if not path.is_file():
        path = REPO / "scenarios" / f"{args.scenario}.yaml"
    if args.overhead:
        sys.path.insert(0, str(REPO))
        print(json.dumps({"load_average_1min": os.getloadavg()[0], **timer_overhead(path, args.overrides)}, indent=1))
        return 0
    out = Path(args.out)
    osim_python = _find_osim_python(args.osim_python, out)
    if osim_python is None:
        return 0

    if args.ratio_rounds:
        accs = [args.accuracy] + [float(a) for a in args.osim_accuracies.split(",") if a.strip()]
        res = interleaved_ratio(path, osim_python, out, args.integrator, [float(x) for x in args.ratio_steps.split(",")],
                                accs, args.ratio_rounds, args.overrides)
        (out / "opensim_ratio.json").write_text(json.dumps(res, indent=1))
        print(json.dumps({k: res[k] for k in ("cpu_ratio_of_minima", "cpu_ratio_of_medians")}, indent=1), file=sys.stderr)
        return 0
    print("[opensim] Drake + OpenSim run ...", file=sys.stderr, flush=True)
    extra = [float(a) for a in args.osim_accuracies.split(",") if a.strip()]
    run = run_pair(path, osim_python, out, args.integrator, args.accuracy, args.release, overrides=args.overrides,
                   extra_accuracies=extra)
    d, o, o_tab, m = run["d"], run["o"], run["o_tab"], run["max_diff"]
    scenario = d["scenario"]
    dt = d["table"]
    top = m["grid_top_deg"]
    fall = scenario.passive_flexion.duration_s
    res = {
        "scenario": run["source"], "release": args.release,
        "opensim_version": o["opensim_version"], "opensim_integrator": f"{args.integrator}, accuracy {args.accuracy:g}",
        "drake_time_step_s": d["time_step_s"], "simulated_fall_s": fall,
        "drake_fall_wall_s": d["fall_wall_s"], "drake_fall_cpu_s": d["fall_cpu_s"],
        "drake_simulate_wall_s": d["simulate_wall_s"], "drake_simulate_cpu_s": d["simulate_cpu_s"],
        "drake_experiment_wall_s": d["experiment_wall_s"], "load_average_1min": os.getloadavg()[0],
        "opensim_fall_wall_s": o["wall_s"], "opensim_fall_cpu_s": o["cpu_s"], "opensim_process_wall_s": run["child_total"],
        "wall_ratio_opensim_over_drake": o["wall_s"] / d["fall_wall_s"],
        "cpu_ratio_opensim_over_drake": o["cpu_s"] / d["fall_cpu_s"],
        "drake_rtf": fall / d["fall_wall_s"], "opensim_rtf": fall / o["wall_s"],
        "convention_check": o["checks"],
        "max_diff": m,
        "reached_flexion_deg": {"drake": float(np.max(dt["flexion_deg"])), "opensim": float(np.max(o_tab["flexion_deg"]))},
        "final_flexion_deg": {"drake": float(dt["flexion_deg"][-1]), "opensim": float(o_tab["flexion_deg"][-1])},
        "peak_abs_internal_rotation_deg": {"drake": _peak(dt, "internal_rotation_deg"), "opensim": _peak(o_tab, "internal_rotation_deg")},
        "posterior_shift_at_top_mm": {"drake": float(-np.interp(top, np.maximum.accumulate(dt["flexion_deg"]), dt["ref_anterior_mm"])),
                                      "opensim": float(-np.interp(top, np.maximum.accumulate(o_tab["flexion_deg"]), o_tab["ref_anterior_mm"]))},
        "plateau_use": plateau_use(scenario, dt),
        "damping_form_N_m": damping_form_torque(dt, scenario.knee.joint_angular_damping_N_m_s),
        "q0": d["q0"], "qdot0": d["qdot0"], "overrides": list(args.overrides),
        "opensim_accuracies": run["accuracies"],
    }
    if args.levers:
        res["levers"] = []
        for lever in LEVERS:
            print(f"[opensim] lever: {lever['label']} ...", file=sys.stderr, flush=True)
            r = run_pair(path, osim_python, out, args.integrator, lever.get("accuracy", args.accuracy),
                         lever.get("release", args.release), list(args.overrides) + list(lever.get("overrides", ())),
                         lever.get("osim_edit", ()),
                         lever.get("reference_force_N"), lever.get("origin", "release"), repeats=1,
                         drake_damping=lever.get("drake_damping", "angular_velocity"), lever=True)
            res["levers"].append({**lever, "max_diff": r["max_diff"], "opensim_fall_cpu_s": r["o"]["cpu_s"],
                                  "drake_fall_cpu_s": r["d"]["fall_cpu_s"]})
    (out / "opensim_comparison.json").write_text(json.dumps(res, indent=2))
    write_markdown(res, out / "opensim_comparison.md")
    print(json.dumps({k: res[k] for k in ("wall_ratio_opensim_over_drake", "cpu_ratio_opensim_over_drake", "max_diff")}, indent=1), file=sys.stderr)
    return 0


def damping_form_torque(r_table: dict, d_N_m_s: float) -> dict:
    """What Drake's damping on the angular-velocity vector adds to OpenSim's per-coordinate
    -d·qdot (N·m) along Drake's fall: with w = e1 q1' + e2 q2' + e3 q3' (e1 ⟂ e2 ⟂ e3 but e1·e3 =
    −sin(adduction)), J^T J differs from I only in the flexion–internal entry, so the extra
    generalized forces are d·sin(adduction)·q3' on flexion and d·sin(adduction)·q1' on internal rotation."""
    t = np.asarray(r_table["time_s"])
    on = np.concatenate([[True], np.diff(t) > 0]) & (t >= 0.0)  # the logger repeats the release sample
    t = t[on]
    q1, q2, q3 = (np.radians(np.asarray(r_table[c])[on]) for c in ("flexion_deg", "adduction_deg", "internal_rotation_deg"))
    s = np.sin(q2)
    return {"flexion_N_m": float(np.max(np.abs(d_N_m_s * s * np.gradient(q3, t)))),
            "internal_rotation_N_m": float(np.max(np.abs(d_N_m_s * s * np.gradient(q1, t))))}


def write_markdown(r: dict, path: Path) -> None:
    m = r["max_diff"]
    cc = r["convention_check"]
    rel = ("OpenSim starts the fall from Drake's release state (all six coordinates and their rates at the end of "
           "Drake's 0° settle, a PD hold of flexion)" if r["release"] == "state" else
           "OpenSim starts from Drake's 0° pose at rest with flexion locked for the settle time, then releases")
    lines = [
        "# Drake vs OpenSim: the same spherical knee, passive flexion under gravity", "",
        f"Generated by `python benchmarks/opensim_comparison.py{' --levers' if r.get('levers') else ''}` (scenario "
        f"`{r['scenario']}`). The OpenSim model is the one `knee-drake export-osim` writes (mapping: "
        "`knee_drake/app/opensim_export.py` docstring): same bodies and inertias, 12 `Blankevoort1991Ligament`s, the "
        "same 6-DOF Grood–Suntay joint (`CustomJoint`), sphere/half-space `HuntCrossleyForce` contact matched to "
        "Drake's linear contact of the sphere–box pair at 100 N per condyle, joint damping as "
        f"`ExpressionBasedCoordinateForce`s. {rel}; both then integrate the fall.", "",
        f"- OpenSim {r['opensim_version']} ({r['opensim_integrator']}); Drake SAP, time step {1e3 * r['drake_time_step_s']:g} ms.",
        f"- Joint-convention check (5 random JCS poses, tibia pose in the femur frame, OpenSim vs Drake): max rotation-matrix "
        f"error {max(c['rotation_err'] for c in cc):.1e}, translation error {max(c['translation_err_m'] for c in cc):.1e} m.", "",
        "## Speed (the fall, both from the same state)", "",
        "| | simulated (s) | wall (s) | CPU (s) | real-time factor |", "|---|---:|---:|---:|---:|",
        f"| Drake (knee_drake, the experiment's fall phase, best of 3) | {r['simulated_fall_s']:.2f} | {r['drake_fall_wall_s']:.3f} | {r['drake_fall_cpu_s']:.3f} | {r['drake_rtf']:.2f} |",
        f"| OpenSim (Manager.integrate, one run) | {r['simulated_fall_s']:.2f} | {r['opensim_fall_wall_s']:.2f} | {r['opensim_fall_cpu_s']:.2f} | {r['opensim_rtf']:.2f} |",
        "", f"OpenSim / Drake wall-time ratio **{r['wall_ratio_opensim_over_drake']:.1f}**; process CPU time ratio "
        f"(the machine is shared: the stable one) **{r['cpu_ratio_opensim_over_drake']:.1f}**"
        + (f", measured at a 1-minute load average of {r['load_average_1min']:.1f} on this machine's cores"
           if "load_average_1min" in r else "") + ".", "",
    ]
    if r.get("opensim_accuracies"):
        lines += [
            "OpenSim at other integrator accuracies, each started from the same Drake release state (the same Drake "
            "fall; OpenSim's `Manager` leaves SimTK's default accuracy 1e-3, `ForwardTool` sets 1e-5):", "",
            "| OpenSim accuracy | CPU (s) | OpenSim / Drake CPU | flexion vs time (deg) | IR vs flexion (deg) | "
            "adduction (deg) | translation (mm) |", "|---:|---:|---:|---:|---:|---:|---:|",
            f"| **{r['opensim_integrator'].split('accuracy ')[-1]}** (above) | "
            f"{r['opensim_fall_cpu_s']:.2f} | {r['cpu_ratio_opensim_over_drake']:.1f} | {m['flexion_vs_time_deg']:.2f} | "
            f"{m['internal_rotation_deg']:.2f} | {m['adduction_deg']:.2f} | {m['translation_mm']:.2f} |"]
        for a in r["opensim_accuracies"]:
            x = a["max_diff"]
            lines.append(f"| {a['accuracy']:g} | {a['cpu_s']:.2f} | {a['cpu_ratio']:.1f} | "
                         f"{x['flexion_vs_time_deg']:.2f} | {x['internal_rotation_deg']:.2f} | {x['adduction_deg']:.2f} | "
                         f"{x['translation_mm']:.2f} |")
        lines.append("")
    lines += [
        "## Agreement", "",
        "| quantity | max |OpenSim − Drake| |", "|---|---:|",
        f"| flexion vs time, whole run (deg) | {m['flexion_vs_time_deg']:.2f} (at {m['flexion_vs_time_at_s']:.2f} s) |",
        f"| internal rotation vs flexion (deg, first fall, 1°…{m['grid_top_deg']:.0f}°) | {m['internal_rotation_deg']:.2f} |",
        f"| adduction vs flexion (deg) | {m['adduction_deg']:.2f} |",
        f"| reference-point translation vs flexion (mm, 3D, from the release pose) | {m['translation_mm']:.2f} |", "",
        "| | Drake | OpenSim |", "|---|---:|---:|",
        f"| reached flexion (deg) | {r['reached_flexion_deg']['drake']:.2f} | {r['reached_flexion_deg']['opensim']:.2f} |",
        f"| final flexion (deg) | {r['final_flexion_deg']['drake']:.2f} | {r['final_flexion_deg']['opensim']:.2f} |",
        f"| peak |internal rotation| in the fall (deg) | {r['peak_abs_internal_rotation_deg']['drake']:.2f} | {r['peak_abs_internal_rotation_deg']['opensim']:.2f} |",
        f"| posterior shift of the reference point at {m['grid_top_deg']:.0f}° (mm) | {r['posterior_shift_at_top_mm']['drake']:.2f} | {r['posterior_shift_at_top_mm']['opensim']:.2f} |",
        ""]
    if r.get("levers"):
        lines += [
            "## Why flexion vs time differed by 4.4° (cause study, `--levers`)", "",
            "Each row changes one thing of the comparison above (first row: all four mismatches of the comparison as "
            "published at ae67aa6 together) and is one Drake + one OpenSim run; Δ = the row's flexion-vs-time "
            "difference − the comparison's. Flexion vs time over the whole run and over the first fall (release → "
            "Drake's first peak); the other three over the first fall vs flexion. CPU: the fall, one run each "
            "(machine shared, see the speed section).", "",
            "| lever | flexion vs time (deg) | Δ | first fall (deg) | IR vs flexion (deg) | adduction (deg) | "
            "translation (mm) | OpenSim / Drake CPU (s) |",
            "|---|---:|---:|---:|---:|---:|---:|---:|",
            f"| **the comparison above** | {m['flexion_vs_time_deg']:.2f} | — | {m['flexion_vs_time_first_fall_deg']:.2f} | "
            f"{m['internal_rotation_deg']:.2f} | {m['adduction_deg']:.2f} | {m['translation_mm']:.2f} | "
            f"{r['opensim_fall_cpu_s']:.2f} / {r['drake_fall_cpu_s']:.2f} |"]
        for lv in r["levers"]:
            x = lv["max_diff"]
            lines.append(f"| {lv['label']} | {x['flexion_vs_time_deg']:.2f} | {x['flexion_vs_time_deg'] - m['flexion_vs_time_deg']:+.2f} | "
                         f"{x['flexion_vs_time_first_fall_deg']:.2f} | {x['internal_rotation_deg']:.2f} | {x['adduction_deg']:.2f} | "
                         f"{x['translation_mm']:.2f} | {lv.get('opensim_fall_cpu_s', float('nan')):.2f} / "
                         f"{lv.get('drake_fall_cpu_s', float('nan')):.2f} |")
        lines.append("")
    pu = r.get("plateau_use", {})
    df = r.get("damping_form_N_m")
    form = next((lv["max_diff"] for lv in r.get("levers", []) if lv.get("drake_damping") == "coordinate_rates"), None)
    lines += [
        "## Findings", "",
        "- **The cause was the export's tibia inertia.** `sdf/lenhart2015/body.yaml` listed the thesis's tibia inertia in the "
        "thesis's axis order (z = long axis: Ixx = Iyy = 0.0672, Izz = 0.005334 kg·m²) although the frame's long axis is +y; "
        "the SDF Drake simulates had it right (Iyy = 0.005334). The exporter read body.yaml, so OpenSim's tibia had "
        "0.005334 instead of 0.0672 kg·m² about the flexion axis (0.125 instead of 0.187 kg·m² about the knee) and fell "
        "faster. body.yaml (and tools/derive_lenhart2015.py, which writes it) now list the SDF's axes; a test checks the "
        "exported inertia against the Drake plant's.",
        "- **Drake's contact pair law is k = 5e6 N/m, c = 1e5 N·s/m**: each geometry carries k = 1e7 N/m and τ = 0.01 s, "
        "and Drake combines a pair's stiffnesses in series and sums the relaxation times (measured: the settled force over "
        "penetration is 5.0e6 N/m, tests/test_opensim_export.py). The export now matches Hertz to the pair's law; "
        "before, to one geometry's k. (Model note, not changed here: the thesis's ADAMS contact is k = 1e4 N/mm for the "
        "pair, so M1's effective contact is half the thesis's stiffness; its damping equals the thesis's cmax.)",
        "- **Hertz (OpenSim) vs linear (Drake) is a genuine law difference** (OpenSim has no linear compliant contact; "
        "sphere–plane Hunt–Crossley is the nearest): matched at 50, 100 or 150 N per condyle it moves the agreement by "
        "hundredths of a degree (rows above); its visible share is the locked-release row, where OpenSim settles to its "
        "own 0° equilibrium (Hertz at other penetrations, the tibia a few tenths of a degree elsewhere in rotation).",
        f"- **Bounded boxes vs unbounded half-spaces: no share in this fall.** Drake's centres of pressure stay within "
        f"{100 * pu.get('medial', float('nan')):.0f} % (medial) and {100 * pu.get('lateral', float('nan')):.0f} % (lateral) of "
        "the plateau boxes' half-extents while loaded, so the box edge is never reached and the top face and the "
        "half-space coincide where contact happens.",
        (f"- **Joint damping on coordinate rates (OpenSim) vs the angular-velocity vector (Drake): the residual.** The "
         f"two differ only by d·sin(adduction) times the other rotation's rate; along Drake's fall that is at most "
         f"{df['flexion_N_m']:.3f} N·m on flexion and {df['internal_rotation_N_m']:.3f} N·m on internal rotation (at the "
         "knee's ~0.12 N·m/° rotational stiffness, about a degree). OpenSim cannot carry the cross term: an "
         "`ExpressionBasedCoordinateForce` sees one coordinate, and a `BushingForce`'s damping acts on its own X–Y–Z "
         "angle rates (checked: neither gives −d·ω). Run the other way round — Drake with OpenSim's form (a Python "
         "damper, cause study only) — the two programs agree to "
         + (f"{form['flexion_vs_time_deg']:.2f}° flexion vs time, {form['internal_rotation_deg']:.2f}° internal "
            f"rotation, {form['adduction_deg']:.2f}° adduction and {form['translation_mm']:.2f} mm" if form else "(run --levers)")
         + ": what is left then is the Hertz-vs-linear law and the time steps." if df else ""),
        "- **0° hold, locked vs PD**: gone from the comparison — OpenSim now starts the fall from Drake's release state "
        "(`--release locked` restores the old protocol; its row above).",
        "- **Integrators**: the Drake 0.5 ms and OpenSim 1e-6 rows.", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


if __name__ == "__main__":
    sys.exit(main())
