"""E4/E5 clinical laxity tests: anterior drawer, Lachman, rotational drawer, posterior drawer.

The rig (thesis §3.3.2.1, Fig 3.17; MISSION.md §2 E4/E5, §3 "drawer")
-----------------------------------------------------------------------
- Femur fixed horizontal (supine, as in every knee-only experiment), tibia 6-DOF.
- **How the knee is held at the test angle.** The thesis restrained the foot with a ground-fixed
  link in contact with the tibia. Two rigs: the foot hold (``drawer.restraint: foot``, below),
  which the battery ``scenarios/drawer_anterior.yaml`` uses, and the config default
  (``drawer.restraint: flexion``, ``scenarios/drawer_anterior_flexion.yaml``) that holds the
  *flexion coordinate only*
  (:class:`knee_drake.systems.loading.FlexionDriver`, a stiff PD torque about the femoral flexion axis); the
  other five coordinates (ab/adduction, internal rotation, three translations) are free. Why: a
  foot link pinned to the ground would also restrain rotation and translation in amounts set by
  an arbitrary contact geometry (and would carry part of the drawer load), whereas a clinical
  examiner holds the leg at an angle and lets the tibia translate and rotate; the flexion hold
  only supplies the flexion moment of the applied load and gravity (reported as the "rig" group
  of the force balance: it is a pure moment about the flexion axis, no force). Measured cost of
  that choice: under the 100 N load the tibia rotates 6-21° internally (intact) and 25-32° (no
  ACL), and the rotation carries the reference point forward; ``restraint: foot`` below is the
  thesis's protocol and holds the rotation to < 0.3°.
- **Why the battery holds the foot** (measured, full protocol, spherical Lenhart knee; thesis
  0.9/3.2/2.9/2.1 mm intact, 5.1/9.0/7.3/8.1 mm no ACL at 0/30/60/90°): flexion rig intact
  4.3/8.9/6.5/1.8 mm, no ACL 23.4/23.1/20.4/15.7 mm (increase 13.8-19.2 mm, all four outside the
  0-7 mm band), coupled internal rotation 6-31°; foot hold intact 2.3/8.4/5.4/1.1 mm (3 of 4 in
  the 0-6 mm band), no ACL 12.1/12.9/9.8/6.0 mm (increase 9.8/4.5/4.4/4.8 mm, 3 of 4 in the
  band), rotation < 0.25°. Besides being the examiner's and the thesis's hold, it is the rig in
  which the sectioning protocol is well posed: with the flexion rig the free tibial rotation
  makes the displacement-controlled state differ from the force-controlled one (the intact knee
  driven to its own 100 N translation needs 75 N at 30° and 110 N at 90°, short protocol); with
  the foot held it needs 100.0-100.3 N. Most of the remaining 30° excess is the leg's weight
  (below).
- **Gravity and the 30° laxity.** Supine with the femur horizontal, the shank's weight has a
  posterior component at 30° that the knee carries at rest: the tibia sags onto the PCL (aPCL
  31 N before the load), and the drawer first lifts it out of the sag. With the weight carried
  by the examiner (``support_limb_weight: true``) the foot-held battery reads intact
  1.4/4.0/3.7/1.0 mm and no ACL 11.6/15.6/8.8/7.9 mm (increase 10.2/11.6/5.1/6.9 mm). The
  default keeps gravity, as the thesis's ADAMS model did.
- **The foot hold** (``drawer.restraint: foot``; the thesis's protocol). The thesis held the foot
  with "a rigid link fixed to the ground ... in front of the tibia and a contact force ... between
  tibia and the link" (§3.3.2.1, Fig 3.17); clinically the examiner sits on the patient's forefoot
  with the foot in neutral rotation (§2, Fig 2.32). Holding the foot restrains the *distal* tibia
  (the ankle cannot move, the foot cannot turn), while the proximal tibia is free to translate
  and the knee takes whatever rotation the ankle's position allows. We model it with Drake's
  ``LinearBushingRollPitchYaw`` between a ground-fixed frame and the ankle
  (:class:`FootHold`):

  * *Where*: the ankle is a point on the tibial long axis (through the tibia's centre of mass,
    x = 6 mm in ``tibia_proximal_r``) at ``ANKLE_OVER_COM`` x the COM's distance below the tibia
    origin: 2.303 x 173.1 mm = 398.8 mm. The ratio is the repository's own full-body model
    (``sdf/fullbody/fullbody.sdf``, gait2354 scaled): knee→ankle 461.2 mm, tibia COM 200.3 mm
    below the knee (Winter's shank COM at 0.433 of the segment length). ``foot_ankle_distance_mm``
    overrides it.
  * *How stiff*: 1e5 N/m in translation (``foot_stiffness_N_per_m``): under the 100 N drawer the
    ankle moves < 1 mm, i.e. the foot is held, with an explicit-stable step (the tibia's
    effective mass at the ankle about the knee is ~1.2 kg: ω√(k/m) = 290 rad/s, ω·dt = 0.29 at
    1 ms). About the tibial long axis 1440 N·m/rad (``foot_axial_stiffness_N_m_per_rad``): the same
    contact stiffness acting at the forefoot, ~0.12 m in front of the long axis (1e5 x 0.12²) —
    the examiner sits on the forefoot, which is what stops the foot turning (ω·dt = 0.52 on the
    tibia's 0.0053 kg·m² axial inertia). Zero stiffness in the two other rotations: the ankle is a
    ball for flexion and ab/adduction, which the hold restrains only through the ankle point's
    position (they are damped, ``FOOT_FREE_ROTATION_DAMPING_N_M_S_PER_RAD``, as the flexion rig
    was: no moment at rest). Damping ~0.7 critical (``FOOT_FORCE_DAMPING_N_S_PER_M``,
    ``FOOT_TORQUE_DAMPING_N_M_S_PER_RAD``). ``foot_hold_long_axis: false`` frees the ankle along
    the tibial long axis (only the thesis's "link in front of the tibia" then, plus sideways).
    None of these values were tuned to the thesis's results.
  * *Orientation of the bushing frames*: C (on the tibia) has its x along the tibial lateral axis
    (roll ≈ flexion), y along the anterior axis (pitch ≈ ab/adduction) and z along the long axis
    (yaw = axial rotation, the only stiff angle; the gimbal-lock pitch ±90° is never approached).
  * *When* (design choice (b) of the brief, plus a pose parameter): the bushing is built with
    zero stiffness and its ground frame A is a world ``FixedOffsetFrame``. The knee settles at
    the test angle with the flexion rig (and, for a rotational drawer, with the axial torque
    applied and the tibia let to rotate); then, in the context, A's pose is set to the ankle
    frame's settled pose (``SetPoseInParentFrame``), so the tie starts unstretched, its stiffness
    and damping are switched on, and the flexion rig is released (``free``). The knee settles again
    for ``foot_settle_s`` under the hold (gravity's flexion moment moves from the rig to the
    ankle: ~0.1 mm) before the unloaded reference is taken. The axial torque of a rotational
    drawer stays applied: the tibia is locked at its rotated pose and then drawn forward.
  * The bushing's wrench on the tibia is the group ``foot`` of the force balance; the rig's group
    is then zero (released).
- **The load** (:class:`knee_drake.systems.loading.TibialLoad`): a force at the tibial tuberosity along
  the tibia's own anterior axis (tibia +x; −x for a posterior drawer), moving with the tibia,
  ramped 0 → ``load_N`` over ``ramp_s`` and held for ``hold_s``; optionally first an axial torque
  about the tibial long axis (rotational drawer, + = internal).
- **The tuberosity** is the mean tibial insertion of the six Lenhart patellar-tendon fibres
  PT1–PT6 (``sdf/<anatomy>/ligament_fibres.csv``): (34.9, −48.2, 13.5) mm in ``tibia_proximal_r``
  for lenhart2015, the most anterior bony prominence of the tibia mesh at that height (the mesh's
  anterior surface reaches x = 36.5 mm at y = −48 mm). It lies ~30 mm below the plateau
  (cartilage top y ≈ −18 mm), not the thesis's "about 5 cm" of its own anatomy; the point is a
  scenario field (``drawer.load_point_mm``). With the flexion held by the rig, the height of the
  point changes the flexion moment the rig supplies, not the drawer translation to first order.
- **Gravity** acts as in the supine set-up (the thesis's ADAMS model had it too); with
  ``support_limb_weight: true`` the examiner/table carries the leg weight instead.

Procedure per sub-test (condition × axial torque × flexion angle)
------------------------------------------------------------------
1. Settle at 0° (``settle_s``), flexion held, five DOF free (static equilibrium).
2. Move quasi-statically 0° → test angle at ``flexion_rate_deg_per_s``; settle ``settle_s``.
3. Rotational drawer only: ramp the axial torque in over ``torque_ramp_s``, hold as long again.
3b. Foot hold only: tie the ankle to the ground at its pose now, release the flexion rig, settle
   ``foot_settle_s``.
4. Record the unloaded reference pose (mean of the last 0.1 s).
5. Ramp the load 0 → ``load_N`` over ``ramp_s``; hold ``hold_s``; the loaded state is the mean of
   the last 0.1 s of the hold. ``bidirectional`` (Lachman / KT-1000): then ramp to −``load_N``
   over 2 ``ramp_s`` and hold again.

Anterior translation = displacement of the reference point (tibial pACL attachment) between the
unloaded and loaded states, measured along the tibia's anterior axis at the unloaded pose (the
direction of the drawer; equal to the JCS floating axis to within the ab/adduction angle). The
change of its anterior coordinate on the *femur's* axes (MISSION.md §5, E1's convention) is also
reported (``translation_femur_axes_mm``), but it is not the drawer measure: at 90° flexion the
femur's anterior axis is perpendicular to the tibia's, so it reads ~0 whatever the tibia does. Also:
the load–displacement curve over the ramp, the coupled internal-rotation change, every bundle's
force, contact forces, each bundle's share of the load and the tibia's force balance at the hold.

``drawer.sectioning`` adds displacement-controlled sub-tests after the force-controlled ones
(Butler et al.'s sequential sectioning: :mod:`knee_drake.experiments.sectioning`); the summary's
``sectioning`` holds the ACL's share of the restraining force per angle beside Butler's value.

Rotational drawer at 90° (E5, thesis Fig 4.14): why the thesis's order is not reproduced
------------------------------------------------------------------------------------------
The thesis (§4.3, §5): a "200 N" rotational force at the tibial COM, applied first until the
tibia had rotated "as much as it could (around 30°)", then 100 N anterior; no-ACL translation
lower in internal (PCL tighter), higher in external rotation (PCL slack; +2.1 mm over neutral).
A force at the COM has no moment about the long axis (the COM lies on it), so we apply a torque;
±5 N·m rotates the no-ACL tibia +37.8° / −14.7° (both rigs settle to the same pre-load pose).
Measured (no ACL, 90°, full protocol; translation of the pACL point along the drawer axis):

================  ===============  =============  ================  ===================
rig               neutral          internal +5    external −5       order
================  ===============  =============  ================  ===================
flexion rig       15.7 mm          2.6 mm         8.8 mm            int < ext < neutral
foot hold         6.0 mm           2.6 mm         2.0 mm            ext < int < neutral
================  ===============  =============  ================  ===================

* *The measure.* From the neutral unloaded pose instead of the rotated one, the pre-rotation
  itself moves the point +10.4 mm (internal) / −6.1 mm (external) along that axis: foot
  hold 11.5 / 6.0 / −4.2 mm (internal / neutral / external); the order flips but is still not
  the thesis's. Both are reported (``findings.rotational``: ``from_neutral_pose_mm``).
* *The magnitude.* Foot hold at +3 N·m (33.9° internal, near the thesis's ~30°) 3.1 mm, at
  −15 N·m (−24° external) 1.4 mm: more external rotation restrains the drawer more, not less.
* *Which structures.* The no-ACL neutral drawer at 90° is restrained by the deep MCL alone (dMCL
  156 N, 91 % of the restraint; the PCL carries ~0 N, the contact 0 N): in this model the PCL
  does not resist an anterior drawer at all, so its slackening in external rotation cannot
  loosen it. External rotation winds up the medial complex (dMCL 218 N, APL 50 N at −5 N·m;
  420 N / 256 N at −15 N·m; both compartments in contact); internal rotation tightens the LCL
  (161 N), oMCL and the medial contact (220 N). With the dMCL removed as well, external rotation
  still restrains most (neutral 11.1, internal 7.0, external 0.5 mm: the superficial MCL, 216 N,
  takes over). This is the medial restraint behind the Slocum test (an anterior drawer in
  external rotation stays small while the medial structures are intact), i.e. the
  thesis's order needs a knee in which the PCL, not the MCL complex, is the secondary anterior
  restraint. The flexion rig shows the other cause of a loose neutral case: with the tibia free
  to rotate, the neutral drawer couples 25.5° of internal rotation, the pre-rotated cases
  (already near their rotation limit) 1.0° / 8.2°. Nothing here is a rig artefact to fix; the
  scenario keeps ±5 N·m (the torque commonly used in in-vitro rotatory laxity testing).
"""

from __future__ import annotations

import copy
import csv
import time

import numpy as np

from knee_drake.data import targets
from knee_drake.data.anatomy import load_anatomy
from knee_drake.build.equilibrium import balance_of, tibia_wrenches
from knee_drake.errors import SimulationFailed
from knee_drake.model.ligaments import CONDITIONS, lenhart_group, ligament_set
from knee_drake.systems.loading import FlexionSchedule, LoadProfile, TibialLoad
from knee_drake.experiments.result import ExperimentResult
from knee_drake.build.simulation import build_knee_sim, logged, simulate, timeseries_table
from knee_drake.experiments.sectioning import DisplacementDrawer, share_summary
from knee_drake.build.simulation import knee_kinematics
from knee_drake.errors import KneeDrakeError
from knee_drake.experiments.sectioning import BUTLER_ACL_SHARE

#: Lenhart fibres whose tibial insertions define the tibial tuberosity.
TUBEROSITY_FIBRES = ("PT1", "PT2", "PT3", "PT4", "PT5", "PT6")
#: Averaging window of the unloaded and loaded states (s).
AVERAGE_WINDOW_S = 0.1
#: A state counts as settled when the reference point moves less than this (mm) and the tibia
#: rotates less than this (deg) within the averaging window.
SETTLED_MM = 0.1
SETTLED_DEG = 0.5
#: Thesis values (MISSION.md §6) for the comparisons of the anterior-drawer battery.
THESIS_ANGLES = (0.0, 30.0, 60.0, 90.0)
THESIS_TRANSLATION_MM = {"intact": (0.9, 3.2, 2.9, 2.1), "no_acl": (5.1, 9.0, 7.3, 8.1)}
CONDITION_CODES = {name: i for i, name in enumerate(CONDITIONS)}
#: Foot hold: the ankle's distance below the knee over the tibia COM's, from the repository's
#: full-body model (sdf/fullbody/fullbody.sdf, gait2354 scaled): tibia_r at z = 0.519258 m,
#: talus_r at z = 0.0580148 m (knee→ankle 0.4612432 m), tibia COM 0.200265 m below the knee.
ANKLE_OVER_COM = (0.519258 - 0.0580148) / 0.200265
#: Foot hold damping, ~0.7 of critical: translation on the ~1.2 kg effective mass of the tibia at
#: the ankle (2 x 0.7 x sqrt(1e5 x 1.2) ≈ 490), rotation on the 0.0053 kg·m² axial inertia
#: (2 x 0.7 x sqrt(1440 x 0.0053) ≈ 3.9). Both well inside the explicit limit at a 1 ms step.
FOOT_FORCE_DAMPING_N_S_PER_M = 500.0
FOOT_TORQUE_DAMPING_N_M_S_PER_RAD = 4.0
#: Foot hold: viscous damping (no stiffness) of the two free ankle rotations (flexion, ab/adduction),
#: the flexion rig's own damping (loading.DEFAULT_KD_N_M_S_PER_RAD): with the rig released the
#: knee's rotation about the held ankle is otherwise damped only by the joint and the ligaments and
#: settles slowly. It exerts no moment at rest, so it does not change the static results.
FOOT_FREE_ROTATION_DAMPING_N_M_S_PER_RAD = 40.0
#: Rotation of the bushing frame C in the tibia frame: C x = tibia z (lateral; roll ≈ flexion),
#: C y = tibia x (anterior; pitch ≈ ab/adduction), C z = tibia y (long axis; yaw = axial rotation).
R_TIBIA_FOOT = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])


def ankle_point_m(tibia, distance_m: float | None = None) -> np.ndarray:
    """The ankle in the tibia frame (m): on the long axis (the tibia COM's x and z) at
    ``distance_m`` below the tibia origin (default ``ANKLE_OVER_COM`` x the COM's depth)."""
    com = np.asarray(tibia.default_com(), dtype=float).reshape(3)
    d = float(distance_m) if distance_m else ANKLE_OVER_COM * abs(com[1])
    return np.array([com[0], -d, com[2]])


class FootHold:
    """The thesis's foot hold: a ``LinearBushingRollPitchYaw`` from a ground-fixed frame to the
    ankle (see the module docstring). Built disengaged (zero stiffness); :meth:`engage` places
    the ground frame at the ankle's current pose and switches the stiffness on."""

    def __init__(self, cfg):
        self.distance_m = 1e-3 * float(cfg.foot_ankle_distance_mm) if cfg.foot_ankle_distance_mm else None
        self.k_force = float(cfg.foot_stiffness_N_per_m)
        self.k_axial = float(cfg.foot_axial_stiffness_N_m_per_rad)
        self.hold_long_axis = bool(cfg.foot_hold_long_axis)
        self.bushing = self.frame_ground = self.frame_ankle = self.point_T = None
        self.engaged_at_s = None

    def add(self, plant, femur, tibia):
        """``before_finalize`` hook of :func:`knee_drake.build.knee.add_knee`."""
        from pydrake.math import RigidTransform, RotationMatrix
        from pydrake.multibody.tree import FixedOffsetFrame, LinearBushingRollPitchYaw

        self.point_T = ankle_point_m(tibia, self.distance_m)
        X_TC = RigidTransform(RotationMatrix(R_TIBIA_FOOT), self.point_T)
        self.frame_ankle = plant.AddFrame(FixedOffsetFrame("foot_ankle", tibia.body_frame(), X_TC))
        self.frame_ground = plant.AddFrame(FixedOffsetFrame("foot_ground", plant.world_frame(), RigidTransform()))
        z = np.zeros(3)
        self.bushing = plant.AddForceElement(LinearBushingRollPitchYaw(self.frame_ground, self.frame_ankle, z, z, z, z))

    def engage(self, plant, plant_context, X_WA=None):
        """Tie the ankle to the ground where it is now (the bushing starts unstretched), or at the
        world pose ``X_WA`` (RigidTransform; sequential sectioning: where the intact knee's ankle
        was tied, the specimen staying clamped while a ligament is cut)."""
        X_WC = self.frame_ankle.CalcPoseInWorld(plant_context) if X_WA is None else X_WA
        self.frame_ground.SetPoseInParentFrame(plant_context, X_WC)
        axes = np.array([1.0, 1.0, 1.0 if self.hold_long_axis else 0.0])  # C z = the tibial long axis
        self.bushing.SetForceStiffnessConstants(plant_context, self.k_force * axes)
        self.bushing.SetForceDampingConstants(plant_context, FOOT_FORCE_DAMPING_N_S_PER_M * axes)
        self.bushing.SetTorqueStiffnessConstants(plant_context, np.array([0.0, 0.0, self.k_axial]))
        self.bushing.SetTorqueDampingConstants(plant_context, np.array(
            [FOOT_FREE_ROTATION_DAMPING_N_M_S_PER_RAD, FOOT_FREE_ROTATION_DAMPING_N_M_S_PER_RAD,
             FOOT_TORQUE_DAMPING_N_M_S_PER_RAD]))
        self.engaged_at_s = float(plant_context.get_time())
        return X_WC

    def wrench_on_tibia_W(self, plant, plant_context, origin_W):
        """(force N, moment about ``origin_W`` N·m) of the bushing on the tibia, world."""
        F_C_C = self.bushing.CalcBushingSpatialForceOnFrameC(plant_context)
        X_WC = self.frame_ankle.CalcPoseInWorld(plant_context)
        R = X_WC.rotation().matrix()
        f = R @ F_C_C.translational()
        m = R @ F_C_C.rotational() + np.cross(X_WC.translation() - origin_W, f)
        return f, m

    def ankle_displacement_m(self, plant, plant_context) -> float:
        """How far the ankle is from where it was tied (m)."""
        X_WA = self.frame_ground.CalcPoseInWorld(plant_context)
        X_WC = self.frame_ankle.CalcPoseInWorld(plant_context)
        return float(np.linalg.norm(X_WC.translation() - X_WA.translation()))


def tuberosity_point_m(anatomy) -> np.ndarray:
    """The tibial tuberosity in the tibia frame (m): mean tibial insertion of PT1–PT6."""
    path = anatomy.folder / "ligament_fibres.csv"
    pts = []
    if path.is_file():
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row["name"] in TUBEROSITY_FIBRES:
                    pts.append([float(row[f"tibia_{a}_mm"]) for a in "xyz"])
    if len(pts) != len(TUBEROSITY_FIBRES):
        raise KneeDrakeError(f"drawer.load_point_mm: anatomy {anatomy.name!r} has no patellar-tendon "
                             f"fibres {', '.join(TUBEROSITY_FIBRES)} in {path.name}; give the point explicitly")
    return 1e-3 * np.mean(np.array(pts), axis=0)


def torques_of(cfg) -> list[float]:
    return [float(t) for t in cfg.axial_torques_N_m] or [float(cfg.axial_torque_N_m)]


def subtests(cfg) -> list[dict]:
    """Every sub-test of a drawer config, in run order."""
    out = []
    for cond in cfg.conditions:
        for tq in torques_of(cfg):
            for flex in cfg.flexion_deg:
                out.append({"test": len(out), "condition": cond, "axial_torque_N_m": tq, "flexion_deg": float(flex)})
    return out


def protocol(cfg, flexion_deg: float, torque_N_m: float) -> dict:
    """Phase end times (s) of one sub-test, its flexion schedule and load profiles."""
    sign = 1.0 if cfg.direction == "anterior" else -1.0
    target = np.radians(flexion_deg)
    rate = np.radians(cfg.flexion_rate_deg_per_s) * (1.0 if target >= 0 else -1.0)
    t0 = cfg.settle_s
    t_at = t0 + abs(target / rate) if target else t0
    t_settled = t_at + cfg.settle_s
    t_foot = t_settled + (2.0 * cfg.torque_ramp_s if torque_N_m else 0.0)
    foot = getattr(cfg, "restraint", "flexion") == "foot"
    t_ref = t_foot + (cfg.foot_settle_s if foot else 0.0)
    t_loaded = t_ref + cfg.ramp_s
    t_hold = t_loaded + cfg.hold_s
    knots = [(0.0, 0.0), (t_ref, 0.0), (t_loaded, sign * cfg.load_N), (t_hold, sign * cfg.load_N)]
    t_end = t_hold
    t_rev = t_rev_hold = None
    if cfg.bidirectional:
        t_rev = t_hold + 2.0 * cfg.ramp_s
        t_rev_hold = t_rev + cfg.hold_s
        knots += [(t_rev, -sign * cfg.load_N), (t_rev_hold, -sign * cfg.load_N)]
        t_end = t_rev_hold
    phases = [(t0, "hold", 0.0)]
    if target:
        phases.append((t_at, "ramp", (0.0, rate, target)))
    if foot:  # the foot hold takes over at t_foot: the flexion rig lets go
        phases += [(t_foot, "hold", target), (t_end, "free", None)]
    else:
        phases.append((t_end, "hold", target))
    torque = LoadProfile([(0.0, 0.0), (t_settled, 0.0), (t_settled + cfg.torque_ramp_s, torque_N_m)])
    f = lambda x: None if x is None else float(x)  # noqa: E731 - plain floats for the JSON summary
    return {"t_at": f(t_at), "t_settled": f(t_settled), "t_foot": f(t_foot) if foot else None, "t_ref": f(t_ref), "t_loaded": f(t_loaded),
            "t_hold": f(t_hold), "t_reverse": f(t_rev), "t_reverse_hold": f(t_rev_hold), "t_end": f(t_end), "sign": sign,
            "schedule": FlexionSchedule(phases), "force": LoadProfile(knots), "torque": torque}


def _scenario_for(scenario, condition: str):
    """The scenario of one sub-test: ``condition`` (drawer.conditions / drawer.sectioning) and the
    scenario's ligament edits, without the edits of bundles that condition removes.

    The rule (README "Parameter studies"): a sub-test's condition wins. An edit (graft, rescale,
    offset, removal) whose every element the condition removes is not applied there — the
    sub-test measures the knee *without* that bundle, e.g. the sectioning sub-test of a grafted
    knee cuts the graft and so measures the graft's share. Returns ``(scenario, not_applied)``,
    ``not_applied`` = ``["ligaments.edits[i] (bundle X)", ...]``, which the sub-test's summary row
    records as ``edits_not_applied``."""
    s = copy.deepcopy(scenario)
    s.knee.ligaments.condition = condition
    edits = list(s.knee.ligaments.edits)
    if not edits or not CONDITIONS.get(condition):
        return s, []
    elements, groups = ligament_set(load_anatomy(s.knee.anatomy), s.knee.ligaments.set)
    names = {b.name for b in elements}

    def members(name):
        return {name} if name in names else set(groups.get(name, ()))

    removed = set().union(*(members(n) for n in CONDITIONS[condition]))
    kept, not_applied = [], []
    for i, e in enumerate(edits):
        m = members(e.bundle)
        if m and m <= removed:
            not_applied.append(f"ligaments.edits[{i}] (bundle {e.bundle})")
        else:
            kept.append(e)
    s.knee.ligaments.edits = kept
    return s, not_applied


def _bundle_restraint(knee, X_FT_R, X_FT_p, forces, direction_F) -> np.ndarray:
    """Component of each bundle's force on the tibia opposing a load along ``direction_F``
    (femur frame), N. Tension pulls the tibial attachment towards the femoral one."""
    out = np.zeros(len(knee.bundles))
    for j, b in enumerate(knee.bundles):
        p_b = X_FT_p + X_FT_R @ b.p_b_m
        u = b.p_a_m - p_b
        n = np.linalg.norm(u)
        if n > 0:
            out[j] = -forces[j] * float(u @ direction_F) / n
    return out


def run_subtest(scenario, test: dict, progress=None) -> dict:
    """One sub-test: returns {"table": timeseries, "row": summary row}."""
    cfg = scenario.drawer
    sc, edits_not_applied = _scenario_for(scenario, test["condition"])
    pr = protocol(cfg, test["flexion_deg"], test["axial_torque_N_m"])
    handles = {}
    displacement = test.get("control", "force") == "displacement"

    def extra(builder, knee):
        from pydrake.systems.primitives import LogVectorOutput

        point = (np.asarray(cfg.load_point_mm, dtype=float) * 1e-3 if cfg.load_point_mm
                 else tuberosity_point_m(knee.anatomy))
        if displacement:  # sequential sectioning: the servo drives the load point to d0
            load = builder.AddNamedSystem("tibial_load", DisplacementDrawer(
                knee.plant, knee.tibia, point, knee.plant.time_step(), sign=pr["sign"],
                weight_support=cfg.support_limb_weight))
            builder.Connect(knee.plant.get_body_spatial_velocities_output_port(),
                            load.get_body_spatial_velocities_input_port())
        else:
            load = builder.AddNamedSystem("tibial_load", TibialLoad(
                knee.plant, knee.tibia, point, direction_T=(1.0, 0.0, 0.0), force_profile=pr["force"],
                torque_profile=pr["torque"], weight_support=cfg.support_limb_weight))
        builder.Connect(knee.plant.get_body_poses_output_port(), load.get_body_poses_input_port())
        builder.Connect(load.GetOutputPort("spatial_forces"), knee.spare_force_inputs[0])
        handles["load"] = load
        handles["point"] = point
        return {"load": LogVectorOutput(load.GetOutputPort("load"), builder, sc.output.sample_period_s)}

    wall0 = time.perf_counter()
    foot = FootHold(cfg) if getattr(cfg, "restraint", "flexion") == "foot" else None
    sim = build_knee_sim(sc, schedule=pr["schedule"], extra_systems=extra, num_extra_force_inputs=1,
                         before_finalize=foot.add if foot is not None else None)
    sim.extra["foot_hold"] = foot
    knee = sim.knee
    context = sim.diagram.CreateDefaultContext()
    knee.set_jcs(knee.plant.GetMyMutableContextFromRoot(context))

    def report(f, label):
        if progress is not None:
            progress(min(1.0, f), label)

    label = (f"{test['condition']} {test['flexion_deg']:g}°"
             + (f" torque {test['axial_torque_N_m']:+g} N·m" if test["axial_torque_N_m"] else ""))
    total = pr["t_end"]

    def run_to(t_end, what):
        t_start = context.get_time()
        span = t_end - t_start
        if span <= 0:
            return
        simulate(sim, context, span, sc.simulator_config,
                 progress=lambda f, _: report((t_start + f * span) / total, f"{label}: {what}"))

    foot_info = None
    try:
        if foot is not None:
            run_to(pr["t_foot"], "to the angle, settle")
            pc = knee.plant.GetMyMutableContextFromRoot(context)
            zero_ankle = (test.get("zero") or {}).get("ankle_X_W")
            X_WA = foot.engage(knee.plant, pc, None if zero_ankle is None else _pose(zero_ankle))
            ir_at_engage = float(np.degrees(knee.jcs(pc)[2]))
            foot_info = {"engaged_at_s": foot.engaged_at_s, "ankle_point_T_mm": (1e3 * foot.point_T).tolist(),
                         "ankle_W_mm": (1e3 * X_WA.translation()).tolist(),
                         "ankle_X_W": X_WA.GetAsMatrix4().tolist(),
                         "internal_rotation_at_engage_deg": ir_at_engage}
            run_to(pr["t_ref"], "foot held, settle")
        else:
            run_to(pr["t_ref"], "to the angle, settle")
        pc = knee.plant.GetMyContextFromRoot(context)
        X_WT_ref = knee.tibia.EvalPoseInWorld(pc)
        zero_here = {"load_point_W_m": X_WT_ref.multiply(np.asarray(handles["point"])).tolist(),
                     "anterior_axis_W": X_WT_ref.rotation().matrix()[:, 0].tolist()}
        servo_start = None
        if displacement:  # the servo's zero: the intact knee's unloaded pose, or this knee's own
            zero = test.get("zero") or {}
            d_end = pr["sign"] * 1e-3 * float(test["target_translation_mm"])
            servo_start = handles["load"].engage(
                handles["load"].GetMyMutableContextFromRoot(context), X_WT_ref, d_end, pr["t_ref"], pr["t_loaded"],
                p0_W=zero.get("load_point_W_m"),
                n_W=None if zero.get("anterior_axis_W") is None else pr["sign"] * np.asarray(zero["anterior_axis_W"]))
        unloaded_eq = _balance(sim, context, handles["load"])
        if foot_info is not None:
            foot_info["ankle_displacement_unloaded_mm"] = 1e3 * foot.ankle_displacement_m(
                knee.plant, knee.plant.GetMyContextFromRoot(context))
        run_to(pr["t_hold"], "load and hold")
        loaded_eq = _balance(sim, context, handles["load"])
        servo_at_hold = (handles["load"].displacement_m(handles["load"].GetMyContextFromRoot(context))
                         if displacement else None)
        if foot_info is not None:
            foot_info["ankle_displacement_loaded_mm"] = 1e3 * foot.ankle_displacement_m(
                knee.plant, knee.plant.GetMyContextFromRoot(context))
        v_loaded = float(np.max(np.abs(knee.plant.GetVelocities(knee.plant.GetMyContextFromRoot(context)))))
        reverse_eq = None
        if cfg.bidirectional:
            run_to(pr["t_end"], "reverse load and hold")
            reverse_eq = _balance(sim, context, handles["load"])
    except SimulationFailed as e:
        times, logs = logged(sim, context)
        raise SimulationFailed(f"drawer sub-test {test['test']} ({label}): {e}",
                               partial=timeseries_table(sim, times, logs)) from None
    times, logs = logged(sim, context)
    table = timeseries_table(sim, times, logs)
    table["load_N"] = logs["load"][:, 0]
    table["axial_torque_N_m"] = logs["load"][:, 1]
    wall = time.perf_counter() - wall0

    t = table["time_s"]

    def window(t_end):
        return (t > t_end - AVERAGE_WINDOW_S - 1e-9) & (t <= t_end + 1e-9)

    def mean_at(col, t_end):
        return float(np.mean(table[col][window(t_end)]))

    w_ref, w_load = window(pr["t_ref"]), window(pr["t_hold"])

    _, R, p = knee_kinematics(knee, logs["state"])
    # Translation of the reference point (tibial pACL attachment) along the tibia's anterior axis
    # at the unloaded reference pose (the drawer's own direction; the JCS floating axis to within
    # the ab/adduction angle). On the femur's anterior axis (MISSION.md §5, E1's convention) a
    # drawer at 90° would read ~cos 90° = 0 of it, so that column is kept only as a secondary one.
    ref_T = knee.anatomy.reference_point_m
    p_ref_F = p + R @ ref_T
    R_ref = _mean_rotation(R[w_ref])
    axes_ref = R_ref  # columns: tibial x (anterior), y (proximal), z (lateral) on femur axes
    d_ref = p_ref_F - p_ref_F[w_ref].mean(axis=0)
    tib = 1e3 * d_ref @ axes_ref  # (n,3): anterior, proximal, lateral along the reference tibia axes
    table["translation_mm"] = tib[:, 0]
    table["translation_tibial_proximal_mm"] = tib[:, 1]
    table["translation_tibial_lateral_mm"] = tib[:, 2]
    # The load point's own translation along the same axis: the displacement a sectioning test
    # (knee_drake.experiments.sectioning) holds.
    p_load_F = p + R @ np.asarray(handles["point"])
    table["translation_load_point_mm"] = 1e3 * (p_load_F - p_load_F[w_ref].mean(axis=0)) @ axes_ref[:, 0]
    ref_ant = mean_at("ref_anterior_mm", pr["t_ref"])
    table["translation_femur_axes_mm"] = table["ref_anterior_mm"] - ref_ant
    names = knee.ligaments.bundle_names
    translation = mean_at("translation_mm", pr["t_hold"])
    ir_change = mean_at("internal_rotation_deg", pr["t_hold"]) - mean_at("internal_rotation_deg", pr["t_ref"])

    # Load sharing: change (loaded − unloaded) of each bundle's force component opposing the load.

    def restraint(mask):
        R_m, p_m = R[mask].mean(axis=0), p[mask].mean(axis=0)  # small-motion mean of the window
        d_F = R_m @ np.array([pr["sign"], 0.0, 0.0])
        f = logs["force"][mask].mean(axis=0)
        return _bundle_restraint(knee, R_m, p_m, f, d_F)

    # The load the shares are taken of: the applied load, or in a displacement-controlled test
    # the servo's restraining force at the hold (in the load direction).
    load_N = pr["sign"] * mean_at("load_N", pr["t_hold"]) if displacement else float(cfg.load_N)
    d_restraint = restraint(w_load) - restraint(w_ref)
    share = {n: float(d_restraint[j] / load_N) if load_N else None for j, n in enumerate(names)}
    foot_share = None
    if foot_info is not None and load_N:
        # Share of the load the foot hold takes: change of the ankle tie's force component opposing
        # the applied load (world), over the load (the rest is carried at the knee).
        g_l, g_u = loaded_eq["groups"], unloaded_eq["groups"]
        d_applied = np.subtract(g_l["applied"]["force_N"], g_u["applied"]["force_N"])
        u = d_applied / max(np.linalg.norm(d_applied), 1e-12)
        foot_share = float(-np.subtract(g_l["foot"]["force_N"], g_u["foot"]["force_N"]) @ u / load_N)
        foot_info["load_share"] = foot_share
    # bundles12 names, or the Lenhart fibres of the lenhart_fibres set (ACLam1.., PCLpm1..)
    acl = [n for n in names if n in ("aACL", "pACL") or lenhart_group(n) in ("ACLam", "ACLpl")]
    pcl = [n for n in names if n in ("aPCL", "pPCL") or lenhart_group(n) in ("PCLal", "PCLpm")]
    ramp = (t >= pr["t_ref"] - 1e-9) & (t <= pr["t_loaded"] + 1e-9)
    curve_idx = np.nonzero((t >= pr["t_ref"] - 1e-9) & (t <= pr["t_end"] + 1e-9))[0]
    step = max(1, len(curve_idx) // 40)
    curve_idx = curve_idx[::step]
    row = {
        **test,
        "condition_code": CONDITION_CODES.get(test["condition"], -1),
        "direction": cfg.direction,
        "control": "displacement" if displacement else "force",
        "load_N": load_N,
        "load_point_mm": (1e3 * np.asarray(handles["point"])).tolist(),
        "translation_mm": translation,
        "load_point_translation_mm": mean_at("translation_load_point_mm", pr["t_hold"]),
        "translation_in_load_direction_mm": pr["sign"] * translation,
        "translation_femur_anterior_axis_mm": mean_at("translation_femur_axes_mm", pr["t_hold"]),
        "translation_tibial_axes_mm": {"anterior": translation,
                                       "proximal": mean_at("translation_tibial_proximal_mm", pr["t_hold"]),
                                       "lateral": mean_at("translation_tibial_lateral_mm", pr["t_hold"])},
        "internal_rotation_change_deg": ir_change,
        # The reference point unloaded / loaded and the drawer axis at the unloaded pose, femur
        # frame (mm, unit): a rotational drawer's translation from the *neutral* pose is taken
        # from these (summarise).
        "ref_point_F_mm": {"unloaded": (1e3 * p_ref_F[w_ref].mean(axis=0)).tolist(),
                           "loaded": (1e3 * p_ref_F[w_load].mean(axis=0)).tolist()},
        "anterior_axis_F": axes_ref[:, 0].tolist(),
        "adduction_change_deg": mean_at("adduction_deg", pr["t_hold"]) - mean_at("adduction_deg", pr["t_ref"]),
        "unloaded": {k: mean_at(k, pr["t_ref"]) for k in ("flexion_deg", "adduction_deg", "internal_rotation_deg",
                                                           "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm")},
        "loaded": {k: mean_at(k, pr["t_hold"]) for k in ("flexion_deg", "adduction_deg", "internal_rotation_deg",
                                                          "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm")},
        "bundle_forces_N": {n: mean_at(f"force_{n}_N", pr["t_hold"]) for n in names},
        "bundle_forces_unloaded_N": {n: mean_at(f"force_{n}_N", pr["t_ref"]) for n in names},
        "contact_N": {c: mean_at(f"contact_{c}_N", pr["t_hold"]) for c in ("medial", "lateral")},
        "contact_unloaded_N": {c: mean_at(f"contact_{c}_N", pr["t_ref"]) for c in ("medial", "lateral")},
        "load_share_fraction": share,
        "acl_load_share": float(sum(share[n] for n in acl)) if acl else 0.0,
        "pcl_load_share": float(sum(share[n] for n in pcl)) if pcl else 0.0,
        "foot_load_share": foot_share,
        "translation_peak_mm": float(np.max(pr["sign"] * table["translation_mm"][ramp | w_load]) * pr["sign"]),
        "max_speed_at_hold": v_loaded,
        # Peak-to-peak motion inside the averaging windows: how static the two states are.
        "drift_unloaded_mm": float(np.ptp(table["translation_mm"][w_ref])),
        "drift_loaded_mm": float(np.ptp(table["translation_mm"][w_load])),
        "drift_loaded_internal_rotation_deg": float(np.ptp(table["internal_rotation_deg"][w_load])),
        "settled": bool(np.ptp(table["translation_mm"][w_load]) < SETTLED_MM
                        and np.ptp(table["translation_mm"][w_ref]) < SETTLED_MM
                        and np.ptp(table["internal_rotation_deg"][w_load]) < SETTLED_DEG),
        "equilibrium_unloaded": unloaded_eq,
        "equilibrium_loaded": loaded_eq,
        "load_displacement": {"load_N": table["load_N"][curve_idx].tolist(),
                              "translation_mm": table["translation_mm"][curve_idx].tolist()},
        "restraint": "foot" if foot is not None else "flexion",
        "foot_hold": foot_info,
        "t_reference_s": pr["t_ref"],
        "t_loaded_s": pr["t_loaded"],
        "t_end_s": pr["t_end"],
    }
    row["edits_not_applied"] = edits_not_applied  # the condition removes their bundles
    row["zero_W"] = zero_here  # where a sectioning test of this knee would measure from
    if displacement:
        row["target_translation_mm"] = float(test["target_translation_mm"])
        row["restraining_force_N"] = load_N
        row["sectioning_zero"] = "intact" if test.get("zero") else "own"
        # Displacement from the servo's zero (mm, + = load direction): at engage (how far this
        # knee's rest lies from the zero) and at the hold (= the target).
        row["servo_displacement_start_mm"] = 1e3 * servo_start
        row["servo_displacement_at_hold_mm"] = 1e3 * servo_at_hold
    if reverse_eq is not None:
        rev = mean_at("translation_mm", pr["t_end"])
        row["reverse_translation_mm"] = rev
        row["total_ap_laxity_mm"] = abs(translation - rev)
        row["equilibrium_reverse"] = reverse_eq
        row["bundle_forces_reverse_N"] = {n: mean_at(f"force_{n}_N", pr["t_end"]) for n in names}
    n = len(t)
    table["test"] = np.full(n, float(test["test"]))
    table["condition_code"] = np.full(n, float(row["condition_code"]))
    table["test_flexion_deg"] = np.full(n, test["flexion_deg"])
    table["test_axial_torque_N_m"] = np.full(n, test["axial_torque_N_m"])
    return {"table": table, "row": row, "bundles": names, "wall_time_s": wall}


def _pose(matrix4):
    """RigidTransform from a 4x4 nested list (a pose stored in a summary row)."""
    from pydrake.math import RigidTransform

    return RigidTransform(np.asarray(matrix4, dtype=float))


def _mean_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation nearest to the mean of a few nearby rotation matrices (SVD projection)."""
    U, _, Vt = np.linalg.svd(np.mean(R, axis=0))
    M = U @ Vt
    if np.linalg.det(M) < 0:
        U[:, -1] *= -1
        M = U @ Vt
    return M


def _balance(sim, context, load_system) -> dict:
    """Force balance on the tibia (world; moments about the tibia origin) with the applied hand
    load (and weight support) as the group ``applied`` and, with the foot hold, the ankle
    bushing's wrench as the group ``foot``."""
    w = tibia_wrenches(sim, context)
    knee = sim.knee
    pc = knee.plant.GetMyContextFromRoot(context)
    o = knee.tibia.EvalPoseInWorld(pc).translation()
    lctx = load_system.GetMyContextFromRoot(context)
    f, tau, p = load_system.wrench_W(lctx)
    fa, ma = f.copy(), tau + np.cross(p - o, f)
    sup = load_system.support_wrench_W(lctx)
    if sup is not None:
        fa = fa + sup[0]
        ma = ma + np.cross(sup[1] - o, sup[0])
    w["applied"] = (fa, ma)
    foot = sim.extra.get("foot_hold")
    if foot is not None:  # the ankle tie (zero before it is engaged)
        w["foot"] = foot.wrench_on_tibia_W(knee.plant, pc, o)
    return balance_of(w)


def _concat(tables: list[dict], all_bundles: list[str]) -> dict:
    """One table from the sub-tests' tables; a bundle absent from a sub-test (removed) has force 0
    and NaN strain/length there."""
    cols = []
    for t in tables:
        for k in t:
            if k not in cols:
                cols.append(k)
    out = {}
    for k in cols:
        parts = []
        for t in tables:
            n = len(t["time_s"])
            if k in t:
                parts.append(np.asarray(t[k], dtype=float))
            else:
                parts.append(np.zeros(n) if k.startswith("force_") else np.full(n, np.nan))
        out[k] = np.concatenate(parts)
    lead = ["test", "condition_code", "test_flexion_deg", "test_axial_torque_N_m", "time_s", "load_N",
            "axial_torque_N_m", "translation_mm", "translation_femur_axes_mm"]
    return {k: out[k] for k in lead + [c for c in cols if c not in lead]}


def sectioning_subtests(cfg, force_rows: list[dict], first_index: int) -> list[dict]:
    """The displacement-controlled sub-tests of ``drawer.sectioning``: per angle and listed knee,
    the target = the load point's translation in the intact knee's neutral force test there."""
    out = []
    for flex in (cfg.flexion_deg if cfg.sectioning else ()):
        ref = _find(force_rows, "intact", float(flex))
        zero = None
        if cfg.sectioning_zero == "intact":  # Butler: the same origin, the specimen stays clamped
            zero = dict(ref["zero_W"])
            if ref.get("foot_hold"):
                zero["ankle_X_W"] = ref["foot_hold"]["ankle_X_W"]
        for cond in cfg.sectioning:
            out.append({"test": first_index + len(out), "condition": cond, "axial_torque_N_m": 0.0,
                        "flexion_deg": float(flex), "control": "displacement",
                        "target_translation_mm": ref["load_point_translation_mm"], "zero": zero})
    return out


def run(scenario, progress=None, meshcat=None) -> ExperimentResult:
    """Run every sub-test of ``scenario.drawer`` (conditions × axial torques × angles)."""
    cfg = scenario.drawer
    tests = subtests(cfg)
    results = []
    wall0 = time.perf_counter()
    for i, test in enumerate(tests):
        def sub_progress(f, msg, i=i):
            if progress is not None:
                progress((i + f) / len(tests), f"sub-test {i + 1}/{len(tests)}: {msg}")
        results.append(run_subtest(scenario, test, sub_progress))
    # Sequential sectioning: the listed knees driven to the intact knee's translation at load_N.
    n_force = len(results)
    sect_tests = sectioning_subtests(cfg, [r["row"] for r in results], n_force)
    for k, test in enumerate(sect_tests):
        def sub_progress(f, msg, k=k):
            if progress is not None:
                progress(1.0, f"sectioning {k + 1}/{len(sect_tests)}: {msg}")
        results.append(run_subtest(scenario, test, sub_progress))
    wall = time.perf_counter() - wall0
    all_bundles = []
    for r in results:
        for n in r["bundles"]:
            if n not in all_bundles:
                all_bundles.append(n)
    table = _concat([r["table"] for r in results], all_bundles)
    rows = [r["row"] for r in results[:n_force]]
    summary = summarise(scenario, rows, wall, [r["wall_time_s"] for r in results],
                        [r["row"] for r in results[n_force:]])
    figures = drawer_figures(table, summary) if scenario.output.plots else {}
    if progress is not None:
        progress(1.0, "done")
    return ExperimentResult(timeseries=table, summary=summary, figures=figures)


def _find(rows, condition, flexion, torque=0.0):
    for r in rows:
        if r["condition"] == condition and abs(r["flexion_deg"] - flexion) < 1e-9 and abs(r["axial_torque_N_m"] - torque) < 1e-9:
            return r
    return None


def summarise(scenario, rows, wall_s, per_test_wall_s=(), sectioning_rows=()) -> dict:
    """The summary of a drawer run: ``rows`` = the force-controlled sub-tests,
    ``sectioning_rows`` = the displacement-controlled ones (``drawer.sectioning``)."""
    cfg = scenario.drawer
    anterior = cfg.direction == "anterior"
    comparisons = []
    findings = {}
    thesis_load = abs(cfg.load_N - 100.0) < 1e-9 and anterior and not cfg.bidirectional
    # E4 battery comparisons (neutral torque rows only).
    if thesis_load:
        for cond in ("intact", "no_acl"):
            for a in THESIS_ANGLES:
                r = _find(rows, cond, a)
                if r is not None:
                    comparisons.append(targets.compare(f"e4_{cond}_ant_translation_{int(a)}", r["translation_mm"]))
        for a in THESIS_ANGLES:
            ri, rn = _find(rows, "intact", a), _find(rows, "no_acl", a)
            if ri is not None and rn is not None:
                comparisons.append(targets.compare(f"e4_acl_increase_{int(a)}", rn["translation_mm"] - ri["translation_mm"]))
        intact = [r for r in rows if r["condition"] == "intact" and r["axial_torque_N_m"] == 0.0]
        if len(intact) >= 3:
            peak = max(intact, key=lambda r: r["translation_mm"])
            comparisons.append(targets.compare("e4_peak_laxity_flexion", peak["flexion_deg"]))
    # Qualitative findings.
    neutral = [r for r in rows if r["axial_torque_N_m"] == 0.0]
    for cond in sorted({r["condition"] for r in neutral}):
        near = [r for r in neutral if r["condition"] == cond and 20.0 <= r["flexion_deg"] <= 30.0]
        at90 = _find(rows, cond, 90.0)
        if near and at90 is not None:
            findings[f"{cond}_laxity_larger_near_20_30_than_90"] = bool(
                max(r["translation_in_load_direction_mm"] for r in near) > at90["translation_in_load_direction_mm"])
    pairs = [(r, _find(rows, "no_acl", r["flexion_deg"], r["axial_torque_N_m"])) for r in rows if r["condition"] == "intact"]
    pairs = [(a, b) for a, b in pairs if b is not None]
    if pairs and anterior:
        findings["acl_removal_increases_translation_every_angle"] = bool(
            all(b["translation_mm"] > a["translation_mm"] for a, b in pairs))
    intact_rows = [r for r in neutral if r["condition"] == "intact"]
    if intact_rows and anterior:
        findings["acl_carries_most_anterior_load_intact"] = bool(all(r["acl_load_share"] > 0.5 for r in intact_rows))
        findings["acl_load_share_intact_by_flexion"] = {f"{r['flexion_deg']:g}": r["acl_load_share"] for r in intact_rows}
    if not anterior and intact_rows:
        findings["pcl_carries_most_posterior_load_intact"] = bool(all(r["pcl_load_share"] > 0.5 for r in intact_rows))
        findings["pcl_load_share_intact_by_flexion"] = {f"{r['flexion_deg']:g}": r["pcl_load_share"] for r in intact_rows}
        pp = [(r, _find(rows, "no_pcl", r["flexion_deg"])) for r in intact_rows]
        pp = [(a, b) for a, b in pp if b is not None]
        if pp:
            findings["pcl_removal_increases_posterior_translation_every_angle"] = bool(
                all(b["translation_in_load_direction_mm"] > a["translation_in_load_direction_mm"] for a, b in pp))
    torques = torques_of(cfg)
    if any(t > 0 for t in torques) and any(t < 0 for t in torques):
        rot = {}
        for cond in cfg.conditions:
            for a in cfg.flexion_deg:
                ints = [_find(rows, cond, a, t) for t in torques if t > 0]
                exts = [_find(rows, cond, a, t) for t in torques if t < 0]
                neu = _find(rows, cond, a, 0.0)
                ti = min(r["translation_mm"] for r in ints)
                te = max(r["translation_mm"] for r in exts)
                entry = {"internal_mm": ti, "external_mm": te, "neutral_mm": neu["translation_mm"] if neu else None,
                         "rotation_before_load_deg": {f"{r['axial_torque_N_m']:+g}": r["unloaded"]["internal_rotation_deg"]
                                                      for r in ints + exts + ([neu] if neu else [])},
                         # The thesis's ordering: internal < neutral < external (neutral skipped if not run).
                         "internal_lower_external_higher": bool(ti < te if neu is None else ti < neu["translation_mm"] < te),
                         "internal_lower_than_external": bool(ti < te)}
                if neu is not None:
                    # The same loaded states measured from the neutral unloaded pose (along its drawer
                    # axis): includes the reference point's shift by the pre-rotation itself.
                    p0, ax = np.asarray(neu["ref_point_F_mm"]["unloaded"]), np.asarray(neu["anterior_axis_F"])
                    entry["from_neutral_pose_mm"] = {
                        f"{r['axial_torque_N_m']:+g}": float((np.asarray(r["ref_point_F_mm"]["loaded"]) - p0) @ ax)
                        for r in ints + exts + [neu]}
                    entry["pre_rotation_shift_mm"] = {
                        f"{r['axial_torque_N_m']:+g}": float((np.asarray(r["ref_point_F_mm"]["unloaded"]) - p0) @ ax)
                        for r in ints + exts}
                rot[f"{cond}_{a:g}"] = entry
        findings["rotational"] = rot
        key = next((k for k in rot if k.startswith("no_acl_")), None)
        if key is not None:
            findings["no_acl_translation_lower_internal_higher_external"] = rot[key]["internal_lower_external_higher"]
            findings["no_acl_translation_internal_lower_than_external"] = rot[key]["internal_lower_than_external"]
            comparisons.append(targets.compare("e5_rotation_effect_no_acl", rot[key]["internal_lower_external_higher"]))
    table_rows = [{k: r[k] for k in ("test", "condition", "flexion_deg", "axial_torque_N_m", "load_N", "direction",
                                     "translation_mm", "internal_rotation_change_deg", "bundle_forces_N", "contact_N",
                                     "translation_femur_anterior_axis_mm", "acl_load_share", "pcl_load_share", "settled")}
                  | ({"reverse_translation_mm": r["reverse_translation_mm"], "total_ap_laxity_mm": r["total_ap_laxity_mm"]}
                     if "reverse_translation_mm" in r else {})
                  for r in rows]
    sectioning = None
    if sectioning_rows:
        sectioning = share_summary(rows, list(sectioning_rows), cfg.load_N)
        for a, e in sectioning.items():
            if "acl_share_sectioning" in e and anterior:
                comparisons.append(targets.compare(f"e4_acl_share_sectioning_{a}", e["acl_share_sectioning"]))
        if anterior:
            shares = {a: e["acl_share_sectioning"] for a, e in sectioning.items() if "acl_share_sectioning" in e}
            findings["acl_share_sectioning_by_flexion"] = shares
            findings["acl_carries_most_anterior_restraint_sectioning"] = bool(shares and all(v > 0.5 for v in shares.values()))
            findings["acl_force_over_load_intact_by_flexion"] = {a: e["acl_force_over_load_intact"]
                                                                 for a, e in sectioning.items()}
    worst_eq = max(r["equilibrium_loaded"]["relative_force"] for r in list(rows) + list(sectioning_rows))
    findings["all_tests_settled"] = bool(all(r["settled"] for r in rows))
    return {
        "experiment": "drawer",
        "knee": {"anatomy": scenario.knee.anatomy, "articular": scenario.knee.articular,
                 "conditions": list(cfg.conditions), "edits": len(scenario.knee.ligaments.edits)},
        "rig": {"restraint": getattr(cfg, "restraint", "flexion"),
                "flexion_hold": ("FlexionDriver PD on the flexion coordinate; 5 DOF free"
                                 if getattr(cfg, "restraint", "flexion") == "flexion" else
                                 "FlexionDriver PD to settle, then released; the foot hold (ankle bushing) holds the knee"),
                "foot_hold": ({"ankle_point_T_mm": rows[0]["foot_hold"]["ankle_point_T_mm"] if rows and rows[0].get("foot_hold") else None,
                               "stiffness_N_per_m": float(cfg.foot_stiffness_N_per_m),
                               "axial_stiffness_N_m_per_rad": float(cfg.foot_axial_stiffness_N_m_per_rad),
                               "damping_N_s_per_m": FOOT_FORCE_DAMPING_N_S_PER_M,
                               "axial_damping_N_m_s_per_rad": FOOT_TORQUE_DAMPING_N_M_S_PER_RAD,
                               "free_rotation_damping_N_m_s_per_rad": FOOT_FREE_ROTATION_DAMPING_N_M_S_PER_RAD,
                               "holds_long_axis": bool(cfg.foot_hold_long_axis),
                               "free_rotations": "flexion (roll), ab/adduction (pitch)"}
                              if getattr(cfg, "restraint", "flexion") == "foot" else None),
                "load_point_mm": rows[0]["load_point_mm"] if rows else None,
                "load_direction": "tibia +x (anterior)" if anterior else "tibia -x (posterior)",
                "support_limb_weight": bool(cfg.support_limb_weight),
                "gravity": "supine (femur horizontal)" if not cfg.support_limb_weight else "carried by the examiner"},
        # timeseries.csv holds every sub-test, one after the other: column ``test`` = the row's
        # ``test`` in ``tests`` (force-controlled) or, after them, in ``sectioning_tests``
        # (displacement-controlled; ``load_N`` is then the servo's force), ``condition_code`` =
        # the index below, ``test_flexion_deg`` and ``test_axial_torque_N_m`` = the sub-test's
        # set-up; ``time_s`` restarts at 0 per test.
        "condition_codes": dict(CONDITION_CODES),
        "conditions_note": "drawer.conditions sets each sub-test's knee.ligaments.condition (the "
                           "scenario's own condition is not used); knee.ligaments.edits apply to every sub-test "
                           "except the edits of bundles its condition removes (the row's edits_not_applied)",
        "table": table_rows,
        "tests": rows,
        # drawer.sectioning: the displacement-controlled sub-tests and the shares per angle.
        "sectioning_tests": list(sectioning_rows),
        "sectioning": sectioning,
        "findings": findings,
        "equilibrium_worst_relative_force_at_hold": worst_eq,
        "comparisons": comparisons,
        # Wall times are not results (the regression suite ignores keys starting "wall_time").
        "wall_time_s": {"total": wall_s, "per_test": list(per_test_wall_s)},
    }


# ---------------------------------------------------------------------------
# Figures (Figs 4.12–4.14 of the thesis, load–displacement curves)
# ---------------------------------------------------------------------------


def drawer_figures(table: dict, summary: dict) -> dict:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    figs = {}
    rows = summary["tests"]
    neutral = [r for r in rows if r["axial_torque_N_m"] == 0.0]
    conds = [c for c in dict.fromkeys(r["condition"] for r in neutral)]
    if neutral and len({r["flexion_deg"] for r in neutral}) > 1:
        fig, axes = plt.subplots(1, len(conds), figsize=(5.0 * len(conds), 4.0), squeeze=False)
        for ax, cond in zip(axes[0], conds):
            rs = sorted([r for r in neutral if r["condition"] == cond], key=lambda r: r["flexion_deg"])
            x = np.array([r["flexion_deg"] for r in rs])
            y = np.array([r["translation_in_load_direction_mm"] for r in rs])
            w = 6.0
            ax.bar(x - w / 2, y, width=w, color="tab:red" if cond == "intact" else "tab:blue", label="knee_drake")
            thesis = THESIS_TRANSLATION_MM.get(cond) if summary["rig"]["load_direction"].endswith("(anterior)") else None
            if thesis and abs(rs[0]["load_N"] - 100.0) < 1e-9:
                ax.bar(np.array(THESIS_ANGLES) + w / 2, thesis, width=w, color="0.6", label="thesis (ADAMS)")
                if cond == "intact":
                    ax.axhspan(0.0, 6.0, color="0.9", zorder=0, label="band 0-6 mm (our reading)")
            for xi, yi in zip(x, y):
                ax.text(xi - w / 2, yi, f"{yi:.1f}", ha="center", va="bottom", fontsize=8)
            ax.set_xticks(sorted(set(x) | set(THESIS_ANGLES if thesis else ())))
            ax.set_xlabel("knee flexion (deg)")
            ax.set_ylabel(f"{'anterior' if 'anterior' in summary['rig']['load_direction'] else 'posterior'} "
                          f"translation of the tibial pACL point (mm)")
            ax.set_title(f"{cond}: {rs[0]['load_N']:g} N drawer")
            ax.legend(fontsize=8)
        fig.tight_layout()
        figs["translation_vs_flexion"] = fig
    # Load–displacement curves.
    fig, ax = plt.subplots(figsize=(6.0, 4.5))
    for r in rows:
        m = (table["test"] == r["test"]) & (table["time_s"] >= r["t_reference_s"] - 1e-9)
        lab = f"{r['condition']} {r['flexion_deg']:g}°" + (f" {r['axial_torque_N_m']:+g} N·m" if r["axial_torque_N_m"] else "")
        ax.plot(table["translation_mm"][m], table["load_N"][m], "-", label=lab)
    ax.axhline(0.0, color="0.7", lw=0.8)
    ax.axvline(0.0, color="0.7", lw=0.8)
    ax.set_xlabel("anterior translation of the tibial pACL point (mm)")
    ax.set_ylabel("applied load (N, + anterior)")
    ax.set_title("load-displacement")
    ax.legend(fontsize=7, ncol=2)
    fig.tight_layout()
    figs["load_displacement"] = fig
    # Sequential sectioning: the ACL's share per angle beside Butler et al. (1980).
    sect = summary.get("sectioning") or {}
    if any("acl_share_sectioning" in e for e in sect.values()):
        angles = sorted(float(a) for a in sect)
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        w = 5.0
        series = [("acl_share_sectioning", "ACL share by sectioning (force drop at d0)", "tab:red"),
                  ("acl_load_share_component_intact", "intact: change of ACL force component / load", "tab:orange"),
                  ("acl_force_over_load_intact", "intact: ACL tension / load", "tab:gray")]
        for k, (key, lab, col) in enumerate(series):
            ys = [sect[f"{a:g}"].get(key, np.nan) for a in angles]
            ax.bar(np.array(angles) + (k - 1) * w, ys, width=w, color=col, label=lab)
        bx = [a for a in BUTLER_ACL_SHARE]
        ax.plot(bx, [BUTLER_ACL_SHARE[a] for a in bx], "k*", ms=12, label="Butler et al. 1980 (sectioning)")
        ax.axhline(0.5, color="0.7", lw=0.8, ls="--")
        ax.set_xticks(angles)
        ax.set_xlabel("knee flexion (deg)")
        ax.set_ylabel("fraction of the anterior restraint")
        ax.set_title("ACL share of the anterior drawer restraint")
        ax.legend(fontsize=7)
        fig.tight_layout()
        figs["acl_share"] = fig
    # Rotational drawer (Fig 4.14).
    rot_rows = [r for r in rows if r["axial_torque_N_m"] != 0.0]
    if rot_rows:
        torques = sorted({r["axial_torque_N_m"] for r in rows}, reverse=True)
        conds = list(dict.fromkeys(r["condition"] for r in rows))
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        w = 0.8 / len(torques)
        for k, tq in enumerate(torques):
            ys = []
            for cond in conds:
                rr = [r for r in rows if r["condition"] == cond and r["axial_torque_N_m"] == tq]
                ys.append(rr[0]["translation_mm"] if rr else np.nan)
            name = "internal" if tq > 0 else "external" if tq < 0 else "neutral"
            bars = ax.bar(np.arange(len(conds)) + (k - (len(torques) - 1) / 2) * w, ys, width=w,
                          label=f"{name} ({tq:+g} N·m)")
            for b, y in zip(bars, ys):
                ax.text(b.get_x() + b.get_width() / 2, y, f"{y:.1f}", ha="center", va="bottom", fontsize=8)
        ax.set_xticks(np.arange(len(conds)), conds)
        ax.set_ylabel("anterior translation under the drawer load (mm)")
        ax.set_title(f"rotational drawer at {rows[0]['flexion_deg']:g}° (Fig 4.14)")
        ax.legend(fontsize=8)
        fig.tight_layout()
        figs["rotational_drawer"] = fig
    return figs
