"""The drawer hand compiled (systems.loading.TibialLoad with ``knee_joint``: the knee joint's
generalized force from the plant state) equals the spatial-force hand mapped through the plant's
Jacobian, at random knee states and times (force, axial torque and weight support; a wrong sign,
frame or lever arm fails)."""

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import load_scenario_text, validate_scenario
from knee_drake.build.knee import add_knee
from knee_drake.systems.loading import LoadProfile, TibialLoad


@pytest.mark.quick
@pytest.mark.parametrize("weight_support", [False, True])
def test_compiled_hand_equals_spatial_hand(weight_support):
    sc = validate_scenario(load_scenario_text("{experiment: drawer, output: {plots: false}}"))
    builder = DiagramBuilder()
    knee = add_knee(builder, sc.knee, sc.plant_config)
    plant = knee.plant
    point = np.array([0.03, -0.05, 0.004])
    force = LoadProfile([(0.0, 0.0), (0.2, 80.0), (0.5, -120.0), (0.9, 134.0)])
    torque = LoadProfile([(0.0, 0.0), (0.3, 5.0), (0.7, -5.0)])
    args = dict(direction_T=(0.9, 0.1, -0.2), force_profile=force, torque_profile=torque,
                weight_support=weight_support)
    ref = TibialLoad(plant, knee.tibia, point, **args)
    fast = TibialLoad(plant, knee.tibia, point, knee_joint=knee.joint, femur=knee.femur, **args)
    assert fast.compiled and not ref.compiled
    pc = plant.CreateDefaultContext()
    rc, fc = ref.CreateDefaultContext(), fast.CreateDefaultContext()
    rng = np.random.default_rng(3)
    nq = plant.num_positions()
    q0, v0 = knee.joint.position_start(), knee.joint.velocity_start()
    worst = 0.0
    for t in np.r_[rng.uniform(-0.1, 1.2, 200), [0.2, 0.5, 0.9]]:
        x = plant.GetPositionsAndVelocities(pc).copy()
        x[q0:q0 + 3] = rng.uniform(-1.5, 1.5, 3)
        x[q0 + 3:q0 + 6] = rng.uniform(-0.05, 0.05, 3)
        x[nq + v0:nq + v0 + 6] = rng.standard_normal(6)
        plant.SetPositionsAndVelocities(pc, x)
        rc.SetTime(t)
        fc.SetTime(t)
        ref.get_body_poses_input_port().FixValue(rc, plant.get_body_poses_output_port().Eval(pc))
        fast.get_state_input_port().FixValue(fc, x)
        tau_ref = np.zeros(plant.num_velocities())
        for f in ref.GetOutputPort("spatial_forces").Eval(rc):
            body = plant.get_body(f.body_index)
            J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, body.body_frame(), f.p_BoBq_B,
                                                  plant.world_frame(), plant.world_frame())
            tau_ref += J.T @ f.F_Bq_W.get_coeffs()
        tau = fast.GetOutputPort("generalized_force").Eval(fc)
        worst = max(worst, float(np.max(np.abs(tau - tau_ref))) / max(1.0, float(np.max(np.abs(tau_ref)))))
        assert np.all(tau[np.r_[:v0, v0 + 6:len(tau)]] == 0.0)
    assert worst < 1e-12, worst
    assert len(fast.GetOutputPort("spatial_forces").Eval(fc)) == 0


@pytest.mark.quick
@pytest.mark.parametrize("weight_support", [False, True])
def test_compiled_servo_equals_spatial_servo(weight_support):
    """The sequential-sectioning servo (DisplacementDrawer): force and the integral's update."""
    from pydrake.math import RigidTransform, RotationMatrix

    from knee_drake.systems.drawer_rig import DisplacementDrawer

    sc = validate_scenario(load_scenario_text("{experiment: drawer, output: {plots: false}}"))
    builder = DiagramBuilder()
    knee = add_knee(builder, sc.knee, sc.plant_config)
    plant = knee.plant
    point = np.array([0.03, -0.05, 0.004])
    ref = DisplacementDrawer(plant, knee.tibia, point, 1e-3, sign=-1.0, weight_support=weight_support)
    fast = DisplacementDrawer(plant, knee.tibia, point, 1e-3, sign=-1.0, weight_support=weight_support,
                              knee_joint=knee.joint, femur=knee.femur)
    assert fast.compiled and not ref.compiled
    pc = plant.CreateDefaultContext()
    rc, fc = ref.CreateDefaultContext(), fast.CreateDefaultContext()
    rng = np.random.default_rng(5)
    nq = plant.num_positions()
    q0, v0 = knee.joint.position_start(), knee.joint.velocity_start()
    X_WT0 = RigidTransform(RotationMatrix.MakeXRotation(0.3), [0.01, -0.02, 0.03])
    for sys_, ctx in ((ref, rc), (fast, fc)):
        sys_.engage(ctx, X_WT0, d_end_m=0.006, t_start_s=0.2, t_end_s=0.7)
    worst = worst_update = 0.0
    for t in np.r_[rng.uniform(0.0, 1.0, 150), [0.2, 0.7]]:
        x = plant.GetPositionsAndVelocities(pc).copy()
        x[q0:q0 + 3] = rng.uniform(-1.5, 1.5, 3)
        x[q0 + 3:q0 + 6] = rng.uniform(-0.05, 0.05, 3)
        x[nq + v0:nq + v0 + 6] = rng.standard_normal(6)
        plant.SetPositionsAndVelocities(pc, x)
        integral = rng.uniform(-30.0, 30.0)
        for ctx in (rc, fc):
            ctx.SetTime(t)
            ctx.get_mutable_discrete_state(0).SetFromVector([integral])
        ref.get_body_poses_input_port().FixValue(rc, plant.get_body_poses_output_port().Eval(pc))
        ref.get_body_spatial_velocities_input_port().FixValue(rc, plant.get_body_spatial_velocities_output_port().Eval(pc))
        fast.get_state_input_port().FixValue(fc, x)
        tau_ref = np.zeros(plant.num_velocities())
        for f in ref.GetOutputPort("spatial_forces").Eval(rc):
            J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, plant.get_body(f.body_index).body_frame(),
                                                  f.p_BoBq_B, plant.world_frame(), plant.world_frame())
            tau_ref += J.T @ f.F_Bq_W.get_coeffs()
        tau = fast.GetOutputPort("generalized_force").Eval(fc)
        worst = max(worst, float(np.max(np.abs(tau - tau_ref))) / max(1.0, float(np.max(np.abs(tau_ref)))))
        u_ref = ref.EvalUniquePeriodicDiscreteUpdate(rc).get_vector(0).get_value()[0]
        u_fast = fast.EvalUniquePeriodicDiscreteUpdate(fc).get_vector(0).get_value()[0]
        worst_update = max(worst_update, abs(u_fast - u_ref) / max(1.0, abs(u_ref)))
    assert worst < 1e-12, worst
    assert worst_update < 1e-12, worst_update
