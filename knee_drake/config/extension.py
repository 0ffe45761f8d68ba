"""The ``extension`` section (experiment E3: knee extension exercise of the patello-tibio-femoral
knee; :mod:`knee_drake.experiments.extension`) with its schema validation."""

import dataclasses as dc

from knee_drake.config.schema import Problems


@dc.dataclass
class ExtensionConfig:
    """E3: knee extension exercise of the patello-tibio-femoral knee (needs knee.patella: true)."""

    # Exercise time after the release (s); the quadriceps table's time axis is scaled to it.
    duration_s: float = 1.0
    # Initial state (thesis §3.3.2): tibial flexion / varus / internal rotation, patellar medial
    # rotation / medial tilt (deg). Patellar flexion follows from the tendon (rolled along the
    # groove until the PT is taut); the thesis's 61° is reported beside ours.
    initial_flexion_deg: float = 89.8
    initial_adduction_deg: float = 4.0
    initial_internal_rotation_deg: float = 22.0
    initial_patellar_rotation_deg: float = 0.25
    initial_patellar_tilt_deg: float = 0.2
    # Rig: 0 -> initial flexion (tibiofemoral knee only, quasi-static), then settling with the
    # rig holding flexion and the quadriceps pre-load applied (s), then the release.
    approach_rate_deg_per_s: float = 90.0
    settle_s: float = 0.3
    # Quadriceps forcing function: STAND-IN for Caruntu & Hefzy's (unpublished): samples
    # (x = time fraction 0..1 of duration_s, or knee flexion in deg for mode "flexion"), N.
    # Empty = the documented smooth bell (knee_drake.model.patellofemoral.default_quadriceps_table).
    quadriceps_mode: str = "time"
    quadriceps_x: list[float] = dc.field(default_factory=list)
    quadriceps_force_N: list[float] = dc.field(default_factory=list)
    quadriceps_interpolation: str = "polynomial"
    # Scale the table to this mean (N); null keeps the table as given.
    quadriceps_mean_N: float | None = 400.0
    # The analysis stops when the knee first reaches this flexion (deg) or at duration_s.
    stop_flexion_deg: float = 2.0
    # The time series ends this long after the stop sample (s; 0 = at it); the simulation stops
    # within one 0.05 s chunk after that.
    continue_after_stop_s: float = 0.0
    # Sensitivity only (the thesis's protocol has none): a constant torque about the tibial long
    # axis (N·m, + internal) from the settle on, to test how the tibial rotation moves the
    # medial/lateral split (knee_drake.model.frontal_balance).
    axial_torque_N_m: float = 0.0


def validate_extension(e: ExtensionConfig, problems: Problems, key: str = "extension") -> None:
    """Schema checks of ``extension``: times s > 0, initial angles (deg) in range, the
    quadriceps table (as many forces N >= 0 as samples, >= 2, or none) and its mean N > 0."""
    bad, number, enum = problems.bad, problems.number, problems.enum
    number(f"{key}.duration_s", e.duration_s, gt=0)
    number(f"{key}.initial_flexion_deg", e.initial_flexion_deg, lo_hi=(0.0, 120.0))
    for name in ("initial_adduction_deg", "initial_internal_rotation_deg", "initial_patellar_rotation_deg",
                 "initial_patellar_tilt_deg"):
        number(f"{key}.{name}", getattr(e, name), lo_hi=(-45.0, 45.0))
    number(f"{key}.approach_rate_deg_per_s", e.approach_rate_deg_per_s, gt=0)
    number(f"{key}.settle_s", e.settle_s, gt=0)
    enum(f"{key}.quadriceps_mode", e.quadriceps_mode, ("time", "flexion"))
    enum(f"{key}.quadriceps_interpolation", e.quadriceps_interpolation, ("polynomial", "linear", "pchip"))
    if len(e.quadriceps_x) != len(e.quadriceps_force_N) or len(e.quadriceps_x) == 1:
        bad(f"{key}.quadriceps_x", "needs as many entries as quadriceps_force_N (>= 2), or both empty")
    elif e.quadriceps_mode == "flexion" and not e.quadriceps_x:
        bad(f"{key}.quadriceps_x", "quadriceps_mode 'flexion' needs a force-flexion table (deg, N)")
    for i, v in enumerate(e.quadriceps_force_N):
        number(f"{key}.quadriceps_force_N[{i}]", v, ge=0)
    if e.quadriceps_mean_N is not None:
        number(f"{key}.quadriceps_mean_N", e.quadriceps_mean_N, gt=0)
    number(f"{key}.stop_flexion_deg", e.stop_flexion_deg, lo_hi=(-20.0, 90.0))
    number(f"{key}.continue_after_stop_s", e.continue_after_stop_s, ge=0)
    number(f"{key}.axial_torque_N_m", e.axial_torque_N_m, lo_hi=(-50.0, 50.0))
