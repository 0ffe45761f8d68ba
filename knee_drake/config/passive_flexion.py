"""The ``passive_flexion`` section (experiments E1/E2, :mod:`knee_drake.experiments.passive_flexion`)
with its schema validation."""

import dataclasses as dc

from knee_drake.config.schema import Problems

PASSIVE_FLEXION_MODES = ("gravity", "quasi_static")
#: quasi_static flexion profiles (knee_drake.experiments.passive_flexion.schedule_for).
FLEXION_PROFILES = ("linear", "pchip_jam")
#: Muscle force-length/velocity curve sets (knee_drake.laws.muscle.CURVES; a test keeps them equal).
MUSCLE_CURVES = ("de_groote2016", "millard2012")
#: Sources of the muscles' passive strain at one max isometric force (model.rig_muscles).
MUSCLE_PASSIVE_STRAINS = ("osim", "jam_resources")
#: How the flexion rig applies its torque (``passive_flexion.flexion_drive``, ``drawer.flexion_drive``):
#: femoral_axis (a moment about the femoral flexion axis) | coordinate (the generalized force of the flexion
#: coordinate alone, as OpenSim-JAM prescribes knee_flex_r; knee_drake.systems.flexion_drive).
FLEXION_DRIVES = ("femoral_axis", "coordinate")
#: Flexion angles a knee experiment may ask for (deg).
FLEXION_RANGE_DEG = (-10.0, 140.0)


@dc.dataclass
class PassiveFlexionConfig:
    """E1/E2: passive flexion 0 -> target under gravity, or a quasi-static sweep."""

    # gravity: the tibia falls freely; quasi_static: flexion is driven slowly.
    mode: str = "gravity"
    duration_s: float = 4.0
    target_flexion_deg: float = 90.0
    # Static-equilibrium search at 0° flexion before the fall (s of simulated settling).
    settle_time_s: float = 0.5
    # Flexion rate of the quasi-static sweep (pchip_jam: its mean rate, target / duration).
    sweep_rate_deg_per_s: float = 30.0
    # quasi_static: linear (a constant-rate ramp) | pchip_jam (OpenSim-JAM's passive-flexion input:
    # MATLAB pchip through (0, 0°), (settle, 0°), (settle + target / rate, target), sampled every
    # 10 ms as its prescribed_coordinates.sto and followed linearly between samples; it starts at
    # rate 0 and ends at 1.8x the mean rate for a 0.5 s settle and a 2 s sweep; with settle 0 the
    # repeated knot is one knot: a straight ramp at the mean rate, knee_drake.model.jam_profiles).
    flexion_profile: str = "linear"
    # quasi_static: how long the rig holds the target after the sweep (s). 0 = no hold, as JAM's
    # passive-flexion example (its run ends when knee_flex_r reaches the target, still moving):
    # the run then ends at the first sample at the target (the drive's lag run on at the sweep rate).
    end_hold_s: float = 0.25
    # OpenSim-JAM's passive muscle tone: the Lenhart muscles that cross the knee (the quadriceps
    # only with knee.patella) at this constant activation (0-1; JAM's protocol: 0.02), rigid
    # tendons, hip and ankle locked at JAM's pose (knee_drake.model.rig_muscles). None = no muscles.
    muscle_activation: float | None = None
    # Those muscles' force-length/velocity curves: de_groote2016 (De Groote et al. 2016's analytic
    # curves) | millard2012 (Millard et al. 2013's, as lenhart2015.osim's muscles; docs/muscles.md).
    muscle_curves: str = "de_groote2016"
    # Those muscles' passive fibre stiffness: osim (each curve set's default strain at one max
    # isometric force, as the shared lenhart2015.osim leaves it) | jam_resources (the copy of
    # lenhart2015.osim whose passive-flexion example made JAM's published plots sets 2.0 on the
    # quadriceps and gastrocnemii: sdf/lenhart2015/jam_resources_muscle_curves.yaml).
    muscle_passive_strain: str = "osim"
    # Those muscles' fibre damping β (dimensionless; β ṽ added to the normalised fibre force, ṽ the
    # fibre speed in max contraction velocities): 0 = none | 0.1 = lenhart2015.osim's, which sets no
    # fiber_damping, so its Millard2012EquilibriumMuscles have OpenSim's default 0.1 (docs/jam_audit.md
    # "The quadriceps' force").
    muscle_fiber_damping: float = 0.0
    # The flexion rig's PD damping (-kd w_z): explicit (a force input, evaluated at the step's start;
    # unstable above 3.4 ms) | implicit (the same law split into the knee joint's isotropic damping,
    # which SAP solves implicitly, and +kd on the two other angular velocities from the extrapolated
    # velocity: no step limit from the rig; knee_drake.systems.flexion_drive, docs/contact_speed.md).
    drive_damping: str = "explicit"
    # The flexion rig's torque: femoral_axis (a moment about the femoral flexion axis, which has an
    # internal-rotation part -sin(adduction) u) | coordinate (the flexion coordinate's generalized
    # force alone, as OpenSim-JAM prescribes knee_flex_r; docs/jam_audit.md "The rig as adopted").
    flexion_drive: str = "femoral_axis"


def validate_passive_flexion(pf: PassiveFlexionConfig, problems: Problems, key: str = "passive_flexion") -> None:
    """Schema checks of ``passive_flexion`` (mode; durations s > 0 or >= 0; target within
    :data:`FLEXION_RANGE_DEG`; sweep rate deg/s > 0; muscle activation None or
    within 0-1; muscle curves one of :data:`MUSCLE_CURVES`)."""
    problems.enum(f"{key}.mode", pf.mode, PASSIVE_FLEXION_MODES)
    problems.enum(f"{key}.muscle_curves", pf.muscle_curves, MUSCLE_CURVES)
    problems.enum(f"{key}.flexion_profile", pf.flexion_profile, FLEXION_PROFILES)
    problems.enum(f"{key}.muscle_passive_strain", pf.muscle_passive_strain, MUSCLE_PASSIVE_STRAINS)
    problems.number(f"{key}.duration_s", pf.duration_s, gt=0)
    problems.number(f"{key}.target_flexion_deg", pf.target_flexion_deg, lo_hi=FLEXION_RANGE_DEG)
    problems.number(f"{key}.settle_time_s", pf.settle_time_s, ge=0)
    problems.number(f"{key}.sweep_rate_deg_per_s", pf.sweep_rate_deg_per_s, gt=0)
    problems.number(f"{key}.end_hold_s", pf.end_hold_s, ge=0)
    problems.number(f"{key}.muscle_fiber_damping", pf.muscle_fiber_damping, ge=0)
    problems.enum(f"{key}.drive_damping", pf.drive_damping, ("explicit", "implicit"))
    problems.enum(f"{key}.flexion_drive", pf.flexion_drive, FLEXION_DRIVES)
    if pf.drive_damping == "implicit" and pf.mode == "gravity":
        # In the free fall the split damps all three angular velocities implicitly and gives +kd
        # back explicitly from the extrapolated velocity; that cancellation is not energy-neutral
        # (the energy monitor trips at every step from 2 to 10 ms: benchmarks/step_size_study.md).
        problems.bad(f"{key}.drive_damping", "implicit applies to mode: quasi_static only (in the gravity "
                     "fall its implicit/explicit split is not energy-neutral); use explicit")
    if pf.muscle_activation is not None:
        problems.number(f"{key}.muscle_activation", pf.muscle_activation, lo_hi=(0.0, 1.0))
