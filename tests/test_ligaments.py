"""Tests of the ligament law, bundle loading, surgery edits and LigamentSystem."""

import dataclasses

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix, RollPitchYaw
from pydrake.multibody.math import SpatialVelocity
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.multibody.tree import PrismaticJoint, SpatialInertia, UnitInertia
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from knee_drake.errors import KneeDrakeError
from knee_drake.model.ligament_edits import CONDITIONS, LigamentEdit, apply_edits
from knee_drake.model.ligament_set import Bundle, load_bundles
from knee_drake.model.ligaments import blankevoort_energy, blankevoort_force, damping_force, k1_from_k2, k2_from_k1, k2_from_linear_stiffness, strain
from knee_drake.systems.ligaments import LigamentSystem

L0 = 0.03      # m
K2 = 1.0e5     # N/m
EPS1 = 0.03
K1 = K2 / (4 * EPS1 * L0)


# --------------------------------------------------------------------------- law

def test_zero_when_slack():
    lengths = np.linspace(0.0, L0, 11)
    assert np.all(blankevoort_force(lengths, L0, K1, K2) == 0.0)
    assert blankevoort_force(L0, L0, K1, K2) == 0.0


def test_values_by_hand():
    # toe region: eps = 0.02 -> dL = 0.6 mm, F = K1 dL^2
    L = L0 * 1.02
    assert blankevoort_force(L, L0, K1, K2) == pytest.approx(K1 * (0.02 * L0) ** 2)
    # linear: eps = 0.10 -> F = K2 (L - 1.03 L0) = K2 * 0.07 L0
    L = L0 * 1.10
    assert blankevoort_force(L, L0, K1, K2) == pytest.approx(K2 * 0.07 * L0)
    # in strain terms with k = K2 L0: toe F = k eps^2 / (4 eps1), linear F = k (eps - eps1)
    k = K2 * L0
    assert blankevoort_force(L0 * 1.05, L0, K1, K2) == pytest.approx(k * 0.05**2 / (4 * EPS1))
    assert blankevoort_force(L0 * 1.2, L0, K1, K2) == pytest.approx(k * (0.2 - EPS1))
    assert strain(0.033, 0.03) == pytest.approx(0.1)


def test_continuity_of_force_and_slope_at_transition():
    Lt = L0 * (1 + 2 * EPS1)
    h = 1e-7  # m
    below = blankevoort_force(Lt - h, L0, K1, K2)
    above = blankevoort_force(Lt + h, L0, K1, K2)
    at = blankevoort_force(Lt, L0, K1, K2)
    assert at == pytest.approx(K2 * EPS1 * L0, rel=1e-12)
    assert below == pytest.approx(at - K2 * h, rel=1e-6)
    assert above == pytest.approx(at + K2 * h, rel=1e-6)
    # one-sided slopes both equal K2 (toe slope 2 K1 (L - L0) = K2 at the transition)
    slope_below = (at - below) / h
    slope_above = (above - at) / h
    assert slope_below == pytest.approx(K2, rel=1e-3)
    assert slope_above == pytest.approx(K2, rel=1e-6)
    assert 2 * K1 * (Lt - L0) == pytest.approx(K2, rel=1e-12)


def test_stiffness_conversions_consistent():
    assert k1_from_k2(K2, L0, EPS1) == pytest.approx(K1)
    assert k2_from_k1(K1, L0, EPS1) == pytest.approx(4 * K1 * EPS1 * L0)
    assert k2_from_k1(K1, L0, EPS1) == pytest.approx(K2)
    assert k2_from_linear_stiffness(3000.0, L0) == pytest.approx(3000.0 / L0)


def test_vectorised_broadcast():
    L = np.array([0.02, 0.031, 0.04])
    F = blankevoort_force(L, np.full(3, L0), np.full(3, K1), np.full(3, K2))
    assert F.shape == (3,)
    assert F[0] == 0.0 and F[1] > 0 and F[2] > F[1]


def test_damping_only_when_taut_and_lengthening():
    c = 10.0
    assert damping_force(0.01, 0.2, c) == pytest.approx(2.0)
    assert damping_force(0.01, -0.2, c) == 0.0     # shortening
    assert damping_force(-0.01, 0.2, c) == 0.0     # slack
    assert damping_force(0.0, 0.2, c) == 0.0       # exactly at slack
    out = damping_force(np.array([0.1, -0.1, 0.1]), np.array([1.0, 1.0, -1.0]), c)
    assert np.allclose(out, [10.0, 0.0, 0.0])


# --------------------------------------------------------------------------- CSV

HEADER = ("name,femur_x_mm,femur_y_mm,femur_z_mm,tibia_x_mm,tibia_y_mm,tibia_z_mm,"
          "slack_length_mm,k_N_per_strain,k1_N_per_mm2,k2_N_per_mm,eps1,fibres,source,derivation\n")


def _row(name="aACL", fy="10", k2="100", slack="30", k1="27.78"):
    return f"{name},1,{fy},2,3,-20,4,{slack},3000,{k1},{k2},0.03,ACLam1-6,Lenhart 2015,mean\n"


def test_load_bundles_converts_units(tmp_path):
    path = tmp_path / "ligaments.csv"
    path.write_text(HEADER + _row() + _row("pACL", fy="12"))
    bundles = load_bundles(path)
    assert [b.name for b in bundles] == ["aACL", "pACL"]
    b = bundles[0]
    assert b.body_a == "femur" and b.body_b == "tibia"
    assert np.allclose(b.p_a_m, [0.001, 0.010, 0.002])
    assert np.allclose(b.p_b_m, [0.003, -0.020, 0.004])
    assert b.slack_length_m == pytest.approx(0.030)
    assert b.k2 == pytest.approx(1.0e5)
    assert b.k1 == pytest.approx(27.78e6)
    assert b.linear_stiffness_N_per_strain == pytest.approx(3000.0)
    assert b.source == "Lenhart 2015"


def test_load_bundles_missing_file(tmp_path):
    with pytest.raises(KneeDrakeError, match="not found"):
        load_bundles(tmp_path / "nope.csv")


def test_load_bundles_missing_column(tmp_path):
    path = tmp_path / "lig.csv"
    path.write_text(HEADER.replace("k2_N_per_mm,", "") + "aACL,1,2,3,4,5,6,30,3000,27,0.03,x,y,z\n")
    with pytest.raises(KneeDrakeError, match="missing column.*k2_N_per_mm") as err:
        load_bundles(path)
    assert "lig.csv" in str(err.value)


def test_load_bundles_negative_stiffness(tmp_path):
    path = tmp_path / "lig.csv"
    path.write_text(HEADER + _row() + _row("pACL", k2="-5"))
    with pytest.raises(KneeDrakeError) as err:
        load_bundles(path)
    msg = str(err.value)
    assert "lig.csv" in msg and "row 2" in msg and "pACL" in msg and "k2_N_per_mm" in msg


def test_load_bundles_zero_slack_and_non_numeric(tmp_path):
    path = tmp_path / "lig.csv"
    path.write_text(HEADER + _row(slack="0") + _row("pACL", fy="abc"))
    with pytest.raises(KneeDrakeError) as err:
        load_bundles(path)
    msg = str(err.value)
    assert "slack_length_mm" in msg and "row 1" in msg
    assert "femur_y_mm" in msg and "'abc'" in msg and "row 2" in msg


def test_load_bundles_duplicate_name(tmp_path):
    path = tmp_path / "lig.csv"
    path.write_text(HEADER + _row() + _row())
    with pytest.raises(KneeDrakeError, match="duplicate bundle name 'aACL'"):
        load_bundles(path)


# --------------------------------------------------------------------------- edits

def _bundles():
    names = ["aACL", "pACL", "aPCL", "pPCL", "aMCL"]
    out = []
    for i, n in enumerate(names):
        out.append(Bundle(n, "femur", [0.0, 0.01 * i, 0.0], "tibia", [0.0, -0.03, 0.0],
                          0.03, k1_from_k2(1e5, 0.03), 1e5))
    return out


def test_conditions():
    names = [b.name for b in apply_edits(_bundles(), [], condition="no_acl")]
    assert names == ["aPCL", "pPCL", "aMCL"]
    assert [b.name for b in apply_edits(_bundles(), condition="no_aacl")][0] == "pACL"
    assert len(apply_edits(_bundles())) == 5
    assert set(CONDITIONS) >= {"intact", "no_acl", "no_aacl", "no_pcl"}
    with pytest.raises(KneeDrakeError, match="unknown condition"):
        apply_edits(_bundles(), condition="broken")


def test_remove_and_scale():
    base = _bundles()
    out = apply_edits(base, [LigamentEdit(bundle="aMCL", remove=True),
                             LigamentEdit(bundle="aACL", stiffness_scale=2.0, slack_length_scale=1.1)])
    assert [b.name for b in out] == ["aACL", "pACL", "aPCL", "pPCL"]
    a = out[0]
    assert a.k2 == pytest.approx(2e5)
    assert a.slack_length_m == pytest.approx(0.033)
    assert a.k2 == pytest.approx(4 * a.k1 * a.eps1 * a.slack_length_m)  # still C1
    assert base[0].k2 == 1e5  # originals untouched


def test_offsets():
    out = apply_edits(_bundles(), [LigamentEdit(bundle="pACL", femur_offset_mm=[1, 0, -2],
                                                tibia_offset_mm=[0, 3, 0])])
    assert np.allclose(out[1].p_a_m, [0.001, 0.01, -0.002])
    assert np.allclose(out[1].p_b_m, [0.0, -0.027, 0.0])


def test_graft_stiffness_and_pretension():
    out = apply_edits(_bundles(), [LigamentEdit(bundle="aACL", graft_stiffness_N_per_strain=6000.0,
                                                graft_pretension_N=80.0)])
    g = out[0]
    assert g.linear_stiffness_N_per_strain == pytest.approx(6000.0)
    L_ref = np.linalg.norm(g.p_a_m - g.p_b_m)
    assert g.force(L_ref) == pytest.approx(80.0, rel=1e-9)
    # a small pretension lands in the toe region
    g2 = apply_edits(_bundles(), [LigamentEdit(bundle="aACL", graft_pretension_N=5.0)])[0]
    assert g2.force(np.linalg.norm(g2.p_a_m - g2.p_b_m)) == pytest.approx(5.0, rel=1e-9)
    assert g2.linear_stiffness_N_per_strain == pytest.approx(1e5 * 0.03)


def test_unknown_bundle_message_names_it_and_the_index():
    edits = [LigamentEdit(bundle="aACL"), LigamentEdit(bundle="pACL"), LigamentEdit(bundle="ACLx")]
    with pytest.raises(KneeDrakeError) as err:
        apply_edits(_bundles(), edits)
    msg = str(err.value)
    assert "ligaments.edits[2].bundle" in msg and "'ACLx'" in msg and "aACL, pACL" in msg


@pytest.mark.parametrize("edit, field", [
    (LigamentEdit(bundle="aACL", stiffness_scale=0.0), "stiffness_scale"),
    (LigamentEdit(bundle="aACL", slack_length_scale=-1.0), "slack_length_scale"),
    (LigamentEdit(bundle="aACL", femur_offset_mm=[1.0, 2.0]), "femur_offset_mm"),
    (LigamentEdit(bundle="aACL", graft_stiffness_N_per_strain=-3.0), "graft_stiffness_N_per_strain"),
    (LigamentEdit(bundle="aACL", graft_pretension_N=-3.0), "graft_pretension_N"),
])
def test_bad_edit_values(edit, field):
    with pytest.raises(KneeDrakeError, match=rf"ligaments\.edits\[0\]\.{field}"):
        apply_edits(_bundles(), [edit])


def test_editing_removed_bundle():
    with pytest.raises(KneeDrakeError, match="already removed"):
        apply_edits(_bundles(), [LigamentEdit(bundle="aACL", stiffness_scale=2.0)], condition="no_acl")
    with pytest.raises(KneeDrakeError, match=r"edits\[1\].*already removed"):
        apply_edits(_bundles(), [LigamentEdit(bundle="aMCL", remove=True),
                                 LigamentEdit(bundle="aMCL", stiffness_scale=2.0)])


def test_edit_loads_from_yaml():
    from pydrake.common.yaml import yaml_load_typed

    @dataclasses.dataclass
    class Holder:
        edits: list[LigamentEdit] = dataclasses.field(default_factory=list)

    h = yaml_load_typed(schema=Holder, data="""
edits:
  - {bundle: aACL, graft_stiffness_N_per_strain: 5000, graft_pretension_N: 60}
  - {bundle: aMCL, remove: true}
  - {bundle: pACL, femur_offset_mm: [1, 2, 3]}
""")
    assert h.edits[0].graft_pretension_N == 60.0 and h.edits[2].graft_pretension_N is None
    out = apply_edits(_bundles(), h.edits)
    assert len(out) == 4


# --------------------------------------------------------------------------- system

def _inertia(m=1.0):
    return SpatialInertia(m, np.zeros(3), UnitInertia.SolidSphere(0.02))


def test_hanging_body_reaches_mg():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    femur = plant.AddRigidBody("femur", _inertia())
    plant.WeldFrames(plant.world_frame(), femur.body_frame())
    tibia = plant.AddRigidBody("tibia", _inertia(1.0))
    joint = plant.AddJoint(PrismaticJoint("slide", plant.world_frame(), tibia.body_frame(),
                                          [0, 0, 1], damping=20.0))
    plant.Finalize()
    bundle = Bundle("lig", "femur", [0.0, 0.0, 0.0], "tibia", [0.0, 0.0, 0.0],
                    L0, K1, K2, damping_N_s_per_m=5.0)
    lig = builder.AddSystem(LigamentSystem(plant, [bundle]))
    builder.Connect(plant.get_body_poses_output_port(), lig.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    lig.GetInputPort("body_spatial_velocities"))
    builder.Connect(lig.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    root = sim.get_mutable_context()
    joint.set_translation(plant.GetMyMutableContextFromRoot(root), -L0)
    sim.AdvanceTo(3.0)
    ctx = lig.GetMyContextFromRoot(root)
    g = 9.81
    force = lig.GetOutputPort("force").Eval(ctx)[0]
    assert force == pytest.approx(1.0 * g, rel=5e-3)
    assert lig.GetOutputPort("strain").Eval(ctx)[0] > 0
    forces = lig.GetOutputPort("spatial_forces").Eval(ctx)
    by_body = {int(f.body_index): f.F_Bq_W.translational() for f in forces}
    f_tibia = by_body[int(tibia.index())]
    f_femur = by_body[int(femur.index())]
    assert np.allclose(f_tibia + f_femur, 0.0)
    assert f_tibia[2] == pytest.approx(force)  # pulls the tibia up


def _free_pair(bundles, wraps=None):
    plant = MultibodyPlant(1e-3)
    femur = plant.AddRigidBody("femur", _inertia())
    plant.WeldFrames(plant.world_frame(), femur.body_frame(),
                     RigidTransform(RotationMatrix(RollPitchYaw(0.2, 0.1, -0.3)), [0.1, 0.0, 0.5]))
    tibia = plant.AddRigidBody("tibia", _inertia())
    plant.Finalize()
    lig = LigamentSystem(plant, bundles, wraps=wraps)
    return plant, femur, tibia, lig


def test_system_matches_law_at_known_pose():
    bundles = [
        Bundle("a", "femur", [0.01, 0.0, 0.0], "tibia", [0.0, -0.02, 0.005], 0.030, K1, K2,
               damping_N_s_per_m=50.0),
        Bundle("b", "femur", [-0.01, 0.005, 0.02], "tibia", [0.0, -0.01, 0.02], 0.040, K1, K2),
        Bundle("slack", "femur", [0.0, 0.0, 0.0], "tibia", [0.0, 0.0, 0.0], 0.5, K1, K2),
    ]
    plant, femur, tibia, lig = _free_pair(bundles)
    assert lig.bundle_names == ["a", "b", "slack"] and lig.index("b") == 1
    with pytest.raises(KneeDrakeError):
        lig.index("zzz")
    pc = plant.CreateDefaultContext()
    X_WF = plant.EvalBodyPoseInWorld(pc, femur)
    X_FT = RigidTransform(RotationMatrix(RollPitchYaw(0.3, -0.1, 0.4)), [0.005, -0.02, 0.01])
    plant.SetFreeBodyPose(pc, tibia, X_WF @ X_FT)
    V = SpatialVelocity([0.5, -1.0, 0.2], [0.1, -0.4, 0.3])
    plant.SetFreeBodySpatialVelocity(pc, tibia, V)

    ctx = lig.CreateDefaultContext()
    lig.GetInputPort("body_poses").FixValue(ctx, plant.get_body_poses_output_port().Eval(pc))
    lig.GetInputPort("body_spatial_velocities").FixValue(
        ctx, plant.get_body_spatial_velocities_output_port().Eval(pc))

    lengths = lig.GetOutputPort("length").Eval(ctx)
    rates = lig.GetOutputPort("lengthening_rate").Eval(ctx)
    forces = lig.GetOutputPort("force").Eval(ctx)
    strains = lig.GetOutputPort("strain").Eval(ctx)
    X_WT = X_WF @ X_FT
    total_f = np.zeros(3)
    total_tau_W = np.zeros(3)  # torque on tibia about its origin
    for i, b in enumerate(bundles):
        pa = X_WF @ b.p_a_m
        pb = X_WT @ b.p_b_m
        L = np.linalg.norm(pa - pb)
        u = (pa - pb) / L
        r = X_WT.rotation() @ b.p_b_m
        vb = V.translational() + np.cross(V.rotational(), r)
        rate = -u @ vb  # femur fixed
        eps = (L - b.slack_length_m) / b.slack_length_m
        F = blankevoort_force(L, b.slack_length_m, b.k1, b.k2) + damping_force(eps, rate, b.damping_N_s_per_m)
        assert lengths[i] == pytest.approx(L, rel=1e-12)
        assert rates[i] == pytest.approx(rate, rel=1e-9, abs=1e-12)
        assert strains[i] == pytest.approx(eps, rel=1e-12)
        assert forces[i] == pytest.approx(F, rel=1e-12)
        total_f += F * u
        total_tau_W += np.cross(r, F * u)
    assert forces[0] > 0 and forces[1] > 0 and forces[2] == 0.0
    sp = {int(f.body_index): f for f in lig.GetOutputPort("spatial_forces").Eval(ctx)}
    ft = sp[int(tibia.index())]
    ff = sp[int(femur.index())]
    p_Bq_W = X_WT.rotation() @ ft.p_BoBq_B
    tau_about_origin = ft.F_Bq_W.rotational() + np.cross(p_Bq_W, ft.F_Bq_W.translational())
    assert np.allclose(ft.F_Bq_W.translational(), total_f)
    assert np.allclose(tau_about_origin, total_tau_W)
    # femur gets the opposite resultant force
    assert np.allclose(ff.F_Bq_W.translational(), -total_f)


def test_femur_fixed_wrap_force_is_minus_the_energy_gradient():
    """A bundle wrapped over a cylinder fixed to the femur (body_a): the spatial force on the tibia
    is -dV/dx of the elastic energy V(wrapped length) for translations and rotations of the tibia
    about its origin (central differences), and the femur gets the equal and opposite wrench."""
    from knee_drake.model.wrap_cylinder import Cylinder

    cyl = Cylinder.from_opensim("c", "femur", (0.0, -0.005, 0.0), (0.1, -0.2, 0.3), 0.012, 0.5)
    p_a, p_b = cyl.centre_m + cyl.R @ [-0.02, 0.01, -0.004], np.array([0.0, -0.01, 0.0])
    X_FT0 = RigidTransform(RotationMatrix(RollPitchYaw(0.1, 0.2, -0.1)), cyl.centre_m + cyl.R @ [0.025, 0.012, 0.02])
    slack = cyl.wrap(X_FT0 @ p_b, p_a)[0] / 1.04  # 4 % strain: the toe region (cubic energy)
    bundle = Bundle("w", "femur", p_a, "tibia", p_b, slack, k1_from_k2(K2, slack, EPS1), K2)
    plant, femur, tibia, lig = _free_pair([bundle], wraps={"w": cyl})
    pc = plant.CreateDefaultContext()
    X_WF = plant.EvalBodyPoseInWorld(pc, femur)
    ctx = lig.CreateDefaultContext()
    lig.GetInputPort("body_spatial_velocities").FixValue(
        ctx, plant.get_body_spatial_velocities_output_port().Eval(pc))

    def evaluate(X_WT):
        plant.SetFreeBodyPose(pc, tibia, X_WT)
        lig.GetInputPort("body_poses").FixValue(ctx, plant.get_body_poses_output_port().Eval(pc))
        length = lig.GetOutputPort("length").Eval(ctx)[0]
        forces = {int(f.body_index): f.F_Bq_W for f in lig.GetOutputPort("spatial_forces").Eval(ctx)}
        return float(blankevoort_energy(length, bundle.slack_length_m, bundle.k1, bundle.k2)), forces, length

    X_WT = X_WF @ X_FT0
    _, forces, length = evaluate(X_WT)
    p_free = X_FT0 @ bundle.p_b_m
    assert length > np.linalg.norm(p_free - bundle.p_a_m) + 1e-3  # really wraps
    assert length == pytest.approx(cyl.wrap(p_free, bundle.p_a_m)[0], rel=1e-12)
    F_T, F_F = forces[int(tibia.index())], forces[int(femur.index())]
    assert np.linalg.norm(F_T.translational()) > 10.0  # taut
    h = 1e-7
    for k, axis in enumerate(np.eye(3)):
        shift = lambda s: RigidTransform(X_WT.translation() + s * axis) @ RigidTransform(X_WT.rotation())  # noqa: E731
        turn = lambda s: RigidTransform(RotationMatrix(RollPitchYaw(*(s * axis))) @ X_WT.rotation(),  # noqa: E731
                                        X_WT.translation())
        dV_dx = (evaluate(shift(h))[0] - evaluate(shift(-h))[0]) / (2 * h)
        dV_dth = (evaluate(turn(h))[0] - evaluate(turn(-h))[0]) / (2 * h)
        assert F_T.translational()[k] == pytest.approx(-dV_dx, rel=1e-5, abs=1e-6)
        assert F_T.rotational()[k] == pytest.approx(-dV_dth, rel=1e-5, abs=1e-8)
    # equal and opposite, and collinear: zero net moment about the femur origin
    assert np.allclose(F_F.translational(), -F_T.translational(), atol=1e-12)
    tau_T_about_F = F_T.rotational() + np.cross(X_WT.translation() - X_WF.translation(), F_T.translational())
    assert np.allclose(F_F.rotational() + tau_T_about_F, 0.0, atol=1e-12)


def test_system_rejects_wrap_on_another_body():
    from knee_drake.model.wrap_cylinder import Cylinder

    cyl = Cylinder.from_opensim("c", "patella", (0, 0, 0), (0, 0, 0), 0.01, 0.5)
    with pytest.raises(KneeDrakeError, match="wrap surface c is on 'patella'"):
        _free_pair([Bundle("w", "femur", [0, 0.02, 0], "tibia", [0, -0.02, 0], L0, K1, K2)], wraps={"w": cyl})


def test_system_rejects_unknown_body():
    plant = MultibodyPlant(1e-3)
    plant.AddRigidBody("femur", _inertia())
    plant.Finalize()
    with pytest.raises(KneeDrakeError, match="tibia"):
        LigamentSystem(plant, [Bundle("a", "femur", [0, 0, 0], "tibia", [0, 0, 0], L0, K1, K2)])


def test_two_free_bodies_conserve_momentum():
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=1e-3)
    plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
    a = plant.AddRigidBody("femur", _inertia(2.0))
    b = plant.AddRigidBody("tibia", _inertia(1.0))
    plant.Finalize()
    bundle = Bundle("lig", "femur", [0.0, 0.01, 0.0], "tibia", [0.005, 0.0, 0.0], L0, K1, K2)
    lig = builder.AddSystem(LigamentSystem(plant, [bundle]))
    builder.Connect(plant.get_body_poses_output_port(), lig.GetInputPort("body_poses"))
    builder.Connect(plant.get_body_spatial_velocities_output_port(),
                    lig.GetInputPort("body_spatial_velocities"))
    builder.Connect(lig.GetOutputPort("spatial_forces"), plant.get_applied_spatial_force_input_port())
    diagram = builder.Build()
    sim = Simulator(diagram)
    pc = plant.GetMyMutableContextFromRoot(sim.get_mutable_context())
    plant.SetFreeBodyPose(pc, b, RigidTransform([0.0, -0.035, 0.002]))  # stretched ~15 %
    sim.AdvanceTo(0.2)
    lc = lig.GetMyContextFromRoot(sim.get_context())
    assert lig.GetOutputPort("length").Eval(lc)[0] < 0.05  # they pulled together, no blow-up
    momentum = plant.CalcSpatialMomentumInWorldAboutPoint(pc, np.zeros(3)).translational()
    assert np.allclose(momentum, 0.0, atol=1e-9)
    v_b = plant.EvalBodySpatialVelocityInWorld(pc, b).translational()
    assert np.linalg.norm(v_b) > 0.01  # something actually moved


def test_system_with_no_bundles():
    plant = MultibodyPlant(1e-3)
    plant.AddRigidBody("femur", _inertia())
    plant.Finalize()
    lig = LigamentSystem(plant, [])
    pc = plant.CreateDefaultContext()
    ctx = lig.CreateDefaultContext()
    lig.GetInputPort("body_poses").FixValue(ctx, plant.get_body_poses_output_port().Eval(pc))
    lig.GetInputPort("body_spatial_velocities").FixValue(
        ctx, plant.get_body_spatial_velocities_output_port().Eval(pc))
    assert lig.GetOutputPort("force").Eval(ctx).shape == (0,)
    assert lig.GetOutputPort("spatial_forces").Eval(ctx) == []


def test_bundle_equality_and_hash():
    a, b = _bundles()[:2]
    assert a == _bundles()[0] and a != b
    assert len({a, b, _bundles()[0]}) == 2
    assert b in [a, b]
