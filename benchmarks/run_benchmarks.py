"""Benchmark every shipped scenario: wall time, simulated time, real-time factor, steps, peak
memory, and the cost of the ligament force system relative to the bare plant.

    python benchmarks/run_benchmarks.py [--repeat 3] [--only NAME ...] [--quick]

Writes ``benchmarks/RESULTS.md`` and ``benchmarks/results.json``. Each scenario runs in its own
child process (a failing or crashing experiment is skipped with its reason; peak memory is that
process's maximum resident set size). Scenarios are discovered from ``scenarios/*.yaml``.

Measurements per scenario (best of ``--repeat`` for times):

- ``experiment``: the scenario's experiment ``run()`` exactly as ``knee-drake run`` calls it
  (plots off, no Meshcat, no run folder written): build + simulate + analysis.
- ``simulate``: the part of it spent inside :func:`knee_drake.build.simulation.simulate` (Drake
  stepping with all force systems, loggers and health monitor), its simulated time and steps.
- ``bare`` / ``ligaments``: the same plant (same SDF, contact model, time step, integrator, joint
  damping, gravity), from the 0° reference pose, simulated for the same simulated time with
  (``ligaments``) and without (``bare``) the LigamentSystem, and nothing else in the diagram (no
  loggers, driver, reporter or monitor). ``ratio = ligaments / bare`` is the cost of the Python
  force system. Without ligaments the tibia drops away from the femur (contact + gravity only), so
  the bare plant sees less contact work than the real run: the ratio is an upper bound on the
  ligament system's share.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import platform
import resource
import subprocess
import sys
import time
import traceback
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent


# ---------------------------------------------------------------------------
# Child: measure one scenario
# ---------------------------------------------------------------------------


class _SimulateRecorder:
    """Wraps ``Simulator.AdvanceTo`` (every experiment steps through it, whether via
    ``knee_drake.build.simulation.simulate`` or its own simulator) to add up the wall time spent stepping,
    the simulated time advanced and the steps taken. The sums live in shared memory, so that the
    processes an experiment forks (gait conditions with ``gait.workers``) add theirs too: the wall
    time is then summed over the processes."""

    _FIELDS = ("wall_s", "cpu_s", "sim_s", "steps", "discrete_updates", "calls")

    def __init__(self):
        import multiprocessing

        from pydrake.systems.analysis import Simulator

        self._sums = multiprocessing.RawArray("d", len(self._FIELDS))
        self._lock = multiprocessing.Lock()
        self.original = Simulator.AdvanceTo
        self.reset()
        recorder = self
        original = self.original

        def advance_to(simulator, boundary_time, *args, **kwargs):
            t0 = simulator.get_context().get_time()
            n0 = simulator.get_num_steps_taken()
            w, c = time.perf_counter(), time.process_time()
            try:
                return original(simulator, boundary_time, *args, **kwargs)
            finally:
                recorder._add(time.perf_counter() - w, time.process_time() - c,
                              simulator.get_context().get_time() - t0, simulator.get_num_steps_taken() - n0, 0, 1)

        Simulator.AdvanceTo = advance_to

    def _add(self, *values):
        with self._lock:
            for i, v in enumerate(values):
                self._sums[i] += v

    def reset(self):
        with self._lock:
            for i in range(len(self._FIELDS)):
                self._sums[i] = 0.0

    def __getattr__(self, name):
        if name in _SimulateRecorder._FIELDS:
            v = self._sums[_SimulateRecorder._FIELDS.index(name)]
            return int(v) if name in ("steps", "discrete_updates", "calls") else v
        raise AttributeError(name)


def _children_cpu_s() -> float:
    """CPU seconds of this process's finished (waited-for) child processes."""
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


#: Experiments whose diagram is the knee-only plant of ``knee_drake.build.knee.add_knee`` (femur welded,
#: tibia 6-DOF): the bare-plant comparison rebuilds that plant. Others (patella, full body) are
#: reported without it.
KNEE_ONLY_EXPERIMENTS = ("passive_flexion", "drawer")


def build_plain_diagram(scenario, with_ligaments):
    """Plant (+ optional LigamentSystem) only, as :func:`knee_drake.build.knee.add_knee` builds it.
    ``with_ligaments``: False (bare plant), True (the scenario's bundles) or "empty" (a
    LigamentSystem with no bundles: the cost of the Python callback alone)."""
    from pydrake.multibody.plant import AddMultibodyPlant
    from pydrake.systems.framework import DiagramBuilder

    from knee_drake.build.knee import add_knee_bodies, knee_plant_config
    from knee_drake.model.ligament_resolve import resolve_ligaments
    from knee_drake.systems.ligaments import LigamentSystem

    kc = scenario.knee
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlant(knee_plant_config(scenario.plant_config, kc.articular), builder)
    anatomy = add_knee_bodies(plant, kc).anatomy  # phase 1 of the knee builder only (no force systems)
    plant.Finalize()
    if with_ligaments and with_ligaments != "empty" and kc.force_backend == "compiled":
        from knee_drake.systems.ligament_kernel import CompiledLigamentSystem

        joint = plant.GetJointByName("knee_jcs")
        femur, tibia = plant.GetBodyByName("femur"), plant.GetBodyByName("tibia")
        bundles = resolve_ligaments(anatomy, kc.ligaments).bundles
        lig = builder.AddSystem(CompiledLigamentSystem(plant, bundles, joint, femur, tibia))
        builder.Connect(plant.get_state_output_port(), lig.get_state_input_port())
        builder.Connect(lig.get_generalized_force_output_port(), plant.get_applied_generalized_force_input_port())
        return builder.Build()
    if with_ligaments:
        bundles = [] if with_ligaments == "empty" else resolve_ligaments(anatomy, kc.ligaments).bundles
        lig = builder.AddSystem(LigamentSystem(plant, bundles))
        builder.Connect(plant.get_body_poses_output_port(), lig.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(), lig.GetInputPort("body_spatial_velocities"))
        builder.Connect(lig.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    return builder.Build()


def time_plain(scenario, sim_time_s: float, with_ligaments) -> dict:
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator

    diagram = build_plain_diagram(scenario, with_ligaments)
    context = diagram.CreateDefaultContext()
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.Initialize()
    t = time.perf_counter()
    status = "ok"
    try:
        simulator.AdvanceTo(sim_time_s)
    except RuntimeError as e:  # e.g. an integrator giving up
        status = f"failed at t = {context.get_time():.3f} s: {str(e).splitlines()[0]}"
    wall = time.perf_counter() - t
    return {"wall_s": wall, "sim_s": context.get_time(), "steps": simulator.get_num_steps_taken(),
            "status": status}


#: Stop repeating a measurement once its runs have used this much wall time (keeps the whole suite
#: near 5 minutes on a 2-core machine; long scenarios are then "best of 1").
REPEAT_BUDGET_S = 8.0


def best_of(fn, repeat: int, key="wall_s", budget_s: float = REPEAT_BUDGET_S):
    runs, spent = [], 0.0
    for _ in range(max(1, repeat)):
        r = fn()
        runs.append(r)
        spent += r[key]
        if spent > budget_s:
            break
    return min(runs, key=lambda r: r[key]), runs


def child_main(path: str, repeat: int) -> dict:
    import warnings

    warnings.filterwarnings("ignore")
    import matplotlib

    matplotlib.use("Agg")
    sys.path.insert(0, str(HERE))
    from speed_accuracy import patch_monitor_failure

    patch_monitor_failure()  # a tripped health monitor reports its message (see speed_accuracy.py)
    from knee_drake.experiments import get_experiment
    from knee_drake.app.scenarios import load_scenario, validate_scenario

    out = {"scenario": Path(path).stem, "file": str(Path(path).relative_to(REPO)) if Path(path).is_relative_to(REPO) else path}
    scenario = load_scenario(path)
    validate_scenario(scenario, source=path)
    scenario.output.plots = False
    scenario.output.meshcat_html = False
    out["experiment"] = scenario.experiment
    out["articular"] = scenario.knee.articular
    out["condition"] = scenario.knee.ligaments.condition
    out["time_step_s"] = scenario.plant_config.time_step
    out["integration_scheme"] = scenario.simulator_config.integration_scheme if scenario.plant_config.time_step == 0 else "discrete (SAP)"
    recorder = _SimulateRecorder()
    run = get_experiment(scenario.experiment)
    def one_run():
        recorder.reset()
        t = time.perf_counter()
        c, cc = time.process_time(), _children_cpu_s()
        result = run(scenario)
        wall = time.perf_counter() - t
        own, children = time.process_time() - c, _children_cpu_s() - cc
        summary = getattr(result, "summary", None) or {}
        # CPU: this process and the workers it forked (gait conditions) together
        return {"wall_s": wall, "cpu_s": own + children, "cpu_own_s": own, "cpu_children_s": children,
                "simulate_wall_s": recorder.wall_s,
                "simulate_cpu_s": recorder.cpu_s, "sim_s": recorder.sim_s,
                "steps": recorder.steps, "discrete_updates": recorder.discrete_updates,
                "simulate_calls": recorder.calls,
                # gait conditions: the processes, the time before their fork, each condition's CPU
                **({"parallel": summary["wall_time_parallel"],
                    "condition_cpu_s": {c: w.get("cpu") for c, w in summary.get("wall_time_s", {}).items()}}
                   if "wall_time_parallel" in summary else {})}

    best, runs = best_of(one_run, repeat, budget_s=2 * REPEAT_BUDGET_S)
    out["experiment_runs"] = runs
    out["repeats"] = len(runs)
    out["wall_s"] = best["wall_s"]
    out["cpu_s"] = min(r["cpu_s"] for r in runs)
    out["rtf_cpu"] = best["sim_s"] / out["cpu_s"] if out["cpu_s"] > 0 else None
    out["simulate_wall_s"] = min(r["simulate_wall_s"] for r in runs)
    out["sim_s"] = best["sim_s"]
    out["steps"] = best["steps"]
    out["rtf"] = best["sim_s"] / best["wall_s"] if best["wall_s"] > 0 else None
    out["rtf_simulate"] = best["sim_s"] / out["simulate_wall_s"] if out["simulate_wall_s"] > 0 else None
    out["us_per_step"] = 1e6 * out["simulate_wall_s"] / out["steps"] if out["steps"] else None
    out["simulate_cpu_s"] = min(r["simulate_cpu_s"] for r in runs)
    out["us_per_step_cpu"] = 1e6 * out["simulate_cpu_s"] / out["steps"] if out["steps"] else None
    # Force-system cost: plant alone vs plant + ligaments, same simulated time.
    sim_time = best["sim_s"] or 1.0
    try:
        if scenario.experiment not in KNEE_ONLY_EXPERIMENTS or getattr(scenario.knee, "patella", False):
            raise NotImplementedError(f"the {scenario.experiment!r} diagram is not the knee-only plant; "
                                      f"bare-plant comparison not implemented for it")
        bare, _ = best_of(lambda: time_plain(scenario, sim_time, False), repeat)
        lig, _ = best_of(lambda: time_plain(scenario, sim_time, True), repeat)
        empty, _ = best_of(lambda: time_plain(scenario, sim_time, "empty"), repeat)
        out["bare"] = bare
        out["empty_ligament_system"] = empty
        out["ligaments_only"] = lig
        out["ligament_cost_ratio"] = lig["wall_s"] / bare["wall_s"] if bare["wall_s"] > 0 else None
        out["ligament_us_per_step"] = 1e6 * (lig["wall_s"] - bare["wall_s"]) / max(lig["steps"], 1)
        out["python_callback_us_per_step"] = 1e6 * (empty["wall_s"] - bare["wall_s"]) / max(empty["steps"], 1)
        out["full_over_bare_ratio"] = out["simulate_wall_s"] / bare["wall_s"] if bare["wall_s"] > 0 else None
    except Exception as e:  # the bare model may not exist for some articular variant
        out["bare_error"] = f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
    out["peak_rss_MB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    return out


# ---------------------------------------------------------------------------
# Parent: discover, run children, write the report
# ---------------------------------------------------------------------------


def machine_info() -> dict:
    cpu = "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        import pydrake

        drake = getattr(pydrake, "__version__", None)
        if drake is None:
            from importlib.metadata import version

            drake = version("drake")
    except Exception:
        drake = "unknown"
    try:
        commit = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short", "HEAD"], capture_output=True,
                                text=True, timeout=10).stdout.strip() or None
        dirty = bool(subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                                    capture_output=True, text=True, timeout=10).stdout.strip())
    except Exception:
        commit, dirty = None, None
    try:
        load = os.getloadavg()
    except OSError:
        load = None
    return {"nproc": os.cpu_count(), "cpu": cpu, "python": platform.python_version(), "drake": drake,
            "platform": platform.platform(), "date_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "commit": commit, "dirty": dirty, "loadavg_at_start": load}


def _fmt(x, spec=".2f", none="–"):
    return none if x is None else format(x, spec)


def write_markdown(results: list[dict], machine: dict, path: Path, repeat: int, total_wall: float) -> None:
    prev = any("previous" in r for r in results)
    how = (f"{repeat} runs per scenario alternating between this tree and the previous commit's "
           f"(`--previous`, one run per child process), **medians**" if prev else
           f"best of up to {repeat} runs per scenario (fewer for long scenarios: `runs` column)")
    lines = ["# Benchmarks", "",
             f"Generated by `make benchmark` (`python benchmarks/run_benchmarks.py`) — {how}, each scenario in its own "
             f"process; whole run {total_wall:.0f} s.", "",
             "## Machine", "",
             f"- CPU: {machine['cpu']} × {machine['nproc']} (`nproc`)",
             f"- Python {machine['python']}, Drake {machine['drake']}, {machine['platform']}",
             f"- date: {machine['date_utc']}; commit {machine['commit']}{' (dirty tree)' if machine['dirty'] else ''}",
             f"- load average at start: {', '.join(f'{x:.2f}' for x in machine['loadavg_at_start']) if machine['loadavg_at_start'] else '?'} "
             "(a shared machine: other jobs inflate wall times; best-of-N reduces, not removes, that noise)", "",
             "## Scenarios", "",
             "| scenario | experiment | time step / scheme | runs | sim time (s) | wall (s) | real-time factor | CPU (s) | RTF on CPU | "
             "steps | µs/step | µs/step CPU | simulate wall (s) | peak RSS (MB) | bare plant (s) | plant + empty LeafSystem (s) | "
             "plant + ligaments (s) | ratio ligaments/bare | ligaments µs/step | full/bare |"
             + (" previous µs/step | previous µs/step CPU | previous wall (s) | previous CPU (s) | previous full/bare |"
                if prev else ""),
             "|---|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
             + ("---:|---:|---:|---:|---:|" if prev else "")]
    skipped = []
    for r in results:
        if "error" in r:
            skipped.append(r)
            continue
        ts = f"{1e3 * r['time_step_s']:g} ms SAP" if r["time_step_s"] else f"{r['integration_scheme']}"
        bare = r.get("bare", {})
        lig = r.get("ligaments_only", {})
        empty = r.get("empty_ligament_system", {})
        lines.append(
            f"| {r['scenario']} | {r['experiment']} | {ts} | {r.get('repeats', '?')} | {_fmt(r['sim_s'])} | {_fmt(r['wall_s'])} | "
            f"{_fmt(r['rtf'])} | {_fmt(r.get('cpu_s'))} | {_fmt(r.get('rtf_cpu'))} | {r['steps']} | {_fmt(r['us_per_step'], '.0f')} | {_fmt(r.get('us_per_step_cpu'), '.0f')} | {_fmt(r['simulate_wall_s'])} | "
            f"{_fmt(r['peak_rss_MB'], '.0f')} | {_fmt(bare.get('wall_s'), '.3f')} | {_fmt(empty.get('wall_s'), '.3f')} | "
            f"{_fmt(lig.get('wall_s'), '.3f')} | {_fmt(r.get('ligament_cost_ratio'))} | "
            f"{_fmt(r.get('ligament_us_per_step'), '.0f')} | {_fmt(r.get('full_over_bare_ratio'))} |"
            + (f" {_fmt(r.get('previous', {}).get('us_per_step'), '.0f')} | "
               f"{_fmt(r.get('previous', {}).get('us_per_step_cpu'), '.0f')} | {_fmt(r.get('previous', {}).get('wall_s'))} | "
               f"{_fmt(r.get('previous', {}).get('cpu_s'))} | {_fmt(r.get('previous', {}).get('full_over_bare_ratio'))} |"
               if prev else ""))
    lines += ["", "Columns:", "",
              "- **wall**: the experiment's `run()` as `knee-drake run` calls it (plots, Meshcat and the run "
              "folder off): building the diagram, the simulation phases and the analysis.",
              "- **real-time factor** = simulated time / wall (> 1: faster than real time). **CPU** = process CPU "
              "time of the same run (`time.process_time`, plus the CPU of the worker processes it forks: the "
              "gait conditions with `gait.workers` > 1); on a loaded machine wall > CPU, and **RTF on CPU** is "
              "the better guide to what an idle machine does with one process. With several workers the "
              "wall is the 2-core number and RTF on CPU the 1-core one.",
              "- **steps**: discrete plant updates (time-stepping plant) or integrator steps (continuous plant).",
              "- **simulate wall**: time inside `Simulator.AdvanceTo` (Drake stepping with every "
              "force system, logger and the health monitor); **µs/step** = simulate wall / steps; **µs/step CPU** = "
              "the process CPU time inside `AdvanceTo` / steps (the column to read on a shared machine); both "
              "summed over the worker processes, if any.",
              "- **bare plant**: the same MultibodyPlant (same SDF, contact, time step, joint damping, gravity) "
              "alone, from the 0° pose, for the same simulated time; **plant + ligaments**: with the "
              "`LigamentSystem` added and nothing else; **plant + empty LeafSystem**: a `LigamentSystem` with no "
              "bundles (the price of one Python callback per step); **ligaments µs/step** = (plant + ligaments − "
              "bare) / steps. Without ligaments the tibia drops off the femur, so the "
              "bare plant does less contact work: the ratios are upper bounds on the force systems' cost.",
              "- **full/bare**: simulate wall of the real run (ligaments, flexion driver, contact reporter, "
              "loggers, health monitor) over the bare plant.",
              "- **peak RSS**: maximum resident set size of the benchmark process (includes importing Drake, "
              "~150–200 MB by itself).", ""]
    if prev:
        lines[-1:-1] = [f"- **previous …**: the same measurements with the previous commit's tree "
                        f"({machine.get('previous_tree', '?')}), interleaved with this tree's runs."]
    no_bare = [r for r in results if "error" not in r and r.get("bare_error")]
    if no_bare:
        lines += ["No bare-plant comparison: " + "; ".join(f"`{r['scenario']}` ({r['bare_error']})" for r in no_bare), ""]
    if skipped:
        lines += ["## Skipped", ""]
        for r in skipped:
            lines.append(f"- `{r['scenario']}`: {r['error']}")
        lines.append("")
    lines += ["Speed–accuracy of the integrator choices: [speed_accuracy.md](speed_accuracy.md). "
              "OpenSim side by side: [opensim_comparison.md](opensim_comparison.md).", ""]
    path.write_text("\n".join(lines), encoding="utf-8")


def run_child(f: Path, repeat: int, timeout: float, tree: Path) -> dict:
    """One child process measuring scenario ``f`` with the ``knee_drake`` package of ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    try:
        proc = subprocess.run([sys.executable, __file__, "--child", str(f), "--repeat", str(repeat)],
                              capture_output=True, text=True, timeout=timeout, cwd=str(tree), env=env)
        marker = [ln for ln in proc.stdout.splitlines() if ln.startswith("@@RESULT@@")]
        if marker:
            return json.loads(marker[-1][len("@@RESULT@@"):])
        tail = (proc.stderr.strip().splitlines() or ["no output"])[-1]
        return {"scenario": f.stem, "error": f"process exited with code {proc.returncode}: {tail}"}
    except subprocess.TimeoutExpired:
        return {"scenario": f.stem, "error": f"skipped: longer than the {timeout:.0f} s benchmark timeout"}


def median_result(runs: list[dict]) -> dict:
    """The runs of one scenario as one result: the median of every numeric field (the first run's
    other fields); the first error if any run failed."""
    import statistics

    ok = [r for r in runs if "error" not in r]
    if not ok:
        return runs[0]
    out = dict(ok[0])
    for key, value in ok[0].items():
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            vals = [r[key] for r in ok if isinstance(r.get(key), (int, float))]
            out[key] = statistics.median(vals)
        elif isinstance(value, dict):
            sub = {}
            for k2, v2 in value.items():
                vals = [r[key][k2] for r in ok if isinstance(r.get(key), dict) and isinstance(r[key].get(k2), (int, float))]
                sub[k2] = statistics.median(vals) if vals and isinstance(v2, (int, float)) and not isinstance(v2, bool) else v2
            out[key] = sub
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs per scenario; the best is reported")
    ap.add_argument("--only", nargs="*", help="scenario names (stems) to run")
    ap.add_argument("--timeout", type=float, default=100.0, help="per-scenario timeout (s); a longer scenario is skipped with the reason")
    ap.add_argument("--out", default=str(HERE), help="folder for RESULTS.md and results.json")
    ap.add_argument("--previous", default=None,
                    help="a copy of the previous commit's tree (e.g. `git archive HEAD~1 | tar -x -C DIR`): each "
                         "scenario then runs --repeat times alternately with this tree and with the previous one "
                         "(one run per child process), and the medians of both go side by side")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)

    if args.child:
        try:
            result = child_main(args.child, args.repeat)
        except Exception as e:
            msg = str(e).strip().splitlines()
            result = {"scenario": Path(args.child).stem,
                      "error": f"{type(e).__name__}: {msg[0] if msg else ''}",
                      "traceback": traceback.format_exc()}
        print("@@RESULT@@" + json.dumps(result, default=float))
        return 0

    files = sorted((REPO / "scenarios").glob("*.yaml"))
    if args.only:
        files = [f for f in files if f.stem in set(args.only)]
    machine = machine_info()
    results = []
    t_all = time.perf_counter()
    if args.previous:
        machine["previous_tree"] = str(args.previous)
    for f in files:
        print(f"[benchmark] {f.stem} ...", file=sys.stderr, flush=True)
        t = time.perf_counter()
        if args.previous:
            new_runs, prev_runs = [], []
            for _ in range(max(1, args.repeat)):  # interleaved: both trees see the same machine load
                new_runs.append(run_child(f, 1, args.timeout, REPO))
                prev_runs.append(run_child(f, 1, args.timeout, Path(args.previous)))
                if time.perf_counter() - t > 3 * REPEAT_BUDGET_S:  # long scenarios: fewer pairs
                    break
            r = median_result(new_runs)
            r["previous"] = median_result(prev_runs)
            r["repeats"] = len(new_runs)
        else:
            r = run_child(f, args.repeat, args.timeout, REPO)
        r["benchmark_wall_s"] = time.perf_counter() - t
        status = r.get("error") or f"wall {r['wall_s']:.2f} s, RTF {r['rtf']:.2f}"
        print(f"[benchmark] {f.stem}: {status}", file=sys.stderr, flush=True)
        results.append(r)
    total = time.perf_counter() - t_all
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "results.json").write_text(json.dumps({"machine": machine, "repeat": args.repeat, "total_wall_s": total,
                                                  "scenarios": results}, indent=2, default=float), encoding="utf-8")
    write_markdown(results, machine, out / "RESULTS.md", args.repeat, total)
    print(f"wrote {out / 'RESULTS.md'} and {out / 'results.json'} ({total:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
