"""Benchmark of the E3 knee extension exercise (M3 patello-tibio-femoral knee) and its cost relative
to the tibiofemoral-only knee.

    python benchmarks/extension_benchmark.py [--repeat 1]

Writes ``benchmarks/extension.md`` and ``benchmarks/extension.json``. Times are wall-clock and
process CPU time (the CPU time is the fairer number on a shared machine: the load average is
recorded). Measured:

- ``exercise``: ``knee_drake.experiments.extension.run`` on ``scenarios/extension.yaml`` (plots
  off): approach (tibiofemoral only) + build + settle + exercise + analysis.
- per-step cost of the M3 diagram (tendons, hydroelastic PF contact, ligaments, loggers) vs the
  tibiofemoral-only diagram (same scenario with ``knee.patella=false``), both at the scenario's
  0.5 ms step, from the same held 89.8° pose, 0.2 s of simulated time with the rig holding flexion;
  and the tibiofemoral-only knee at its default 1 ms step.
- the parts: one TendonSystem evaluation, one contact-surface query (hydroelastic PF + point TF).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent


def timed(fn):
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn()
    return out, time.perf_counter() - w0, time.process_time() - c0


def held_steps(patella: bool, time_step: float, sim_s: float = 0.2):
    from knee_drake.experiments import extension as ext
    from knee_drake.systems.loading import FlexionSchedule
    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
    from knee_drake.build.simulation import build_knee_sim, simulate

    over = [f"plant_config.time_step={time_step}", "output.plots=false"]
    if not patella:
        over += ["knee.patella=false", "experiment=passive_flexion"]
    sc = load_and_validate(SCENARIOS_DIR / "extension.yaml", over)
    sc_pat = load_and_validate(SCENARIOS_DIR / "extension.yaml", ["output.plots=false"])
    pose = ext.approach_pose(sc_pat)
    if patella:
        prof = ext.quadriceps_profile(sc.extension)
        sim = ext.build_extension_sim(sc, prof, t_release=10.0)
        ctx = sim.diagram.CreateDefaultContext()
        ext.set_initial_state(sim, ctx, sc, pose, profile=prof)
    else:
        sim = build_knee_sim(sc, schedule=FlexionSchedule([(10.0, "hold", math.radians(89.8))]))
        ctx = sim.diagram.CreateDefaultContext()
        pc = sim.knee.plant.GetMyMutableContextFromRoot(ctx)
        sim.knee.set_jcs(pc, flexion=float(pose[0][0]), adduction=float(pose[0][1]), internal=float(pose[0][2]),
                         translation_m=pose[1])
    simulate(sim, ctx, 0.01, sc.simulator_config)  # warm-up
    _, w, c = timed(lambda: simulate(sim, ctx, sim_s, sc.simulator_config))
    steps = sim_s / time_step
    return {"patella": patella, "time_step_s": time_step, "simulated_s": sim_s, "steps": steps,
            "wall_s": w, "cpu_s": c, "wall_ms_per_step": 1e3 * w / steps, "cpu_ms_per_step": 1e3 * c / steps,
            "rtf_wall": sim_s / w}, sim, ctx


def parts(sim, ctx, n=200):
    k = sim.knee
    plant = k.plant
    pc = plant.GetMyMutableContextFromRoot(ctx)
    q = plant.GetPositions(pc).copy()
    tc = k.tendons.GetMyContextFromRoot(ctx)

    def tendons():
        for i in range(n):
            q[-1] += 1e-9
            plant.SetPositions(pc, q)
            k.tendons.GetOutputPort("force").Eval(tc)

    def contact():
        port = plant.get_geometry_query_input_port()
        rep = plant.get_contact_surface_representation()
        for i in range(n):
            q[-1] += 1e-9
            plant.SetPositions(pc, q)
            port.Eval(pc).ComputeContactSurfacesWithFallback(rep)

    _, w0, _ = timed(lambda: [plant.SetPositions(pc, q) for _ in range(n)])
    _, wt, _ = timed(tendons)
    _, wc, _ = timed(contact)
    return {"tendon_system_us_per_call": 1e6 * (wt - w0) / n, "contact_query_us_per_call": 1e6 * (wc - w0) / n}


#: Static commentary appended to the generated page (update it when the numbers change).
FINDINGS = """
## Reading it (findings, not tuned away)
- The thesis's PT rule (PT/Q = 0.6 at 90°) needs a patellar tendon 20 % shorter than Lenhart's
  (solved slack scale 0.802, mean L0p 38 mm): the patella sits lower, at 70° patellar flexion at 89.8°
  (thesis 61°, Caruntu 65°), and the quadriceps tendon wraps the groove above 46° (thesis ~70°).
- The spherical tibiofemoral knee does not hold the thesis's 22° internal rotation: with flexion held it
  relaxes to −6° (MISSION.md §9: nothing in the spherical knee guides axial rotation), and during the
  exercise the lateral tibiofemoral contact exceeds the medial (median medial/lateral 0.59; medial > lateral
  over only 5° of the extension). The thesis's "medial ≈ 2 × lateral" is not reproduced by this knee
  (`tests/test_patellofemoral.py::test_medial_contact_exceeds_lateral_over_30deg` is a strict xfail).
  Cause, from the frontal-plane moment balance on the tibia (`summary.frontal_balance_mean`): the
  patellar tendon inserts ~6 mm lateral of the contact midpoint and its valgus moment (−1.6 N·m) outweighs
  the MCL's varus moment (+0.8 N·m) at this near-neutral tibial rotation; ±3 N·m of axial torque flips the
  verdict (README_patellofemoral.md, "E3 findings").
- Patellar rotation and tilt stay within ±2.6° (thesis peaks 4° / 2.5°); patellar flexion lags knee
  flexion (0.65°/°), as in the thesis.
- The patella moves proximally and slightly laterally. In femoral axes it moves anteriorly by ~51 mm as it
  leaves the distal groove, in the thesis's (Bull et al. 2002) joint coordinate system by ~24 mm along the
  floating axis; only on the release's patellar axes is it "posterior" (+9 mm). The thesis defines no axis
  for proximal / posterior (README_patellofemoral.md, "E3 findings").
- After reaching full extension the quadriceps (still ~480 N) drives the knee into hyperextension within
  ~0.05 s (the ligaments of this knee do not stop it); the analysis ends at 2° flexion.
- Simplifications: the QT wrap cylinder's axis is the femoral medial–lateral axis (the groove's measured
  3° coronal inclination is not modelled); QT elements have no damping (with a massless proximal end it
  would not change the forces); the thesis's patella inertia is not physically valid and was adjusted.
"""


def results_section(s: dict) -> str:
    """What the model does, beside the thesis (from the exercise summary)."""
    i = s["initial_state"]
    th = i["thesis"]
    p = s["peaks"]
    rows = [
        ("tibial flexion at release (deg)", i["tibial_flexion_deg"], th["tibial_flexion_deg"]),
        ("varus (adduction) at release (deg)", i["adduction_deg"], th["adduction_deg"]),
        ("tibial internal rotation at release (deg)", i["internal_rotation_deg"], th["internal_rotation_deg"]),
        ("patellar flexion at release (deg)", i["patellar_flexion_deg"], th["patellar_flexion_deg"]),
        ("patellar medial rotation at release (deg)", i["patellar_rotation_deg"], th["patellar_rotation_deg"]),
        ("patellar medial tilt at release (deg)", i["patellar_tilt_deg"], th["patellar_tilt_deg"]),
        ("PT force / quadriceps at release", i["pt_over_quadriceps"], 0.6),
        ("peak patellar flexion (deg)", p["patellar_flexion_deg"], 63.0),
        ("peak patellar medial rotation (deg, signed)", p["patellar_rotation_deg"], 4.0),
        ("peak patellar medial tilt (deg, signed)", p["patellar_tilt_deg"], 2.5),
        ("peak medial TF contact (N)", p["contact_medial_N"], 500.0),
        ("peak lateral TF contact (N)", p["contact_lateral_N"], 200.0),
        ("median medial / lateral TF contact", s["medial_over_lateral_median"], 2.0),
        ("extension over which medial > lateral (deg)", s["medial_gt_lateral_extent_deg"], ">= 30"),
        ("patellar translation, JCS (lateral, proximal, posterior)", s["patellar_jcs_translation_directions"],
         s["thesis_translation_directions"]),
        ("patellar translation, femoral axes", s["patellar_translation_directions"], s["thesis_translation_directions"]),
        ("patellar translation, release patellar axes", s["patellar_release_axes_translation_directions"],
         s["thesis_translation_directions"]),
        ("frontal moment of the PT on the tibia, mean (N·m, + varus)", s["frontal_balance_mean"]["moment_PT_N_m"], None),
        ("frontal moment of the MCL on the tibia, mean (N·m, + varus)", s["frontal_balance_mean"]["moment_MCL_N_m"], None),
        ("peak patellofemoral contact (N)", p["contact_patellofemoral_N"], None),
        ("peak PT force (N)", p["force_PT_total_N"], None),
        ("peak QT force (N) = peak quadriceps", p["force_QT_total_N"], None),
        ("QT wraps the groove above flexion (deg)", s["qt_wraps_above_flexion_deg"], "~70"),
    ]
    fmt = lambda v: "—" if v is None else (f"{v:.2f}" if isinstance(v, float) else str(v))  # noqa: E731
    out = ["", "## What the model does, beside the thesis", "",
           f"Knee extended from {i['tibial_flexion_deg']:.1f}° to {s['reached_flexion_deg']:.1f}° in "
           f"{s['time_to_extend_s']:.3f} s; patella stayed in the groove: {s['patella_stayed_in_groove']} "
           f"(PF contact never below {s['pf_contact_min_N']:.0f} N); patellar flexion lags knee flexion over "
           f"{100 * s['patellar_flexion_lags']['fraction_of_grid']:.0f} % of the extension (slope "
           f"{s['patellar_flexion_lags']['slope_patellar_per_knee_flexion']:.2f} deg/deg). Patellar translation from the "
           f"release to full extension: {s['patellar_translation_directions']} (thesis: {s['thesis_translation_directions']}); "
           f"shift {', '.join(f'{k} {v:.1f} mm' for k, v in s['patellar_shift_at_end_mm'].items())}. Quadriceps stand-in mean "
           f"{s['quadriceps']['mean_N']:.1f} N.", "",
           "| quantity | ours | thesis |", "|---|---|---|"]
    out += [f"| {q} | {fmt(v)} | {fmt(t)} |" for q, v, t in rows]
    return "\n".join(out) + "\n"


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    a = ap.parse_args(argv)
    from knee_drake.experiments.extension import run
    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate

    load0 = os.getloadavg()
    runs = []
    for _ in range(a.repeat):
        sc = load_and_validate(SCENARIOS_DIR / "extension.yaml", ["output.plots=false"])
        res, w, c = timed(lambda: run(sc))
        s = res.summary
        sim_s = sc.extension.settle_s + float(res.timeseries["time_s"][-1])
        runs.append({"wall_s": w, "cpu_s": c, "simulated_s_m3": sim_s, "rtf_wall_m3_phases": sim_s / w,
                     "reached_flexion_deg": s["reached_flexion_deg"], "time_to_extend_s": s["time_to_extend_s"]})
        summary = json.loads(json.dumps(s, default=lambda x: x.tolist() if hasattr(x, "tolist") else str(x)))
    best = min(runs, key=lambda r: r["wall_s"])
    m3, sim, ctx = held_steps(True, 5e-4)
    part = parts(sim, ctx)
    tf05, _, _ = held_steps(False, 5e-4)
    tf1, _, _ = held_steps(False, 1e-3)
    load1 = os.getloadavg()
    out = {"machine": {"python": platform.python_version(), "cpus": os.cpu_count(), "platform": platform.platform(),
                       "load_average_start_end": [round(load0[0], 2), round(load1[0], 2)]},
           "exercise": best, "exercise_runs": runs, "held_step_m3": m3, "held_step_tf_0p5ms": tf05,
           "held_step_tf_1ms": tf1, "parts": part, "summary": summary,
           "cost_ratio_m3_over_tf_same_step_cpu": m3["cpu_ms_per_step"] / tf05["cpu_ms_per_step"],
           "cost_ratio_m3_over_tf_default_cpu_per_sim_s": (m3["cpu_s"] / m3["simulated_s"]) / (tf1["cpu_s"] / tf1["simulated_s"])}
    (HERE / "extension.json").write_text(json.dumps(out, indent=1) + "\n")
    r = out
    md = f"""# E3 knee extension exercise: cost

Generated by `benchmarks/extension_benchmark.py` ({r['machine']['platform']}, Python {r['machine']['python']},
{r['machine']['cpus']} CPUs, load average {r['machine']['load_average_start_end'][0]} at the start and
{r['machine']['load_average_start_end'][1]} at the end: the machine was shared, so wall times are inflated; CPU
times are the fairer comparison).

## The exercise (`scenarios/extension.yaml`, spherical tibiofemoral knee + patella, SAP 0.5 ms)

| quantity | value |
|---|---|
| wall time, whole `run()` (approach + build + settle + exercise + analysis) | {best['wall_s']:.1f} s |
| CPU time, whole `run()` | {best['cpu_s']:.1f} s |
| simulated time with the M3 knee (settle + exercise until extended) | {best['simulated_s_m3']:.3f} s |
| real-time factor of the M3 phases (simulated / whole wall time) | {best['rtf_wall_m3_phases']:.3f} |
| knee extended to | {best['reached_flexion_deg']:.1f}° in {best['time_to_extend_s']:.3f} s |

## Per step, rig holding 89.8° (0.2 s simulated)

| model | step | wall ms/step | CPU ms/step | real-time factor (wall) |
|---|---|---|---|---|
| M3: tibiofemoral + patella, tendons, hydroelastic PF | 0.5 ms | {m3['wall_ms_per_step']:.2f} | {m3['cpu_ms_per_step']:.2f} | {m3['rtf_wall']:.3f} |
| tibiofemoral only (same scenario, `knee.patella=false`) | 0.5 ms | {tf05['wall_ms_per_step']:.2f} | {tf05['cpu_ms_per_step']:.2f} | {tf05['rtf_wall']:.3f} |
| tibiofemoral only at its default step | 1 ms | {tf1['wall_ms_per_step']:.2f} | {tf1['cpu_ms_per_step']:.2f} | {tf1['rtf_wall']:.3f} |

Cost of M3 relative to the tibiofemoral-only knee: **{r['cost_ratio_m3_over_tf_same_step_cpu']:.1f}×** per step at the
same 0.5 ms step (CPU), **{r['cost_ratio_m3_over_tf_default_cpu_per_sim_s']:.1f}×** per simulated second against the
tibiofemoral knee at its default 1 ms step.

Parts (one evaluation each, wall time under the same load): TendonSystem {part['tendon_system_us_per_call']:.0f} µs; contact-surface query
(hydroelastic patella tets vs rigid trochlea + point-contact condyles) {part['contact_query_us_per_call']:.0f} µs: the
hydroelastic patellofemoral contact (its geometry query and its few hundred SAP contact constraints) is what
makes M3 expensive, not the Python tendon system.

Why 0.5 ms: the patellar tendon (3 × 200 N/mm = 600 N/mm on a 0.1 kg patella, ω ≈ 2450 rad/s) is an explicit
force to SAP; at 1 ms ω·dt ≈ 2.4 > 2 and the explicit update is unstable.
Why these mesh sizes: patella cartilage 1.2 mm / 23 k tets and a 2 500-face trochlea cost ~16 ms a step here
(a 10-s exercise run became minutes); 3 mm / ~4.7 k tets and 1 500 faces keep the groove shape (sulcus angle
is measured on the full-resolution mesh) at a fraction of the cost.
"""
    md += results_section(summary)
    md += FINDINGS
    (HERE / "extension.md").write_text(md)
    print(md)


if __name__ == "__main__":
    main()
