"""The compiled gait laws (knee_drake.systems.gait_kernel) equal the numpy references on random
states: KneeMuscles' line forces and its spatial forces (compared as the resultant force and moment
about each body's origin in world, so a wrong sign, frame or application point fails), and the
PelvisMarker's wrench and power, at times inside and outside the spline grid."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import RotationalInertia, SpatialInertia
from pydrake.systems.framework import DiagramBuilder

from knee_drake.systems.gait_servos import PelvisMarker
from knee_drake.systems.knee_muscles import KneeMuscles


def _resultants(forces, plant, pc):
    """{body index: (moment about the body origin, force)}, world axes."""
    out = {}
    for s in forces:
        X = plant.get_body(s.body_index).EvalPoseInWorld(pc)
        r = X.rotation().multiply(s.p_BoBq_B)
        m0, f0 = out.get(int(s.body_index), (np.zeros(3), np.zeros(3)))
        f = s.F_Bq_W.translational()
        out[int(s.body_index)] = (m0 + s.F_Bq_W.rotational() + np.cross(r, f), f0 + f)
    return out


@pytest.mark.quick
@pytest.mark.parametrize("timed_tone", [False, True])
def test_knee_muscles_kernel_equals_numpy(timed_tone):
    rng = np.random.default_rng(18 + timed_tone)
    plant = MultibodyPlant(0.0)
    femur = plant.AddRigidBody("femur", SpatialInertia.SolidSphereWithMass(5.0, 0.05))
    tibia = plant.AddRigidBody("tibia", SpatialInertia.SolidSphereWithMass(3.0, 0.05))
    plant.Finalize()
    n = 7
    geom = {"p_F": rng.uniform(-0.05, 0.05, (n, 3)) + [0, 0.1, 0], "p_T": rng.uniform(-0.05, 0.05, (n, 3)) - [0, 0.1, 0],
            "fmax": rng.uniform(300, 3000, n), "lopt": rng.uniform(0.05, 0.15, n)}
    fl = np.linspace(-0.2, 2.2, 25)
    path = (fl, 0.05 * np.sin(fl), 0.2 * fl - 0.1 * fl ** 2)
    tone = (np.linspace(0, 1, 11), rng.uniform(0.0, 0.3, 11)) if timed_tone else 0.12
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    m = builder.AddSystem(KneeMuscles(femur, tibia, geom, path, tone))
    builder.Connect(plant.get_body_poses_output_port(), m.get_input_port(0))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), m.get_input_port(1))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc, mc = plant.GetMyContextFromRoot(ctx), m.GetMyContextFromRoot(ctx)
    n_zero, n_pos = 0, 0
    for _ in range(200):
        ctx.SetTime(rng.uniform(-0.1, 1.1))
        X_WF = RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)), rng.uniform(-1, 1, 3))
        X_FT = RigidTransform(RollPitchYaw(rng.uniform(-0.4, 0.4, 3) + [0, 0, rng.uniform(-0.2, 2.0)]),
                              rng.uniform(-0.01, 0.01, 3))
        plant.SetFreeBodyPose(pc, femur, X_WF)
        plant.SetFreeBodyPose(pc, tibia, X_WF @ X_FT)
        for b in (femur, tibia):
            plant.SetFreeBodySpatialVelocity(pc, b, SpatialVelocity(rng.uniform(-5, 5, 3), rng.uniform(-1, 1, 3)))
        F_ref = m.forces_reference(mc)[0]
        F = m.forces(mc)
        np.testing.assert_allclose(F, F_ref, rtol=1e-12, atol=1e-9 * np.max(np.abs(F_ref)))
        n_zero += int(np.sum(F_ref == 0.0))
        n_pos += int(np.sum(F_ref > 0.0))
        ref = _resultants(m.spatial_forces_reference(mc), plant, pc)
        got = _resultants(m.get_output_port(0).Eval(mc), plant, pc)
        assert set(got) == set(ref) == {int(femur.index()), int(tibia.index())}
        scale = 1.0 + np.max(np.abs(F_ref))
        for b in ref:
            for a_, b_ in zip(got[b], ref[b]):
                np.testing.assert_allclose(a_, b_, rtol=0, atol=1e-11 * scale)
    assert n_zero > 20 and n_pos > 200  # both the slack and the pulling branch were exercised


@pytest.mark.quick
def test_pelvis_marker_kernel_equals_numpy():
    rng = np.random.default_rng(5)
    plant = MultibodyPlant(0.0)
    com = np.array([-0.07, 0.02, 0.01])
    pelvis = plant.AddRigidBody("pelvis", SpatialInertia.MakeFromCentralInertia(11.0, com, RotationalInertia(0.1, 0.1, 0.1)))
    plant.Finalize()
    t_grid = np.arange(0.3, 1.5 + 1e-9, 0.01)
    w = 2 * np.pi * t_grid / 1.1
    coords = np.column_stack([0.5 * t_grid + 0.01 * np.sin(w), 0.02 * np.cos(2 * w), 0.03 * np.sin(w),
                              0.1 * np.sin(w) - 0.05, 0.06 * np.cos(w), 0.15 * np.sin(w + 0.4)])
    coords += 0.002 * rng.standard_normal(coords.shape)
    builder = DiagramBuilder()
    builder.AddSystem(plant)
    mk = builder.AddSystem(PelvisMarker(plant, pelvis, t_grid, coords, np.array([0.0, 0.0, 0.93]),
                                        2000.0, 300.0, 150.0, 15.0))
    builder.Connect(plant.get_body_poses_output_port(), mk.get_input_port(0))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), mk.get_input_port(1))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc, mc = plant.GetMyContextFromRoot(ctx), mk.GetMyContextFromRoot(ctx)
    for i in range(300):
        ctx.SetTime([0.0, 1.6, 1.5, 0.3][i] if i < 4 else rng.uniform(0.2, 1.6))
        plant.SetFreeBodyPose(pc, pelvis, RigidTransform(RollPitchYaw(rng.uniform(-np.pi, np.pi, 3)),
                                                         rng.uniform(-1, 1, 3)))
        plant.SetFreeBodySpatialVelocity(pc, pelvis, SpatialVelocity(rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)))
        F_r, tau_r, p_r = mk.wrench_reference(mc)
        F, tau, p = mk._wrench(mc)
        np.testing.assert_allclose(F, F_r, rtol=0, atol=1e-10 * (1 + np.max(np.abs(F_r))))
        np.testing.assert_allclose(tau, tau_r, rtol=0, atol=1e-10 * (1 + np.max(np.abs(tau_r))))
        assert abs(p - p_r) <= 1e-10 * (1 + abs(p_r))
        # the port carries the same wrench at the COM
        s = mk.get_output_port(0).Eval(mc)[0]
        assert int(s.body_index) == int(pelvis.index())
        np.testing.assert_array_equal(s.p_BoBq_B, com)
        np.testing.assert_array_equal(s.F_Bq_W.translational(), F)
        np.testing.assert_array_equal(s.F_Bq_W.rotational(), tau)


@pytest.mark.quick
def test_gait_monitor_periodic_stop_guarantee():
    """The fall / finite-state monitor checks at the first step and at the first step at or after
    each 5 ms mark: a fall (or NaN) is reported at the latest at that step, check_now at any time."""
    from types import SimpleNamespace

    from pydrake.systems.framework import EventStatus

    from knee_drake.systems.gait_sensors import GAIT_CHECK_PERIOD_S, gait_monitor

    plant = MultibodyPlant(0.0)
    model = plant.AddModelInstance("body")
    pelvis = plant.AddRigidBody("pelvis", model, SpatialInertia.SolidSphereWithMass(10.0, 0.1))
    plant.Finalize()
    ctx = plant.CreateDefaultContext()
    failed = EventStatus.Severity.kFailed
    P = GAIT_CHECK_PERIOD_S
    for kind in ("fall", "nan"):
        mon = gait_monitor(SimpleNamespace(plant=plant, model=model), 0.5)
        plant.SetFreeBodyPose(ctx, pelvis, RigidTransform([0.0, 0.0, 0.9]))
        statuses = []
        for k in range(1, 40):  # 1 ms steps; the model fails at the end of step 7 (t = 7 ms)
            ctx.SetTime(k * 1e-3)
            if k == 7:
                if kind == "fall":
                    plant.SetFreeBodyPose(ctx, pelvis, RigidTransform([0.0, 0.0, 0.3]))
                else:
                    x = ctx.get_continuous_state_vector().CopyToVector()
                    x[-1] = np.nan  # (SetPositions refuses a NaN)
                    ctx.get_mutable_continuous_state_vector().SetFromVector(x)
            if k in (7, 8):
                assert mon.check_now(ctx).severity() == failed  # checked now: fails now
            s = mon(ctx)
            statuses.append(s.severity())
            if s.severity() == failed:
                assert ("'fall'" if kind == "fall" else "'finite_state'") in s.message()
                break
        # first failure at the first step at or after the next 5 ms mark after 7 ms: 10 ms
        assert statuses.index(failed) + 1 == 10
        assert (statuses.index(failed) + 1) * 1e-3 - 7e-3 <= P + 1e-3
