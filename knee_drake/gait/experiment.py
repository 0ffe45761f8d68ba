"""E6 standing and walking on the full-body model (thesis §3.4, §4.4): the experiment registered
as ``gait`` (``experiment: gait``; the ``gait`` section of the scenario). ``gait.mode``: standing,
tracking (the joints follow subject01's recorded walk) or forward (driven by the tracking stage's
efforts); ``gait.right_knee``: revolute or detailed (the ``knee`` section's model). Package map and
findings: docs/gait.md."""

from __future__ import annotations

from knee_drake.errors import KneeDrakeError
from knee_drake.experiments.result import ExperimentResult
from knee_drake.gait.conditions import run_conditions
from knee_drake.gait.detailed_knee import DetailedKnee
from knee_drake.gait.standing import run_standing, run_standing_detailed
from knee_drake.gait.tracking import run_forward, run_tracking


def run(scenario, progress=None) -> ExperimentResult:
    """Run the scenario's gait experiment (``progress(fraction, message)`` now and then)."""
    cfg = scenario.gait
    detailed = cfg.right_knee == "detailed"
    if cfg.mode == "standing":
        return run_standing_detailed(scenario, progress) if detailed else run_standing(scenario, progress)
    if detailed and (cfg.conditions or cfg.knee_muscle_tone_stance > 0 or cfg.knee_muscle_tone_swing > 0
                     or cfg.knee_drive == "muscles"):
        return run_conditions(scenario, progress)
    knee = DetailedKnee if detailed else None
    if cfg.mode == "tracking":
        return run_tracking(scenario, progress, knee=knee)
    if cfg.mode == "forward":
        return run_forward(scenario, progress, knee=knee)
    raise KneeDrakeError(f"gait.mode: must be standing, tracking or forward, got {cfg.mode!r}")
