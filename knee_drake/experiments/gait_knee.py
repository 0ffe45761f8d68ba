"""E6 with the detailed right knee: diagnosis, knee muscles, gait-cycle outputs (thesis §4.4).

**Diagnosis of the stance collapse** (measured Dec 2026, ``scenarios/gait_tracking.yaml`` with
``gait.right_knee=detailed``; ``tests/test_gait_knee.py`` keeps the checks):

- The attachment is right. Lenhart's ``femur_distal_r`` is ``femur_r`` translated (the
  lenhart2015.osim weld has orientation 0 0 0), and gait2354's ``femur_r`` has the same axes
  (x anterior, y superior, z lateral, right side): no mirror, no rotation. The knee's flexion
  generalized velocity turns the tibia about the femoral medial axis (−z); JCS flexion =
  −knee_angle_r (the IK knee angle is negative in flexion; the run starts at +55° JCS flexion for
  knee_angle_r = −55°). The knee's femur and tibia links are massless in the body (the shank mass,
  3.95 kg, is the body's tibia_r: no double counting; 80.000 kg in all). The femur–tibia contact
  pairs are not filtered (the body's segment filter covers the body's model instance only, and
  ``adjacent_bodies_collision_filters`` is off). The JCS joint has no position limits.
- The loads are what a knee sees in walking. The **revolute** knee's constraint moment in the right
  stance (``KneeLoads``, the joint's reaction on the tibia) is 20–58 N·m of adduction (varus)
  and 8–47 N·m of internal-rotation moment: the external knee adduction moment from the foot's
  GRF is 20–45 N·m (2.5–3.5 % BW·height, the normal-gait range).
- A passive sphere-on-plane knee cannot carry that. Body weight (~0.8 kN) times the half distance
  between the condyles (~25 mm) is ~20 N·m: beyond it the lateral condyle lifts off and only the
  LCL/posterolateral bundles resist (measured: lateral contact 0 N, LCL 640 N, adduction 15° by
  1.04 s), and frictionless condyles give no axial guidance, so the rotation runs into the
  ligaments (the 27° external snap). The 5° of varus that remains with weak stabilisation tilts
  the pelvis enough for the swinging left foot to hit the ground (left strike at 1.04 s instead of
  1.45 s), which unloads the right foot early and pitches the body. This is Schipplein &
  Andriacchi's (1991) point: in stance the adduction moment needs muscle force (lateral
  structures, co-contraction) to keep the lateral compartment loaded. The thesis's LifeMOD body
  had trained muscles crossing the knee; ours had none. A central compressive stand-in
  (``gait.knee_cocontraction_N``) adds moment capacity but no axial-rotation or posterolateral
  line, and still fails.

**What is added**: the muscles that cross the knee (:data:`KNEE_MUSCLES`, gait2354's lines:
quadriceps through the patellar tendon, medial and lateral hamstrings, both gastrocnemius heads,
gracilis, sartorius, TFL), acting between the knee's femur and tibia as LifeMOD-style **trained
length servos** (:class:`KneeMuscles`): a co-contraction tone a·Fmax plus the short-range
stiffness of active muscle (k = γ·a·Fmax/l_opt, γ = 23) about the line length the muscle has when
the knee is on its passive path (the intact knee's quasi-static passive flexion, E1) at the current
flexion. They do not act on flexion (the knee's flexion actuator, trained in the tracking stage,
does) but resist varus/valgus and axial rotation away from the passive path, as co-contracting
muscles do; they are trained on the intact knee for every ligament condition (the thesis's
explanation of its ACL results: "the muscles acted as they trained ... which was normal"). The
tone follows the recorded stance (:func:`tone_profile`): ``knee_muscle_tone_stance`` while the
recorded right foot is loaded, ``knee_muscle_tone_swing`` otherwise (gait_acl.yaml: 20 % / 5 %,
within normal-gait EMG levels, 15–30 % of maximum in loading response and mid-stance, little in
swing).

**Sensitivity** (forward stage, intact, 0.4–1.6 s; the tone is not fitted to a target): stance tone
0 → the right foot leaves the ground at 1.01 s (recorded toe-off 1.41 s), adduction 13.8°, pelvis
tilt error 47°; 10 % → adduction ≤ 6.1° but the right foot unloads at 1.03 s and re-strikes (the
stance is not carried); 20 % → stance carried to toe-off at 1.43 s, adduction −2.7…3.3°, pelvis tilt
error ≤ 3.5°; 30 % → the same walk, adduction −3.2…2.1°, higher contact force. Swing tone 0 / 5 /
20 % changes the stance little. So the knee needs 10–20 % co-contraction; the result does not
hinge on the exact value above that.

**The reference motion against the floor** (Dec 2026; ``scenarios/gait_acl.yaml`` uses all of
it, the revolute scenarios keep the plain reference). On the recorded IK alone the model had no
double support: at the recorded right heel strike (0.618 s) the posed right heel was 24 mm above
the ground while the trailing left foot stood on its toe sphere alone (the IK has the MTP joints
at 0°, so the rigid toes pivot the foot about the toe tip), the right heel struck 0.19 s late with
an impact of 2.7 BW and the vertical GRF correlated with subject01's at −0.04. Three corrections
in :func:`knee_drake.experiments.gait.reference_motion`, each from a measured cause: (1) the
toes lie flat while the recorded foot is loaded (MTP dorsiflexion up to 56–60° at toe-off);
(2) a small least-squares IK (pelvis height and sagittal hip/knee/ankle angles, ≤ 2° and ≤ 11 mm)
puts each loaded foot at its static contact deflection under its recorded load, both feet in
double support; (3) it keeps the swinging toe at subject01's measured minimum toe clearance
(16 mm, toe-tip markers) in mid-swing. The "mid-stance hop" the first floor rule produced was the
swinging left toe striking the floor at ~1.05 s (3.6–6.9 kN on the left foot while the right was
in mid-stance): the reference gave the swing toe 4–6 mm of clearance and the stance leg sinks 7–12
mm below its reference on the contact springs (a heel sphere alone under body weight: 8 mm), so
(2)'s deflection and (3) remove it. Result (forward stage, ``gait_acl``): right heel strike
0.66 s (recorded 0.618), double support to 0.76 s (recorded left toe-off 0.788), right toe-off
1.39 s (recorded 1.41), impact ~0.9–1.0 BW (was 2.7), GRF correlation over the stance 0.60 (was
−0.04), one full right cycle (0.66 → 2.03 s) for every condition (before the load-transfer
changes below).

**Load transfer at the strike** (issue 7 follow-up, Dec 2026; per-sphere contact forces, centre of
mass and servo efforts logged around the left toe-off): the first vertical peak (1.41–1.58 BW) was a
one-frame spike at the left toe-off (~0.76 s): the right toe sphere took 374 N within one 2 ms
sample while the heel carried 870 N. Two causes, both also present in the stiff tracking stage
(so not the forward stage's weak servos): (1) the reference's centre of mass accelerated upwards at
+0.58 g there (its pelvis height comes from the feet-on-the-floor geometry alone) where the
measured total GRF says +0.12 g (Newton: a = F/m − g); the geometric COM path differs from the one
the force record implies by 4.3 mm RMS, up to 9 mm; (2) SAP's linear Kelvin–Voigt contact (damping
relaxation time × stiffness = 2000 N·s/m per sphere) jumps by c·v when a sphere lands: the
forefoot, rolling flat at ~0.2 m/s (subject01's foot rotates at 47°/s there too), slaps.
``gait.com_height: recorded_grf`` adds the measured-GRF COM path to the floor rules
(:func:`knee_drake.experiments.gait.recorded_com_height_m`), ``gait.foot_pitch: recorded`` keeps
each loaded foot on subject01's pitch (heel/toe-tip markers; the COM rule alone tilts the foot 2°
past flat and its forefoot slaps, 881 N in one sample), and ``gait_acl`` runs the plant's
``lagged`` contact approximation, which uses the spheres' declared Hunt–Crossley dissipation
(2 s/m: damping proportional to penetration, no force step). The same for the forward direction:
the odometry reference's COM accelerated at +0.46 g where the measured AP force says +0.17 g;
``gait.com_forward: recorded_grf`` puts it on the AP-force path with the loaded feet fixed.
Result then: right first peak 1.36 / 1.36 / 1.19 BW (intact / no aACL / no ACL), rising over
~0.13 s (the last 460 N in 20 ms), second 1.18–1.25 BW, impact 0.59–0.62 BW (was 0.87–0.98),
vertical correlation over the stance 0.89 (was 0.60), RMS 0.15 BW (was 0.30), pelvis-spring work
ratio 0.072–0.077 (was 0.10–0.11), second-strike impact 1.9–2.0 BW (was 5.1, intact).

Round 3 (per-sphere forces against subject01's plates): the left foot unloads over 0.12 s as
subject01's does (within ~70 N); the 20-ms step is the right toe sphere landing while the right
heel keeps its load. The floor rules had placed each loaded foot at the placement penetration
(2 mm) plus its load deflection, i.e. 200 N more per touching sphere than the record (the posed
reference asked 1247 N of the single-stance foot for 860 N); the depth is now the deflection
alone. With it: first peak 1.30 / 1.30 / 1.18 BW, second 1.16 / 1.16 / 1.22, heel strike 12 ms
late (was 32), but impact 1.01 BW and vertical correlation 0.79: the simulated body sits 2–4 mm
below its reference in left single stance (tracking stage too; the 2 mm had hidden it), and the
first peak is 1.36 BW in the short (0.4–1.0 s) run of the same code: not robust
(benchmarks/gait.md, round 3).

**What it does not fix** (reported in every summary): the first peak of intact / no aACL sits at
the top of the 1.1–1.3 BW band (1.30; 1.36 before round 3, 1.36 in the short run) and the right
AP braking peak is −0.37 to −0.40 BW (subject01 −0.14): the toe sphere, 70 mm ahead of the metatarsal heads, takes the forefoot load, because in
the flat posture the metatarsal-head spheres sit 7 mm above the heel–toe line (the medial one
carries at most 37 N). The left stance (revolute knee) peaks 1.57–1.82 / 1.25–1.54 BW. The
simulated cycle lasts 1.39–1.40 s, not 1.235 s: every joint tracks its reference within 0.4°
while the pelvis lists up to 11° and drifts up to 0.12 m laterally: the whole body rolls over the
stance foot's lateral edge (the IK's subtalar angles are locked, 5.17° right and 14.95° left, and
leave the loaded medial forefoot 3–5 mm up). ``gait.subtalar: level_in_stance`` (not used by
``gait_acl``) levels the loaded forefoot: list error 7.9° and lateral drift 74 mm (10.7° and
111 mm without it, both before the forward rule), but the cycle was 1.43 s and the first peak
unchanged (1.37 BW); lowering the metatarsal-head spheres onto the
heel–toe line (tried in the generator, not kept) made it worse (right first peak 1.55 BW alone;
left first peak 2.7 BW with the subtalar rule). The tibia
rotates internally through the stance (to ~17°; nothing in the spherical knee guides axial
rotation, MISSION.md §9), and the terminal-swing rotation is near neutral (2.5° internal), not the
thesis's 22° external.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LogVectorOutput

from knee_drake.data.gait_data import SUBJECT01_MASS_KG
from knee_drake.experiments import gait
from knee_drake.experiments.gait import EVENT_THRESHOLD_N, WALK_DIR, foot_load_weights, read_mot, recorded_events
from knee_drake.config.scenario import read_scenario
from knee_drake.paths import SCENARIOS_DIR
from knee_drake.build.fullbody import DEFAULT_GAINS, add_full_body
from knee_drake.build.knee import knee_plant_config
from knee_drake.data import targets
from knee_drake.errors import KneeDrakeError, SimulationFailed
from knee_drake.experiments import passive_flexion
from knee_drake.experiments.result import ExperimentResult
from knee_drake.model.kinematics import R_from_jcs, jcs_angles
from knee_drake.systems.contact import PER_COMPARTMENT

G = 9.81


class KneeLoads(LeafSystem):
    """The external knee moments of the right leg from the right foot's ground reaction (the
    clinical "external knee adduction moment"): M = sum over the right foot's contact points of
    (p - p_knee) x f, about the knee centre (origin of ``knee_frame``: the Lenhart femur frame of
    the detailed knee, or the tibia_r origin of the revolute), expressed on the tibia's axes
    (x anterior, y superior, z lateral). Right knee: +x = adduction (varus), +y = internal
    rotation, −z = flexion. Segment weight and inertia below the knee are left out (the usual
    GRF-only approximation). If ``reaction_joint`` is given (the revolute knee) also the joint's
    constraint moment on the tibia on the same axes: what a revolute carries that the detailed knee
    must carry with contact, ligaments and muscles. Output: [M_ext (3), M_reaction (3)] N·m."""

    def __init__(self, plant, fullbody, knee_body, tibia_body, reaction_joint=None):
        super().__init__()
        self._plant = plant
        self._feet = {plant.GetBodyByName(n, fullbody.model).index() for n in ("calcn_r", "toes_r")}
        self._iknee = int(knee_body.index())
        self._itib = int(tibia_body.index())
        self._joint = reaction_joint
        self.DeclareAbstractInputPort("contact_results", plant.get_contact_results_output_port().Allocate())
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        if reaction_joint is not None:
            self.DeclareAbstractInputPort("reaction_forces", plant.get_reaction_forces_output_port().Allocate())
            self._X_TJc = reaction_joint.frame_on_child().GetFixedPoseInBodyFrame()
        self.DeclareVectorOutputPort("moments", 6, self._calc)

    def _calc(self, context, output):
        cr = self.get_input_port(0).Eval(context)
        poses = self.get_input_port(1).Eval(context)
        p_knee = poses[self._iknee].translation()
        R_WT = poses[self._itib].rotation()
        m = np.zeros(3)
        for i in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(i)
            f = info.contact_force()
            for body, sign in ((info.bodyB_index(), 1.0), (info.bodyA_index(), -1.0)):
                if body in self._feet:
                    m += np.cross(info.contact_point() - p_knee, sign * f)
        out = np.zeros(6)
        out[:3] = R_WT.inverse().multiply(m)
        if self._joint is not None:
            F = self.get_input_port(2).Eval(context)[int(self._joint.index())]
            # F_CJc_Jc: on the child (tibia) at Jc, on Jc's axes -> tibia axes.
            out[3:] = self._X_TJc.rotation().multiply(F.rotational())
        output.SetFromVector(out)


def knee_loads_instrument(builder, fb, info):
    """``run_tracking`` instrument: logs :class:`KneeLoads` as knee_ext_*/knee_reaction_* columns."""
    plant = fb.plant
    if fb.knee is not None:
        knee_body, tibia, joint = fb.knee.femur, fb.knee.tibia, None
        # the knee centre: the Lenhart femur frame origin
    else:
        tibia = plant.GetBodyByName("tibia_r", fb.model)
        knee_body, joint = tibia, plant.GetJointByName("knee_angle_r", fb.model)
    sys_ = builder.AddNamedSystem("knee_loads", KneeLoads(plant, fb, knee_body, tibia, joint))
    builder.Connect(plant.get_contact_results_output_port(), sys_.get_input_port(0))
    builder.Connect(plant.get_body_poses_output_port(), sys_.get_input_port(1))
    if joint is not None:
        builder.Connect(plant.get_reaction_forces_output_port(), sys_.get_input_port(2))
    log = LogVectorOutput(sys_.get_output_port(0), builder, 0.01)
    cols = ["knee_ext_adduction_moment_N_m", "knee_ext_internal_moment_N_m", "knee_ext_z_moment_N_m",
            "knee_reaction_adduction_N_m", "knee_reaction_internal_N_m", "knee_reaction_z_N_m"]
    return {"knee_loads": (log, cols)}


# ---------------------------------------------------------------------------
# Knee muscles: the lines of action that cross the knee, as LifeMOD-style trained length servos
# ---------------------------------------------------------------------------

#: Muscle lines crossing the right knee, from OpenSim gait2354 (Delp 1990 paths; the unscaled
#: generic model's body frames: femur_r, tibia_r, pelvis, calcn_r; metres): the path point where
#: each line leaves the thigh side and the first one on the shank side, i.e. the segment that
#: spans the knee. Fmax (N) and optimal fibre length (m) are gait2354's. gait2354 lumps muscles:
#: ``bifemlh`` (2700 N) stands for all biarticular hamstrings and ``med_gas`` (2500 N) for both
#: gastrocnemius heads, each on one side only; that would put all hamstring pull lateral and all
#: gastrocnemius pull medial, so each lumped muscle is split by PCSA (Ward et al. 2009: SM 18.4 +
#: ST 4.9 vs BFlh 11.3 cm^2 -> 0.67 medial; MG 21.1 vs LG 9.7 cm^2 -> 0.685 medial) and the other
#: part's insertion/origin is the lumped one mirrored about the tibial/femoral sagittal plane
#: (z -> -z; a stand-in, gait2354 has no medial hamstring or lateral gastrocnemius). The
#: quadriceps (rect_fem + vas_int) acts through the patellar tendon: from its femoral via point
#: at the trochlea to the tibial tuberosity (mean tibial insertion of Lenhart's PT1-6 fibres, in the
#: knee's tibia frame; the patella is a femur-fixed pulley here, an approximation).
#: (name, thigh body, thigh point, shank body, shank point, Fmax, l_opt)
KNEE_MUSCLES = [
    ("quadriceps", "femur_r", (0.0339, -0.403, 0.0037), "knee_tibia", (0.0346, -0.0480, 0.0130), 6169.0, 0.108),
    ("biceps_femoris_lh", "pelvis", (-0.12596, -0.10257, 0.06944), "tibia_r", (-0.0301, -0.036, 0.02943), 0.33 * 2700.0, 0.109),
    ("medial_hamstrings", "pelvis", (-0.12596, -0.10257, 0.06944), "tibia_r", (-0.0301, -0.036, -0.02943), 0.67 * 2700.0, 0.109),
    ("biceps_femoris_sh", "femur_r", (0.005, -0.2111, 0.0234), "tibia_r", (-0.0301, -0.036, 0.02943), 804.0, 0.173),
    ("gracilis", "pelvis", (-0.07401, -0.1187, 0.02794), "tibia_r", (-0.02657, -0.0319, -0.03774), 162.0, 0.352),
    ("sartorius", "femur_r", (-0.003, -0.3568, -0.0421), "tibia_r", (-0.0056, -0.0419, -0.0399), 156.0, 0.52),
    ("tensor_fasciae_latae", "femur_r", (0.0054, -0.4049, 0.0357), "tibia_r", (0.006, -0.0487, 0.0297), 233.0, 0.095),
    ("medial_gastrocnemius", "femur_r", (-0.03, -0.4022, -0.0258), "calcn_r", (0.0, 0.031, -0.0053), 0.685 * 2500.0, 0.09),
    ("lateral_gastrocnemius", "femur_r", (-0.03, -0.4022, 0.0258), "calcn_r", (0.0, 0.031, -0.0053), 0.315 * 2500.0, 0.09),
]

#: Short-range stiffness of active muscle, k = gamma * F / l_opt (Rack & Westbury 1974; Cui et
#: al. 2008 fit gamma ~ 23): the stiffness a contracting muscle offers against a length change.
SHORT_RANGE_GAMMA = 23.0


def knee_muscle_geometry(fb) -> dict:
    """The :data:`KNEE_MUSCLES` lines on this body: thigh points in the knee's femur frame, shank
    points in the knee's tibia frame (m), scaled by the model's length scale; points on the pelvis
    and calcaneus are carried to the femur / tibia at the neutral pose (all coordinates 0): the
    lines act between femur and tibia only (their hip and ankle moments are left to the servos).
    Fmax is scaled by mass_scale^(2/3) (cross-sectional area under the model's uniform scaling),
    l_opt by the length scale."""
    plant = fb.plant
    s = float(fb.data["scaling"]["length_scale"]) if "scaling" in fb.data else _length_scale(fb)
    ctx = plant.CreateDefaultContext()
    fb.set_coordinates(ctx, {n: 0.0 for n in fb.coordinates})
    X_WF = fb.knee.femur.EvalPoseInWorld(ctx)
    X_WT = fb.knee.tibia.EvalPoseInWorld(ctx)
    out = {"names": [], "p_F": [], "p_T": [], "fmax": [], "lopt": []}
    for name, tb, tp, sb, sp, fmax, lopt in KNEE_MUSCLES:
        pt = np.asarray(tp) * s
        X = plant.GetBodyByName(tb, fb.model).EvalPoseInWorld(ctx)
        p_F = X_WF.inverse().multiply(X.multiply(pt))
        if sb == "knee_tibia":
            p_T = np.asarray(sp, float)  # already in the knee's tibia frame (Lenhart data)
        else:
            X = plant.GetBodyByName(sb, fb.model).EvalPoseInWorld(ctx)
            p_T = X_WT.inverse().multiply(X.multiply(np.asarray(sp) * s))
        out["names"].append(name)
        out["p_F"].append(p_F)
        out["p_T"].append(p_T)
        out["fmax"].append(fmax * float(fb.data.get("scaling", {}).get("mass_scale", 1.0)) ** (2.0 / 3.0))
        out["lopt"].append(lopt * s)
    for k in ("p_F", "p_T", "fmax", "lopt"):
        out[k] = np.asarray(out[k], float)
    return out


def _length_scale(fb):
    for key in ("length_scale", "s"):
        if key in fb.data:
            return float(fb.data[key])
    raise KeyError("fullbody model.yaml: no length_scale")


_PASSIVE_PATH_CACHE: dict = {}


def passive_path(knee_config):
    """The knee's passive path: adduction and internal rotation (rad) vs flexion (rad) of the
    **intact** knee from the quasi-static passive-flexion sweep (E1, scenarios/
    passive_flexion_quasistatic.yaml with this knee's anatomy and articular model). The knee
    muscles are "trained" on it: whatever the condition, they act as trained on the normal knee
    (the thesis's §5 explanation of its ACL findings)."""
    import dataclasses

    key = (knee_config.anatomy, knee_config.articular)
    if key not in _PASSIVE_PATH_CACHE:
        sc = read_scenario(SCENARIOS_DIR / "passive_flexion_quasistatic.yaml")
        knee = dataclasses.replace(sc.knee, anatomy=knee_config.anatomy, articular=knee_config.articular)
        output = dataclasses.replace(sc.output, plots=False)
        r = passive_flexion.run(dataclasses.replace(sc, knee=knee, output=output))
        T = r.timeseries
        f = np.radians(T["flexion_deg"])
        order = np.argsort(f)
        f, a, i = f[order], np.radians(T["adduction_deg"])[order], np.radians(T["internal_rotation_deg"])[order]
        keep = np.concatenate([[True], np.diff(f) > 1e-4])
        _PASSIVE_PATH_CACHE[key] = (f[keep], a[keep], i[keep])
    return _PASSIVE_PATH_CACHE[key]


class KneeMuscles(LeafSystem):
    """The muscles crossing the knee as LifeMOD's "trained" muscles: each line (femur point p_F
    -> tibia point p_T) pulls (tension only) with

        F = max(0, T + k (L - L_ref) + c (dL - dL_ref)),   T = a Fmax,  k = gamma T / l_opt,  c = tau k

    T: the co-contraction tone (``a`` = fraction of Fmax); k: the short-range stiffness of the
    active muscle at that force; L_ref: the line's length with the tibia on the knee's passive
    path at the current flexion (same flexion and tibial origin, the intact knee's passive
    adduction and rotation). A length servo on each line, like LifeMOD's trained muscle (which
    reproduces its recorded contraction): the lines do not resist flexion (the knee's flexion
    actuator does) but, being spread medial/lateral and anterior/posterior, they resist varus/valgus
    and axial rotation away from the passive path as co-contracting muscles do (Schipplein &
    Andriacchi 1991: the stance adduction moment needs lateral muscle force to keep the lateral
    condyle loaded). Forces are applied equal and opposite to the knee's femur and tibia.
    Output ``forces`` (N, one per line)."""

    def __init__(self, femur, tibia, geometry, path, tone_fraction, gamma=SHORT_RANGE_GAMMA, tau_s=0.01):
        super().__init__()
        self._f, self._t = femur, tibia
        self._if, self._it = int(femur.index()), int(tibia.index())
        self._pF = geometry["p_F"]
        self._pT = geometry["p_T"]
        # tone_fraction: a number, or (times (s, simulation time), fractions) interpolated in time.
        self._tone = tone_fraction
        self._fmax = geometry["fmax"]
        self._k1 = gamma * geometry["fmax"] / geometry["lopt"]  # stiffness per unit tone fraction
        self._tau = tau_s
        self._path = path
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_spatial)
        self.DeclareVectorOutputPort("forces", len(self._fmax), self._calc_forces)

    def _ref_R(self, R_FT):
        fl = float(jcs_angles(R_FT)[0])
        f, a, i = self._path
        return R_from_jcs(fl, np.interp(fl, f, a), np.interp(fl, f, i))

    def _state(self, context):
        poses = self.get_input_port(0).Eval(context)
        vels = self.get_input_port(1).Eval(context)
        X_WF, X_WT = poses[self._if], poses[self._it]
        V_F, V_T = vels[self._if], vels[self._it]
        X_FT = X_WF.inverse() @ X_WT
        R, p = X_FT.rotation().matrix(), X_FT.translation()
        R_WF = X_WF.rotation().matrix()
        # relative velocities on femur axes
        w_rel = R_WF.T @ (V_T.rotational() - V_F.rotational())
        pT_W = X_WT.translation()
        v_org = R_WF.T @ (V_T.translational() - V_F.translational()
                          - np.cross(V_F.rotational(), pT_W - X_WF.translation()))
        return X_WF, R, p, w_rel, v_org

    def _lengths(self, R, p):
        d = self._pF - (self._pT @ R.T + p)
        return d, np.linalg.norm(d, axis=1)

    def forces(self, context):
        X_WF, R, p, w_rel, v_org = self._state(context)
        # (tension only; see the class docstring)
        d, L = self._lengths(R, p)
        Rr = self._ref_R(R)
        _, Lr = self._lengths(Rr, p)
        # rates by a small step along the current relative motion (finite difference, h = 1 ms)
        h = 1e-3
        W = np.array([[0, -w_rel[2], w_rel[1]], [w_rel[2], 0, -w_rel[0]], [-w_rel[1], w_rel[0], 0]])
        R2 = R + h * W @ R
        u, sv, vt = np.linalg.svd(R2)
        R2 = u @ vt
        p2 = p + h * v_org
        _, L2 = self._lengths(R2, p2)
        _, Lr2 = self._lengths(self._ref_R(R2), p2)
        e, de = L - Lr, ((L2 - L) - (Lr2 - Lr)) / h
        a = self._tone
        if not np.isscalar(a):
            a = float(np.interp(context.get_time(), a[0], a[1]))
        k = a * self._k1
        F = np.maximum(0.0, a * self._fmax + k * e + self._tau * k * de)
        return F, d, L, X_WF

    def _calc_forces(self, context, output):
        output.SetFromVector(self.forces(context)[0])

    def _calc_spatial(self, context, output):
        F, d, L, X_WF = self.forces(context)
        u = d / np.maximum(L, 1e-9)[:, None]  # tibia point -> femur point, femur axes
        f_W = (F[:, None] * u) @ X_WF.rotation().matrix().T
        out = []
        for j in range(len(F)):
            for body, pt, sign in ((self._t, self._pT[j], 1.0), (self._f, self._pF[j], -1.0)):
                s = ExternallyAppliedSpatialForce()
                s.body_index = body.index()
                s.p_BoBq_B = pt
                s.F_Bq_W = SpatialForce(np.zeros(3), sign * f_W[j])
                out.append(s)
        output.set_value(out)


class KneeGaitInstrument:
    """``run_tracking`` instrument for the detailed knee in gait: adds :class:`KneeMuscles` (if
    ``tone_fraction`` > 0) on a spare force input and :class:`KneeLoads`; logs muscle forces
    (``muscle_<name>_N``) and the external knee moments."""

    def __init__(self, tone_fraction, gamma: float = SHORT_RANGE_GAMMA):
        self.tone_fraction = tone_fraction  # number or (times, fractions)
        self.gamma = float(gamma)
        self.num_force_inputs = 1

    def __call__(self, builder, fb, info):
        logs = knee_loads_instrument(builder, fb, info)
        if fb.knee is None:
            return logs
        plant = fb.plant
        geom = knee_muscle_geometry(fb)
        path = passive_path(self._knee_config)
        m = builder.AddNamedSystem("knee_muscles", KneeMuscles(fb.knee.femur, fb.knee.tibia, geom, path,
                                                                self.tone_fraction, self.gamma))
        builder.Connect(plant.get_body_poses_output_port(), m.get_input_port(0))
        builder.Connect(plant.get_body_spatial_velocities_output_port(), m.get_input_port(1))
        builder.Connect(m.get_output_port(0), info["spare_force_inputs"][0])
        logs["knee_muscles"] = (LogVectorOutput(m.get_output_port(1), builder, 0.01),
                                [f"muscle_{n}_N" for n in geom["names"]])
        self.geometry = geom
        return logs

    def for_knee(self, knee_config):
        self._knee_config = knee_config
        return self


def tone_profile(cfg, t0: float, t1: float):
    """Co-contraction tone vs simulation time: ``knee_muscle_tone_swing`` + (stance − swing) × w,
    w = the recorded right vertical GRF / (0.2 × subject01's weight), clipped to [0, 1] (a
    stance indicator that ramps up over the first 20 % BW of loading): the muscles co-contract
    while the recorded foot is loaded, as in normal gait EMG (knee extensors and flexors are
    active from initial contact through mid-stance, little in mid-swing), and replay that timing
    in the forward stage like LifeMOD's trained muscles."""
    t = np.arange(t0, t1 + 1e-9, 0.005)
    w = np.clip(foot_load_weights(cfg, t)[:, 0] / (0.2 * SUBJECT01_MASS_KG * G), 0.0, 1.0)
    a = cfg.knee_muscle_tone_swing + (cfg.knee_muscle_tone_stance - cfg.knee_muscle_tone_swing) * w
    return t - t0, a


# ---------------------------------------------------------------------------
# The E6 runs with the detailed knee: conditions, gait cycle, figures
# ---------------------------------------------------------------------------

def _strikes(t, f, thr=EVENT_THRESHOLD_N):
    on = f > thr
    return t[1:][on[1:] & ~on[:-1]], t[1:][~on[1:] & on[:-1]]


def _peaks(pct, f, stance_end_pct):
    """Vertical GRF peaks on the % cycle axis: impact (0–5 %), first (loading response, 5–35 %)
    and second (push-off, 35 % – toe-off) peaks, N."""
    def mx(a, b):
        m = (pct >= a) & (pct < b)
        return float(np.max(f[m])) if np.any(m) else None

    return {"impact_N": mx(0.0, 5.0), "first_N": mx(5.0, 35.0), "second_N": mx(35.0, stance_end_pct),
            "max_first_half_N": mx(0.0, 35.0)}


def analyse_cycle(table, summary, cfg, events) -> dict:
    """Gait-cycle outputs of one forward run (time series ``table`` of run_tracking): % gait cycle
    from the simulated right heel strike (right GRF > 20 N) normalised by the recorded cycle
    duration (the IK ends at 1.6 s, before the next right strike at 1.85 s, so the simulated window
    holds 0.4-1.6 s = the terminal swing before the strike and the cycle up to ~80 %); GRF peaks,
    GRF correlation with subject01 over the stance; knee kinematics in stance and terminal swing."""
    t = table["trial_time_s"]
    bw = summary["model"]["body_weight_N"]
    T = events["cycle"]["duration_s"]
    st_pct = events["cycle"]["stance_percent"]
    fz, fx = table["grf_right_z_N"], table["grf_right_x_N"]
    hs_sim, to_sim = _strikes(t, fz)
    hs_l, to_l = _strikes(t, table["grf_left_z_N"])
    out = {"recorded_events": events, "simulated_events": {
        "right_heel_strikes_s": [float(x) for x in hs_sim], "right_toe_offs_s": [float(x) for x in to_sim],
        "left_heel_strikes_s": [float(x) for x in hs_l], "left_toe_offs_s": [float(x) for x in to_l]}}
    t_hs = float(hs_sim[0]) if len(hs_sim) else None
    out["heel_strike_delay_s"] = None if t_hs is None else t_hs - events["cycle"]["heel_strike_s"]
    # Acceptance (a): a full simulated right gait cycle = a simulated right heel strike followed
    # by the next one (a strike = right GRF rising through 20 N after >= 0.3 s of swing, so a
    # bounce of the landing foot does not count as a new cycle), all without falling.
    real_hs = [float(h) for h in hs_sim if not any(0 < h - x < 0.3 for x in to_sim)]
    out["full_cycle"] = {"right_heel_strikes_s": real_hs,
                         "walked": len(real_hs) >= 2,
                         "duration_s": (real_hs[1] - real_hs[0]) if len(real_hs) >= 2 else None,
                         "recorded_duration_s": T,
                         "simulated_until_s": float(t[-1])}
    # % cycle axes: simulated (own strike), recorded (recorded strike).
    pct_rec = 100.0 * (t - events["cycle"]["heel_strike_s"]) / T
    table["cycle_percent_recorded"] = pct_rec
    if t_hs is not None:
        pct = 100.0 * (t - t_hs) / T
        table["cycle_percent"] = pct
        to_after = [x for x in to_sim if x > t_hs]
        stance_end = 100.0 * (to_after[0] - t_hs) / T if to_after else None
        out["simulated_stance_percent"] = stance_end
        pk = _peaks(pct, fz, stance_end if stance_end else 100.0 * (t[-1] - t_hs) / T)
        out["grf_vertical_peaks_N"] = pk
        out["grf_vertical_peaks_BW"] = {k: (v / bw if v is not None else None) for k, v in pk.items()}
    # Measured (subject01, 72.6 kg), on its own cycle.
    grf = read_mot(WALK_DIR / cfg.grf_file)
    tm = grf.time
    mpct = 100.0 * (tm - events["cycle"]["heel_strike_s"]) / T
    bw_s = SUBJECT01_MASS_KG * G
    mz, mx_ = grf["ground_force_vy"], grf["ground_force_vx"]
    pk_m = _peaks(mpct, mz, st_pct)
    out["measured_grf_vertical_peaks_N"] = pk_m
    out["measured_grf_vertical_peaks_BW"] = {k: (v / bw_s if v is not None else None) for k, v in pk_m.items()}
    out["grf_per_foot"] = _per_foot_peaks(t, table, bw, grf, bw_s)
    if t_hs is not None:
        grid = np.arange(0.0, st_pct, 0.5)
        sim_z = np.interp(grid, pct, fz / bw, left=np.nan, right=np.nan)
        sim_x = np.interp(grid, pct, fx / bw, left=np.nan, right=np.nan)
        mea_z = np.interp(grid, mpct, mz / bw_s)
        mea_x = np.interp(grid, mpct, mx_ / bw_s)
        ok = np.isfinite(sim_z)
        out["grf_stance_correlation"] = {
            "vertical": float(np.corrcoef(sim_z[ok], mea_z[ok])[0, 1]) if ok.sum() > 3 else None,
            "anteroposterior": float(np.corrcoef(sim_x[ok], mea_x[ok])[0, 1]) if ok.sum() > 3 else None,
            "rms_vertical_BW": float(np.sqrt(np.mean((sim_z[ok] - mea_z[ok]) ** 2))) if ok.any() else None,
            "window_percent": [0.0, float(st_pct)], "note": "each curve on its own right heel strike, in BW"}
    # Knee kinematics: recorded timing (the joints follow the recorded trajectories).
    if "knee_r_flexion_deg" in table:
        stance = (t >= events["cycle"]["heel_strike_s"]) & (t <= (events["cycle"]["toe_off_s"] or t[-1]))
        if t_hs is not None:
            to_after = [x for x in to_sim if x > t_hs]
            stance_sim = (t >= t_hs) & (t <= (to_after[0] if to_after else t[-1]))
        else:
            stance_sim = stance
        sw0 = max([x for x in events["right"]["toe_offs_s"] if x < events["cycle"]["heel_strike_s"]], default=t[0])
        sw1 = events["cycle"]["heel_strike_s"]
        k0 = sw1 - 0.1 * (sw1 - sw0)
        term = (t >= k0) & (t < sw1)
        add = table["knee_r_adduction_deg"]
        out["knee"] = {
            "stance_window_s": [float(t[stance_sim][0]), float(t[stance_sim][-1])] if stance_sim.any() else None,
            "stance_adduction_range_deg": [float(add[stance_sim].min()), float(add[stance_sim].max())] if stance_sim.any() else None,
            "stance_internal_rotation_range_deg": [float(table["knee_r_internal_rotation_deg"][stance_sim].min()),
                                                   float(table["knee_r_internal_rotation_deg"][stance_sim].max())] if stance_sim.any() else None,
            "stance_anterior_translation_range_mm": [float(table["knee_r_ref_anterior_mm"][stance_sim].min()),
                                                     float(table["knee_r_ref_anterior_mm"][stance_sim].max())] if stance_sim.any() else None,
            "terminal_swing": {
                "window_s": [float(k0), float(sw1)],
                "definition": "last 10 % of the recorded right swing before the recorded heel strike",
                "flexion_deg": float(np.mean(table["knee_r_flexion_deg"][term])) if term.any() else None,
                "ant_translation_mm": float(np.mean(table["knee_r_ref_anterior_mm"][term])) if term.any() else None,
                "internal_rotation_deg": float(np.mean(table["knee_r_internal_rotation_deg"][term])) if term.any() else None},
        }
        for key, col in (("peak_contact_medial_N", "contact_medial_N"), ("peak_contact_lateral_N", "contact_lateral_N"),
                         ("peak_ext_adduction_moment_N_m", "knee_ext_adduction_moment_N_m")):
            if col in table and stance_sim.any():
                out["knee"][key] = float(np.max(table[col][stance_sim]))
        if "contact_medial_N" in table and stance_sim.any():
            tot = table["contact_medial_N"] + table["contact_lateral_N"]
            out["knee"]["peak_contact_total_BW"] = float(np.max(tot[stance_sim]) / bw)
            if "cycle_percent" in table:
                late = stance_sim & (table["cycle_percent"] >= 5.0)
                if late.any():
                    out["knee"]["peak_contact_total_after_impact_BW"] = float(np.max(tot[late]) / bw)
            out["knee"]["lateral_liftoff_fraction_of_stance"] = float(np.mean(table["contact_lateral_N"][stance_sim] < 1.0))
        mus = [c for c in table if c.startswith("muscle_")]
        if mus:
            out["knee"]["peak_muscle_force_N"] = {c[7:-2]: float(np.max(table[c])) for c in mus}
        ligs = [c for c in table if c.startswith("force_") and c.endswith("_N")]
        if ligs and stance_sim.any():
            out["knee"]["peak_stance_ligament_force_N"] = {c[6:-2]: float(np.max(table[c][stance_sim])) for c in ligs}
    return out


def _stance_peaks(t, fz, fx, t_on, t_off):
    """Vertical peaks (first / second half of the stance [t_on, t_off]) and AP extremes (braking =
    most negative, propulsion = most positive) of one foot's GRF, N."""
    m = (t >= t_on) & (t <= t_off)
    if m.sum() < 4:
        return None
    mid = t_on + 0.5 * (t_off - t_on)
    a, b = m & (t < mid), m & (t >= mid)
    return {"stance_s": [float(t_on), float(t_off)],
            "vertical_first_N": float(np.max(fz[a])), "vertical_second_N": float(np.max(fz[b])),
            "ap_braking_N": float(np.min(fx[m])), "ap_propulsion_N": float(np.max(fx[m]))}


def _per_foot_peaks(t, table, bw, grf, bw_s):
    """Per-foot GRF peaks of the first complete simulated stance of each foot (strike to toe-off,
    20 N) beside subject01's first complete stance of that foot in the recording (N and BW):
    vertical peak in each half of the stance, AP braking (most negative) and propulsive (most
    positive) force."""
    out = {}
    for side, sim_col, mz, mx in (("right", "right", "ground_force_vy", "ground_force_vx"),
                                  ("left", "left", "1_ground_force_vy", "1_ground_force_vx")):
        fz, fx = table[f"grf_{sim_col}_z_N"], table[f"grf_{sim_col}_x_N"]
        hs, to = _strikes(t, fz)
        hs_m, to_m = _strikes(grf.time, grf[mz])
        row = {}
        for label, (h, o, tt, z, x, w) in (("model", (hs, to, t, fz, fx, bw)),
                                           ("measured", (hs_m, to_m, grf.time, grf[mz], grf[mx], bw_s))):
            # (a "strike" within 50 ms of the start is the model being set on the ground)
            pair = next(((float(a), float(min(b for b in o if b > a))) for a in h
                         if a > tt[0] + 0.05 and any(b > a for b in o)), None)
            pk = _stance_peaks(tt, z, x, *pair) if pair else None
            if pk is not None:
                pk.update({f"{k[:-2]}_BW": v / w for k, v in list(pk.items()) if k.endswith("_N")})
            row[label] = pk
        out[side] = row
    return out


def _with_condition(scenario, condition):
    import dataclasses

    lig = dataclasses.replace(scenario.knee.ligaments, condition=condition)
    return dataclasses.replace(scenario, knee=dataclasses.replace(scenario.knee, ligaments=lig))


def run(scenario, progress=None):
    """E6 with the detailed right knee: for each ``gait.conditions`` entry (default: the knee
    section's condition) the LifeMOD two-stage run (``gait.mode`` forward: tracking stage with stiff
    joint servos, then forward dynamics with the recorded torques + weak servos; ``tracking``: the
    first stage only), the knee muscles (:class:`KneeMuscles`) present in both stages, then the
    gait-cycle analysis. A condition whose run fails (the model falls) is reported as such."""
    import time

    cfg = scenario.gait
    if cfg.right_knee != "detailed":
        raise KneeDrakeError("gait.conditions / gait.knee_muscle_tone_*: need gait.right_knee = detailed")
    if cfg.mode not in ("tracking", "forward"):
        raise KneeDrakeError("gait.conditions: gait.mode must be tracking or forward")
    conditions = list(cfg.conditions) or [scenario.knee.ligaments.condition]
    events = recorded_events(cfg)
    t0, t1 = cfg.start_s, cfg.start_s + cfg.duration_s
    tone = tone_profile(cfg, t0, t1)
    runs, tables, walls = {}, {}, {}
    n = len(conditions)
    for k, cond in enumerate(conditions):
        sc = _with_condition(scenario, cond)
        inst = KneeGaitInstrument(tone if (cfg.knee_muscle_tone_stance or cfg.knee_muscle_tone_swing) else 0.0,
                                  cfg.knee_muscle_gamma).for_knee(sc.knee)
        sub = (lambda f, m, k=k: progress((k + f) / n, f"{cond}: {m}")) if progress is not None else None
        w0 = time.perf_counter()
        try:
            if cfg.mode == "forward":
                r = gait.run_forward(sc, sub, instrument=inst)
            else:
                r = gait.run_tracking(sc, sub, instrument=inst)
        except SimulationFailed as e:
            runs[cond] = {"completed": False, "failure": str(e)}
            walls[cond] = {"total": time.perf_counter() - w0}
            continue
        wall = time.perf_counter() - w0
        s = r.summary
        cyc = analyse_cycle(r.timeseries, s, cfg, events)
        T = r.timeseries
        tilt_err = np.abs(T["pelvis_tilt_deg"] - T["pelvis_tilt_ref_deg"])
        walls[cond] = {"total": wall, **(s.get("wall_time_s") or {})}
        runs[cond] = {
            "completed": True,
            "simulated_s": float(cfg.duration_s),
            "simulated_fraction_of_cycle": float(cfg.duration_s / events["cycle"]["duration_s"]),
            "reference": gait.reference_motion_description(cfg),
            "rms_tracking_error_deg": s["rms_tracking_error"]["joints_deg"],
            "max_pelvis_tilt_error_deg": float(np.max(tilt_err)),
            "pelvis_marker": s["pelvis_marker"], "inverse_stage": s.get("inverse_stage"),
            "min_pelvis_height_m": float(np.min(T["pelvis_ty_m"])) if "pelvis_ty_m" in T else None,
            **cyc}
        tables[cond] = T
    first = next((c for c in conditions if runs[c]["completed"]), None)
    summary = {"experiment": "gait", "mode": f"{cfg.mode} (detailed right knee, conditions)",
               "conditions": conditions, "runs": runs,
               "knee_muscles": {"tone_stance_fraction_of_Fmax": cfg.knee_muscle_tone_stance,
                                "tone_swing_fraction_of_Fmax": cfg.knee_muscle_tone_swing,
                                "short_range_gamma": cfg.knee_muscle_gamma,
                                "lines": [m[0] for m in KNEE_MUSCLES]},
               "comparisons": _comparisons(runs),
               # wall-clock seconds per condition and stage (not a result: not in the regression)
               "wall_time_s": walls}
    timeseries = {}
    if first is not None:
        n_ = len(tables[first]["time_s"])
        timeseries["time_s"] = tables[first]["time_s"]
        timeseries["trial_time_s"] = tables[first]["trial_time_s"]
        keep = ("cycle_percent", "grf_right_z_N", "grf_right_x_N", "grf_left_z_N", "knee_r_flexion_deg",
                "knee_r_adduction_deg", "knee_r_internal_rotation_deg", "knee_r_ref_anterior_mm", "contact_medial_N",
                "contact_lateral_N", "knee_ext_adduction_moment_N_m", "force_aACL_N", "force_pACL_N", "force_LCL_N",
                "pelvis_tilt_deg", "pelvis_ty_m", "pelvis_ty_ref_m", "grf_left_x_N")
        for c, T in tables.items():
            for col in keep:
                if col in T and len(T[col]) == n_:
                    timeseries[f"{c}_{col}"] = T[col]
        timeseries["measured_grf_right_z_N"] = tables[first]["measured_grf_right_z_N"]
    figures = _figures(tables, runs, cfg, events) if scenario.output.plots and tables else {}
    return ExperimentResult(timeseries=timeseries, summary=summary, figures=figures)


def _comparisons(runs):
    rows = _comparison_rows(runs)
    for r in rows:
        r["quantity"] = f"[{r['condition']}] {r['quantity']}"
    return rows


def _comparison_rows(runs):
    rows = []
    for cond, r in runs.items():
        if not r.get("completed") or "grf_vertical_peaks_BW" not in r:
            continue
        model = {"intact": "intact", "no_aacl": "no_aacl"}.get(cond)
        pk = r["grf_vertical_peaks_BW"]
        rows.append(dict(targets.compare("e6_grf_peak1_BW", pk["max_first_half_N"], model=model), condition=cond))
        rows.append(dict(targets.compare("e6_grf_peak2_BW", pk["second_N"], model=model), condition=cond))
        knee = r.get("knee", {})
        ts = knee.get("terminal_swing", {})
        if cond in ("intact", "no_aacl") and ts:
            key = "e6_terminal_swing_ant_translation" + ("_no_aacl" if cond == "no_aacl" else "")
            rows.append(dict(targets.compare(key, ts["ant_translation_mm"]), condition=cond))
            rows.append(dict(targets.compare("e6_terminal_swing_external_rotation", -ts["internal_rotation_deg"],
                                             model=model), condition=cond))
        if knee.get("stance_adduction_range_deg"):
            rows.append(dict(targets.compare("e6_stance_adduction_max_abs",
                                             max(abs(x) for x in knee["stance_adduction_range_deg"])), condition=cond))
        if knee.get("peak_contact_total_after_impact_BW") is not None:
            rows.append(dict(targets.compare("e6_knee_contact_peak_BW", knee["peak_contact_total_after_impact_BW"]),
                             condition=cond))
    return rows


def _figures(tables, runs, cfg, events):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}
    grf = read_mot(WALK_DIR / cfg.grf_file)
    T = events["cycle"]["duration_s"]
    mpct = 100.0 * (grf.time - events["cycle"]["heel_strike_s"]) / T
    mm = (mpct >= -20) & (mpct <= 100)
    bw_s = SUBJECT01_MASS_KG * G
    # Figs 4.15-4.18: vertical and AP GRF vs % gait cycle, per condition.
    fig, ax = plt.subplots(2, 1, figsize=(8, 7), sharex=True)
    ax[0].plot(mpct[mm], grf["ground_force_vy"][mm] / bw_s, "k--", label="subject01 (measured)")
    ax[1].plot(mpct[mm], grf["ground_force_vx"][mm] / bw_s, "k--", label="subject01 (measured)")
    for c, tab in tables.items():
        if "cycle_percent" not in tab:
            continue
        bw = 80.0 * G
        ax[0].plot(tab["cycle_percent"], tab["grf_right_z_N"] / bw, label=f"model, {c}")
        ax[1].plot(tab["cycle_percent"], tab["grf_right_x_N"] / bw, label=f"model, {c}")
    ax[0].axhspan(1.1, 1.3, color="g", alpha=0.1, label="normal peak band 1.1-1.3 BW")
    ax[0].set_ylabel("right vertical GRF (BW)")
    ax[1].set_ylabel("right AP GRF (BW)")
    ax[1].set_xlabel("% gait cycle (right heel strike = 0; model on its own strike)")
    ax[0].legend(fontsize=8)
    fig.suptitle("E6 right-foot GRF (thesis Figs 4.15-4.18)")
    figs["grf_vs_cycle"] = fig
    # Figs 4.19-4.21: flexion, anterior translation, internal/external rotation vs % cycle.
    for stem, col, label, title in (
            ("knee_flexion_vs_cycle", "knee_r_flexion_deg", "flexion (deg)", "Knee flexion (cf. Fig 4.19)"),
            ("tibial_translation_vs_cycle", "knee_r_ref_anterior_mm", "anterior translation of the pACL point (mm)",
             "Tibial anterior translation (cf. Fig 4.20)"),
            ("tibial_rotation_vs_cycle", "knee_r_internal_rotation_deg", "internal (+) / external (-) rotation (deg)",
             "Tibial rotation (cf. Fig 4.21)"),
            ("knee_adduction_vs_cycle", "knee_r_adduction_deg", "adduction (+, varus) (deg)", "Knee ab/adduction")):
        f, a = plt.subplots(figsize=(8, 4))
        for c, tab in tables.items():
            if col in tab:
                a.plot(tab["cycle_percent_recorded"], tab[col], label=c)
        a.axvline(0.0, color="k", lw=0.5)
        ts0 = 100.0 * (runs[next(iter(tables))]["knee"]["terminal_swing"]["window_s"][0]
                       - events["cycle"]["heel_strike_s"]) / T
        a.axvspan(ts0, 0.0, color="0.8", alpha=0.5, label="terminal swing")
        if events["cycle"]["stance_percent"]:
            a.axvline(events["cycle"]["stance_percent"], color="k", ls=":", lw=0.8, label="recorded toe-off")
        a.set_xlabel("% gait cycle (recorded right heel strike = 0; before 0: the preceding swing)")
        a.set_ylabel(label)
        a.set_title(title)
        a.legend(fontsize=8)
        figs[stem] = f
    # Knee loads in stance.
    f, axs = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    for c, tab in tables.items():
        if "contact_medial_N" not in tab:
            continue
        x = tab["cycle_percent_recorded"]
        axs[0].plot(x, tab["contact_medial_N"], label=f"medial, {c}")
        axs[0].plot(x, tab["contact_lateral_N"], "--", label=f"lateral, {c}")
        if "knee_ext_adduction_moment_N_m" in tab:
            axs[1].plot(x, tab["knee_ext_adduction_moment_N_m"], label=c)
        for lig in ("aACL", "pACL", "LCL", "aMCL"):
            if f"force_{lig}_N" in tab:
                axs[2].plot(x, tab[f"force_{lig}_N"], label=f"{lig}, {c}")
    axs[0].set_ylabel("TF contact (N)")
    axs[1].set_ylabel("external knee adduction moment (N·m)")
    axs[2].set_ylabel("ligament force (N)")
    axs[2].set_xlabel("% gait cycle (recorded right heel strike = 0)")
    for a in axs:
        a.legend(fontsize=7, ncol=2)
    f.suptitle("Detailed knee loads in gait")
    figs["knee_loads_vs_cycle"] = f
    return figs


def run_standing(scenario, progress=None):
    """Standing (thesis Fig 3.18) with the detailed right knee: the posture of
    :func:`knee_drake.experiments.gait.standing_posture` (knee at 0° JCS flexion, the five other
    knee coordinates free from the MRI pose), every body joint held by its servo, the knee's
    flexion by its explicit servo, and the knee muscles at the low tone ``knee_muscle_tone_swing``
    (quiet standing needs little co-contraction); 0 = a passive knee apart from the flexion servo.
    Holds when the pelvis height stays within ``standing_band_mm``; the summary adds the knee's
    secondary motion and contact forces."""
    from pydrake.systems.framework import DiagramBuilder

    cfg = scenario.gait
    builder = DiagramBuilder()
    fb = add_full_body(builder, knee_plant_config(scenario.plant_config, scenario.knee.articular),
                       gain_scale=cfg.gain_scale, right_knee=scenario.knee, num_extra_force_inputs=1)
    plant = fb.plant
    pose = gait.hold_standing_posture(builder, fb, cfg)
    kp = cfg.gain_scale * DEFAULT_GAINS["knee"][0]
    tgrid = np.array([0.0, cfg.standing_duration_s + 1.0])
    servo = builder.AddNamedSystem("knee_flexion_servo", gait.KneeFlexionServo(
        plant, fb.index["knee_angle_r"][0], fb.index["knee_angle_r"][1], tgrid,
        -np.full(2, pose["knee_angle_r"]), kp, cfg.knee_servo_kd_over_kp_s * kp))
    builder.Connect(plant.get_state_output_port(), servo.get_input_port(0))
    builder.Connect(servo.get_output_port(0), plant.get_applied_generalized_force_input_port())
    tone = cfg.knee_muscle_tone_swing
    # (tone 0: the muscle system applies zero forces; it still fills the force input.)
    geom = knee_muscle_geometry(fb)
    m = builder.AddNamedSystem("knee_muscles", KneeMuscles(fb.knee.femur, fb.knee.tibia, geom,
                                                            passive_path(scenario.knee), tone, cfg.knee_muscle_gamma))
    builder.Connect(plant.get_body_poses_output_port(), m.get_input_port(0))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), m.get_input_port(1))
    builder.Connect(m.get_output_port(0), fb.knee.spare_force_inputs[0])
    period = scenario.output.sample_period_s
    log_x = LogVectorOutput(plant.get_state_output_port(), builder, period)
    log_f = gait.log_foot_forces(builder, fb, period)
    log_c = LogVectorOutput(fb.knee.contact_reporter.get_output_port(), builder, period)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    fb.init_context(pc)
    fb.set_coordinates(pc, pose)
    gait._simulate(diagram, context, fb, cfg.standing_duration_s, scenario, progress, "standing (detailed knee)")
    times = log_x.FindLog(context).sample_times()
    X = log_x.FindLog(context).data().T
    Fg = log_f.FindLog(context).data().T
    C = log_c.FindLog(context).data().T
    pelvis = plant.GetBodyByName("pelvis", fb.model)
    ctx = plant.CreateDefaultContext()
    nq = plant.num_positions()
    zp, ang = [], []
    for x in X:
        plant.SetPositions(ctx, x[:nq])
        zp.append(pelvis.EvalPoseInWorld(ctx).translation()[2])
        ang.append(np.degrees(fb.knee.jcs(ctx)))
    zp, ang = np.array(zp), np.array(ang)

    table = {"time_s": times, "pelvis_height_m": zp, "grf_right_z_N": Fg[:, 2], "grf_left_z_N": Fg[:, 5],
             "knee_r_flexion_deg": ang[:, 0], "knee_r_adduction_deg": ang[:, 1],
             "knee_r_internal_rotation_deg": ang[:, 2],
             "contact_medial_N": C[:, 0], "contact_lateral_N": C[:, PER_COMPARTMENT]}
    dev = float(np.max(np.abs(zp - zp[0])))
    mass = fb.mass_kg(pc)
    tail = times >= times[-1] - 0.5
    summary = {"experiment": "gait", "mode": "standing (detailed right knee)",
               "duration_s": float(times[-1]), "pelvis_height_max_deviation_mm": 1e3 * dev,
               "band_mm": cfg.standing_band_mm, "holds": bool(dev <= 1e-3 * cfg.standing_band_mm),
               "knee_muscle_tone": tone, "body_weight_N": mass * G,
               "grf_right_end_N": float(np.mean(Fg[tail, 2])), "grf_left_end_N": float(np.mean(Fg[tail, 5])),
               "knee_end_deg": {"flexion": float(ang[-1, 0]), "adduction": float(ang[-1, 1]),
                                "internal_rotation": float(ang[-1, 2])},
               "knee_adduction_range_deg": [float(ang[:, 1].min()), float(ang[:, 1].max())],
               "knee_internal_rotation_range_deg": [float(ang[:, 2].min()), float(ang[:, 2].max())],
               "contact_end_N": {"medial": float(np.mean(C[tail, 0])), "lateral": float(np.mean(C[tail, PER_COMPARTMENT]))},
               "comparisons": []}
    figures = {}
    if scenario.output.plots:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(3, 1, figsize=(7, 8), sharex=True)
        ax[0].plot(times, 1e3 * (zp - zp[0]))
        ax[0].set_ylabel("pelvis height change (mm)")
        ax[1].plot(times, ang[:, 1], label="adduction")
        ax[1].plot(times, ang[:, 2], label="internal rotation")
        ax[1].set_ylabel("knee (deg)")
        ax[1].legend()
        ax[2].plot(times, table["contact_medial_N"], label="medial")
        ax[2].plot(times, table["contact_lateral_N"], label="lateral")
        ax[2].set_ylabel("TF contact (N)")
        ax[2].set_xlabel("time (s)")
        ax[2].legend()
        fig.suptitle("Standing with the detailed right knee")
        figures["standing_detailed_knee"] = fig
    return ExperimentResult(timeseries=table, summary=summary, figures=figures)
