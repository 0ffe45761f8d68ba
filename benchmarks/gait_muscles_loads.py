"""Knee loads of the muscle-driven walk per gait phase (issue #17; docs/gait.md "Muscle-driven walk:
knee loads"): required moments against subject01's inverse dynamics, active and passive muscle
force per group, and which muscles' pulls along the tibia make the tibiofemoral compression.

    python benchmarks/gait_muscles_loads.py RUN_DIR [RUN_DIR ...] [--condition intact]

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


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("run_dirs", nargs="+")
    ap.add_argument("--condition", default="intact")
    a = ap.parse_args(argv)
    for d in a.run_dirs:
        print(table(Path(d), a.condition))
        print()


if __name__ == "__main__":
    main()
