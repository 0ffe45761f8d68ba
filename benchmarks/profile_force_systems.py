"""Cost of the Python force systems per simulated step (issue "Speed").

Times, for one scenario (default ``scenarios/passive_flexion.yaml``) with its own plant, time step
and simulator configuration, the same simulated span (the scenario's whole schedule) from the 0°
pose:

- ``bare``: the MultibodyPlant alone (same SDF, contact, joint damping, gravity);
- ``empty_leaf``: + a trivial Python ``LeafSystem`` whose ``spatial_forces`` output is an empty
  list (the price of one Python callback per step and nothing else);
- ``vector_leaf``: + a trivial Python ``LeafSystem`` with the plant state as its vector input and a
  vector output of nv into the plant's applied-generalized-force input, whose callback does nothing
  (the output stays zero): the floor of any per-step callback on the generalized-force path;
- ``vector_leaf_io``: the same callback reading the state (``EvalBasicVector().get_value()``), the
  output's view (``get_mutable_value()``) and calling a compiled no-op with the ligament step's
  seven arguments: the floor of the compiled ligament callback (everything but its kernel);
- ``ligaments_empty``: + a ``LigamentSystem`` with no bundles (that plus its cache entry and
  input-port evaluations);
- ``ligaments_numpy``: + the numpy reference ``LigamentSystem`` with the scenario's bundles;
- ``ligaments``: + the scenario's ligament system (``knee.force_backend``: the compiled kernel by
  default, :mod:`knee_drake.systems.ligament_kernel`);
- ``full``: the experiment's diagram (``build_knee_sim``: ligaments, flexion driver, contact
  reporter, loggers) advanced with ``simulate()`` (health monitor, 50 ms chunks);
- ``full_no_monitor``: the same with a trivial monitor (the marginal cost of the health checks);
- ``contact_replay``: the second baseline, "the plant with its contact work": the bare plant from the
  full run's start state driven by the full run's applied generalized force (ligaments + flexion
  rig, logged at every step) replayed by a Drake ``TrajectorySource`` (zero-order hold; no Python
  per step, no force system), so it does the full run's contact work along (nearly) the same
  trajectory; its final knee pose is reported against the full run's;
- ``replay_observed``: the full diagram (``build_knee_sim``: ligaments, flexion rig, contact
  reporter, loggers, health checks through ``simulate()``) with the plant's generalized-force input
  fed by the same replay instead of the ligaments + rig: the observers (loggers, per-element
  outputs, contact reporter, health checks) without the force systems on the stepping path. So
  ``full - replay_observed`` is the force systems' cost per step, ``replay_observed -
  contact_replay`` the observers'.

Each is repeated ``--repeat`` times; the minimum wall time and the minimum process CPU time
(``time.process_time``; the machine is shared, so wall time includes other jobs) are reported, as
µs per step. Without ligaments the tibia falls off the femur and the plant does less contact work,
so ``bare`` is a lower bound; ``contact_replay`` is the plant step with the contact work of the
full run (the ratio full / contact_replay is the force systems', reporter's, loggers' and monitor's
share; the issue's target stays full / bare ≤ 6×).

    python benchmarks/profile_force_systems.py [scenario.yaml] [--repeat 5] [--json out.json]
    python benchmarks/profile_force_systems.py --cprofile   # cProfile of the full diagram
    python benchmarks/profile_force_systems.py --perf --repeat 10   # the contact plant's step under Linux perf
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO))  # measure this tree's knee_drake (not an editable install elsewhere)


def _empty_leaf_system():
    from pydrake.common.value import AbstractValue
    from pydrake.math import RigidTransform
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.framework import LeafSystem

    class EmptyForces(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
            self.DeclareAbstractOutputPort("spatial_forces",
                                           lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                           self._calc)

        def _calc(self, context, output):
            output.set_value([])

    return EmptyForces()


def _vector_leaf_system(plant, io: bool):
    import numba
    import numpy as np
    from pydrake.systems.framework import BasicVector, LeafSystem

    nx, nv = plant.num_positions() + plant.num_velocities(), plant.num_velocities()

    @numba.njit(cache=True)
    def nop7(a, b, c, d, e, f, g):
        return None

    class VectorLeaf(LeafSystem):
        def __init__(self):
            super().__init__()
            self._state = self.DeclareVectorInputPort("state", nx)
            self._args = (np.zeros(9), np.zeros(4, dtype=np.int64), np.zeros(12), np.zeros((4, 12)), np.zeros(24))
            self.DeclareVectorOutputPort("generalized_force", BasicVector(np.zeros(nv)), self._calc_io if io else self._calc,
                                         prerequisites_of_calc={self._state.ticket()})

        def _calc(self, context, output):
            pass

        def _calc_io(self, context, output):
            a = self._args
            nop7(self._state.EvalBasicVector(context).get_value(), a[0], a[1], a[2], a[3], a[4],
                 output.get_mutable_value())

    return VectorLeaf()


def _plain_with_leaf(scenario, make_leaf, plant_output: str, plant_input: str):
    """The plain diagram with one extra leaf system ``make_leaf(plant)`` wired from the plant's
    output port ``plant_output`` to its input port ``plant_input`` (names of the plant's port
    getters), added inside ``DiagramBuilder.Build`` for the duration of the call."""
    from pydrake.systems.framework import DiagramBuilder
    from run_benchmarks import build_plain_diagram

    original = DiagramBuilder.Build

    def build_with_leaf(builder):
        plant = builder.GetSubsystemByName("plant")
        leaf = builder.AddSystem(make_leaf(plant))
        builder.Connect(getattr(plant, plant_output)(), leaf.get_input_port(0))
        builder.Connect(leaf.get_output_port(0), getattr(plant, plant_input)())
        return original(builder)

    DiagramBuilder.Build = build_with_leaf
    try:
        return build_plain_diagram(scenario, False)
    finally:
        DiagramBuilder.Build = original


def build_plain(scenario, kind: str):
    """Plant only, plus the force system ``kind`` (see the module docstring)."""
    from run_benchmarks import build_plain_diagram

    if kind == "bare":
        return build_plain_diagram(scenario, False)
    if kind == "ligaments_empty":
        return build_plain_diagram(scenario, "empty")
    if kind == "ligaments":  # the scenario's backend (knee.force_backend, compiled by default)
        return build_plain_diagram(scenario, True)
    if kind == "ligaments_numpy":  # the numpy reference LigamentSystem
        import copy

        sc = copy.deepcopy(scenario)
        sc.knee.force_backend = "numpy"
        return build_plain_diagram(sc, True)
    if kind == "empty_leaf":
        # build_plain_diagram has no hook for adding a system: wrap DiagramBuilder.Build for the
        # duration of the call so that the bare plant gets the trivial force system.
        return _plain_with_leaf(scenario, lambda plant: _empty_leaf_system(), "get_body_poses_output_port",
                                "get_applied_spatial_force_input_port")
    if kind in ("vector_leaf", "vector_leaf_io"):
        return _plain_with_leaf(scenario, lambda plant: _vector_leaf_system(plant, kind == "vector_leaf_io"),
                                "get_state_output_port", "get_applied_generalized_force_input_port")
    raise ValueError(kind)


def time_plain(scenario, kind: str, sim_time_s: float) -> dict:
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    diagram = build_plain(scenario, kind)
    context = diagram.CreateDefaultContext()
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.Initialize()
    w, c = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(sim_time_s)
    return {"wall_s": time.perf_counter() - w, "cpu_s": time.process_time() - c,
            "steps": simulator.get_num_steps_taken(), "sim_s": context.get_time()}


def time_full(scenario, sim_time_s: float, monitor: bool = True) -> dict:
    """The experiment's diagram through ``simulate()``; ``monitor=False`` swaps the health
    monitor for a trivial one (the marginal cost of the monitor's checks)."""
    import knee_drake.build.simulation as simulation
    from knee_drake.experiments.passive_flexion import schedule_for
    from pydrake.systems.framework import EventStatus

    schedule, _ = schedule_for(scenario.passive_flexion)
    sim = simulation.build_knee_sim(scenario, schedule=schedule)
    context = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(context))
    original_monitor = simulation._health_monitor
    if not monitor:
        simulation._health_monitor = lambda *a, **k: (lambda root_context: EventStatus.DidNothing())
    try:
        w, c = time.perf_counter(), time.process_time()
        simulator = simulation.simulate(sim, context, sim_time_s, scenario.simulator_config)
    finally:
        simulation._health_monitor = original_monitor
    return {"wall_s": time.perf_counter() - w, "cpu_s": time.process_time() - c,
            "steps": simulator.get_num_steps_taken(), "sim_s": context.get_time()}


def record_full(scenario, sim_time_s: float) -> dict:
    """One untimed full run with the plant's applied generalized force logged at every step: the
    start state, the samples (times, (n, nv) N·m / N) and the final state, for ``contact_replay``."""
    import numpy as np
    from pydrake.systems.primitives import LogVectorOutput

    import knee_drake.build.simulation as simulation
    from knee_drake.experiments.passive_flexion import schedule_for

    schedule, _ = schedule_for(scenario.passive_flexion)
    dt = scenario.plant_config.time_step
    tau_log = {}

    def add_logger(builder, knee):  # after the flexion rig is connected: the plant's whole input
        tau_log["logger"] = LogVectorOutput(knee.generalized_force_source, builder, dt)
        return {}

    sim = simulation.build_knee_sim(scenario, schedule=schedule, extra_systems=add_logger)
    assert sim.knee.force_mux is None, "contact_replay needs every force on the generalized-force input"
    context = sim.diagram.CreateDefaultContext()
    plant = sim.knee.plant
    sim.knee.set_jcs(plant.GetMyMutableContextFromRoot(context))
    x0 = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context)).copy()
    simulation.simulate(sim, context, sim_time_s, scenario.simulator_config)
    log = tau_log["logger"].FindLog(context)
    return {"x0": x0, "times": log.sample_times().copy(), "tau": log.data().T.copy(),
            "xT": plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(context)).copy(),
            "q_start": sim.knee.q_start}


def time_replay(scenario, sim_time_s: float, rec: dict) -> dict:
    """``contact_replay``: the bare plant driven by the recorded generalized force (see
    :func:`record_full`)."""
    import numpy as np
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
    from pydrake.systems.framework import DiagramBuilder
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    from run_benchmarks import build_plain_diagram

    original = DiagramBuilder.Build

    def build_with_source(builder):
        plant = builder.GetSubsystemByName("plant")
        # one more sample so that the hold covers the last step
        times = np.append(rec["times"], rec["times"][-1] + scenario.plant_config.time_step)
        tau = np.vstack([rec["tau"], rec["tau"][-1:]])
        src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, tau.T)))
        builder.Connect(src.get_output_port(), plant.get_applied_generalized_force_input_port())
        return original(builder)

    DiagramBuilder.Build = build_with_source
    try:
        diagram = build_plain_diagram(scenario, False)
    finally:
        DiagramBuilder.Build = original
    context = diagram.CreateDefaultContext()
    plant = diagram.GetSubsystemByName("plant")
    pc = plant.GetMyMutableContextFromRoot(context)
    plant.SetPositionsAndVelocities(pc, rec["x0"])
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.Initialize()
    w, c = time.perf_counter(), time.process_time()
    simulator.AdvanceTo(sim_time_s)
    wall, cpu = time.perf_counter() - w, time.process_time() - c
    q0 = rec["q_start"]
    dq = plant.GetPositions(pc)[q0:q0 + 6] - rec["xT"][q0:q0 + 6]
    return {"wall_s": wall, "cpu_s": cpu, "steps": simulator.get_num_steps_taken(), "sim_s": context.get_time(),
            "final_rotation_diff_deg": float(np.degrees(np.max(np.abs(dq[:3])))),
            "final_translation_diff_mm": float(1e3 * np.max(np.abs(dq[3:])))}


def time_replay_observed(scenario, sim_time_s: float, rec: dict) -> dict:
    """``replay_observed``: the full diagram with the plant's generalized force replayed (see the
    module docstring)."""
    import numpy as np
    from pydrake.systems.primitives import TrajectorySource
    from pydrake.trajectories import PiecewisePolynomial

    import knee_drake.build.simulation as simulation
    from knee_drake.experiments.passive_flexion import schedule_for

    schedule, _ = schedule_for(scenario.passive_flexion)

    def replay(builder, knee):  # after the rig: knee.generalized_force_source is the plant's whole input
        builder.Disconnect(knee.generalized_force_source, knee.plant.get_applied_generalized_force_input_port())
        times = np.append(rec["times"], rec["times"][-1] + scenario.plant_config.time_step)
        tau = np.vstack([rec["tau"], rec["tau"][-1:]])
        src = builder.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, tau.T)))
        builder.Connect(src.get_output_port(), knee.plant.get_applied_generalized_force_input_port())
        return {}

    sim = simulation.build_knee_sim(scenario, schedule=schedule, extra_systems=replay, extra_systems_do_work=False)
    context = sim.diagram.CreateDefaultContext()
    plant = sim.knee.plant
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), rec["x0"])
    w, c = time.perf_counter(), time.process_time()
    simulator = simulation.simulate(sim, context, sim_time_s, scenario.simulator_config)
    wall, cpu = time.perf_counter() - w, time.process_time() - c
    q0 = rec["q_start"]
    dq = plant.GetPositions(plant.GetMyContextFromRoot(context))[q0:q0 + 6] - rec["xT"][q0:q0 + 6]
    return {"wall_s": wall, "cpu_s": cpu, "steps": simulator.get_num_steps_taken(), "sim_s": context.get_time(),
            "final_rotation_diff_deg": float(np.degrees(np.max(np.abs(dq[:3])))),
            "final_translation_diff_mm": float(1e3 * np.max(np.abs(dq[3:])))}


KINDS = ("bare", "vector_leaf", "vector_leaf_io", "contact_replay", "replay_observed", "empty_leaf", "ligaments_empty",
         "ligaments_numpy", "ligaments", "full_no_monitor", "full")


def measure(scenario, sim_time_s: float, repeat: int, kinds=KINDS) -> dict:
    results = {}
    # Interleave the kinds so that a burst of load from other jobs hits them all alike.
    kinds = tuple(dict.fromkeys(("bare", "contact_replay") + tuple(kinds)))  # the two baselines always
    runs = {k: [] for k in kinds}
    rec = record_full(scenario, sim_time_s)
    for _ in range(repeat):
        for kind in kinds:
            if kind == "contact_replay":
                r = time_replay(scenario, sim_time_s, rec)
            elif kind == "replay_observed":
                r = time_replay_observed(scenario, sim_time_s, rec)
            elif kind.startswith("full"):
                r = time_full(scenario, sim_time_s, monitor=(kind == "full"))
            else:
                r = time_plain(scenario, kind, sim_time_s)
            runs[kind].append(r)
    for kind, rs in runs.items():
        steps = rs[0]["steps"]
        wall = min(r["wall_s"] for r in rs)
        cpu = min(r["cpu_s"] for r in rs)
        results[kind] = {"steps": steps, "sim_s": rs[0]["sim_s"], "wall_s": wall, "cpu_s": cpu,
                         "us_per_step_wall": 1e6 * wall / max(steps, 1),
                         "us_per_step_cpu": 1e6 * cpu / max(steps, 1),
                         "runs_wall_s": [r["wall_s"] for r in rs], "runs_cpu_s": [r["cpu_s"] for r in rs]}
        for key in ("final_rotation_diff_deg", "final_translation_diff_mm"):
            if key in rs[0]:
                results[kind][key] = rs[0][key]
    bare, replay = results["bare"], results["contact_replay"]
    for kind, r in results.items():
        r["wall_over_bare"] = r["wall_s"] / bare["wall_s"]
        r["cpu_over_bare"] = r["cpu_s"] / bare["cpu_s"] if bare["cpu_s"] > 0 else None
        # per step: the replay takes the full run's steps (the plain runs take slightly fewer)
        r["cpu_over_contact_replay"] = r["us_per_step_cpu"] / replay["us_per_step_cpu"]
    return results


def callback_times(scenario, sim_time_s: float, repeat: int = 3, own: bool = False) -> dict:
    """Extra runs (best of ``repeat``) of ``ligaments`` and ``full`` with the Python callbacks
    wrapped in a timer: µs per step spent inside each callback (the rest of a step is Drake: the
    plant, SAP, contact, loggers). Separate from the timed runs so that the timer does not bias
    them. Default (inclusive): the health monitor's time includes the evaluations it triggers
    (contact reporter, ligament outputs, plant contact results), so the entries overlap, and the
    contact reporter's includes the plant's contact results (the SAP solve of the next step, which
    the step then reuses). ``own``: each callback's inputs (the plant state, the contact results;
    for the monitor the reporter's output and the ligaments' per-element results) are evaluated
    before its timer starts: the time of the callback's own Python and compiled code."""
    import knee_drake.build.simulation as simulation
    from knee_drake.systems.contact import ContactReporter
    from knee_drake.systems.ligaments import LigamentSystem
    from knee_drake.systems.loading import FlexionDriver

    spent = {}

    def timed(name, fn, pre=None):
        def wrapper(*args):  # CPU time of this thread: robust to other jobs on the machine
            if own and pre is not None:
                pre(*args)
            t = time.thread_time()
            try:
                return fn(*args)
            finally:
                spent[name] = spent.get(name, 0.0) + time.thread_time() - t
        return wrapper

    # The systems bind their callbacks in __init__, so patch the classes before building.
    from knee_drake.systems.ligament_kernel import CompiledLigamentSystem

    patches = [(LigamentSystem, "_calc_state"), (CompiledLigamentSystem, "_calc_state"),
               (CompiledLigamentSystem, "_calc_generalized_force"), (FlexionDriver, "_calc_tau"),
               (LigamentSystem, "_calc_elements"), (CompiledLigamentSystem, "_calc_elements"),
               (FlexionDriver, "_calc_torque"), (ContactReporter, "_calc")]
    if not own:  # inclusive: the elements callback's time would include the (timed) cache calculation again
        patches = [(cls, name) for cls, name in patches if name != "_calc_elements"]
    patches = [(cls, name) for cls, name in patches if hasattr(cls, name)]  # an older tree has fewer
    originals = [(cls, name, getattr(cls, name)) for cls, name in patches]
    if own:  # the per-element vector outputs (closures made in __init__): time them through their maker
        for cls in (LigamentSystem, CompiledLigamentSystem):
            if "_make_vector_calc" in cls.__dict__:
                originals.append((cls, "_make_vector_calc", cls.__dict__["_make_vector_calc"]))
    original_monitor = simulation._health_monitor
    pre = {"ContactReporter._calc": lambda self, context, output: self._contact.Eval(context),
           "CompiledLigamentSystem._calc_generalized_force":
               lambda self, context, output: self._state_port.EvalBasicVector(context),
           "CompiledLigamentSystem._calc_state": lambda self, context, output: self._state_port.EvalBasicVector(context),
           "CompiledLigamentSystem._calc_elements": lambda self, context, output: self._cache.Eval(context)}

    def monitor_inputs(sim):
        rep, lig = sim.knee.contact_reporter, sim.knee.ligaments

        def evaluate(root_context):
            rep.get_output_port().Eval(rep.GetMyContextFromRoot(root_context))
            lc = lig.GetMyContextFromRoot(root_context)
            # what the checks read: the per-element cache (compiled path), else the strain output
            lig.eval_state(lc) if hasattr(lig, "eval_state") else lig.GetOutputPort("strain").Eval(lc)
        return evaluate

    out = {}
    try:
        for cls, name, fn in originals:
            key = f"{cls.__name__}.{name}"
            if name == "_make_vector_calc":
                def maker(self, attr, _fn=fn, _key=f"{cls.__name__} vector outputs"):
                    return timed(_key, _fn(self, attr), lambda context, output: self._cache.Eval(context))
                setattr(cls, name, maker)
                continue
            setattr(cls, name, timed(key, fn, pre.get(key)))
        simulation._health_monitor = lambda *a, **k: timed("health monitor", original_monitor(*a, **k),
                                                           monitor_inputs(a[0]))
        for kind in ("ligaments", "full"):
            best, walls = {}, []
            for _ in range(repeat):
                spent.clear()
                r = time_full(scenario, sim_time_s) if kind == "full" else time_plain(scenario, kind, sim_time_s)
                walls.append(r["wall_s"])
                for k, v in spent.items():
                    best[k] = min(best.get(k, math.inf), 1e6 * v / r["steps"])
            out[kind] = {"steps": r["steps"], "wall_s": min(walls), "us_per_step": dict(sorted(best.items()))}
    finally:
        for cls, name, fn in originals:
            setattr(cls, name, fn)
        simulation._health_monitor = original_monitor
    return out


def cprofile_full(scenario, sim_time_s: float, top: int = 30) -> None:
    import cProfile
    import pstats

    prof = cProfile.Profile()
    prof.enable()
    r = time_full(scenario, sim_time_s)
    prof.disable()
    print(f"full diagram: {r['steps']} steps, {r['wall_s']:.2f} s wall (profiled)")
    stats = pstats.Stats(prof).sort_stats("tottime")
    stats.print_stats(top)


#: Groups of the contact plant's step for ``--perf`` (a sample counts in a group when one frame of its
#: call stack contains the key; groups overlap where one contains the other).
PERF_GROUPS = (
    ("SAP in all (SapDriver::CalcSapSolverResults)", ("CalcSapSolverResults",), ()),
    ("- a new SapModel every step (its constructor)", ("SapModel<double>::SapModel",), ()),
    ("- its two new Contexts every step (SapModel::MakeContext)", ("MakeContext",), ()),
    ("- the Newton iterations (SolveWithGuessImpl, without MakeContext)", ("SolveWithGuessImpl",), ("MakeContext",)),
    ("- free-motion velocities (CalcFreeMotionVelocities)", ("CalcFreeMotionVelocities",), ()),
    ("- contact constraints without the geometry query", ("AddContactConstraints",), ("ComputePointPairPenetration",)),
    ("geometry: ComputePointPairPenetration", ("ComputePointPairPenetration",), ()),
    ("geometry: SceneGraph pose update", ("CalcPoseUpdate",), ()),
    ("CalcReactionForces", ("CalcReactionForces",), ()),
)


def perf_breakdown(scenario_path: str, sim_time_s: float, runs: int = 10, frequency_hz: int = 2000) -> dict:
    """Where the plant's contact work goes: ``runs`` ``contact_replay`` runs in a child process under
    Linux ``perf record -g``, the samples under ``Simulator::AdvanceTo`` grouped by
    :data:`PERF_GROUPS` (percent of those samples). Needs ``perf`` on PATH (py-spy --native falls
    far behind on libdrake's symbols)."""
    import pickle
    import shutil
    import subprocess
    import tempfile

    if shutil.which("perf") is None:
        raise SystemExit("--perf needs Linux perf on PATH")
    from knee_drake.app.scenarios import load_and_validate

    rec = record_full(load_and_validate(Path(scenario_path), ["output.plots=false"]), sim_time_s)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "rec.pkl").write_bytes(pickle.dumps({"rec": rec, "scenario": str(scenario_path), "sim_time_s": sim_time_s}))
        subprocess.run(["perf", "record", "-q", "-F", str(frequency_hz), "-g", "-o", str(tmp / "perf.data"),
                        sys.executable, __file__, "--replay-child", str(tmp / "rec.pkl"), "--repeat", str(runs)],
                       check=True, cwd=tmp, stdout=subprocess.DEVNULL)
        text = subprocess.run(["perf", "script", "-i", str(tmp / "perf.data"), "-F", "ip,sym"], check=True,
                              capture_output=True, text=True, cwd=tmp).stdout
    stacks, cur = [], []
    for line in text.splitlines() + [""]:
        if line.strip():
            parts = line.strip().split(None, 1)
            cur.append(parts[1] if len(parts) > 1 else "")
        elif cur:
            stacks.append(cur)
            cur = []
    sel = [s for s in stacks if any("AdvanceTo" in f for f in s)]
    n = max(len(sel), 1)
    out = {"samples": len(sel)}
    for label, keys, without in PERF_GROUPS:
        hit = sum(1 for s in sel if any(k in f for f in s for k in keys) and not any(w in f for f in s for w in without))
        out[label] = 100.0 * hit / n
    return out


def _replay_child(path: str, repeat: int) -> None:
    import pickle

    from knee_drake.app.scenarios import load_and_validate

    job = pickle.loads(Path(path).read_bytes())
    scenario = load_and_validate(Path(job["scenario"]), ["output.plots=false"])
    for _ in range(repeat):
        time_replay(scenario, job["sim_time_s"], job["rec"])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default=str(REPO / "scenarios" / "passive_flexion.yaml"))
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--sim-time", type=float, default=None,
                    help="simulated seconds (default: the scenario's whole schedule)")
    ap.add_argument("--json", default=None)
    ap.add_argument("--cprofile", action="store_true")
    ap.add_argument("--callbacks-only", action="store_true", help="only the callback timing")
    ap.add_argument("--kinds", default=",".join(KINDS), help="comma-separated configurations (default: all)")
    ap.add_argument("--no-callbacks", action="store_true", help="skip the callback timing runs")
    ap.add_argument("--perf", action="store_true",
                    help="where the plant's contact work goes: --repeat contact_replay runs under Linux perf")
    ap.add_argument("--replay-child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.replay_child:
        _replay_child(args.replay_child, args.repeat)
        return 0

    from knee_drake.experiments.passive_flexion import schedule_for
    from knee_drake.app.scenarios import load_and_validate

    scenario = load_and_validate(Path(args.scenario), ["output.plots=false"])
    sim_time = args.sim_time or schedule_for(scenario.passive_flexion)[1]
    if args.cprofile:
        cprofile_full(scenario, sim_time)
        return 0
    if args.perf:
        res = perf_breakdown(args.scenario, sim_time, args.repeat)
        print(f"contact_replay under perf, {args.repeat} runs, {res.pop('samples')} samples under Simulator::AdvanceTo:")
        for label, share in res.items():
            print(f"  {share:5.1f} %  {label}")
        return 0
    if args.callbacks_only:
        for own in (False, True):
            for kind, r in callback_times(scenario, sim_time, args.repeat, own=own).items():
                print("own" if own else "inclusive", kind, {k: round(v, 1) for k, v in r["us_per_step"].items()})
        return 0
    load0 = os.getloadavg()
    res = measure(scenario, sim_time, args.repeat, tuple(k for k in args.kinds.split(",") if k))
    load1 = os.getloadavg()
    print(f"scenario {Path(args.scenario).name}: {sim_time:g} s simulated, time step "
          f"{scenario.plant_config.time_step:g} s, best of {args.repeat}; "
          f"load average {load0[0]:.2f} -> {load1[0]:.2f} on {os.cpu_count()} CPUs")
    print(f"{'system':<16} {'steps':>6} {'wall s':>7} {'cpu s':>7} {'µs/step wall':>13} "
          f"{'µs/step cpu':>12} {'wall/bare':>9} {'cpu/bare':>9} {'cpu/replay':>10}")
    for kind, r in res.items():
        print(f"{kind:<16} {r['steps']:>6} {r['wall_s']:>7.3f} {r['cpu_s']:>7.3f} {r['us_per_step_wall']:>13.1f} "
              f"{r['us_per_step_cpu']:>12.1f} {r['wall_over_bare']:>9.2f} {r['cpu_over_bare']:>9.2f} "
              f"{r['cpu_over_contact_replay']:>10.2f}")
    for kind in ("contact_replay", "replay_observed"):
        if kind not in res:
            continue
        rp = res[kind]
        print(f"{kind}'s final knee pose against the full run's: {rp['final_rotation_diff_deg']:.2g} deg, "
              f"{rp['final_translation_diff_mm']:.2g} mm")
    cb = {}
    for own in (() if args.no_callbacks else (False, True)):
        label = "own" if own else "inclusive"
        cb[label] = callback_times(scenario, sim_time, own=own)
        print(f"CPU time inside the Python callbacks, {label} (µs per step, best of 3 timed runs):")
        for kind, r in cb[label].items():
            total = sum(r["us_per_step"].values())
            parts = ", ".join(f"{k} {v:.1f}" for k, v in r["us_per_step"].items())
            share = f"{100 * total / res[kind]['us_per_step_cpu']:.0f} %" if kind in res else "-"
            print(f"  {kind}: {total:.1f} in Python ({parts}); share of the untimed run's CPU per step {share}")
    if args.json:
        Path(args.json).write_text(json.dumps({"scenario": args.scenario, "sim_time_s": sim_time,
                                               "load_before": load0, "load_after": load1,
                                               "results": res, "callbacks": cb}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
