"""Our passive-flexion runs beside OpenSim-JAM's released run on lenhart2015.osim (the mirror of
github clnsmith/opensim-jam fb77705: knee_drake.data.jam_release).

    python tools/jam_release_passive_flexion.py --targets
        recompute targets.JAM_RELEASE_PF from JAM's passive_flexion_states.sto and compare them
        with the committed values (exit 1 if any differs by more than 1e-4)
    python tools/jam_release_passive_flexion.py RUN_DIR[=LABEL] ... [--plot PNG]
        a markdown table of each run (its timeseries.csv: knee_r columns, ref_*_mm, patellar
        flexion) beside JAM's at 0/15/.../90°, marked inside / outside issue #16's bands, and the
        plot: ours vs JAM-release (whole series, ±band) vs the jam-resources plot readings
        (targets jam_pf_*) vs the subject's dynamic MRI (passive frames)

Needs the mirror (``$KNEE_DRAKE_JAM_MIRROR`` or /work/.mirror/clnsmith+opensim-jam/repo) for the
whole JAM series; the table uses the committed targets when it is absent.
"""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.data import jam_release, targets  # noqa: E402
from knee_drake.data.subject_data import load_dynamic_mri  # noqa: E402
from knee_drake.experiments.passive_flexion_jam import ANGLES_DEG, QUANTITIES, at_angles, jam_release_series  # noqa: E402

P_REF_M = np.asarray(yaml.safe_load((REPO / "sdf" / "lenhart2015" / "contact.yaml").read_text())["reference_point_mm"],
                     float) / 1000.0


def jam_series() -> dict | None:
    states = jam_release.read_sto(jam_release.PASSIVE_FLEXION_STATES)
    return None if states is None else jam_release_series(states, P_REF_M)


def recomputed_targets() -> dict | None:
    """{angle: tuple in targets.JAM_RELEASE_PF's column order}, rounded as committed; None without the mirror."""
    s = jam_series()
    if s is None:
        return None
    v = at_angles(s)
    return {int(a): tuple(round(v[f"{a:g}"][c], 4) + 0.0 for c, _ in QUANTITIES) for a in ANGLES_DEG}


def read_run(folder: Path) -> dict:
    with (folder / "timeseries.csv").open() as f:
        rows = list(csv.reader(f))
    cols = {n: np.array([float(r[i]) for r in rows[1:]]) for i, n in enumerate(rows[0])}
    for ours, same in (("knee_rot_r_deg", "internal_rotation_deg"), ("knee_add_r_deg", "adduction_deg")):
        cols.setdefault(ours, cols[same])  # equal (tests/test_knee_r_coordinates.py); older runs lack them
    keep = cols["time_s"] >= -1e-9
    flex = np.maximum.accumulate(cols["flexion_deg"][keep])
    upto = int(np.argmax(flex)) + 1
    return {k: v[keep][:upto] for k, v in cols.items()}


def table(runs: dict) -> str:
    lines = []
    for suffix_col, suffix in QUANTITIES:
        t0 = targets.TARGETS[f"jam_release_pf_{suffix}_0"]
        band = f"±{t0.band[1] - t0.thesis_value:g} {t0.unit}" if t0.band else "no band"
        lines.append(f"\n**{suffix}** ({t0.unit}; ours (ours − JAM-release), {band}: ✓ inside, ✗ outside)\n")
        lines.append("| run | " + " | ".join(f"{a:g}°" for a in ANGLES_DEG) + " |")
        lines.append("|---|" + "---|" * len(ANGLES_DEG))
        lines.append("| JAM-release | " + " | ".join(f"{targets.TARGETS[f'jam_release_pf_{suffix}_{a:g}'].thesis_value:+.2f}"
                                                    for a in ANGLES_DEG) + " |")
        for label, run in runs.items():
            if suffix_col not in run:
                continue
            ours = at_angles(run)
            cells = []
            for a in ANGLES_DEG:
                if run["flexion_deg"].max() < a - 0.5:
                    cells.append("-")
                    continue
                row = targets.compare(f"jam_release_pf_{suffix}_{a:g}", ours[f"{a:g}"][suffix_col])
                mark = "" if row["inside"] is None else (" ✓" if row["inside"] else " ✗")
                cells.append(f"{row['value']:+.2f} ({row['value'] - row['thesis']:+.2f}){mark}")
            lines.append(f"| {label} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def plot(runs: dict, jam: dict | None, path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    mri = load_dynamic_mri()["passive"]
    panels = (("knee_rot_r_deg", "internal_rotation_deg", "internal rotation knee_rot_r (deg)", 1.0),
              ("knee_add_r_deg", "adduction_deg", "adduction knee_add_r (deg)", 1.0),
              ("patellar_flexion_deg", "patellar_flexion_deg", "patellar flexion pf_flex_r (deg)", None),
              ("ref_anterior_mm", "ref_anterior_mm", "reference point anterior (mm)", 1.5),
              ("ref_proximal_mm", "ref_proximal_mm", "reference point proximal (mm)", 1.5),
              ("ref_medial_mm", "ref_medial_mm", "reference point medial (mm)", 1.5))
    # jam-resources plot readings (targets jam_pf_*; a later JAM, model copy with passive strain 2.0)
    readings = {"knee_rot_r_deg": [(45.0, targets.TARGETS["jam_pf_internal_rotation_45"].thesis_value),
                                   (90.0, targets.TARGETS["jam_pf_internal_rotation_90"].thesis_value)],
                "ref_anterior_mm": [(90.0, -targets.TARGETS["jam_pf_posterior_shift_90"].thesis_value)],
                "ref_proximal_mm": [(90.0, targets.TARGETS["jam_pf_proximal_shift_90"].thesis_value)],
                "ref_medial_mm": [(90.0, targets.TARGETS["jam_pf_medial_shift_90"].thesis_value)],
                "patellar_flexion_deg": [(90.0, targets.TARGETS["jam_pf_patellar_flexion_90"].thesis_value)]}
    fig, axes = plt.subplots(2, 3, figsize=(14, 7.5))
    for ax, (col, mri_col, title, band) in zip(axes.ravel(), panels):
        if jam is not None:
            ax.plot(jam["flexion_deg"], jam[col], "k-", lw=2, label="JAM-release (lenhart2015.osim)")
            if band:
                ax.fill_between(jam["flexion_deg"], jam[col] - band, jam[col] + band, color="0.85", label=f"±{band:g} band")
        for label, run in runs.items():
            if col in run:
                ax.plot(run["flexion_deg"], run[col], lw=1.5, label=label)
        if col in readings:
            x, y = zip(*readings[col])
            ax.plot(x, y, "s", color="tab:purple", ms=7, label="jam-resources plot reading")
        if mri_col in mri:
            ax.plot(mri["flexion_deg"], mri[mri_col], "o", color="tab:gray", ms=4, mfc="none", label="subject MRI (passive)")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("knee flexion (deg)")
        ax.grid(alpha=0.3)
    axes[0, 0].legend(fontsize=7, loc="best")
    fig.suptitle("Passive flexion 0-90°: knee_drake vs OpenSim-JAM's released run on the same lenhart2015.osim")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


#: Ligament groups (fibre-name prefixes of lenhart2015.osim) summed in the force comparison.
GROUPS = ("ACLam", "ACLpl", "PCLal", "PCLpm", "MCLs", "MCLd", "MCLp", "LCL", "PFL", "pCAP", "ITB", "PT", "mPFL", "lPFL")


def force_table(runs: dict, angles=(0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)) -> str:
    """Each ligament group's total force, each rig muscle's force and the tibiofemoral contact force
    (N) at ``angles``: JAM-release (its ForceReporter file) / each run."""
    forces = jam_release.read_sto(jam_release.PASSIVE_FLEXION_FORCES)
    states = jam_release.read_sto(jam_release.PASSIVE_FLEXION_STATES)
    if forces is None:
        return "(no mirror: no JAM forces)"
    sweep = states.time >= 0.5 - 1e-9
    jflex = np.degrees(states["/jointset/knee_r/knee_flex_r/value"])[sweep]

    def jam_at(values):
        return [float(np.interp(a, jflex, np.asarray(values)[sweep])) for a in angles]

    def ours_at(run, values):
        return [float(np.interp(a, run["flexion_deg"], values)) if run["flexion_deg"].max() >= a - 0.5 else float("nan")
                for a in angles]

    rows = []
    for g in GROUPS:
        jcols = [c for c in forces.columns if c.startswith(g) and c.endswith(".force_total") and c[len(g)].isdigit()]
        if not jcols:
            continue
        cells = {"JAM": jam_at(sum(forces[c] for c in jcols))}
        for label, run in runs.items():
            ocols = [c for c in run if c.startswith(f"force_{g}") and c[len(g) + 6:len(g) + 7].isdigit()]
            if ocols:
                cells[label] = ours_at(run, sum(run[c] for c in ocols))
        rows.append((f"{g} ({len(jcols)} fibres)", cells))
    muscles = sorted({c[len("muscle_"):-len("_N")] for run in runs.values() for c in run if c.startswith("muscle_")})
    for m in muscles:
        if m in forces.columns:
            cells = {"JAM": jam_at(forces[m])}
            cells.update({label: ours_at(run, run[f"muscle_{m}_N"]) for label, run in runs.items() if f"muscle_{m}_N" in run})
            rows.append((m, cells))
    tf = np.sqrt(sum(forces[f"tf_contact.casting.total.contact_force_{a}"] ** 2 for a in "xyz"))
    cells = {"JAM": jam_at(tf)}
    cells.update({label: ours_at(run, run["contact_medial_N"] + run["contact_lateral_N"]) for label, run in runs.items()})
    rows.append(("TF contact |F|", cells))
    labels = ["JAM"] + list(runs)
    out = [f"forces (N): {' / '.join(labels)}", "", "| force | " + " | ".join(f"{a:g}°" for a in angles) + " |",
           "|---|" + "---|" * len(angles)]
    for name, cells in rows:
        out.append(f"| {name} | " + " | ".join(" / ".join(f"{cells[k][i]:.0f}" if k in cells else "-" for k in labels)
                                            for i in range(len(angles))) + " |")
    return "\n".join(out)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("runs", nargs="*", metavar="RUN_DIR[=LABEL]")
    p.add_argument("--targets", action="store_true", help="recompute the committed JAM_RELEASE_PF targets")
    p.add_argument("--plot", type=Path, help="write the comparison plot here (PNG)")
    p.add_argument("--forces", action="store_true", help="also the ligament / muscle / contact forces beside JAM's")
    args = p.parse_args(argv)
    if args.targets:
        new = recomputed_targets()
        if new is None:
            print("no mirror of clnsmith/opensim-jam at fb77705: nothing to recompute", file=sys.stderr)
            return 2
        bad = 0
        for a, values in new.items():
            old = targets.JAM_RELEASE_PF[a]
            diff = max(abs(x - y) for x, y in zip(values, old))
            bad += diff > 1e-4
            print(f"    {a}: {values},{'' if diff <= 1e-4 else f'  # committed {old}'}")
        return 1 if bad else 0
    runs = {}
    for spec in args.runs:
        folder, _, label = spec.partition("=")
        runs[label or Path(folder).name] = read_run(Path(folder))
    print(table(runs))
    if args.forces:
        print("\n" + force_table(runs))
    if args.plot:
        plot(runs, jam_series(), args.plot)
        print(f"\nplot: {args.plot}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
