"""The gait-cycle timing measure (knee_drake.gait.analysis.gait_cycle_timing): an analytic walk
with known events, a bounce that must not count, and a series without a second strike."""

from __future__ import annotations

import numpy as np
import pytest

from knee_drake.gait.analysis import gait_cycle_timing

DT = 1e-3


def _walk(period_s=1.2, stance=0.6, offset_s=0.2, n=3000, bounce=None):
    """Boxcar vertical forces (800 N loaded, 0 unloaded) on an integer sample grid: right loaded
    from offset + k·period for stance·period, left the same half a period later."""
    i = np.arange(n)
    P, S, O = round(period_s / DT), round(stance * period_s / DT), round(offset_s / DT)
    right = ((i - O) % P) < S
    left = ((i - O - P // 2) % P) < S
    if bounce is not None:  # (start, end) in samples: the landing foot leaves the ground briefly
        right[bounce[0]:bounce[1]] = False
    return i * DT, 800.0 * right, 800.0 * left


def test_analytic_walk():
    t, fr, fl = _walk()
    r = gait_cycle_timing(t, fr, fl)
    # right strikes at 0.2, 1.4, 2.6 s; right toe-off 0.92; left toe-off 0.32, left strike 0.8
    assert r["right_heel_strikes_s"] == pytest.approx([0.2, 1.4, 2.6])
    assert r["duration_s"] == pytest.approx(1.2)
    ph = r["phases_s"]
    assert ph["right_stance"] == pytest.approx(0.72)
    assert ph["right_swing"] == pytest.approx(0.48)
    assert ph["initial_double_support"] == pytest.approx(0.12)
    assert ph["left_swing"] == pytest.approx(0.48)
    assert ph["terminal_double_support"] == pytest.approx(0.12)
    # the phases add up: stance + swing = cycle; IDS + left swing + TDS = stance
    assert ph["right_stance"] + ph["right_swing"] == pytest.approx(r["duration_s"])
    assert ph["initial_double_support"] + ph["left_swing"] + ph["terminal_double_support"] == pytest.approx(
        ph["right_stance"])


def test_longer_cycle_is_measured():
    t, fr, fl = _walk(period_s=1.4)
    assert gait_cycle_timing(t, fr, fl)["duration_s"] == pytest.approx(1.4)


def test_bounce_is_not_a_new_cycle():
    # the right foot leaves the ground for 20 ms 50 ms after its strike (0.25-0.27 s)
    t, fr, fl = _walk(bounce=(250, 270))
    r = gait_cycle_timing(t, fr, fl)
    assert r["right_heel_strikes_s"] == pytest.approx([0.2, 1.4, 2.6])
    assert r["phases_s"]["right_stance"] == pytest.approx(0.72)


def test_incomplete_cycle():
    t, fr, fl = _walk(n=1300)  # ends before the second right strike (1.4 s)
    r = gait_cycle_timing(t, fr, fl)
    assert r["duration_s"] is None
    assert r["phases_s"]["right_swing"] is None
    assert r["phases_s"]["right_stance"] == pytest.approx(0.72)
    assert gait_cycle_timing(t, 0 * fr, fl)["phases_s"] is None


@pytest.mark.slow
def test_cycle_time_of_the_real_walk():
    """The measure on the real walk (issue 17 item 4): gait_acl's reference (floor rules, measured
    centre of mass, subject01's foot pitch with the CoP-defined heel-off) driving the body with
    gait2354's revolute right knee, forward stage, 0.4-2.25 s. subject01: right heel strike 0.618 s,
    right toe-off 1.410 s, next strike 1.853 s (1.235 s). Measured Dec 2026: 1.29 s with
    ``heel_off: cop``, 1.38 s with the marker pitch (docs/gait.md, "Cycle time"). Band: 5 %."""
    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
    from knee_drake.gait.tracking import run_forward

    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["gait.right_knee=revolute", "gait.conditions=[intact]",
                                                             "output.plots=false"])
    ts = run_forward(sc).timeseries
    r = gait_cycle_timing(ts["trial_time_s"], ts["grf_right_z_N"], ts["grf_left_z_N"])
    ev = r["events_s"]
    assert abs(ev["right_heel_strike"] - 0.618) < 0.04, ev
    assert abs(ev["right_toe_off"] - 1.410) < 0.03, ev
    assert 0.95 * 1.235 <= r["duration_s"] <= 1.05 * 1.235, r
