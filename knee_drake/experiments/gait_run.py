"""The gait experiment's entry (registry name ``gait``): the rigid-knee runs of
:mod:`knee_drake.experiments.gait` or, with the detailed knee under conditions or muscle tone,
:mod:`knee_drake.experiments.gait_knee` (which builds on gait.py; this module sits above both so
that neither imports the other both ways)."""

from __future__ import annotations

from knee_drake.errors import KneeDrakeError
from knee_drake.experiments import gait, gait_knee
from knee_drake.experiments.result import ExperimentResult


def run(scenario, progress=None) -> ExperimentResult:
    """Run the gait scenario ``scenario`` (its ``gait`` section picks the mode and the knee)."""
    cfg = scenario.gait
    if cfg.mode == "standing" and cfg.right_knee == "detailed":
        return gait_knee.run_standing(scenario, progress)
    if cfg.mode == "standing":
        return gait.run_standing(scenario, progress)
    if cfg.right_knee == "detailed" and (cfg.conditions or cfg.knee_muscle_tone_stance > 0
                                         or cfg.knee_muscle_tone_swing > 0):
        return gait_knee.run(scenario, progress)
    if cfg.mode == "tracking":
        return gait.run_tracking(scenario, progress)
    if cfg.mode == "forward":
        return gait.run_forward(scenario, progress)
    raise KneeDrakeError(f"gait.mode: must be standing, tracking or forward, got {cfg.mode!r}")
