"""The compiled ligament path (knee_drake.systems.ligament_kernel) equals the numpy reference
LigamentSystem to round-off, for every ligament variant, on random knee states."""

import zlib

import numpy as np
import pytest
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.framework import DiagramBuilder

from knee_drake.build.knee import add_knee
from knee_drake.model.ligament_set import ligament_wraps
from knee_drake.systems.ligaments import LigamentSystem
from knee_drake.app.scenarios import load_scenario
from knee_drake.systems.ligament_kernel import CompiledLigamentSystem

VARIANTS = {
    "bundles12": ("scenarios/passive_flexion.yaml", []),
    "bundles12_damped_no_acl": ("scenarios/passive_flexion_no_acl.yaml", ["knee.ligaments.damping_N_s_per_m=30"]),
    "fibres": ("scenarios/passive_flexion_fibres.yaml", []),
    "fibres_ellipsoids": ("scenarios/passive_flexion_fibres.yaml", ["knee.ligaments.wrapping=lenhart_ellipsoids"]),
    "fibres_all_wraps": ("scenarios/passive_flexion_fibres.yaml", ["knee.ligaments.wrapping=lenhart_all"]),
}


def _both(path, overrides):
    """A knee with the numpy reference system and a compiled system on the same plant and bundles."""
    s = load_scenario(path, list(overrides) + ["knee.force_backend=numpy"])
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    assert isinstance(knee.ligaments, LigamentSystem)
    compiled = builder.AddSystem(CompiledLigamentSystem(knee.plant, knee.bundles, knee.joint, knee.femur, knee.tibia,
                                                        wraps=ligament_wraps(knee.bundles, s.knee.ligaments)))
    builder.Connect(knee.plant.get_state_output_port(), compiled.get_state_input_port())
    builder.Connect(knee.plant.get_body_poses_output_port(), compiled.GetInputPort("body_poses"))
    diagram = builder.Build()
    return knee, compiled, diagram


def _reference_generalized_force(plant, pc, forces):
    tau = np.zeros(plant.num_velocities())
    for sf in forces:
        body = plant.get_body(sf.body_index)
        J = plant.CalcJacobianSpatialVelocity(pc, JacobianWrtVariable.kV, body.body_frame(), sf.p_BoBq_B,
                                              plant.world_frame(), plant.world_frame())
        tau += J.T @ sf.F_Bq_W.get_coeffs()
    return tau


def random_knee_states(n, seed=0):
    """(q, v) of the knee joint: flexion -5..130°, ad/abduction ±8°, rotation ±25°, translations
    ±8 mm, angular rates ±5 rad/s, translational rates ±0.2 m/s."""
    rng = np.random.default_rng(seed)
    q = np.column_stack([rng.uniform(-0.44, 0.44, n), rng.uniform(-0.14, 0.14, n), rng.uniform(-0.09, 2.27, n),
                         rng.uniform(-0.008, 0.008, (n, 3))])
    v = np.column_stack([rng.uniform(-5, 5, (n, 3)), rng.uniform(-0.2, 0.2, (n, 3))])
    return q, v


@pytest.mark.parametrize("variant", sorted(VARIANTS))
def test_kernel_equals_numpy_reference_on_random_states(variant):
    knee, compiled, diagram = _both(*VARIANTS[variant])
    plant = knee.plant
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    ref_ctx = knee.ligaments.GetMyContextFromRoot(ctx)
    cmp_ctx = compiled.GetMyContextFromRoot(ctx)
    q0, v0 = knee.q_start, knee.v_start
    qs, vs = random_knee_states(300, seed=zlib.crc32(variant.encode()))
    worst = {}
    n_taut = 0
    for q, v in zip(qs, vs):
        x = plant.GetPositionsAndVelocities(pc)
        x[q0:q0 + 6] = q
        x[plant.num_positions() + v0:plant.num_positions() + v0 + 6] = v
        plant.SetPositionsAndVelocities(pc, x)
        ref = knee.ligaments.eval_state(ref_ctx)
        got = compiled.eval_state(cmp_ctx)
        n_taut += int(np.sum(ref.force > 0))
        for attr, scale in (("length", 1.0), ("strain", 1.0), ("rate", 1.0), ("force", 1.0 + np.max(ref.force))):
            err = np.max(np.abs(getattr(got, attr) - getattr(ref, attr))) / scale
            worst[attr] = max(worst.get(attr, 0.0), err)
        tau_ref = _reference_generalized_force(plant, pc, knee.ligaments.GetOutputPort("spatial_forces").Eval(ref_ctx))
        tau = compiled.GetOutputPort("generalized_force").Eval(cmp_ctx)
        worst["tau"] = max(worst.get("tau", 0.0), np.max(np.abs(tau - tau_ref)) / (1.0 + np.max(np.abs(tau_ref))))
        # the analysis output (spatial forces) gives the same wrench on the tibia
        for sf_ref, sf in zip(knee.ligaments.GetOutputPort("spatial_forces").Eval(ref_ctx),
                              compiled.GetOutputPort("spatial_forces").Eval(cmp_ctx)):
            assert sf_ref.body_index == sf.body_index
            d = np.max(np.abs(sf_ref.F_Bq_W.get_coeffs() - sf.F_Bq_W.get_coeffs()))
            worst["spatial"] = max(worst.get("spatial", 0.0), d / (1.0 + np.max(np.abs(sf_ref.F_Bq_W.get_coeffs()))))
    print(variant, n_taut, {k: f"{e:.1e}" for k, e in worst.items()})
    assert n_taut > 300, "the random states must load the ligaments"
    assert all(e < 1e-9 for e in worst.values()), worst


@pytest.mark.parametrize("scenario", ["passive_flexion", "passive_flexion_fibres_wrapped"])
def test_compiled_and_numpy_backends_give_the_same_run(scenario):
    """A whole short scenario (settling, fall, analysis) with each backend: every summary number
    equal to round-off growth (the two paths differ by rounding only)."""
    import regression

    path = regression.REPO / "scenarios" / f"{scenario}.yaml"
    short = ["passive_flexion.settle_time_s=0.1", "passive_flexion.duration_s=0.4"]
    ref = regression.flatten(regression.run_summary(path, short + ["knee.force_backend=numpy"]))
    got = regression.flatten(regression.run_summary(path, short + ["knee.force_backend=compiled"]))
    bad = regression.compare(ref, got, rtol=1e-8, atol=1e-9)  # compiled vs the numpy reference
    assert not bad, "\n".join(bad[:20])


def test_kernel_equals_numpy_reference_in_the_full_body():
    """The detailed knee in the full body (the femur moves with the whole skeleton): the kernel's
    generalized force, non-zero on the knee joint only, equals J^T F of the reference's spatial
    forces on every coordinate, on random whole-body states."""
    from knee_drake.build.fullbody import add_full_body
    from knee_drake.build.knee import knee_plant_config

    s = load_scenario("scenarios/gait_acl.yaml", [])
    builder = DiagramBuilder()
    fb = add_full_body(builder, knee_plant_config(s.plant_config, s.knee.articular), right_knee=s.knee)
    knee, plant = fb.knee, fb.plant
    assert isinstance(knee.ligaments, CompiledLigamentSystem)
    ref = builder.AddSystem(LigamentSystem(plant, knee.bundles, wraps=ligament_wraps(knee.bundles, s.knee.ligaments)))
    builder.Connect(plant.get_body_poses_output_port(), ref.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(), ref.GetInputPort("body_spatial_velocities"))
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    rng = np.random.default_rng(11)
    x0 = plant.GetPositionsAndVelocities(pc)
    nq, q0, v0 = plant.num_positions(), knee.q_start, knee.v_start
    qs, vs = random_knee_states(100, seed=5)
    worst, loaded = 0.0, 0
    knee_v = np.zeros(plant.num_velocities(), bool)
    knee_v[v0:v0 + 6] = True
    for q, v in zip(qs, vs):
        x = x0 + rng.normal(0.0, 0.2, len(x0))  # every other coordinate and rate moves too
        x[q0:q0 + 6] = q
        x[nq + v0:nq + v0 + 6] = v
        plant.SetPositionsAndVelocities(pc, x)
        tau_ref = _reference_generalized_force(plant, pc, ref.GetOutputPort("spatial_forces").Eval(ref.GetMyContextFromRoot(ctx)))
        tau = knee.ligaments.GetOutputPort("generalized_force").Eval(knee.ligaments.GetMyContextFromRoot(ctx))
        assert np.all(tau[~knee_v] == 0.0)
        loaded += int(np.max(np.abs(tau_ref)) > 10.0)
        worst = max(worst, np.max(np.abs(tau - tau_ref)) / (1.0 + np.max(np.abs(tau_ref))))
    assert loaded > 50, "the random states must load the ligaments"
    assert worst < 1e-9, worst


def test_unknown_force_backend_is_a_clear_error():
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.errors import KneeDrakeError

    with pytest.raises(KneeDrakeError, match=r"knee\.force_backend: must be one of compiled, numpy"):
        load_and_validate("scenarios/passive_flexion.yaml", ["knee.force_backend=fortran"])


def test_tree_kernel_equals_numpy_reference_with_menisci():
    """knee.menisci: the meniscal ligaments (tibia–meniscus, meniscus–meniscus transverse) and the
    knee's bundles by the compiled tree kernel equal the numpy reference on random states of the
    knee and of both menisci's free joints: every element output, and the generalized force on
    every coordinate equals J^T F of the reference's spatial forces (a wrong sign, frame or body
    fails this); the analysis spatial forces equal the reference's too."""
    from knee_drake.model.menisci import MENISCI

    s = load_scenario("scenarios/passive_flexion_menisci.yaml", ["knee.force_backend=numpy"])
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    assert isinstance(knee.ligaments, LigamentSystem)
    children = [(knee.menisci.bodies[side], knee.menisci.joints[side]) for side in MENISCI]
    compiled = builder.AddSystem(CompiledLigamentSystem(knee.plant, knee.bundles, knee.joint, knee.femur, knee.tibia,
                                                        wraps=ligament_wraps(knee.bundles, s.knee.ligaments),
                                                        children=children))
    assert compiled._is_tree
    builder.Connect(knee.plant.get_state_output_port(), compiled.get_state_input_port())
    builder.Connect(knee.plant.get_body_poses_output_port(), compiled.GetInputPort("body_poses"))
    diagram = builder.Build()
    plant = knee.plant
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    ref_ctx, cmp_ctx = knee.ligaments.GetMyContextFromRoot(ctx), compiled.GetMyContextFromRoot(ctx)
    nq = plant.num_positions()
    x0 = plant.GetPositionsAndVelocities(pc)
    qs, vs = random_knee_states(200, seed=21)
    rng = np.random.default_rng(4)
    meniscal = np.array([b.body_a not in ("femur", "tibia") or b.body_b not in ("femur", "tibia")
                         for b in knee.bundles])
    assert meniscal.sum() >= 10
    worst, n_taut = {}, 0
    for q, v in zip(qs, vs):
        x = x0.copy()
        x[knee.q_start:knee.q_start + 6] = q
        x[nq + knee.v_start:nq + knee.v_start + 6] = v
        for side in MENISCI:  # each meniscus displaced and moving on its free joint
            j = knee.menisci.joints[side]
            x[j.position_start():j.position_start() + 3] += rng.uniform(-0.1, 0.1, 3)
            x[j.position_start() + 3:j.position_start() + 6] += rng.uniform(-0.003, 0.003, 3)
            x[nq + j.velocity_start():nq + j.velocity_start() + 3] = rng.uniform(-3, 3, 3)
            x[nq + j.velocity_start() + 3:nq + j.velocity_start() + 6] = rng.uniform(-0.1, 0.1, 3)
        plant.SetPositionsAndVelocities(pc, x)
        ref, got = knee.ligaments.eval_state(ref_ctx), compiled.eval_state(cmp_ctx)
        n_taut += int(np.sum(ref.force[meniscal] > 0))
        for attr in ("length", "strain", "rate", "force"):
            scale = 1.0 + (np.max(ref.force) if attr == "force" else 0.0)
            worst[attr] = max(worst.get(attr, 0.0), np.max(np.abs(getattr(got, attr) - getattr(ref, attr))) / scale)
        ref_forces = knee.ligaments.GetOutputPort("spatial_forces").Eval(ref_ctx)
        tau_ref = _reference_generalized_force(plant, pc, ref_forces)
        tau = compiled.GetOutputPort("generalized_force").Eval(cmp_ctx)
        worst["tau"] = max(worst.get("tau", 0.0), np.max(np.abs(tau - tau_ref)) / (1.0 + np.max(np.abs(tau_ref))))
        got_forces = {int(sf.body_index): sf.F_Bq_W.get_coeffs()
                      for sf in compiled.GetOutputPort("spatial_forces").Eval(cmp_ctx)}
        for sf in ref_forces:
            c = sf.F_Bq_W.get_coeffs()
            worst["spatial"] = max(worst.get("spatial", 0.0),
                                   np.max(np.abs(got_forces[int(sf.body_index)] - c)) / (1.0 + np.max(np.abs(c))))
    print("menisci", n_taut, {k: f"{e:.1e}" for k, e in worst.items()})
    assert n_taut > 200, "the random states must load the meniscal ligaments"
    assert all(e < 1e-9 for e in worst.values()), worst
