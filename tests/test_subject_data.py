"""The anatomy's subject as a reference (knee_drake.data.subject_data, tools/derive_dynamic_mri.py):
the derivation recovers known poses, the comparison is exact on known cases, the committed file
says where it came from."""

import sys

import numpy as np
import pytest

from knee_drake.data import subject_data
from knee_drake.data.anatomy import load_anatomy
from knee_drake.model.kinematics import R_from_jcs
from knee_drake.paths import REPO_ROOT
from knee_drake.model.patellofemoral import load_patellofemoral

sys.path.insert(0, str(REPO_ROOT / "tools"))
import derive_dynamic_mri  # noqa: E402


def _rot_x(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _write_sto(path, bodies: dict):
    """An OpenSim body-transformations .sto of {body: [4x4 ground poses]}."""
    names = ["time"] + [f"{b}_T{r}{c}" for b in bodies for r in range(1, 5) for c in range(1, 5)]
    n = len(next(iter(bodies.values())))
    lines = [f"nColumns={len(names)}", f"nRows={n}", "DataType=double", "version=3", "endheader",
             "\t".join(names)]
    for i in range(n):
        values = np.concatenate([bodies[b][i].ravel() for b in bodies])
        lines.append("\t".join([str(i + 1)] + [repr(float(x)) for x in values]))
    path.write_text("\n".join(lines) + "\n")


def _pose(R, p):
    X = np.eye(4)
    X[:3, :3], X[:3, 3] = R, p
    return X


def test_derivation_recovers_known_knee_poses(tmp_path):
    """Femur anywhere in the lab, tibia and patella at known angles and offsets: the tool returns
    those angles, the reference point's displacement computed by hand and the patella's offset
    from its MRI placement; a condition with an impossible patella tilt is written as nan."""
    anatomy = load_anatomy("lenhart2015")
    ref = anatomy.reference_point_m
    placement = load_patellofemoral(anatomy.folder).placement_m
    pat_angles = np.radians([[8.0, 1.0, -2.0], [27.0, 3.0, -4.0], [45.0, -1.0, 2.5]])
    pat_offsets = np.array([[0.001, -0.004, 0.0], [-0.002, -0.015, 0.001], [-0.006, -0.025, 0.002]])
    angles = np.radians([[10.0, 1.5, -3.0], [35.0, -2.0, 6.0], [60.0, 0.5, 12.0]])
    offsets = np.array([[0.001, -0.002, 0.0005], [-0.004, -0.003, -0.001], [-0.01, 0.002, 0.003]])
    F0 = np.eye(4)
    F0[:3, :3] = _rot_x(0.7) @ R_from_jcs(0.2, 0.1, -0.3)  # an arbitrary lab orientation
    F0[:3, 3] = [0.3, 0.9, -0.2]
    femurs, tibias, patellae, expected_ref = [], [], [], []
    for a, p, pa, pp in zip(angles, offsets, pat_angles, pat_offsets):
        X = _pose(R_from_jcs(*a), p)
        femurs.append(F0)
        tibias.append(F0 @ X)
        patellae.append(F0 @ _pose(R_from_jcs(*pa), placement + pp))
        d = p + X[:3, :3] @ ref - ref
        expected_ref.append(1e3 * d * np.array([1, 1, -1]))
    for cond in derive_dynamic_mri.CONDITIONS:
        pats = patellae
        if cond == "elastic":  # one tracking failure: the whole condition's patella is unusable
            pats = patellae[:2] + [F0 @ _pose(R_from_jcs(0.5, 0.0, np.radians(120.0)), placement)]
        _write_sto(tmp_path / f"{cond}_body_transformations.sto",
                   {"femur_distal_r": femurs, "tibia_proximal_r": tibias, "patella_r": pats})
    out = tmp_path / "mri.csv"
    assert derive_dynamic_mri.main([str(tmp_path), "--out", str(out)]) == 0
    data = subject_data.load_dynamic_mri(out)
    assert set(data) == set(derive_dynamic_mri.CONDITIONS)
    got = data["passive"]
    np.testing.assert_allclose(got["flexion_deg"], np.degrees(angles[:, 0]), atol=2e-3)
    np.testing.assert_allclose(got["adduction_deg"], np.degrees(angles[:, 1]), atol=2e-3)
    np.testing.assert_allclose(got["internal_rotation_deg"], np.degrees(angles[:, 2]), atol=2e-3)
    expected_ref = np.array(expected_ref)
    for i, col in enumerate(("ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm")):
        np.testing.assert_allclose(got[col], expected_ref[:, i], atol=2e-3)
    for i, col in enumerate(("patellar_flexion_deg", "patellar_rotation_deg", "patellar_tilt_deg")):
        np.testing.assert_allclose(got[col], np.degrees(pat_angles[:, i]), atol=2e-3)
    for i, col in enumerate(("patella_anterior_mm", "patella_proximal_mm", "patella_lateral_mm")):
        np.testing.assert_allclose(got[col], 1e3 * pat_offsets[:, i], atol=2e-3)
    assert np.all(np.isnan(data["elastic"]["patellar_tilt_deg"]))
    assert np.all(np.isfinite(data["elastic"]["internal_rotation_deg"]))


def test_derivation_names_a_missing_input(tmp_path):
    with pytest.raises(SystemExit, match="passive_body_transformations.sto: not found"):
        derive_dynamic_mri.main([str(tmp_path)])


def test_committed_file_has_provenance_and_three_conditions():
    path = subject_data.MRI_CSV
    header = [ln for ln in path.read_text().splitlines() if ln.startswith("#")]
    text = " ".join(header)
    for needle in ("Lenhart", "Apache-2.0", "tools/derive_dynamic_mri.py", "Grood & Suntay"):
        assert needle in text, needle
    data = subject_data.load_dynamic_mri(path)
    assert set(data) == {"passive", "elastic", "inertia"}
    for cond, cols in data.items():
        assert len(cols["flexion_deg"]) == 60, cond
        assert np.all(np.diff(cols["flexion_deg"]) >= 0)  # sorted by flexion
        assert 40.0 < cols["flexion_deg"].max() < 60.0 and cols["flexion_deg"].min() < 12.0
    assert subject_data.mri_file_for(load_anatomy("lenhart2015").folder) == path


def _grid_from_subject(cols, shift=None):
    """A model 'grid' that is the subject's passive frames themselves (optionally shifted)."""
    f, idx = np.unique(cols["flexion_deg"], return_index=True)
    grid = {"flexion_deg": f}
    for q in subject_data.QUANTITIES:
        grid[q] = cols[q][idx] + (shift or {}).get(q, 0.0)
    return grid, len(f) == len(cols["flexion_deg"])


def test_comparison_is_zero_on_the_subject_and_exact_for_an_offset():
    cols = subject_data.load_dynamic_mri()["passive"]
    grid, all_unique = _grid_from_subject(cols)
    assert all_unique
    res = subject_data.compare_with_dynamic_mri(grid, conditions=("passive",))["conditions"]["passive"]
    assert res["n_frames"] == 60
    for q in subject_data.QUANTITIES:
        assert res[q]["rms_difference"] == pytest.approx(0.0, abs=1e-9), q
    grid, _ = _grid_from_subject(cols, {"internal_rotation_deg": 2.0, "ref_medial_mm": -1.5})
    res = subject_data.compare_with_dynamic_mri(grid, conditions=("passive",))["conditions"]["passive"]
    assert res["internal_rotation_deg"]["rms_difference"] == pytest.approx(2.0)
    assert res["internal_rotation_deg"]["mean_difference"] == pytest.approx(2.0)
    assert res["ref_medial_mm"]["mean_difference"] == pytest.approx(-1.5)
    assert res["adduction_deg"]["rms_difference"] == pytest.approx(0.0, abs=1e-9)


def test_frames_outside_the_model_range_are_left_out():
    grid = {"flexion_deg": np.array([0.0, 20.0]), **{q: np.zeros(2) for q in subject_data.QUANTITIES}}
    res = subject_data.compare_with_dynamic_mri(grid, conditions=("passive",))["conditions"]["passive"]
    assert res["flexion_range_deg"][1] <= 20.0
    assert 0 < res["n_frames"] < 60
    grid["flexion_deg"] = np.array([70.0, 90.0])
    assert subject_data.compare_with_dynamic_mri(grid, conditions=("passive",))["conditions"]["passive"] is None


def test_unknown_condition_is_named():
    grid = {"flexion_deg": np.array([0.0, 90.0]), **{q: np.zeros(2) for q in subject_data.QUANTITIES}}
    with pytest.raises(Exception, match="no condition 'walking'"):
        subject_data.compare_with_dynamic_mri(grid, conditions=("walking",))


def test_subjects_patella_moves_anteriorly_and_proximally_as_the_knee_extends():
    """The fact behind the extension exercise's 'posterior' finding: in femur axes the subject's
    patella moves posteriorly and distally with flexion (passive and active trials), i.e.
    anteriorly and proximally as the knee extends; the thesis reports 'posterior'."""
    data = subject_data.load_dynamic_mri()
    for cond in ("passive", "inertia"):
        d = data[cond]
        assert np.polyfit(d["flexion_deg"], d["patella_anterior_mm"], 1)[0] < -0.1, cond
        assert np.polyfit(d["flexion_deg"], d["patella_proximal_mm"], 1)[0] < -0.3, cond
        ratio = np.polyfit(d["flexion_deg"], d["patellar_flexion_deg"], 1)[0]
        assert 0.5 < ratio < 1.0, cond  # the patella's flexion lags the knee's
