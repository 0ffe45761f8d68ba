"""Check of the Lenhart-muscle mapping onto our full body's right leg by moment arms.

    python benchmarks/muscle_mapping_check.py [--osim-python /work/osim_venv/bin/python]

Three moment arms per muscle and coordinate (hip flexion, knee flexion, ankle dorsiflexion), over
knee 0..90° (30°) x hip 0 / 30° at ankle 0 and ankle ±15° at knee 30°, hip 20°:
(1) the Lenhart leg's own (``knee_drake.model.muscle_paths``), (2) the mapped muscles on our leg
(``knee_drake.model.muscle_mapping``), (3) gait2354's own muscle of the same name (OpenSim 4.6 on the
generic gait2354_simbody.osim, times our uniform length scale, which is exactly what scaling the
model uniformly does to a moment arm; knee moment arms sign-flipped because gait2354's knee_angle_r
is negative in flexion). Writes ``benchmarks/muscle_mapping.md`` and the gait2354 values to
``tests/references/gait2354_moment_arms.csv``.
"""

from __future__ import annotations

import argparse
import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
GAIT2354 = "/work/shared/data/gait2354/gait2354_simbody.osim"
REF_CSV = REPO / "tests" / "references" / "gait2354_moment_arms.csv"
# Lenhart muscle -> gait2354 muscle (gait2354 lumps the vasti into vas_int and the gastrocnemii into med_gas)
PAIRS = {"glmed1_r": "glut_med1_r", "glmed2_r": "glut_med2_r", "glmed3_r": "glut_med3_r", "bflh_r": "bifemlh_r",
         "bfsh_r": "bifemsh_r", "sart_r": "sar_r", "addmagMid_r": "add_mag2_r", "tfl_r": "tfl_r", "pect_r": "pect_r",
         "grac_r": "grac_r", "glmax1_r": "glut_max1_r", "glmax2_r": "glut_max2_r", "glmax3_r": "glut_max3_r",
         "iliacus_r": "iliacus_r", "psoas_r": "psoas_r", "quadfem_r": "quad_fem_r", "gem_r": "gem_r",
         "piri_r": "peri_r", "recfem_r": "rect_fem_r", "vasint_r": "vas_int_r", "gasmed_r": "med_gas_r",
         "soleus_r": "soleus_r", "tibpost_r": "tib_post_r", "tibant_r": "tib_ant_r"}
COORDS_L = ("hip_flex_r", "knee_flex_r", "ankle_flex_r")
COORDS_G = ("hip_flexion_r", "knee_angle_r", "ankle_angle_r")
SIGN_G = (1.0, -1.0, 1.0)


def poses() -> list[dict]:
    out = [{"hip_flex_r": np.radians(h), "knee_flex_r": np.radians(k), "ankle_flex_r": 0.0}
           for h in (0, 30) for k in (0, 30, 60, 90)]
    out += [{"hip_flex_r": np.radians(20), "knee_flex_r": np.radians(30), "ankle_flex_r": np.radians(a)} for a in (-15, 15)]
    return out


def osim_child(job_path: str, out_path: str) -> None:
    import opensim as osim

    job = json.loads(Path(job_path).read_text())
    model = osim.Model(job["osim"])
    state = model.initSystem()
    cs = model.getCoordinateSet()
    ms = model.getMuscles()
    rows = []
    for i, q in enumerate(job["poses"]):
        for c in range(cs.getSize()):
            cs.get(c).setValue(state, cs.get(c).getDefaultValue(), False)
        for name, v in q.items():
            cs.get(name).setValue(state, float(v), False)
        model.realizePosition(state)
        for n in job["muscles"]:
            m = ms.get(n)
            rows.append({"pose": i, "muscle": n, "ma": [m.computeMomentArm(state, cs.get(c)) for c in COORDS_G]})
    Path(out_path).write_text(json.dumps({"rows": rows, "version": osim.__version__}))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--osim-child", nargs=2)
    ap.add_argument("--osim-python", default=None, help="Python with opensim (default: knee_drake.paths.osim_python's lookup)")
    a = ap.parse_args(argv)
    if a.osim_child:
        osim_child(*a.osim_child)
        return 0
    sys.path.insert(0, str(REPO))
    from knee_drake.paths import osim_python

    a.osim_python = osim_python(a.osim_python) or sys.exit("no OpenSim interpreter (--osim-python, $KNEE_DRAKE_OSIM_PYTHON)")
    from knee_drake.model.lenhart_leg import LenhartLeg
    from knee_drake.model.muscle_mapping import mapped_leg_data, our_landmarks
    from knee_drake.model.muscle_paths import MusclePathSet

    P = poses()
    gposes = [{g: s * q[c] for c, g, s in zip(COORDS_L, COORDS_G, SIGN_G)} for q in P]
    with tempfile.TemporaryDirectory() as tmp:
        job, out = Path(tmp) / "job.json", Path(tmp) / "out.json"
        job.write_text(json.dumps({"osim": GAIT2354, "poses": gposes, "muscles": sorted(set(PAIRS.values()))}))
        subprocess.run([a.osim_python, __file__, "--osim-child", str(job), str(out)], check=True, cwd=tmp,
                       capture_output=True)
        res = json.loads(out.read_text())
    s = our_landmarks()["length_scale"]
    g = {(r["pose"], r["muscle"]): np.array(r["ma"]) * np.array(SIGN_G) * s for r in res["rows"]}
    with REF_CSV.open("w", newline="") as f:
        f.write(f"# OpenSim {res['version']} computeMomentArm of generic gait2354_simbody.osim muscles, times the full "
                f"body's length scale {s:.6f}; knee sign flipped (+ = flexor); written by "
                "benchmarks/muscle_mapping_check.py\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["pose", "hip_flex_deg", "knee_flex_deg", "ankle_flex_deg", "muscle", "ma_hip_mm", "ma_knee_mm",
                    "ma_ankle_mm"])
        for (i, n), v in sorted(g.items()):
            w.writerow([i, *[f"{np.degrees(P[i][c]):.1f}" for c in COORDS_L], n, *[f"{x * 1000:.4f}" for x in v]])
    A = MusclePathSet()
    md = mapped_leg_data()
    B = MusclePathSet(md, LenhartLeg(md))
    ra = np.array([A.moment_arms(q, COORDS_L) for q in P])  # (pose, muscle, coord)
    rb = np.array([B.moment_arms(q, COORDS_L) for q in P])
    lines = ["# Lenhart muscles mapped onto our full body: check by moment arms", "",
             "Generated by `benchmarks/muscle_mapping_check.py`; the map is `knee_drake.model.muscle_mapping` "
             "(docstring). Poses: knee 0/30/60/90° x hip 0/30° at ankle 0, and ankle ±15° at knee 30°, hip 20°. "
             "Moment arms in mm (+ = hip flexor, knee flexor, ankle dorsiflexor), mean over the poses where the muscle "
             "crosses the joint; 'mapped/Lenhart' is the mean ratio; 'gait2354' is the same-named muscle of gait2354 "
             "on our uniformly scaled body (OpenSim).", "",
             "| muscle (gait2354) | joint | Lenhart | mapped | mapped/Lenhart | gait2354 x s | max |mapped - gait2354| |",
             "|---|---|---|---|---|---|---|"]
    idx = {n: i for i, n in enumerate(A.names)}
    for nL in A.names:
        for j, jn in enumerate(("hip", "knee", "ankle")):
            a_, b_ = ra[:, idx[nL], j], rb[:, idx[nL], j]
            if np.max(np.abs(a_)) < 1e-3:
                continue
            gn = PAIRS.get(nL)
            gv = np.array([g[(i, gn)][j] for i in range(len(P))]) if gn else None
            lines.append(f"| {nL}" + (f" ({gn})" if gn else "") + f" | {jn} | {1000 * a_.mean():.1f} | "
                         f"{1000 * b_.mean():.1f} | {np.mean(b_ / np.where(np.abs(a_) > 1e-4, a_, np.nan)):.3f} | "
                         + (f"{1000 * gv.mean():.1f} | {1000 * np.max(np.abs(b_ - gv)):.1f} |" if gn else "- | - |"))
    (HERE / "muscle_mapping.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
