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
