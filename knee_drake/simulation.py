"""Running a knee diagram: the flexion driver, loggers, health monitors, progress, and turning
the logs into one time-series table (SI arrays; conversion to report units happens in
:func:`timeseries_table`)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
from pydrake.systems.framework import DiagramBuilder, EventStatus
from pydrake.systems.primitives import LogVectorOutput

from knee_drake.contact import COMPARTMENTS, PER_COMPARTMENT
from knee_drake.errors import SimulationFailed
from knee_drake.kinematics import reference_point_translation
from knee_drake.knee import IDX_FLEXION, KneeModel, add_knee
from knee_drake.loading import FlexionDriver


@dataclass
class HealthLimits:
    """Limits of the run-time health monitors (SI)."""

    max_penetration_m: float = 2e-3  # deeper than the cartilage layer: contact has failed
    max_strain: float = 0.25  # beyond this a real bundle ruptures; the law is meaningless
    max_separation_m: float = 0.06  # tibia origin this far from the femur's: dislocated
    check_every_steps: int = 10


@dataclass
class KneeSim:
    """A built diagram with its knee, driver and loggers."""

    diagram: object
    knee: KneeModel
    driver: FlexionDriver | None
    loggers: dict
    meshcat: object | None = None
    extra: dict = field(default_factory=dict)


def build_knee_sim(scenario, schedule=None, extra_systems=None, num_extra_force_inputs=0,
                   meshcat=None) -> KneeSim:
    """Knee + optional flexion driver (``schedule`` as :class:`knee_drake.loading.FlexionSchedule`)
    + loggers at ``scenario.output.sample_period_s``. ``extra_systems(builder, knee)`` may add and
    connect more systems (it must connect the reserved force inputs) and return a dict of loggers."""
    builder = DiagramBuilder()
    knee = add_knee(builder, scenario.knee, scenario.plant_config, num_extra_force_inputs)
    plant = knee.plant
    period = scenario.output.sample_period_s
    driver = None
    loggers = {}
    if schedule is not None:
        driver = builder.AddNamedSystem("flexion_driver", FlexionDriver(
            plant, knee.q_start + IDX_FLEXION, knee.v_start + IDX_FLEXION, schedule))
        builder.Connect(plant.get_state_output_port(), driver.get_input_port())
        builder.Connect(driver.get_output_port(0), plant.get_applied_generalized_force_input_port())
        loggers["drive_torque"] = LogVectorOutput(driver.get_output_port(1), builder, period)
    loggers["state"] = LogVectorOutput(plant.get_state_output_port(), builder, period)
    for name in ("length", "strain", "force"):
        loggers[name] = LogVectorOutput(knee.ligaments.GetOutputPort(name), builder, period)
    loggers["contact"] = LogVectorOutput(knee.contact_reporter.get_output_port(), builder, period)
    if extra_systems is not None:
        loggers.update(extra_systems(builder, knee) or {})
    if meshcat is not None:
        from knee_drake.visualization import add_visualization

        add_visualization(builder, knee, meshcat)
    diagram = builder.Build()
    return KneeSim(diagram=diagram, knee=knee, driver=driver, loggers=loggers, meshcat=meshcat)


def _health_monitor(sim: KneeSim, limits: HealthLimits, t_offset: float = 0.0):
    plant = sim.knee.plant
    ligaments = sim.knee.ligaments
    reporter = sim.knee.contact_reporter
    names = ligaments.bundle_names
    counter = {"n": 0}

    def monitor(root_context):
        counter["n"] += 1
        pc = plant.GetMyContextFromRoot(root_context)
        x = plant.GetPositionsAndVelocities(pc)
        t = root_context.get_time() + t_offset
        if not np.all(np.isfinite(x)):
            return EventStatus.Failed(None, f"monitor 'finite_state': NaN/Inf in the state at t = {t:.4f} s")
        if counter["n"] % limits.check_every_steps:
            return EventStatus.DidNothing()
        p = plant.GetPositions(pc)[sim.knee.q_start + 3: sim.knee.q_start + 6]
        if np.linalg.norm(p) > limits.max_separation_m:
            return EventStatus.Failed(None, f"monitor 'separation': tibia origin {1e3 * np.linalg.norm(p):.1f} mm "
                                            f"from the femur's at t = {t:.4f} s (limit {1e3 * limits.max_separation_m:.0f} mm)")
        strain = ligaments.GetOutputPort("strain").Eval(ligaments.GetMyContextFromRoot(root_context))
        if len(strain) and np.max(strain) > limits.max_strain:
            i = int(np.argmax(strain))
            return EventStatus.Failed(None, f"monitor 'ligament_strain': {names[i]} strain {strain[i]:.3f} at "
                                            f"t = {t:.4f} s exceeds the rupture limit {limits.max_strain}")
        contact = reporter.get_output_port().Eval(reporter.GetMyContextFromRoot(root_context))
        depth = contact.reshape(len(COMPARTMENTS), PER_COMPARTMENT)[:, 1]
        if np.max(depth) > limits.max_penetration_m:
            i = int(np.argmax(depth))
            return EventStatus.Failed(None, f"monitor 'penetration': {COMPARTMENTS[i]} contact penetrates "
                                            f"{1e3 * depth[i]:.2f} mm at t = {t:.4f} s (limit {1e3 * limits.max_penetration_m:.1f} mm)")
        return EventStatus.DidNothing()

    return monitor


def simulate(sim: KneeSim, context, duration_s: float, simulator_config, progress=None,
             limits: HealthLimits | None = None, label: str = "simulate"):
    """Advance ``context`` by ``duration_s`` with health monitors; raises
    :class:`SimulationFailed` (with the partial logs) when a monitor trips or the solver fails."""
    t0 = context.get_time()
    simulator = Simulator(sim.diagram, context)
    ApplySimulatorConfig(simulator_config, simulator)
    context.SetTime(t0)  # ApplySimulatorConfig resets the clock; a later phase continues it
    simulator.set_monitor(_health_monitor(sim, limits or HealthLimits()))
    simulator.Initialize()
    t_end = t0 + duration_s
    n_chunks = max(1, int(np.ceil(duration_s / 0.05)))
    try:
        for k in range(1, n_chunks + 1):
            simulator.AdvanceTo(min(t_end, t0 + duration_s * k / n_chunks))
            if progress is not None:
                progress(k / n_chunks, label)
    except RuntimeError as e:
        msg = str(e)
        if "monitor" not in msg:
            msg = f"simulation failed at t = {context.get_time():.4f} s: {msg}"
        raise SimulationFailed(msg, partial=None) from None
    return simulator


def logged(sim: KneeSim, context):
    """The loggers' data as (times, {name: (n, k) array})."""
    out = {}
    times = None
    for name, logger in sim.loggers.items():
        log = logger.FindLog(context)
        if times is None:
            times = log.sample_times().copy()
        out[name] = log.data().T.copy()
    return times, out


def knee_kinematics(knee: KneeModel, states: np.ndarray):
    """Per sample: JCS angles (rad, (n,3) flexion/adduction/internal) and the femur→tibia poses
    (R (n,3,3), p (n,3) m), computed with the plant so every variant is handled alike."""
    plant = knee.plant
    ctx = plant.CreateDefaultContext()
    n = states.shape[0]
    angles = np.zeros((n, 3))
    R = np.zeros((n, 3, 3))
    p = np.zeros((n, 3))
    nq = plant.num_positions()
    for i in range(n):
        plant.SetPositions(ctx, states[i, :nq])
        angles[i] = knee.jcs(ctx)
        X = knee.X_FT(ctx)
        R[i] = X.rotation().matrix()
        p[i] = X.translation()
    return angles, R, p


def timeseries_table(sim: KneeSim, times, logs, t_offset=0.0) -> dict[str, np.ndarray]:
    """One table in report units (mm, deg, N), unit in each column name; time is shifted so the
    analysed motion starts at 0 (``t_offset``), and the reference-point translations are the
    displacement from the reference point's position at that instant."""
    knee = sim.knee
    angles, R, p = knee_kinematics(knee, logs["state"])
    # Translations are measured from the reference point's position at the start of the
    # analysed motion (the equilibrium 0° pose at t_offset), not from the MRI pose.
    ref = knee.anatomy.reference_point_m
    i0 = int(np.searchsorted(times, t_offset - 1e-9))
    i0 = min(i0, len(times) - 1)
    ref0_F = R[i0] @ ref + p[i0]
    trans = reference_point_translation((R, p), ref, ref0_F)
    table = {"time_s": times - t_offset,
             "flexion_deg": np.degrees(angles[:, 0]),
             "adduction_deg": np.degrees(angles[:, 1]),
             "internal_rotation_deg": np.degrees(angles[:, 2]),
             "ref_anterior_mm": 1e3 * trans[:, 0],
             "ref_proximal_mm": 1e3 * trans[:, 1],
             "ref_medial_mm": 1e3 * trans[:, 2]}
    contact = logs["contact"].reshape(len(times), len(COMPARTMENTS), PER_COMPARTMENT)
    for i, comp in enumerate(COMPARTMENTS):
        if comp == "patellofemoral" and not np.any(contact[:, i, 0]):
            continue
        table[f"contact_{comp}_N"] = contact[:, i, 0]
        table[f"penetration_{comp}_mm"] = 1e3 * contact[:, i, 1]
    for j, name in enumerate(knee.ligaments.bundle_names):
        table[f"force_{name}_N"] = logs["force"][:, j]
    for j, name in enumerate(knee.ligaments.bundle_names):
        table[f"strain_{name}"] = logs["strain"][:, j]
    for j, name in enumerate(knee.ligaments.bundle_names):
        table[f"length_{name}_mm"] = 1e3 * logs["length"][:, j]
    if "drive_torque" in logs:
        table["drive_torque_N_m"] = logs["drive_torque"][:, 0]
    return table
