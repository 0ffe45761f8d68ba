"""The muscle-driven walk's knee feed-forward from a tracking stage of this body
(``gait.muscle_requirement: tracking_stage``; issue 17 item 4, docs/gait.md "Round 4").

LifeMOD's two stages (thesis §3.4): a stiff-servo tracking stage of the reference motion records
the joint torques this body needs, and the driven stage replays them. The muscle walk already
does this for the right hip, ankle, subtalar and mtp (the muscles take their servos' torques
over); its knee instead got subject01's recorded inverse-dynamics moment, which is not this
body's (its ground reaction, centre of pressure and segments differ), so the soft knee PD
(350 N·m/rad) had to make up the difference and the stance knee sagged 2–7° into flexion
(measured). Here the knee's feed-forward is the knee servo torque of a tracking stage of the same
reference on this body with gait2354's hinge right knee, the knee the IK was solved with (the
detailed knee's own tracking stage without the knee muscles' tone rolls and falls at 2.085 s,
measured). The muscles, not a servo, still drive the muscle walk's knee.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np

#: Low-pass cutoff (Hz) of OpenSim's inverse dynamics for subject01 (its ID setup's 6 Hz), used for
#: the stage torque here and for the model requirement's reference (muscle_walk).
ID_CUTOFF_HZ = 6.0
#: Tracking-stage knee torques by scenario (the conditions of one run share the reference).
_CACHE: dict = {}


def servo_stage_scenario(scenario):
    """The tracking stage whose knee servo torque is the feed-forward: the same reference motion,
    gait2354's revolute right knee with its servo, the default 1 ms step (the muscle walk's
    0.5 ms is for its patella)."""
    from knee_drake.config.plant import default_plant_config

    pc = copy.deepcopy(scenario.plant_config)
    pc.time_step = default_plant_config().time_step
    gait = dataclasses.replace(scenario.gait, right_knee="revolute", knee_drive="servo", mode="tracking",
                               muscle_requirement="recorded", knee_muscle_tone_stance=0.0, knee_muscle_tone_swing=0.0)
    return dataclasses.replace(scenario, plant_config=pc, gait=gait)


def tracking_stage_knee_moment(scenario, t_sim) -> np.ndarray:
    """The revolute knee's servo torque (N·m, flexion sense = −knee_angle_r, + flexes) in the
    tracking stage of :func:`servo_stage_scenario`, low-passed at 6 Hz (zero phase), at simulation
    times ``t_sim`` (s from gait.start_s; linear between its output samples)."""
    from knee_drake.gait.tracking import run_tracking

    sc = servo_stage_scenario(scenario)
    key = repr(sc.gait) + repr(sc.plant_config)  # the ligament condition does not enter the hinge knee
    hit = _CACHE.get(key)
    if hit is None:
        T = run_tracking(sc).timeseries
        t = np.asarray(T["time_s"], float)
        tau = -np.asarray(T["knee_angle_r_torque_N_m"], float)
        # The stiff servo's torque carries the stance foot's contact chatter (+-50-70 N·m within
        # 20-40 ms in terminal stance, measured), which muscles behind a 10-30 ms activation lag
        # cannot follow: low-passed zero-phase like the model requirement's reference (6 Hz,
        # OpenSim's inverse-dynamics filter for subject01).
        from scipy.signal import butter, filtfilt

        b, a = butter(3, ID_CUTOFF_HZ * 2.0 * (t[1] - t[0]))
        hit = (t, filtfilt(b, a, tau, padtype="odd", padlen=min(50, len(t) - 1)))
        _CACHE.clear()
        _CACHE[key] = hit
    return np.interp(np.asarray(t_sim, float), *hit)
