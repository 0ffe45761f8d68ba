"""The knee flexion servo as Drake primitives (systems.gait_servos.KneeFlexionServoDrive) equals the
Python KneeFlexionServo: torque and generalized force at random states and times, inside the grid,
past its end (both hold the target there) and with / without a feed-forward."""

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RevoluteJoint, SpatialInertia
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import PassThrough

from knee_drake.systems.gait_servos import KneeFlexionServo, KneeFlexionServoDrive


def _plant(n=4):
    plant = MultibodyPlant(0.0)
    parent = plant.world_body()
    for i in range(n):
        body = plant.AddRigidBody(f"b{i}", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
        plant.AddJoint(RevoluteJoint(f"j{i}", parent.body_frame(), body.body_frame(), [0.0, 0.0, 1.0]))
        parent = body
    plant.Finalize()
    return plant


@pytest.mark.quick
@pytest.mark.parametrize("with_feedforward", [False, True])
def test_primitive_servo_equals_python_servo(with_feedforward):
    rng = np.random.default_rng(7)
    plant = _plant()
    nq, nv = plant.num_positions(), plant.num_velocities()
    iq, iv = 2, 2
    t_grid = np.arange(0.0, 1.2 + 1e-9, 0.005)
    flexion = 0.6 + 0.5 * np.sin(2 * np.pi * t_grid / 1.1) + 0.05 * rng.standard_normal(len(t_grid))
    kp, kd = 800.0, 800.0 * 0.02
    ff = (np.linspace(-0.1, 1.3, 97), 20.0 * rng.standard_normal(97)) if with_feedforward else None
    builder = DiagramBuilder()
    state = builder.AddSystem(PassThrough(nq + nv))
    builder.ExportInput(state.get_input_port(), "x")
    py = builder.AddSystem(KneeFlexionServo(plant, iq, iv, t_grid, flexion, kp, kd, feedforward=ff))
    prim = KneeFlexionServoDrive(builder, plant, iq, iv, t_grid, flexion, kp, kd, feedforward=ff)
    builder.Connect(state.get_output_port(), py.get_input_port(0))
    builder.Connect(state.get_output_port(), prim.get_input_port(0))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pyc, = (py.GetMyContextFromRoot(ctx),)
    worst_tau = 0.0
    for t in np.r_[rng.uniform(0.0, 1.2, 300), t_grid[::37], [1.2, 1.25, 3.0]]:
        x = rng.standard_normal(nq + nv)
        ctx.SetTime(t)
        diagram.get_input_port(0).FixValue(ctx, x)
        tau_py = py.get_output_port(0).Eval(pyc)
        tau_prim = prim.get_output_port(0).Eval(prim.spread.GetMyContextFromRoot(ctx))
        torque_prim = prim.get_output_port(1).Eval(diagram.GetSubsystemContext(
            prim.get_output_port(1).get_system(), ctx))
        assert tau_prim.shape == (nv,)
        assert np.all(tau_prim[np.arange(nv) != iv] == 0.0)
        assert torque_prim[0] == tau_prim[iv]
        worst_tau = max(worst_tau, abs(tau_prim[iv] - tau_py[iv]) / max(1.0, abs(tau_py[iv])))
        assert tau_py[iv] == pytest.approx(py.get_output_port(1).Eval(pyc)[0])
    # round-off of a cubic evaluated in two bases (torques of ~1e2-1e3 N·m)
    assert worst_tau < 1e-10, worst_tau
