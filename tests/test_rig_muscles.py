"""JAM's passive muscle tone on the knee-alone rig (``passive_flexion.muscle_activation``,
knee_drake.model.rig_muscles / build.rig_muscles): which muscles act, that every muscle pulls its
ends together (its force does negative work on lengthening), that the hamstrings flex and the
quadriceps pull the patella proximally, the tibia's static equilibrium at the settle, and the
option's schema check."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import load_scenario, validate_scenario
from knee_drake.build import knee as kb
from knee_drake.build.rig_muscles import add_rig_muscles, tibia_wrench_per_muscle
from knee_drake.errors import KneeDrakeError
from knee_drake.model.kinematics import IDX_FLEXION, JCS_FRAME_ROTATION
from knee_drake.model.rig_muscles import HAMSTRINGS, QUADRICEPS, knee_crossing_muscles, rig_body_transforms

SCENARIO = "scenarios/passive_flexion_jam_protocol.yaml"


def test_only_the_muscles_crossing_the_knee_act():
    with_patella = knee_crossing_muscles(patella=True)
    without = knee_crossing_muscles(patella=False)
    assert set(HAMSTRINGS) | {"gasmed_r", "gaslat_r", "grac_r", "sart_r", "tfl_r"} == set(without)
    assert set(with_patella) == set(without) | set(QUADRICEPS)
    # hip-only and ankle-only muscles are internal to one rigid group of the rig
    for name in ("glmax1_r", "iliacus_r", "soleus_r", "tibant_r", "addlong_r"):
        assert name not in with_patella


def test_path_bodies_sit_where_the_locked_hip_and_ankle_put_them():
    X = rig_body_transforms()
    assert X["femur_distal_r"][0] == "femur" and np.allclose(X["femur_distal_r"][1], np.eye(4))
    assert X["tibia_proximal_r"][0] == "tibia" and np.allclose(X["tibia_proximal_r"][1], np.eye(4))
    # lenhart2015.osim: tibia_r is tibia_proximal_r + 6 mm anterior; the hip centre ~0.4 m proximal
    assert np.allclose(X["tibia_r"][1][:3, 3], [0.006, 0.0, 0.0])
    assert 0.35 < X["pelvis"][1][1, 3] < 0.5 and X["pelvis"][0] == "femur"
    assert X["calcn_r"][0] == "tibia" and X["calcn_r"][1][1, 3] < -0.35  # the heel below the knee


RIG_KNEE = ["knee.articular=spherical", "knee.patella=true", "knee.ligaments.set=bundles12",
            "knee.ligaments.wrapping=none"]


def _rig_muscles(overrides=(), flexion_deg=45.0, internal_deg=0.0, **kwargs):
    """(muscle system, its context, the scenario) of the spherical Lenhart knee with the patella and
    the rig muscles at 2 % (``kwargs`` to add_rig_muscles), set to ``flexion_deg`` / ``internal_deg``."""
    s = load_scenario(SCENARIO, RIG_KNEE + list(overrides))
    builder = DiagramBuilder()
    knee = kb.add_knee(builder, s.knee, s.plant_config, num_extra_force_inputs=1)
    ms, _ = add_rig_muscles(builder, knee, 0.02, knee.spare_force_inputs[0], 0.01, **kwargs)
    ctx = builder.Build().CreateDefaultContext()
    knee.set_jcs(knee.plant.GetMyMutableContextFromRoot(ctx), flexion=np.radians(flexion_deg),
                 internal=np.radians(internal_deg))
    return ms, ms.GetMyContextFromRoot(ctx), s


@pytest.fixture(scope="module")
def rig():
    """Spherical Lenhart knee with the patella, the rig muscles at 2 %, flexed 45°."""
    s = load_scenario(SCENARIO, RIG_KNEE)
    builder = DiagramBuilder()
    knee = kb.add_knee(builder, s.knee, s.plant_config, num_extra_force_inputs=1)
    ms, _ = add_rig_muscles(builder, knee, 0.02, knee.spare_force_inputs[0], 0.01)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = knee.plant.GetMyMutableContextFromRoot(ctx)
    knee.set_jcs(pc, flexion=np.radians(45.0), internal=np.radians(3.0))
    return diagram, ctx, knee, ms


def test_every_muscle_pulls_its_ends_together(rig):
    """Power of the muscles' spatial forces = -sum F_m dL_m/dt for any velocity: a force pushing
    the ends apart (a sign error) or on the wrong body would break it."""
    diagram, ctx, knee, ms = rig
    plant = knee.plant
    pc = plant.GetMyMutableContextFromRoot(ctx)
    rng = np.random.default_rng(3)
    ms_ctx = ms.GetMyContextFromRoot(ctx)
    for _ in range(3):
        plant.SetVelocities(pc, rng.normal(0.0, 0.5, plant.num_velocities()))
        F = ms.GetOutputPort("force").Eval(ms_ctx)
        dL = ms.GetOutputPort("lengthening_speed").Eval(ms_ctx)
        assert np.all(F >= 0.0) and np.sum(F) > 10.0
        power = 0.0
        for sf in ms.GetOutputPort("spatial_forces").Eval(ms_ctx):
            body = plant.get_body(sf.body_index)
            V = body.EvalSpatialVelocityInWorld(pc)
            power += sf.F_Bq_W.dot(V)  # forces are about the body origin (p_BoBq_B = 0)
        assert power == pytest.approx(-float(F @ dL), rel=1e-6, abs=1e-9)
    plant.SetVelocities(pc, np.zeros(plant.num_velocities()))


def test_per_muscle_tibia_wrenches_add_up_to_the_systems_force(rig):
    diagram, ctx, knee, ms = rig
    plant = knee.plant
    pc = plant.GetMyContextFromRoot(ctx)
    ms_ctx = ms.GetMyContextFromRoot(ctx)
    F = ms.GetOutputPort("force").Eval(ms_ctx)
    f, m = tibia_wrench_per_muscle(ms, knee, pc, F)
    tib = [sf for sf in ms.GetOutputPort("spatial_forces").Eval(ms_ctx) if sf.body_index == knee.tibia.index()]
    assert len(tib) == 1
    assert np.allclose(f.sum(axis=0), tib[0].F_Bq_W.translational(), atol=1e-9)
    assert np.allclose(m.sum(axis=0), tib[0].F_Bq_W.rotational(), atol=1e-9)


def test_hamstrings_flex_and_the_quadriceps_pull_the_patella_proximally(rig):
    diagram, ctx, knee, ms = rig
    plant = knee.plant
    pc = plant.GetMyContextFromRoot(ctx)
    ms_ctx = ms.GetMyContextFromRoot(ctx)
    F = ms.GetOutputPort("force").Eval(ms_ctx)
    _, m = tibia_wrench_per_muscle(ms, knee, pc, F)
    R_WF = knee.femur.EvalPoseInWorld(pc).rotation().matrix()
    flex_axis = R_WF @ JCS_FRAME_ROTATION.matrix()[:, IDX_FLEXION]
    for name in HAMSTRINGS:
        k = ms.index(name)
        assert F[k] > 0.0 and m[k] @ flex_axis > 0.0, name  # tension flexes the knee
    # no quadriceps force on the tibia: they end on the patella ...
    for name in QUADRICEPS:
        assert np.allclose(m[ms.index(name)], 0.0)
    # ... which they pull towards the hip (femur +y), the extension pull the patellar tendon passes on
    pat = [sf for sf in ms.GetOutputPort("spatial_forces").Eval(ms_ctx) if sf.body_index == knee.patella.index()]
    f_F = R_WF.T @ pat[0].F_Bq_W.translational()
    quad_total = sum(F[ms.index(n)] for n in QUADRICEPS)
    assert f_F[1] > 0.8 * quad_total > 0.0


def test_the_settled_tibia_is_in_static_equilibrium_with_the_muscles():
    """The settle at 0° on the spherical knee with the tone: the muscles' wrench is a load group of
    the balance, and ligaments + contact + gravity + muscles + rig cancel."""
    from knee_drake.experiments import passive_flexion

    s = load_scenario(SCENARIO, ["knee.articular=spherical", "passive_flexion.muscle_activation=0.02",
                                 "passive_flexion.target_flexion_deg=5", "output.plots=false"])
    summary = passive_flexion.run(s).summary
    eq = summary["equilibrium_0deg"]
    assert eq["relative_force"] < 1e-3 and eq["relative_moment"] < 1e-2
    assert eq["max_speed_at_release"] < 0.01
    mus = np.linalg.norm(eq["groups"]["muscles"]["moment_N_m"])
    assert mus > 1.0  # the muscles are a real load on the tibia (gastrocnemius, hamstrings)
    row = summary["muscles"]["at_deg"]["0"]
    assert row["sum_moment_flexion_N_m"] > 0.0  # at 0° the knee-crossing muscles flex it
    assert summary["muscles"]["activation"] == 0.02


@pytest.mark.parametrize("value, message", [
    ("1.5", "passive_flexion.muscle_activation: must be within [0, 1], got 1.5"),
    ("-0.1", "passive_flexion.muscle_activation: must be within [0, 1], got -0.1"),
])
def test_muscle_activation_schema_names_the_field(value, message):
    s = load_scenario(SCENARIO, [f"passive_flexion.muscle_activation={value}"])
    with pytest.raises(KneeDrakeError, match=message.replace("[", r"\[").replace("]", r"\]").replace(".", r"\.")):
        validate_scenario(s)


def test_muscle_activation_wrong_type_names_the_field():
    with pytest.raises(KneeDrakeError, match=r"passive_flexion\.muscle_activation"):
        validate_scenario(load_scenario(SCENARIO, ["passive_flexion.muscle_activation=lots"]))


def test_the_tone_holds_the_patella_in_the_groove():
    """Without a quadriceps force the patella floats off the trochlea (patellofemoral contact ~1 N,
    docs/contact_speed.md); JAM's 2 % tone (the quadriceps' active and passive force on the patella)
    seats it: tens of N of patellofemoral contact and no tumbling during the sweep."""
    from knee_drake.experiments import passive_flexion

    base = ["knee.articular=spherical", "knee.patella=true", "knee.patellar_tendon=implicit",
            "knee.pt_slack_scale=1.0", "passive_flexion.target_flexion_deg=5", "passive_flexion.settle_time_s=0.3",
            "output.plots=false"]
    off = passive_flexion.run(load_scenario(SCENARIO, base)).summary
    on = passive_flexion.run(load_scenario(SCENARIO, base + ["passive_flexion.muscle_activation=0.02"])).summary
    assert off["patella"]["max_patellofemoral_contact_N"] < 5.0
    assert on["patella"]["max_patellofemoral_contact_N"] > 20.0
    assert on["muscles"]["at_deg"]["0"]["patella_muscles_force_N"] > 20.0
    assert on["patella"]["max_angular_speed_sweep_rad_s"] < 1.0
    # the tibia balance counts the implicit PT (the quadriceps' pull reaches the tibia through it)
    eq = on["equilibrium_0deg"]
    assert "patellar_tendon" in eq["groups"] and eq["relative_force"] < 1e-3
    assert abs(eq["groups"]["patellar_tendon"]["force_N"][0]) > 20.0


def test_the_curve_option_reaches_the_rig_muscles(rig):
    """``passive_flexion.muscle_curves: millard2012`` (validated; unknown values name the field) gives
    the rig muscles Millard's curves: the compiled forces equal the numpy law with those curves, and
    the vasti at 45° pull less than with De Groote's (no passive force near optimal length)."""
    from knee_drake.laws.muscle import rigid_tendon_force

    with pytest.raises(KneeDrakeError, match="passive_flexion.muscle_curves: must be one of"):
        validate_scenario(load_scenario(SCENARIO, ["passive_flexion.muscle_curves=hill"]))
    ms, mc, s = _rig_muscles(["passive_flexion.muscle_curves=millard2012"], internal_deg=3.0,
                             curves="millard2012")
    assert s.passive_flexion.muscle_curves == "millard2012"
    F, L = ms.GetOutputPort("force").Eval(mc), ms.GetOutputPort("length").Eval(mc)
    assert all(p.curves == "millard2012" for p in ms.params)
    ref = [float(rigid_tendon_force(p, 0.02, L[i])) for i, p in enumerate(ms.params)]
    assert np.allclose(F, ref, rtol=1e-9, atol=1e-9)
    _, ctx0, _, ms0 = rig
    F0 = ms0.GetOutputPort("force").Eval(ms0.GetMyContextFromRoot(ctx0))
    vasti = [ms.index(m) for m in ("vasmed_r", "vaslat_r", "vasint_r")]
    assert np.all(F[vasti] < F0[vasti] - 1.0), (F[vasti], F0[vasti])


def test_the_drawers_hip_flexion_moves_only_the_two_joint_muscles():
    """``drawer.hip_flexion_deg`` (JAM's AnteriorLaxity examples flex the hip with the knee, 25°)
    locks the hip there: the rectus femoris shortens over the flexed hip, the hamstrings lengthen
    (by roughly their hip moment arm × 25°), the one-joint knee muscles do not change; the schema
    names the field."""
    from knee_drake.build.rig_muscles import rig_pose

    d = load_scenario("scenarios/drawer_jam_preset.yaml").drawer
    assert d.hip_flexion_deg == 25.0 and np.isclose(rig_pose(d)["hip_flex_r"], np.radians(25.0))
    lengths = {}
    for hip in (0.0, 25.0):
        ms, mc, _ = _rig_muscles(flexion_deg=25.0, pose={"hip_flex_r": np.radians(hip)})
        L = ms.GetOutputPort("length").Eval(mc)
        lengths[hip] = {n: float(L[ms.index(n)]) for n in ms.muscle_names}
    d_mm = {n: 1e3 * (lengths[25.0][n] - lengths[0.0][n]) for n in lengths[0.0]}
    assert d_mm["recfem_r"] < -5.0, d_mm
    for n in ("bflh_r", "semimem_r", "semiten_r"):
        assert 5.0 < d_mm[n] < 40.0, d_mm
    for n in ("vasmed_r", "vaslat_r", "vasint_r", "bfsh_r", "gasmed_r", "gaslat_r"):
        assert abs(d_mm[n]) < 1e-9, d_mm
    with pytest.raises(KneeDrakeError, match=r"drawer\.hip_flexion_deg"):
        validate_scenario(load_scenario("scenarios/drawer_jam_preset.yaml", ["drawer.hip_flexion_deg=200"]))


def test_the_jam_resources_passive_strains_reach_the_rig_muscles():
    """``passive_flexion.muscle_passive_strain: jam_resources`` (validated, the field named) gives the
    seven muscles of sdf/lenhart2015/jam_resources_muscle_curves.yaml their strain 2.0 and every other
    muscle the default; the system evaluates them by the per-muscle law (not the compiled one, which
    knows only the defaults), so its forces equal rigid_tendon_force per muscle."""
    from knee_drake.laws.muscle import rigid_tendon_force
    from knee_drake.model.rig_muscles import jam_resources_passive_strains

    with pytest.raises(KneeDrakeError, match="passive_flexion.muscle_passive_strain: must be one of"):
        validate_scenario(load_scenario(SCENARIO, ["passive_flexion.muscle_passive_strain=stiff"]))
    strains = jam_resources_passive_strains()
    assert set(strains) == {"gaslat_r", "gasmed_r", "recfem_r", "soleus_r", "vasint_r", "vaslat_r", "vasmed_r"}
    ms, mc, s = _rig_muscles(["passive_flexion.muscle_passive_strain=jam_resources"], flexion_deg=0.0,
                             passive_strain="jam_resources")
    assert s.passive_flexion.muscle_passive_strain == "jam_resources"
    for p in ms.params:
        assert p.passive_strain_at_one_norm_force == strains.get(p.name, 0.0), p.name
    assert ms._cp is None
    F, L = ms.GetOutputPort("force").Eval(mc), ms.GetOutputPort("length").Eval(mc)
    ref = [float(rigid_tendon_force(p, 0.02, L[i])) for i, p in enumerate(ms.params)]
    assert np.allclose(F, ref, rtol=1e-9, atol=1e-9)
    # the medial gastrocnemius, stretched over the locked 0° ankle at full extension, pulls less
    ms0, mc0, _ = _rig_muscles(flexion_deg=0.0)
    F0 = ms0.GetOutputPort("force").Eval(mc0)
    i = ms.index("gasmed_r")
    assert F[i] < 0.7 * F0[i], (F[i], F0[i])
    j = ms.index("bfsh_r")
    assert F[j] == pytest.approx(F0[j], rel=1e-9)  # a muscle without its own strain is unchanged
