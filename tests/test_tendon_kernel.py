"""The compiled tendon path (knee_drake.systems.tendon_kernel) equals the numpy reference
TendonSystem to round-off on random states of the knee and the patella, and the extension scenario
runs the same with either backend."""

import zlib

import numpy as np
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import load_scenario
from knee_drake.build.knee import add_knee, pt_slack_scale
from knee_drake.systems.tendon_kernel import CompiledTendonSystem
from knee_drake.systems.tendons import TendonSystem
from test_ligament_kernel import _reference_generalized_force, random_knee_states


def _numpy_and_compiled_tendons(builder, s, knee, plant):
    """Beside ``knee``'s numpy TendonSystem, a CompiledTendonSystem on the same plant; the diagram
    built. Returns (compiled system, root context, plant context, numpy and compiled contexts, the
    default state, nq)."""
    assert isinstance(knee.tendons, TendonSystem)
    data = knee.patella_handles.data
    comp = builder.AddSystem(CompiledTendonSystem(plant, knee.femur, knee.tibia, knee.patella, knee.joint,
                                                  knee.patella_joint, data, pt_slack_scale(s.knee, data)))
    builder.Connect(plant.get_state_output_port(), comp.GetInputPort("state"))
    builder.Connect(plant.get_body_poses_output_port(), comp.GetInputPort("body_poses"))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    rc, cc = knee.tendons.GetMyContextFromRoot(ctx), comp.GetMyContextFromRoot(ctx)
    x0 = plant.GetPositionsAndVelocities(pc)
    nq = plant.num_positions()
    return comp, ctx, pc, rc, cc, x0, nq


def test_tendon_kernel_equals_numpy_reference_on_random_states():
    """Lengths, forces, wrap flags, the PT resultant, the QT force and the generalized force on every
    coordinate (J^T F of the reference's spatial forces: a wrong sign, frame or point fails this)."""
    s = load_scenario("scenarios/extension.yaml", ["knee.force_backend=numpy", "knee.patellar_tendon=explicit"])
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    plant = knee.plant
    comp, ctx, pc, rc, cc, x0, nq = _numpy_and_compiled_tendons(builder, s, knee, plant)
    qs, vs = random_knee_states(200, seed=zlib.crc32(b"tendons"))
    rng = np.random.default_rng(8)
    pj = knee.patella_joint
    worst, n_pt, n_wrap = {}, 0, 0
    for q, v in zip(qs, vs):
        x = x0.copy()
        x[knee.q_start:knee.q_start + 6] = q
        x[nq + knee.v_start:nq + knee.v_start + 6] = v
        # the patella turned and moved about its default pose, far enough for the QT to wrap the groove
        x[pj.position_start():pj.position_start() + 3] += rng.uniform(-0.3, 0.3, 3)
        x[pj.position_start() + 3:pj.position_start() + 6] += rng.uniform(-0.04, 0.04, 3)
        x[nq + pj.velocity_start():nq + pj.velocity_start() + 6] = np.r_[rng.uniform(-4, 4, 3), rng.uniform(-0.2, 0.2, 3)]
        plant.SetPositionsAndVelocities(pc, x)
        F = rng.uniform(-50.0, 800.0)
        knee.tendons.GetInputPort("quadriceps_force").FixValue(rc, [F])
        comp.GetInputPort("quadriceps_force").FixValue(cc, [F])
        if rng.uniform() < 0.3:
            scale = rng.uniform(0.9, 1.1)
            knee.tendons.set_pt_slack_scale(knee.tendons.GetMyMutableContextFromRoot(ctx), scale)
            comp.set_pt_slack_scale(comp.GetMyMutableContextFromRoot(ctx), scale)
        ref, got = knee.tendons.eval_state(rc), comp.eval_state(cc)
        n_pt += int(np.sum(ref.force[:3] > 0))
        n_wrap += int(np.sum(ref.wrapped))
        scale_f = 1.0 + np.max(np.abs(ref.force))
        for name, a, b, sc in (("length", got.length, ref.length, 1.0), ("force", got.force, ref.force, scale_f),
                               ("wrapped", got.wrapped, ref.wrapped, 1.0),
                               ("pt_total", got.pt_total, ref.pt_total, scale_f),
                               ("qt_W", got.qt_force_on_patella_W, ref.qt_force_on_patella_W, scale_f)):
            worst[name] = max(worst.get(name, 0.0), float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) / sc)
        ref_forces = knee.tendons.GetOutputPort("spatial_forces").Eval(rc)
        tau_ref = _reference_generalized_force(plant, pc, ref_forces)
        tau = comp.GetOutputPort("generalized_force").Eval(cc)
        worst["tau"] = max(worst.get("tau", 0.0), np.max(np.abs(tau - tau_ref)) / (1.0 + np.max(np.abs(tau_ref))))
        for sf_ref, sf in zip(ref_forces, comp.GetOutputPort("spatial_forces").Eval(cc)):
            assert sf_ref.body_index == sf.body_index
            c = sf_ref.F_Bq_W.get_coeffs()
            worst["spatial"] = max(worst.get("spatial", 0.0),
                                   np.max(np.abs(sf.F_Bq_W.get_coeffs() - c)) / (1.0 + np.max(np.abs(c))))
    print("tendons", n_pt, n_wrap, {k: f"{e:.1e}" for k, e in worst.items()})
    assert n_pt > 100 and n_wrap > 50, "the random states must load the PT and wrap the QT"
    assert all(e < 1e-9 for e in worst.values()), worst


def test_extension_runs_the_same_with_either_tendon_backend():
    """A short extension run (settling with the rig, then the quadriceps forcing) with each backend:
    every summary number equal to round-off growth."""
    import regression

    path = regression.REPO / "scenarios" / "extension.yaml"
    # the explicit PT (its kernel part; the scenario ships the implicit PT at 2 ms)
    short = ["extension.duration_s=0.3", "knee.patellar_tendon=explicit", "plant_config.time_step=0.0005"]
    ref = regression.flatten(regression.run_summary(path, short + ["knee.force_backend=numpy"]))
    got = regression.flatten(regression.run_summary(path, short + ["knee.force_backend=compiled"]))
    bad = regression.compare(ref, got, rtol=1e-7, atol=1e-8)  # compiled vs the numpy reference
    assert not bad, "\n".join(bad[:20])


def test_tendon_kernel_equals_numpy_reference_in_the_full_body():
    """knee.patella in the full body (the femur moves with the skeleton): the compiled tendons'
    generalized force equals J^T F of the numpy TendonSystem's spatial forces (patella, tibia and
    the QT's reaction on the femur) on every coordinate of random whole-body states with random
    quadriceps forces; it is zero above the femur (the tendons are internal to the knee). A wrong
    sign, frame, point or a missing reaction fails this."""
    from knee_drake.build.fullbody import add_full_body
    from knee_drake.build.knee import knee_plant_config

    s = load_scenario("scenarios/gait_muscles.yaml", ["knee.force_backend=numpy"])
    builder = DiagramBuilder()
    fb = add_full_body(builder, knee_plant_config(s.plant_config, s.knee.articular), right_knee=s.knee)
    knee, plant = fb.knee, fb.plant
    comp, ctx, pc, rc, cc, x0, nq = _numpy_and_compiled_tendons(builder, s, knee, plant)
    qs, vs = random_knee_states(80, seed=zlib.crc32(b"tendons in the full body"))
    rng = np.random.default_rng(81)
    pj = knee.patella_joint
    inside = np.zeros(plant.num_velocities(), bool)
    inside[knee.v_start:knee.v_start + 6] = inside[pj.velocity_start():pj.velocity_start() + 6] = True
    worst, loaded, n_wrap, above = 0.0, 0, 0, 0.0
    for q, v in zip(qs, vs):
        x = x0 + rng.normal(0.0, 0.2, len(x0))  # the pelvis, hips and every other joint move too
        x[knee.q_start:knee.q_start + 6] = q
        x[nq + knee.v_start:nq + knee.v_start + 6] = v
        x[pj.position_start():pj.position_start() + 6] = x0[pj.position_start():pj.position_start() + 6]
        x[pj.position_start():pj.position_start() + 3] += rng.uniform(-0.3, 0.3, 3)
        x[pj.position_start() + 3:pj.position_start() + 6] += rng.uniform(-0.04, 0.04, 3)
        x[nq + pj.velocity_start():nq + pj.velocity_start() + 6] = np.r_[rng.uniform(-4, 4, 3), rng.uniform(-0.2, 0.2, 3)]
        plant.SetPositionsAndVelocities(pc, x)
        F = rng.uniform(0.0, 800.0)
        knee.tendons.GetInputPort("quadriceps_force").FixValue(rc, [F])
        comp.GetInputPort("quadriceps_force").FixValue(cc, [F])
        ref_forces = knee.tendons.GetOutputPort("spatial_forces").Eval(rc)
        assert len(ref_forces) == 3  # patella, tibia, femur (the QT's reaction)
        tau_ref = _reference_generalized_force(plant, pc, ref_forces)
        tau = comp.GetOutputPort("generalized_force").Eval(cc)
        assert np.all(tau[~inside] == 0.0)
        above = max(above, float(np.max(np.abs(tau_ref[~inside]))) / (1.0 + np.max(np.abs(tau_ref))))
        loaded += int(np.max(np.abs(tau_ref)) > 10.0)
        n_wrap += int(np.sum(knee.tendons.eval_state(rc).wrapped))
        worst = max(worst, np.max(np.abs(tau - tau_ref)) / (1.0 + np.max(np.abs(tau_ref))))
        got, ref = comp.eval_state(cc), knee.tendons.eval_state(rc)
        assert np.allclose(got.force, ref.force, rtol=1e-12, atol=1e-9) and np.allclose(got.length, ref.length, atol=1e-15)
    print("full body tendons", loaded, n_wrap, f"{worst:.1e}", f"{above:.1e}")
    assert loaded > 40 and n_wrap > 10, "the random states must load the tendons and wrap the QT"
    assert above < 1e-9 and worst < 1e-9, (above, worst)


def test_compiled_quadriceps_equals_the_python_force_source():
    """CompiledQuadricepsForce against the Python QuadricepsForce in one diagram on the same plant
    state: every interpolation in time and flexion mode, a scaled table and no profile, at random
    times (before and after the start time) and random knee flexion (the state's flexion entry,
    degrees): equal to 1e-12 N. A wrong sign of t - t_start, a missing degree conversion or the wrong
    state entry fails this."""
    from knee_drake.model.patellofemoral import QuadricepsProfile
    from knee_drake.systems.tendon_kernel import CompiledQuadricepsForce
    from knee_drake.systems.tendons import QuadricepsForce

    s = load_scenario("scenarios/extension.yaml", [])
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    assert isinstance(knee.quadriceps, CompiledQuadricepsForce)
    plant = knee.plant
    iq = knee.q_start + 2  # flexion
    ref = builder.AddSystem(QuadricepsForce(plant, iq))
    builder.Connect(plant.get_state_output_port(), ref.GetInputPort("state"))
    diagram = builder.Build()
    rng = np.random.default_rng(17)
    x_t = [0.0, 0.4, 1.1, 1.5, 2.6, 3.0, 3.4]
    f_t = [20.0, 180.0, 420.0, 610.0, 300.0, 90.0, 40.0]
    x_f = [0.0, 15.0, 30.0, 45.0, 60.0, 90.0]
    f_f = [500.0, 420.0, 300.0, 260.0, 150.0, 100.0]
    profiles = [None]
    for interp in ("polynomial", "linear", "pchip"):
        profiles += [QuadricepsProfile(x_t, f_t, interpolation=interp, mode="time"),
                     QuadricepsProfile(x_f, f_f, interpolation=interp, mode="flexion"),
                     QuadricepsProfile(x_t, f_t, interpolation=interp, mode="time", scale_to_mean_N=250.0)]
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    qc, rc = knee.quadriceps.GetMyContextFromRoot(ctx), ref.GetMyContextFromRoot(ctx)
    worst, nonzero = 0.0, 0
    for profile in profiles:
        t_start = float(rng.uniform(0.0, 0.5))
        knee.quadriceps.set_profile(profile, t_start_s=t_start)
        ref.set_profile(profile, t_start_s=t_start)
        ts = np.r_[rng.uniform(-0.5, 4.5, 40), x_t, np.add(x_t, t_start)]
        for t in ts:
            q = plant.GetPositions(pc)
            q[iq] = rng.choice([rng.uniform(-0.3, 2.0), np.radians(rng.choice(x_f))])
            plant.SetPositions(pc, q)
            ctx.SetTime(float(t))
            a = knee.quadriceps.GetOutputPort("force").Eval(qc)[0]
            b = ref.GetOutputPort("force").Eval(rc)[0]
            assert b == ref.force_at(float(t), q[iq])
            worst = max(worst, abs(a - b))
            nonzero += b > 0
    assert nonzero > 300
    assert worst < 1e-12, worst
