"""Reference: OpenSim 4.6 static optimization and knee joint reaction on subject01's walk (gait2354
scaled to subject01, hinge knee with the coupled translations), the target the muscle-driven walk's
knee loads are compared with.

    /work/osim_venv/bin/python benchmarks/opensim_static_optimization.py [--shared /work/shared]

Runs in the OpenSim environment only (numpy + opensim). Protocol (OpenSim's standard pipeline):
AnalyzeTool over the IK window (``subject01_walk1_ik.mot``, 6 Hz low-pass as the OpenSim example
setups), external loads ``subject01_walk1_grf.xml``; actuators added to the model's 54
Thelen2003Muscles: six pelvis residuals (CoordinateActuator, optimal force 100 N / N·m, so that a
residual is cheap: the pelvis is not actuated by muscles) and one reserve per other coordinate
(optimal force 10 N·m: a reserve torque T costs (T / 10 N·m)², i.e. 10 N·m of reserve costs as much as
one muscle at full activation; used where the muscles cannot make the moment);
StaticOptimization with activation exponent 2 and muscle force-length-velocity physiology; then
JointReaction on knee_r (on the child, tibia_r, expressed in tibia_r) from the optimisation's
forces. Writes ``tests/references/opensim_so_subject01.csv`` (time; knee reaction in the tibia frame
in N and its magnitude in body weights; reserve torques at hip, knee, ankle; summed activations; the
right leg's muscle forces in N) and
``benchmarks/opensim_static_optimization.md`` (peaks in right stance).
"""

from __future__ import annotations

import argparse
import csv
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
OUT_CSV = REPO / "tests" / "references" / "opensim_so_subject01.csv"
OUT_MD = HERE / "opensim_static_optimization.md"
MASS_KG = 72.6  # subject01 (subject01_simbody.osim total mass; sdf/fullbody/README.md)
G = 9.80665
RESERVE_NM = 10.0  # reserve optimal torque (N·m): a reserve torque T costs (T/10)² against Σa²
PELVIS = ("pelvis_tilt", "pelvis_list", "pelvis_rotation", "pelvis_tx", "pelvis_ty", "pelvis_tz")


def read_sto(path: Path) -> tuple[list[str], np.ndarray]:
    lines = path.read_text().splitlines()
    k = next(i for i, line in enumerate(lines) if line.strip().lower() == "endheader")
    cols = lines[k + 1].split("\t")
    data = np.array([[float(v) for v in line.split()] for line in lines[k + 2:] if line.strip()])
    return [c.strip() for c in cols], data


class Setup:
    """The pipeline's shared pieces in folder ``tmp``: subject01 with reserves (``model_file``), the
    external loads (``ext_file``), the IK window and :meth:`tool` (an AnalyzeTool with one analysis)."""

    def __init__(self, data: Path, tmp: Path):
        import opensim as osim

        walk = data / "subject01_walk"
        model = osim.Model(str(data / "gait2354" / "subject01_simbody.osim"))
        state = model.initSystem()
        cs = model.getCoordinateSet()
        free = [cs.get(i).getName() for i in range(cs.getSize()) if not cs.get(i).getLocked(state)]
        for name in free:
            c = cs.get(name)
            act = osim.CoordinateActuator(c.getName())
            act.setName(f"reserve_{c.getName()}")
            act.setOptimalForce(100.0 if c.getName() in PELVIS else RESERVE_NM)
            act.setMinControl(-np.inf)
            act.setMaxControl(np.inf)
            model.addForce(act)
        model.finalizeConnections()
        self.model_file = tmp / "subject01_reserves.osim"
        model.printToXML(str(self.model_file))
        ext = osim.ExternalLoads(str(walk / "subject01_walk1_grf.xml"), True)
        ext.setDataFileName(str(walk / "subject01_walk1_grf.mot"))
        self.ext_file = tmp / "grf.xml"
        ext.printToXML(str(self.ext_file))
        self.ik = walk / "subject01_walk1_ik.mot"
        _, ikd = read_sto(self.ik)
        self.t0, self.t1 = float(ikd[0, 0]), float(ikd[-1, 0])
        self.tmp = tmp

    def tool(self, name, analysis):
        import opensim as osim

        t = osim.AnalyzeTool()
        t.setName(name)
        t.setModelFilename(str(self.model_file))
        t.setCoordinatesFileName(str(self.ik))
        t.setLowpassCutoffFrequency(6.0)
        t.setExternalLoadsFileName(str(self.ext_file))
        t.setInitialTime(self.t0)
        t.setFinalTime(self.t1)
        t.setResultsDir(str(self.tmp))
        t.getAnalysisSet().cloneAndAppend(analysis)
        return t

    def run(self, name, analysis) -> None:
        import opensim as osim

        setup = self.tmp / f"{name}_setup.xml"
        self.tool(name, analysis).printToXML(str(setup))
        osim.AnalyzeTool(str(setup)).run()

    def knee_reaction(self, forces_file: Path) -> tuple[np.ndarray, np.ndarray]:
        """(time s, knee_r reaction on tibia_r in tibia_r (N, (T, 3))) from an actuator-force file."""
        import opensim as osim

        jr = osim.JointReaction()
        jr.setName("JointReaction")
        jr.setStartTime(self.t0)
        jr.setEndTime(self.t1)
        jr.setForcesFileName(str(forces_file))
        names, on, frame = osim.ArrayStr(), osim.ArrayStr(), osim.ArrayStr()
        names.append("knee_r")
        on.append("child")
        frame.append("child")
        jr.setJointNames(names)
        jr.setOnBody(on)
        jr.setInFrame(frame)
        tag = forces_file.stem
        self.run(f"jr_{tag}", jr)
        found = sorted(self.tmp.glob(f"jr_{tag}_JointReaction*.sto"))
        if not found:
            raise SystemExit(f"no JointReaction output in {sorted(p.name for p in self.tmp.iterdir())}")
        jc, jd = read_sto(found[0])
        return jd[:, 0], np.stack([jd[:, jc.index(f"knee_r_on_tibia_r_in_tibia_r_f{k}")] for k in "xyz"], axis=1)


def main(argv=None) -> int:
    import opensim as osim

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default="/work/shared")
    a = ap.parse_args(argv)
    data = Path(a.shared) / "data"
    walk = data / "subject01_walk"
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        setup = Setup(data, tmp)
        t0, t1 = setup.t0, setup.t1
        so = osim.StaticOptimization()
        so.setName("StaticOptimization")
        so.setStartTime(t0)
        so.setEndTime(t1)
        so.setUseModelForceSet(True)
        so.setActivationExponent(2.0)
        so.setUseMusclePhysiology(True)
        so.setConvergenceCriterion(1e-4)
        so.setMaxIterations(100)
        w0 = time.perf_counter()
        setup.run("so", so)
        so_wall = time.perf_counter() - w0
        forces = tmp / "so_StaticOptimization_force.sto"
        acts = tmp / "so_StaticOptimization_activation.sto"
        jt, F = setup.knee_reaction(forces)
        jd = np.column_stack([jt, F])
        jc = ["time"] + [f"knee_r_on_tibia_r_in_tibia_r_f{k}" for k in "xyz"]
        fc, fd = read_sto(forces)
        ac, ad = read_sto(acts)

    bw = MASS_KG * G
    fx, fy, fz = (jd[:, jc.index(f"knee_r_on_tibia_r_in_tibia_r_f{k}")] for k in "xyz")
    mag = np.sqrt(fx ** 2 + fy ** 2 + fz ** 2) / bw
    res = {k: np.interp(jd[:, 0], fd[:, 0], fd[:, fc.index(f"reserve_{k}")])
           for k in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r")}
    act_sum = np.interp(jd[:, 0], ad[:, 0], ad[:, 1:][:, [i for i, c in enumerate(ac[1:]) if not c.startswith("reserve")]]
                        .sum(axis=1))
    # the right leg's muscle forces (N), for the comparison with ours
    right = [c for c in fc[1:] if c.endswith("_r") and not c.startswith("reserve")]
    mforce = {c: np.interp(jd[:, 0], fd[:, 0], fd[:, fc.index(c)]) for c in right}
    # right stance from the GRF (vertical > 20 N)
    gc, gd = read_sto(walk / "subject01_walk1_grf.mot")
    fy_r = np.interp(jd[:, 0], gd[:, 0], gd[:, gc.index("ground_force_vy")])
    stance = fy_r > 20.0
    with OUT_CSV.open("w", newline="") as f:
        f.write(f"# OpenSim {osim.__version__} StaticOptimization + JointReaction (knee_r on tibia_r in tibia_r) on "
                "subject01_walk1 (gait2354 scaled, 54 Thelen2003Muscles + reserves); written by "
                "benchmarks/opensim_static_optimization.py; BW = 72.6 kg x 9.80665\n")
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["time_s", "knee_fx_N", "knee_fy_N", "knee_fz_N", "knee_reaction_BW", "right_grf_vy_N",
                    "reserve_hip_flexion_r_Nm", "reserve_knee_angle_r_Nm", "reserve_ankle_angle_r_Nm",
                    "sum_muscle_activation", *[f"{c}_N" for c in right]])
        for i in range(len(jd)):
            w.writerow([f"{jd[i, 0]:.4f}", f"{fx[i]:.2f}", f"{fy[i]:.2f}", f"{fz[i]:.2f}", f"{mag[i]:.4f}",
                        f"{fy_r[i]:.2f}", *[f"{res[k][i]:.3f}" for k in res], f"{act_sum[i]:.4f}",
                        *[f"{mforce[c][i]:.1f}" for c in right]])
    # peaks: first and second half of the right stance
    ts = jd[stance, 0]
    m = mag[stance]
    mid = 0.5 * (ts[0] + ts[-1])
    p1, p2 = m[ts <= mid].max(), m[ts > mid].max()
    t_p1, t_p2 = ts[ts <= mid][np.argmax(m[ts <= mid])], ts[ts > mid][np.argmax(m[ts > mid])]
    swing = mag[~stance & (jd[:, 0] > ts[-1])]
    lines = ["# OpenSim static optimization on subject01: knee joint reaction (reference)", "",
             "Generated by `benchmarks/opensim_static_optimization.py` (protocol in its docstring); values in "
             "`tests/references/opensim_so_subject01.csv`.", "",
             f"- OpenSim {osim.__version__}; window {t0:.3f}-{t1:.3f} s; static optimization wall time {so_wall:.1f} s.",
             f"- Right stance (GRF vy > 20 N): {ts[0]:.3f}-{ts[-1]:.3f} s.",
             f"- Knee reaction (tibia on femur, magnitude): first stance peak **{p1:.2f} BW** at {t_p1:.3f} s, second "
             f"**{p2:.2f} BW** at {t_p2:.3f} s" + (f"; swing max {swing.max():.2f} BW." if len(swing) else "."),
             f"- Reserve torques max |·| (N·m): hip {np.abs(res['hip_flexion_r']).max():.1f}, "
             f"knee {np.abs(res['knee_angle_r']).max():.1f}, ankle {np.abs(res['ankle_angle_r']).max():.1f}."]
    OUT_MD.write_text("\n".join(lines) + "\n")
    print(OUT_MD.read_text())
    return 0


if __name__ == "__main__":
    sys.exit(main())
