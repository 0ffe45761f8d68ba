"""The flexion rig as Drake primitives (knee_drake.systems.flexion_drive) applies the Python
FlexionDriver's torque, to round-off, at every time (phase ends included) and state."""

import math

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from knee_drake.build.knee import add_knee
from knee_drake.model.kinematics import IDX_FLEXION
from knee_drake.systems.loading import DEFAULT_KD_N_M_S_PER_RAD, DEFAULT_KP_N_M_PER_RAD, FlexionDriver, FlexionSchedule
from knee_drake.app.scenarios import load_scenario
from knee_drake.systems.flexion_drive import FlexionDrive

SCHEDULES = {
    "gravity": FlexionSchedule([(0.5, "hold", 0.0), (4.5, "free", None)]),
    "quasi_static": FlexionSchedule([(0.5, "hold", 0.0), (0.5 + math.pi / 6, "ramp", (0.0, 0.5, math.pi / 2)),
                                     (3.0, "hold", math.pi / 2)]),
    # a ramp that reaches its end angle inside its phase, a downward ramp, free, and a last ramp
    "mixed": FlexionSchedule([(0.3, "ramp", (0.1, 1.0, 0.25)), (0.6, "ramp", (0.25, -2.0, -0.1)), (0.8, "free", None),
                              (1.0, "hold", 0.4), (1.2, "ramp", (0.4, 0.7, 2.0))]),
}


@pytest.mark.parametrize("name", sorted(SCHEDULES))
def test_drive_equals_python_driver(name):
    schedule = SCHEDULES[name]
    s = load_scenario("scenarios/passive_flexion.yaml", ["knee.force_backend=numpy"])
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    plant = knee.plant
    iq, iv = knee.q_start + IDX_FLEXION, knee.v_start + IDX_FLEXION
    py = builder.AddSystem(FlexionDriver(plant, iq, iv, schedule))
    drive = FlexionDrive(builder, plant, iq, iv, schedule, DEFAULT_KP_N_M_PER_RAD, DEFAULT_KD_N_M_S_PER_RAD)
    builder.Connect(plant.get_state_output_port(), py.get_input_port())
    builder.Connect(plant.get_state_output_port(), drive.get_input_port())
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    rng = np.random.default_rng(7)
    ends = [p[0] for p in schedule.phases]
    times = list(rng.uniform(0.0, ends[-1] + 1.0, 200))
    times += [t for e in ends for t in (e, np.nextafter(e, -1.0), np.nextafter(e, 2.0 * e + 1.0))] + [0.0, 50.0]
    worst = 0.0
    for t in times:
        ctx.SetTime(float(t))
        x = plant.GetPositionsAndVelocities(pc)
        x[iq] = rng.uniform(-0.2, 2.2)
        x[plant.num_positions() + iv] = rng.uniform(-5.0, 5.0)
        plant.SetPositionsAndVelocities(pc, x)
        ref = py.get_output_port(0).Eval(py.GetMyContextFromRoot(ctx))
        got = drive.get_output_port(0).Eval(drive.system.GetMyContextFromRoot(ctx))
        assert np.count_nonzero(got[np.arange(len(got)) != iv]) == 0
        if schedule(float(t)) is None:
            assert got[iv] == 0.0 and ref[iv] == 0.0
        worst = max(worst, abs(got[iv] - ref[iv]) / (1.0 + abs(ref[iv])))
        assert drive.torque_from_root(ctx) == got[iv]
        assert py.torque_from_root(ctx) == ref[iv]
    assert worst < 1e-12, worst


@pytest.mark.parametrize("name", sorted(SCHEDULES))
def test_implicit_damping_is_the_same_law(name):
    """``implicit_damping``: the joint's angular damping grows by kd on all three entries, and the
    drive's output minus that isotropic kd w equals the explicit drive's output on every velocity at
    every time (free phases included) and state (with the previous step's state equal to this one,
    so the extrapolated velocity is w): the same continuous law, -kd w_z; the logged torque is the
    whole law either way."""
    from knee_drake.build.simulation import build_knee_sim

    schedule = SCHEDULES[name]
    s = load_scenario("scenarios/passive_flexion.yaml")
    sims = {imp: build_knee_sim(s, schedule=schedule, implicit_drive_damping=imp) for imp in (False, True)}
    damping = {imp: np.array(sim.knee.joint.default_damping_vector()) for imp, sim in sims.items()}
    assert np.array_equal(damping[True], damping[False] + DEFAULT_KD_N_M_S_PER_RAD * np.array([1, 1, 1, 0, 0, 0]))
    ctxs = {imp: sim.diagram.CreateDefaultContext() for imp, sim in sims.items()}
    plant, v0 = sims[True].knee.plant, sims[True].knee.v_start
    nq = plant.num_positions()
    rng = np.random.default_rng(3)
    ends = [p[0] for p in schedule.phases]
    for t in list(rng.uniform(0.0, ends[-1] + 0.5, 40)) + ends:
        x = plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(ctxs[True])).copy()
        x[sims[True].knee.q_start + IDX_FLEXION] = rng.uniform(-0.2, 2.0)
        x[nq + v0:nq + v0 + 6] = rng.uniform(-3.0, 3.0, 6)
        out = {}
        for imp, sim in sims.items():
            ctx = ctxs[imp]
            ctx.SetTime(float(t))
            sim.knee.plant.SetPositionsAndVelocities(sim.knee.plant.GetMyMutableContextFromRoot(ctx), x)
            d = sim.driver
            if d.delay is not None:  # the previous step's state = this one: 2 w_n - w_(n-1) = w_n
                d.delay.GetMyMutableContextFromRoot(ctx).SetDiscreteState(np.tile(x, 2))  # its buffer
            port = d.get_output_port(0)
            out[imp] = np.array(port.Eval(port.get_system().GetMyContextFromRoot(ctx)))
        w = x[nq + v0:nq + v0 + 3]
        total = out[True].copy()
        total[v0:v0 + 3] -= DEFAULT_KD_N_M_S_PER_RAD * w
        assert np.max(np.abs(total - out[False])) < 1e-9 * (1.0 + np.max(np.abs(out[False]))), (t, total, out[False])
        assert sims[True].driver.torque_from_root(ctxs[True]) == sims[False].driver.torque_from_root(ctxs[False])


def test_implicit_damping_keeps_the_ramp_lag():
    """In the sweep the drive's damping holds flexion kd rate / kp = 0.30° behind the target; the
    split law keeps that lag (a missing or doubled damping moves it by 0.3°)."""
    from knee_drake.build.simulation import build_knee_sim, simulate
    from knee_drake.experiments.passive_flexion import schedule_for

    s = load_scenario("scenarios/passive_flexion.yaml", ["passive_flexion.mode=quasi_static",
                                                         "passive_flexion.sweep_rate_deg_per_s=15.0"])
    schedule, _ = schedule_for(s.passive_flexion)
    flexion = {}
    for imp in (False, True):
        sim = build_knee_sim(s, schedule=schedule, implicit_drive_damping=imp)
        ctx = sim.diagram.CreateDefaultContext()
        sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(ctx))
        simulate(sim, ctx, s.passive_flexion.settle_time_s + 1.0, s.simulator_config)
        flexion[imp] = np.degrees(sim.knee.jcs(sim.knee.plant.GetMyContextFromRoot(ctx))[0])
    assert abs(flexion[True] - flexion[False]) < 0.02, flexion


def test_implicit_damping_lifts_the_mesh_knees_4ms_limit():
    """Why the mesh knee diverged at 4 ms (docs/contact_speed.md): the drive's explicit -kd v on the
    tibia's flexion inertia about its centre of mass (kd h / I_eff = 40 * 0.004 / 0.067 = 2.4 > 2).
    The explicit drive at 4 ms trips the monitor in the 0° hold; the split law (implicit in SAP)
    holds the knee still; at 3 ms both hold the same flexion and translation after the 0.5 s hold."""
    from knee_drake.build.simulation import build_knee_sim, simulate
    from knee_drake.errors import SimulationFailed
    from knee_drake.experiments.passive_flexion import schedule_for

    def settle(h, implicit, t_end):
        s = load_scenario("scenarios/passive_flexion_mesh.yaml", [f"plant_config.time_step={h}"])
        schedule, _ = schedule_for(s.passive_flexion)
        sim = build_knee_sim(s, schedule=schedule, implicit_drive_damping=implicit)
        ctx = sim.diagram.CreateDefaultContext()
        sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(ctx))
        simulate(sim, ctx, t_end, s.simulator_config)
        return sim.knee.plant.GetPositionsAndVelocities(sim.knee.plant.GetMyContextFromRoot(ctx))

    with pytest.raises(SimulationFailed):
        settle(0.004, False, 0.12)
    x = settle(0.004, True, 0.12)
    assert np.all(np.abs(x[6:9]) < 2.0)  # rad/s: no step-to-step flip growing
    a, b = settle(0.003, False, 0.5), settle(0.003, True, 0.5)
    d_angles = np.abs(np.degrees(a[:3] - b[:3]))  # internal rotation, adduction, flexion
    assert d_angles[2] < 1e-3  # the held flexion: the drive's law and sign
    assert np.max(np.abs(a[3:6] - b[3:6])) < 5e-5  # m (the regression tolerance, 0.05 mm)
    # Internal rotation is still creeping at ~0.6°/s at the end of the 0.5 s hold, so a different
    # discretisation of the damping ends it elsewhere (0.13° with the first-order split, measured);
    # a wrong sign would run away instead.
    assert d_angles[0] < 0.2 and d_angles[1] < 0.05, d_angles


def test_drive_damping_is_validated():
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.errors import KneeDrakeError

    with pytest.raises(KneeDrakeError, match="passive_flexion.drive_damping"):
        load_and_validate("scenarios/passive_flexion_mesh.yaml", ["passive_flexion.drive_damping=sometimes"])


def test_implicit_drive_damping_is_refused_for_the_gravity_fall():
    """The fall releases the rig, so its implicit share (in the knee joint's own damping) would stay:
    refused with the field named, not a run that trips the energy monitor."""
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.errors import KneeDrakeError

    with pytest.raises(KneeDrakeError, match="passive_flexion.drive_damping: implicit applies to mode: quasi_static"):
        load_and_validate("scenarios/passive_flexion.yaml", ["passive_flexion.drive_damping=implicit"])
    load_and_validate("scenarios/passive_flexion_mesh.yaml", [])  # quasi-static + implicit stays valid
