"""One drawer sub-test, in named steps: build the knee with the rig and the hand (or the sectioning
servo), run the phases (settle at the angle, engage the foot hold, unloaded reference, load and
hold, reverse), then measure the sub-test's row (translation along the tibia's anterior axis,
coupled rotation, bundle forces and load shares, contact, force balance). SI units inside; the
row and table in mm, deg, N. The procedure: docs/drawer_findings.md."""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.primitives import LogVectorOutput

from knee_drake.build.equilibrium import balance_of, tibia_wrenches
from knee_drake.build.hip_rig import HipRamp
from knee_drake.build.knee import femur_pose_jam
from knee_drake.build.rig_muscles import add_rig_muscles, muscle_columns, rig_pose
from knee_drake.build.simulation import build_knee_sim, knee_kinematics, logged, simulate, timeseries_table
from knee_drake.errors import SimulationFailed
from knee_drake.experiments.drawer.protocol import (AVERAGE_WINDOW_S, CONDITION_CODES, is_settled, protocol, scenario_for,
                                                    tuberosity_point_m, window_drift)
from knee_drake.model.knee_r_coordinates import joint_coordinates
from knee_drake.model.ligament_set import lenhart_group
from knee_drake.systems.drawer_rig import DisplacementDrawer, FootHold
from knee_drake.systems.loading import TibialLoad


@dataclass
class SubtestRun:
    """A built sub-test: the scenario with its condition (and the edits its condition leaves out,
    ``edits_not_applied``), the protocol, the simulation and its context, the hand
    (``handles["load"]``, ``handles["point"]``) and the foot hold (or None)."""

    sc: object
    cfg: object
    test: dict
    pr: dict
    displacement: bool
    progress: object
    edits_not_applied: list = field(default_factory=list)
    sim: object = None
    context: object = None
    foot: object = None
    handles: dict = field(default_factory=dict)

    @property
    def knee(self):
        return self.sim.knee

    @property
    def label(self) -> str:
        test = self.test
        return (f"{test['condition']} {test['flexion_deg']:g}°"
                + (f" torque {test['axial_torque_N_m']:+g} N·m" if test["axial_torque_N_m"] else ""))

    def run_to(self, t_end, what):
        """Advance the simulation to ``t_end`` (s), reporting progress as "<label>: <what>"."""
        t_start = self.context.get_time()
        span = t_end - t_start
        if span <= 0:
            return
        total = self.pr["t_end"]

        def report(f, label):
            if self.progress is not None:
                self.progress(min(1.0, f), label)

        simulate(self.sim, self.context, span, self.sc.simulator_config,
                 progress=lambda f, _: report((t_start + f * span) / total, f"{self.label}: {what}"))


def run_subtest(scenario, test: dict, progress=None) -> dict:
    """One sub-test: returns {"table": timeseries, "row": summary row, "bundles", "wall_time_s"}."""
    cfg = scenario.drawer
    sc, edits_not_applied = scenario_for(scenario, test["condition"])
    run = SubtestRun(sc=sc, cfg=cfg, test=test, pr=protocol(cfg, test["flexion_deg"], test["axial_torque_N_m"]),
                     displacement=test.get("control", "force") == "displacement", progress=progress,
                     edits_not_applied=edits_not_applied)
    wall0 = time.perf_counter()
    build(run)
    try:
        phases = run_phases(run)
    except SimulationFailed as e:
        times, logs = logged(run.sim, run.context)
        raise SimulationFailed(f"drawer sub-test {test['test']} ({run.label}): {e}",
                               partial=timeseries_table(run.sim, times, logs)) from None
    times, logs = logged(run.sim, run.context)
    table = timeseries_table(run.sim, times, logs)
    table["load_N"] = logs["load"][:, 0]
    table["axial_torque_N_m"] = logs["load"][:, 1]
    if "rig_muscles" in run.sim.extra:
        table.update(muscle_columns(run.sim, logs))
    if run.sim.extra.get("hip_ramp") is not None:  # the prescribed hip as it ran (drawer.hip_ramp)
        table["hip_flexion_deg"] = np.degrees(logs["state"][:, run.sim.extra["hip_ramp"].joint.position_start()])
    wall = time.perf_counter() - wall0
    row = measure(run, phases, table, logs)
    return {"table": table, "row": row, "bundles": run.knee.ligaments.bundle_names, "wall_time_s": wall}


def build(run: SubtestRun) -> None:
    """The knee with the rig (flexion schedule, foot hold if ``drawer.restraint: foot``) and the
    hand: the tibial load, or in a sectioning sub-test the displacement servo."""
    cfg, pr, sc, handles, displacement = run.cfg, run.pr, run.sc, run.handles, run.displacement

    def extra(builder, knee):
        point = (np.asarray(cfg.load_point_mm, dtype=float) * 1e-3 if cfg.load_point_mm
                 else tuberosity_point_m(knee.anatomy))
        # With the compiled ligaments the hand is compiled too (the knee joint's generalized force)
        compiled = knee.generalized_force_source is not None
        joint = dict(knee_joint=knee.joint, femur=knee.femur) if compiled else {}
        if displacement:  # sequential sectioning: the servo drives the load point to d0
            load = builder.AddNamedSystem("tibial_load", DisplacementDrawer(
                knee.plant, knee.tibia, point, knee.plant.time_step(), sign=pr["sign"],
                weight_support=cfg.support_limb_weight, **joint))
            builder.Connect(knee.plant.get_body_spatial_velocities_output_port(),
                            load.get_body_spatial_velocities_input_port())
        else:
            load = builder.AddNamedSystem("tibial_load", TibialLoad(
                knee.plant, knee.tibia, point, direction_T=(1.0, 0.0, 0.0), force_profile=pr["force"],
                torque_profile=pr["torque"], weight_support=cfg.support_limb_weight, **joint))
        if load.compiled:
            builder.Connect(knee.plant.get_state_output_port(), load.get_state_input_port())
            knee.connect_generalized_force(builder, load.GetOutputPort("generalized_force"))
        builder.Connect(knee.plant.get_body_poses_output_port(), load.get_body_poses_input_port())
        builder.Connect(load.GetOutputPort("spatial_forces"), knee.spare_force_inputs[0])
        handles["load"] = load
        handles["point"] = point
        if hip is not None:
            hip.connect(builder, knee.plant)
        loggers = {"load": LogVectorOutput(load.GetOutputPort("load"), builder, sc.output.sample_period_s)}
        if tone:  # JAM's passive muscle tone (knee_drake.build.rig_muscles), into the second spare input
            ms, muscle_logs = add_rig_muscles(builder, knee, cfg.muscle_activation, knee.spare_force_inputs[1],
                                              sc.output.sample_period_s, curves=cfg.muscle_curves,
                                              pose=rig_pose(cfg), passive_strain=cfg.muscle_passive_strain, hip=hip,
                                              fiber_damping=cfg.muscle_fiber_damping,
                                              damping_field="drawer.muscle_fiber_damping")
            handles["muscles"] = ms
            loggers.update(muscle_logs)
        return loggers

    tone = getattr(cfg, "muscle_activation", None) is not None
    foot = FootHold(cfg) if getattr(cfg, "restraint", "flexion") == "foot" else None
    tilt = getattr(cfg, "pelvis_tilt_deg", None)  # JAM's posture (drawer.pelvis_tilt_deg), else supine
    X_WF = None if tilt is None else femur_pose_jam(np.radians(tilt), np.radians(getattr(cfg, "hip_flexion_deg", 0.0)))
    hip = HipRamp(np.radians(tilt), pr["hip_knots"]) if getattr(cfg, "hip_ramp", False) else None
    if hip is not None:  # JAM's hip ramp: the femur on a prescribed hip joint (build.hip_rig)
        X_WF = hip.femur_parent
    sim = build_knee_sim(sc, schedule=pr["schedule"], extra_systems=extra, num_extra_force_inputs=2 if tone else 1,
                         before_finalize=foot.add if foot is not None else None, X_WF=X_WF,
                         flexion_drive=getattr(cfg, "flexion_drive", "femoral_axis"))
    sim.extra["foot_hold"] = foot
    sim.extra["hip_ramp"] = hip
    if tone:  # the tibia's force balance counts the muscles as a load group (build.equilibrium)
        sim.extra["rig_muscles"] = handles["muscles"]
    context = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(context))
    run.sim, run.context, run.foot = sim, context, foot


def run_phases(run: SubtestRun) -> dict:
    """Settle at the angle (engaging the foot hold), take the unloaded reference, load and hold,
    reverse (``bidirectional``): the force balances and rig states at each stage."""
    cfg, pr, test, handles, displacement = run.cfg, run.pr, run.test, run.handles, run.displacement
    sim, context, foot, knee, run_to = run.sim, run.context, run.foot, run.knee, run.run_to
    foot_info = None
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
    return {"foot_info": foot_info, "zero_here": zero_here, "servo_start": servo_start, "unloaded_eq": unloaded_eq,
            "loaded_eq": loaded_eq, "servo_at_hold": servo_at_hold, "v_loaded": v_loaded, "reverse_eq": reverse_eq}


def measure(run: SubtestRun, phases: dict, table: dict, logs: dict) -> dict:
    """The sub-test's summary row; adds the translation columns and the sub-test's identity
    columns to ``table``."""
    cfg, pr, test, handles, displacement = run.cfg, run.pr, run.test, run.handles, run.displacement
    knee, foot = run.knee, run.foot
    foot_info, zero_here, servo_start = phases["foot_info"], phases["zero_here"], phases["servo_start"]
    unloaded_eq, loaded_eq, servo_at_hold = phases["unloaded_eq"], phases["loaded_eq"], phases["servo_at_hold"]
    v_loaded, reverse_eq = phases["v_loaded"], phases["reverse_eq"]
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
    # (knee_drake.experiments.drawer.sectioning) holds.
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
    drift_ref = window_drift(table["translation_mm"][w_ref], R[w_ref])
    drift_load = window_drift(table["translation_mm"][w_load], R[w_load])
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
        # no share of a zero load (drawer.load_N: 0 is allowed: the unloaded settle alone)
        "acl_load_share": (float(sum(share[n] for n in acl)) if acl else 0.0) if load_N else None,
        "pcl_load_share": (float(sum(share[n] for n in pcl)) if pcl else 0.0) if load_N else None,
        "foot_load_share": foot_share,
        "translation_peak_mm": float(np.max(pr["sign"] * table["translation_mm"][ramp | w_load]) * pr["sign"]),
        "max_speed_at_hold": v_loaded,
        # Peak-to-peak motion inside the averaging windows: how static the two states are.
        "drift_unloaded_mm": float(np.ptp(table["translation_mm"][w_ref])),
        "drift_loaded_mm": float(np.ptp(table["translation_mm"][w_load])),
        "drift_loaded_internal_rotation_deg": float(np.ptp(table["internal_rotation_deg"][w_load])),
        "drift_unloaded_rotation_deg": drift_ref[1],
        "drift_loaded_rotation_deg": drift_load[1],
        "settled": is_settled((drift_ref, drift_load)),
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
    if "rig_muscles" in run.sim.extra:  # drawer.muscle_activation: each muscle's force (N) unloaded / loaded
        ms = run.sim.extra["rig_muscles"]
        row["muscle_forces_N"] = {n: {"unloaded": mean_at(f"muscle_{n}_N", pr["t_ref"]),
                                      "loaded": mean_at(f"muscle_{n}_N", pr["t_hold"])} for n in ms.muscle_names}
    if getattr(cfg, "profile", "linear") == "pchip":  # JAM's protocol: its own knee_r coordinates
        row["jam_coordinates"] = _jam_coordinates(table, R, p, pr)
    row["edits_not_applied"] = run.edits_not_applied  # the condition removes their bundles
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
    return row


#: Where on the load ramp (fraction of drawer.ramp_s after the unloaded reference) the summary
#: reads the knee_r coordinates: on JAM's clock 2.0, 2.5, 2.75 and 3.0 s (0, 29, 61, 100 N, pchip).
JAM_REPORT_FRACTIONS = (0.0, 0.5, 0.75, 1.0)


def _jam_coordinates(table, R, p, pr) -> dict:
    """lenhart2015.osim's knee_r coordinates (model.knee_r_coordinates) as table columns
    ``jam_knee_*_deg`` / ``jam_knee_t*_mm`` and, for the summary, their values at the samples
    nearest to JAM_REPORT_FRACTIONS of the load ramp, keyed by the fraction ("0", "0.5", ...)."""
    q = joint_coordinates("knee_r", R, p)
    for name in ("knee_flex_r", "knee_add_r", "knee_rot_r"):
        table[f"jam_{name.removesuffix('_r')}_deg"] = np.degrees(q[name])
    for name in ("knee_tx_r", "knee_ty_r", "knee_tz_r"):
        table[f"jam_{name.removesuffix('_r')}_mm"] = 1e3 * q[name]
    t = table["time_s"]
    out = {}
    for f in JAM_REPORT_FRACTIONS:
        i = int(np.argmin(np.abs(t - (pr["t_ref"] + f * (pr["t_loaded"] - pr["t_ref"])))))
        out[f"{f:g}"] = {"time_s": float(t[i]), "load_N": float(table["load_N"][i]),
                         **{c: float(table[c][i]) for c in table if c.startswith("jam_knee_")}}
    return out


def _bundle_restraint(knee, X_FT_R, X_FT_p, forces, direction_F) -> np.ndarray:
    """Component of each bundle's force on the tibia opposing a load along ``direction_F``
    (femur frame), N. Tension pulls the tibial attachment towards the femoral one."""
    out = np.zeros(len(knee.bundles))
    for j, b in enumerate(knee.bundles):
        if (b.body_a, b.body_b) != ("femur", "tibia"):  # meniscal ligaments restrain the menisci
            continue
        p_b = X_FT_p + X_FT_R @ b.p_b_m
        u = b.p_a_m - p_b
        n = np.linalg.norm(u)
        if n > 0:
            out[j] = -forces[j] * float(u @ direction_F) / n
    return out


def _pose(matrix4):
    """RigidTransform from a 4x4 nested list (a pose stored in a summary row)."""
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
