"""Periodic continuation of the recorded IK (knee_drake.model.gait_continuation): the recorded part is
unchanged, the continued part replays the recorded cycle, the seams are smooth, bad settings
raise errors naming the field."""

from __future__ import annotations

import numpy as np
import pytest

from knee_drake.build.fullbody import WALK_DIR
from knee_drake.data.gait_data import read_mot
from knee_drake.errors import KneeDrakeError
from knee_drake.model.gait_continuation import continue_periodically

PERIOD = 1.235  # subject01_walk1: right heel strikes at 0.618 s and 1.853 s (measured GRF)


def _ik():
    return read_mot(WALK_DIR / "subject01_walk1_ik.mot")


def test_recorded_part_unchanged_and_replay_periodic():
    ik = _ik()
    ext, pc = continue_periodically(ik, PERIOD, 3.2, blend_s=0.05)
    n = len(ik.time)
    keep = ik.time <= pc.t_a + 1e-12
    np.testing.assert_allclose(ext.data[:n][keep], ik.data[keep], atol=1e-9)
    # after the bridge the recorded motion one (or two) periods earlier
    t = ext.time
    for k in range(1, 3):
        m = (t >= pc.t_b + (k - 1) * PERIOD) & (t <= pc.t_a + k * PERIOD) & (t - k * PERIOD >= ik.time[0])
        assert m.sum() > 10
        ref = np.column_stack([np.interp(t[m] - k * PERIOD, ik.time, ik.data[:, j]) for j in range(1, ik.data.shape[1])])
        # the replay uses the cubic spline of the recording; linear interpolation differs a little
        assert np.max(np.abs(ext.data[m, 1:] - ref)) < 1.0  # deg (or m for translations)
    assert t[-1] >= 3.2 - 1.0 / 60.0


def test_seams_smooth():
    """No frame-to-frame step in the continued motion larger than the largest in the recording
    (+25 %; measured: pelvis tilt 0.50 vs 0.45°, the rest within 2 %): the bridge joins value, rate
    and acceleration, a plain cut at the seam would step by degrees."""
    ik = _ik()
    ext, _ = continue_periodically(ik, PERIOD, 3.0)
    step_rec = np.max(np.abs(np.diff(ik.data[:, 1:], axis=0)), axis=0)
    step_ext = np.max(np.abs(np.diff(ext.data[:, 1:], axis=0)), axis=0)
    assert np.all(step_ext <= 1.25 * step_rec + 1e-6), (step_rec, step_ext)
    # second differences (accelerations) stay within the recording's range too
    a_rec = np.max(np.abs(np.diff(ik.data[:, 1:], 2, axis=0)), axis=0)
    a_ext = np.max(np.abs(np.diff(ext.data[:, 1:], 2, axis=0)), axis=0)
    assert np.all(a_ext <= 1.5 * a_rec + 1e-6)


def test_source_time_maps_into_the_recording():
    ik = _ik()
    _, pc = continue_periodically(ik, PERIOD, 3.0)
    t = np.linspace(0.4, 4.0, 500)
    s = pc.source_time(t)
    assert np.all(s >= ik.time[0] - 1e-9) and np.all(s < pc.t_b + 1e-9)
    np.testing.assert_allclose(s[t <= pc.t_a], t[t <= pc.t_a])
    # one period later: the same source time
    np.testing.assert_allclose(pc.source_time(t + PERIOD)[t > pc.t_a], s[t > pc.t_a], atol=1e-9)


def test_bad_settings_raise():
    ik = _ik()
    with pytest.raises(KneeDrakeError, match="continuation_blend_s"):
        continue_periodically(ik, PERIOD, 3.0, blend_s=0.7)
    with pytest.raises(KneeDrakeError, match="period"):
        continue_periodically(ik, 0.5, 3.0)  # the recording already holds more than a period
    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate

    with pytest.raises(KneeDrakeError, match="gait.continuation"):
        load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["gait.continuation=mirror"])
    with pytest.raises(KneeDrakeError, match="gait.double_support"):
        load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["gait.double_support=glue"])
    with pytest.raises(KneeDrakeError, match="outside the recorded"):
        from knee_drake.gait.reference import plant_config_for, reference_motion
        from pydrake.systems.framework import DiagramBuilder
        from knee_drake.build.fullbody import add_full_body

        sc = load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", ["gait.duration_s=1.8"])
        reference_motion(add_full_body(DiagramBuilder(), plant_config_for(sc)), sc.gait)
