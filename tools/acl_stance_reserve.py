"""The aACL's stance load and the knee reserve of a muscle-driven walk, from its run folder
(issue #17; docs/swing_load.md "Stance: the aACL" and "no_acl's reserve").

    python tools/acl_stance_reserve.py RUN_DIR [--aacl intact] [--reserve no_acl] [--compare intact]
                                      [--plots DIR]

RUN_DIR: a `knee-drake run gait_muscles` folder (its timeseries.csv must have the per-fibre
``<cond>_strain_<fibre>`` and ``<cond>_knee_capacity_*`` columns the muscle walk writes since this
session). Prints markdown:

* **ACLam data check**: each ACLam fibre's slack length and reference strain in
  sdf/lenhart2015/ligament_fibres.csv against lenhart2015.osim (the JAM mirror's copy, else
  /work/shared/data) and the straight length at the coincident-frames pose.
* **When each ACL fibre is taut** in the ``--aacl`` condition's stance (right foot loaded): the largest
  strain and force, the pose there; the same fibre along OpenSim-JAM's passive flexion (its states,
  our straight-line strain, checked against JAM's own reported strain) and along the subject's own
  dynamic-MRI frames (sdf/lenhart2015/dynamic_mri_kinematics.csv) at the same flexion.
* **Which coordinate makes ACLam2 taut**: from JAM's passive pose at the walk's flexion to the walk's
  pose, one knee_r coordinate at a time (knee_drake.model.fibre_pose.coordinate_contributions).
* **The reserve** of the ``--reserve`` condition: when, the required / muscle / reserve moments, the
  muscles' capacity in the required direction, the muscles at full activation, the knee moment arms
  and the secondary coordinates beside the ``--compare`` condition.

Needs the JAM mirror (knee_drake.data.jam_release) for the JAM columns; without it they are "n/a".
"""

from __future__ import annotations

import argparse
import csv
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.data import jam_release  # noqa: E402
from knee_drake.data.anatomy import load_anatomy  # noqa: E402
from knee_drake.data.subject_data import load_dynamic_mri  # noqa: E402
from knee_drake.model.fibre_pose import (KNEE_R_COORDINATES, coordinate_contributions, fibre_strains,  # noqa: E402
                                         knee_r_poses, pose_from_jcs, poses_to_knee_r)
from knee_drake.model.ligament_set import ligament_set  # noqa: E402

SHARED_OSIM = Path("/work/shared/data/lenhart2015/lenhart2015.osim")
STANCE_N = 20.0  # right vertical GRF above which the foot is loaded (the walk's own rule, detailed_knee)


def read_run(run_dir: Path) -> dict:
    with open(run_dir / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    head, body = rows[0], rows[1:]
    data = np.array([[float(x) if x not in ("", "nan") else np.nan for x in r] for r in body])
    return {h: data[:, i] for i, h in enumerate(head)}


def heel_strikes(run_dir: Path, cond: str) -> list:
    """The condition's simulated right heel strikes (trial s) from the run's summary.json."""
    import json

    runs = json.loads((run_dir / "summary.json").read_text()).get("runs", {})
    return list(runs.get(cond, {}).get("simulated_events", {}).get("right_heel_strikes_s", []))


def acl_fibres():
    anatomy = load_anatomy("lenhart2015")
    fibres = [b for b in ligament_set(anatomy, "lenhart_fibres")[0] if b.name.startswith("ACL")]
    return anatomy, fibres


def osim_slack_lengths() -> dict:
    text = jam_release.read_text(jam_release.LENHART2015_OSIM)
    if text is None and SHARED_OSIM.is_file():
        text = SHARED_OSIM.read_text()
    if text is None:
        return {}
    root = ET.fromstring(text)
    return {lig.get("name"): float(lig.find("slack_length").text) for lig in root.iter("Blankevoort1991Ligament")}


def walk_pose(T, cond, p_ref):
    g = lambda c: T[f"{cond}_{c}"]  # noqa: E731
    d = np.stack([g("knee_r_ref_anterior_mm"), g("knee_r_ref_proximal_mm"), g("knee_r_ref_medial_mm")], axis=1) / 1e3
    return pose_from_jcs(np.radians(g("knee_r_flexion_deg")), np.radians(g("knee_r_adduction_deg")),
                         np.radians(g("knee_r_internal_rotation_deg")), d, p_ref)


def jam_passive():
    """JAM's passive flexion (its flexing phase): knee_r coordinates and every ACL fibre's strain and force."""
    s = jam_release.read_sto(jam_release.PASSIVE_FLEXION_STATES)
    if s is None:
        return None
    f = jam_release.read_sto(jam_release.PASSIVE_FLEXION_FORCES)
    q = {c: s[f"/jointset/knee_r/{c}/value"] for c in KNEE_R_COORDINATES}
    flex = np.degrees(q["knee_flex_r"])
    keep = (s.time >= 0.5) & (np.gradient(flex) > 1e-6)  # the prescribed flexion ramp (0.5-2.5 s)
    keep[np.argmax(keep) - 1 if np.argmax(keep) > 0 else 0] = True
    out = {"flex_deg": flex[keep], "q": {c: v[keep] for c, v in q.items()}, "forces": f, "keep": keep}
    return out


def jam_coords_at(jam, flex_deg) -> dict:
    return {c: np.interp(flex_deg, jam["flex_deg"], v) for c, v in jam["q"].items()}


def subject_strains(fibres, p_ref) -> dict:
    out = {}
    for cond, v in load_dynamic_mri().items():
        d = np.stack([v["ref_anterior_mm"], v["ref_proximal_mm"], v["ref_medial_mm"]], axis=1) / 1e3
        R, p = pose_from_jcs(np.radians(v["flexion_deg"]), np.radians(v["adduction_deg"]),
                             np.radians(v["internal_rotation_deg"]), d, p_ref)
        out[cond] = {"flex_deg": v["flexion_deg"], "strain": fibre_strains(fibres, R, p)}
    return out


def fmt(x, nd=1):
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{nd}f}"


def aacl_report(T, cond, lines, plots, strikes=()):
    anatomy, fibres = acl_fibres()
    p_ref = anatomy.reference_point_m
    names = [b.name for b in fibres]
    # data check
    slack = osim_slack_lengths()
    lines += ["### ACL fibre data: ligament_fibres.csv against lenhart2015.osim", "",
              "| fibre | L0 csv mm | L0 .osim mm | straight length at 0 pose mm | reference strain |", "|---|---|---|---|---|"]
    for b in fibres:
        L = b.reference_length_m()
        lines.append(f"| {b.name} | {1e3 * b.slack_length_m:.3f} | {fmt(1e3 * slack[b.name], 3) if b.name in slack else 'n/a'} | "
                     f"{1e3 * L:.3f} | {L / b.slack_length_m - 1:+.3f} |")
    am = [b for b in fibres if b.name.startswith("ACLam")]
    lines += ["", f"Mean ACLam reference strain: {np.mean([b.reference_length_m() / b.slack_length_m - 1 for b in am]):+.3f}", ""]
    # our pose and its check against the logged strain
    R, p = walk_pose(T, cond, p_ref)
    e_pose = fibre_strains(fibres, R, p)
    e_log = np.stack([T[f"{cond}_strain_{n}"] for n in names], axis=1)
    ok = np.all(np.isfinite(e_log), axis=1) & np.all(np.isfinite(e_pose), axis=1)
    lines.append(f"Strain from the logged JCS pose vs the ligament system's logged strain: max |diff| "
                 f"{np.max(np.abs(e_pose[ok] - e_log[ok])):.2e} (12 ACL fibres, {ok.sum()} samples)")
    t = T["trial_time_s"]
    stance = (T[f"{cond}_grf_right_z_N"] > STANCE_N) & ok
    if len(strikes) >= 2:  # the simulated cycle's stance only
        stance &= (t >= strikes[0]) & (t <= strikes[1])
    flex = T[f"{cond}_knee_r_flexion_deg"]
    jam = jam_passive()
    subj = subject_strains(fibres, p_ref)
    ii = np.nonzero(stance)[0]
    lines += ["", f"### When each ACL fibre is taut ({cond}, right stance: {ii.size} samples, "
              f"{t[ii[0]]:.2f}-{t[ii[-1]]:.2f} s of the trial)", "",
              "| fibre | stance max strain | at s | flex ° | add ° | int rot ° | ant mm | force N | taut samples | "
              "JAM passive strain at that flexion | JAM max strain 0-60° | subject (elastic) strain at that flexion |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    jam_strain = None
    if jam is not None:
        kq = jam["keep"]
        jam_strain = np.stack([jam["forces"][f"{n}.strain"][kq] for n in names], axis=1)
    for k, n in enumerate(names):
        j = ii[np.argmax(e_log[ii, k])]
        f_at = flex[j]
        jam_at = np.interp(f_at, jam["flex_deg"], jam_strain[:, k]) if jam is not None else None
        jam60 = float(np.max(jam_strain[jam["flex_deg"] <= 60.0, k])) if jam is not None else None
        se = subj["elastic"]
        sub_at = (np.interp(f_at, se["flex_deg"], se["strain"][:, k])
                  if se["flex_deg"][0] <= f_at <= se["flex_deg"][-1] else None)
        lines.append(f"| {n} | {e_log[j, k]:+.3f} | {t[j]:.2f} | {f_at:.1f} | {T[f'{cond}_knee_r_adduction_deg'][j]:.1f} | "
                     f"{T[f'{cond}_knee_r_internal_rotation_deg'][j]:.1f} | {T[f'{cond}_knee_r_ref_anterior_mm'][j]:.1f} | "
                     f"{T[f'{cond}_force_{n}_N'][j]:.1f} | {int(np.sum(e_log[ii, k] > 0))} | {fmt(jam_at, 3)} | "
                     f"{fmt(jam60, 3)} | {fmt(sub_at, 3)} |")
    # which coordinate makes ACLam2 taut
    k2 = names.index("ACLam2")
    taut = ii[e_log[ii, k2] > 0]
    if jam is not None and taut.size:
        ours = poses_to_knee_r(R[taut], p[taut])
        base = jam_coords_at(jam, np.degrees(ours["knee_flex_r"]))
        base["knee_flex_r"] = ours["knee_flex_r"]
        con = coordinate_contributions([fibres[k2]], base, ours)
        jpk = int(np.argmax(e_log[taut, k2]))
        lines += ["", f"### ACLam2: JAM's passive pose at the walk's flexion -> the walk's pose, one knee_r coordinate "
                  f"at a time ({taut.size} taut stance samples; the stance peak at {t[taut[jpk]]:.2f} s)", "",
                  "| | strain at JAM's passive pose | " + " | ".join(KNEE_R_COORDINATES[1:]) + " | all six |",
                  "|---|---|" + "---|" * 6]
        for label, sl in (("peak", slice(jpk, jpk + 1)), ("mean of taut samples", slice(None))):
            lines.append(f"| {label} | {np.mean(con['base'][sl, 0]):+.3f} | "
                         + " | ".join(f"{np.mean(con[c][sl, 0]):+.3f}" for c in KNEE_R_COORDINATES[1:])
                         + f" | {np.mean(con['total'][sl, 0]):+.3f} |")
        d = {c: 1e3 * (ours[c] - base[c]) if c.startswith("knee_t") else np.degrees(ours[c] - base[c])
             for c in KNEE_R_COORDINATES[1:]}
        lines.append("| walk − JAM (peak; ° / mm) | | " + " | ".join(f"{d[c][jpk]:+.2f}" for c in KNEE_R_COORDINATES[1:])
                     + " | |")
        lines.append("| walk − JAM (mean) | | " + " | ".join(f"{np.mean(d[c]):+.2f}" for c in KNEE_R_COORDINATES[1:])
                     + " | |")
    if plots is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(1, 2, figsize=(12, 4.5))
        for k, n in enumerate(names):
            if not n.startswith("ACLam"):
                continue
            line, = ax[0].plot(t, e_log[:, k], lw=1, label=n)
            ax[1].plot(flex[stance], e_log[stance, k], ".", ms=3, color=line.get_color(), label=f"{n} walk stance")
            if jam is not None:
                ax[1].plot(jam["flex_deg"], jam_strain[:, k], "-", color=line.get_color(), lw=1)
            se = subj["elastic"]
            ax[1].plot(se["flex_deg"], se["strain"][:, k], "--", color=line.get_color(), lw=1)
        for a in ax:
            a.axhline(0, color="k", lw=0.5)
            a.set_ylabel("strain (-)")
        ax[0].fill_between(t, -0.2, 0.15, where=stance, color="0.9", step="mid")
        ax[0].set_xlabel("trial time (s); grey: right stance")
        ax[0].set_title(f"ACLam fibre strains, {cond} walk")
        ax[1].set_xlabel("knee flexion (°)")
        ax[1].set_xlim(-5, 90)
        ax[1].set_title("dots: walk stance; solid: JAM passive flexion;\ndashed: subject dynamic MRI (elastic)", fontsize=9)
        ax[1].legend(fontsize=7, ncol=2)
        fig.tight_layout()
        fig.savefig(plots / "aacl_strain.png", dpi=110)
        plt.close(fig)


def reserve_report(T, cond, comp, lines, plots, strikes=()):
    t = T["trial_time_s"]
    g = lambda c, k: T[f"{c}_{k}"]  # noqa: E731
    res, req, mus = (g(cond, f"knee_flexion_r_{k}_N_m") for k in ("reserve", "required", "muscle_moment"))
    ok = np.isfinite(res)
    peak_total = np.nanmax(np.abs(mus + res))
    j = int(np.nanargmax(np.abs(res)))
    cap_f, cap_e = g(cond, "knee_capacity_flexion_N_m"), g(cond, "knee_capacity_extension_N_m")
    big = ok & (np.abs(res) > 0.1 * np.nanmax(np.abs(res)))
    lines += ["", f"### Knee reserve, {cond}", "",
              f"Share {np.nanmax(np.abs(res)) / peak_total:.3f} of the peak knee moment ({peak_total:.1f} N·m); "
              f"peak reserve {res[j]:+.1f} N·m at {t[j]:.2f} s (flexion {g(cond, 'knee_r_flexion_deg')[j]:.1f}°, "
              f"right GRF {g(cond, 'grf_right_z_N')[j]:.0f} N). Samples with |reserve| > 10 % of its peak: "
              f"{int(big.sum())} ({', '.join(f'{x:.2f}' for x in t[big][:12])}{' ...' if big.sum() > 12 else ''} s).", ""]
    if len(strikes) >= 2:
        w = (t >= strikes[0]) & (t <= strikes[1]) & ok
        jc = np.nonzero(w)[0][np.argmax(np.abs(res[w]))]
        lines += [f"Over the simulated cycle only (right heel strikes {strikes[0]:.2f} -> {strikes[1]:.2f} s): share "
                  f"{np.max(np.abs(res[w])) / np.max(np.abs((mus + res)[w])):.3f} (reserve {res[jc]:+.2f} N·m at {t[jc]:.2f} s, "
                  f"peak knee moment {np.max(np.abs((mus + res)[w])):.1f} N·m).", ""]
    lines += [

              "| trial s | flex ° | ref ° | required N·m | muscles N·m | reserve N·m | capacity flex / ext N·m | "
              "muscles at a ≥ 0.99 | other coordinates' reserves N·m | ant mm | int rot ° | add ° | PF contact N | PT N |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    musc = [k[len(cond) + 12:] for k in T if k.startswith(f"{cond}_activation_")]
    others = [k[len(cond) + 1:-len("_reserve_N_m")] for k in T
              if k.startswith(f"{cond}_") and k.endswith("_reserve_N_m") and "knee_flexion_r" not in k]
    for i in np.nonzero(big)[0][:14]:
        sat = [m for m in musc if g(cond, f"activation_{m}")[i] >= 0.99]
        lines.append(f"| {t[i]:.2f} | {g(cond, 'knee_r_flexion_deg')[i]:.1f} | {-g(cond, 'knee_angle_r_ref_deg')[i]:.1f} | "
                     f"{req[i]:+.1f} | {mus[i]:+.1f} | {res[i]:+.1f} | {cap_f[i]:+.0f} / {cap_e[i]:+.0f} | "
                     f"{', '.join(sat) or '-'} | "
                     f"{', '.join(f'{o} {g(cond, o + chr(95) + 'reserve_N_m')[i]:+.1f}' for o in others if abs(g(cond, o + '_reserve_N_m')[i]) > 1.0) or '-'} | "
                     f"{g(cond, 'knee_r_ref_anterior_mm')[i]:.1f} | "
                     f"{g(cond, 'knee_r_internal_rotation_deg')[i]:.1f} | {g(cond, 'knee_r_adduction_deg')[i]:.1f} | "
                     f"{g(cond, 'contact_patellofemoral_N')[i]:.0f} | {g(cond, 'patellar_tendon_N')[i]:.0f} |")
    if comp is not None and f"{comp}_knee_flexion_r_reserve_N_m" in T:
        lines += ["", f"Beside {comp} at the same trial time (reserve peak {t[j]:.2f} s):", "",
                  "| muscle | " + f"{cond} arm mm | {comp} arm mm | {cond} force N | {comp} force N | {cond} a | {comp} a |",
                  "|---|---|---|---|---|---|---|"]
        top = sorted(musc, key=lambda m: -abs(g(cond, f"knee_arm_{m}_mm")[j] * g(cond, f"muscle_{m}_N")[j])
                     - abs(g(comp, f"knee_arm_{m}_mm")[j] * g(comp, f"muscle_{m}_N")[j]))[:8]
        for m in top:
            lines.append(f"| {m} | {g(cond, f'knee_arm_{m}_mm')[j]:+.1f} | {g(comp, f'knee_arm_{m}_mm')[j]:+.1f} | "
                         f"{g(cond, f'muscle_{m}_N')[j]:.0f} | {g(comp, f'muscle_{m}_N')[j]:.0f} | "
                         f"{g(cond, f'activation_{m}')[j]:.2f} | {g(comp, f'activation_{m}')[j]:.2f} |")
        lines.append(f"| required / muscles / reserve N·m | {req[j]:+.1f} / {mus[j]:+.1f} / {res[j]:+.1f} | "
                     f"{g(comp, 'knee_flexion_r_required_N_m')[j]:+.1f} / {g(comp, 'knee_flexion_r_muscle_moment_N_m')[j]:+.1f}"
                     f" / {g(comp, 'knee_flexion_r_reserve_N_m')[j]:+.1f} | | | | |")
        lines.append(f"| capacity flex / ext N·m | {cap_f[j]:+.0f} / {cap_e[j]:+.0f} | {g(comp, 'knee_capacity_flexion_N_m')[j]:+.0f}"
                     f" / {g(comp, 'knee_capacity_extension_N_m')[j]:+.0f} | | | | |")
    if plots is not None:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
        for c, ls in ((cond, "-"), (comp, "--")):
            if c is None or f"{c}_knee_flexion_r_reserve_N_m" not in T:
                continue
            ax[0].plot(t, g(c, "knee_flexion_r_required_N_m"), ls, color="k", lw=1, label=f"{c} required")
            ax[0].plot(t, g(c, "knee_flexion_r_reserve_N_m"), ls, color="r", lw=1, label=f"{c} reserve")
            ax[0].plot(t, g(c, "knee_capacity_flexion_N_m"), ls, color="b", lw=0.8, label=f"{c} capacity (flexion)")
            ax[0].plot(t, g(c, "knee_capacity_extension_N_m"), ls, color="g", lw=0.8, label=f"{c} capacity (extension)")
            ax[1].plot(t, g(c, "knee_r_flexion_deg"), ls, color="k", lw=1, label=f"{c} flexion °")
            ax[1].plot(t, g(c, "knee_r_ref_anterior_mm"), ls, color="m", lw=1, label=f"{c} anterior mm")
            ax[1].plot(t, g(c, "knee_r_internal_rotation_deg"), ls, color="c", lw=1, label=f"{c} int. rot. °")
            ax[2].plot(t, g(c, "contact_patellofemoral_N"), ls, color="orange", lw=1, label=f"{c} PF contact N")
            ax[2].plot(t, g(c, "patellar_tendon_N"), ls, color="brown", lw=1, label=f"{c} PT N")
        ax[0].set_ylim(-250, 250)
        ax[0].set_ylabel("knee moment (N·m, + flexes)")
        for a in ax:
            a.legend(fontsize=7, ncol=2)
            a.axvline(t[j], color="r", lw=0.5)
        ax[2].set_xlabel("trial time (s)")
        fig.tight_layout()
        fig.savefig(plots / "knee_reserve.png", dpi=110)
        plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("run_dir", type=Path)
    ap.add_argument("--aacl", default="intact", help="condition whose ACL fibres are examined")
    ap.add_argument("--reserve", default="no_acl", help="condition whose knee reserve is examined")
    ap.add_argument("--compare", default="intact", help="condition put beside the reserve's")
    ap.add_argument("--plots", type=Path, default=None, help="folder for aacl_strain.png / knee_reserve.png")
    a = ap.parse_args(argv)
    T = read_run(a.run_dir)
    if a.plots is not None:
        a.plots.mkdir(parents=True, exist_ok=True)
    lines = [f"# {a.run_dir}", ""]
    if f"{a.aacl}_strain_ACLam2" in T:
        aacl_report(T, a.aacl, lines, a.plots, heel_strikes(a.run_dir, a.aacl))
    else:
        lines.append(f"(no {a.aacl}_strain_* columns: run the walk on a tree whose muscle walk logs strains)")
    if f"{a.reserve}_knee_capacity_flexion_N_m" in T:
        reserve_report(T, a.reserve, a.compare, lines, a.plots, heel_strikes(a.run_dir, a.reserve))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
