"""E6 with the detailed right knee (knee_drake.gait.detailed_knee, knee_drake.gait.conditions).

Checks: the attachment inside the body (frames, flexion axis and sign, no double-counted mass,
femur-tibia contact not filtered); the knee muscles (geometry on the right sides, tension only,
no force on the passive path at zero tone); standing holds with the detailed knee; the forward
simulation with the knee muscles walks one full gait cycle (right heel strike to right heel
strike) without falling for intact / no_aacl / no_acl, keeping |adduction| < 9° in stance; without
the muscles the passive knee does not (the documented finding). The recorded IK ends at 1.6 s,
before the next right heel strike (1.853 s): the scenario continues it periodically
(knee_drake.model.gait_continuation, tests/test_gait_continuation.py)."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate


def _body(overrides=()):
    from knee_drake.build.fullbody import add_full_body
    from knee_drake.build.knee import knee_plant_config

    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", list(overrides))
    b = DiagramBuilder()
    fb = add_full_body(b, knee_plant_config(sc.plant_config, sc.knee.articular), right_knee=sc.knee,
                       num_extra_force_inputs=3)
    return sc, fb


def test_detailed_knee_attachment_frames_mass_contact():
    from pydrake.multibody.tree import JacobianWrtVariable

    from knee_drake.model.kinematics import IDX_FLEXION

    sc, fb = _body()
    plant = fb.plant
    ctx = plant.CreateDefaultContext()
    fb.init_context(ctx)
    femur_r = plant.GetBodyByName("femur_r", fb.model)
    # Lenhart femur_distal_r is femur_r translated (lenhart2015.osim weld, orientation 0 0 0):
    # no rotation between the body's femur and the knee's femur, right side (z lateral in both).
    R = femur_r.EvalPoseInWorld(ctx).rotation().inverse() @ fb.knee.femur.EvalPoseInWorld(ctx).rotation()
    np.testing.assert_allclose(R.matrix(), np.eye(3), atol=1e-12)
    # The knee's flexion velocity turns the tibia about the femoral medial axis (-z, right knee).
    J = plant.CalcJacobianSpatialVelocity(ctx, JacobianWrtVariable.kV, fb.knee.tibia.body_frame(), [0, 0, 0],
                                          fb.knee.femur.body_frame(), fb.knee.femur.body_frame())
    np.testing.assert_allclose(J[:3, fb.knee.v_start + IDX_FLEXION], [0, 0, -1], atol=1e-12)
    # knee_angle_r (OpenSim, negative in flexion) = -JCS flexion; flexion moves the foot posterior.
    fb.set_coordinates(ctx, {"knee_angle_r": np.radians(-30.0)})
    assert fb.knee.jcs(ctx)[0] == pytest.approx(np.radians(30.0))
    X = fb.knee.femur.EvalPoseInWorld(ctx).inverse() @ fb.knee.tibia.EvalPoseInWorld(ctx)
    assert X.multiply([0, -0.3, 0])[0] < -0.1
    # No double counting: the knee's links are massless, the body's shank keeps its mass; 80 kg.
    assert fb.knee.femur.get_mass(ctx) < 1e-5 and fb.knee.tibia.get_mass(ctx) < 1e-5
    assert fb.mass_kg(ctx) == pytest.approx(80.0, abs=1e-3)
    # Femur-tibia contact is not filtered (the body's segment filter must not remove it).
    insp = fb.scene_graph.model_inspector()
    for g_f in plant.GetCollisionGeometriesForBody(fb.knee.femur):
        for g_t in plant.GetCollisionGeometriesForBody(fb.knee.tibia):
            assert not insp.CollisionFiltered(g_f, g_t)
    # No joint limits on the JCS coordinates that could clash with the IK knee angle.
    assert np.all(np.isinf(fb.knee.joint.position_upper_limits()))


def test_knee_muscle_geometry_sides():
    from knee_drake.gait.detailed_knee import knee_muscle_geometry

    _, fb = _body()
    g = knee_muscle_geometry(fb)
    z_T = dict(zip(g["names"], g["p_T"][:, 2]))
    x_T = dict(zip(g["names"], g["p_T"][:, 0]))
    y_F = dict(zip(g["names"], g["p_F"][:, 1]))
    # Right knee, z lateral: biceps and TFL insert laterally, medial hamstrings, gracilis,
    # sartorius medially; the patellar tendon anterior, the hamstrings posterior.
    for n in ("biceps_femoris_lh", "biceps_femoris_sh", "tensor_fasciae_latae"):
        assert z_T[n] > 0.02
    for n in ("medial_hamstrings", "gracilis", "sartorius"):
        assert z_T[n] < -0.02
    assert x_T["quadriceps"] > 0.02 and x_T["biceps_femoris_lh"] < -0.01
    # Thigh-side points above the knee, shank-side points below it.
    assert min(y_F.values()) > -0.05 and np.all(g["p_T"][:, 1] < -0.02)
    assert np.all(g["fmax"] > 0) and np.all(g["lopt"] > 0)


def test_standing_holds_with_detailed_knee():
    from knee_drake.gait.experiment import run

    sc = load_and_validate(SCENARIOS_DIR / "standing.yaml",
                           ["gait.right_knee=detailed", "gait.knee_muscle_tone_swing=0.05", "output.plots=false"])
    s = run(sc).summary
    assert s["holds"], s
    assert s["pelvis_height_max_deviation_mm"] < 5.0
    assert max(abs(x) for x in s["knee_adduction_range_deg"]) < 2.0
    # Both legs carry about half the weight; both condyles loaded.
    assert s["grf_right_end_N"] == pytest.approx(s["body_weight_N"] / 2, rel=0.1)
    assert s["contact_end_N"]["medial"] > 50 and s["contact_end_N"]["lateral"] > 50


def _check_walk(r, cond):
    assert r["completed"], r.get("failure")
    # Walked: the right foot struck and carried the body through the stance to toe-off, the
    # pelvis did not tip over, and the swing foot landed next.
    ev = r["simulated_events"]
    assert ev["right_heel_strikes_s"] and ev["right_toe_offs_s"], ev
    hs = ev["right_heel_strikes_s"][0]
    to = [x for x in ev["right_toe_offs_s"] if x > hs][0]
    assert to == pytest.approx(r["recorded_events"]["cycle"]["toe_off_s"], abs=0.06)
    # heel strike near the recorded one (0.618 s; 0.19 s late before the floor corrections of the
    # reference) with double support: the left foot leaves the ground after the right strike
    assert r["heel_strike_delay_s"] < 0.08, r["heel_strike_delay_s"]
    assert any(hs < x < hs + 0.3 for x in ev["left_toe_offs_s"]), ev
    assert any(t > 1.25 for t in ev["left_heel_strikes_s"]), ev
    assert r["max_pelvis_tilt_error_deg"] < 10.0
    # Secondary motion within physiological bounds in stance.
    assert max(abs(x) for x in r["knee"]["stance_adduction_range_deg"]) < 9.0, (cond, r["knee"])


def test_forward_walk_detailed_knee_all_conditions():
    """One full gait cycle (0.4-2.25 s: the recorded IK continued periodically past 1.6 s) for
    intact / no_aacl / no_acl, tracking + forward stage each: ~25 s on an idle 2-CPU machine
    (under 60 s, so not marked slow). Acceptance (a): a simulated right heel strike followed by the
    next one, without falling."""
    from knee_drake.gait.experiment import run

    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["output.plots=false"])
    s = run(sc).summary
    for cond in ("intact", "no_aacl", "no_acl"):
        _check_walk(s["runs"][cond], cond)
        fc = s["runs"][cond]["full_cycle"]
        assert fc["walked"], (cond, fc)
        # the simulated cycle lasts 1.39-1.40 s against the recorded 1.235 s (the second strike is
        # late: the body rolls over the stance foot's lateral edge, see docs/gait.md)
        assert abs(fc["duration_s"] - fc["recorded_duration_s"]) < 0.2, (cond, fc)
    # Removing the whole ACL lets the tibia sit more anterior in terminal swing.
    ts = {c: s["runs"][c]["knee"]["terminal_swing"] for c in ("intact", "no_acl")}
    assert ts["no_acl"]["ant_translation_mm"] > ts["intact"]["ant_translation_mm"] + 3.0


def test_passive_knee_without_muscles_collapses_in_stance():
    """The diagnosed finding: without the muscles crossing the knee the stance adduction moment
    opens the lateral compartment (adduction > 9°) or the model fails before toe-off."""
    from knee_drake.gait.experiment import run

    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml",
                           ["gait.conditions=[intact]", "gait.knee_muscle_tone_stance=0",
                            "gait.knee_muscle_tone_swing=0", "gait.mode=tracking", "output.plots=false"])
    r = run(sc).summary["runs"]["intact"]
    if r["completed"]:
        knee = r["knee"]
        assert (max(abs(x) for x in knee["stance_adduction_range_deg"]) > 9.0
                or r["max_pelvis_tilt_error_deg"] > 10.0), knee


def test_gait_conditions_validation():
    from knee_drake.errors import KneeDrakeError

    with pytest.raises(KneeDrakeError, match="gait.conditions"):
        load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["gait.conditions=[intact, torn]"])
    with pytest.raises(KneeDrakeError, match="knee_muscle_tone_stance"):
        load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["gait.knee_muscle_tone_stance=2"])


@pytest.mark.parametrize("force_N", [0.0, 150.0])
def test_cocontraction_system_only_when_it_pulls(force_N):
    """gait.knee_cocontraction_N = 0 adds no KneeCocontraction (it applied exactly zero forces at a
    Python callback per step); > 0 adds it on the second spare input, and the instrument's inputs
    follow the ones the knee uses either way."""
    from knee_drake.gait.detailed_knee import DetailedKnee, tracking_force_inputs

    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", [f"gait.knee_cocontraction_N={force_N}"])
    knee = DetailedKnee(sc, 1.0)
    instrument = type("Instrument", (), {"num_force_inputs": 1})()
    b = DiagramBuilder()
    fb = knee.add_body(b, instrument)
    assert tracking_force_inputs(sc) == (2 if force_N > 0 else 1)
    assert len(fb.knee.spare_force_inputs) == tracking_force_inputs(sc) + 1
    assert knee.spare_force_inputs(fb) == fb.knee.spare_force_inputs[tracking_force_inputs(sc):]
    t = np.array([0.0, 1.0])
    knee.connect_forces(b, fb, _Marker(b), (t, np.zeros((2, len(fb.coordinates))), fb.coordinates, None))
    names = [s.get_name() for s in b.GetSystems()]
    assert ("knee_cocontraction" in names) == (force_N > 0)


def _Marker(builder):
    """A stand-in pelvis marker: a spatial-force list source (the diagram is not built)."""
    from pydrake.multibody.plant import ExternallyAppliedSpatialForce
    from pydrake.systems.primitives import ConstantValueSource
    from pydrake.common.value import AbstractValue

    return builder.AddSystem(ConstantValueSource(AbstractValue.Make([ExternallyAppliedSpatialForce()])))
