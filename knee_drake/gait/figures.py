"""Figures of the gait runs (matplotlib, Agg): standing, tracking (angles, GRF, torques), the
per-condition gait-cycle figures shaped like the thesis's Figs 4.15–4.21, and standing with the
detailed knee. Inputs are the runs' time series (columns in deg, mm, N, N·m)."""

from __future__ import annotations

from knee_drake.build.fullbody import WALK_DIR
from knee_drake.data.gait_data import SUBJECT01_MASS_KG, read_mot
from knee_drake.gait.recording import G


def _pyplot():
    """matplotlib.pyplot on the Agg backend (imported only when a figure is made)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def standing_figures(table, summary):
    """Standing (thesis Fig 3.18): pelvis height change and vertical GRF per foot."""
    plt = _pyplot()
    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    t = table["time_s"]
    ax[0].plot(t, 1e3 * (table["pelvis_height_m"] - table["pelvis_height_m"][0]))
    b = summary["band_mm"]
    ax[0].axhspan(-b, b, color="g", alpha=0.1, label=f"±{b:g} mm band")
    ax[0].set_ylabel("pelvis height change (mm)")
    ax[0].legend()
    ax[1].plot(t, table["grf_right_z_N"], label="right")
    ax[1].plot(t, table["grf_left_z_N"], label="left")
    ax[1].axhline(summary["body_weight_N"] / 2, color="k", ls=":", label="BW/2")
    ax[1].set_ylabel("vertical GRF (N)")
    ax[1].set_xlabel("time (s)")
    ax[1].legend()
    fig.suptitle("Standing (thesis Fig 3.18): joint servos hold the posture")
    return {"standing": fig}


def tracking_figures(table, summary, joints):
    """Tracking stage: sagittal angles vs the IK, vertical GRF vs subject01, right servo torques."""
    plt = _pyplot()
    show = ["hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l"]
    fig, axs = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    t = table["trial_time_s"]
    for ax, n in zip(axs.T.ravel(), show):
        ax.plot(t, table[f"{n}_ref_deg"], "k--", label="IK (recorded)")
        ax.plot(t, table[f"{n}_deg"], label="model")
        ax.set_title(n)
        ax.set_ylabel("deg")
    axs[0, 0].legend()
    fig.suptitle(f"Tracking the recorded gait: RMS error {summary['rms_tracking_error']['joints_deg']:.2f}° (all joints)")
    fig2, ax = plt.subplots(figsize=(8, 4))
    bw = summary["model"]["body_weight_N"]
    ax.plot(t, table["grf_right_z_N"] / bw, "C0", label="model right")
    ax.plot(t, table["grf_left_z_N"] / bw, "C1", label="model left")
    measured = summary["grf_right_vertical"]["measured_subject01"]  # None when the window has no GRF peaks
    if "measured_grf_right_z_N" in table and measured is not None:
        bw_s = measured["subject_mass_kg"] * G
        ax.plot(t, table["measured_grf_right_z_N"] / bw_s, "C0--", label="subject01 right (measured)")
        ax.plot(t, table["measured_grf_left_z_N"] / bw_s, "C1--", label="subject01 left (measured)")
    ax.axhspan(1.1, 1.3, color="g", alpha=0.1, label="normal-gait peak band")
    ax.set_xlabel("trial time (s)")
    ax.set_ylabel("vertical GRF (body weights)")
    ax.set_title("Vertical GRF, tracking stage (revolute knees)")
    ax.legend(fontsize=8)
    fig3, ax3 = plt.subplots(figsize=(8, 4))
    for n in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r"):
        ax3.plot(t, table[f"{n}_torque_N_m"], label=n)
    ax3.set_xlabel("trial time (s)")
    ax3.set_ylabel("servo torque (N·m)")
    ax3.legend()
    return {"tracking_angles": fig, "grf_vertical": fig2, "joint_torques_right": fig3}


def condition_figures(tables, runs, cfg, events):
    """Per ligament condition (``tables``: condition -> time series): GRF vs % cycle (Figs 4.15–4.18),
    knee flexion, translation, rotation, adduction (Figs 4.19–4.21) and the knee loads in stance."""
    plt = _pyplot()
    figs = {}
    grf = read_mot(WALK_DIR / cfg.grf_file)
    T = events["cycle"]["duration_s"]
    mpct = 100.0 * (grf.time - events["cycle"]["heel_strike_s"]) / T
    mm = (mpct >= -20) & (mpct <= 100)
    bw_s = SUBJECT01_MASS_KG * G
    # Figs 4.15-4.18: vertical and AP GRF vs % gait cycle, per condition.
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(mpct[mm], grf["ground_force_vy"][mm] / bw_s, "k--", label="subject01 (measured)")
    ax[1].plot(mpct[mm], grf["ground_force_vx"][mm] / bw_s, "k--", label="subject01 (measured)")
    for c, tab in tables.items():
        if "cycle_percent" not in tab:
            continue
        bw = 80.0 * G
        ax[0].plot(tab["cycle_percent"], tab["grf_right_z_N"] / bw, label=f"model, {c}")
        ax[1].plot(tab["cycle_percent"], tab["grf_right_x_N"] / bw, label=f"model, {c}")
    ax[0].axhspan(1.1, 1.3, color="g", alpha=0.1, label="normal peak band 1.1-1.3 BW")
    ax[0].set_ylabel("right vertical GRF (BW)")
    ax[1].set_ylabel("right AP GRF (BW)")
    ax[1].set_xlabel("% gait cycle (right heel strike = 0; model on its own strike)")
    ax[0].legend(fontsize=8)
    fig.suptitle("E6 right-foot GRF (thesis Figs 4.15-4.18)")
    figs["grf_vs_cycle"] = fig
    # Figs 4.19-4.21: flexion, anterior translation, internal/external rotation vs % cycle.
    for stem, col, label, title in (
            ("knee_flexion_vs_cycle", "knee_r_flexion_deg", "flexion (deg)", "Knee flexion (cf. Fig 4.19)"),
            ("tibial_translation_vs_cycle", "knee_r_ref_anterior_mm", "anterior translation of the pACL point (mm)",
             "Tibial anterior translation (cf. Fig 4.20)"),
            ("tibial_rotation_vs_cycle", "knee_r_internal_rotation_deg", "internal (+) / external (-) rotation (deg)",
             "Tibial rotation (cf. Fig 4.21)"),
            ("knee_adduction_vs_cycle", "knee_r_adduction_deg", "adduction (+, varus) (deg)", "Knee ab/adduction")):
        f, a = plt.subplots(figsize=(8, 4))
        for c, tab in tables.items():
            if col in tab:
                a.plot(tab["cycle_percent_recorded"], tab[col], label=c)
        a.axvline(0.0, color="k", lw=0.5)
        ts0 = 100.0 * (runs[next(iter(tables))]["knee"]["terminal_swing"]["window_s"][0]
                       - events["cycle"]["heel_strike_s"]) / T
        a.axvspan(ts0, 0.0, color="0.8", alpha=0.5, label="terminal swing")
        if events["cycle"]["stance_percent"]:
            a.axvline(events["cycle"]["stance_percent"], color="k", ls=":", lw=0.8, label="recorded toe-off")
        a.set_xlabel("% gait cycle (recorded right heel strike = 0; before 0: the preceding swing)")
        a.set_ylabel(label)
        a.set_title(title)
        a.legend(fontsize=8)
        figs[stem] = f
    # Knee loads in stance.
    f, axs = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for c, tab in tables.items():
        if "contact_medial_N" not in tab:
            continue
        x = tab["cycle_percent_recorded"]
        axs[0].plot(x, tab["contact_medial_N"], label=f"medial, {c}")
        axs[0].plot(x, tab["contact_lateral_N"], "--", label=f"lateral, {c}")
        if "knee_ext_adduction_moment_N_m" in tab:
            axs[1].plot(x, tab["knee_ext_adduction_moment_N_m"], label=c)
        for lig in ("aACL", "pACL", "LCL", "aMCL"):
            if f"force_{lig}_N" in tab:
                axs[2].plot(x, tab[f"force_{lig}_N"], label=f"{lig}, {c}")
    axs[0].set_ylabel("TF contact (N)")
    axs[1].set_ylabel("external knee adduction moment (N·m)")
    axs[2].set_ylabel("ligament force (N)")
    axs[2].set_xlabel("% gait cycle (recorded right heel strike = 0)")
    for a in axs:
        a.legend(fontsize=7, ncol=2)
    f.suptitle("Detailed knee loads in gait")
    figs["knee_loads_vs_cycle"] = f
    return figs


def standing_detailed_figure(times, zp, ang, table):
    """Standing with the detailed right knee: pelvis height change (``zp``, m), knee adduction and
    internal rotation (``ang`` columns 1, 2, deg) and the tibiofemoral contact forces (N)."""
    plt = _pyplot()
    fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
    ax[0].plot(times, 1e3 * (zp - zp[0]))
    ax[0].set_ylabel("pelvis height change (mm)")
    ax[1].plot(times, ang[:, 1], label="adduction")
    ax[1].plot(times, ang[:, 2], label="internal rotation")
    ax[1].set_ylabel("knee (deg)")
    ax[1].legend()
    ax[2].plot(times, table["contact_medial_N"], label="medial")
    ax[2].plot(times, table["contact_lateral_N"], label="lateral")
    ax[2].set_ylabel("TF contact (N)")
    ax[2].set_xlabel("time (s)")
    ax[2].legend()
    fig.suptitle("Standing with the detailed right knee")
    return fig
