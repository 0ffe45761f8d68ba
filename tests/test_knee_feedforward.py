"""gait.muscle_requirement: tracking_stage (knee_drake.gait.knee_feedforward; docs/gait.md "Round 4")."""

from __future__ import annotations

import numpy as np

from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
from knee_drake.gait import knee_feedforward
from knee_drake.gait.muscle_walk import recorded_knee_moment


def test_servo_stage_is_the_hinge_knee_tracking_stage_of_the_same_reference():
    sc = load_and_validate(SCENARIOS_DIR / "gait_muscles.yaml", ["gait.muscle_requirement=tracking_stage"])
    s = knee_feedforward.servo_stage_scenario(sc)
    assert (s.gait.right_knee, s.gait.knee_drive, s.gait.mode) == ("revolute", "servo", "tracking")
    assert s.plant_config.time_step == 1e-3 and sc.plant_config.time_step == 5e-4
    # the reference motion's settings are the walk's own
    for f in ("start_s", "duration_s", "continuation", "toes", "double_support", "com_height", "foot_pitch",
              "com_forward", "heel_off", "stance_deflection", "swing_clearance"):
        assert getattr(s.gait, f) == getattr(sc.gait, f), f


def test_tracking_stage_knee_moment_has_the_recorded_sign_in_loading_response():
    """Sign and size: in the loading response (0.70-0.85 s of the trial) subject01's knee moment
    is extensor (JCS flexion sense negative, ~-40 N·m); the hinge-knee servo's torque on this
    body must be too, and of the same order (not a sign or unit slip: kN·m or rad/deg)."""
    sc = load_and_validate(SCENARIOS_DIR / "gait_muscles.yaml",
                           ["gait.muscle_requirement=tracking_stage", "gait.duration_s=0.46"])
    t_sim = np.arange(0.30, 0.45, 0.01)  # 0.70-0.85 s of the trial
    knee_feedforward._CACHE.clear()
    ff = knee_feedforward.tracking_stage_knee_moment(sc, t_sim)
    from knee_drake.build.fullbody import add_full_body
    from pydrake.systems.framework import DiagramBuilder

    fb = add_full_body(DiagramBuilder(), sc.plant_config)
    rec = recorded_knee_moment(sc.gait, t_sim, fb)
    assert np.mean(rec) < -20.0
    assert np.mean(ff) < -10.0, ff
    assert 0.3 < np.mean(ff) / np.mean(rec) < 3.0, (ff, rec)
