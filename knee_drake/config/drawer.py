"""The ``drawer`` section (experiments E4/E5: anterior/posterior and rotational drawer, Lachman,
sequential sectioning; :mod:`knee_drake.experiments.drawer`) with its schema validation."""

import dataclasses as dc

from knee_drake.config.knee import CONDITION_NAMES
from knee_drake.config.passive_flexion import FLEXION_DRIVES, FLEXION_RANGE_DEG, MUSCLE_CURVES, MUSCLE_PASSIVE_STRAINS
from knee_drake.config.schema import Problems

DRAWER_DIRECTIONS = ("anterior", "posterior")
DRAWER_RESTRAINTS = ("flexion", "foot")
DRAWER_PROFILES = ("linear", "pchip")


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
    # The flexion rig's torque, as passive_flexion.flexion_drive: femoral_axis | coordinate (the flexion
    # coordinate's generalized force alone, as OpenSim-JAM prescribes knee_flex_r).
    flexion_drive: str = "femoral_axis"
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
    # OpenSim-JAM's passive muscle tone during the test (its AnteriorLaxity example: 2 %): the
    # Lenhart muscles that cross the knee at this constant activation (0-1), as
    # passive_flexion.muscle_activation (knee_drake.build.rig_muscles). None = no muscles.
    muscle_activation: float | None = None
    # Their curves, as passive_flexion.muscle_curves: de_groote2016 | millard2012.
    muscle_curves: str = "de_groote2016"
    # Their passive fibre stiffness, as passive_flexion.muscle_passive_strain: osim | jam_resources
    # (2.0 on the quadriceps, gastrocnemii and soleus, as smith2019.osim and jam-resources' lenhart2015.osim).
    muscle_passive_strain: str = "osim"
    # Their fibre damping, as passive_flexion.muscle_fiber_damping: 0 = none | 0.1 = lenhart2015.osim's
    # (OpenSim's Millard2012EquilibriumMuscle default; the file sets none).
    muscle_fiber_damping: float = 0.0
    # Hip flexion (deg) at which the muscles' hip-side bodies are held during the test (the hip is
    # locked there; only the two-joint muscles feel it). JAM's AnteriorLaxity examples prescribe
    # hip_flex_r = knee_flex_r = 25° (supine, pelvis_tilt 90°); 0 = the passive-flexion pose.
    hip_flexion_deg: float = 0.0
    # Shape of the flexion move and of the load ramp: linear (constant rate, then a linear ramp) |
    # pchip (OpenSim-JAM's anterior_laxity inputs: Matlab interp1 'pchip' through the phase end
    # times, sampled every 10 ms as JAM's .sto; knee_drake.experiments.drawer.protocol).
    profile: str = "linear"
    # Posture: None = the thesis's supine rig (femur horizontal, anterior up: gravity along the femur's
    # posterior axis); a number = lenhart2015.osim's pelvis_tilt (deg) with the femur at
    # pelvis_tilt + hip_flexion_deg about the ground's z axis, as OpenSim-JAM places it: 0 = upright
    # (its release's anterior_laxity example: at hip = knee = 25° the tibia hangs vertically),
    # 90 = supine (its passive_flexion example).
    pelvis_tilt_deg: float | None = None
    # The hip: false = held at hip_flexion_deg from t = 0 (the femur welded to the world); true =
    # OpenSim-JAM's anterior_laxity: hip_flex_r 0 -> hip_flexion_deg on the knee's own flexion profile
    # (the femur turns about the hip centre on a stiff implicit PD joint, the muscles' pelvis points
    # fixed in the world; needs pelvis_tilt_deg). ITB1's pelvis piece stays at hip_flexion_deg.
    hip_ramp: bool = False


def validate_drawer(d: DrawerConfig, problems: Problems, key: str = "drawer") -> None:
    """Schema checks of ``drawer``: angles (deg) within the flexion range, load N >= 0, torques
    N·m within ±50, times s > 0, the foot hold (ankle distance mm, stiffnesses), and the
    sectioning protocol's preconditions (an intact sub-test, one direction, the neutral torque), the
    muscle activation (None or 0-1)."""
    bad, number, enum = problems.bad, problems.number, problems.enum
    if not d.flexion_deg:
        bad(f"{key}.flexion_deg", "needs at least one angle")
    for i, a in enumerate(d.flexion_deg):
        number(f"{key}.flexion_deg[{i}]", a, lo_hi=FLEXION_RANGE_DEG)
    number(f"{key}.load_N", d.load_N, ge=0)
    enum(f"{key}.direction", d.direction, DRAWER_DIRECTIONS)
    number(f"{key}.axial_torque_N_m", d.axial_torque_N_m)
    number(f"{key}.ramp_s", d.ramp_s, gt=0)
    number(f"{key}.hold_s", d.hold_s, ge=0)  # 0: the run ends with the ramp (JAM's anterior_laxity)
    if not d.conditions:
        bad(f"{key}.conditions", "needs at least one condition")
    for i, c in enumerate(d.conditions):
        enum(f"{key}.conditions[{i}]", c, CONDITION_NAMES)
    for i, tq in enumerate(d.axial_torques_N_m):
        number(f"{key}.axial_torques_N_m[{i}]", tq, lo_hi=(-50.0, 50.0))
    number(f"{key}.torque_ramp_s", d.torque_ramp_s, gt=0)
    number(f"{key}.flexion_rate_deg_per_s", d.flexion_rate_deg_per_s, gt=0)
    number(f"{key}.settle_s", d.settle_s, gt=0)
    enum(f"{key}.restraint", d.restraint, DRAWER_RESTRAINTS)
    enum(f"{key}.flexion_drive", d.flexion_drive, FLEXION_DRIVES)
    enum(f"{key}.profile", d.profile, DRAWER_PROFILES)
    if d.pelvis_tilt_deg is not None:
        number(f"{key}.pelvis_tilt_deg", d.pelvis_tilt_deg, lo_hi=(-180.0, 180.0))
    if not isinstance(d.hip_ramp, bool):
        bad(f"{key}.hip_ramp", f"expected true or false, got {d.hip_ramp!r}")
    elif d.hip_ramp and (d.pelvis_tilt_deg is None or d.restraint != "flexion" or d.bidirectional):
        bad(f"{key}.hip_ramp", "needs drawer.pelvis_tilt_deg (the posture), restraint: flexion and one direction")
    number(f"{key}.foot_ankle_distance_mm", d.foot_ankle_distance_mm, lo_hi=(0.0, 600.0))
    if isinstance(d.foot_ankle_distance_mm, (int, float)) and 0.0 < d.foot_ankle_distance_mm < 100.0:
        bad(f"{key}.foot_ankle_distance_mm", f"{d.foot_ankle_distance_mm!r} mm is inside the knee; the ankle "
                                             f"lies ~0.35-0.45 m below it (0 = the default shank length)")
    number(f"{key}.foot_stiffness_N_per_m", d.foot_stiffness_N_per_m, gt=0)
    number(f"{key}.foot_axial_stiffness_N_m_per_rad", d.foot_axial_stiffness_N_m_per_rad, ge=0)
    number(f"{key}.foot_settle_s", d.foot_settle_s, gt=0)
    if not isinstance(d.foot_hold_long_axis, bool):
        bad(f"{key}.foot_hold_long_axis", f"expected true or false, got {d.foot_hold_long_axis!r}")
    for i, c in enumerate(d.sectioning):
        enum(f"{key}.sectioning[{i}]", c, CONDITION_NAMES)
    enum(f"{key}.sectioning_zero", d.sectioning_zero, ("intact", "own"))
    enum(f"{key}.muscle_curves", d.muscle_curves, MUSCLE_CURVES)
    enum(f"{key}.muscle_passive_strain", d.muscle_passive_strain, MUSCLE_PASSIVE_STRAINS)
    if d.muscle_activation is not None:
        number(f"{key}.muscle_activation", d.muscle_activation, lo_hi=(0.0, 1.0))
    number(f"{key}.hip_flexion_deg", d.hip_flexion_deg, lo_hi=(-30.0, 120.0))
    number(f"{key}.muscle_fiber_damping", d.muscle_fiber_damping, ge=0)
    if d.sectioning:
        if "intact" not in d.conditions:
            bad(f"{key}.sectioning", "needs 'intact' in drawer.conditions (its translation under load_N is the "
                                     "displacement the sectioned knees are driven to)")
        if d.bidirectional:
            bad(f"{key}.sectioning", "is a one-directional protocol; set drawer.bidirectional: false")
        if d.axial_torques_N_m and 0.0 not in [float(t) for t in d.axial_torques_N_m] or (
                not d.axial_torques_N_m and d.axial_torque_N_m):
            bad(f"{key}.sectioning", "needs the neutral (0 N·m) sub-tests in drawer.axial_torques_N_m")
        if not d.load_N:
            bad(f"{key}.sectioning", "needs drawer.load_N > 0 (it sets the displacement)")
    if d.load_point_mm and len(d.load_point_mm) != 3:
        bad(f"{key}.load_point_mm", f"expected 3 numbers (mm, tibia frame) or an empty list "
                                    f"(the tibial tuberosity), got {list(d.load_point_mm)!r}")
    elif d.load_point_mm:
        for i, v in enumerate(d.load_point_mm):
            number(f"{key}.load_point_mm[{i}]", v, lo_hi=(-300.0, 300.0))
