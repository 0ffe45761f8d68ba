"""Lenhart 2015 right-leg muscle paths vs OpenSim 4.6 (committed reference; live when OpenSim is
available), the leg's kinematic evaluator, and the cylinder wrap's rules."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
from opensim_python import osim_python

from knee_drake.errors import KneeDrakeError
from knee_drake.model.lenhart_leg import LenhartLeg
from knee_drake.model.muscle_paths import MA_COORDS, MusclePathSet, cylinder_wrap, read_reference
from knee_drake.model.wrap_cylinder import Cylinder

REPO = Path(__file__).resolve().parents[1]
REF = REPO / "tests" / "references" / "muscle_paths_opensim.csv"
BODIES = REPO / "tests" / "references" / "muscle_paths_opensim_bodies.csv"
BENCH = REPO / "benchmarks" / "muscle_paths_opensim.py"
# a subset of the grid for CI: corners and middle of the knee/hip/ankle grid, the 6 poses with every
# knee and patella coordinate moved, and the patella-tracking poses (quadriceps wrapping)
SUBSET = [0, 4, 30, 104, 179, 209, 211, 212, 214, 215, 222, 224]


@pytest.fixture(scope="module")
def paths():
    return MusclePathSet()


@pytest.fixture(scope="module")
def reference():
    return read_reference(REF)


def test_leg_evaluator_matches_opensim_body_poses():
    poses, _ = read_reference(REF)
    leg = LenhartLeg()
    with BODIES.open() as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    assert len(rows) >= 50
    for r in rows:
        X = leg.poses(poses[int(r["pose"])])[r["body"]]
        R = np.array([float(r[f"R{i}{j}"]) for i in range(3) for j in range(3)]).reshape(3, 3)
        p = np.array([float(r[k]) for k in ("px_m", "py_m", "pz_m")])
        np.testing.assert_allclose(X[:3, :3], R, atol=1e-9, err_msg=f"pose {r['pose']} {r['body']}")
        np.testing.assert_allclose(X[:3, 3], p, atol=1e-9, err_msg=f"pose {r['pose']} {r['body']}")


def _check(paths, poses, ref, ids):
    for i in ids:
        L = paths.lengths(poses[i])
        R = paths.moment_arms(poses[i], MA_COORDS)
        for k, n in enumerate(paths.names):
            v = ref[(i, n)]
            assert abs(L[k] - v[0]) < 1e-3, f"pose {i} {n}: length {L[k]:.5f} m vs OpenSim {v[0]:.5f} m"
            for j, c in enumerate(MA_COORDS):
                tol = max(2e-3, 0.05 * abs(v[1 + j]))
                assert abs(R[k, j] - v[1 + j]) < tol, \
                    f"pose {i} {n}: moment arm about {c} {R[k, j] * 1000:.2f} mm vs OpenSim {v[1 + j] * 1000:.2f} mm"


def test_lengths_and_moment_arms_match_committed_opensim_table(paths, reference):
    poses, ref = reference
    assert len(poses) == 225 and len(paths.names) == 44
    _check(paths, poses, ref, SUBSET)


def test_reference_exercises_wraps_and_moment_arms(paths, reference):
    """The compared set is not trivial: the knee flexors have knee moment arms beyond 2 cm, the
    quadriceps wrap over the femoral cylinders in the patella-tracking poses, gastrocnemius over its
    ellipsoid."""
    poses, ref = reference
    bflh = max(abs(ref[(i, "bflh_r")][2]) for i in range(len(poses)))
    assert bflh > 0.02
    straight = paths.path_length(paths.paths[paths.names.index("vaslat_r")], paths.leg.poses(poses[224]))
    pts = [paths.leg.poses(poses[224])[b][:3, :3] @ q + paths.leg.poses(poses[224])[b][:3, 3]
           for b, q in paths.paths[paths.names.index("vaslat_r")].points]
    polyline = sum(np.linalg.norm(pts[i + 1] - pts[i]) for i in range(len(pts) - 1))
    assert straight > polyline + 1e-3  # wrapped at 120°: longer than the polyline
    assert abs(ref[(224, "vaslat_r")][0] - straight) < 1e-3


def test_lengthening_speed_is_minus_moment_arm_times_rate(paths):
    q = {"knee_flex_r": np.radians(40), "hip_flex_r": np.radians(20), "ankle_flex_r": np.radians(5)}
    qd = {"knee_flex_r": 2.0, "hip_flex_r": -1.0, "ankle_flex_r": 0.5}
    v = paths.lengthening_speeds(q, qd)
    R = paths.moment_arms(q, list(qd))
    np.testing.assert_allclose(v, -(R @ np.array(list(qd.values()))), atol=2e-5)
    # the biceps long head shortens when the knee flexes faster than the hip extends it here
    assert v[paths.names.index("bflh_r")] < 0.0


def test_moment_arm_signs_physiological(paths):
    """Knee flexion (knee_flex_r > 0 flexes): hamstrings and gastrocnemius have positive moment arms
    (r = -dL/dq); plantarflexion is ankle_flex_r < 0, so the soleus has a negative one; the
    iliacus flexes the hip."""
    q = {"knee_flex_r": np.radians(30), "hip_flex_r": np.radians(10)}
    R = paths.moment_arms(q, MA_COORDS)
    ix = paths.names.index
    assert R[ix("semiten_r"), 1] > 0.01 and R[ix("gasmed_r"), 1] > 0.005
    assert R[ix("soleus_r"), 2] < -0.02 and R[ix("tibant_r"), 2] > 0.01
    assert R[ix("iliacus_r"), 0] > 0.01 and R[ix("glmax2_r"), 0] < -0.01


def test_unknown_coordinate_is_a_user_error(paths):
    with pytest.raises(KneeDrakeError, match="knee_flexion"):
        paths.lengths({"knee_flexion": 0.3})


# --- cylinder wrap rules --------------------------------------------------------------------------

CYL = Cylinder.from_opensim("c", "b", (0, 0, 0), (0, 0, 0), 0.02, 0.2)


def test_cylinder_wrap_symmetric_closed_form():
    d, r = 0.05, 0.02
    P, Q = np.array([-d, 0.03, 0.0]), np.array([d, 0.03, 0.0])
    assert cylinder_wrap(CYL, P, Q)[0] == "none"  # misses (passes at y = 0.03 > r)
    P, Q = np.array([-d, 0.01, 0.0]), np.array([d, 0.01, 0.0])
    status, L = cylinder_wrap(CYL, P, Q)[:2]
    # shorter side: over +y. Tangent length and arc between the tangent points, in closed form
    rp = np.hypot(d, 0.01)
    t = np.sqrt(rp * rp - r * r)
    ang_p = np.arctan2(0.01, -d) - np.arccos(r / rp)  # tangent point angle, clockwise side from P
    ang_q = np.arctan2(0.01, d) + np.arccos(r / rp)
    arc = r * (ang_p - ang_q)
    assert status == "mandatory"
    assert L == pytest.approx(2 * t + arc, rel=1e-12)
    # the tangent points: on the surface, and the straight parts tangent there (normal ⟂ tangent line)
    _, _, t1, t2 = cylinder_wrap(CYL, P, Q)
    for tp, end in ((t1, P), (t2, Q)):
        assert np.hypot(tp[0], tp[1]) == pytest.approx(r, rel=1e-12)
        assert abs(np.dot(tp[:2], (end - tp)[:2])) < 1e-12
    assert t1[1] > 0 and t2[1] > 0
    # axial offset: the helix unrolls to a straight line
    P3, Q3 = P + [0, 0, -0.03], Q + [0, 0, 0.03]
    assert cylinder_wrap(CYL, P3, Q3)[1] == pytest.approx(np.hypot(2 * t + arc, 0.06), rel=1e-12)


def test_cylinder_wrap_quadrant_constraint_forces_the_allowed_side():
    P, Q = np.array([-0.05, -0.01, 0.0]), np.array([0.05, -0.01, 0.0])
    free = cylinder_wrap(CYL, P, Q)[1]
    # constrained to +y: the path must go over +y although -y is shorter (neither end on the allowed
    # side: OpenSim's "wrapped", not "mandatory")
    st, L = cylinder_wrap(CYL, P, Q, (1, 1.0))[:2]
    assert st == "wrapped" and L > free + 1e-4
    # an end on the allowed side and the segment crossing: mandatory
    assert cylinder_wrap(CYL, P, Q + [0, 0.02, 0], (1, 1.0))[0] == "mandatory"
    # the same segment mirrored to +y, constrained to -y, is the mirror image
    assert cylinder_wrap(CYL, P * [1, -1, 1], Q * [1, -1, 1], (1, -1.0))[1] == pytest.approx(L, rel=1e-12)
    # both points on the forbidden side and the line missing the cylinder: OpenSim still wraps
    P2, Q2 = np.array([-0.05, -0.03, 0.0]), np.array([0.05, -0.03, 0.0])
    st2, L2 = cylinder_wrap(CYL, P2, Q2, (1, 1.0))[:2]
    assert st2 == "wrapped" and L2 > 0.1
    # one point on the allowed side, the line missing: no wrap
    P3, Q3 = np.array([-0.05, 0.03, 0.0]), np.array([0.05, 0.04, 0.0])
    assert cylinder_wrap(CYL, P3, Q3, (1, 1.0))[0] == "none"
    # tangent points beyond the cylinder's ends: no wrap
    P4, Q4 = np.array([-0.05, 0.01, 0.15]), np.array([0.05, 0.01, 0.15])
    assert cylinder_wrap(CYL, P4, Q4)[0] == "none"


# --- live OpenSim -----------------------------------------------------------------------------------


@pytest.mark.skipif(osim_python() is None, reason="opensim not importable here and no KNEE_DRAKE_OSIM_PYTHON "
                    "(or /work/osim_venv) with it: compared against the committed table only")
@pytest.mark.skipif(not Path("/work/shared/data/lenhart2015/lenhart2015.osim").is_file(),
                    reason="lenhart2015.osim not present (shared data set)")
def test_live_opensim(paths, reference):
    poses, _ = reference
    ids = [5, 107, 213, 223]
    with tempfile.TemporaryDirectory() as tmp:
        job, out = Path(tmp) / "job.json", Path(tmp) / "out.json"
        job.write_text(json.dumps({"osim": "/work/shared/data/lenhart2015/lenhart2015.osim",
                                   "poses": [poses[i] for i in ids], "bodies": ["tibia_r"]}))
        subprocess.run([osim_python(), str(BENCH), "--osim-child", str(job), "--child-out", str(out)], check=True,
                       cwd=tmp, capture_output=True)
        res = json.loads(out.read_text())
    live = {(ids[r["pose"]], r["muscle"]): (r["length_m"], *[r[f"ma_{c}_m"] for c in MA_COORDS]) for r in res["rows"]}
    _check(paths, poses, live, ids)


# --- mapping onto our full body ----------------------------------------------------------------------


def test_mapping_puts_joint_centres_on_ours_and_keeps_the_knee():
    from knee_drake.model.muscle_mapping import lenhart_landmarks, map_point, mapped_leg_data, our_landmarks

    lm_L, lm_O = lenhart_landmarks(), our_landmarks()
    np.testing.assert_allclose(map_point("pelvis", lm_L["hip_in_pelvis"], lm_L, lm_O)[1], lm_O["hip_in_pelvis"],
                               atol=1e-12)
    np.testing.assert_allclose(map_point("femur_r", lm_L["knee_in_femur"], lm_L, lm_O)[1], lm_O["knee_in_femur"],
                               atol=1e-12)
    np.testing.assert_allclose(map_point("femur_r", [0.01, 0.0, 0.02], lm_L, lm_O)[1], [0.01, 0.0, 0.02])
    np.testing.assert_allclose(map_point("tibia_r", lm_L["ankle_in_tibia"], lm_L, lm_O)[1], lm_O["ankle_in_tibia"],
                               atol=1e-12)
    md = mapped_leg_data()
    leg = LenhartLeg(md)
    X = leg.poses()
    # our hip-to-knee-frame and knee-to-ankle distances
    assert np.linalg.norm(X["femur_distal_r"][:3, 3] - X["femur_r"][:3, 3]) == pytest.approx(
        np.linalg.norm(lm_O["knee_in_femur"]), rel=1e-12)
    assert np.linalg.norm(X["talus_r"][:3, 3] - X["tibia_proximal_r"][:3, 3]) == pytest.approx(0.46124341, abs=1e-6)
    # the knee is Lenhart's: knee-crossing muscles keep their knee moment arms (within 2 mm or 5 %)
    mapped = MusclePathSet(md, leg)
    own = MusclePathSet()
    for k in (10.0, 45.0, 80.0):
        q = {"knee_flex_r": np.radians(k), "hip_flex_r": np.radians(20.0)}
        ra, rb = own.moment_arms(q, ["knee_flex_r"])[:, 0], mapped.moment_arms(q, ["knee_flex_r"])[:, 0]
        for n in ("bflh_r", "bfsh_r", "semimem_r", "semiten_r", "gasmed_r", "gaslat_r", "grac_r", "sart_r"):
            i = own.names.index(n)
            assert abs(rb[i] - ra[i]) < max(2e-3, 0.05 * abs(ra[i])), (n, k, ra[i], rb[i])


def test_body_forces_do_the_virtual_work_of_the_moment_arm(paths, reference):
    """Σ F_b · ∂p_b/∂q = T · r (r = -dL/dq) for the forces at the path's points held fixed in their
    bodies: straight (bflh), ellipsoid-wrapped (gasmed, glmax2) and cylinder-wrapped (vaslat, with the
    patella turned so it wraps) paths."""
    poses, _ = reference
    T = 100.0
    coords = ["hip_flex_r", "knee_flex_r", "ankle_flex_r", "pf_flex_r"]
    for pose, names in ((poses[40], ("bflh_r", "gasmed_r", "glmax2_r")), (poses[224], ("vaslat_r", "recfem_r"))):
        q0 = paths.leg.full_coordinates(pose)
        X0 = paths.leg.poses(q0)
        r = paths.moment_arms(q0, coords)
        for n in names:
            i = paths.names.index(n)
            _, poly = paths.path_geometry(paths.paths[i], X0)
            forces = paths.body_forces(poly, T)
            for j, c in enumerate(coords):
                h = 1e-6
                qp, qm = dict(q0), dict(q0)
                qp[c] += h
                qm[c] -= h
                Xp, Xm = paths.leg.poses(qp), paths.leg.poses(qm)
                Q = 0.0
                for b, p, f in forces:
                    loc = np.linalg.solve(X0[b], np.append(p, 1.0))
                    dp = ((Xp[b] @ loc)[:3] - (Xm[b] @ loc)[:3]) / (2 * h)
                    Q += f @ dp
                assert Q == pytest.approx(T * r[i, j], abs=1e-4 * T), (n, c, Q, T * r[i, j])  # 0.1 mm


# --- measured knee path (coupled coordinates) ----------------------------------------------------------


def test_measured_knee_path_reproduces_the_mri_poses():
    """Every passive dynamic-MRI frame, converted to knee_r / pf_r coordinates and evaluated by the
    leg, gives back the measured JCS angles, reference-point displacement and patella pose."""
    import yaml

    from knee_drake.model.kinematics import jcs_angles
    from knee_drake.model.knee_path import measured_coordinates
    from knee_drake.paths import SDF_ROOT
    from knee_drake.data.subject_data import load_dynamic_mri

    d = load_dynamic_mri()["passive"]
    th, cols = measured_coordinates("passive")
    p_ref = np.array(yaml.safe_load((SDF_ROOT / "lenhart2015" / "contact.yaml").read_text())["reference_point_mm"])
    leg = LenhartLeg()
    for i in range(0, len(th), 7):
        X = leg.poses({"knee_flex_r": th[i], **{k: v[i] for k, v in cols.items()}})
        X_FT = np.linalg.inv(X["femur_distal_r"]) @ X["tibia_proximal_r"]
        np.testing.assert_allclose(np.degrees(jcs_angles(X_FT[:3, :3])),
                                   [d["flexion_deg"][i], d["adduction_deg"][i], d["internal_rotation_deg"][i]],
                                   atol=1e-9)
        disp = X_FT[:3, :3] @ (p_ref / 1000) + X_FT[:3, 3] - p_ref / 1000
        np.testing.assert_allclose(disp * 1000, [d["ref_anterior_mm"][i], d["ref_proximal_mm"][i],
                                                 -d["ref_medial_mm"][i]], atol=1e-9)
        X_FP = np.linalg.inv(X["femur_distal_r"]) @ X["patella_r"]
        np.testing.assert_allclose(np.degrees(jcs_angles(X_FP[:3, :3])),
                                   [d["patellar_flexion_deg"][i], d["patellar_rotation_deg"][i],
                                    d["patellar_tilt_deg"][i]], atol=1e-9)


def test_quadriceps_extend_the_knee_along_the_measured_path(paths):
    """Held coordinates give the quadriceps no knee moment arm (their patella hangs on the femur);
    along the measured path they extend the knee with an arm of 3-6 cm at 20-30° (the range where
    the fit's degree changes it by < 6 mm, docs/muscles.md), the hamstrings flex it."""
    from knee_drake.model.knee_path import coupled_moment_arms, mri_knee_path

    kp = mri_knee_path()
    for k in (20.0, 25.0, 30.0):
        r = coupled_moment_arms(paths, kp, np.radians(k), {"hip_flex_r": np.radians(20.0)})
        held = paths.moment_arms({"knee_flex_r": np.radians(k), **{c: v for c, v in kp.coordinates(np.radians(k)).items()
                                                                    if c != "knee_flex_r"}}, ["knee_flex_r"])[:, 0]
        for n in ("vaslat_r", "vasmed_r", "vasint_r", "recfem_r"):
            i = paths.names.index(n)
            assert abs(held[i]) < 1e-9
            assert -0.06 < r[i] < -0.03, (n, k, r[i])
        for n in ("bflh_r", "semiten_r", "semimem_r"):
            assert r[paths.names.index(n)] > 0.02


def test_compiled_kernel_matches_the_python_paths(paths, reference):
    """model.muscle_kernel (numba) gives the Python module's lengths (1e-9 m) on the reference poses,
    and its body forces do the same virtual work (-T dL/dq = T r)."""
    from knee_drake.model.muscle_kernel import CompiledPaths

    poses, _ = reference
    cp = CompiledPaths(paths)
    for i in SUBSET:
        X = paths.leg.poses(poses[i])
        R, p = cp.poses_arrays(X)
        np.testing.assert_allclose(cp.lengths(R, p), paths.lengths(poses[i]), atol=1e-9, err_msg=f"pose {i}")
    q0 = paths.leg.full_coordinates(poses[224])
    X0 = paths.leg.poses(q0)
    R, p = cp.poses_arrays(X0)
    cp.lengths(R, p)
    T = np.linspace(10.0, 100.0, len(paths.names))
    _, F = cp.speeds_and_forces(p, np.zeros_like(p), np.zeros_like(p), T)
    r = paths.moment_arms(q0, ["hip_flex_r", "knee_flex_r", "pf_flex_r"])
    for j, c in enumerate(["hip_flex_r", "knee_flex_r", "pf_flex_r"]):
        h = 1e-6
        qp, qm = dict(q0), dict(q0)
        qp[c] += h
        qm[c] -= h
        Xp, Xm = paths.leg.poses(qp), paths.leg.poses(qm)
        Q = 0.0
        for k, b in enumerate(cp.body_names):  # F: moment about the body origin, force
            dp = (Xp[b][:3, 3] - Xm[b][:3, 3]) / (2 * h)
            dR = (Xp[b][:3, :3] - Xm[b][:3, :3]) / (2 * h) @ X0[b][:3, :3].T
            w = np.array([dR[2, 1], dR[0, 2], dR[1, 0]])
            Q += F[k, 3:] @ dp + F[k, :3] @ w
        assert Q == pytest.approx(float(T @ r[:, j]), abs=1e-3 + 1e-4 * float(np.abs(T) @ np.abs(r[:, j]))), c


@pytest.mark.skipif(not Path("/work/shared/data/lenhart2015/lenhart2015.osim").is_file(),
                    reason="lenhart2015.osim not present (shared data set): the committed YAML is used as is")
def test_committed_muscle_data_is_the_derivation_tools_output(tmp_path):
    out = tmp_path / "right_leg_muscles.yaml"
    subprocess.run([sys.executable, str(REPO / "tools" / "derive_lenhart_muscles.py"), "--shared", "/work/shared",
                    "--out", str(out)], check=True, capture_output=True)
    assert out.read_text() == (REPO / "sdf" / "lenhart2015" / "right_leg_muscles.yaml").read_text()
