"""The knee-crossing Lenhart muscles at constant activation on the knee-alone rig
(``passive_flexion.muscle_activation``; paths and poses: :mod:`knee_drake.model.rig_muscles`),
through :class:`knee_drake.systems.muscles.MuscleSystem` (rigid tendon, as JAM's
``set_ignore_tendon_compliance(true)``). SI units."""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from knee_drake.errors import KneeDrakeError
from knee_drake.model.rig_muscles import JAM_PASSIVE_FLEXION_POSE, rig_body_transforms, rig_path_set
from knee_drake.systems.muscles import MuscleSystem

__all__ = ["rig_body_frames", "add_rig_muscles", "rig_pose", "check_fiber_damping_step"]


def rig_pose(cfg) -> dict:
    """The locked hip/ankle pose (Lenhart coordinates, rad) of a drawer config: JAM's passive pose
    with ``hip_flex_r`` at ``cfg.hip_flexion_deg`` (JAM's AnteriorLaxity examples: 25°)."""
    return {**JAM_PASSIVE_FLEXION_POSE, "hip_flex_r": float(np.radians(getattr(cfg, "hip_flexion_deg", 0.0)))}


def rig_body_frames(knee, pose: dict | None = None) -> dict:
    """MuscleSystem ``body_frames`` on a knee model (``build.knee.KneeModel``): each Lenhart path
    body on the knee's femur, tibia or patella link at the locked hip/ankle ``pose``."""
    links = {"femur": knee.femur, "tibia": knee.tibia, "patella": knee.patella}
    return {b: (links[link], RigidTransform(X)) for b, (link, X) in rig_body_transforms(pose).items()
            if links[link] is not None}


def add_rig_muscles(builder, knee, activation: float, force_input, period_s: float,
                    curves: str = "de_groote2016", pose: dict | None = None,
                    passive_strain: str = "osim", hip=None,
                    fiber_damping: float = 0.0,
                    damping_field: str = "muscle_fiber_damping", check_step: bool = True) -> tuple[MuscleSystem, dict]:
    """Add the knee-crossing muscles (the quadriceps only with ``knee.patella``) at constant
    ``activation`` (0-1) to ``builder``, their spatial forces into ``force_input`` (a spare input of
    the knee's force multiplexer), with the curve set ``curves`` (laws.muscle.CURVES), the hip and
    ankle locked at ``pose`` (Lenhart coordinates, rad; None = JAM_PASSIVE_FLEXION_POSE), or with
    ``hip`` (:class:`knee_drake.build.hip_rig.HipRamp`) the pelvis points fixed in the world, and the
    fibre damping ``fiber_damping`` (dimensionless, laws.muscle.MuscleParams.fiber_damping; checked
    by :func:`check_fiber_damping_step` unless ``check_step`` is false (a model that is never stepped),
    errors naming ``damping_field``). Returns the system and loggers {"muscle_force" (N),
    "muscle_length" (m)} at ``period_s``."""
    plant = knee.plant
    paths = rig_path_set(patella=knee.patella is not None, passive_strain=passive_strain)  # model.rig_muscles
    frames = rig_body_frames(knee, pose)
    if hip is not None:
        frames = hip.body_frames(frames)
    ms = builder.AddNamedSystem("rig_muscles", MuscleSystem(plant, paths, frames, curves=curves,
                                                                fiber_damping=fiber_damping))
    if check_step:
        check_fiber_damping_step(ms, knee, damping_field)
    src = builder.AddNamedSystem("rig_muscle_activation",
                                 ConstantVectorSource(np.full(len(ms.muscle_names), float(activation))))
    builder.Connect(src.get_output_port(), ms.GetInputPort("activation"))
    builder.Connect(plant.get_body_poses_output_port(), ms.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), ms.GetInputPort("body_spatial_velocities"))
    builder.Connect(ms.GetOutputPort("spatial_forces"), force_input)
    loggers = {"muscle_force": LogVectorOutput(ms.GetOutputPort("force"), builder, period_s),
               "muscle_length": LogVectorOutput(ms.GetOutputPort("length"), builder, period_s)}
    return ms, loggers


def check_fiber_damping_step(ms: MuscleSystem, knee, field: str = "muscle_fiber_damping") -> None:
    """KneeDrakeError (naming ``field``) if the muscles' fibre damping, an explicit force of the
    discrete step, cannot be stable on the tibia or the patella: Σ β F_max / (v_max l_opt) (N·s/m,
    the muscles ending on that body) × time step / body mass must be < 2 (forward Euler on the
    damper). Necessary, not sufficient (the lever about the body's centre of mass adds to it)."""
    dt = float(knee.plant.time_step())
    if dt <= 0.0 or not any(p.fiber_damping > 0.0 for p in ms.params):
        return
    for label, link in (("tibia", knee.tibia), ("patella", knee.patella)):
        if link is None:
            continue
        on = {b for b, (bi, _) in ms._frames.items() if bi == int(link.index())}
        c = sum(p.fiber_damping * p.max_isometric_force_N / (p.max_contraction_velocity_per_s * p.optimal_fiber_length_m)
                for path, p in zip(ms.paths.paths, ms.params) if any(b in on for b, _ in path.points))
        m = float(link.default_mass())
        if c * dt / m >= 2.0:
            raise KneeDrakeError(f"{field}: the muscles' fibre damping on the {label} ({c:.0f} N·s/m, {m:g} kg) is "
                                 f"unstable at plant_config.time_step {dt:g} s (c·dt/m = {c * dt / m:.1f}, must be < 2): "
                                 f"use a time step below {2.0 * m / c:.2g} s or muscle_fiber_damping 0 "
                                 "(docs/jam_audit.md, \"The quadriceps' force\")")


def muscle_columns(sim, logs) -> dict:
    """Time-series columns of the rig muscles: tendon force per muscle (N)."""
    ms = sim.extra["rig_muscles"]
    return {f"muscle_{n}_N": logs["muscle_force"][:, i] for i, n in enumerate(ms.muscle_names)}


def _path_body_poses(ms: MuscleSystem, plant, plant_context) -> dict:
    """{path body: X_W (4x4)} from the plant's body poses and the system's body frames."""
    from pydrake.multibody.tree import BodyIndex

    return {name: plant.get_body(BodyIndex(bi)).EvalPoseInWorld(plant_context).GetAsMatrix4() @ X_BL
            for name, (bi, X_BL) in ms._frames.items()}


def tibia_wrench_per_muscle(ms: MuscleSystem, knee, plant_context, forces_N) -> tuple[np.ndarray, np.ndarray]:
    """Force (N) and moment about the tibia origin (N·m), world, that each muscle's tension
    ``forces_N`` exerts on the tibia link: every straight piece of its path pulls its two end points
    towards each other (the pieces of ``MuscleSystem``, wrap tangent points on the wrap's body).
    Arrays (n_muscles, 3)."""
    plant = knee.plant
    X = _path_body_poses(ms, plant, plant_context)
    pieces = ms._pieces_compiled(X) if ms._cp is not None else ms._pieces_python(X)
    on_tibia = {name for name, (bi, _) in ms._frames.items() if bi == int(knee.tibia.index())}
    o = knee.tibia.EvalPoseInWorld(plant_context).translation()
    f = np.zeros((len(pieces), 3))
    m = np.zeros((len(pieces), 3))
    for k, mp in enumerate(pieces):
        for b0, p0, b1, p1 in mp:
            d = p1 - p0
            n = float(np.linalg.norm(d))
            if n == 0.0:
                continue
            u = d / n * float(forces_N[k])
            for b, p, fk in ((b0, p0, u), (b1, p1, -u)):  # each end pulled towards the other
                if b in on_tibia:
                    f[k] += fk
                    m[k] += np.cross(p - o, fk)
    return f, m


#: Flexion angles (deg) of the summary's muscle table.
MUSCLE_TABLE_DEG = (0.0, 15.0, 30.0, 45.0, 60.0, 75.0, 90.0)


def muscle_summary(sim, context, times, logs, cfg) -> dict:
    """The rig muscles in the passive-flexion summary: activation, muscles, and at
    :data:`MUSCLE_TABLE_DEG` along the sweep each muscle's force (N) and the muscles' moments on the
    tibia about its long axis (+ internal), the femoral anterior axis (+ adduction) and the JCS
    flexion axis (+ flexion), through the tibia origin (N·m), per muscle and summed; plus the
    patella-ending muscles' total force (N)."""
    from knee_drake.laws.muscle import elastic_tendon_force
    from knee_drake.model.kinematics import IDX_FLEXION, JCS_FRAME_ROTATION
    from knee_drake.model.rig_muscles import QUADRICEPS

    ms = sim.extra["rig_muscles"]
    knee = sim.knee
    plant = knee.plant
    ctx = context.Clone()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    states = logs["state"]
    flex = np.degrees(states[:, knee.q_start + IDX_FLEXION])
    sweep = np.nonzero(times >= cfg.settle_time_s - 1e-9)[0]
    sweep = sweep[: int(np.argmax(flex[sweep])) + 1]
    at = {}
    for a in MUSCLE_TABLE_DEG:
        if flex[sweep].max() < a - 0.5:
            continue
        i = int(sweep[np.argmin(np.abs(flex[sweep] - a))])
        plant.SetPositionsAndVelocities(pc, states[i])
        F = logs["muscle_force"][i]
        _, m = tibia_wrench_per_muscle(ms, knee, pc, F)
        R_WF = knee.femur.EvalPoseInWorld(pc).rotation().matrix()
        R_WT = knee.tibia.EvalPoseInWorld(pc).rotation().matrix()
        axes = {"internal": R_WT[:, 1], "adduction": R_WF[:, 0], "flexion": R_WF @ JCS_FRAME_ROTATION.matrix()[:, IDX_FLEXION]}
        L = logs["muscle_length"][i]
        # the same muscle with an elastic tendon in static equilibrium (zero speed), for the
        # rigid-tendon assumption's cost (JAM's protocol uses rigid tendons)
        per = {n: {"force_N": float(F[k]), "length_mm": 1e3 * float(L[k]),
                   "force_elastic_tendon_N": float(elastic_tendon_force(ms.params[k], cfg.muscle_activation, float(L[k]))),
                   **{f"moment_{ax}_N_m": float(m[k] @ v) for ax, v in axes.items()}}
               for k, n in enumerate(ms.muscle_names)}
        at[f"{a:g}"] = {"flexion_deg": float(flex[i]),
                        **{f"sum_moment_{ax}_N_m": float(np.sum(m @ v)) for ax, v in axes.items()},
                        "patella_muscles_force_N": float(sum(F[k] for k, n in enumerate(ms.muscle_names)
                                                             if n in QUADRICEPS)),
                        "muscles": per}
    return {"activation": float(cfg.muscle_activation), "tendon": "rigid", "muscles": list(ms.muscle_names),
            "hip_ankle_pose": "JAM passive flexion: hip and ankle coordinates locked at 0 (model.rig_muscles)",
            "at_deg": at}
