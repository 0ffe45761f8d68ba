"""E6 standing and walking on the full-body model (thesis §3.4, §4.4; first stage).

Two modes (``scenario.gait.mode``):

- ``standing`` (thesis Fig 3.18): the model (80 kg, 1.80 m, ``sdf/fullbody``) starts on the ground
  in a standing posture and every joint's servo holds it; the pelvis is free (no trajectory
  marker). The posture is the neutral pose with both ankles dorsiflexed by the angle that puts the
  whole-body centre of mass above the middle of the feet's contact spheres (a rigid statue with the
  centre of mass over the heels topples backwards). Holds when the pelvis height stays within
  ``standing_band_mm`` of its start for the whole run.
- ``tracking`` (LifeMOD's "inverse dynamics with motion agents"): the joints follow the recorded IK
  trajectories of subject01's walk (``sdf/fullbody/subject01_walk/subject01_walk1_ik.mot``) and the
  pelvis follows the recorded pelvis trajectory through a weak "trajectory marker" spring at the
  pelvis centre of mass. The joint torques that produce the motion are recorded.

How the motion is imposed (a choice, with reasons): LifeMOD's motion agents are massless bodies that
move along the recorded trajectories, attached to the segments by spring bushings. Here every
joint coordinate has a **PD servo** (Drake's implicit joint-actuator PD in SAP) tracking the IK
angle and its rate: a spring-damper between the segment and its recorded pose, expressed in joint
coordinates instead of Cartesian bushings. It is the same mechanism (the model moves "within the
kinematic capabilities of the joints and the dynamics of the environment": the foot cannot
penetrate the floor), and the implicit PD stays stable at the 1 ms step with stiff gains, which
explicit bushing forces in Python do not (MISSION.md §7). The servo torque history *is* the
recorded actuation (the "training" of the thesis). The pelvis marker is a 6-DOF spring-damper
(``PelvisMarker``) applied as an external spatial force; its work is reported against the joints'
work (it should be small: the feet, not the marker, should move the body).

Recorded pelvis trajectory on this model: subject01_walk1 is a **treadmill** trial (the recorded
pelvis stays near x = 0.6 m; each stance foot moves backwards at the belt speed, 1.10 m/s). The
pelvis rotations are used as recorded. The vertical translation is found per IK frame by placing
the posed model so its lowest foot sphere just touches the ground (minus ``ground_penetration_mm``):
gait always has a foot on the ground. The horizontal translations come from stance-foot odometry
(``pelvis_reference: stance_foot``): the pelvis moves so that the loaded feet (weighted by the
recorded vertical GRF) do not slide, computed with this model's own segments; it gives 1.105 m/s,
the belt speed (``belt``: recorded translation + belt travel, scaled by the pelvis-height ratio).
The lab floor and the subject's segments differ from ours; the thesis notes the same issue (§4.4).
Options used by ``scenarios/gait_acl.yaml`` (the revolute scenarios keep the plain reference):
``gait.continuation: periodic`` continues the IK past 1.6 s with the measured cycle
(:mod:`knee_drake.model.gait_continuation`), and three floor corrections remove measured mismatches
between the posed model and the recorded foot loading: ``toes: flat_in_stance``
(:func:`_toes_flat_in_stance`), ``double_support: loaded_feet_on_ground`` with
``stance_deflection`` and ``swing_clearance: recorded`` (:func:`_ground_rules`), and two that
make the load transfer follow the force record: ``com_height: recorded_grf`` (the whole-body
centre of mass on the path the measured total GRF implies, :func:`recorded_com_height_m`) and
``foot_pitch: recorded`` (each loaded foot at subject01's pitch to the floor,
:func:`recorded_foot_pitch_deg`), and ``com_forward: recorded_grf`` (the centre of mass forward on
the measured AP-force path, the loaded feet fixed, :func:`recorded_com_forward_m`). ``subtalar: level_in_stance`` (:func:`_subtalar_level_in_stance`)
is available but not used (measured in :mod:`knee_drake.experiments.gait_knee`).

Right knee (``gait.right_knee``): ``revolute`` (gait2354's knee axis, an actuated joint like the
others) or ``detailed``: the ``knee`` section's model (Lenhart spherical knee: tibia on the 6-DOF
JCS joint, 12 ligament bundles, condyle contact) replaces it inside the body
(:func:`knee_drake.build.knee.add_knee_bodies`); its flexion follows the recorded knee angle through an
explicit PD servo (``KneeFlexionServo``), the five other knee coordinates are free. Measured
(Dec 2026): in swing the detailed knee follows within 0.5°; in the right stance (body weight, no
muscles) it drifts into varus (adduction to ~13° by mid-stance, lateral condyle unloaded), snaps
into ~27° of external rotation near 1.0 s, the foot leaves the ground early and the body pitches
(pelvis tilt error ~27°): the knee needs the stabilising muscles the thesis's LifeMOD model had.
``gait.knee_cocontraction_N`` (a compressive force along the limb standing in for muscle
co-contraction, default 0) narrows the excursions (1600 N: adduction −2.8…7.2°, rotation
−12…5°) but the stance still fails near 1.05 s (tilt error 24°); the mesh-contact knee behaves
like the spherical one (adduction to 21°). The spherical knee's lack of axial guidance is
MISSION.md §9's finding, now seen under body weight. The diagnosis (frames checked, the stance
moments measured) and the fix (the muscles crossing the knee as trained length servos,
``gait.knee_muscle_tone_*``; intact / no_aacl / no_acl in one scenario, ``gait.conditions``,
``scenarios/gait_acl.yaml``) are in :mod:`knee_drake.experiments.gait_knee`.
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce, MultibodyPlantConfig
from pydrake.common.value import AbstractValue
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, TrajectorySource
from pydrake.trajectories import PiecewisePolynomial
from scipy.interpolate import CubicSpline

from knee_drake.data import targets
from knee_drake.errors import KneeDrakeError, SimulationFailed
from knee_drake.build.fullbody import PELVIS_COORDS, WALK_DIR, add_full_body
from knee_drake.data.gait_data import SUBJECT01_MASS_KG, read_mot, read_trc
from knee_drake.experiments.result import ExperimentResult
from knee_drake.model.ligament_set import ligament_set as load_ligament_set  # (ligament_set is a parameter name here)
from knee_drake.build.fullbody import DEFAULT_GAINS, FULLBODY_DIR
from knee_drake.build.knee import knee_plant_config
from knee_drake.model.gait_continuation import PeriodicContinuation, continue_periodically
from knee_drake.model.kinematics import reference_point_translation
from knee_drake.systems.contact import COMPARTMENTS, PER_COMPARTMENT

G = 9.81
#: OpenSim ground -> Drake world (see tools/make_full_body.py).
R_DO = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def plant_config_for(scenario) -> MultibodyPlantConfig:
    """The scenario's plant config with point contact (foot spheres on the ground plane)."""
    import copy

    cfg = copy.deepcopy(scenario.plant_config)
    cfg.contact_model = "point"
    return cfg


def _rot(axis: str, a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    if axis == "x":
        return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])
    if axis == "y":
        return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def pelvis_pose(p0_world, coords6) -> RigidTransform:
    """World pose of the pelvis frame from the six pelvis coordinates (model convention: tx, ty,
    tz along world x, z, −y from the standing position ``p0_world``; then tilt (z), list (x),
    rotation (y) body-fixed, in OpenSim's pelvis axes)."""
    tx, ty, tz, tilt, lst, rot = coords6
    R = R_DO @ _rot("z", tilt) @ _rot("x", lst) @ _rot("y", rot)
    return RigidTransform(RotationMatrix(R), np.asarray(p0_world) + np.array([tx, -tz, ty]))


class PelvisMarker(LeafSystem):
    """LifeMOD's pelvis "trajectory marker": a weak 6-DOF spring-damper pulling the pelvis centre of
    mass towards its recorded trajectory. Output ``spatial_forces`` (to the plant) and ``wrench``
    = [force (3, N, world), torque (3, N·m), power (W) done on the pelvis]."""

    def __init__(self, plant, pelvis_body, t_grid, coords_grid, p0_world, k_lin, d_lin, k_rot, d_rot):
        super().__init__()
        self._body = pelvis_body
        self._i = int(pelvis_body.index())
        self._com = pelvis_body.default_com()
        self._k, self._d, self._kr, self._dr = k_lin, d_lin, k_rot, d_rot
        # Desired COM position and rotation on a fine grid, interpolated with cubic splines.
        X = [pelvis_pose(p0_world, c) for c in coords_grid]
        self._p = CubicSpline(t_grid, np.array([x.multiply(self._com) for x in X]), axis=0)
        self._v = self._p.derivative()
        self._coords = CubicSpline(t_grid, coords_grid, axis=0)
        self._p0 = np.asarray(p0_world)
        self._t0 = float(t_grid[0])
        self._t1 = float(t_grid[-1])
        self._poses = self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self._vels = self.DeclareAbstractInputPort("body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc_forces)
        self.DeclareVectorOutputPort("wrench", 7, self._calc_wrench)

    def _wrench(self, context):
        t = min(max(context.get_time(), self._t0), self._t1)
        X = self.get_input_port(0).Eval(context)[self._i]
        V = self.get_input_port(1).Eval(context)[self._i]
        p_com = X.multiply(self._com)
        w = V.rotational()
        v_com = V.translational() + np.cross(w, X.rotation().multiply(self._com))
        Xd = pelvis_pose(self._p0, self._coords(t))
        dt = 1e-3
        Xd2 = pelvis_pose(self._p0, self._coords(min(t + dt, self._t1 + dt)))
        w_des = (Xd2.rotation() @ Xd.rotation().inverse()).ToAngleAxis()
        w_des = w_des.axis() * w_des.angle() / dt
        F = -self._k * (p_com - self._p(t)) - self._d * (v_com - self._v(t))
        err = (X.rotation() @ Xd.rotation().inverse()).ToAngleAxis()
        tau = -self._kr * err.axis() * err.angle() - self._dr * (w - w_des)
        power = float(F @ v_com + tau @ w)
        return F, tau, power

    def _calc_forces(self, context, output):
        F, tau, _ = self._wrench(context)
        f = ExternallyAppliedSpatialForce()
        f.body_index = self._body.index()
        f.p_BoBq_B = self._com
        f.F_Bq_W = SpatialForce(tau, F)
        output.set_value([f])

    def _calc_wrench(self, context, output):
        F, tau, power = self._wrench(context)
        output.SetFromVector(np.concatenate([F, tau, [power]]))


class FootForces(LeafSystem):
    """Ground reaction force on each foot (world, N): [right (3), left (3)] summed over the contact
    spheres of calcn/toes of each side (read from the plant's contact results; for logging only)."""

    def __init__(self, plant, fullbody):
        super().__init__()
        self._plant = plant
        sides = {}
        for name in ("calcn_r", "toes_r", "calcn_l", "toes_l"):
            sides[plant.GetBodyByName(name, fullbody.model).index()] = 0 if name.endswith("_r") else 1
        self._sides = sides
        self.DeclareAbstractInputPort("contact_results", plant.get_contact_results_output_port().Allocate())
        self.DeclareVectorOutputPort("grf", 6, self._calc)

    def _calc(self, context, output):
        cr = self.get_input_port(0).Eval(context)
        out = np.zeros(6)
        for i in range(cr.num_point_pair_contacts()):
            info = cr.point_pair_contact_info(i)
            f = info.contact_force()  # on body B, world frame
            for body, sign in ((info.bodyB_index(), 1.0), (info.bodyA_index(), -1.0)):
                if body in self._sides:
                    k = self._sides[body]
                    out[3 * k: 3 * k + 3] += sign * f
        output.SetFromVector(out)


# ---------------------------------------------------------------------------
# Recorded motion on this model
# ---------------------------------------------------------------------------


def load_ik(cfg, t_end=None):
    """The recorded IK table; with ``gait.continuation: periodic`` continued (one right gait cycle
    of the measured GRF as the period, :mod:`knee_drake.model.gait_continuation`) to ``t_end`` (s)."""
    path = WALK_DIR / cfg.ik_file
    table = read_mot(path)
    pc = continuation_for(cfg)
    if pc is not None and t_end is not None and t_end > table.time[-1]:
        table, _ = continue_periodically(table, pc.period_s, t_end, pc.blend_s)
    return table


def continuation_for(cfg):
    """The :class:`~knee_drake.model.gait_continuation.PeriodicContinuation` of ``gait.continuation:
    periodic`` (period: the recorded right heel strike to the next, from the GRF), else None."""
    if cfg.continuation == "none":
        return None

    t = read_mot(WALK_DIR / cfg.ik_file).time
    period = recorded_events(cfg)["cycle"]["duration_s"]
    return PeriodicContinuation(float(t[0]), float(t[-1]), float(period), float(cfg.continuation_blend_s))


def foot_load_weights(cfg, t) -> np.ndarray:
    """Recorded vertical GRF (N) of the right and left foot at times ``t``: (n, 2). With the
    periodic continuation, the force of the recorded time each trial time replays."""
    grf = read_mot(WALK_DIR / cfg.grf_file)
    pc = continuation_for(cfg)
    if pc is not None:
        t = pc.source_time(t)
    return np.column_stack([np.clip(np.interp(t, grf.time, grf["ground_force_vy"]), 0, None),
                            np.clip(np.interp(t, grf.time, grf["1_ground_force_vy"]), 0, None)])


def belt_speed(cfg) -> float:
    """Treadmill belt speed (m/s, +: the walker progresses along +x overground). subject01_walk1 is
    a treadmill trial: the recorded pelvis stays near x = 0.6 m while each stance foot moves
    backwards. Unless ``gait.belt_speed_m_s`` is given, the speed is the median backward speed of
    the midfoot markers while their foot carries > 80 % of the subject's weight."""
    if cfg.belt_speed_m_s is not None:
        return float(cfg.belt_speed_m_s)
    markers = read_trc(WALK_DIR / cfg.trc_file)
    grf = read_mot(WALK_DIR / cfg.grf_file)
    weight = SUBJECT01_MASS_KG * G
    speeds = []
    for marker, col in (("R.Midfoot.Sup", "ground_force_vy"), ("L.Midfoot.Sup", "1_ground_force_vy")):
        x = markers.positions_m()[:, markers.markers.index(marker), 0]
        vx = np.gradient(x, markers.time)
        fy = np.interp(markers.time, grf.time, grf[col])
        stance = fy > 0.8 * weight
        speeds.extend(-vx[stance])
    if not speeds:
        raise KneeDrakeError(f"gait: cannot estimate the treadmill speed from {markers.path} (no stance found)")
    return float(np.median(speeds))


def reference_motion(fb, cfg):
    """Desired coordinates on this model on the IK time grid: (t (n,), Q (n, n_coords)) in the
    model's coordinate order (``fb.coordinates``), rad and m; the pelvis translations relative to
    the model's standing position, the vertical one from the ground projection."""
    t0 = cfg.start_s if cfg.start_s is not None and cfg.start_s >= 0 else None
    table = load_ik(cfg, t_end=(t0 if t0 is not None else 0.0) + cfg.duration_s + 0.05)
    t = table.time
    t0 = t[0] if t0 is None else t0
    t1 = t0 + cfg.duration_s
    if t0 < t[0] - 1e-9 or t1 > t[-1] + 1e-9:
        raise KneeDrakeError(f"gait: start_s + duration_s = [{t0:g}, {t1:g}] s is outside the recorded "
                             f"trial [{t[0]:g}, {t[-1]:g}] s ({table.path}); gait.continuation: periodic "
                             f"continues the recording periodically")
    names = fb.coordinates
    missing = [n for n in names if n not in table]
    if missing:
        raise KneeDrakeError(f"{table.path}: no column for the model coordinates {missing}")
    Q = np.column_stack([table.radians(n) for n in names])
    scale = fb.data["subject01"]["pelvis_translation_scale"]
    itx, ity, itz = (names.index(c) for c in PELVIS_COORDS[:3])
    plant = fb.plant
    ctx = plant.CreateDefaultContext()
    pen = 1e-3 * cfg.ground_penetration_mm
    toes_report = None
    subtalar_report = None
    if cfg.subtalar == "level_in_stance":  # first: the toes rule compares toe and forefoot heights
        subtalar_report = _subtalar_level_in_stance(fb, cfg, ctx, t, Q)
    if cfg.toes == "flat_in_stance":
        toes_report = _toes_flat_in_stance(fb, cfg, ctx, t, Q)
    # Vertical pelvis translation: lowest foot sphere on the ground (minus the penetration).
    bottoms = []
    for k in range(len(t)):
        Q[k, itx] = Q[k, ity] = Q[k, itz] = 0.0
        fb.set_coordinates(ctx, dict(zip(names, Q[k])))
        Q[k, ity] = -fb.lowest_sphere_z(ctx) - pen
        bottoms.append(fb.sphere_bottoms_world(ctx))
    ds_report = None
    if cfg.double_support == "loaded_feet_on_ground":
        clearance = 0.0
        if cfg.swing_clearance == "recorded":
            clearance = 1e-3 * recorded_toe_clearance_mm(cfg)["min_mm"]
        com_target = None
        if cfg.com_height == "recorded_grf":
            com_target = recorded_com_height_m(cfg, t, _com_path_m(fb, ctx, names, Q)[:, 2])
        pitch_target = recorded_foot_pitch_deg(cfg, t) if cfg.foot_pitch == "recorded" else None
        ds_report = _ground_rules(fb, cfg, ctx, t, Q, pen, cfg.double_support_smooth_s, clearance,
                                  deflection=cfg.stance_deflection, com_target_m=com_target,
                                  pitch_target_deg=pitch_target)
        for k in range(len(t)):  # the odometry's anchors on the corrected poses
            fb.set_coordinates(ctx, dict(zip(names, Q[k])))
            bottoms[k] = fb.sphere_bottoms_world(ctx)
    if cfg.pelvis_reference == "belt":
        # Treadmill -> overground: the recorded pelvis translation plus the belt's travel.
        belt = belt_speed(cfg)
        Q[:, itx] = scale * (table.radians("pelvis_tx") - np.interp(t0, t, table.radians("pelvis_tx")) + belt * (t - t0))
        Q[:, itz] = scale * (table.radians("pelvis_tz") - np.interp(t0, t, table.radians("pelvis_tz")))
    else:
        # Stance-foot odometry: the pelvis moves so that the loaded feet do not slide. Each foot's
        # anchor is its lowest sphere; the pelvis velocity is minus the anchors' velocities
        # relative to the pelvis, weighted by the recorded vertical GRF of each foot.
        w = foot_load_weights(cfg, t)
        vel = np.zeros((len(t), 3))
        for k in range(len(t) - 1):
            num = np.zeros(3)
            den = 0.0
            for side, wk in (("r", w[k, 0] + w[k + 1, 0]), ("l", w[k, 1] + w[k + 1, 1])):
                keys = [n for n in bottoms[k] if f"_{side}_" in n]
                anchor = min(keys, key=lambda n: bottoms[k][n][2])
                num += wk * (bottoms[k + 1][anchor] - bottoms[k][anchor]) / (t[k + 1] - t[k])
                den += wk
            vel[k] = -num / den if den > 0 else (vel[k - 1] if k else 0.0)
        vel[-1] = vel[-2]
        # Integrate on the IK grid (world x forward, -y lateral = OpenSim +z).
        p = np.zeros((len(t), 3))
        p[1:] = np.cumsum(0.5 * (vel[1:] + vel[:-1]) * np.diff(t)[:, None], axis=0)
        k0 = np.searchsorted(t, t0)
        p -= p[min(k0, len(t) - 1)]
        Q[:, itx] = p[:, 0]
        Q[:, itz] = -p[:, 1]
    fwd_report = None
    if cfg.com_forward == "recorded_grf":
        x_ref = _com_path_m(fb, ctx, names, Q)[:, 0]
        fwd_report = _com_forward_rule(fb, cfg, ctx, t, Q, recorded_com_forward_m(cfg, t, x_ref),
                                       cfg.double_support_smooth_s)
    reference_motion.last_com_forward = fwd_report
    reference_motion.last_double_support = ds_report
    reference_motion.last_toes = toes_report
    reference_motion.last_subtalar = subtalar_report
    return t, Q, (t0, t1)


def reference_motion_description(cfg) -> dict:
    """What the reference motion is made of: recorded IK window, periodic continuation (if any),
    double-support rule (for the run summaries)."""
    pc = continuation_for(cfg)
    return {"continuation": pc.describe() if pc is not None else "none (recorded IK only)",
            "toes": cfg.toes, "toes_report": getattr(reference_motion, "last_toes", None),
            "subtalar": cfg.subtalar, "subtalar_report": getattr(reference_motion, "last_subtalar", None),
            "com_forward": cfg.com_forward, "com_forward_report": getattr(reference_motion, "last_com_forward", None),
            "double_support": cfg.double_support,
            "double_support_report": getattr(reference_motion, "last_double_support", None)}


def _toes_flat_in_stance(fb, cfg, ctx, t, Q, smooth_s=0.02):
    """Toe rule of the reference (``gait.toes: flat_in_stance``), in place on the mtp angles.
    subject01's IK has the metatarsophalangeal joints at 0° throughout (the trial has no toe
    markers), so in terminal stance, when the heel rises, the rigid toes pivot the whole foot about
    the toe tip: on this model the trailing foot then stands on its toe sphere alone, 10–40 mm below
    the metatarsal heads, and the leg is that much longer than with the toes bent. In walking the
    toes stay flat on the floor while the heel rises (the foot rolls over the metatarsal heads and
    the MTP joints dorsiflex). While the recorded GRF loads a foot and its toe tip is below its
    metatarsal heads, its mtp angle is set so that the toes segment keeps the orientation it has
    with the foot flat on the floor (the standing posture: every coordinate 0): its anterior axis at
    the same inclination to the ground. The series is then smoothed in time (Gaussian,
    ``smooth_s``) so that the toes return to the recorded angle over the early swing instead of
    in one frame. Returns the peak change (deg) per side."""
    from scipy.ndimage import gaussian_filter1d
    from scipy.optimize import brentq

    names = fb.coordinates
    plant = fb.plant
    w = foot_load_weights(cfg, t)
    out = {}
    fb.set_coordinates(ctx, {n: 0.0 for n in names})
    for j, side in enumerate(("r", "l")):
        im = names.index(f"mtp_angle_{side}")
        toes = plant.GetBodyByName(f"toes_{side}", fb.model)
        fb.set_coordinates(ctx, {n: 0.0 for n in names})
        incl0 = toes.EvalPoseInWorld(ctx).rotation().matrix()[2, 0]  # z of the toes' x axis, flat foot
        mtp = Q[:, im].copy()

        def heights(a, k):
            q = Q[k].copy()
            q[im] = a
            fb.set_coordinates(ctx, dict(zip(names, q)))
            b = fb.sphere_bottoms_world(ctx)
            fore = min(b[f"calcn_{side}_forefoot_medial"][2], b[f"calcn_{side}_forefoot_lateral"][2])
            return b[f"toes_{side}_toe"][2] - fore, toes.EvalPoseInWorld(ctx).rotation().matrix()[2, 0] - incl0

        for k in range(len(t)):
            if w[k, j] <= 0.0 or heights(Q[k, im], k)[0] >= 0.0:
                continue
            a0 = Q[k, im]
            g0 = heights(a0, k)[1]
            # the bracket: the direction in which the toes' inclination moves towards the flat one
            sgn = 1.0 if (heights(a0 + 1e-2, k)[1] - g0) * g0 < 0 else -1.0
            hi = a0 + sgn * np.radians(89.0)
            if heights(hi, k)[1] * g0 > 0:
                raise KneeDrakeError(f"gait.toes: no mtp angle within 89° lays the {side} toes flat at t = {t[k]:.3f} s")
            mtp[k] = brentq(lambda a: heights(a, k)[1], a0, hi, xtol=1e-7)
        dt = float(np.median(np.diff(t)))
        mtp_s = gaussian_filter1d(mtp - Q[:, im], smooth_s / dt, mode="nearest") + Q[:, im]
        out[f"mtp_angle_{side}_max_change_deg"] = float(np.degrees(np.max(np.abs(mtp_s - Q[:, im]))))
        out[f"mtp_angle_{side}_range_deg"] = [float(np.degrees(mtp_s.min())), float(np.degrees(mtp_s.max()))]
        Q[:, im] = mtp_s
    return out


def _subtalar_level_in_stance(fb, cfg, ctx, t, Q):
    """Subtalar rule of the reference (``gait.subtalar: level_in_stance``), in place on the
    subtalar angles. subject01's IK has the subtalar joints locked (5.17° right, 14.95° left,
    constant to 1e-4°): the angle is not measured. At those angles this model's loaded foot stands
    on its lateral edge: the medial forefoot sphere is 5-8 mm above the lateral one, it never
    carries load in the simulation (measured per sphere, Dec 2026), and in single support the
    body rolls over the heel-lateral-forefoot line (pelvis list error up to 11° and ~0.1 m of
    lateral drift while every joint tracks its reference within 0.4°). In walking the forefoot is
    loaded across the metatarsal heads (medial and lateral) from foot flat to heel rise. While the
    recorded GRF loads a foot (above the 20 N stance threshold of the events), its subtalar angle
    is blended (by the load, full at :data:`DS_FULL_LOAD_BW`) towards the angle that puts the medial and lateral forefoot spheres at
    the same height. Returns the change range (deg) per side."""
    from scipy.optimize import brentq, minimize_scalar

    names = fb.coordinates
    load = foot_load_weights(cfg, t)
    w = np.where(load > EVENT_THRESHOLD_N, full_load_fraction(load), 0.0)
    out = {}
    for j, side in enumerate(("r", "l")):
        i_s = names.index(f"subtalar_angle_{side}")

        def tilt(a, k):
            q = Q[k].copy()
            q[i_s] = a
            fb.set_coordinates(ctx, dict(zip(names, q)))
            b = fb.sphere_bottoms_world(ctx)
            return b[f"calcn_{side}_forefoot_medial"][2] - b[f"calcn_{side}_forefoot_lateral"][2]

        new = Q[:, i_s].copy()
        unlevel = []
        for k in range(len(t)):
            if w[k, j] <= 0.0:
                continue
            a0 = Q[k, i_s]
            lo, hi = a0 - np.radians(30.0), a0 + np.radians(30.0)
            if tilt(lo, k) * tilt(hi, k) <= 0:
                a = brentq(lambda a: tilt(a, k), lo, hi, xtol=1e-8)
            else:  # e.g. at heel strike, foot steeply dorsiflexed: as level as ±30° allows
                a = minimize_scalar(lambda a: tilt(a, k) ** 2, bounds=(lo, hi), method="bounded").x
                unlevel.append(float(t[k]))
            new[k] = a0 + w[k, j] * (a - a0)
        d = np.degrees(new - Q[:, i_s])
        out[f"subtalar_angle_{side}_change_deg"] = [float(d.min()), float(d.max())]
        out[f"{side}_frames_not_levelled_s"] = unlevel
        Q[:, i_s] = new
    return out


#: Joints the double-support correction may change (sagittal plane of both legs), and the load
#: (fraction of subject01's weight) at which a foot counts as fully loaded.
DS_JOINTS = ("hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l")
DS_FULL_LOAD_BW = 0.1


def full_load_fraction(load_N) -> np.ndarray:
    """Foot load(s) (N) as a fraction of "fully loaded" (:data:`DS_FULL_LOAD_BW` of subject01's
    weight), clipped to [0, 1]: the weight the reference rules blend stance corrections with."""
    return np.clip(np.asarray(load_N) / (DS_FULL_LOAD_BW * SUBJECT01_MASS_KG * G), 0.0, 1.0)


def static_sinking_m(heights_m, force_N: float, k_N_per_m: float) -> float:
    """How far (m) a rigid foot sinks, without rotating, into the ground under ``force_N`` when its
    spheres' bottoms are ``heights_m`` above the lowest one and each sphere is a linear spring of
    ``k_N_per_m``: the d with sum_i k max(0, d - h_i) = F (spheres join as the foot sinks)."""
    h = np.sort(np.asarray(heights_m, float))
    if force_N <= 0.0:
        return 0.0
    for n in range(1, len(h) + 1):
        d = (force_N / k_N_per_m + h[:n].sum()) / n  # the first n spheres carry the load
        if n == len(h) or d <= h[n]:
            return float(d)
    return float(d)


def foot_contact_stiffness_N_per_m(fb) -> float:
    """Normal stiffness of one foot sphere on the ground (N/m): the two point-contact stiffnesses
    of ``fullbody.sdf`` (sphere) and ``ground.sdf`` (half-space) in series, as Drake combines
    them (k1 k2 / (k1 + k2))."""
    import re

    def first(path):
        m = re.search(r"<drake:point_contact_stiffness>([^<]+)<", (FULLBODY_DIR / path).read_text())
        if m is None:
            raise KneeDrakeError(f"{FULLBODY_DIR / path}: no drake:point_contact_stiffness")
        return float(m.group(1))

    k1, k2 = first("fullbody.sdf"), first("ground.sdf")
    return k1 * k2 / (k1 + k2)


def recorded_toe_clearance_mm(cfg) -> dict:
    """subject01's minimum toe clearance in each swing (mm): the lowest height of the toe-tip
    marker (``R/L.Toe.Tip``) in the middle of the swing (from 0.1 s after toe-off to 0.05 s
    before heel strike, events from the GRF) minus its lowest height in that foot's stance (the
    toes on the floor). Measured: 15.2 mm (left swing 0.79–1.25 s), 18.4 and 17.1 mm (right)."""
    markers = read_trc(WALK_DIR / cfg.trc_file)
    ev = recorded_events(cfg)
    t = markers.time
    out = {}
    for side, name in (("right", "R.Toe.Tip"), ("left", "L.Toe.Tip")):
        y = markers.positions_m()[:, markers.markers.index(name), 1]
        hs, to = ev[side]["heel_strikes_s"], ev[side]["toe_offs_s"]
        vals = []
        for a in to:
            nxt = [h for h in hs if h > a]
            prev = [h for h in hs if h < a]
            if not nxt or not prev:
                continue
            sw = (t > a + 0.1) & (t < nxt[0] - 0.05)
            st = (t > prev[-1]) & (t < a)
            if sw.any() and st.any():
                vals.append(1e3 * (y[sw].min() - y[st].min()))
        out[side] = vals
    allv = out["right"] + out["left"]
    if not allv:
        raise KneeDrakeError(f"gait.swing_clearance: no complete swing in {markers.path}")
    out["min_mm"] = float(min(allv))
    return out


#: Length (s) of the window in which a recorded stance foot rotates least (its "foot flat").
FOOT_FLAT_WINDOW_S = 0.1


def recorded_foot_pitch_deg(cfg, t) -> np.ndarray:
    """subject01's foot pitch to the floor (deg, toe up +) at the reference times ``t`` (s), right
    and left: (n, 2) (``gait.foot_pitch: recorded``). The pitch is the inclination of the line
    from the heel marker to the toe-tip marker (``R/L.Heel`` -> ``R/L.Toe.Tip``) minus its median
    pitch at foot flat: in each recorded stance of that foot, the mean pitch over the
    :data:`FOOT_FLAT_WINDOW_S` window in which the foot rotates least (the median over the
    stances); with the periodic continuation at the replayed time. Why: after heel strike the
    subject's foot approaches flat gradually (4.2° at 0.733 s, 1.9° at 0.767 s, 0.9° at 0.80 s,
    0.2° at 0.87 s). The plain floor rules keep this model's right foot within ~0.6° of that up to
    0.8 s (then 0.5-1.5° past flat), but the centre-of-mass rule (``gait.com_height``) changes the
    sagittal leg angles, ankle included, and alone pitches the foot 1.7-2° past the subject's at
    0.77-0.87 s: the forefoot then slaps the floor (881 N on one sphere within one 10 ms sample,
    measured Dec 2026). This rule keeps the loaded foot on the subject's pitch while the centre
    of mass is corrected."""
    markers = read_trc(WALK_DIR / cfg.trc_file)
    P = markers.positions_m()
    ev = recorded_events(cfg)
    pc = continuation_for(cfg)
    ts = pc.source_time(np.asarray(t, float)) if pc is not None else np.asarray(t, float)
    out = np.zeros((len(ts), 2))
    for j, (side, pre) in enumerate((("right", "R"), ("left", "L"))):
        d = P[:, markers.markers.index(f"{pre}.Toe.Tip")] - P[:, markers.markers.index(f"{pre}.Heel")]
        pitch = np.degrees(np.arctan2(d[:, 1], np.hypot(d[:, 0], d[:, 2])))  # OpenSim y up
        flats = []
        for hs in ev[side]["heel_strikes_s"]:
            to = [x for x in ev[side]["toe_offs_s"] if x > hs]
            if not to:
                continue
            idx = np.flatnonzero((markers.time >= hs) & (markers.time <= to[0]))
            n = max(2, int(round(FOOT_FLAT_WINDOW_S / float(np.median(np.diff(markers.time))))))
            if len(idx) < n:
                continue
            # foot flat: the window of the stance in which the foot rotates least
            spans = [np.ptp(pitch[idx[i:i + n]]) for i in range(len(idx) - n + 1)]
            i = int(np.argmin(spans))
            flats.append(float(np.mean(pitch[idx[i:i + n]])))
        if not flats:
            raise KneeDrakeError(f"gait.foot_pitch: no complete {side} stance in {markers.path}")
        out[:, j] = np.interp(ts, markers.time, pitch - float(np.median(flats)))
    return out


def _com_path_m(fb, ctx, names, Q) -> np.ndarray:
    """World position (m) of the full body's centre of mass at each pose row of ``Q`` (coordinates
    in the order of ``names``); the context is left at the last pose."""
    out = np.empty((len(Q), 3))
    for k in range(len(Q)):
        fb.set_coordinates(ctx, dict(zip(names, Q[k])))
        out[k] = fb.plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model])
    return out


def recorded_com_forward_m(cfg, t, x_ref_m) -> np.ndarray:
    """Forward (world x) position (m) of the whole-body centre of mass at the reference times
    ``t`` (s) that the measured anteroposterior GRF implies (``gait.com_forward: recorded_grf``):
    a = (Fx_R + Fx_L) / m, m = 72.6 kg, minus its mean over the recorded cycle (a treadmill
    walker's mean horizontal acceleration is zero; 0.5 % of BW here), integrated twice, the two
    constants (position and forward speed) fitted by least squares to ``x_ref_m``, the stance-foot
    odometry reference's centre of mass. Measured (Dec 2026): that reference's forward speed swings
    0.97 -> 1.21 -> 0.94 m/s over 0.63-0.97 s (+0.46 g at 0.667 s, -0.23 g at 0.90 s) where the
    measured force gives +0.17 and -0.06 g."""
    return _grf_implied_com_m(cfg, t, x_ref_m, "vx", "gait.com_forward")


def _grf_implied_com_m(cfg, t, fit_to_m, axis: str, field: str) -> np.ndarray:
    """Centre-of-mass coordinate (m) at the times ``t`` (s) implied by the measured total GRF
    component ``ground_force_<axis>`` of both feet (Newton: a = F/m, m = subject01's 72.6 kg), its
    mean over the recorded cycle removed (zero mean acceleration over a steady cycle), integrated
    twice (trapezoid, 1 ms), the two constants fitted by least squares to ``fit_to_m``."""
    grf = read_mot(WALK_DIR / cfg.grf_file)
    mass = SUBJECT01_MASS_KG
    t = np.asarray(t, float)
    tf = np.arange(t[0], t[-1] + 5e-4, 1e-3)
    pc = continuation_for(cfg)
    ts = pc.source_time(tf) if pc is not None else tf
    total = grf[f"ground_force_{axis}"] + grf[f"1_ground_force_{axis}"]
    cyc = recorded_events(cfg)["cycle"]
    inside = (grf.time >= cyc["heel_strike_s"]) & (grf.time < cyc["next_heel_strike_s"])
    if not inside.any():
        raise KneeDrakeError(f"{field}: no recorded cycle in {grf.path}")
    a = (np.interp(ts, grf.time, total) - np.mean(total[inside])) / mass
    v = np.concatenate([[0.0], np.cumsum(0.5 * (a[1:] + a[:-1]) * np.diff(tf))])
    p = np.concatenate([[0.0], np.cumsum(0.5 * (v[1:] + v[:-1]) * np.diff(tf))])
    pk = np.interp(t, tf, p)
    A = np.column_stack([np.ones_like(t), t - t[0]])
    c, *_ = np.linalg.lstsq(A, np.asarray(fit_to_m, float) - pk, rcond=None)
    return pk + A @ c


def _com_forward_rule(fb, cfg, ctx, t, Q, target_m, smooth_s=0.0):
    """In place: per frame, the pelvis translation (forward and vertical) and the sagittal leg
    angles (:data:`DS_JOINTS`) change as little as possible (1° costs as much as 1 mm) so that the
    whole-body centre of mass is at ``target_m`` (forward, m; :func:`recorded_com_forward_m`) while
    every sphere of each loaded foot keeps its position (forward and vertical, weighted by the
    foot's recorded load as in :func:`_ground_rules`): the loaded feet neither slide nor lift.
    Smoothed in time (Gaussian, ``smooth_s``). Returns a summary."""
    from scipy.optimize import least_squares

    names = fb.coordinates
    itx, ity = names.index("pelvis_tx"), names.index("pelvis_ty")
    ij = [names.index(n) for n in DS_JOINTS]
    w = full_load_fraction(foot_load_weights(cfg, t))
    X = np.zeros((len(t), 2 + len(ij)))
    x_prev = np.zeros(2 + len(ij))
    err = []
    for k in range(len(t)):
        q0 = Q[k].copy()
        fb.set_coordinates(ctx, dict(zip(names, q0)))
        b0 = fb.sphere_bottoms_world(ctx)

        def residual(x):
            q = q0.copy()
            q[itx] += x[0]
            q[ity] += x[1]
            q[ij] += x[2:]
            fb.set_coordinates(ctx, dict(zip(names, q)))
            b = fb.sphere_bottoms_world(ctx)
            r = [1e3 * (fb.plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model])[0] - target_m[k])]
            for j, side in enumerate(("r", "l")):
                if w[k, j] > 0:
                    for n_, p0 in b0.items():
                        if f"_{side}_" in n_:
                            r.extend(1e3 * w[k, j] * (b[n_][[0, 2]] - p0[[0, 2]]))
            return np.concatenate([r, np.degrees(x[2:])])

        sol = least_squares(residual, x_prev, method="lm", xtol=1e-10)
        X[k] = sol.x
        x_prev = sol.x.copy()
        err.append(float(residual(sol.x)[0]))
    if smooth_s > 0:
        from scipy.ndimage import gaussian_filter1d

        X = gaussian_filter1d(X, smooth_s / float(np.median(np.diff(t))), axis=0, mode="nearest")
    Q[:, itx] += X[:, 0]
    Q[:, ity] += X[:, 1]
    Q[:, ij] += X[:, 2:]
    return {"rule": "centre of mass forward on the measured AP-GRF path, loaded feet fixed (recorded_com_forward_m)",
            "rms_com_error_before_smoothing_mm": float(np.sqrt(np.mean(np.square(err)))),
            "max_com_error_before_smoothing_mm": float(np.max(np.abs(err))),
            "max_pelvis_forward_change_mm": float(1e3 * np.max(np.abs(X[:, 0]))),
            "max_joint_change_deg": dict(zip(DS_JOINTS, [float(v) for v in np.max(np.abs(np.degrees(X[:, 2:])), axis=0)]))}


def _calcn_pitch_deg(fb, ctx, side: str) -> float:
    """Inclination (deg, toe up +) of the calcn_<side> x axis (posterior -> anterior) to the floor."""
    R = fb.plant.GetBodyByName(f"calcn_{side}", fb.model).EvalPoseInWorld(ctx).rotation().matrix()
    return float(np.degrees(np.arcsin(np.clip(R[2, 0], -1.0, 1.0))))


def recorded_com_height_m(cfg, t, z_geom_m) -> np.ndarray:
    """Whole-body centre-of-mass height (m) at the reference times ``t`` (s) that the measured
    ground reaction force implies (``gait.com_height: recorded_grf``).

    Newton: the vertical acceleration of the centre of mass is a = (F_R + F_L) / m - g, with the
    total measured vertical GRF of subject01 (both plates, 1 kHz; at the replayed time beyond the
    recording with the periodic continuation) and the subject's mass m = 72.6 kg (the acceleration
    does not depend on the body's mass, so it transfers to this 80 kg model). Over the recorded
    cycle (right heel strike to the next) the mean total force is 1.0036 body weights where steady
    walking needs exactly 1 (no net vertical acceleration over a cycle); that mean excess
    (0.035 m/s², a force-plate offset or a mass error of 0.4 %) is removed, otherwise it integrates
    to a 6 mm quadratic drift over 1.85 s. The acceleration is integrated twice; the two
    integration constants (the initial height and vertical velocity) are fitted by least squares
    to ``z_geom_m``, the centre-of-mass height of the geometric reference (feet on the floor), so
    the target keeps that reference's mean height and only its shape comes from the force
    record. Measured on the gait_acl settings (Dec 2026): the geometric reference differs from
    this path by 4.3 mm RMS (up to 9 mm) and accelerates upwards at +0.58 g at the left toe-off
    where the measured force says +0.12 g."""
    return _grf_implied_com_m(cfg, t, z_geom_m, "vy", "gait.com_height")


def _ground_rules(fb, cfg, ctx, t, Q, pen, smooth_s=0.0, clearance_m=0.0, deflection=False, com_target_m=None,
                  pitch_target_deg=None):
    """Correction of the reference against the floor, in place (``gait.double_support:
    loaded_feet_on_ground``; ``gait.swing_clearance``).

    Double support: placing the lowest sphere on the ground leaves the other foot in the air where
    subject01 had both feet loaded: this model's segments are not the subject's, so the IK angles
    that put both of the subject's feet on the floor do not put both of ours there (at the recorded
    right heel strike the right heel is 24 mm up; 17 mm with ``gait.toes: flat_in_stance``).
    Swing: the same mismatch leaves the swinging foot's toe 4–6 mm above the floor at mid-swing
    where the subject's toe cleared it by 15–18 mm (:func:`recorded_toe_clearance_mm`); in the
    simulation the stance leg sinks a few mm below its reference under body weight and the swing
    toe strikes the floor (the "mid-stance hop": 3.6 kN on the left toe at 1.05 s).

    For every frame a small least-squares IK changes the pelvis height and the sagittal angles of
    both legs (:data:`DS_JOINTS`) as little as possible (1° of change costs as much as 1 mm of
    floor error) so that (i) the lowest sphere of each loaded foot is on the ground, weighted by the
    foot's recorded load (full at :data:`DS_FULL_LOAD_BW` of body weight), (ii) no sphere is
    below it, (iii) in the middle of each recorded swing (20–80 % of it, weight sin² rising to 1 at
    mid-swing) the swinging foot's lowest sphere is at least ``clearance_m`` above the ground. With
    ``deflection`` the loaded foot's target depth is the static deflection of its spheres under the
    recorded load (scaled by the body-weight ratio; :func:`static_sinking_m` with k =
    :func:`foot_contact_stiffness_N_per_m`), in place of the placement penetration ``pen`` (added
    to it, every touching sphere would carry k·pen = 200 N more than the record: measured, the
    reference then asked 1247 N of the left foot in single stance where the scaled record has
    860 N, and 1420 N of the flat right foot at 0.78 s for 824 N): a heel alone under body weight
    sinks 8 mm, about half the swing toe's clearance. With ``com_target_m`` (per frame, m; see
    :func:`recorded_com_height_m`) every frame also has (iv) the whole-body centre of mass at that
    height (1 mm of it costs as much as 1 mm of floor error). With ``pitch_target_deg`` ((n, 2),
    right/left; :func:`recorded_foot_pitch_deg`) each loaded foot's calcn pitch relative to its
    pitch in the neutral posture (all coordinates 0: the foot flat) follows the subject's, weighted
    by the foot's load (1° costs as much as 1 mm of floor error). The
    correction is then smoothed in time (Gaussian, ``smooth_s``) so that it does not switch on and
    off within a frame. Returns a summary (max changes, floor errors)."""
    from scipy.optimize import least_squares

    names = fb.coordinates
    ity = names.index("pelvis_ty")
    ij = [names.index(n) for n in DS_JOINTS]
    recorded = foot_load_weights(cfg, t)
    w = full_load_fraction(recorded)
    # recorded load per foot on this model (scaled by the body-weight ratio), N
    load = recorded * fb.mass_kg(ctx) / SUBJECT01_MASS_KG if deflection else np.zeros((len(t), 2))
    k_contact = foot_contact_stiffness_N_per_m(fb)
    # swing weights on the source time of each frame (the recorded events)
    pc = continuation_for(cfg)
    ts = pc.source_time(t) if pc is not None else t
    ev = recorded_events(cfg)
    sw = np.zeros((len(t), 2))
    if clearance_m > 0:
        for j, side in enumerate(("right", "left")):
            for a in ev[side]["toe_offs_s"]:
                nxt = [h for h in ev[side]["heel_strikes_s"] if h > a]
                if not nxt:
                    continue
                ph = (ts - a) / (nxt[0] - a)
                m = (ph > 0.2) & (ph < 0.8)
                sw[m, j] = np.sin(np.pi * (ph[m] - 0.2) / 0.6) ** 2
    pitch0 = None
    if pitch_target_deg is not None:
        fb.set_coordinates(ctx, {n: 0.0 for n in names})
        pitch0 = [_calcn_pitch_deg(fb, ctx, s_) for s_ in ("r", "l")]
    X = np.zeros((len(t), 1 + len(ij)))
    resid_mm, com_err_mm, pitch_err_deg = [], [], []
    x_prev = np.zeros(1 + len(ij))
    for k in range(len(t)):
        if not (min(w[k]) > 0.0 or max(sw[k]) > 0.0 or com_target_m is not None
                or (pitch_target_deg is not None and max(w[k]) > 0.0)):
            x_prev[:] = 0.0
            continue
        q0 = Q[k].copy()

        def pose(x):
            q = q0.copy()
            q[ity] += x[0]
            q[ij] += x[1:]
            fb.set_coordinates(ctx, dict(zip(names, q)))
            return fb.sphere_bottoms_world(ctx)

        def residual(x):
            b = pose(x)
            r = []
            for j, side in enumerate(("r", "l")):
                zs = np.array([p[2] for n_, p in b.items() if f"_{side}_" in n_])
                z = zs.min()
                # with the deflection rule the recorded load alone sets the depth (the placement
                # penetration pen would add k*pen per touching sphere: 200 N each)
                depth = static_sinking_m(zs - z, load[k, j], k_contact) if deflection else pen
                r.append(1e3 * w[k, j] * (z + depth))  # loaded foot at its loaded depth (mm)
                r.append(1e3 * max(0.0, -depth - z))  # never deeper
                r.append(1e3 * sw[k, j] * max(0.0, clearance_m - z))  # swing clearance
            if com_target_m is not None:  # centre of mass on the force record's path (mm)
                r.append(1e3 * (fb.plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model])[2] - com_target_m[k]))
            if pitch_target_deg is not None:  # loaded foot at the subject's pitch to the floor (deg)
                for j, side in enumerate(("r", "l")):
                    r.append(w[k, j] * (_calcn_pitch_deg(fb, ctx, side) - pitch0[j] - pitch_target_deg[k, j]))
            return np.concatenate([r, np.degrees(x[1:])])

        sol = least_squares(residual, x_prev, method="lm", xtol=1e-10)
        X[k] = sol.x
        x_prev = sol.x.copy()
        res = residual(sol.x)
        resid_mm.append(float(np.max(np.abs(res[:6]))))
        if com_target_m is not None:
            com_err_mm.append(float(res[6]))
        if pitch_target_deg is not None:
            i0 = 7 if com_target_m is not None else 6
            pitch_err_deg.append(float(np.max(np.abs(res[i0:i0 + 2]))))
    if smooth_s > 0:
        from scipy.ndimage import gaussian_filter1d

        X = gaussian_filter1d(X, smooth_s / float(np.median(np.diff(t))), axis=0, mode="nearest")
    Q[:, ity] += X[:, 0]
    Q[:, ij] += X[:, 1:]
    return {"rule": ("loaded feet on the ground (recorded GRF) + mid-swing toe clearance, least-squares IK of "
                     "pelvis height + sagittal leg angles, smoothed"),
            "swing_clearance_mm": 1e3 * clearance_m, "smooth_s": smooth_s,
            "frames_solved": len(resid_mm), "frames": len(t),
            "max_pelvis_height_change_mm": float(1e3 * np.max(np.abs(X[:, 0]))),
            "max_joint_change_deg": dict(zip(DS_JOINTS, [float(v) for v in np.max(np.abs(np.degrees(X[:, 1:])), axis=0)])),
            "max_floor_error_before_smoothing_mm": max(resid_mm) if resid_mm else 0.0,
            "com_height": ({"rule": "centre of mass on the measured-GRF path (recorded_com_height_m)",
                            "rms_error_before_smoothing_mm": float(np.sqrt(np.mean(np.square(com_err_mm)))),
                            "max_error_before_smoothing_mm": float(np.max(np.abs(com_err_mm)))}
                           if com_target_m is not None else "geometric"),
            "foot_pitch": ({"rule": "loaded foot at subject01's pitch to the floor (recorded_foot_pitch_deg)",
                            "max_load_weighted_error_before_smoothing_deg": float(np.max(pitch_err_deg))}
                           if pitch_target_deg is not None else "none")}


def standing_posture(fb, pen_m: float) -> dict:
    """The standing posture: neutral joints except both ankles dorsiflexed by the angle a that puts
    the whole-body centre of mass above the middle (fore-aft) of the feet's contact spheres, with
    the feet flat (pelvis tilt −a: the whole body leans forward about the ankles as one piece) and
    the lowest sphere ``pen_m`` into the ground."""
    plant = fb.plant
    ctx = plant.CreateDefaultContext()

    def place(a):
        pose = {n: 0.0 for n in fb.coordinates}
        pose["ankle_angle_r"] = pose["ankle_angle_l"] = a
        pose["pelvis_tilt"] = -a
        fb.set_coordinates(ctx, pose)
        return pose

    def com_offset(a):
        place(a)
        bottoms = np.array(list(fb.sphere_bottoms_world(ctx).values()))
        com = plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model])
        return com[0] - 0.5 * (bottoms[:, 0].min() + bottoms[:, 0].max())

    lo, hi = -0.3, 0.3
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        if com_offset(mid) > 0:
            hi = mid
        else:
            lo = mid
    pose = place(0.5 * (lo + hi))
    pose["pelvis_ty"] = -fb.lowest_sphere_z(ctx) - pen_m
    return pose


# ---------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------


def _monitor(fb, min_pelvis_height_m):
    plant = fb.plant
    body = plant.GetBodyByName("pelvis", fb.model)

    def monitor(root_context):
        pc = plant.GetMyContextFromRoot(root_context)
        x = plant.GetPositionsAndVelocities(pc)
        t = root_context.get_time()
        if not np.all(np.isfinite(x)):
            return EventStatus.Failed(plant, f"monitor 'finite_state': NaN/Inf in the state at t = {t:.3f} s")
        z = body.EvalPoseInWorld(pc).translation()[2]
        if z < min_pelvis_height_m:
            return EventStatus.Failed(plant, f"monitor 'fall': pelvis {z:.3f} m above the ground at t = {t:.3f} s "
                                            f"(limit {min_pelvis_height_m:.2f} m): the model fell")
        return EventStatus.DidNothing()

    return monitor


def _simulate(diagram, context, fb, t_end, scenario, progress, label, min_pelvis_height_m=0.5):
    simulator = Simulator(diagram, context)
    ApplySimulatorConfig(scenario.simulator_config, simulator)
    simulator.set_monitor(_monitor(fb, min_pelvis_height_m))
    simulator.Initialize()
    n = max(1, int(np.ceil(t_end / 0.1)))
    try:
        for k in range(1, n + 1):
            simulator.AdvanceTo(t_end * k / n)
            if progress is not None:
                progress(k / n, label)
    except RuntimeError as e:
        raise SimulationFailed(f"gait ({label}): {e}") from None
    return simulator


def run_forward(scenario, progress=None, instrument=None) -> ExperimentResult:
    """LifeMOD's second stage: forward dynamics driven by the efforts recorded in the tracking
    stage ("trained" actuators). First the tracking run (stiff servos, the inverse-dynamics stage)
    records every joint's torque; then the same model is driven by those torques as feed-forward
    plus servos at ``forward_gain_fraction`` of the stiffness (the PD corrections), with the same
    weak pelvis marker. Reports both stages."""
    cfg = scenario.gait

    def part(a, b):
        return (lambda f, m: progress(a + (b - a) * f, m)) if progress is not None else None

    import time as _time

    _w0 = _time.perf_counter()
    inverse = run_tracking(scenario, part(0.0, 0.5), instrument=instrument)
    _w1 = _time.perf_counter()
    names = list(inverse.summary["joint_torque_peak_N_m"])
    tt = inverse.timeseries["time_s"]
    U = np.column_stack([inverse.timeseries[f"{n}_torque_N_m"] for n in names])
    knee_ff = None
    if cfg.right_knee == "detailed":
        knee_ff = -inverse.timeseries["knee_angle_r_torque_N_m"]  # back to the JCS flexion sign
    fwd = run_tracking(scenario, part(0.5, 1.0), feedforward=(tt, U, knee_ff),
                       gain_scale=cfg.gain_scale * cfg.forward_gain_fraction, instrument=instrument)
    s = fwd.summary
    s["wall_time_s"] = {"tracking_stage": _w1 - _w0, "forward_stage": _time.perf_counter() - _w1}
    s["mode"] = "forward"
    s["method"] = (f"forward dynamics: recorded tracking-stage torques as feed-forward + PD corrections at "
                   f"{cfg.forward_gain_fraction:g} x the tracking stiffness; same weak pelvis marker")
    s["inverse_stage"] = {k: inverse.summary[k] for k in ("rms_tracking_error", "max_tracking_error_deg",
                                                          "pelvis_marker", "grf_right_vertical")}
    return fwd


#: subject01_walk1 events from the recorded GRF (20 N threshold; ``recorded_events``).
EVENT_THRESHOLD_N = 20.0


def recorded_events(cfg) -> dict:
    """Heel strikes and toe-offs (s) of each foot in the recorded GRF (vertical force crossing
    20 N), and the right gait cycle: first right heel strike after the trial start to the next."""
    grf = read_mot(WALK_DIR / cfg.grf_file)
    out = {}
    for side, col in (("right", "ground_force_vy"), ("left", "1_ground_force_vy")):
        on = grf[col] > EVENT_THRESHOLD_N
        hs = grf.time[1:][on[1:] & ~on[:-1]]
        to = grf.time[1:][~on[1:] & on[:-1]]
        out[side] = {"heel_strikes_s": [float(x) for x in hs], "toe_offs_s": [float(x) for x in to]}
    hs = [h for h in out["right"]["heel_strikes_s"] if h >= cfg.start_s]
    t_hs, t_next = hs[0], hs[1]
    to = [x for x in out["right"]["toe_offs_s"] if t_hs < x < t_next]
    out["cycle"] = {"heel_strike_s": t_hs, "next_heel_strike_s": t_next, "duration_s": t_next - t_hs,
                    "toe_off_s": to[0] if to else None,
                    "stance_percent": 100.0 * (to[0] - t_hs) / (t_next - t_hs) if to else None}
    return out


def hold_standing_posture(builder, fb, cfg) -> dict:
    """The standing posture (coordinate name -> value) as the joint servos' constant target."""
    pose = standing_posture(fb, 1e-3 * cfg.ground_penetration_mm)
    qd = np.array([pose[n] for n in fb.actuated])
    src = builder.AddNamedSystem("posture", ConstantVectorSource(np.concatenate([qd, np.zeros_like(qd)])))
    builder.Connect(src.get_output_port(), fb.plant.get_desired_state_input_port(fb.model))
    return pose


def log_foot_forces(builder, fb, period_s: float):
    """A logger of the per-foot ground reaction forces (FootForces output)."""
    feet = builder.AddNamedSystem("foot_forces", FootForces(fb.plant, fb))
    builder.Connect(fb.plant.get_contact_results_output_port(), feet.get_input_port(0))
    return LogVectorOutput(feet.get_output_port(0), builder, period_s)


def run_standing(scenario, progress=None) -> ExperimentResult:
    cfg = scenario.gait
    builder = DiagramBuilder()
    fb = add_full_body(builder, plant_config_for(scenario), gain_scale=cfg.gain_scale)
    plant = fb.plant
    pose = hold_standing_posture(builder, fb, cfg)
    period = scenario.output.sample_period_s
    log_x = LogVectorOutput(plant.get_state_output_port(), builder, period)
    log_u = LogVectorOutput(plant.get_net_actuation_output_port(fb.model), builder, period)
    log_f = log_foot_forces(builder, fb, period)
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    fb.init_context(pc)
    fb.set_coordinates(pc, pose)
    _simulate(diagram, context, fb, cfg.standing_duration_s, scenario, progress, "standing")
    times = log_x.FindLog(context).sample_times()
    X = log_x.FindLog(context).data().T
    U = log_u.FindLog(context).data().T
    Fg = log_f.FindLog(context).data().T
    pelvis = plant.GetBodyByName("pelvis", fb.model)
    ctx = plant.CreateDefaultContext()
    nq = plant.num_positions()
    zp, com = [], []
    for x in X:
        plant.SetPositions(ctx, x[:nq])
        zp.append(pelvis.EvalPoseInWorld(ctx).translation()[2])
        com.append(plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model]))
    zp, com = np.array(zp), np.array(com)
    table = {"time_s": times, "pelvis_height_m": zp, "com_x_m": com[:, 0], "com_y_m": com[:, 1], "com_z_m": com[:, 2],
             "grf_right_z_N": Fg[:, 2], "grf_left_z_N": Fg[:, 5]}
    for j, name in enumerate(fb.actuated):
        table[f"{name}_deg"] = np.degrees(X[:, fb.index[name][0]])
        table[f"{name}_torque_N_m"] = U[:, j]
    band = 1e-3 * cfg.standing_band_mm
    dev = float(np.max(np.abs(zp - zp[0])))
    mass = fb.mass_kg(pc)
    tail = times >= times[-1] - 0.5
    summary = {
        "experiment": "gait", "mode": "standing",
        "model": {"mass_kg": mass, "standing_height_m": fb.data["standing"]["height_m"],
                  "ankle_dorsiflexion_deg": float(np.degrees(pose["ankle_angle_r"]))},
        "duration_s": float(times[-1]),
        "pelvis_height_start_m": float(zp[0]), "pelvis_height_end_m": float(zp[-1]),
        "pelvis_height_max_deviation_mm": 1e3 * dev, "band_mm": cfg.standing_band_mm,
        "holds": bool(dev <= band),
        "com_drift_mm": float(1e3 * np.linalg.norm(com[-1, :2] - com[0, :2])),
        "grf_total_end_N": float(np.mean(Fg[tail, 2] + Fg[tail, 5])), "body_weight_N": mass * G,
        "max_joint_torque_N_m": {n: float(np.max(np.abs(U[:, j]))) for j, n in enumerate(fb.actuated)},
        "comparisons": [],
    }
    figures = {}
    if scenario.output.plots:
        figures = _standing_figures(table, summary)
    return ExperimentResult(timeseries=table, summary=summary, figures=figures)


class KneeCocontraction(LeafSystem):
    """Stand-in for the knee muscles' co-contraction in the detailed knee (the thesis's LifeMOD body
    had trained muscles; this one has none): a constant compressive force ``force_N`` pulling the
    tibia towards the femur along the line from a tibial point (``p_T``, tibia frame, on the shaft)
    to a femoral point (``p_F``, femur frame, on the shaft), i.e. along the limb, loading both
    condyles. Applied only while ``active(t)``."""

    def __init__(self, femur, tibia, p_F, p_T, force_N):
        super().__init__()
        self._f, self._t = femur, tibia
        self._if, self._it = int(femur.index()), int(tibia.index())
        self._pF, self._pT = np.asarray(p_F, float), np.asarray(p_T, float)
        self._F = float(force_N)
        self.DeclareAbstractInputPort("body_poses", AbstractValue.Make([RigidTransform()]))
        self.DeclareAbstractOutputPort("spatial_forces", lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
                                       self._calc)

    def _calc(self, context, output):
        poses = self.get_input_port(0).Eval(context)
        a = poses[self._if].multiply(self._pF)
        b = poses[self._it].multiply(self._pT)
        u = (a - b) / max(np.linalg.norm(a - b), 1e-9)
        out = []
        for body, p, sign in ((self._t, self._pT, 1.0), (self._f, self._pF, -1.0)):
            f = ExternallyAppliedSpatialForce()
            f.body_index = body.index()
            f.p_BoBq_B = p
            f.F_Bq_W = SpatialForce(np.zeros(3), sign * self._F * u)
            out.append(f)
        output.set_value(out)


class KneeFlexionServo(LeafSystem):
    """Explicit PD on the detailed knee's JCS flexion towards the recorded knee angle (flexion =
    −knee_angle_r) and its rate; the five other knee coordinates stay free (ligaments, contact).
    Output: the plant's applied generalized force (only the flexion entry) and the torque (N·m)."""

    def __init__(self, plant, iq, iv, t_grid, flexion, kp, kd, feedforward=None):
        super().__init__()
        self._ff = feedforward  # (times, torque) or None
        self._nq, self._nv = plant.num_positions(), plant.num_velocities()
        self._iq, self._iv = iq, iv
        self._f = CubicSpline(t_grid, flexion)
        self._df = self._f.derivative()
        self._t1 = float(t_grid[-1])
        self._kp, self._kd = kp, kd
        self.DeclareVectorInputPort("state", self._nq + self._nv)
        self.DeclareVectorOutputPort("generalized_force", self._nv, self._calc)
        self.DeclareVectorOutputPort("torque", 1, self._calc_torque)

    def torque(self, context):
        t = min(context.get_time(), self._t1)
        x = self.get_input_port(0).Eval(context)
        tau = -self._kp * (x[self._iq] - self._f(t)) - self._kd * (x[self._nq + self._iv] - self._df(t))
        if self._ff is not None:
            tau += float(np.interp(context.get_time(), self._ff[0], self._ff[1]))
        return tau

    def _calc(self, context, output):
        tau = np.zeros(self._nv)
        tau[self._iv] = self.torque(context)
        output.SetFromVector(tau)

    def _calc_torque(self, context, output):
        output.SetFromVector([self.torque(context)])


def run_tracking(scenario, progress=None, feedforward=None, gain_scale=None, instrument=None) -> ExperimentResult:
    """The tracking stage (see the module docstring). ``feedforward`` = (times (n,), torques (n,
    n_actuated) in actuator order, knee flexion torque (n,) or None) adds recorded efforts to the
    servos (the forward stage); ``gain_scale`` overrides ``gait.gain_scale``. ``instrument``
    (optional) is called as ``instrument(builder, fb, info)`` before the diagram is built
    (``info``: t0, t1, the reference spline and coordinate names); it may add systems and returns
    {column prefix: (vector log sink, [column names])}; the logged columns are added to the
    time series (knee_drake.experiments.gait_knee uses it for the knee muscles and diagnostics)."""
    cfg = scenario.gait
    gain_scale = cfg.gain_scale if gain_scale is None else gain_scale
    builder = DiagramBuilder()
    detailed = cfg.right_knee == "detailed"
    if detailed:
        # Two spare force inputs (pelvis marker, co-contraction) + those ``instrument`` asks for.
        n_extra = 2 + int(getattr(instrument, "num_force_inputs", 0))
        fb = add_full_body(builder, knee_plant_config(scenario.plant_config, scenario.knee.articular),
                           gain_scale=gain_scale, right_knee=scenario.knee, num_extra_force_inputs=n_extra)
    else:
        fb = add_full_body(builder, plant_config_for(scenario), gain_scale=gain_scale)
    plant = fb.plant
    t_ik, Q, (t0, t1) = reference_motion(fb, cfg)
    names = fb.coordinates
    spline = CubicSpline(t_ik, Q, axis=0)
    dspline = spline.derivative()
    # Desired actuated state [q, v] as a trajectory in simulation time (0 = t0 of the trial).
    t_grid = np.arange(t0, t1 + 1e-9, 0.005)
    ia = [names.index(n) for n in fb.actuated]
    qd = spline(t_grid)[:, ia]
    pp = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(t_grid - t0, qd.T, dspline(t_grid[0])[ia].reshape(-1, 1),
                                                                  dspline(t_grid[-1])[ia].reshape(-1, 1))
    traj = builder.AddNamedSystem("ik_targets", TrajectorySource(pp, output_derivative_order=1))
    builder.Connect(traj.get_output_port(), plant.get_desired_state_input_port(fb.model))
    if feedforward is not None:
        tf, Uf = feedforward[0], feedforward[1]
        if Uf.shape[1] != len(fb.actuated):
            raise KneeDrakeError(f"gait: feed-forward has {Uf.shape[1]} torques, the model {len(fb.actuated)} actuators")
        ffsrc = builder.AddNamedSystem("recorded_efforts", TrajectorySource(PiecewisePolynomial.FirstOrderHold(tf, Uf.T)))
        builder.Connect(ffsrc.get_output_port(), plant.get_actuation_input_port(fb.model))
    # Pelvis trajectory marker.
    ip = [names.index(c) for c in PELVIS_COORDS]
    pelvis = plant.GetBodyByName("pelvis", fb.model)
    ctx0 = plant.CreateDefaultContext()
    p0 = pelvis.EvalPoseInWorld(ctx0).translation()
    marker = builder.AddNamedSystem("pelvis_marker", PelvisMarker(
        plant, pelvis, t_grid - t0, spline(t_grid)[:, ip], p0, cfg.pelvis_spring_N_per_m, cfg.pelvis_damping_N_s_per_m,
        cfg.pelvis_spring_N_m_per_rad, cfg.pelvis_damping_N_m_s_per_rad))
    builder.Connect(plant.get_body_poses_output_port(), marker.get_input_port(0))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), marker.get_input_port(1))
    if detailed:
        builder.Connect(marker.get_output_port(0), fb.knee.spare_force_inputs[0])
        cc = builder.AddNamedSystem("knee_cocontraction", KneeCocontraction(
            fb.knee.femur, fb.knee.tibia, [0.0, 0.20, 0.0], [0.0, -0.10, 0.0], cfg.knee_cocontraction_N))
        builder.Connect(plant.get_body_poses_output_port(), cc.get_input_port(0))
        builder.Connect(cc.get_output_port(0), fb.knee.spare_force_inputs[1])

        ik = names.index("knee_angle_r")
        kp = gain_scale * DEFAULT_GAINS["knee"][0]
        ff = (feedforward[0], feedforward[2]) if feedforward is not None and feedforward[2] is not None else None
        servo = builder.AddNamedSystem("knee_flexion_servo", KneeFlexionServo(
            plant, fb.index["knee_angle_r"][0], fb.index["knee_angle_r"][1], t_grid - t0, -spline(t_grid)[:, ik],
            kp, cfg.knee_servo_kd_over_kp_s * kp, feedforward=ff))
        builder.Connect(plant.get_state_output_port(), servo.get_input_port(0))
        builder.Connect(servo.get_output_port(0), plant.get_applied_generalized_force_input_port())
    else:
        builder.Connect(marker.get_output_port(0), plant.get_applied_spatial_force_input_port())
    period = scenario.output.sample_period_s
    log_x = LogVectorOutput(plant.get_state_output_port(), builder, period)
    knee_logs = {}
    if detailed:
        knee_logs["torque"] = LogVectorOutput(servo.get_output_port(1), builder, period)
        knee_logs["force"] = LogVectorOutput(fb.knee.ligaments.GetOutputPort("force"), builder, period)
        knee_logs["contact"] = LogVectorOutput(fb.knee.contact_reporter.get_output_port(), builder, period)
    log_u = LogVectorOutput(plant.get_net_actuation_output_port(fb.model), builder, period)
    log_m = LogVectorOutput(marker.get_output_port(1), builder, period)
    log_f = log_foot_forces(builder, fb, period)
    extra_logs = instrument(builder, fb, {
        "t0": t0, "t1": t1, "spline": spline, "names": names, "feedforward": feedforward,
        "spare_force_inputs": fb.knee.spare_force_inputs[2:] if detailed else []}) if instrument is not None else {}
    diagram = builder.Build()
    context = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(context)
    fb.init_context(pc)
    q_init = spline(t0)
    v_init = dspline(t0)
    q = plant.GetPositions(pc).copy()
    v = np.zeros(plant.num_velocities())
    for k, n in enumerate(names):
        q[fb.index[n][0]] = fb.sign.get(n, 1.0) * q_init[k]
        v[fb.index[n][1]] = fb.sign.get(n, 1.0) * v_init[k]
    plant.SetPositions(pc, q)
    plant.SetVelocities(pc, v)
    duration = t1 - t0
    _simulate(diagram, context, fb, duration, scenario, progress, "tracking")
    times = log_x.FindLog(context).sample_times()
    X = log_x.FindLog(context).data().T
    U = log_u.FindLog(context).data().T
    M = log_m.FindLog(context).data().T
    Fg = log_f.FindLog(context).data().T
    ref = spline(times + t0)
    table = {"time_s": times, "trial_time_s": times + t0}
    rms = {}
    nq_all = plant.num_positions()
    for k, n in enumerate(names):
        iq, iv = fb.index[n]
        sim_q = fb.sign.get(n, 1.0) * X[:, iq]
        if n in PELVIS_COORDS[:3]:
            table[f"{n}_m"] = sim_q
            table[f"{n}_ref_m"] = ref[:, k]
            rms[n] = float(1e3 * np.sqrt(np.mean((sim_q - ref[:, k]) ** 2)))  # mm
        else:
            table[f"{n}_deg"] = np.degrees(sim_q)
            table[f"{n}_ref_deg"] = np.degrees(ref[:, k])
            rms[n] = float(np.degrees(np.sqrt(np.mean((sim_q - ref[:, k]) ** 2))))
    for j, n in enumerate(fb.actuated):
        table[f"{n}_torque_N_m"] = U[:, j]
    for k, c in enumerate("xyz"):
        table[f"pelvis_marker_force_{c}_N"] = M[:, k]
    table["pelvis_marker_power_W"] = M[:, 6]
    for k, c in enumerate("xyz"):
        table[f"grf_right_{c}_N"] = Fg[:, k]
        table[f"grf_left_{c}_N"] = Fg[:, 3 + k]
    for _prefix, (sink, columns) in extra_logs.items():
        data = sink.FindLog(context).data()
        for j, col in enumerate(columns):
            table[col] = data[j]
    w_meas = foot_load_weights(cfg, times + t0)
    table["measured_grf_right_z_N"] = w_meas[:, 0]
    table["measured_grf_left_z_N"] = w_meas[:, 1]
    # Work: pelvis marker vs joint servos (absolute work).
    qdot = np.column_stack([X[:, nq_all + fb.index[n][1]] for n in fb.actuated])
    joint_power = np.sum(np.abs(U * qdot), axis=1)
    knee_summary = None
    if detailed:
        tk = knee_logs["torque"].FindLog(context).data().T[:, 0]
        table["knee_angle_r_torque_N_m"] = -tk  # OpenSim sign (knee_angle_r = -flexion)
        joint_power = joint_power + np.abs(tk * X[:, nq_all + fb.index["knee_angle_r"][1]])
        knee_summary = _knee_results(fb, X, times, table, knee_logs, context, scenario.knee.ligaments.set)
    w_joints = float(np.trapezoid(joint_power, times))
    w_marker = float(np.trapezoid(np.abs(M[:, 6]), times))
    joints_only = [n for n in names if n not in PELVIS_COORDS]
    rms_joints = float(np.sqrt(np.mean([rms[n] ** 2 for n in joints_only])))
    mass = fb.mass_kg(pc)
    bw = mass * G
    fz_r = Fg[:, 2]
    peaks = _two_peaks(times, fz_r)
    grf_meas = _measured_grf(cfg, t0, t1)
    id_cmp = _id_comparison(cfg, times + t0, table, mass)
    summary = {
        "experiment": "gait", "mode": "tracking",
        "method": "PD joint servos (implicit, SAP) tracking the IK angles + weak pelvis trajectory-marker spring",
        "trial": {"ik_file": cfg.ik_file, "start_s": t0, "end_s": t1, "belt_speed_m_s": belt_speed(cfg),
                  "pelvis_reference": cfg.pelvis_reference,
                  "reference_progression_speed_m_s": float((spline(t1)[names.index("pelvis_tx")]
                                                            - spline(t0)[names.index("pelvis_tx")]) / (t1 - t0)),
                  "note": "treadmill trial (belt speed from the midfoot markers in stance)"},
        "model": {"mass_kg": mass, "body_weight_N": bw,
                  "right_knee": (f"detailed ({scenario.knee.anatomy} {scenario.knee.articular}, "
                                 f"{scenario.knee.ligaments.condition})" if detailed
                                 else "revolute (gait2354 knee_angle_r axis)")},
        "right_knee": knee_summary,
        "rms_tracking_error": {"joints_deg": rms_joints, "per_coordinate": rms,
                               "units": "deg (rotations), mm (pelvis_tx/ty/tz)"},
        "max_tracking_error_deg": float(max(rms[n] for n in joints_only)),
        "pelvis_marker": {"work_J": w_marker, "joint_work_J": w_joints,
                          "work_ratio": w_marker / w_joints if w_joints > 0 else None,
                          "max_force_N": float(np.max(np.linalg.norm(M[:, :3], axis=1))),
                          "mean_force_z_N": float(np.mean(M[:, 2]))},
        "joint_torque_peak_N_m": {n: float(np.max(np.abs(U[:, j]))) for j, n in enumerate(fb.actuated)},
        "id_comparison": id_cmp,
        "grf_right_vertical": {"peaks_N": peaks, "peaks_BW": [p / bw for p in peaks] if peaks else None,
                               "max_N": float(np.max(fz_r)), "measured_subject01": grf_meas},
        "comparisons": [
            targets.compare("e6_grf_peak1_BW", peaks[0] / bw if peaks else None,
                            model=_target_model(scenario) if detailed else "revolute"),
            targets.compare("e6_grf_peak2_BW", peaks[1] / bw if peaks and len(peaks) > 1 else None,
                            model=_target_model(scenario) if detailed else "revolute"),
        ],
    }
    figures = _tracking_figures(table, summary, joints_only) if scenario.output.plots else {}
    return ExperimentResult(timeseries=table, summary=summary, figures=figures)


def _target_model(scenario):
    c = scenario.knee.ligaments.condition
    return {"intact": "intact", "no_aacl": "no_aacl"}.get(c)


def _knee_results(fb, X, times, table, knee_logs, context, ligament_set: str = "bundles12"):
    """JCS angles, reference-point translation, ligament forces and contact of the detailed knee
    during tracking, into ``table``; a summary with the terminal-swing values (the last 10 % of the
    right swing before the right heel strike, thesis Figs 4.19–4.21)."""
    knee = fb.knee
    plant = fb.plant
    ctx = plant.CreateDefaultContext()
    nq = plant.num_positions()
    n = len(times)
    ang = np.zeros((n, 3))
    R = np.zeros((n, 3, 3))
    p = np.zeros((n, 3))
    for i in range(n):
        plant.SetPositions(ctx, X[i, :nq])
        ang[i] = knee.jcs(ctx)
        Xft = knee.X_FT(ctx)
        R[i], p[i] = Xft.rotation().matrix(), Xft.translation()
    ref = knee.anatomy.reference_point_m
    trans = reference_point_translation((R, p), ref, ref)  # from the MRI (0°) pose
    table["knee_r_flexion_deg"] = np.degrees(ang[:, 0])
    table["knee_r_adduction_deg"] = np.degrees(ang[:, 1])
    table["knee_r_internal_rotation_deg"] = np.degrees(ang[:, 2])
    table["knee_r_ref_anterior_mm"] = 1e3 * trans[:, 0]
    table["knee_r_ref_proximal_mm"] = 1e3 * trans[:, 1]
    table["knee_r_ref_medial_mm"] = 1e3 * trans[:, 2]
    forces = knee_logs["force"].FindLog(context).data().T
    names = list(knee.ligaments.bundle_names)
    for j, name in enumerate(names):
        table[f"force_{name}_N"] = forces[:, j]
    if ligament_set != "bundles12":
        # With a fibre set (knee.ligaments.set: lenhart_fibres) the plotted thesis bundles are the
        # sums of their fibres (bundles12 has these columns already).
        _, groups = load_ligament_set(knee.anatomy, ligament_set)
        for bundle in ("aACL", "pACL", "LCL", "aMCL"):
            cols = [j for j, n in enumerate(names) if n in groups.get(bundle, ())]
            if f"force_{bundle}_N" not in table and cols:
                table[f"force_{bundle}_N"] = forces[:, cols].sum(axis=1)
    contact = knee_logs["contact"].FindLog(context).data().T.reshape(n, len(COMPARTMENTS), PER_COMPARTMENT)
    for i, comp in enumerate(COMPARTMENTS[:2]):
        table[f"contact_{comp}_N"] = contact[:, i, 0]
    fz = table["grf_right_z_N"]
    on = fz > 20.0
    strikes = np.nonzero(on[1:] & ~on[:-1])[0] + 1
    swing_end = int(strikes[0]) if len(strikes) else None
    ts = None
    if swing_end is not None:
        offs = np.nonzero(~on[:swing_end])[0]
        i0 = int(offs[0]) if len(offs) else 0
        i1 = swing_end
        k = max(i0, i1 - max(1, (i1 - i0) // 10))
        sl = slice(k, i1)
        ts = {"window_s": [float(times[k]), float(times[i1 - 1])],
              "ant_translation_mm": float(np.mean(1e3 * trans[sl, 0])),
              "internal_rotation_deg": float(np.mean(np.degrees(ang[sl, 2]))),
              "flexion_deg": float(np.mean(np.degrees(ang[sl, 0])))}
    return {"terminal_swing": ts,
            "internal_rotation_range_deg": [float(np.degrees(ang[:, 2].min())), float(np.degrees(ang[:, 2].max()))],
            "adduction_range_deg": [float(np.degrees(ang[:, 1].min())), float(np.degrees(ang[:, 1].max()))],
            "ref_anterior_range_mm": [float(1e3 * trans[:, 0].min()), float(1e3 * trans[:, 0].max())],
            "max_ligament_force_N": {nm: float(np.max(forces[:, j])) for j, nm in enumerate(knee.ligaments.bundle_names)},
            "max_contact_N": {c: float(np.max(contact[:, i, 0])) for i, c in enumerate(COMPARTMENTS[:2])}}


def _id_comparison(cfg, t_trial, table, mass):
    """Servo torques vs OpenSim's inverse dynamics of the same trial (``id_file``: subject01 on a
    planar model, hip/knee/ankle flexion moments), scaled by the mass ratio: correlation and RMS."""
    try:
        ref = read_mot(WALK_DIR / cfg.id_file)
    except KneeDrakeError:
        return None
    out = {"source": cfg.id_file, "mass_scale": mass / SUBJECT01_MASS_KG}
    for c in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l"):
        col = f"{c}_moment"
        if col not in ref:
            continue
        pc = continuation_for(cfg)
        r = np.interp(pc.source_time(t_trial) if pc is not None else t_trial, ref.time, ref[col]) * mass / SUBJECT01_MASS_KG
        ours = table[f"{c}_torque_N_m"]
        out[c] = {"correlation": float(np.corrcoef(ours, r)[0, 1]), "rms_ours_N_m": float(np.sqrt(np.mean(ours ** 2))),
                  "rms_id_N_m": float(np.sqrt(np.mean(r ** 2)))}
    return out


def _two_peaks(t, f, min_sep_s=0.15):
    """The first two local maxima of the vertical GRF during the first stance with f > 50 N
    (the loading-response and push-off peaks), in N; [] if there is no stance."""
    on = f > 50.0
    if not np.any(on):
        return []
    # first stance: contiguous run of on.
    i0 = int(np.argmax(on))
    i1 = i0
    while i1 + 1 < len(f) and on[i1 + 1]:
        i1 += 1
    seg = f[i0: i1 + 1]
    mid = len(seg) // 2
    p1 = float(np.max(seg[:mid])) if mid > 0 else float(np.max(seg))
    p2 = float(np.max(seg[mid:]))
    return [p1, p2]


def _measured_grf(cfg, t0, t1):
    try:
        grf = read_mot(WALK_DIR / cfg.grf_file)
    except KneeDrakeError:
        return None
    t = grf.time
    m = (t >= t0) & (t <= t1)
    fy = grf["ground_force_vy"][m]
    on = fy > 50
    if not np.any(on):
        return None
    peaks = _two_peaks(t[m], fy)
    return {"peaks_N": peaks, "subject_mass_kg": SUBJECT01_MASS_KG, "peaks_BW": [p / (SUBJECT01_MASS_KG * G) for p in peaks]}


def _standing_figures(table, summary):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    t = table["time_s"]
    ax[0].plot(t, 1e3 * (table["pelvis_height_m"] - table["pelvis_height_m"][0]))
    b = summary["band_mm"]
    ax[0].axhspan(-b, b, color="g", alpha=0.1, label=f"±{b:g} mm band")
    ax[0].set_ylabel("pelvis height change (mm)")
    ax[0].legend()
    ax[1].plot(t, table["grf_right_z_N"], label="right")
    ax[1].plot(t, table["grf_left_z_N"], label="left")
    ax[1].axhline(summary["body_weight_N"] / 2, color="k", ls=":", label="BW/2")
    ax[1].set_ylabel("vertical GRF (N)")
    ax[1].set_xlabel("time (s)")
    ax[1].legend()
    fig.suptitle("Standing (thesis Fig 3.18): joint servos hold the posture")
    return {"standing": fig}


def _tracking_figures(table, summary, joints):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    show = ["hip_flexion_r", "knee_angle_r", "ankle_angle_r", "hip_flexion_l", "knee_angle_l", "ankle_angle_l"]
    fig, axs = plt.subplots(3, 2, figsize=(10, 8), sharex=True)
    t = table["trial_time_s"]
    for ax, n in zip(axs.T.ravel(), show):
        ax.plot(t, table[f"{n}_ref_deg"], "k--", label="IK (recorded)")
        ax.plot(t, table[f"{n}_deg"], label="model")
        ax.set_title(n)
        ax.set_ylabel("deg")
    axs[0, 0].legend()
    fig.suptitle(f"Tracking the recorded gait: RMS error {summary['rms_tracking_error']['joints_deg']:.2f}° (all joints)")
    fig2, ax = plt.subplots(figsize=(8, 4))
    bw = summary["model"]["body_weight_N"]
    ax.plot(t, table["grf_right_z_N"] / bw, "C0", label="model right")
    ax.plot(t, table["grf_left_z_N"] / bw, "C1", label="model left")
    if "measured_grf_right_z_N" in table:
        bw_s = summary["grf_right_vertical"]["measured_subject01"]["subject_mass_kg"] * G
        ax.plot(t, table["measured_grf_right_z_N"] / bw_s, "C0--", label="subject01 right (measured)")
        ax.plot(t, table["measured_grf_left_z_N"] / bw_s, "C1--", label="subject01 left (measured)")
    ax.axhspan(1.1, 1.3, color="g", alpha=0.1, label="normal-gait peak band")
    ax.set_xlabel("trial time (s)")
    ax.set_ylabel("vertical GRF (body weights)")
    ax.set_title("Vertical GRF, tracking stage (revolute knees)")
    ax.legend(fontsize=8)
    fig3, ax3 = plt.subplots(figsize=(8, 4))
    for n in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r"):
        ax3.plot(t, table[f"{n}_torque_N_m"], label=n)
    ax3.set_xlabel("trial time (s)")
    ax3.set_ylabel("servo torque (N·m)")
    ax3.legend()
    return {"tracking_angles": fig, "grf_vertical": fig2, "joint_torques_right": fig3}
