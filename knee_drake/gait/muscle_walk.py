"""The muscle-driven walk (issue #17 items 2-3): the detailed right knee with its patella, the 44
Lenhart right-leg muscles (``model.muscle_mapping`` onto our body; ``systems.muscles.MuscleSystem``,
rigid tendon) whose activations come from a static optimization every control step
(``systems.muscle_control.MuscleController``). The muscles, not a knee servo, flex and extend the
knee: the quadriceps pull the patella, the patellar tendon pulls the tibia; the knee's five
secondary coordinates and the patella's six are free. No knee-flexion servo and no co-contraction
tone (``KneeMuscles``) in this walk.

Left leg and trunk keep their joint servos (the Lenhart muscle set of this repository is the right
leg's: sdf/lenhart2015/right_leg_muscles.yaml; the left knee is gait2354's revolute, whose loads
are not studied here). On the right leg the hip, ankle, subtalar and mtp servos stay too, as each
joint's reserve: the muscles take over the moment the joint needs (servo torque + the muscles'
moment of the previous step), the servo keeps only the residual. :class:`MuscleKnee` is the
``knee`` of :func:`knee_drake.gait.tracking.run_tracking` (same methods as ``DetailedKnee``).
SI inside; columns in N, N·m, deg, mm."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.primitives import LogVectorOutput

from knee_drake.build.fullbody import WALK_DIR
from knee_drake.data.gait_data import SUBJECT01_MASS_KG, read_mot
from knee_drake.gait.recording import continuation_for
from knee_drake.build.knee import pt_slack_scale
from knee_drake.model.patellofemoral import place_patella_for_knee
from knee_drake.errors import KneeDrakeError
from knee_drake.gait.detailed_knee import DetailedKnee, add_detailed_body, knee_results
from knee_drake.model.lenhart_leg import LenhartLeg
from knee_drake.model.muscle_mapping import mapped_leg_data
from knee_drake.model.muscle_paths import MusclePathSet
from knee_drake.systems.muscle_control import HeldForceMuscles, MuscleController

#: Force inputs this knee uses before an instrument's: the pelvis marker and the muscles.
MUSCLE_FORCE_INPUTS = 2
#: Right-leg coordinates of the static optimization besides the knee (each with its joint servo).
SERVO_COORDS = ("hip_flexion_r", "hip_adduction_r", "hip_rotation_r", "ankle_angle_r", "subtalar_angle_r",
                "mtp_angle_r")
#: Path bodies of the mapped Lenhart leg -> body names of the full body (the knee's three are the knee's).
BODY_MAP = {"pelvis": "pelvis", "femur_r": "femur_r", "tibia_r": "tibia_r", "talus_r": "talus_r",
            "calcn_r": "calcn_r", "toes_r": "toes_r"}


def mapped_muscle_paths() -> MusclePathSet:
    """The 44 Lenhart right-leg muscles mapped onto the full body (model.muscle_mapping)."""
    data = mapped_leg_data()
    return MusclePathSet(data, LenhartLeg(data))


def muscle_body_frames(fb) -> dict:
    """MuscleSystem ``body_frames`` on the full body: the gait2354 segments by name, femur_distal_r /
    tibia_proximal_r / patella_r on the knee's femur, tibia and patella (identity: the knee's links
    are Lenhart's frames, the patella link's frame is patella_r)."""
    if fb.knee is None or fb.knee.patella is None:
        raise KneeDrakeError("knee.patella: the muscle-driven walk needs the patella (the quadriceps end on it); "
                             "set knee.patella: true and gait.right_knee: detailed")
    frames = {k: (fb.plant.GetBodyByName(v, fb.model), RigidTransform()) for k, v in BODY_MAP.items()}
    frames.update({"femur_distal_r": (fb.knee.femur, RigidTransform()),
                   "tibia_proximal_r": (fb.knee.tibia, RigidTransform()),
                   "patella_r": (fb.knee.patella, RigidTransform())})
    return frames


def recorded_knee_moment(cfg, t_sim, fb) -> np.ndarray:
    """subject01's inverse-dynamics knee moment (``gait.id_file``, OpenSim's knee_angle_r moment)
    at simulation times ``t_sim`` (s from ``gait.start_s``; the periodic continuation's source times),
    in the JCS flexion sense (= −knee_angle_r) and scaled by the mass ratio (N·m)."""
    pc = continuation_for(cfg)
    t = np.asarray(t_sim, float) + cfg.start_s
    ref = read_mot(WALK_DIR / cfg.id_file)
    src = pc.source_time(t) if pc is not None else t
    plant_ctx = fb.plant.CreateDefaultContext()
    fb.init_context(plant_ctx)
    return -np.interp(src, ref.time, ref["knee_angle_r_moment"]) * fb.mass_kg(plant_ctx) / SUBJECT01_MASS_KG


class MuscleKnee(DetailedKnee):
    """The detailed right knee with its patella driven by the right-leg muscles (module docstring)."""

    def __init__(self, scenario, gain_scale: float):
        super().__init__(scenario, gain_scale)
        if not scenario.knee.patella:
            raise KneeDrakeError("gait.knee_drive: muscles needs knee.patella: true (the quadriceps end on the patella)")
        self.muscles = self.controller = None

    def add_body(self, builder, instrument):
        n_extra = MUSCLE_FORCE_INPUTS + int(getattr(instrument, "num_force_inputs", 0))
        return add_detailed_body(builder, self.scenario, self.gain_scale, n_extra)

    def connect_forces(self, builder, fb, marker, reference):
        """Pelvis marker and muscles into the knee's spare force inputs; the static-optimization
        controller's activations into the muscles, its knee reserve into the generalized force."""
        t_sim, q_grid, names, _ = reference
        cfg = self.scenario.gait
        plant = fb.plant
        builder.Connect(marker.get_output_port(0), fb.knee.spare_force_inputs[0])
        paths = mapped_muscle_paths()
        ms = builder.AddNamedSystem("muscles", HeldForceMuscles(plant, paths, muscle_body_frames(fb)))
        builder.Connect(plant.get_body_poses_output_port(), ms.GetInputPort("body_poses"))
        builder.Connect(plant.get_body_spatial_velocities_output_port(), ms.GetInputPort("body_spatial_velocities"))
        builder.Connect(ms.GetOutputPort("spatial_forces"), fb.knee.spare_force_inputs[1])
        servo = SERVO_COORDS if cfg.muscle_coordinates == "leg" else ()
        coords = [(c, fb.index[c][1], fb.actuated.index(c)) for c in servo]
        coords.insert(min(3, len(coords)), ("knee_flexion_r", fb.index["knee_angle_r"][1], None))
        kp, kd = cfg.muscle_knee_kp_N_m_per_rad, cfg.muscle_knee_kd_N_m_s_per_rad
        a_min = np.array([paths.params[m].get("minimum_activation", 0.0) for m in paths.names], float)
        ik = names.index("knee_angle_r")
        ctrl = builder.AddNamedSystem("muscle_controller", MuscleController(
            plant, fb.knee, ms, coords, (t_sim, -q_grid[:, ik], recorded_knee_moment(cfg, t_sim, fb)), kp, kd,
            cfg.muscle_control_period_s, min_activation=a_min, n_servo=len(fb.actuated),
            takeover_time_s=cfg.muscle_takeover_time_s))
        builder.Connect(plant.get_state_output_port(), ctrl.GetInputPort("state"))
        builder.Connect(plant.get_net_actuation_output_port(fb.model), ctrl.GetInputPort("servo_torque"))
        builder.Connect(ctrl.GetOutputPort("activation"), ms.GetInputPort("activation"))
        builder.Connect(ctrl.GetOutputPort("tendon_force"), ms.GetInputPort("tendon_force"))
        fb.knee.connect_generalized_force(builder, ctrl.GetOutputPort("generalized_force"))
        self.muscles, self.controller = ms, ctrl

    def init_state(self, fb, plant_context):
        """The MRI patella rolled along the groove until the patellar tendon is just taut at the
        initial knee pose."""
        scale = pt_slack_scale(self.scenario.knee, fb.knee.patella_handles.data)
        place_patella_for_knee(fb.knee, plant_context, scale, guess=(0.0, 0.0, 0.0, np.zeros(3)))

    def add_logs(self, builder, fb, period_s):
        """Loggers: muscle forces and activations, the controller's moments, ligaments, contact, tendons."""
        ms, ctrl = self.muscles, self.controller
        self.logs["muscle_force"] = LogVectorOutput(ms.GetOutputPort("force"), builder, period_s)
        self.logs["activation"] = LogVectorOutput(ms.GetOutputPort("activation"), builder, period_s)
        self.logs["control"] = LogVectorOutput(ctrl.GetOutputPort("log"), builder, period_s)
        self.logs["force"] = LogVectorOutput(fb.knee.ligaments.GetOutputPort("force"), builder, period_s)
        self.logs["contact"] = LogVectorOutput(fb.knee.contact_reporter.get_output_port(), builder, period_s)
        self.logs["tendons"] = LogVectorOutput(fb.knee.tendons.GetOutputPort("force"), builder, period_s)

    def spare_force_inputs(self, fb):
        return fb.knee.spare_force_inputs[MUSCLE_FORCE_INPUTS:]

    def results(self, fb, X, times, table, context, joint_power):
        """(joint power with the knee's muscle moment, knee summary); muscle, activation, controller
        and tendon columns into ``table``."""
        nq_all = fb.plant.num_positions()
        ctrl = self.controller
        C = self.logs["control"].FindLog(context).data().T
        for j, col in enumerate(ctrl.log_names()):
            table[col] = C[:, j]
        k = ctrl._iknee
        m = ctrl.m  # log columns: required (m), reserve (m), muscles' moment (m)
        tk = C[:, 2 * m + k] + C[:, m + k]  # muscles' knee moment + knee reserve
        table["knee_angle_r_torque_N_m"] = -tk  # OpenSim sign
        joint_power = joint_power + np.abs(tk * X[:, nq_all + fb.index["knee_angle_r"][1]])
        F = self.logs["muscle_force"].FindLog(context).data().T
        A = self.logs["activation"].FindLog(context).data().T
        for j, name in enumerate(self.muscles.muscle_names):
            table[f"muscle_{name}_N"] = F[:, j]
            table[f"activation_{name}"] = A[:, j]
        T = self.logs["tendons"].FindLog(context).data().T
        table["patellar_tendon_N"] = T[:, :3].sum(axis=1)
        summary = knee_results(fb, X, times, table, self.logs, context, self.scenario.knee.ligaments.set)
        pf = self.logs["contact"].FindLog(context).data().T[:, 2 * 5]
        table["contact_patellofemoral_N"] = pf
        st = np.asarray(ctrl.solve_times_s)
        summary["static_optimization"] = {
            "updates": int(len(st)), "failures": int(ctrl.failures),
            "solve_time_ms_mean": float(1e3 * st.mean()) if len(st) else None,
            "period_s": float(self.scenario.gait.muscle_control_period_s)}
        return joint_power, summary

    def description(self) -> str:
        k = self.scenario.knee
        return f"detailed + patella, muscle-driven ({k.anatomy} {k.articular}, {k.ligaments.condition})"
