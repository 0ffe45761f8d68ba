"""E4/E5 drawer rig: static equilibrium at the held load, load direction, bundle removal,
bad surgery edits, and the thesis table (anterior drawer battery) against a stored reference.

Short protocols (0.3 s settle, 0.3 s ramp, 1 s hold) keep the unit tests to a few seconds; the
regression test runs the full battery ``scenarios/drawer_anterior.yaml`` (foot hold, 8 force +
4 sectioning sub-tests, ~16 s CPU)."""

import json
import math

import numpy as np
import pytest

import regression
from knee_drake.app.scenarios import LigamentsConfig, load_scenario_text, validate_scenario
from knee_drake.data.anatomy import load_anatomy
from knee_drake.errors import KneeDrakeError
from knee_drake.experiments.drawer import experiment as drawer
from knee_drake.experiments.drawer.protocol import scenario_for, tuberosity_point_m
from knee_drake.model.ligament_edits import LigamentEdit
from knee_drake.model.ligament_resolve import resolve_ligaments
from knee_drake.systems.drawer_rig import ankle_point_m

SHORT = "settle_s: 0.3, ramp_s: 0.3, hold_s: 1.0, flexion_rate_deg_per_s: 90.0"
#: Static equilibrium at the held load: |sum of all forces on the tibia| relative to the largest
#: single group (ligaments, contact, gravity, rig, applied load). The remainder is the tibia's
#: inertia (m a) of the residual motion and the one-step lag of the discrete contact results.
EQUILIBRIUM_RTOL = 1e-3
#: Same for the moments (about the tibia origin).
EQUILIBRIUM_MOMENT_RTOL = 1e-3
REFERENCE = regression.REFERENCES / "drawer_thesis_table.json"


def _scenario(drawer_yaml: str, knee_yaml: str = ""):
    text = f"{{experiment: drawer, drawer: {{{SHORT}, {drawer_yaml}}}, output: {{plots: false}}{knee_yaml}}}"
    return validate_scenario(load_scenario_text(text))


@pytest.fixture(scope="module")
def anterior_30():
    """Intact and no-aACL knees, 100 N anterior at 30°."""
    return drawer.run(_scenario("flexion_deg: [30], conditions: [intact, no_aacl]"))


@pytest.fixture(scope="module")
def posterior_90():
    return drawer.run(_scenario("flexion_deg: [90], conditions: [intact], direction: posterior"))


def test_static_equilibrium_at_held_load(anterior_30, posterior_90):
    for result in (anterior_30, posterior_90):
        for row in result.summary["tests"]:
            eq = row["equilibrium_loaded"]
            assert set(eq["groups"]) == {"ligaments", "contact", "gravity", "rig", "applied"}
            applied = np.linalg.norm(eq["groups"]["applied"]["force_N"])
            assert applied == pytest.approx(100.0, rel=1e-9)
            assert eq["relative_force"] < EQUILIBRIUM_RTOL, eq
            assert eq["net_force_N"] < EQUILIBRIUM_RTOL * eq["largest_force_N"]
            assert eq["relative_moment"] < EQUILIBRIUM_MOMENT_RTOL, eq
            # The rig holds flexion only: a moment, never a force.
            assert np.allclose(eq["groups"]["rig"]["force_N"], 0.0)


def test_anterior_load_moves_tibia_anteriorly(anterior_30):
    for row in anterior_30.summary["tests"]:
        assert row["translation_mm"] > 0.5, row["condition"]
        assert row["translation_in_load_direction_mm"] == row["translation_mm"]


def test_posterior_load_moves_tibia_posteriorly(posterior_90):
    (row,) = posterior_90.summary["tests"]
    assert row["direction"] == "posterior"
    assert row["translation_mm"] < -0.5
    assert row["translation_in_load_direction_mm"] > 0.5
    assert row["pcl_load_share"] > 0.0


def test_acl_carries_the_anterior_load_in_the_intact_knee(anterior_30):
    intact = next(r for r in anterior_30.summary["tests"] if r["condition"] == "intact")
    assert intact["acl_load_share"] > 0.5
    assert intact["bundle_forces_N"]["pACL"] > intact["bundle_forces_unloaded_N"]["pACL"] + 50.0


def test_removing_aacl_changes_only_aacl(anterior_30):
    anatomy = load_anatomy("lenhart2015")
    intact = {b.name: b for b in resolve_ligaments(anatomy, LigamentsConfig(condition="intact")).bundles}
    cut = {b.name: b for b in resolve_ligaments(anatomy, LigamentsConfig(condition="no_aacl")).bundles}
    assert set(intact) - set(cut) == {"aACL"}
    for name, b in cut.items():
        assert b == intact[name], name  # every other bundle's parameters identical
    # In the run: the no-aACL sub-test has no aACL force (0 in the shared table), the intact one has.
    table = anterior_30.timeseries
    rows = {r["condition"]: r for r in anterior_30.summary["tests"]}
    no_aacl = table["test"] == rows["no_aacl"]["test"]
    assert np.all(table["force_aACL_N"][no_aacl] == 0.0)
    assert np.all(np.isnan(table["strain_aACL"][no_aacl]))
    assert "aACL" not in rows["no_aacl"]["bundle_forces_N"]
    assert set(rows["intact"]["bundle_forces_N"]) - set(rows["no_aacl"]["bundle_forces_N"]) == {"aACL"}
    # Same unloaded start (aACL slack up to 30°), then more translation without it or the same.
    assert rows["no_aacl"]["translation_mm"] >= rows["intact"]["translation_mm"] - 1e-6


def test_unknown_bundle_in_edit_is_named():
    with pytest.raises(KneeDrakeError) as e:
        _scenario("flexion_deg: [30]", ", knee: {ligaments: {edits: [{bundle: aACLX, stiffness_scale: 2}]}}")
    assert "aACLX" in str(e.value) and "edits[0].bundle" in str(e.value)


def test_edit_of_removed_bundle_is_named():
    with pytest.raises(KneeDrakeError) as e:
        _scenario("flexion_deg: [30]",
                  ", knee: {ligaments: {condition: no_acl, edits: [{bundle: pACL, stiffness_scale: 2}]}}")
    assert "pACL" in str(e.value) and "already removed" in str(e.value)


def test_bad_drawer_fields_are_named():
    with pytest.raises(KneeDrakeError) as e:
        _scenario("flexion_deg: [30], load_point_mm: [1, 2], conditions: [no_menisci]")
    msg = str(e.value)
    assert "drawer.load_point_mm" in msg and "drawer.conditions[0]" in msg


def test_tuberosity_point_is_anterior_and_below_the_plateau():
    p = tuberosity_point_m(load_anatomy("lenhart2015")) * 1e3
    assert 30.0 < p[0] < 40.0  # anterior tibial surface
    assert -60.0 < p[1] < -40.0  # below the plateau (cartilage top y ~ -18 mm)


def test_zero_load_runs_the_unloaded_settle_without_shares():
    """drawer.load_N: 0 is valid (the schema allows it): the run completes, the tibia stays where
    the unloaded settle put it, and no load share is reported for a load that is not there."""
    res = drawer.run(_scenario("flexion_deg: [30], conditions: [intact], load_N: 0"))
    (row,) = res.summary["tests"]
    assert row["acl_load_share"] is None and row["pcl_load_share"] is None
    assert abs(row["translation_mm"]) < 0.5


def test_edits_apply_in_drawer_runs():
    """A surgery edit reaches the bundles of every sub-test (graft twice as stiff)."""
    s = _scenario("flexion_deg: [30], conditions: [intact]",
                  ", knee: {ligaments: {edits: [{bundle: pACL, stiffness_scale: 2}]}}")
    sc, not_applied = scenario_for(s, "intact")
    assert not_applied == []
    anatomy = load_anatomy("lenhart2015")
    base = {b.name: b for b in resolve_ligaments(anatomy, LigamentsConfig()).bundles}
    edited = {b.name: b for b in resolve_ligaments(anatomy, sc.knee.ligaments).bundles}
    assert edited["pACL"].k2 == pytest.approx(2.0 * base["pACL"].k2)
    assert edited["aACL"] == base["aACL"]
    assert isinstance(sc.knee.ligaments.edits[0], LigamentEdit)


def test_a_sub_test_condition_wins_over_edits_of_the_bundles_it_removes():
    """README "Parameter studies": in a sub-test whose condition removes a bundle, that bundle's
    edits are not applied (and listed); the other edits are; fibre and group names count too."""
    s = _scenario("flexion_deg: [30], conditions: [intact], sectioning: [no_acl]",
                  ", knee: {ligaments: {edits: [{bundle: aACL, slack_length_scale: 0.95}, "
                  "{bundle: pACL, tibia_offset_mm: [5, 0, 0]}, {bundle: LCL, stiffness_scale: 2}]}}")
    sc, not_applied = scenario_for(s, "no_acl")
    assert not_applied == ["ligaments.edits[0] (bundle aACL)", "ligaments.edits[1] (bundle pACL)"]
    assert [e.bundle for e in sc.knee.ligaments.edits] == ["LCL"] and sc.knee.ligaments.condition == "no_acl"
    names = {b.name for b in resolve_ligaments(load_anatomy("lenhart2015"), sc.knee.ligaments).bundles}
    assert "aACL" not in names and "LCL" in names  # builds: no "already removed" error
    sc, not_applied = scenario_for(s, "no_aacl")  # the pACL edit stays
    assert not_applied == ["ligaments.edits[0] (bundle aACL)"]
    assert [e.bundle for e in s.knee.ligaments.edits] == ["aACL", "pACL", "LCL"]  # the input is untouched
    fibres = _scenario("flexion_deg: [30], conditions: [intact]",
                       ", knee: {ligaments: {set: lenhart_fibres, edits: [{bundle: ACLam1, stiffness_scale: 2}, "
                       "{bundle: MCLs, stiffness_scale: 2}]}}")
    sc, not_applied = scenario_for(fibres, "no_acl")
    assert not_applied == ["ligaments.edits[0] (bundle ACLam1)"] and sc.knee.ligaments.edits[0].bundle == "MCLs"


# ---------------------------------------------------------------------------
# The foot hold (drawer.restraint: foot; the thesis's "foot held by a ground-fixed link")
# ---------------------------------------------------------------------------

FOOT_SHORT = "settle_s: 0.3, ramp_s: 0.3, hold_s: 1.0, flexion_rate_deg_per_s: 90.0, foot_settle_s: 0.5"


def _foot_scenario(drawer_yaml: str):
    text = f"{{experiment: drawer, drawer: {{{FOOT_SHORT}, restraint: foot, {drawer_yaml}}}, output: {{plots: false}}}}"
    return validate_scenario(load_scenario_text(text))


@pytest.fixture(scope="module")
def foot_30():
    """Intact and no-aACL knees, 100 N anterior at 30°, the foot held (same knees as anterior_30);
    then sequential sectioning: the intact and the no-ACL knee driven to the intact translation."""
    return drawer.run(_foot_scenario("flexion_deg: [30], conditions: [intact, no_aacl], sectioning: [intact, no_acl]"))


def test_battery_holds_the_foot_and_sections():
    """The battery scenario uses the foot hold (chosen by measurement: benchmarks/drawer_battery.md)
    and the ACL sectioning; the flexion-only rig stays the config default and has its scenario."""
    from knee_drake.app.scenarios import DrawerConfig, load_scenario

    assert DrawerConfig().restraint == "flexion"
    battery = load_scenario(regression.REPO / "scenarios" / "drawer_anterior.yaml")
    assert battery.drawer.restraint == "foot" and battery.drawer.sectioning == ["no_acl"]
    assert load_scenario(regression.REPO / "scenarios" / "drawer_anterior_flexion.yaml").drawer.restraint == "flexion"


def test_bad_restraint_is_named():
    with pytest.raises(KneeDrakeError) as e:
        _scenario("flexion_deg: [30], restraint: ankle, foot_stiffness_N_per_m: 0, foot_ankle_distance_mm: 40")
    msg = str(e.value)
    assert "drawer.restraint" in msg and "drawer.foot_stiffness_N_per_m" in msg
    assert "drawer.foot_ankle_distance_mm" in msg


def test_ankle_point_is_on_the_long_axis_a_shank_below_the_knee():
    from knee_drake.build.knee import add_knee
    from knee_drake.app.scenarios import Scenario
    from pydrake.systems.framework import DiagramBuilder

    sc = Scenario()
    seen = {}
    add_knee(DiagramBuilder(), sc.knee, sc.plant_config,
             before_finalize=lambda plant, femur, tibia: seen.update(p=ankle_point_m(tibia)))
    p = seen["p"] * 1e3
    assert p[0] == pytest.approx(6.0) and p[2] == pytest.approx(0.0)  # through the tibia COM
    assert 350.0 < -p[1] < 420.0  # 399 mm: full-body model's knee->ankle / COM ratio x 173 mm


def test_foot_hold_static_equilibrium_includes_the_bushing(foot_30):
    for row in foot_30.summary["tests"]:
        assert row["restraint"] == "foot"
        for key in ("equilibrium_unloaded", "equilibrium_loaded"):
            eq = row[key]
            assert set(eq["groups"]) == {"ligaments", "contact", "gravity", "rig", "applied", "foot"}
            assert eq["relative_force"] < EQUILIBRIUM_RTOL, (key, eq)
            assert eq["relative_moment"] < EQUILIBRIUM_MOMENT_RTOL, (key, eq)
            # The flexion rig is released once the foot holds the knee; the foot carries gravity's
            # flexion moment and part of the drawer load.
            assert np.allclose(eq["groups"]["rig"]["moment_N_m"], 0.0)
            assert np.linalg.norm(eq["groups"]["foot"]["force_N"]) > 1.0
        applied = np.linalg.norm(row["equilibrium_loaded"]["groups"]["applied"]["force_N"])
        assert applied == pytest.approx(100.0, rel=1e-9)
        # The ankle stays where it was tied (1e5 N/m: < 2 mm under the 100 N drawer).
        assert row["foot_hold"]["ankle_displacement_unloaded_mm"] < 0.2
        assert row["foot_hold"]["ankle_displacement_loaded_mm"] < 2.0


def test_foot_hold_restrains_axial_rotation(foot_30, anterior_30):
    rig = {r["condition"]: r for r in anterior_30.summary["tests"]}
    for row in foot_30.summary["tests"]:
        ir_foot = abs(row["internal_rotation_change_deg"])
        ir_rig = abs(rig[row["condition"]]["internal_rotation_change_deg"])
        assert ir_rig > 5.0, row["condition"]  # the flexion-only rig lets the tibia rotate
        assert ir_foot < 1.0 and ir_foot < 0.1 * ir_rig, (row["condition"], ir_foot, ir_rig)


def test_foot_hold_anterior_load_moves_tibia_anteriorly(foot_30):
    rows = {r["condition"]: r for r in foot_30.summary["tests"]}
    for row in rows.values():
        assert row["translation_mm"] > 0.5, row["condition"]
        assert row["settled"], row["condition"]
    assert rows["no_aacl"]["translation_mm"] >= rows["intact"]["translation_mm"] - 1e-6
    assert rows["intact"]["acl_load_share"] > 0.3
    assert 0.0 < rows["intact"]["foot_load_share"] < 0.5  # most of the load is carried at the knee


def test_foot_hold_rotational_drawer_locks_the_rotated_pose():
    """The axial torque rotates the tibia first (flexion rig, foot free); the foot is then tied at
    the rotated pose, which the drawer load barely changes."""
    result = drawer.run(_foot_scenario("flexion_deg: [90], conditions: [intact], axial_torques_N_m: [5.0], "
                                       "torque_ramp_s: 0.3"))
    (row,) = result.summary["tests"]
    engaged = row["foot_hold"]["internal_rotation_at_engage_deg"]
    assert engaged > 5.0  # rotated internally by the torque before the foot was tied
    assert row["unloaded"]["internal_rotation_deg"] == pytest.approx(engaged, abs=0.5)
    assert abs(row["internal_rotation_change_deg"]) < 1.0
    assert row["equilibrium_loaded"]["relative_force"] < EQUILIBRIUM_RTOL


# ---------------------------------------------------------------------------
# Sequential sectioning (drawer.sectioning; knee_drake.experiments.drawer.sectioning)
# ---------------------------------------------------------------------------

#: The intact knee driven to its own 100 N translation must need 100 N again (the static state is
#: path independent); the tolerance covers the residual motion in the 0.1 s averaging windows.
SECTIONING_INTACT_RTOL = 0.01


def test_sectioning_protocol_reproduces_the_intact_load(foot_30):
    """Displacement control to d0 in the intact knee gives back the 100 N that produced d0, with
    the tibia in static equilibrium (servo = ligaments + contact + gravity + foot)."""
    (entry,) = foot_30.summary["sectioning"].values()
    assert entry["intact_force_at_d0_source"].startswith("measured")
    assert entry["intact_force_at_d0_over_load"] == pytest.approx(1.0, rel=SECTIONING_INTACT_RTOL)
    force_intact = next(r for r in foot_30.summary["tests"] if r["condition"] == "intact")
    for row in foot_30.summary["sectioning_tests"]:
        assert row["control"] == "displacement"
        # The integral term holds the load point at d0 (no steady-state error of the servo).
        assert row["servo_displacement_at_hold_mm"] == pytest.approx(entry["target_translation_mm"], abs=0.01)
        assert row["sectioning_zero"] == "intact"
        eq = row["equilibrium_loaded"]
        assert eq["relative_force"] < EQUILIBRIUM_RTOL and eq["relative_moment"] < EQUILIBRIUM_MOMENT_RTOL, eq
        applied = np.linalg.norm(eq["groups"]["applied"]["force_N"])
        assert applied == pytest.approx(row["restraining_force_N"], rel=1e-6)
    intact = next(r for r in foot_30.summary["sectioning_tests"] if r["condition"] == "intact")
    # The intact knee starts where the force test's did (same origin, ankle tied at the same pose).
    assert abs(intact["servo_displacement_start_mm"]) < 0.05
    # Same state as the force test: same translation of the reference point, same ACL tension.
    assert intact["translation_mm"] == pytest.approx(force_intact["translation_mm"], abs=0.05)
    assert intact["bundle_forces_N"]["pACL"] == pytest.approx(force_intact["bundle_forces_N"]["pACL"], rel=0.02)


def test_sectioning_share_is_the_force_drop(foot_30):
    (entry,) = foot_30.summary["sectioning"].values()
    f = entry["restraining_force_N"]
    assert 0.0 < f["no_acl"] < f["intact"]
    assert entry["acl_share_sectioning"] == pytest.approx(1.0 - f["no_acl"] / f["intact"], rel=1e-12)
    assert entry["butler_acl_share"] == pytest.approx(0.87)
    # The direct measure of the force test is reported beside it: ACL tension over the load.
    intact = next(r for r in foot_30.summary["tests"] if r["condition"] == "intact")
    acl = intact["bundle_forces_N"]["aACL"] + intact["bundle_forces_N"]["pACL"]
    assert entry["acl_force_over_load_intact"] == pytest.approx(acl / 100.0)


def test_displacement_servo_force_law_and_weight_support():
    """The servo is silent until engaged, then pushes kp x (target - displacement) along its axis
    (at rest, zero integral); with weight_support it carries the leg's weight as the force test's
    hand does (the rig of the sectioning sub-test must be the force test's)."""
    from knee_drake.build.knee import add_knee
    from knee_drake.app.scenarios import Scenario
    from knee_drake.systems.drawer_rig import SERVO_KP_N_PER_M, DisplacementDrawer
    from pydrake.systems.framework import DiagramBuilder

    sc = Scenario()
    builder = DiagramBuilder()
    knee = add_knee(builder, sc.knee, sc.plant_config, num_extra_force_inputs=1)
    point = np.array([0.035, -0.048, 0.0135])
    servo = builder.AddSystem(DisplacementDrawer(knee.plant, knee.tibia, point, knee.plant.time_step(),
                                                 weight_support=True))
    builder.Connect(knee.plant.get_body_poses_output_port(), servo.get_body_poses_input_port())
    builder.Connect(knee.plant.get_body_spatial_velocities_output_port(), servo.get_body_spatial_velocities_input_port())
    builder.Connect(servo.GetOutputPort("spatial_forces"), knee.spare_force_inputs[0])
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    sctx = servo.GetMyMutableContextFromRoot(ctx)
    forces = servo.GetOutputPort("spatial_forces").Eval(sctx)
    pc = knee.plant.GetMyContextFromRoot(ctx)
    weight = -knee.tibia.get_mass(pc) * np.asarray(knee.plant.gravity_field().gravity_vector())
    assert len(forces) == 2 and np.allclose(forces[1].F_Bq_W.translational(), weight)
    assert np.allclose(forces[0].F_Bq_W.translational(), 0.0)  # not engaged
    X_WT = knee.tibia.EvalPoseInWorld(pc)
    # Target 2 mm, zero 1 mm behind the point along the tibial x axis: error 2 - 1 = 1 mm.
    n = X_WT.rotation().matrix()[:, 0]
    start = servo.engage(sctx, X_WT, 2e-3, 0.0, 0.0, p0_W=X_WT.multiply(point) - 1e-3 * n)
    assert start == pytest.approx(1e-3)
    f = servo.GetOutputPort("spatial_forces").Eval(sctx)[0].F_Bq_W.translational()
    assert np.allclose(f, SERVO_KP_N_PER_M * 1e-3 * n)
    assert servo.displacement_m(sctx) == pytest.approx(1e-3)


def test_bad_sectioning_fields_are_named():
    with pytest.raises(KneeDrakeError) as e:
        _scenario("flexion_deg: [30], conditions: [no_acl], sectioning: [no_acl, no_menisci]")
    msg = str(e.value)
    assert "drawer.sectioning[1]" in msg and "needs 'intact' in drawer.conditions" in msg
    with pytest.raises(KneeDrakeError) as e:
        _scenario("flexion_deg: [30], sectioning: [no_acl], sectioning_zero: machine")
    assert "drawer.sectioning_zero" in str(e.value)
    with pytest.raises(KneeDrakeError) as e:
        _scenario("flexion_deg: [30], sectioning: [no_acl], bidirectional: true")
    assert "drawer.sectioning" in str(e.value) and "bidirectional" in str(e.value)


def _table_values(summary) -> dict:
    out = {}
    for row in summary["table"]:
        key = f"{row['condition']}_{row['flexion_deg']:g}_{row['axial_torque_N_m']:+g}"
        out[f"{key}.translation_mm"] = row["translation_mm"]
        out[f"{key}.internal_rotation_change_deg"] = row["internal_rotation_change_deg"]
        out[f"{key}.acl_load_share"] = row["acl_load_share"]
        for c, v in row["contact_N"].items():
            out[f"{key}.contact_{c}_N"] = v
        for b, v in row["bundle_forces_N"].items():
            out[f"{key}.force_{b}_N"] = v
    for a, e in (summary.get("sectioning") or {}).items():
        out[f"sectioning_{a}.target_translation_mm"] = e["target_translation_mm"]
        for c, v in e["restraining_force_N"].items():
            out[f"sectioning_{a}.restraining_force_{c}_N"] = v
        if "acl_share_sectioning" in e:
            out[f"sectioning_{a}.acl_share"] = e["acl_share_sectioning"]
    for k, v in summary["findings"].items():
        if isinstance(v, bool):
            out[f"findings.{k}"] = v
    return out


def test_thesis_table_matches_reference():
    """The anterior-drawer battery (4 angles x intact / no ACL) reproduces its stored table."""
    if not REFERENCE.exists():
        pytest.fail(f"no reference {REFERENCE.name}: run `python tests/test_drawer.py --update`")
    summary = regression.run_summary(regression.REPO / "scenarios" / "drawer_anterior.yaml", [])
    actual = _table_values(summary)
    ref = json.loads(REFERENCE.read_text())["values"]
    problems = []
    for k, v in ref.items():
        got = actual.get(k)
        if isinstance(v, bool) or got is None or isinstance(got, bool):
            if got != v:
                problems.append(f"{k}: {got!r} != reference {v!r}")
        elif not math.isclose(got, v, rel_tol=regression.RTOL, abs_tol=regression.ATOL):
            problems.append(f"{k}: {got!r} != reference {v!r}")
    assert not problems, "\n".join(problems[:40])


def _rot(axis: int, deg: float) -> np.ndarray:
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))
    i, j = [k for k in range(3) if k != axis]
    R = np.eye(3)
    R[i, i], R[i, j], R[j, i], R[j, j] = c, -s, s, c
    return R


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_a_rotation_drifting_window_is_not_settled(axis):
    """The settled flag checks rotation about every axis in both windows, not only translation:
    a tibia whose reference point stands still while it turns 1° in the window is not settled;
    the same window turning 0.2° is."""
    from knee_drake.experiments.drawer.protocol import SETTLED_DEG, is_settled, window_drift

    still = np.zeros(11)
    turning = np.array([_rot(axis, a) for a in np.linspace(0.0, 1.0, 11)])
    d_mm, d_deg = window_drift(still, turning)
    assert d_mm == 0.0 and d_deg == pytest.approx(1.0, abs=1e-9) and d_deg > SETTLED_DEG
    static = window_drift(still, np.array([_rot(axis, 0.2 * a) for a in np.linspace(0.0, 1.0, 11)]))
    assert static[1] == pytest.approx(0.2, abs=1e-9)
    assert is_settled([static, static])
    assert not is_settled([(d_mm, d_deg), static])  # drifting in the unloaded window
    assert not is_settled([static, (d_mm, d_deg)])  # drifting in the loaded window
    assert not is_settled([(0.15, 0.0), static])  # translating
    assert not is_settled([window_drift(np.zeros(0), np.zeros((0, 3, 3))), static])  # empty window


if __name__ == "__main__":  # python tests/test_drawer.py --update: rewrite the reference
    import sys

    if "--update" in sys.argv:
        summary = regression.run_summary(regression.REPO / "scenarios" / "drawer_anterior.yaml", [])
        REFERENCE.write_text(json.dumps({"scenario": "scenarios/drawer_anterior.yaml",
                                         "values": _table_values(summary)}, indent=1, sort_keys=True) + "\n")
        print(f"wrote {REFERENCE}")


@pytest.mark.parametrize("value, message", [
    ("1.5", "drawer.muscle_activation: must be within [0, 1], got 1.5"),
    ("-0.1", "drawer.muscle_activation: must be within [0, 1], got -0.1"),
])
def test_drawer_muscle_activation_schema_names_the_field(value, message):
    from knee_drake.app.scenarios import load_scenario

    s = load_scenario(regression.REPO / "scenarios" / "drawer_jam_preset.yaml", [f"drawer.muscle_activation={value}"])
    assert s.drawer.muscle_activation == float(value)
    with pytest.raises(KneeDrakeError, match=message.replace("[", r"\[").replace("]", r"\]")):
        validate_scenario(s)
    # the shipped scenario: JAM's 2 % on the whole authors' knee, Lenhart's PT from the preset
    s = validate_scenario(load_scenario(regression.REPO / "scenarios" / "drawer_jam_preset.yaml"))
    assert s.drawer.muscle_activation == 0.02 and s.knee.menisci and s.knee.patella and s.knee.pt_slack_scale == 1.0
