"""Figures of a drawer run (matplotlib, Agg): translation vs flexion per condition beside the thesis,
load–displacement curves, the ACL share by sectioning beside Butler et al. (1980)."""

from __future__ import annotations

import numpy as np

from knee_drake.experiments.drawer.protocol import THESIS_ANGLES, THESIS_TRANSLATION_MM
from knee_drake.experiments.drawer.sectioning import BUTLER_ACL_SHARE


def drawer_figures(table: dict, summary: dict) -> dict:
    """The drawer figures from the concatenated table and the summary: name -> Figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}
    rows = summary["tests"]
    neutral = [r for r in rows if r["axial_torque_N_m"] == 0.0]
    conds = [c for c in dict.fromkeys(r["condition"] for r in neutral)]
    if neutral and len({r["flexion_deg"] for r in neutral}) > 1:
        fig, axes = plt.subplots(1, len(conds), figsize=(5.0 * len(conds), 4.0), squeeze=False)
        for ax, cond in zip(axes[0], conds):
            rs = sorted([r for r in neutral if r["condition"] == cond], key=lambda r: r["flexion_deg"])
            x = np.array([r["flexion_deg"] for r in rs])
            y = np.array([r["translation_in_load_direction_mm"] for r in rs])
            w = 6.0
            ax.bar(x - w / 2, y, width=w, color="tab:red" if cond == "intact" else "tab:blue", label="knee_drake")
            thesis = THESIS_TRANSLATION_MM.get(cond) if summary["rig"]["load_direction"].endswith("(anterior)") else None
            if thesis and abs(rs[0]["load_N"] - 100.0) < 1e-9:
                ax.bar(np.array(THESIS_ANGLES) + w / 2, thesis, width=w, color="0.6", label="thesis (ADAMS)")
                if cond == "intact":
                    ax.axhspan(0.0, 6.0, color="0.9", zorder=0, label="band 0-6 mm (our reading)")
            for xi, yi in zip(x, y):
                ax.text(xi - w / 2, yi, f"{yi:.1f}", ha="center", va="bottom", fontsize=8)
            ax.set_xticks(sorted(set(x) | set(THESIS_ANGLES if thesis else ())))
            ax.set_xlabel("knee flexion (deg)")
            ax.set_ylabel(f"{'anterior' if 'anterior' in summary['rig']['load_direction'] else 'posterior'} "
                          f"translation of the tibial pACL point (mm)")
            ax.set_title(f"{cond}: {rs[0]['load_N']:g} N drawer")
            ax.legend(fontsize=8)
        fig.tight_layout()
        figs["translation_vs_flexion"] = fig
    # Load–displacement curves.
    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    for r in rows:
        m = (table["test"] == r["test"]) & (table["time_s"] >= r["t_reference_s"] - 1e-9)
        lab = f"{r['condition']} {r['flexion_deg']:g}°" + (f" {r['axial_torque_N_m']:+g} N·m" if r["axial_torque_N_m"] else "")
        ax.plot(table["translation_mm"][m], table["load_N"][m], "-", label=lab)
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.axvline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("anterior translation of the tibial pACL point (mm)")
    ax.set_ylabel("applied load (N, + anterior)")
    ax.set_title("load-displacement")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    figs["load_displacement"] = fig
    # Sequential sectioning: the ACL's share per angle beside Butler et al. (1980).
    sect = summary.get("sectioning") or {}
    if any("acl_share_sectioning" in e for e in sect.values()):
        angles = sorted(float(a) for a in sect)
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        w = 5.0
        series = [("acl_share_sectioning", "ACL share by sectioning (force drop at d0)", "tab:red"),
                  ("acl_load_share_component_intact", "intact: change of ACL force component / load", "tab:orange"),
                  ("acl_force_over_load_intact", "intact: ACL tension / load", "tab:gray")]
        for k, (key, lab, col) in enumerate(series):
            ys = [sect[f"{a:g}"].get(key, np.nan) for a in angles]
            ax.bar(np.array(angles) + (k - 1) * w, ys, width=w, color=col, label=lab)
        bx = [a for a in BUTLER_ACL_SHARE]
        ax.plot(bx, [BUTLER_ACL_SHARE[a] for a in bx], "k*", ms=12, label="Butler et al. 1980 (sectioning)")
        ax.axhline(0.5, color="0.7", lw=0.8, ls="--")
        ax.set_xticks(angles)
        ax.set_xlabel("knee flexion (deg)")
        ax.set_ylabel("fraction of the anterior restraint")
        ax.set_title("ACL share of the anterior drawer restraint")
        ax.legend(fontsize=7)
        fig.tight_layout()
        figs["acl_share"] = fig
    # Rotational drawer (Fig 4.14).
    rot_rows = [r for r in rows if r["axial_torque_N_m"] != 0.0]
    if rot_rows:
        torques = sorted({r["axial_torque_N_m"] for r in rows}, reverse=True)
        conds = list(dict.fromkeys(r["condition"] for r in rows))
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        w = 0.8 / len(torques)
        for k, tq in enumerate(torques):
            ys = []
            for cond in conds:
                rr = [r for r in rows if r["condition"] == cond and r["axial_torque_N_m"] == tq]
                ys.append(rr[0]["translation_mm"] if rr else np.nan)
            name = "internal" if tq > 0 else "external" if tq < 0 else "neutral"
            bars = ax.bar(np.arange(len(conds)) + (k - (len(torques) - 1) / 2) * w, ys, width=w,
                          label=f"{name} ({tq:+g} N·m)")
            for b, y in zip(bars, ys):
                ax.text(b.get_x() + b.get_width() / 2, y, f"{y:.1f}", ha="center", va="bottom", fontsize=8)
        ax.set_xticks(np.arange(len(conds)), conds)
        ax.set_ylabel("anterior translation under the drawer load (mm)")
        ax.set_title(f"rotational drawer at {rows[0]['flexion_deg']:g}° (Fig 4.14)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        figs["rotational_drawer"] = fig
    return figs
