"""Cost of the force sets the compiled kernels cover since 2026-12-20 (issue #18): the meniscal
ligaments (tree kernel), the tendons and the muscles, per evaluation and per simulated step.

- ``eval``: µs of CPU per evaluation of each force set's per-step callback in a hot loop, with the
  plant's outputs already evaluated (the context's state is fixed): the numpy reference and the
  compiled system on the same plant, and the MuscleSystem (44 Lenhart muscles on the sagittal
  chain of tests/test_muscle_system.py) at a fixed pose with rates;
- ``step``: µs of CPU per simulated step of whole scenario runs, by difference of two runs of
  different length (build and analysis cancel): ``passive_flexion_menisci`` (the sweep to 3° and
  to 9°), and ``extension``'s diagram over 0.3 s of its settle phase, each with
  ``knee.force_backend`` numpy and compiled.

The "before" numbers of benchmarks/force_system_profile.md were measured by running this script on
the tree before the change (``--repo <copy>``: the systems that exist there).

    python benchmarks/kernel_profile.py [--repo PATH] [--only eval|step] [--repeat 3] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path


def _hot(fn, n: int) -> float:
    fn()
    best = float("inf")
    for _ in range(3):
        c = time.process_time()
        for _ in range(n):
            fn()
        best = min(best, (time.process_time() - c) / n)
    return 1e6 * best


def eval_times() -> dict:
    import numpy as np
    from pydrake.common.value import AbstractValue
    from pydrake.systems.framework import BasicVector, DiagramBuilder

    from knee_drake.app.scenarios import load_scenario
    from knee_drake.build.knee import add_knee, pt_slack_scale
    from knee_drake.model.ligament_set import ligament_wraps
    from knee_drake.model.menisci import MENISCI
    from knee_drake.systems.ligament_kernel import CompiledLigamentSystem

    out = {}
    # meniscal ligaments + the knee's 12 bundles (passive_flexion_menisci)
    s = load_scenario("scenarios/passive_flexion_menisci.yaml", ["knee.force_backend=numpy"])
    b = DiagramBuilder()
    knee = add_knee(b, s.knee, s.plant_config)
    comp = None
    try:
        children = [(knee.menisci.bodies[side], knee.menisci.joints[side]) for side in MENISCI]
        comp = b.AddSystem(CompiledLigamentSystem(knee.plant, knee.bundles, knee.joint, knee.femur, knee.tibia,
                                                  wraps=ligament_wraps(knee.bundles, s.knee.ligaments),
                                                  children=children))
        b.Connect(knee.plant.get_state_output_port(), comp.get_state_input_port())
    except TypeError:  # a tree without the tree kernel
        pass
    d = b.Build()
    ctx = d.CreateDefaultContext()
    lig = knee.ligaments
    lc = lig.GetMyContextFromRoot(ctx)
    lig.eval_state(lc)
    val = AbstractValue.Make(type(lig.eval_state(lc))(len(knee.bundles)))
    out["menisci_ligaments_numpy_us"] = _hot(lambda: lig._calc_state(lc, val), 2000)
    if comp is not None:
        cc = comp.GetMyContextFromRoot(ctx)
        vec = BasicVector(knee.plant.num_velocities())
        comp.GetOutputPort("generalized_force").Eval(cc)
        out["menisci_ligaments_compiled_us"] = _hot(lambda: comp._calc_generalized_force(cc, vec), 2000)
    # the 76 wrapped fibres (lenhart_all: ellipsoids + cylinder; the shared ellipsoid wrap's hot path)
    s = load_scenario("scenarios/passive_flexion_fibres.yaml", ["knee.ligaments.wrapping=lenhart_all"])
    b = DiagramBuilder()
    knee = add_knee(b, s.knee, s.plant_config)
    d = b.Build()
    ctx = d.CreateDefaultContext()
    pc = knee.plant.GetMyContextFromRoot(ctx)
    x = knee.plant.GetPositionsAndVelocities(pc)
    x[knee.q_start + 2] = 0.6  # 34° flexion: the MCL wraps
    knee.plant.SetPositionsAndVelocities(pc, x)
    lc = knee.ligaments.GetMyContextFromRoot(ctx)
    vec = BasicVector(knee.plant.num_velocities())
    knee.ligaments.GetOutputPort("generalized_force").Eval(lc)
    out["fibres_all_wraps_compiled_us"] = _hot(lambda: knee.ligaments._calc_generalized_force(lc, vec), 300)
    # tendons (extension)
    s = load_scenario("scenarios/extension.yaml", ["knee.force_backend=numpy"])
    b = DiagramBuilder()
    knee = add_knee(b, s.knee, s.plant_config)
    ct = None
    try:
        from knee_drake.systems.tendon_kernel import CompiledTendonSystem

        data = knee.patella_handles.data
        ct = b.AddSystem(CompiledTendonSystem(knee.plant, knee.femur, knee.tibia, knee.patella, knee.joint,
                                              knee.patella_joint, data, pt_slack_scale(s.knee, data)))
        b.Connect(knee.plant.get_state_output_port(), ct.GetInputPort("state"))
        b.Connect(knee.plant.get_body_poses_output_port(), ct.GetInputPort("body_poses"))
    except ImportError:
        pass
    d = b.Build()
    ctx = d.CreateDefaultContext()
    ten = knee.tendons
    tc = ten.GetMyContextFromRoot(ctx)
    ten.GetInputPort("quadriceps_force").FixValue(tc, [300.0])
    ten.eval_state(tc)
    val = AbstractValue.Make(type(ten.eval_state(tc))())
    out["tendons_numpy_us"] = _hot(lambda: ten._calc(tc, val), 2000)
    if ct is not None:
        cc = ct.GetMyContextFromRoot(ctx)
        ct.GetInputPort("quadriceps_force").FixValue(cc, [300.0])
        vec = BasicVector(knee.plant.num_velocities())
        ct.GetOutputPort("generalized_force").Eval(cc)
        out["tendons_compiled_us"] = _hot(lambda: ct._calc_generalized_force(cc, vec), 2000)
    # muscles
    sys.path.insert(0, str(Path("tests").resolve()))
    from test_muscle_system import COORDS, _build

    diagram, plant, ms, joints, paths = _build(True)
    ctx = diagram.CreateDefaultContext()
    pc, mc = plant.GetMyContextFromRoot(ctx), ms.GetMyContextFromRoot(ctx)
    for c, q, w in zip(COORDS, (0.4, 0.9, -0.1), (1.0, -2.0, 1.5)):
        joints[c].set_angle(pc, q)
        joints[c].set_angular_rate(pc, w)
    ms.GetInputPort("activation").FixValue(mc, np.full(len(paths.names), 0.3))
    st = ms.eval_state(mc)
    val = AbstractValue.Make(type(st)(len(paths.names)))
    out["muscles_compiled_us"] = _hot(lambda: ms._calc(mc, val), 500)
    return out


def _run_cpu(path: str, overrides: list[str]) -> tuple[float, float]:
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.experiments import get_experiment

    scenario = load_and_validate(Path(path), overrides + ["output.plots=false"])
    c = time.process_time()
    get_experiment(scenario.experiment)(scenario)
    return time.process_time() - c, float(scenario.plant_config.time_step)


def extension_step_us(backend: str) -> float:
    """µs CPU per step of the extension scenario's diagram (``build_extension_sim`` at the approach
    pose) over 0.3 s of its settle phase after a 0.02 s warm-up, through ``simulate()``."""
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.build.simulation import simulate
    from knee_drake.experiments import extension as ex

    sc = load_and_validate(Path("scenarios/extension.yaml"), [f"knee.force_backend={backend}", "output.plots=false"])
    pose = ex.approach_pose(sc)
    profile = ex.quadriceps_profile(sc.extension)
    sim = ex.build_extension_sim(sc, profile, t_release=sc.extension.settle_s)
    ctx = sim.diagram.CreateDefaultContext()
    ex.set_initial_state(sim, ctx, sc, pose, profile=profile)
    simulate(sim, ctx, 0.02, sc.simulator_config)
    c = time.process_time()
    simulate(sim, ctx, 0.3, sc.simulator_config)
    return 1e6 * (time.process_time() - c) / (0.3 / sc.plant_config.time_step)


def step_times(repeat: int) -> dict:
    cases = {
        "passive_flexion_menisci": ("scenarios/passive_flexion_menisci.yaml", ["passive_flexion.settle_time_s=0.05"],
                                    ["passive_flexion.target_flexion_deg=3"], ["passive_flexion.target_flexion_deg=9"],
                                    0.4),  # 6° at 15°/s: 0.4 s more
    }
    out = {}
    for backend in ("numpy", "compiled"):
        out[f"extension_{backend}_us_per_step"] = min(extension_step_us(backend) for _ in range(repeat))
    for name, (path, common, short, long_, extra_s) in cases.items():
        for backend in ("numpy", "compiled"):
            o = common + [f"knee.force_backend={backend}"]
            best_s, best_l = float("inf"), float("inf")
            for _ in range(repeat):  # interleaved short/long, best of each
                cs, dt = _run_cpu(path, o + short)
                cl, _ = _run_cpu(path, o + long_)
                best_s, best_l = min(best_s, cs), min(best_l, cl)
            steps = extra_s / dt
            out[f"{name}_{backend}_us_per_step"] = 1e6 * (best_l - best_s) / steps
            print(f"{name} {backend}: {best_s:.2f} s / {best_l:.2f} s CPU -> "
                  f"{out[f'{name}_{backend}_us_per_step']:.0f} us/step", flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repo", default=str(Path(__file__).resolve().parents[1]))
    ap.add_argument("--only", choices=("eval", "step"))
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json")
    a = ap.parse_args(argv)
    sys.path.insert(0, a.repo)
    import os

    os.chdir(a.repo)
    res = {}
    if a.only in (None, "eval"):
        res.update(eval_times())
    if a.only in (None, "step"):
        res.update(step_times(a.repeat))
    for k, v in res.items():
        print(f"{k:45s} {v:10.1f}")
    if a.json:
        Path(a.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
