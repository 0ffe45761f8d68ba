"""quasi_static passive flexion ends at its target: when the PD drive lags its reference (a
resisting moment, e.g. the preset's quadriceps at 90°: 0.6°), the reference runs on past the target
until the measured flexion reaches it (knee_drake.experiments.passive_flexion.run_on_to_target)."""

import math

import numpy as np
import pytest

from knee_drake.app.scenarios import load_scenario
from knee_drake.experiments import passive_flexion as pf

SCENARIO = "scenarios/passive_flexion_quasistatic.yaml"


def test_schedule_runs_on_past_the_target_only_after_the_hold():
    cfg = load_scenario(SCENARIO).passive_flexion
    schedule, total = pf.schedule_for(cfg)
    target, rate = math.radians(cfg.target_flexion_deg), math.radians(cfg.sweep_rate_deg_per_s)
    # unchanged up to the end of the scheduled hold
    assert schedule(total) == pytest.approx(target, abs=1e-12)
    assert schedule(total - 0.1) == pytest.approx(target, abs=1e-12)
    assert schedule(cfg.settle_time_s + 0.5 * target / rate) == pytest.approx(0.5 * target, rel=1e-12)
    # then on at the sweep rate, clamped END_OVERRUN_DEG past the target
    assert schedule(total + 0.1) == pytest.approx(target + 0.1 * rate, rel=1e-12)
    assert schedule(total + 100.0) == pytest.approx(target + math.radians(pf.END_OVERRUN_DEG), rel=1e-12)


def test_a_lagging_drive_runs_on_until_the_measured_flexion_reaches_the_target():
    # A large joint damping (300 N·m·s/rad: time constant 300 / kp = 0.15 s) makes the drive lag
    # its reference by ~6° along the 40°/s ramp and still > 0.5° after the 0.25 s hold, as the
    # preset's quadriceps make it lag 0.6° at 90°.
    s = load_scenario(SCENARIO, ["passive_flexion.target_flexion_deg=10", "passive_flexion.sweep_rate_deg_per_s=40",
                                 "passive_flexion.settle_time_s=0.1", "knee.joint_angular_damping_N_m_s=300",
                                 "output.plots=false"])
    res = pf.run(s)
    run_on = res.summary["run_on_to_target"]
    assert run_on["reached_target"]
    assert run_on["drive_lag_at_scheduled_end_deg"] > pf.TARGET_TOLERANCE_DEG
    assert 0.0 < run_on["run_on_s"] <= pf.END_OVERRUN_DEG / 40.0 + 1e-9
    t = np.asarray(res.timeseries["time_s"])
    flex = np.asarray(res.timeseries["flexion_deg"])
    _, total = pf.schedule_for(s.passive_flexion)
    at_end = np.argmin(np.abs(t - (total - s.passive_flexion.settle_time_s)))
    assert flex[at_end] == pytest.approx(run_on["flexion_at_scheduled_end_deg"], abs=1e-6)
    # the time series ends at its first sample at the target, past the scheduled end
    assert flex[-1] >= 10.0 and np.all(flex[:-1] < 10.0) and t[-1] > t[at_end]
    assert res.summary["reached_flexion_deg"] == pytest.approx(flex[-1]) and res.summary["settled"]
