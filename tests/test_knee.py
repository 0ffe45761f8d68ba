"""The spherical reference knee (M1) and passive flexion (E1/E2): frames, signs, equilibrium,
and the acceptance bounds of the reference-knee issue."""

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app import cli
from knee_drake.experiments import passive_flexion
from knee_drake.experiments.passive_flexion import schedule_for
from knee_drake.build.equilibrium import tibia_force_balance, tibia_wrenches
from knee_drake.model.kinematics import R_from_jcs
from knee_drake.build.knee import add_knee
from knee_drake.model.ligament_edits import LigamentEdit
from knee_drake.app.scenarios import Scenario
from knee_drake.build.simulation import build_knee_sim, simulate
from knee_drake.data.targets import TARGETS

E1_KEYS = [k for k in TARGETS if k.startswith("e1_")]


@pytest.fixture(scope="module")
def knee_and_context():
    builder = DiagramBuilder()
    s = Scenario()
    knee = add_knee(builder, s.knee, s.plant_config)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    return knee, knee.plant.GetMyMutableContextFromRoot(context)


@pytest.fixture(scope="module")
def gravity_run():
    s = Scenario(name="test")
    s.output.plots = False
    return passive_flexion.run(s)


def test_gravity_points_posterior_in_femur_frame(knee_and_context):
    knee, pc = knee_and_context
    R_WF = knee.femur.EvalPoseInWorld(pc).rotation().matrix()
    g_F = R_WF.T @ knee.plant.gravity_field().gravity_vector()
    assert g_F[0] == pytest.approx(-9.81, abs=1e-9)  # along femur -x (posterior): supine
    assert abs(g_F[1]) < 1e-12 and abs(g_F[2]) < 1e-12


@pytest.mark.parametrize("angles_deg", [(30, 0, 0), (0, 5, 0), (0, 0, 10), (60, -4, 15), (90, 3, -8)])
def test_joint_coordinates_are_grood_suntay_angles(knee_and_context, angles_deg):
    knee, pc = knee_and_context
    flex, add, internal = np.radians(angles_deg)
    knee.set_jcs(pc, flex, add, internal, translation_m=(0.001, -0.002, 0.003))
    assert np.degrees(knee.jcs(pc)) == pytest.approx(angles_deg, abs=1e-9)
    X = knee.X_FT(pc)
    assert X.rotation().matrix() == pytest.approx(R_from_jcs(flex, add, internal), abs=1e-12)
    assert X.translation() == pytest.approx([0.001, -0.002, 0.003], abs=1e-12)
    knee.set_jcs(pc)


def test_flexion_moves_distal_tibia_posterior_and_varus_medial(knee_and_context):
    knee, pc = knee_and_context
    ankle_T = np.array([0.0, -0.35, 0.0])
    knee.set_jcs(pc, flexion=np.radians(30))
    assert knee.X_FT(pc).multiply(ankle_T)[0] < -0.1  # posterior (-x)
    knee.set_jcs(pc, adduction=np.radians(5))
    assert knee.X_FT(pc).multiply(ankle_T)[2] < -0.02  # medial (-z): varus
    knee.set_jcs(pc, internal=np.radians(20))
    assert knee.X_FT(pc).multiply([0.05, 0.0, 0.0])[2] < -0.01  # anterior tibia turns medially
    knee.set_jcs(pc)


def _settled_sim(scenario):
    schedule, _ = schedule_for(scenario.passive_flexion)
    sim = build_knee_sim(scenario, schedule=schedule)
    context = sim.diagram.CreateDefaultContext()
    simulate(sim, context, scenario.passive_flexion.settle_time_s, scenario.simulator_config)
    return sim, context


def test_zero_degree_pose_is_a_static_equilibrium():
    """Ligament + contact + gravity + the rig's holding torque on the tibia sum to zero."""
    sim, context = _settled_sim(Scenario())
    w = tibia_wrenches(sim, context)
    weight = 4.0 * 9.81
    assert np.linalg.norm(w["gravity"][0]) == pytest.approx(weight)
    f = sum(v[0] for v in w.values())
    m = sum(v[1] for v in w.values())
    assert np.linalg.norm(f) < 0.01 * weight  # < 0.4 N of imbalance
    assert np.linalg.norm(m) < 0.01 * np.linalg.norm(w["gravity"][1])
    # The contact pushes the tibia away from the femur (distally): femur +y is world -x.
    assert w["contact"][0][0] > 0.0
    # Without the rig's torque the balance fails: the hold is really needed (gravity flexes).
    assert np.linalg.norm(m - w["rig"][1]) > 0.5 * np.linalg.norm(w["gravity"][1])
    balance = tibia_force_balance(sim, context)
    assert balance["relative_force"] < 1e-3 and balance["relative_moment"] < 1e-2


def test_gravity_fall_meets_the_acceptance_bounds(gravity_run):
    s = gravity_run.summary
    assert s["reached_flexion_deg"] > 80.0 and not s["locked_before_80deg"]
    assert s["settled"]
    assert -9.0 <= s["adduction_deg"]["min"] and s["adduction_deg"]["max"] <= 9.0
    assert 25.0 <= s["reference_point_at_90_mm"]["posterior"] <= 45.0
    assert s["contact_N"]["medial_at_0"] > s["contact_N"]["lateral_at_0"]
    assert s["contact_N"]["total_falls_with_flexion"]
    assert s["max_strain_overall"] < 0.20
    assert s["equilibrium_0deg"]["relative_force"] < 1e-3


def test_summary_carries_every_e1_target(gravity_run):
    rows = {c["key"]: c for c in gravity_run.summary["comparisons"]}
    for key in E1_KEYS:
        assert key in rows, key
        row = rows[key]
        assert {"value", "thesis", "band", "inside", "quantity", "unit"} <= set(row)
        if row["band"] is not None and row["value"] is not None:
            lo, hi = row["band"]
            assert row["inside"] == (lo <= row["value"] <= hi)


def test_isometry_classification_is_reported_for_all_bundles(gravity_run):
    s = gravity_run.summary
    assert set(s["isometry"]) == set(s["knee"]["bundles"]) and len(s["isometry"]) == 12
    for name, row in s["isometry"].items():
        inside = row["min_relative_length"] >= 0.95 and row["max_relative_length"] <= 1.05
        assert row["isometric"] == inside, name


def test_removing_the_acl_removes_exactly_its_bundles():
    s = Scenario()
    s.knee.ligaments.condition = "no_acl"
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    assert "aACL" not in knee.ligaments.bundle_names and "pACL" not in knee.ligaments.bundle_names
    intact = add_knee(DiagramBuilder(), Scenario().knee, s.plant_config)
    kept = {b.name: b for b in intact.bundles if b.name not in ("aACL", "pACL")}
    assert {b.name: b for b in knee.bundles} == kept


def test_time_series_has_units_in_column_names(gravity_run):
    for name in gravity_run.timeseries:
        assert name.startswith("strain_") or name.endswith(("_s", "_deg", "_mm", "_N", "_N_m")), name


@pytest.mark.parametrize("override, needle", [
    ("knee.ligaments.edits=[{bundle: ACLx, remove: true}]", "ACLx"),
    ("knee.ligaments.edits=[{bundle: aACL, stiffness_scale: -2}]", "stiffness_scale"),
    ("knee.anatomy=nosuchknee", "nosuchknee"),
    ("knee.articular=cubes", "cubes"),
])
def test_cli_reports_bad_knee_input_without_traceback(tmp_path, capsys, override, needle):
    code = cli.main(["run", "scenarios/passive_flexion.yaml", "--set", override, "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2
    assert needle in err and "Traceback" not in err
    assert not (tmp_path / "run" / "summary.json").exists()


def test_same_scenario_gives_identical_numbers():
    s = Scenario()
    s.output.plots = False
    s.passive_flexion.duration_s = 0.5
    a = passive_flexion.run(s).timeseries
    b = passive_flexion.run(s).timeseries
    for k in a:
        assert np.array_equal(a[k], b[k], equal_nan=True), k


def test_ligament_edit_changes_the_result():
    s = Scenario()
    s.output.plots = False
    s.passive_flexion.duration_s = 0.5
    base = passive_flexion.run(s).summary
    s.knee.ligaments.edits = [LigamentEdit(bundle="aMCL", slack_length_scale=0.97)]
    edited = passive_flexion.run(s).summary
    assert edited["max_strain"]["aMCL"] > base["max_strain"]["aMCL"]


def test_passive_flexion_follows_the_anatomys_own_subject(gravity_run):
    """Validation against the one knee the anatomy comes from: the Lenhart 2015 subject's
    dynamic-MRI passive flexion (~9-46°, knee_drake.data.subject_data). The spherical knee stays
    within 3° RMS in rotation and 3.5 mm RMS per reference-point axis; a sign error in the
    axial rotation or in any reference-point axis breaks it (measured: 3.7° / 22.6, 4.5,
    4.3 mm). Adduction is near 0 in both, so its sign is checked elsewhere (varus test above)."""
    passive = gravity_run.summary["subject_dynamic_mri"]["conditions"]["passive"]
    assert passive["n_frames"] >= 50
    assert passive["internal_rotation_deg"]["rms_difference"] < 3.0
    assert passive["adduction_deg"]["rms_difference"] < 3.0
    for axis in ("ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm"):
        assert passive[axis]["rms_difference"] < 3.5, axis
