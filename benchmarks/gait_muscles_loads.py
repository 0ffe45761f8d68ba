"""Knee loads of the muscle-driven walk per gait phase (issue #17; docs/gait.md "Muscle-driven walk:
knee loads"): required moments against subject01's inverse dynamics, active and passive muscle
force per group, and which muscles' pulls along the tibia make the tibiofemoral compression.

    python benchmarks/gait_muscles_loads.py RUN_DIR [RUN_DIR ...] [--condition intact]
    python benchmarks/gait_muscles_loads.py --swing-id

``--swing-id``: the model's own inverse dynamics in swing (gait2354 body, revolute knee, the
walk's reference motion low-passed at 6 Hz, no ground reaction) against subject01's recorded
inverse dynamics (mass-scaled), over the recorded right swing.

RUN_DIR: a `knee-drake run scenarios/gait_muscles.yaml` folder (timeseries.csv + summary.json).
Phases from the simulated events of the run (right heel strike, left toe-off, left heel strike,
right toe-off, next right heel strike); subject01's inverse-dynamics moments over the same phases
of its recorded cycle (mass-scaled as the walk scales them). Prints a markdown table."""

from __future__ import annotations

import argparse
import csv
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from knee_drake.build.fullbody import WALK_DIR  # noqa: E402
from knee_drake.data.gait_data import SUBJECT01_MASS_KG, read_mot  # noqa: E402

GROUPS = {"quadriceps": ("vasmed_r", "vaslat_r", "vasint_r", "recfem_r"),
          "hamstrings": ("bflh_r", "bfsh_r", "semimem_r", "semiten_r"),
          "gastrocnemius": ("gasmed_r", "gaslat_r"),
          "other knee (grac, sart, tfl)": ("grac_r", "sart_r", "tfl_r")}


def read_run(folder: Path, cond: str):
    rows = list(csv.DictReader(open(folder / "timeseries.csv")))
    T = {k: np.array([float(r[k]) if r[k] not in ("", "nan") else np.nan for r in rows]) for k in rows[0]}
    S = json.load(open(folder / "summary.json"))
    run = S["runs"][cond]
    pre = f"{cond}_"
    C = {k[len(pre):]: v for k, v in T.items() if k.startswith(pre)}
    C["trial_time_s"] = T["trial_time_s"]
    return C, run


def phases(ev_r_hs, ev_l_to, ev_l_hs, ev_r_to, ev_r_hs2):
    mid = 0.5 * (ev_l_to + ev_l_hs)
    sw = ev_r_to + 2.0 / 3.0 * (ev_r_hs2 - ev_r_to)
    return {"loading response": (ev_r_hs, ev_l_to), "mid-stance": (ev_l_to, mid), "terminal stance": (mid, ev_l_hs),
            "pre-swing": (ev_l_hs, ev_r_to), "initial/mid swing": (ev_r_to, sw), "terminal swing": (sw, ev_r_hs2)}


def simulated_phases(run):
    ev = run["cycle_timing"]["simulated"]["events_s"]
    return phases(ev["right_heel_strike"], ev["left_toe_off"], ev["left_heel_strike"], ev["right_toe_off"],
                  ev["next_right_heel_strike"])


def recorded_phases(run):
    ev = run["cycle_timing"]["recorded"]["events_s"]
    return phases(ev["right_heel_strike"], ev["left_toe_off"], ev["left_heel_strike"], ev["right_toe_off"],
                  ev["next_right_heel_strike"])


def table(folder: Path, cond: str, bw_N: float = 785.0) -> str:
    C, run = read_run(folder, cond)
    bw_N = run.get("model", {}).get("body_weight_N", bw_N)
    t = C["trial_time_s"]
    ref = read_mot(WALK_DIR / "subject01_walk_ID.sto")
    mass_ratio = bw_N / 9.80665 / SUBJECT01_MASS_KG  # the walk's scaling of the recorded moments
    ph, rph = simulated_phases(run), recorded_phases(run)
    tf = C["contact_medial_N"] + C["contact_lateral_N"]
    lines = [f"### {folder.name} ({cond})", "",
             "| phase (simulated) | TF mean / max (BW) | knee required / subject01 ID (N·m, + flexion) | "
             "hip flexion required / ID | ankle required / ID | "
             + " | ".join(f"{g} active+passive (N)" for g in GROUPS) + " | axial pull on the tibia: "
             + ", ".join(["quad (PT)", "ham", "gas", "other"]) + ", rest (N) |",
             "|" + "---|" * (5 + len(GROUPS) + 1)]
    for name, (a, b) in ph.items():
        w = (t >= a) & (t < b)
        if not np.any(w):
            continue
        ra, rb = rph[name]
        rw = (ref.time >= ra) & (ref.time < rb)
        idk = float(np.mean(-ref["knee_angle_r_moment"][rw])) * mass_ratio
        idh = float(np.mean(ref["hip_flexion_r_moment"][rw])) * mass_ratio
        ida = float(np.mean(ref["ankle_angle_r_moment"][rw])) * mass_ratio
        req = {c: float(np.mean(C[f"{c}_required_N_m"][w])) if f"{c}_required_N_m" in C else np.nan
               for c in ("knee_flexion_r", "hip_flexion_r", "ankle_angle_r")}
        cells = [f"{name} {a:.2f}-{b:.2f} s", f"{np.mean(tf[w]) / bw_N:.2f} / {np.max(tf[w]) / bw_N:.2f}",
                 f"{req['knee_flexion_r']:+.0f} / {idk:+.0f}", f"{req['hip_flexion_r']:+.0f} / {idh:+.0f}",
                 f"{req['ankle_angle_r']:+.0f} / {ida:+.0f}"]
        axial = {}
        for g, ms in GROUPS.items():
            F = sum(np.mean(C[f"muscle_{m}_N"][w]) for m in ms)
            P = sum(np.mean(C[f"passive_{m}_N"][w]) for m in ms) if f"passive_{ms[0]}_N" in C else np.nan
            cells.append(f"{F:.0f}" if np.isnan(P) else f"{F - P:.0f} + {P:.0f}")
            axial[g] = sum(np.mean(C[f"tibia_axial_{m}_N"][w]) for m in ms) if f"tibia_axial_{ms[0]}_N" in C else np.nan
        if "patellar_tendon_axial_cos" in C:
            pt = float(np.mean(C["patellar_tendon_N"][w] * C["patellar_tendon_axial_cos"][w]))
            allax = sum(np.mean(C[k][w]) for k in C if k.startswith("tibia_axial_"))
            rest = float(np.mean(tf[w])) - pt - allax
            cells.append(f"{pt:.0f}, {axial['hamstrings']:.0f}, {axial['gastrocnemius']:.0f}, "
                         f"{axial['other knee (grac, sart, tfl)']:.0f}, {rest:.0f}")
        else:
            cells.append("n/a")
        lines.append("| " + " | ".join(cells) + " |")
    mw = run.get("muscle_walk", {})
    lines += ["", f"TF peaks (BW): {json.dumps({k: (round(v, 2) if v else v) for k, v in mw.get('tf_contact_BW', {}).items()})}",
              f"bands: {json.dumps({k: (round(v['value'], 3) if v['value'] is not None else None) for k, v in mw.get('bands', {}).items()})}"]
    return "\n".join(lines)


def swing_inverse_dynamics() -> str:
    """Model inverse dynamics vs subject01's recorded one in the recorded right swing (module
    docstring); OpenSim signs (knee_angle_r: + extension), N·m."""
    from pydrake.systems.framework import DiagramBuilder
    from scipy.interpolate import CubicSpline

    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.build.fullbody import add_full_body
    from knee_drake.gait.knee_feedforward import reference_inverse_dynamics
    from knee_drake.gait.recording import continuation_for
    from knee_drake.gait.reference import reference_motion
    from knee_drake.gait.tracking import plant_config_for
    from knee_drake.paths import SCENARIOS_DIR

    sc = load_and_validate(SCENARIOS_DIR / "gait_muscles.yaml",
                           ["gait.right_knee=revolute", "knee.patella=false", "gait.knee_drive=servo"])
    fb = add_full_body(DiagramBuilder(), plant_config_for(sc))
    ctx = fb.plant.CreateDefaultContext()
    fb.init_context(ctx)
    mass = fb.mass_kg(ctx)
    t, Q, (t0, t1) = reference_motion(fb, sc.gait)
    tg = np.arange(t0, t1 + 1e-9, 0.005)
    coords = ("hip_flexion_r", "knee_angle_r", "ankle_angle_r")
    # the walk's own swing requirement (gait.muscle_requirement: stage_swing_id), all three joints
    model = reference_inverse_dynamics(sc, tg - t0, CubicSpline(t, Q, axis=0)(tg), fb.coordinates, coords)
    ref = read_mot(WALK_DIR / sc.gait.id_file)
    pc = continuation_for(sc.gait)
    src = pc.source_time(tg) if pc is not None else tg
    out = np.zeros((len(tg), 2 * len(coords)))
    for j, n in enumerate(coords):
        out[:, 2 * j] = model[:, j]
        out[:, 2 * j + 1] = np.interp(src, ref.time, ref[f"{n}_moment"]) * mass / SUBJECT01_MASS_KG
    ev = {"toe_off": 1.41, "heel_strike": 1.8533}  # subject01's recorded right events (recording.py)
    sw = ev["toe_off"] + 0.5 * (ev["heel_strike"] - ev["toe_off"])
    lines = ["| window (recorded) | coordinate | model ID mean [min, max] | subject01 ID mean [min, max] |",
             "|---|---|---|---|"]
    for name, (lo, hi) in {"initial/mid swing": (ev["toe_off"], sw), "terminal swing": (sw, ev["heel_strike"])}.items():
        w = (tg >= lo) & (tg < hi)
        for j, n in enumerate(coords):
            m, r = out[w, 2 * j], out[w, 2 * j + 1]
            lines.append(f"| {name} {lo:.2f}-{hi:.2f} s | {n} | {m.mean():+.1f} [{m.min():+.1f}, {m.max():+.1f}] | "
                         f"{r.mean():+.1f} [{r.min():+.1f}, {r.max():+.1f}] |")
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dirs", nargs="*")
    ap.add_argument("--condition", default="intact")
    ap.add_argument("--swing-id", action="store_true")
    a = ap.parse_args(argv)
    if a.swing_id:
        print(swing_inverse_dynamics())
    for d in a.run_dirs:
        print(table(Path(d), a.condition))
        print()


if __name__ == "__main__":
    main()
