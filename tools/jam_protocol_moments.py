"""Which ligament fibres turn the tibia in a passive-flexion run (docs/jam_protocols.md).

    python tools/jam_protocol_moments.py RUN_DIR [--angles 0 15 30 45 60 75 90]

RUN_DIR: a finished run folder of a passive-flexion scenario on the Lenhart fibres
(e.g. ``knee-drake run passive_flexion_jam_protocol``). At each flexion angle the tibia's pose is
rebuilt from the logged JCS angles and the logged lengths of the fibres that do not wrap (least
squares on the tibia origin, as ``model_comparison`` does for the 12 bundles), then each fibre's
logged force is put on its straight line and its moment about the tibial long axis through the
tibia origin (N·m, + = internal rotation of the tibia) and about the femoral anterior axis (+ =
adduction) is summed per Lenhart group. Wrapped fibres (MCL, capsule) use their straight line: a
stated approximation (their tibial line of action leaves the wrap, not the femoral attachment).
Prints one table (markdown)."""

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.app.scenarios import load_and_validate  # noqa: E402
from knee_drake.data.anatomy import load_anatomy  # noqa: E402
from knee_drake.model import mechanism as mech  # noqa: E402
from knee_drake.model.kinematics import jcs_angles  # noqa: E402
from knee_drake.model.ligament_resolve import resolve_ligaments  # noqa: E402


def _rot(axis, angle):
    a = axis / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def group_of(name: str) -> str:
    return name.rstrip("0123456789")


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("run_dir", type=Path)
    p.add_argument("--angles", type=float, nargs="*", default=[0, 15, 30, 45, 60, 75, 90])
    args = p.parse_args(argv)
    sc = load_and_validate(args.run_dir / "scenario.yaml", [])
    res = resolve_ligaments(load_anatomy(sc.knee.anatomy), sc.knee.ligaments, sc.knee)
    bundles = res.bundles
    straight = [b for b in bundles if b.name not in res.wraps]
    rows = list(csv.DictReader(open(args.run_dir / "timeseries.csv")))
    T = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    t0 = T["time_s"] >= -1e-9
    T = {k: v[t0] for k, v in T.items()}
    flex = T["flexion_deg"]
    ref_T = load_anatomy(sc.knee.anatomy).reference_point_m
    groups = sorted({group_of(b.name) for b in bundles}, key=lambda g: [group_of(b.name) for b in bundles].index(g))

    def pose_at(i, t_guess):
        R, _ = mech.pose(np.radians([flex[i], T["adduction_deg"][i], T["internal_rotation_deg"][i], 0, 0, 0]))
        L = np.array([T[f"length_{b.name}_mm"][i] for b in straight]) * 1e-3
        pf = np.array([b.p_a_m for b in straight])
        pt = np.array([b.p_b_m for b in straight])
        sol = least_squares(lambda x: np.linalg.norm(pt @ R.T + x - pf, axis=1) - L, t_guess, xtol=1e-14, ftol=1e-14)
        return R, sol.x, float(np.max(np.abs(sol.fun)))

    # Sign of a rotation about the tibial +y axis in the JCS internal rotation (right knee: +).
    R0, tt0, _ = pose_at(0, np.zeros(3))
    sign_ir = np.sign(jcs_angles(_rot(R0[:, 1], 1e-4) @ R0)[2] - jcs_angles(R0)[2])
    ref0 = R0 @ ref_T + tt0
    print(f"run: {args.run_dir}  (straight fibres used for the pose: {len(straight)}; IR sign of +y_tibia: {sign_ir:+.0f})\n")
    print("| flexion (deg) | IR (deg) | pose residual (mm) | ref. point check (mm) | "
          + " | ".join(f"{g} F (N) / M_IR (N·m)" for g in groups) + " | sum M_IR (N·m) | sum M_add (N·m) |")
    print("|" + "---|" * (6 + len(groups)))
    t_guess = tt0
    for a in args.angles:
        i = int(np.argmin(np.abs(flex - a))) if a < flex.max() - 0.5 else int(np.argmax(flex))
        R, t, resid = pose_at(i, t_guess)
        t_guess = t
        ref_err = np.linalg.norm(1e3 * ((R @ ref_T + t) - ref0)
                                 - np.array([T["ref_anterior_mm"][i], T["ref_proximal_mm"][i], T["ref_medial_mm"][i]])
                                 * np.array([1, 1, -1]))
        e_ir = sign_ir * R[:, 1]
        e_add = np.array([1.0, 0.0, 0.0])
        cells, tot_ir, tot_add = [], 0.0, 0.0
        for g in groups:
            F_g, M_g, M_a = 0.0, 0.0, 0.0
            for b in bundles:
                if group_of(b.name) != g:
                    continue
                f = T[f"force_{b.name}_N"][i]
                pa, pb = np.asarray(b.p_a_m), R @ np.asarray(b.p_b_m) + t
                u = (pa - pb) / np.linalg.norm(pa - pb)
                m = np.cross(pb - t, f * u)
                F_g += f
                M_g += float(m @ e_ir)
                M_a += float(m @ e_add)
            tot_ir += M_g
            tot_add += M_a
            cells.append(f"{F_g:.0f} / {M_g:+.2f}")
        print(f"| {flex[i]:.1f} | {T['internal_rotation_deg'][i]:+.1f} | {1e3 * resid:.3f} | {ref_err:.2f} | "
              + " | ".join(cells) + f" | {tot_ir:+.2f} | {tot_add:+.2f} |")


if __name__ == "__main__":
    main()
