"""Figures shaped like the thesis's: results against knee flexion, one quantity group per figure.

Figure builders return matplotlib ``Figure`` objects (Agg backend, no display needed); the run
folder writer saves them as PNG."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from knee_drake.experiments.common import analysis_on_flexion_grid  # noqa: E402
from knee_drake.data import subject_data
from knee_drake.data.anatomy import load_anatomy


def _band(ax, comparison, label=None):
    """Shade a literature band and mark the thesis value, from a targets.compare() dict."""
    if not comparison:
        return
    band = comparison.get("band")
    if band:
        ax.axhspan(band[0], band[1], color="0.85", alpha=0.6, zorder=0, label=label or "literature band")


_SUBJECT_STYLE = {"passive": ("o", "0.25"), "elastic": ("^", "0.55"), "inertia": ("s", "0.75")}


def subject_frames(summary):
    """The anatomy's subject's measured frames ({condition: columns}) when the run was compared
    with them (summary["subject_dynamic_mri"]), else None."""
    if not summary.get("subject_dynamic_mri"):
        return None
    path = subject_data.mri_file_for(load_anatomy(summary["knee"]["anatomy"]).folder)
    return subject_data.load_dynamic_mri(path) if path is not None else None


def plot_subject_frames(ax, frames, column, colour=None, label=True):
    """Scatter the subject's frames of one column (markers per loading condition)."""
    for cond, (marker, grey) in _SUBJECT_STYLE.items():
        if cond in frames:
            ax.scatter(frames[cond]["flexion_deg"], frames[cond][column], s=9, marker=marker,
                       facecolors="none", edgecolors=colour or grey, linewidths=0.7, zorder=3,
                       label=f"subject, dynamic MRI ({cond})" if label else None)


def _comparison(summary, key):
    for c in summary.get("comparisons", []):
        if c.get("key") == key:
            return c
    return None


def passive_flexion_figures(table: dict, summary: dict, bundle_names) -> dict:
    """Figures of E1/E2: time history, rotations (Fig 4.3), translations (Fig 4.4), contact forces
    (Fig 4.5), bundle forces, and relative bundle lengths (Fig 3.3)."""
    figs = {}
    mask = np.zeros(len(table["flexion_deg"]), dtype=bool)
    mask[: int(np.argmax(table["flexion_deg"])) + 1] = True
    grid = analysis_on_flexion_grid(table, mask, step_deg=0.5, max_deg=120.0)
    flex = grid["flexion_deg"]
    variant = f"{summary['knee']['articular']} knee, {summary['knee']['condition']}, {summary['mode']}"

    fig, ax = plt.subplots(figsize=(7, 3.5))
    ax.plot(table["time_s"], table["flexion_deg"], "k")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("flexion (deg)")
    ax.set_title(f"Passive flexion vs time ({variant})")
    ax.grid(alpha=0.3)
    figs["flexion_vs_time"] = fig

    fig, axs = plt.subplots(1, 2, figsize=(10, 4))
    axs[0].plot(flex, grid["internal_rotation_deg"], "b", label="model")
    _band(axs[0], _comparison(summary, "e1_peak_internal_rotation"), "band of peak IR (8.5–37°)")
    axs[0].set_ylabel("internal (+) / external (−) rotation (deg)")
    axs[0].set_title("Tibial axial rotation (cf. thesis Fig 4.3)")
    axs[1].plot(flex, grid["adduction_deg"], "r", label="model")
    _band(axs[1], _comparison(summary, "e1_peak_adduction"), "band (±9°)")
    axs[1].set_ylabel("adduction (+) / abduction (−) (deg)")
    axs[1].set_title("Ab/adduction (cf. thesis Fig 4.3)")
    frames = subject_frames(summary)
    if frames is not None:
        plot_subject_frames(axs[0], frames, "internal_rotation_deg")
        plot_subject_frames(axs[1], frames, "adduction_deg")
    for ax in axs:
        ax.set_xlabel("knee flexion (deg)")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle(variant, fontsize=9)
    fig.tight_layout()
    figs["rotations_vs_flexion"] = fig

    fig, ax = plt.subplots(figsize=(7, 4.5))
    ax.plot(flex, grid["ref_anterior_mm"], label="anterior (+) / posterior (−)")
    ax.plot(flex, grid["ref_proximal_mm"], label="proximal (+) / distal (−)")
    ax.plot(flex, grid["ref_medial_mm"], label="medial (+) / lateral (−)")
    if frames is not None:  # the subject's passive frames, in each curve's colour
        for col, colour in (("ref_anterior_mm", "C0"), ("ref_proximal_mm", "C1"), ("ref_medial_mm", "C2")):
            plot_subject_frames(ax, {"passive": frames["passive"]}, col, colour, label=col == "ref_anterior_mm")
    for key, sign, colour in (("e1_posterior_shift", -1, "C0"), ("e1_proximal_shift", 1, "C1"),
                              ("e1_medial_shift", 1, "C2")):
        c = _comparison(summary, key)
        if c and c.get("band"):
            lo, hi = sorted(sign * np.asarray(c["band"], dtype=float))
            ax.errorbar([90.0], [(lo + hi) / 2], yerr=[[(hi - lo) / 2]], color=colour, capsize=4, fmt="none")
    ax.set_xlabel("knee flexion (deg)")
    ax.set_ylabel("translation of the reference point (mm)")
    ax.set_title("Reference point (tibial pACL attachment) translation (cf. Fig 4.4)\nbars at 90°: literature bands"
                 + ("; circles: the anatomy's subject, dynamic MRI (passive)" if frames is not None else ""), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    figs["translations_vs_flexion"] = fig

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for comp, colour in (("medial", "C0"), ("lateral", "C3"), ("patellofemoral", "C2")):
        col = f"contact_{comp}_N"
        if col in grid:
            ax.plot(flex, grid[col], colour, label=comp)
    ax.set_xlabel("knee flexion (deg)")
    ax.set_ylabel("contact force (N)")
    ax.set_title("Tibiofemoral contact force (cf. Fig 4.5)")
    ax.grid(alpha=0.3)
    ax.legend()
    figs["contact_vs_flexion"] = fig

    if "cop_medial_anterior_mm" in grid:
        fig, ax = plt.subplots(figsize=(7, 4.5))
        for comp, colour in (("medial", "C0"), ("lateral", "C3")):
            ax.plot(flex, grid[f"cop_{comp}_anterior_mm"], colour, label=f"{comp} compartment")
        ax.set_xlabel("knee flexion (deg)")
        ax.set_ylabel("centre of pressure, anterior (+) on the tibia (mm)")
        ax.set_title("Tibial contact point vs flexion (cf. Freeman & Pinskerova; thesis Table 3.1)\n"
                     "gaps: compartment unloaded")
        ax.grid(alpha=0.3)
        ax.legend()
        figs["contact_point_vs_flexion"] = fig

    fig, ax = plt.subplots(figsize=(8, 5))
    for i, name in enumerate(bundle_names):
        ax.plot(flex, grid[f"force_{name}_N"], color=plt.cm.tab20(i % 20), label=name)
    ax.set_xlabel("knee flexion (deg)")
    ax.set_ylabel("bundle force (N)")
    ax.set_title("Ligament bundle forces")
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=7)
    figs["ligament_forces_vs_flexion"] = fig

    fig, ax = plt.subplots(figsize=(8, 5))
    top = min(90.0, float(flex[-1]))
    sel = flex <= top + 1e-9
    for i, name in enumerate(bundle_names):
        length = grid[f"length_{name}_mm"][sel]
        iso = summary["isometry"][name]["isometric"]
        ax.plot(flex[sel], length / length[0], color=plt.cm.tab20(i % 20), lw=2.2 if iso else 1.0,
                ls="-" if iso else "--", label=f"{name}{' (isometric)' if iso else ''}")
    ax.axhspan(0.95, 1.05, color="0.85", alpha=0.6, zorder=0, label="±5 % isometry band")
    ax.set_xlabel("knee flexion (deg)")
    ax.set_ylabel("relative length L / L(0°)")
    ax.set_title("Ligament relative length vs flexion (cf. thesis Fig 3.3)")
    ax.grid(alpha=0.3)
    ax.legend(ncol=3, fontsize=7)
    figs["relative_length_vs_flexion"] = fig
    return figs


def pressure_map_figure(snapshots: dict) -> "plt.Figure":
    """Hydroelastic pressure on the tibial plateau (seen from above, tibia frame: anterior up,
    lateral right) at each snapshot flexion angle; both compartments on one map per angle."""
    angles = sorted(a for a in snapshots)
    fig, axs = plt.subplots(1, len(angles), figsize=(3.2 * len(angles), 3.8), squeeze=False)
    vmax = max((float(np.max(m[1])) for snap in snapshots.values() for k, m in snap.items()
                if k != "flexion_deg" and len(m[1])), default=1.0) * 1e-6
    sc = None
    for ax, angle in zip(axs[0], angles):
        snap = snapshots[angle]
        peaks = []
        for comp in ("medial", "lateral"):
            if comp not in snap or not len(snap[comp][1]):
                peaks.append(f"{comp[0].upper()} 0")
                continue
            pts, p, _ = snap[comp]
            sc = ax.scatter(1e3 * pts[:, 2], 1e3 * pts[:, 0], c=1e-6 * p, s=4, cmap="inferno", vmin=0.0, vmax=vmax)
            peaks.append(f"{comp[0].upper()} {1e-6 * np.max(p):.2f}")
        ax.set_title(f"{snap['flexion_deg']:.0f}° flexion\npeak MPa: {', '.join(peaks)}", fontsize=9)
        ax.set_xlim(-45, 45)
        ax.set_ylim(-35, 35)
        ax.set_aspect("equal")
        ax.set_xlabel("lateral (+) (mm)")
        ax.grid(alpha=0.3)
    axs[0][0].set_ylabel("anterior (+) (mm)")
    if sc is not None:
        fig.colorbar(sc, ax=axs[0].tolist(), label="contact pressure (MPa)", shrink=0.8)
    fig.suptitle("Tibial cartilage contact pressure (hydroelastic), viewed from above", fontsize=10)
    return fig
