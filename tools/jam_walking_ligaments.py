"""The ligament fibres' forces of lenhart2015.osim at COMAK's own walking states (docs/jam_walking.md).

    python tools/jam_walking_ligaments.py [--every N] [--json FILE]
                                          [--ours RUN_DIR --substitute knee_rot_r [knee_flex_r ...]]

JAM's released walking run (github clnsmith/opensim-jam fb77705, examples/walking/results/comak)
reports muscle forces and the knee's secondary coordinates but not the ligament forces (those come
from its JointMechanicsTool, whose output is not in the release). The fibres are lenhart2015.osim's
Blankevoort1991Ligaments, a pure function of the fibre length, so their forces follow from COMAK's
knee_r / pf_r coordinates: our lenhart_jam knee (scenario passive_flexion_jam_release, every force
element of the .osim, implementation checked against JAM's ForceReporter in docs/jam_audit.md) is put
at each COMAK sample's pose (knee_drake.experiments.jam_audit.set_jam_pose; velocities zero, so the
fibres' damping term is left out) and each fibre's tension is read. Also written: our hydroelastic
TF contact force at COMAK's pose (ours, not COMAK's). Prints the ACL / PCL / MCL fibre peaks in stance
and swing; ``--json`` writes every sample (N, s). Needs the mirror (knee_drake.data.jam_release);
exits 2 without it. ~35 s CPU in all.

``--ours RUN_DIR --substitute C ...``: an attribution probe. At each COMAK sample the named knee_r
rotations (knee_flex_r, knee_add_r, knee_rot_r: Grood & Suntay angles, which our walk reports as
knee_r_flexion / adduction / internal_rotation_deg) are replaced by OUR walk's value at the same
% of its own right cycle (the intact columns of a gait_muscles run's timeseries.csv), the other
coordinates kept at COMAK's; prints the ACL stance maxima of each substitution beside COMAK's own.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from knee_drake.app.scenarios import load_and_validate  # noqa: E402
from knee_drake.data import jam_release as jr  # noqa: E402
from knee_drake.data import jam_walking as jw  # noqa: E402
from knee_drake.experiments import jam_audit as ja  # noqa: E402


#: Our walk's column of each substitutable knee_r rotation (deg).
OURS_COLUMN = {"knee_flex_r": "knee_r_flexion_deg", "knee_add_r": "knee_r_adduction_deg",
               "knee_rot_r": "knee_r_internal_rotation_deg"}


def build_model():
    sc = load_and_validate(REPO / "scenarios" / "passive_flexion_jam_release.yaml", [])
    return ja.build_audit_model(sc.knee, sc.plant_config, None, muscle_activation=None)


def fibre_forces(every: int = 1, model=None, substitute: dict | None = None) -> dict:
    """{"time_s": [...], "cycle_percent": [...], "force_N": {fibre: [...]}, "tf_contact_ours_N": [...]}
    at every ``every``-th COMAK sample. ``substitute``: {coordinate: (our cycle %, our value deg)} put in
    place of COMAK's at the same % of the cycle."""
    states = jr.read_sto(jw.COMAK_STATES)
    events = jw.gait_events()
    model = model or build_model()
    times = np.asarray(states.time, float)[::every]
    out = {"time_s": [], "cycle_percent": [], "force_N": {}, "tf_contact_ours_N": []}
    for t in times:
        q = ja.jam_coordinates_at(states, float(t))
        for c, (pct, deg) in (substitute or {}).items():
            q[c] = float(np.radians(np.interp(jw.cycle_percent(t, events), pct, deg)))
        res = ja.audit_at(model, q)
        out["time_s"].append(float(t))
        out["cycle_percent"].append(float(jw.cycle_percent(t, events)))
        for n, k, f in zip(res.names, res.kinds, res.force_N):
            if k == "ligament":
                out["force_N"].setdefault(n, []).append(float(f))
        tf = res.contact.get("tf")
        out["tf_contact_ours_N"].append(float(np.linalg.norm(tf["force_F"])) if tf else 0.0)
    return out


def substitution_probe(run_dir: Path, coords, every: int) -> int:
    import csv

    with open(run_dir / "timeseries.csv") as f:
        rows = list(csv.reader(f))
    head, data = rows[0], np.array(rows[1:], float)
    col = lambda n: data[:, head.index(f"intact_{n}")]  # noqa: E731
    pct = col("cycle_percent")
    cyc = (pct >= 0) & (pct <= 100)
    ev = jw.gait_events()
    model = build_model()
    cases = [()] + [(c,) for c in coords] + ([tuple(coords)] if len(coords) > 1 else [])
    print("| substituted (ours at the same % cycle) | ACLam2 | ACLam3 | ACLam sum | ACLpl1 | ACLpl2 | ACLpl sum |\n"
          "|---|---:|---:|---:|---:|---:|---:|")
    for case in cases:
        sub = {c: (pct[cyc], col(OURS_COLUMN[c])[cyc]) for c in case}
        out = fibre_forces(every, model, sub)
        t = np.array(out["time_s"])
        st = (t >= ev.right_heel_strike_s) & (t <= ev.right_toe_off_s)
        f = {n: np.array(v)[st] for n, v in out["force_N"].items()}
        am = sum(v for n, v in f.items() if n.startswith("ACLam"))
        pl = sum(v for n, v in f.items() if n.startswith("ACLpl"))
        print(f"| {' + '.join(case) or 'none (COMAK)'} | {f['ACLam2'].max():.1f} | {f['ACLam3'].max():.1f} | "
              f"{am.max():.1f} | {f['ACLpl1'].max():.1f} | {f['ACLpl2'].max():.1f} | {pl.max():.1f} |")
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--every", type=int, default=1, help="use every N-th COMAK sample")
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--ours", type=Path, default=None, help="a gait_muscles run folder (intact columns)")
    ap.add_argument("--substitute", nargs="*", default=(), choices=sorted(OURS_COLUMN))
    a = ap.parse_args(argv)
    if jr.mirror() is None:
        print(f"no mirror of {jr.REPOSITORY} at {jr.COMMIT[:7]} ($KNEE_DRAKE_JAM_MIRROR)", file=sys.stderr)
        return 2
    t0 = time.process_time()
    if a.ours:
        return substitution_probe(a.ours, a.substitute, a.every)
    out = fibre_forces(a.every)
    out["cpu_s"] = time.process_time() - t0
    ev = jw.gait_events()
    t = np.array(out["time_s"])
    stance = (t >= ev.right_heel_strike_s) & (t <= ev.right_toe_off_s)
    print(f"{len(t)} samples, {out['cpu_s']:.1f} s CPU; stance {ev.right_heel_strike_s:.3f}-{ev.right_toe_off_s:.3f} s")
    print("| fibre | stance max, N (t s) | swing max, N |\n|---|---:|---:|")
    for n, f in out["force_N"].items():
        f = np.array(f)
        if not n.startswith(("ACL", "PCL", "MCL")):
            continue
        i = int(np.argmax(np.where(stance, f, -1)))
        print(f"| {n} | {f[stance].max():.1f} ({t[i]:.2f}) | {f[~stance].max() if np.any(~stance) else float('nan'):.1f} |")
    if a.json:
        a.json.write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
