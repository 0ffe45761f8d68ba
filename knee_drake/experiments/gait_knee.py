"""E6 with the detailed right knee: diagnostics, knee muscles, gait-cycle outputs (thesis §4.4).

(Module docstring completed below, after the diagnosis.)
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.systems.framework import LeafSystem
from pydrake.systems.primitives import LogVectorOutput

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
    lines act between femur and tibia only (their hip and ankle moments are left to the servos)."""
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

    from knee_drake.experiments import passive_flexion
    from knee_drake.scenarios import SCENARIOS_DIR, load_scenario

    key = (knee_config.anatomy, knee_config.articular)
    if key not in _PASSIVE_PATH_CACHE:
        sc = load_scenario(SCENARIOS_DIR / "passive_flexion_quasistatic.yaml", ["output.plots=false"])
        knee = dataclasses.replace(sc.knee, anatomy=knee_config.anatomy, articular=knee_config.articular)
        r = passive_flexion.run(dataclasses.replace(sc, knee=knee))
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
        self.DeclareVectorOutputPort("forces", len(self._T), self._calc_forces)

    def _ref_R(self, R_FT):
        from knee_drake.kinematics import R_from_jcs, jcs_angles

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
    from knee_drake.experiments.gait import foot_load_weights

    t = np.arange(t0, t1 + 1e-9, 0.005)
    w = np.clip(foot_load_weights(cfg, t)[:, 0] / (0.2 * 72.6 * G), 0.0, 1.0)
    a = cfg.knee_muscle_tone_swing + (cfg.knee_muscle_tone_stance - cfg.knee_muscle_tone_swing) * w
    return t - t0, a
