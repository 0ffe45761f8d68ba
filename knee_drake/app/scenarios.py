"""Scenarios: the YAML description of one experiment run.

A scenario file is a YAML mapping whose keys are the fields of :class:`Scenario`; every
field has a default, so a file names only what it changes (``{}`` is a valid scenario).
Loading follows Drake's ``examples/hardware_sim`` pattern (``yaml_load_typed`` with
``defaults=Scenario()``), with a schema check in front of it so that every mistake is
reported as a :class:`~knee_drake.errors.KneeDrakeError` naming the file and the key path::

    scenario = load_scenario("scenarios/passive_flexion.yaml",
                             overrides=["passive_flexion.mode=quasi_static",
                                        "knee.ligaments.edits[0].stiffness_scale=2"])
    validate_scenario(scenario, source="scenarios/passive_flexion.yaml")
    print(scenario_to_yaml(scenario))

Units follow the field names (``_deg``, ``_mm``, ``_N``, ``_s``); the plant and simulator
sections are Drake's own ``MultibodyPlantConfig`` and ``SimulatorConfig`` (SI).
"""

import copy
import dataclasses as dc
import math
import re
import types
import typing
from pathlib import Path

import yaml
from pydrake.common.yaml import yaml_dump_typed, yaml_load_typed
from pydrake.multibody.plant import MultibodyPlantConfig
from pydrake.systems.analysis import SimulatorConfig

from knee_drake import paths
from knee_drake.errors import KneeDrakeError
from knee_drake.model.ligaments import LIGAMENT_SETS, LIGAMENT_WRAPPINGS, LigamentEdit
from knee_drake.data.anatomy import extra_sdf_dirs, find_anatomy_folder
from knee_drake.experiments import EXPERIMENTS
from knee_drake.model.constraint_model import FIFTH_LINKS, REFERENCES
from knee_drake.model.ligaments import apply_edits, load_bundles, load_fibres


def _resolve_annotations(cls):
    """Drake's ``yaml_load_typed``/``yaml_dump_typed`` read ``dataclasses.fields(cls)[i].type``
    and fail on string annotations (a module with ``from __future__ import annotations``).
    Replace them by the types they name; a no-op for classes with real annotations."""
    hints = typing.get_type_hints(cls)
    for f in dc.fields(cls):
        if isinstance(f.type, str):
            f.type = hints[f.name]
    return cls


_resolve_annotations(LigamentEdit)

SDF_DIR = paths.SDF_ROOT
SCENARIOS_DIR = paths.SCENARIOS_DIR

CONDITIONS = ("intact", "no_acl", "no_aacl", "no_pcl")
ARTICULAR_MODELS = ("spherical", "constraint_based", "mesh", "cartilage")
PASSIVE_FLEXION_MODES = ("gravity", "quasi_static")
DRAWER_DIRECTIONS = ("anterior", "posterior")
DRAWER_RESTRAINTS = ("flexion", "foot")
FLEXION_RANGE_DEG = (-10.0, 140.0)
MAX_TIME_STEP_S = 0.01


# ---------------------------------------------------------------------------
# Schema
# ---------------------------------------------------------------------------


@dc.dataclass
class LigamentsConfig:
    """Which bundles exist and how they are edited (see ``knee_drake.model.ligaments``)."""

    # bundles12 (the thesis's 12 lumped bundles, ligaments.csv) | lenhart_fibres (every Lenhart
    # femur-tibia fibre as its own element, ligament_fibres.csv; edits may name fibres or groups).
    set: str = "bundles12"
    # none (straight lines) | lenhart_ellipsoids (lenhart_fibres only: the MCLs/MCLd fibres wrap
    # Lenhart's ellipsoid Med_Lig_r, MCLp Med_LigP_r; knee_drake.model.wrap_ellipsoid) | lenhart_all
    # (those + pCAP over the femur-fixed cylinder Capsule_r; knee_drake.model.wrap_cylinder).
    wrapping: str = "none"
    # intact | no_acl (aACL + pACL removed) | no_aacl | no_pcl (aPCL + pPCL removed).
    condition: str = "intact"
    # Surgical edits applied in order after the condition's removals.
    edits: list[LigamentEdit] = dc.field(default_factory=list)
    # Per-bundle damping (N·s/m), active only while the bundle is taut and lengthening.
    damping_N_s_per_m: float = 0.0


#: Named knee configurations (``knee.preset``): the KneeConfig keys each one sets.
KNEE_PRESETS = {
    "lenhart_jam": {"articular": "cartilage", "menisci": True, "patella": True,
                    "ligaments": {"set": "lenhart_fibres", "wrapping": "lenhart_all"}},
}


def _expand_preset(raw: dict) -> None:
    """Replace ``knee.preset`` by the keys it stands for, under the scenario's own keys."""
    knee = raw.get("knee")
    if not isinstance(knee, dict) or not knee.get("preset"):
        return
    name = knee["preset"]
    if name not in KNEE_PRESETS:
        raise KneeDrakeError(f"knee.preset: unknown preset {name!r}; known: {', '.join(KNEE_PRESETS)}")

    def merge(base: dict, over: dict) -> dict:
        out = copy.deepcopy(base)
        for k, v in over.items():
            out[k] = merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
        return out

    raw["knee"] = merge(KNEE_PRESETS[name], knee)


@dc.dataclass
class KneeConfig:
    """The knee model: anatomy data set, articular model and passive elements."""

    # A folder under sdf/ holding ligaments.csv, contact.yaml, body.yaml, SDF, meshes.
    anatomy: str = "lenhart2015"
    # spherical (M1) | constraint_based (M2) | mesh (hydroelastic meshes, stand-in femoral layer) |
    # cartilage (the mesh knee with the Lenhart femoral cartilage, sdf/lenhart2015/README_cartilage.md).
    articular: str = "spherical"
    # constraint_based only: which traced mechanism made the condyles (knee_drake.model.constraint_model):
    # thesis_4link (knee_constraint_based.sdf, the thesis's) | mesh_isometric (fibres isometric
    # along the mesh-contact knee's path; knee_constraint_based_mesh_isometric.sdf) | sancisi2017
    # (fibres isometric along the Sancisi et al. 2017 knee's motion; ..._sancisi2017.sdf).
    constraint_reference: str = "thesis_4link"
    # constraint_based only: how the condyles were generated from the traced path: table_3_1 (the
    # thesis's: Table 3.1 contact points traced) | envelope (envelope of the plateau plane, a
    # conjugate surface; knee_constraint_based[_<reference>]_envelope.sdf). Default envelope, by
    # measurement: its derived model follows its trace (2.9° vs 11.9° of rotation) and its contact
    # force falls from 0° as in the thesis (Table 3.1 condyles cut the plateau: 765 N at 53°).
    condyle_method: str = "envelope"
    # constraint_based only: the mechanism's link bundles (aACL, aPCL, aMCL, dMCL) in the derived
    # model: link_line (the thesis's: strings on the rods' attachments, slack = link length) |
    # lenhart (the Lenhart mean bundles as in ligaments.csv). Default link_line, by measurement: with
    # the Lenhart aACL (11 % slack at 0°) the aACL link stretches to 1.08 once the leg's weight pulls
    # the tibia off the plateaus (>55°); on the link line all four stay within ±5 % (knee_drake.model.constraint_model).
    constraint_bundles: str = "link_line"
    # Add the patella, patellar and quadriceps tendons (M3).
    patella: bool = False
    # Add both menisci of Smith et al. 2019 (bodies on free joints from the tibia, their 15
    # ligaments, hydroelastic meniscus-femur / meniscus-tibia contact; sdf/<anatomy>/menisci/).
    # Needs a hydroelastic knee (articular mesh or cartilage).
    menisci: bool = False
    # A named whole-knee configuration (KNEE_PRESETS), expanded when the scenario is read; keys
    # the scenario also sets explicitly win. lenhart_jam: the authors' model as OpenSim-JAM runs
    # it (Lenhart femoral cartilage, both menisci, the Lenhart fibres with all their wraps, the
    # patella). "" = none.
    preset: str = ""
    # Patellar-tendon slack lengths as a fraction of the element lengths at the MRI pose. 0 = the
    # thesis's rule, solved (PT force / quadriceps force = 0.6 at 90°: patellofemoral.yaml
    # pt_slack_scale, 0.802); 1.0 = the subject's tendon, just taut at the MRI pose (Lenhart's
    # PT fibres carry 0-2 % reference strain).
    pt_slack_scale: float = 0.0
    # Angular damping on the femur->tibia joint (N·m·s/rad); ~2 settles the fall near 90°.
    joint_angular_damping_N_m_s: float = 2.0
    ligaments: LigamentsConfig = dc.field(default_factory=LigamentsConfig)


@dc.dataclass
class PassiveFlexionConfig:
    """E1/E2: passive flexion 0 -> target under gravity, or a quasi-static sweep."""

    # gravity: the tibia falls freely; quasi_static: flexion is driven slowly.
    mode: str = "gravity"
    duration_s: float = 4.0
    target_flexion_deg: float = 90.0
    # Static-equilibrium search at 0° flexion before the fall (s of simulated settling).
    settle_time_s: float = 0.5
    # Flexion rate of the quasi-static sweep.
    sweep_rate_deg_per_s: float = 30.0


@dc.dataclass
class DrawerConfig:
    """E4/E5: anterior (or posterior) drawer at several flexion angles."""

    flexion_deg: list[float] = dc.field(default_factory=lambda: [0.0, 30.0, 60.0, 90.0])
    load_N: float = 100.0
    direction: str = "anterior"
    # E5: internal (+) / external (-) torque about the tibial long axis, applied first.
    axial_torque_N_m: float = 0.0
    ramp_s: float = 0.5
    hold_s: float = 0.5
    conditions: list[str] = dc.field(default_factory=lambda: ["intact", "no_acl"])
    # E5: one sub-test per torque (N·m, + internal); empty = [axial_torque_N_m].
    axial_torques_N_m: list[float] = dc.field(default_factory=list)
    # Time over which the axial torque is ramped in, then held for as long again (s).
    torque_ramp_s: float = 0.5
    # Rate of the quasi-static move 0° -> test angle (the rig drives flexion; 5 DOF free).
    flexion_rate_deg_per_s: float = 60.0
    # Settling (static equilibrium) at 0° and at the test angle before loading (s).
    settle_s: float = 0.5
    # Lachman / KT-1000 style: after the hold at +load_N, ramp through 0 to -load_N and hold.
    bidirectional: bool = False
    # Point of application in the tibia frame (mm); empty = the tibial tuberosity (mean tibial
    # insertion of the patellar tendon, Lenhart PT1-6; see knee_drake.experiments.drawer).
    load_point_mm: list[float] = dc.field(default_factory=list)
    # The examiner / table carries the leg's weight (a force -m g at the tibia COM).
    support_limb_weight: bool = False
    # How the knee is held at the test angle while loaded (knee_drake.experiments.drawer):
    # flexion = the rig's PD torque on the flexion coordinate, five DOF free; foot = the thesis's
    # foot hold: after settling with the flexion rig (and the axial torque of a rotational
    # drawer), the ankle is tied to the ground by a bushing at its settled pose (stiff in
    # translation and in rotation about the tibial long axis, free in the other two rotations)
    # and the flexion rig is released.
    restraint: str = "flexion"
    # Foot hold: the ankle's distance below the tibia origin along the long axis (mm); 0 = the
    # default shank length (drawer.DEFAULT_ANKLE_DISTANCE_M, ~399 mm).
    foot_ankle_distance_mm: float = 0.0
    # Foot hold: translational stiffness of the ankle tie (N/m) and its stiffness about the
    # tibial long axis (N·m/rad; default = the same contact stiffness at the forefoot, 0.12 m
    # from the long axis: 1e5 x 0.12^2).
    foot_stiffness_N_per_m: float = 1.0e5
    foot_axial_stiffness_N_m_per_rad: float = 1440.0
    # Foot hold: the tie also holds the ankle along the tibial long axis (true: the foot cannot
    # move at all); false: only across it (the thesis's link "in front of the tibia"), so the
    # knee's contact and ligaments carry the load along the shank.
    foot_hold_long_axis: bool = True
    # Foot hold: settling after the hold takes over, before the unloaded reference (s).
    foot_settle_s: float = 1.0
    # Sequential sectioning (Butler et al. 1980; knee_drake.experiments.drawer.sectioning): after the
    # force-controlled sub-tests, these knees are driven (displacement control) to the intact
    # knee's translation under load_N at each angle; the force drop is the cut ligaments' share.
    # Empty = none; needs "intact" in conditions and the neutral (0 N·m) torque.
    sectioning: list[str] = dc.field(default_factory=list)
    # Sectioning: where the displacement is measured from. intact = the intact knee's unloaded
    # pose (Butler's protocol: one origin; with the foot hold the ankle is tied where the intact
    # knee's was, as a specimen stays clamped while a ligament is cut); own = each knee's own
    # unloaded pose.
    sectioning_zero: str = "intact"


@dc.dataclass
class GaitConfig:
    """E6 on the full-body model (sdf/fullbody): standing, or tracking the recorded gait."""

    # standing: the joint servos hold the posture; tracking: the joints follow the recorded IK
    # angles and the pelvis a weak trajectory-marker spring (LifeMOD's inverse-dynamics stage);
    # forward: tracking, then forward dynamics driven by the recorded torques + weak PD corrections.
    mode: str = "standing"
    # Standing: simulated time (s) and the band the pelvis height must stay within (mm).
    standing_duration_s: float = 2.0
    standing_band_mm: float = 20.0
    # Tracking: the recorded trial (files under sdf/fullbody/subject01_walk/) and the segment used.
    ik_file: str = "subject01_walk1_ik.mot"
    grf_file: str = "subject01_walk1_grf.mot"
    trc_file: str = "subject01_walk1.trc"
    # OpenSim inverse dynamics of the same trial (planar model), compared with the servo torques.
    id_file: str = "subject01_walk_ID.sto"
    # Horizontal pelvis reference on this model. subject01_walk1 is a treadmill trial (the recorded
    # pelvis stays put). stance_foot: the pelvis moves so the loaded feet (recorded GRF) do not
    # slide, from this model's own kinematics; belt: recorded translation + belt travel.
    pelvis_reference: str = "stance_foot"
    # Belt speed (m/s) for pelvis_reference=belt; null = estimated from the midfoot markers.
    belt_speed_m_s: typing.Optional[float] = None
    start_s: float = 0.4
    duration_s: float = 1.2
    # Beyond the recorded IK (0.4-1.6 s, 35 ms short of a gait cycle): none = error; periodic =
    # the recorded cycle replayed with the measured right-cycle period and a C2 bridge of
    # continuation_blend_s (s) either side of the seam (knee_drake.model.gait_continuation).
    continuation: str = "none"
    continuation_blend_s: float = 0.05
    # Reference where the recorded GRF loads both feet: lowest_sphere = only the lowest sphere on
    # the ground (the other foot may hang); loaded_feet_on_ground = a small IK puts both loaded
    # feet on the ground (knee_drake.gait.ground.ground_rules).
    double_support: str = "lowest_sphere"
    # Toes of the reference: recorded (the IK's mtp angles, 0° in subject01) or flat_in_stance
    # (while the recorded foot is loaded the mtp joint bends so the toes lie flat instead of the
    # foot pivoting on the toe tip; knee_drake.gait.ground.toes_flat_in_stance).
    toes: str = "recorded"
    # Subtalar angles of the reference: recorded (the IK's, locked: 5.17° right, 14.95° left) or
    # level_in_stance (a loaded foot's medial and lateral forefoot spheres at the same height;
    # knee_drake.gait.ground.subtalar_level_in_stance).
    subtalar: str = "recorded"
    # Gaussian smoothing (s, standard deviation) of that correction in time; 0 = none.
    double_support_smooth_s: float = 0.0
    # With loaded_feet_on_ground: none, or recorded = the swinging foot's lowest sphere kept at
    # least subject01's minimum toe clearance (toe-tip markers, ~15 mm) above the floor mid-swing.
    swing_clearance: str = "none"
    # With loaded_feet_on_ground: place each loaded foot at its static contact deflection under the
    # recorded load (F / (n k) of the touching spheres) instead of ground_penetration_mm only.
    stance_deflection: bool = False
    # With loaded_feet_on_ground: geometric (the pelvis height is what the floor rules give) or
    # recorded_grf = the whole-body centre of mass height also follows the path the measured total
    # vertical GRF implies (Newton, double integral; knee_drake.gait.recording.recorded_com_height_m).
    com_height: str = "geometric"
    # With loaded_feet_on_ground: none, or recorded = a loaded foot's pitch to the floor follows
    # subject01's (heel and toe-tip markers; knee_drake.gait.recording.recorded_foot_pitch_deg).
    foot_pitch: str = "none"
    # With foot_pitch recorded: lowest_sphere (a loaded foot's lowest sphere at its loaded depth;
    # in single stance the foot then stands on one sphere, docs/gait.md "Cycle time") or
    # forefoot_on_floor = while subject01's forefoot is down (its foot pitch at or below foot flat)
    # every forefoot sphere (both metatarsal heads and the toe) of the loaded foot is at that depth,
    # the subtalar and mtp angles joining the floor rules' least squares
    # (knee_drake.gait.ground.ground_rules).
    stance_support: str = "lowest_sphere"
    # With pelvis_reference stance_foot: odometry (the forward motion the feet-do-not-slide rule
    # gives) or recorded_grf = the centre of mass also follows the forward path the measured AP GRF
    # implies, the loaded feet fixed (knee_drake.gait.recording.recorded_com_forward_m).
    com_forward: str = "odometry"
    # Multiplies every joint servo's gains (knee_drake.build.fullbody.DEFAULT_GAINS).
    gain_scale: float = 1.0
    # The pelvis trajectory marker (weak spring-damper at the pelvis centre of mass).
    pelvis_spring_N_per_m: float = 2000.0
    pelvis_damping_N_s_per_m: float = 200.0
    pelvis_spring_N_m_per_rad: float = 100.0
    pelvis_damping_N_m_s_per_rad: float = 10.0
    # How deep the lowest foot sphere starts in the ground (mm) when the model is placed.
    ground_penetration_mm: float = 2.0
    # Right knee of the body: revolute (gait2354's axis) or detailed (the `knee` section's model:
    # tibia on the 6-DOF JCS joint with ligaments and contact; flexion servo-driven, the five
    # other coordinates free). Tracking mode only.
    right_knee: str = "revolute"
    # Damping/stiffness ratio of the detailed knee's explicit flexion servo (s).
    knee_servo_kd_over_kp_s: float = 0.01
    # Detailed knee: compressive force (N) along the limb standing in for the muscles'
    # co-contraction (the body has no muscles); 0 = off.
    knee_cocontraction_N: float = 0.0
    # forward mode: servo stiffness of the forward stage as a fraction of the tracking stage's
    # (the recorded torques are the feed-forward; the servos are the PD corrections).
    forward_gain_fraction: float = 0.1
    # Detailed knee in gait (knee_drake.gait.conditions, knee_drake.gait.detailed_knee): ligament conditions run one after
    # the other in forward mode (each: tracking stage, then forward stage); empty = the `knee`
    # section's condition only (the original single run).
    conditions: list[str] = dc.field(default_factory=list)
    # Muscles crossing the knee (gait.detailed_knee.KNEE_MUSCLES: quadriceps via the patellar tendon,
    # hamstrings, gastrocnemius, gracilis, sartorius, TFL) as trained length servos about the
    # intact knee's passive path: co-contraction tone as a fraction of each muscle's Fmax while the
    # right foot carries load in the recorded trial (stance) and in swing; 0 and 0 = no muscles.
    knee_muscle_tone_stance: float = 0.0
    knee_muscle_tone_swing: float = 0.0
    # Short-range stiffness factor of the active muscles (k = gamma * force / optimal fibre length).
    knee_muscle_gamma: float = 23.0


GAIT_MODES = ("standing", "tracking", "forward")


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
    # Sensitivity only (the thesis's protocol has none): a constant torque about the tibial long
    # axis (N·m, + internal) from the settle on, to test how the tibial rotation moves the
    # medial/lateral split (knee_drake.model.frontal_balance).
    axial_torque_N_m: float = 0.0


@dc.dataclass
class ConstraintConfig:
    """M2 constraint-based model: the mechanism traced by ``constraint_trace`` (see
    ``knee_drake.model.constraint_model``)."""

    # thesis_4link: isometric aACL, aPCL, aMCL, dMCL links + minimum energy (the thesis's);
    # surface_contact: aACL, aPCL, aMCL links + Table 3.1 points on the real femoral surface;
    # mesh_isometric / sancisi2017: the thesis's links with fibres isometric along another reference.
    reference: str = "thesis_4link"
    # Condyles traced from the path: table_3_1 (the thesis's) | envelope (plateau-plane envelope).
    condyle_method: str = "table_3_1"
    # Optional 5th link: "" (none) | pACL | pPCL | dMCL (over-constrains: expected to lock).
    fifth_link: str = ""
    max_flexion_deg: float = 90.0
    step_deg: float = 1.0


@dc.dataclass
class ComparisonConfig:
    """model_comparison: passive flexion on several articular models, thesis Figs 4.4-4.6."""

    articular: list[str] = dc.field(default_factory=lambda: ["spherical", "constraint_based"])


@dc.dataclass
class OutputConfig:
    """What the run folder receives."""

    # Period of the logged time series (s).
    sample_period_s: float = 0.01
    # Record a self-contained Meshcat replay (replay.html).
    meshcat_html: bool = False
    plots: bool = True


@dc.dataclass
class HealthConfig:
    """Limits of the run-time health monitors (``knee_drake.build.simulation.HealthLimits``); a run
    whose monitor trips stops with STATUS ``FAILED: monitor '<name>': ...`` and keeps its
    partial time series."""

    # Monitor 'penetration': deepest allowed condyle-plateau penetration (mm).
    max_penetration_mm: float = 2.0
    # Monitor 'ligament_strain': largest allowed bundle strain (rupture; dimensionless); the
    # meniscal ligaments (knee.menisci) are not checked (see monitor 'meniscus').
    max_strain: float = 0.25
    # Monitor 'separation': largest tibia-origin distance from the femur's (mm; dislocation).
    max_separation_mm: float = 60.0
    # Monitor 'energy_growth': allowed rise (J) of the knee's mechanical energy while no
    # external work is done (flexion driver free, no extra loads); null disables it.
    energy_growth_J: float | None = 0.5
    # Monitor 'meniscus' (knee.menisci): a meniscus centre farther than this from its settled
    # position on the tibia has been squeezed out of its compartment (mm; the normal excursion
    # in weight-bearing flexion is <~10 mm, Vedi et al. 1999) ...
    max_meniscus_displacement_mm: float = 15.0
    # ... and one faster than this relative to the tibia is flying off (m/s).
    max_meniscus_speed_m_per_s: float = 1.0


def _default_plant_config() -> MultibodyPlantConfig:
    # adjacent_bodies_collision_filters=True (Drake's default) silently removes the
    # femur-tibia contact once a joint connects them (MISSION.md §7).
    return MultibodyPlantConfig(time_step=1e-3, discrete_contact_approximation="sap",
                                adjacent_bodies_collision_filters=False)


def _default_simulator_config() -> SimulatorConfig:
    return SimulatorConfig(target_realtime_rate=0.0)


@dc.dataclass
class Scenario:
    """One named experiment run. Every field has a default."""

    name: str = ""
    description: str = ""
    # A key of knee_drake.experiments.EXPERIMENTS.
    experiment: str = "passive_flexion"
    knee: KneeConfig = dc.field(default_factory=KneeConfig)
    passive_flexion: PassiveFlexionConfig = dc.field(default_factory=PassiveFlexionConfig)
    drawer: DrawerConfig = dc.field(default_factory=DrawerConfig)
    gait: GaitConfig = dc.field(default_factory=GaitConfig)
    extension: ExtensionConfig = dc.field(default_factory=ExtensionConfig)
    constraint: ConstraintConfig = dc.field(default_factory=ConstraintConfig)
    comparison: ComparisonConfig = dc.field(default_factory=ComparisonConfig)
    output: OutputConfig = dc.field(default_factory=OutputConfig)
    health: HealthConfig = dc.field(default_factory=HealthConfig)
    plant_config: MultibodyPlantConfig = dc.field(default_factory=_default_plant_config)
    simulator_config: SimulatorConfig = dc.field(default_factory=_default_simulator_config)


# ---------------------------------------------------------------------------
# Schema introspection (dataclasses and Drake's bound config structs)
# ---------------------------------------------------------------------------


def _schema_fields(schema) -> dict[str, typing.Any] | None:
    """``{field name: type}`` for a dataclass or a pydrake config struct, else None."""
    if dc.is_dataclass(schema) and isinstance(schema, type):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dc.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if isinstance(schema, type) and isinstance(fields, tuple):
        return {f.name: f.type for f in fields}
    return None


def _is_optional(tp) -> tuple[bool, typing.Any]:
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return True, args[0]
    return False, tp


def _type_name(tp) -> str:
    optional, inner = _is_optional(tp)
    if optional:
        return f"{_type_name(inner)} or null"
    if typing.get_origin(tp) is list:
        (arg,) = typing.get_args(tp)
        return f"a list of {_type_name(arg)}"
    if _schema_fields(tp) is not None:
        return "a mapping"
    return {float: "a number", int: "an integer", bool: "true/false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def _describe(value) -> str:
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})" if not isinstance(value, str) else text


def _as_float(value):
    """Accept ints, floats and number-like strings (YAML 1.1 reads ``1e-3`` as a string)."""
    if isinstance(value, bool):
        return None
    try:
        if isinstance(value, (int, float)):
            return float(value)
        if isinstance(value, str):
            return float(value.strip())
    except (ValueError, OverflowError):
        return None
    return None


def _check_data(data, tp, path: str, problems: list[str]):
    """Check plain YAML data against the schema type ``tp``; return normalised data
    (floats as floats) and append one message per problem, naming the key path."""
    where = path or "(top level)"
    optional, inner = _is_optional(tp)
    if optional:
        if data is None:
            return None
        tp = inner
    fields = _schema_fields(tp)
    if fields is not None:
        if not isinstance(data, dict):
            problems.append(f"{where}: expected a mapping with keys {', '.join(fields)}, "
                            f"got {_describe(data)}")
            return None
        out = {}
        for key, value in data.items():
            sub = f"{path}.{key}" if path else str(key)
            if key not in fields:
                section = path or "the top level"
                problems.append(f"{sub}: unknown key {key!r} in {section}; valid keys: "
                                f"{', '.join(fields)}")
                continue
            checked = _check_data(value, fields[key], sub, problems)
            out[key] = checked
        return out
    if typing.get_origin(tp) is list:
        (arg,) = typing.get_args(tp)
        if not isinstance(data, list):
            problems.append(f"{where}: expected {_type_name(tp)}, got {_describe(data)}")
            return None
        return [_check_data(v, arg, f"{path}[{i}]", problems) for i, v in enumerate(data)]
    if tp is float:
        x = _as_float(data)
        if x is None:
            problems.append(f"{where}: expected a number, got {_describe(data)}")
        return x
    if tp is int:
        if isinstance(data, bool) or not isinstance(data, int):
            problems.append(f"{where}: expected an integer, got {_describe(data)}")
            return None
        return data
    if tp is bool:
        if not isinstance(data, bool):
            problems.append(f"{where}: expected true or false, got {_describe(data)}")
            return None
        return data
    if tp is str:
        if not isinstance(data, str):
            problems.append(f"{where}: expected a string, got {_describe(data)}")
            return None
        return data
    problems.append(f"{where}: unsupported schema type {tp!r} (a knee_drake bug)")
    return None


# ---------------------------------------------------------------------------
# Overrides: --set key.path[index]=value
# ---------------------------------------------------------------------------

_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)$")


def _parse_key_path(key: str) -> list[str | int]:
    steps: list[str | int] = []
    for part in key.split("."):
        m = _TOKEN.match(part.strip())
        if not m:
            raise ValueError(f"malformed key path {key!r} (expected e.g. "
                             f"knee.ligaments.edits[0].stiffness_scale)")
        steps.append(m.group(1))
        steps.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return steps


def _plain_defaults(schema_instance) -> dict:
    return yaml.safe_load(yaml_dump_typed(schema_instance)) or {}


def _apply_override(raw: dict, defaults: dict, text: str) -> None:
    """Apply one ``key=value`` override to the raw mapping (in place)."""
    if "=" not in text:
        raise KneeDrakeError(f"--set {text!r}: expected key=value, "
                             f"e.g. passive_flexion.mode=quasi_static")
    key, value_text = text.split("=", 1)
    key = key.strip()
    try:
        steps = _parse_key_path(key)
    except ValueError as e:
        raise KneeDrakeError(f"--set {text!r}: {e}") from None
    try:
        value = yaml.safe_load(value_text) if value_text.strip() else ""
    except (yaml.YAMLError, ValueError, RecursionError) as e:
        raise KneeDrakeError(f"--set {key}: value {value_text!r} is not valid YAML "
                             f"({_yaml_problem(e)})") from None
    tp = Scenario
    node, dnode = raw, defaults
    walked = ""
    for i, step in enumerate(steps):
        last = i == len(steps) - 1
        if isinstance(step, str):
            fields = _schema_fields(_is_optional(tp)[1])
            if fields is None:
                raise KneeDrakeError(f"--set {key}: {walked} has no keys (it is "
                                     f"{_type_name(tp)})")
            if not isinstance(node, dict):
                raise KneeDrakeError(f"--set {key}: {walked} is {_describe(node)}, "
                                     f"not a mapping; cannot set {step!r} in it")
            if step not in fields:
                raise KneeDrakeError(f"--set {key}: unknown key {step!r} in "
                                     f"{walked or 'the top level'}; valid keys: "
                                     f"{', '.join(fields)}")
            walked = f"{walked}.{step}" if walked else step
            tp = fields[step]
            dsub = dnode.get(step) if isinstance(dnode, dict) else None
            if last:
                node[step] = value
                return
            if not isinstance(node.get(step), (dict, list)):
                node[step] = copy.deepcopy(dsub) if isinstance(dsub, (dict, list)) else (
                    [] if typing.get_origin(_is_optional(tp)[1]) is list else {})
            node, dnode = node[step], dsub
        else:
            if typing.get_origin(_is_optional(tp)[1]) is not list or not isinstance(node, list):
                raise KneeDrakeError(f"--set {key}: {walked} is not a list")
            (tp,) = typing.get_args(_is_optional(tp)[1])
            if step > len(node):
                raise KneeDrakeError(f"--set {key}: index {step} out of range; {walked} has "
                                     f"{len(node)} item(s) (use [{len(node)}] to append)")
            if step == len(node):
                node.append({} if _schema_fields(tp) is not None else None)
            dsub = dnode[step] if isinstance(dnode, list) and step < len(dnode) else None
            walked = f"{walked}[{step}]"
            if last:
                node[step] = value
                return
            if not isinstance(node[step], (dict, list)):
                node[step] = {}
            node, dnode = node[step], dsub


# ---------------------------------------------------------------------------
# Loading and dumping
# ---------------------------------------------------------------------------


def _yaml_problem(e: Exception) -> str:
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None) or (str(e).splitlines() or [type(e).__name__])[0]
    if mark is not None:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return str(problem)


def load_scenario(path, overrides: typing.Sequence[str] = ()) -> Scenario:
    """Read a scenario YAML file, apply ``key=value`` overrides and return a ``Scenario``.

    Raises ``KneeDrakeError`` (naming the file and every bad key) for a missing, empty or
    malformed file, unknown keys (listing the valid ones) and wrong value types. Range and
    enum checks are :func:`validate_scenario`'s job.
    """
    path = Path(path)
    if not path.exists():
        raise KneeDrakeError(f"{path}: scenario file not found")
    if not path.is_file():
        raise KneeDrakeError(f"{path}: not a file")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise KneeDrakeError(f"{path}: cannot read scenario file ({e})") from None
    return load_scenario_text(text, source=str(path), overrides=overrides)


def load_scenario_text(text: str, source: str = "<string>",
                       overrides: typing.Sequence[str] = ()) -> Scenario:
    """Like :func:`load_scenario` for YAML text; ``source`` names it in messages."""
    try:
        raw = yaml.safe_load(text)
    except (yaml.YAMLError, ValueError, RecursionError) as e:  # PyYAML can raise ValueError
        raise KneeDrakeError(f"{source}: malformed YAML: {_yaml_problem(e)}") from None
    if raw is None:
        raise KneeDrakeError(f"{source}: empty scenario file (write {{}} for all defaults)")
    if not isinstance(raw, dict):
        raise KneeDrakeError(f"{source}: a scenario must be a YAML mapping of keys "
                             f"({', '.join(_schema_fields(Scenario))}), got "
                             f"{type(raw).__name__}")
    # The preset (from the file or a --set) is expanded before the other overrides, so that a
    # --set of one of its keys (which fills that section's defaults) still wins over it.
    overrides = list(overrides)
    preset_sets = [o for o in overrides if o.split("=", 1)[0].strip() == "knee.preset"]
    defaults = _plain_defaults(Scenario()) if overrides else None
    try:
        for item in preset_sets:
            _apply_override(raw, defaults, item)
        _expand_preset(raw)
        for item in overrides:
            if item not in preset_sets:
                _apply_override(raw, defaults, item)
    except KneeDrakeError as e:
        raise KneeDrakeError(f"{source}: {e}") from None
    problems: list[str] = []
    checked = _check_data(raw, Scenario, "", problems)
    if problems:
        what = "scenario" + (" (with --set overrides)" if overrides else "")
        raise KneeDrakeError(f"{source}: {len(problems)} problem(s) in {what}",
                             [f"{source}: {p}" for p in problems])
    try:
        return yaml_load_typed(schema=Scenario, data=yaml.safe_dump(checked),
                               defaults=Scenario())
    except (RuntimeError, ValueError, TypeError, AssertionError, yaml.YAMLError) as e:
        raise KneeDrakeError(f"{source}: cannot load scenario: {e}") from None


def scenario_to_yaml(scenario: Scenario) -> str:
    """The fully resolved scenario as YAML (every field, defaults included)."""
    return yaml_dump_typed(scenario)


# ---------------------------------------------------------------------------
# Validation
# ---------------------------------------------------------------------------


def _experiment_names() -> list[str]:
    return list(EXPERIMENTS)


def validate_scenario(scenario: Scenario, source: str = "scenario") -> Scenario:
    """Check ranges, enums and cross-references; raise one ``KneeDrakeError`` listing
    every problem as ``<source>: <key path>: <what is wrong>``. Returns the scenario."""
    problems: list[str] = []

    def bad(key: str, msg: str):
        problems.append(f"{key}: {msg}")

    def show(value) -> str:
        if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
            return str(int(value))
        return repr(value)

    def number(key, value, *, gt=None, ge=None, le=None, lo_hi=None):
        try:
            x = float(value)
        except (TypeError, ValueError):
            bad(key, f"expected a number, got {show(value)}")
            return
        if not math.isfinite(x):
            bad(key, f"must be finite, got {show(value)}")
        elif gt is not None and not x > gt:
            bad(key, f"must be > {gt:g}, got {show(value)}")
        elif ge is not None and not x >= ge:
            bad(key, f"must be >= {ge:g}, got {show(value)}")
        elif le is not None and not x <= le:
            bad(key, f"must be <= {le:g}, got {show(value)}")
        elif lo_hi is not None and not lo_hi[0] <= x <= lo_hi[1]:
            bad(key, f"must be within [{lo_hi[0]:g}, {lo_hi[1]:g}], got {show(value)}")

    def enum(key, value, allowed):
        if value not in allowed:
            bad(key, f"must be one of {', '.join(allowed)}, got {value!r}")

    s = scenario
    if not isinstance(s.name, str) or not re.fullmatch(r"[A-Za-z0-9_.\-]*", s.name):
        bad("name", f"may hold only letters, digits, '_', '-', '.' (it names the run "
                    f"folder), got {s.name!r}")
    try:
        experiments = _experiment_names()
    except ImportError as e:  # pragma: no cover - broken installation
        experiments = []
        bad("experiment", f"cannot read the experiment registry ({e})")
    if experiments:
        enum("experiment", s.experiment, experiments)

    k = s.knee
    anatomy_ok = isinstance(k.anatomy, str) and bool(k.anatomy) and "/" not in k.anatomy \
        and "\\" not in k.anatomy and k.anatomy not in (".", "..")
    anatomy_folder = find_anatomy_folder(k.anatomy, root=SDF_DIR) if anatomy_ok else None
    if not anatomy_ok or anatomy_folder is None:
        found = sorted({p.name for base in [SDF_DIR, *extra_sdf_dirs()] if base.is_dir()
                        for p in base.iterdir() if p.is_dir()})
        bad("knee.anatomy", f"no folder {k.anatomy!r} under {SDF_DIR}; found: "
                            f"{', '.join(found) or '(none)'}")
        anatomy_ok = False
    enum("knee.articular", k.articular, ARTICULAR_MODELS)
    if k.menisci is True and k.articular not in ("mesh", "cartilage"):
        bad("knee.menisci", f"the menisci need a hydroelastic knee (knee.articular: mesh or cartilage), "
                            f"got {k.articular!r}")
    enum("knee.constraint_reference", k.constraint_reference, ("thesis_4link", "mesh_isometric", "sancisi2017"))
    enum("knee.condyle_method", k.condyle_method, ("table_3_1", "envelope"))
    enum("knee.constraint_bundles", k.constraint_bundles, ("link_line", "lenhart"))
    number("knee.joint_angular_damping_N_m_s", k.joint_angular_damping_N_m_s, ge=0)
    number("knee.pt_slack_scale", k.pt_slack_scale, lo_hi=(0.0, 1.5))
    if isinstance(k.pt_slack_scale, (int, float)) and 0.0 < k.pt_slack_scale < 0.5:
        bad("knee.pt_slack_scale", f"{show(k.pt_slack_scale)} would make the patellar tendon less than half its "
                                   "MRI length; use 0 (the thesis's solved value) or 0.5-1.5")
    lig = k.ligaments
    enum("knee.ligaments.set", lig.set, LIGAMENT_SETS)
    enum("knee.ligaments.wrapping", lig.wrapping, LIGAMENT_WRAPPINGS)
    if lig.wrapping in ("lenhart_ellipsoids", "lenhart_all") and lig.set != "lenhart_fibres":
        bad("knee.ligaments.wrapping", f"{lig.wrapping} wraps Lenhart fibres: needs "
                                       f"knee.ligaments.set: lenhart_fibres (got {lig.set!r})")
    enum("knee.ligaments.condition", lig.condition, CONDITIONS)
    number("knee.ligaments.damping_N_s_per_m", lig.damping_N_s_per_m, ge=0)
    edits_ok = True
    for i, e in enumerate(lig.edits):
        key = f"knee.ligaments.edits[{i}]"
        n0 = len(problems)
        if not e.bundle:
            bad(f"{key}.bundle", "a bundle name is required")
        number(f"{key}.slack_length_scale", e.slack_length_scale, gt=0)
        number(f"{key}.stiffness_scale", e.stiffness_scale, gt=0)
        for name in ("femur_offset_mm", "tibia_offset_mm"):
            off = getattr(e, name)
            try:
                ok = len(off) == 3 and all(math.isfinite(float(v)) for v in off)
            except (TypeError, ValueError):
                ok = False
            if not ok:
                bad(f"{key}.{name}", f"expected 3 finite numbers (mm), got {list(off)!r}")
        if e.graft_stiffness_N_per_strain is not None:
            number(f"{key}.graft_stiffness_N_per_strain", e.graft_stiffness_N_per_strain, gt=0)
        if e.graft_pretension_N is not None:
            number(f"{key}.graft_pretension_N", e.graft_pretension_N, ge=0)
        edits_ok = edits_ok and len(problems) == n0
    csv_path = anatomy_folder / "ligaments.csv" if anatomy_ok else None
    if (edits_ok and lig.condition in CONDITIONS and lig.set in LIGAMENT_SETS and csv_path is not None
            and csv_path.is_file()):
        # Bundle names are known only to the anatomy: let the ligament module judge.
        try:
            fibres_csv = anatomy_folder / "ligament_fibres.csv"
            if lig.set == "lenhart_fibres" and not fibres_csv.is_file():
                raise KneeDrakeError(f"knee.ligaments.set: anatomy {k.anatomy!r} has no {fibres_csv.name}; "
                                     f"use bundles12")
            elements, groups = (load_fibres(fibres_csv, csv_path) if lig.set == "lenhart_fibres"
                                else (load_bundles(csv_path), {}))
            apply_edits(elements, lig.edits, lig.condition, groups=groups)
        except KneeDrakeError as err:
            msg = str(err)
            problems.append(f"knee.{msg}" if msg.startswith("ligaments.") else msg)

    pf = s.passive_flexion
    enum("passive_flexion.mode", pf.mode, PASSIVE_FLEXION_MODES)
    number("passive_flexion.duration_s", pf.duration_s, gt=0)
    number("passive_flexion.target_flexion_deg", pf.target_flexion_deg, lo_hi=FLEXION_RANGE_DEG)
    number("passive_flexion.settle_time_s", pf.settle_time_s, ge=0)
    number("passive_flexion.sweep_rate_deg_per_s", pf.sweep_rate_deg_per_s, gt=0)

    d = s.drawer
    if not d.flexion_deg:
        bad("drawer.flexion_deg", "needs at least one angle")
    for i, a in enumerate(d.flexion_deg):
        number(f"drawer.flexion_deg[{i}]", a, lo_hi=FLEXION_RANGE_DEG)
    number("drawer.load_N", d.load_N, ge=0)
    enum("drawer.direction", d.direction, DRAWER_DIRECTIONS)
    number("drawer.axial_torque_N_m", d.axial_torque_N_m)
    number("drawer.ramp_s", d.ramp_s, gt=0)
    number("drawer.hold_s", d.hold_s, gt=0)
    if not d.conditions:
        bad("drawer.conditions", "needs at least one condition")
    for i, c in enumerate(d.conditions):
        enum(f"drawer.conditions[{i}]", c, CONDITIONS)
    for i, tq in enumerate(d.axial_torques_N_m):
        number(f"drawer.axial_torques_N_m[{i}]", tq, lo_hi=(-50.0, 50.0))
    number("drawer.torque_ramp_s", d.torque_ramp_s, gt=0)
    number("drawer.flexion_rate_deg_per_s", d.flexion_rate_deg_per_s, gt=0)
    number("drawer.settle_s", d.settle_s, gt=0)
    enum("drawer.restraint", d.restraint, DRAWER_RESTRAINTS)
    number("drawer.foot_ankle_distance_mm", d.foot_ankle_distance_mm, lo_hi=(0.0, 600.0))
    if isinstance(d.foot_ankle_distance_mm, (int, float)) and 0.0 < d.foot_ankle_distance_mm < 100.0:
        bad("drawer.foot_ankle_distance_mm", f"{d.foot_ankle_distance_mm!r} mm is inside the knee; the ankle "
                                             f"lies ~0.35-0.45 m below it (0 = the default shank length)")
    number("drawer.foot_stiffness_N_per_m", d.foot_stiffness_N_per_m, gt=0)
    number("drawer.foot_axial_stiffness_N_m_per_rad", d.foot_axial_stiffness_N_m_per_rad, ge=0)
    number("drawer.foot_settle_s", d.foot_settle_s, gt=0)
    if not isinstance(d.foot_hold_long_axis, bool):
        bad("drawer.foot_hold_long_axis", f"expected true or false, got {d.foot_hold_long_axis!r}")
    for i, c in enumerate(d.sectioning):
        enum(f"drawer.sectioning[{i}]", c, CONDITIONS)
    enum("drawer.sectioning_zero", d.sectioning_zero, ("intact", "own"))
    if d.sectioning:
        if "intact" not in d.conditions:
            bad("drawer.sectioning", "needs 'intact' in drawer.conditions (its translation under load_N is the "
                                     "displacement the sectioned knees are driven to)")
        if d.bidirectional:
            bad("drawer.sectioning", "is a one-directional protocol; set drawer.bidirectional: false")
        if d.axial_torques_N_m and 0.0 not in [float(t) for t in d.axial_torques_N_m] or (
                not d.axial_torques_N_m and d.axial_torque_N_m):
            bad("drawer.sectioning", "needs the neutral (0 N·m) sub-tests in drawer.axial_torques_N_m")
        if not d.load_N:
            bad("drawer.sectioning", "needs drawer.load_N > 0 (it sets the displacement)")
    if d.load_point_mm and len(d.load_point_mm) != 3:
        bad("drawer.load_point_mm", f"expected 3 numbers (mm, tibia frame) or an empty list "
                                    f"(the tibial tuberosity), got {list(d.load_point_mm)!r}")
    elif d.load_point_mm:
        for i, v in enumerate(d.load_point_mm):
            number(f"drawer.load_point_mm[{i}]", v, lo_hi=(-300.0, 300.0))

    g = s.gait
    enum("gait.mode", g.mode, GAIT_MODES)
    number("gait.standing_duration_s", g.standing_duration_s, gt=0)
    number("gait.standing_band_mm", g.standing_band_mm, gt=0)
    number("gait.start_s", g.start_s, ge=0)
    number("gait.duration_s", g.duration_s, gt=0)
    number("gait.gain_scale", g.gain_scale, gt=0)
    for key in ("pelvis_spring_N_per_m", "pelvis_damping_N_s_per_m", "pelvis_spring_N_m_per_rad",
                "pelvis_damping_N_m_s_per_rad"):
        number(f"gait.{key}", getattr(g, key), ge=0)
    number("gait.ground_penetration_mm", g.ground_penetration_mm, lo_hi=(0.0, 10.0))
    enum("gait.pelvis_reference", g.pelvis_reference, ("stance_foot", "belt"))
    enum("gait.continuation", g.continuation, ("none", "periodic"))
    enum("gait.double_support", g.double_support, ("lowest_sphere", "loaded_feet_on_ground"))
    enum("gait.toes", g.toes, ("recorded", "flat_in_stance"))
    enum("gait.subtalar", g.subtalar, ("recorded", "level_in_stance"))
    enum("gait.swing_clearance", g.swing_clearance, ("none", "recorded"))
    enum("gait.com_height", g.com_height, ("geometric", "recorded_grf"))
    enum("gait.foot_pitch", g.foot_pitch, ("none", "recorded"))
    enum("gait.com_forward", g.com_forward, ("odometry", "recorded_grf"))
    enum("gait.stance_support", g.stance_support, ("lowest_sphere", "forefoot_on_floor"))
    if g.stance_support != "lowest_sphere" and g.foot_pitch != "recorded":
        bad("gait.stance_support", "forefoot_on_floor needs gait.foot_pitch: recorded (subject01's forefoot-down phase)")
    if g.com_forward != "odometry" and g.pelvis_reference != "stance_foot":
        bad("gait.com_forward", "acts only with gait.pelvis_reference: stance_foot")
    if g.double_support != "loaded_feet_on_ground":
        for key, off in (("swing_clearance", "none"), ("stance_deflection", False), ("double_support_smooth_s", 0.0),
                         ("com_height", "geometric"), ("foot_pitch", "none")):
            if getattr(g, key) != off:
                bad(f"gait.{key}", "acts only with gait.double_support: loaded_feet_on_ground")
    number("gait.double_support_smooth_s", g.double_support_smooth_s, ge=0, le=0.2)
    number("gait.continuation_blend_s", g.continuation_blend_s, gt=0, le=0.3)
    enum("gait.right_knee", g.right_knee, ("revolute", "detailed"))
    number("gait.knee_servo_kd_over_kp_s", g.knee_servo_kd_over_kp_s, ge=0, le=0.1)
    number("gait.forward_gain_fraction", g.forward_gain_fraction, gt=0, le=1)
    number("gait.knee_cocontraction_N", g.knee_cocontraction_N, lo_hi=(0.0, 5000.0))
    for c in g.conditions:
        enum("gait.conditions", c, CONDITIONS)
    number("gait.knee_muscle_tone_stance", g.knee_muscle_tone_stance, lo_hi=(0.0, 1.0))
    number("gait.knee_muscle_tone_swing", g.knee_muscle_tone_swing, lo_hi=(0.0, 1.0))
    number("gait.knee_muscle_gamma", g.knee_muscle_gamma, lo_hi=(0.0, 200.0))
    if g.belt_speed_m_s is not None:
        number("gait.belt_speed_m_s", g.belt_speed_m_s, lo_hi=(-5.0, 5.0))
    for key in ("ik_file", "grf_file", "trc_file", "id_file"):
        name = getattr(g, key)
        if not isinstance(name, str) or not name or "/" in name or "\\" in name or name.startswith("."):
            bad(f"gait.{key}", f"a file name under sdf/fullbody/subject01_walk/, got {name!r}")
        elif s.experiment == "gait" and not (SDF_DIR / "fullbody" / "subject01_walk" / name).is_file():
            bad(f"gait.{key}", f"no file {name!r} under {SDF_DIR / 'fullbody' / 'subject01_walk'}")

    c = s.constraint
    enum("constraint.reference", c.reference, REFERENCES)
    enum("constraint.fifth_link", c.fifth_link, FIFTH_LINKS)
    enum("constraint.condyle_method", c.condyle_method, ("table_3_1", "envelope"))
    number("constraint.max_flexion_deg", c.max_flexion_deg, lo_hi=(10.0, 120.0))
    number("constraint.step_deg", c.step_deg, lo_hi=(0.1, 5.0))
    if not s.comparison.articular:
        bad("comparison.articular", "needs at least one articular model")
    for i, a in enumerate(s.comparison.articular):
        enum(f"comparison.articular[{i}]", a, ARTICULAR_MODELS)

    o = s.output
    number("output.sample_period_s", o.sample_period_s, gt=0)

    h = getattr(s, "health", None)
    if h is not None:
        number("health.max_penetration_mm", h.max_penetration_mm, gt=0)
        number("health.max_strain", h.max_strain, gt=0)
        number("health.max_separation_mm", h.max_separation_mm, gt=0)
        number("health.max_meniscus_displacement_mm", h.max_meniscus_displacement_mm, gt=0)
        number("health.max_meniscus_speed_m_per_s", h.max_meniscus_speed_m_per_s, gt=0)
        if h.energy_growth_J is not None:
            number("health.energy_growth_J", h.energy_growth_J, gt=0)

    p = s.plant_config
    if not (isinstance(p.time_step, (int, float)) and 0 < p.time_step <= MAX_TIME_STEP_S):
        bad("plant_config.time_step", f"must be > 0 and <= {MAX_TIME_STEP_S:g} s (a discrete "
                                      f"plant; SAP at 1e-3 is the tested choice), got "
                                      f"{p.time_step!r}")
    number("plant_config.penetration_allowance", p.penetration_allowance, gt=0)
    number("plant_config.stiction_tolerance", p.stiction_tolerance, gt=0)
    enum("plant_config.discrete_contact_approximation", p.discrete_contact_approximation,
         ("sap", "similar", "lagged"))
    enum("plant_config.contact_model", p.contact_model,
         ("point", "hydroelastic", "hydroelastic_with_fallback"))
    enum("plant_config.contact_surface_representation", p.contact_surface_representation,
         ("polygon", "triangle"))
    if p.adjacent_bodies_collision_filters:
        bad("plant_config.adjacent_bodies_collision_filters",
            "must be false: true silently removes the femur-tibia contact once a joint "
            "connects them")

    e = s.extension
    number("extension.duration_s", e.duration_s, gt=0)
    number("extension.initial_flexion_deg", e.initial_flexion_deg, lo_hi=(0.0, 120.0))
    for key in ("initial_adduction_deg", "initial_internal_rotation_deg", "initial_patellar_rotation_deg",
                "initial_patellar_tilt_deg"):
        number(f"extension.{key}", getattr(e, key), lo_hi=(-45.0, 45.0))
    number("extension.approach_rate_deg_per_s", e.approach_rate_deg_per_s, gt=0)
    number("extension.settle_s", e.settle_s, gt=0)
    enum("extension.quadriceps_mode", e.quadriceps_mode, ("time", "flexion"))
    enum("extension.quadriceps_interpolation", e.quadriceps_interpolation, ("polynomial", "linear", "pchip"))
    if len(e.quadriceps_x) != len(e.quadriceps_force_N) or len(e.quadriceps_x) == 1:
        bad("extension.quadriceps_x", "needs as many entries as quadriceps_force_N (>= 2), or both empty")
    elif e.quadriceps_mode == "flexion" and not e.quadriceps_x:
        bad("extension.quadriceps_x", "quadriceps_mode 'flexion' needs a force-flexion table (deg, N)")
    for i, v in enumerate(e.quadriceps_force_N):
        number(f"extension.quadriceps_force_N[{i}]", v, ge=0)
    if e.quadriceps_mean_N is not None:
        number("extension.quadriceps_mean_N", e.quadriceps_mean_N, gt=0)
    number("extension.stop_flexion_deg", e.stop_flexion_deg, lo_hi=(-20.0, 90.0))
    number("extension.axial_torque_N_m", e.axial_torque_N_m, lo_hi=(-50.0, 50.0))
    if s.experiment == "extension" and not s.knee.patella:
        bad("knee.patella", "the extension experiment needs the patello-tibio-femoral knee (knee.patella: true)")

    sc = s.simulator_config
    from pydrake.systems.analysis import GetIntegrationSchemes
    enum("simulator_config.integration_scheme", sc.integration_scheme,
         list(GetIntegrationSchemes()))
    number("simulator_config.max_step_size", sc.max_step_size, gt=0)
    number("simulator_config.accuracy", sc.accuracy, gt=0)
    number("simulator_config.target_realtime_rate", sc.target_realtime_rate, ge=0)
    number("simulator_config.start_time", sc.start_time, ge=0)

    if problems:
        raise KneeDrakeError(f"{source}: {len(problems)} problem(s) in scenario",
                             [f"{source}: {p}" for p in problems])
    return scenario


def load_and_validate(path, overrides: typing.Sequence[str] = ()) -> Scenario:
    """:func:`load_scenario` then :func:`validate_scenario`."""
    scenario = load_scenario(path, overrides)
    validate_scenario(scenario, source=str(path))
    return scenario
