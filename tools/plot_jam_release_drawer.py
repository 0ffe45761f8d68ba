"""Ours vs OpenSim-JAM's release anterior_laxity run (docs/jam_protocols.md 1d): knee_tx_r and
knee_rot_r vs time and vs the applied force, intact and without the ACL.

    python tools/plot_jam_release_drawer.py RUN [RUN_LABEL=RUN ...] --out docs/images/jam_release_drawer.png

RUN: a run folder with timeseries.csv (``knee-drake run drawer_jam_release``) or a timeseries.npz.
JAM's full series are read from the mirror of github clnsmith/opensim-jam (fb77705) when it is
present (knee_drake.data.jam_release: /work/.mirror/clnsmith+opensim-jam/repo, or
$KNEE_DRAKE_JAM_MIRROR); without it only JAM's committed
key values (knee_drake.data.targets.JAM_RELEASE_DRAWER) are drawn, as markers."""

from __future__ import annotations

import argparse
import csv
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.data import jam_release, targets  # noqa: E402

EXAMPLE = "opensim-jam-release/examples/anterior_laxity"
STATES = {"intact": f"{EXAMPLE}/results/forsim/anterior_laxity_states.sto",
          "no_acl": f"{EXAMPLE}/results/forsim_acld/anterior_laxity_acld_states.sto"}
LOADS = f"{EXAMPLE}/inputs/external_loads.sto"
CODES = {"intact": 0, "no_acl": 1}


def jam_series() -> dict | None:
    """JAM's time series {condition: (t s, tx mm, rot deg, force N)} from the mirror, or None."""
    loads = jam_release.read_sto(LOADS)
    if loads is None:
        return None
    out = {}
    for cond, path in STATES.items():
        s = jam_release.read_sto(path)
        force = np.interp(s.time, loads.time, loads.column("tibia_proximal_r_force_vx"))
        out[cond] = (s.time, 1e3 * s.column("/jointset/knee_r/knee_tx_r/value"),
                     np.degrees(s.column("/jointset/knee_r/knee_rot_r/value")), force)
    return out


def our_series(run: Path) -> dict:
    """{condition: (t, tx mm, rot deg, force N)} of a drawer_jam_release run."""
    if run.suffix == ".npz" or (run / "timeseries.npz").is_file():
        z = np.load(run if run.suffix == ".npz" else run / "timeseries.npz")
        cols = {k: z[k] for k in z.files}
    else:
        with open(run / "timeseries.csv", newline="") as f:
            rows = list(csv.DictReader(f))
        cols = {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}
    out = {}
    for cond, code in CODES.items():
        m = cols["condition_code"] == code
        if m.any():
            out[cond] = (cols["time_s"][m], cols["jam_knee_tx_mm"][m], cols["jam_knee_rot_deg"][m], cols["load_N"][m])
    return out


def main(argv=None) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    p = argparse.ArgumentParser()
    p.add_argument("runs", nargs="+", help="RUN or LABEL=RUN")
    p.add_argument("--out", required=True)
    args = p.parse_args(argv)
    jam = jam_series()
    fig, ax = plt.subplots(2, 2, figsize=(11, 7.5))
    colours = {"intact": "tab:blue", "no_acl": "tab:red"}
    styles = ["-", "--", ":"]
    for cond, c in colours.items():
        if jam is not None:
            t, tx, rot, f = jam[cond]
            ax[0, 0].plot(t, tx, color=c, lw=3, alpha=0.35, label=f"JAM {cond}")
            ax[0, 1].plot(t, rot, color=c, lw=3, alpha=0.35, label=f"JAM {cond}")
            ramp = t >= 2.0 - 1e-9
            ax[1, 0].plot(f[ramp], tx[ramp], color=c, lw=3, alpha=0.35)
            ax[1, 1].plot(f[ramp], rot[ramp], color=c, lw=3, alpha=0.35)
        k = targets.JAM_RELEASE_DRAWER
        ts = sorted(k[cond]["knee_tx_mm"])
        ax[0, 0].plot(ts, [k[cond]["knee_tx_mm"][t] for t in ts], "o", color=c, mfc="none")
        ax[0, 1].plot(ts, [k[cond]["knee_rot_deg"][t] for t in ts], "o", color=c, mfc="none")
        ax[1, 0].plot([k["load_N"][t] for t in ts], [k[cond]["knee_tx_mm"][t] for t in ts], "o", color=c, mfc="none")
        ax[1, 1].plot([k["load_N"][t] for t in ts], [k[cond]["knee_rot_deg"][t] for t in ts], "o", color=c, mfc="none")
    for i, spec in enumerate(args.runs):
        label, _, path = spec.rpartition("=")
        label = label or "ours"
        for cond, (t, tx, rot, f) in our_series(Path(path)).items():
            c, ls = colours[cond], styles[i % len(styles)]
            ax[0, 0].plot(t, tx, color=c, ls=ls, label=f"{label} {cond}")
            ax[0, 1].plot(t, rot, color=c, ls=ls, label=f"{label} {cond}")
            ramp = t >= 2.0 - 1e-9
            ax[1, 0].plot(f[ramp], tx[ramp], color=c, ls=ls)
            ax[1, 1].plot(f[ramp], rot[ramp], color=c, ls=ls)
    for a, (x, y) in zip(ax.flat, [("time (s)", "knee_tx_r (mm)"), ("time (s)", "knee_rot_r (deg)"),
                                   ("anterior force (N)", "knee_tx_r (mm)"), ("anterior force (N)", "knee_rot_r (deg)")]):
        a.set_xlabel(x)
        a.set_ylabel(y)
        a.grid(alpha=0.3)
    for a in ax[0]:
        a.axvspan(2.0, 3.0, color="0.9", zorder=0)
    ax[0, 0].legend(fontsize=7)
    fig.suptitle("Anterior laxity, JAM's release protocol (25°, 0→100 N pchip over 2-3 s): ours vs OpenSim-JAM "
                 "(thick pale: JAM's .sto; circles: its committed key values)", fontsize=9)
    fig.tight_layout()
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.out, dpi=90)
    print("wrote", args.out)


if __name__ == "__main__":
    main()
