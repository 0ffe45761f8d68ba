"""The elastic-foundation contact law (knee_drake.laws.elastic_foundation) and its ray-cast geometry
(knee_drake.model.ef_contact): analytic cases, then OpenSim-JAM's own contact forces at its own states
(the committed table tests/data/jam_ef_states.csv; the full series from the mirror when present)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from knee_drake.errors import KneeDrakeError
from knee_drake.laws import elastic_foundation as ef
from knee_drake.model import ef_contact as ec
from knee_drake.model.knee_r_coordinates import joint_pose

REPO = Path(__file__).resolve().parents[1]
MESHES = REPO / "sdf" / "lenhart2015" / "meshes"
TABLE = REPO / "tests" / "data" / "jam_ef_states.csv"
K_LENHART = 0.55 * 1e7 / (1.45 * 0.1 * 6e-3)  # Pa/m: (1-nu)E/((1+nu)(1-2nu)(h1+h2)), the .osim's values


def grid(n: int, half: float, z: float = 0.0, up: bool = True) -> ec.TriMesh:
    """A flat square [-half, half]^2 at height z, n x n cells, normals +z (up) or -z."""
    x = np.linspace(-half, half, n + 1)
    X, Y = np.meshgrid(x, x, indexing="ij")
    V = np.stack([X.ravel(), Y.ravel(), np.full(X.size, z)], axis=1)
    idx = np.arange((n + 1) ** 2).reshape(n + 1, n + 1)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    F = np.concatenate([np.stack([a, b, c], 1), np.stack([a, c, d], 1)])
    return ec.TriMesh(V, F if up else F[:, ::-1])


def sphere(R: float, centre, n_lat: int = 120, n_lon: int = 240) -> ec.TriMesh:
    """A closed UV sphere, outward normals."""
    th = np.linspace(0.0, np.pi, n_lat + 1)[1:-1]
    ph = np.linspace(0.0, 2 * np.pi, n_lon, endpoint=False)
    T, P = np.meshgrid(th, ph, indexing="ij")
    V = np.stack([np.sin(T) * np.cos(P), np.sin(T) * np.sin(P), np.cos(T)], -1).reshape(-1, 3)
    V = np.vstack([[0, 0, 1], V, [0, 0, -1]]) * R + np.asarray(centre, float)
    ring = lambda i: 1 + i * n_lon + np.arange(n_lon)  # noqa: E731
    F = [np.stack([np.zeros(n_lon, int), ring(0), np.roll(ring(0), -1)], 1)]
    for i in range(n_lat - 2):
        a, b = ring(i), ring(i + 1)
        F += [np.stack([a, b, np.roll(b, -1)], 1), np.stack([a, np.roll(b, -1), np.roll(a, -1)], 1)]
    last = len(V) - 1
    a = ring(n_lat - 2)
    F.append(np.stack([np.full(n_lon, last), np.roll(a, -1), a], 1))
    return ec.TriMesh(V, np.concatenate(F))


def test_law_constants():
    assert ef.lumped_stiffness(3e-3, 3e-3, 1e7, 0.45, 1e7, 0.45) == pytest.approx(K_LENHART, rel=1e-12)
    assert ef.lumped_stiffness(3e-3, 3e-3, 1e7, 0.45, 1e7, 0.45) == pytest.approx(6.3218e9, rel=1e-4)
    d = np.array([-1e-4, 0.0, 5e-4, 1e-3])
    assert np.allclose(ef.lumped_pressure(d, 3e-3, 3e-3, 1e7, 0.45, 1e7, 0.45), K_LENHART * np.maximum(d, 0))
    # equal layers: the springs in series equal the lumped layer
    assert np.allclose(ef.series_pressure(d, 3e-3, 3e-3, 1e7, 0.45, 1e7, 0.45), K_LENHART * np.maximum(d, 0))
    # a stiffer second layer takes less of the depth: series pressure above the softer one alone at 2h
    c1, c2 = ef.layer_constant(1e7, 0.45), ef.layer_constant(4e7, 0.45)
    assert ef.series_pressure(1e-3, 3e-3, 3e-3, 1e7, 0.45, 4e7, 0.45) == pytest.approx(1e-3 / (3e-3 / c1 + 3e-3 / c2))
    # nonlinear: -c ln(1 - d/h), tends to the linear law for small d
    c = ef.layer_constant(1e7, 0.45)
    assert ef.pressure(1e-3, 6e-3, 1e7, 0.45, "nonlinear") == pytest.approx(-c * np.log(1 - 1 / 6))
    assert ef.pressure(1e-7, 6e-3, 1e7, 0.45, "nonlinear") == pytest.approx(c * 1e-7 / 6e-3, rel=1e-4)


@pytest.mark.parametrize("kw", [dict(elastic_modulus=0.0, poissons_ratio=0.45), dict(elastic_modulus=1e7, poissons_ratio=0.5)])
def test_law_refuses_bad_material(kw):
    with pytest.raises(KneeDrakeError, match="elastic_modulus|poissons_ratio"):
        ef.pressure(1e-3, 3e-3, kw["elastic_modulus"], kw["poissons_ratio"])


def test_law_refuses_unknown_formulation():
    with pytest.raises(KneeDrakeError, match="formulation"):
        ef.pressure(1e-3, 3e-3, 1e7, 0.45, "cubic")


def test_flat_plate_on_uniform_layer():
    """A rigid flat plate 0.5 mm into the caster's layer: every face p = K d, F = K d A along -n."""
    cast = grid(20, 0.01)
    d = 5e-4
    plate = grid(10, 0.02, z=-d, up=False)  # faces look back at the caster
    r = ec.evaluate(cast, plate, np.eye(3), np.zeros(3))
    assert np.allclose(r["depth_m"], d, atol=1e-12)
    assert np.allclose(r["pressure_Pa"], K_LENHART * d)
    assert np.allclose(r["total"]["force_C"], [0.0, 0.0, -K_LENHART * d * 0.02 ** 2], rtol=1e-9)
    assert r["total"]["area_m2"] == pytest.approx(4e-4)
    # the plate's back side (normals along the caster's) is not a contact; nor is a gap (min_proximity 0)
    assert ec.evaluate(cast, grid(10, 0.02, z=-d, up=True), np.eye(3), np.zeros(3))["total"]["faces"] == 0
    assert ec.evaluate(cast, grid(10, 0.02, z=+d, up=False), np.eye(3), np.zeros(3))["total"]["faces"] == 0
    # the pose maps the caster: the plate fixed, the caster moved 0.2 mm towards it (+n) -> d = 0.7 mm
    r2 = ec.evaluate(cast, plate, np.eye(3), [0.0, 0.0, 2e-4])
    assert np.allclose(r2["pressure_Pa"], K_LENHART * 7e-4)
    # max_proximity clips: a 0.5 mm overlap beyond a 0.4 mm search is not found
    s = ec.EFSettings(max_proximity=4e-4)
    assert ec.evaluate(cast, plate, np.eye(3), np.zeros(3), s)["total"]["faces"] == 0


@pytest.mark.parametrize("delta", [2e-4, 6e-4, 1.2e-3])
def test_sphere_on_layer_force_vs_depth(delta):
    """A rigid sphere (R 20 mm) pressed delta into a flat layer: F = K pi [(delta-R) a^2 +
    2/3 (R^3 - (R-delta)^3)], a^2 = 2 R delta - delta^2 (the linear foundation integrated over the
    overlap); ~ K pi R delta^2 for small delta."""
    R = 0.02
    cast = grid(110, 0.008)
    ball = sphere(R, [0.0, 0.0, R - delta])
    # a 3 mm search (the overlap is <= 1.2 mm): the candidate search scales with max_proximity
    r = ec.evaluate(cast, ball, np.eye(3), np.zeros(3), ec.EFSettings(max_proximity=3e-3))
    a2 = 2 * R * delta - delta ** 2
    F = K_LENHART * np.pi * ((delta - R) * a2 + 2.0 / 3.0 * (R ** 3 - (R - delta) ** 3))
    assert -r["total"]["force_C"][2] == pytest.approx(F, rel=0.02)
    assert abs(r["total"]["force_C"][0]) < 1e-3 * F and abs(r["total"]["force_C"][1]) < 1e-3 * F
    assert r["total"]["max_pressure_Pa"] == pytest.approx(K_LENHART * delta, rel=0.02)
    assert r["total"]["area_m2"] == pytest.approx(np.pi * a2, rel=0.05)


def test_variable_thickness_of_a_flat_layer():
    """Cartilage 2 mm above a flat bone: every face 2 mm; clipped to [1, 10] mm; fallback where none."""
    cart = grid(8, 0.005)
    bone = grid(4, 0.004, z=-2e-3, up=True)
    h = ec.layer_thickness(cart, bone, 1e-3, 1e-2, 3e-3)
    inside = np.all(np.abs(cart.centroids[:, :2]) < 0.004, axis=1)
    assert np.allclose(h[inside], 2e-3) and np.allclose(h[~inside], 3e-3)
    assert np.allclose(ec.layer_thickness(cart, grid(4, 0.004, z=-5e-4), 1e-3, 1e-2, 3e-3)[inside], 1e-3)


def test_mesh_readers_agree():
    """The committed tibial cartilage .obj is the .osim's STL (converted, 1 um rounding): same faces."""
    m = ec.read_mesh(MESHES / "tibia_cartilage.obj")
    assert len(m.faces) == 8602
    assert (m.normals @ np.array([0.0, 1.0, 0.0])).mean() > 0.8  # normals out of the cartilage (superior)
    with pytest.raises(KneeDrakeError, match="not found"):
        ec.read_mesh(MESHES / "no_such_mesh.stl")


def _table():
    with open(TABLE) as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    return rows


@pytest.mark.parametrize("row", _table(), ids=lambda r: f"{r['run']}-{r['t_s']}-{r['contact']}")
def test_jam_states_committed(row):
    """At JAM's states (committed table) our EF on the committed meshes gives JAM's reported contact:
    the same force (direction and size), area and peak proximity in the healthy runs, and exactly half
    the force at the same area and proximity in JAM's ACL-deficient run (docs/jam_audit.md item 8)."""
    fem = _mesh("femur")
    cast = _mesh("tibia" if row["contact"] == "tf" else "patella")
    q = {k.rsplit("_", 1)[0]: float(v) for k, v in row.items() if k.startswith(("knee_", "pf_"))}
    R, p = joint_pose("knee_r" if row["contact"] == "tf" else "pf_r", q)
    r = ec.evaluate(cast, fem, R, p)["total"]
    F_jam = np.array([float(row[f"jam_force_{a}_N"]) for a in "xyz"])
    scale = 0.5 if row["run"] == "drawer_acld" else 1.0
    assert r["force_C"] * scale == pytest.approx(F_jam, rel=0.01, abs=0.5)
    assert 1e6 * r["area_m2"] == pytest.approx(float(row["jam_area_mm2"]), rel=0.01)
    assert 1e3 * r["max_depth_m"] == pytest.approx(float(row["jam_max_proximity_mm"]), abs=0.005)


_MESHES = {}


def _mesh(name):
    if name not in _MESHES:
        path = {"femur": MESHES / "lenhart2015-R-femur-cartilage.stl", "tibia": MESHES / "tibia_cartilage.obj",
                "patella": MESHES / "patella_cartilage.obj"}[name]
        _MESHES[name] = ec.read_mesh(path)
    return _MESHES[name]


def _mirror_or_skip():
    from knee_drake.data import jam_release as jr

    if jr.mirror() is None:
        pytest.skip("needs the mirror of github clnsmith/opensim-jam at fb77705 ($KNEE_DRAKE_JAM_MIRROR): "
                    "JAM's full results are not committed (the committed table is checked above)")
    return jr


@pytest.mark.parametrize("run", ["passive_flexion", "drawer_intact", "drawer_acld"])
def test_jam_series_from_mirror(run):
    """Every 0.5 s of JAM's run: EF / JAM = 1.000 (healthy) or 2.000 (ACL-deficient) for TF and PF."""
    jr = _mirror_or_skip()
    from knee_drake.experiments import jam_audit as ja

    sp, fp = {"passive_flexion": (jr.PASSIVE_FLEXION_STATES, jr.PASSIVE_FLEXION_FORCES),
              "drawer_intact": (jr.ANTERIOR_LAXITY_STATES, jr.ANTERIOR_LAXITY_FORCES),
              "drawer_acld": (jr.ANTERIOR_LAXITY_ACLD_STATES, jr.ANTERIOR_LAXITY_ACLD_FORCES)}[run]
    st, fo = jr.read_sto(sp), jr.read_sto(fp)
    expected = 2.0 if run == "drawer_acld" else 1.0
    for t in np.arange(0.0, st.time[-1] + 1e-9, 0.5):
        q = ja.jam_coordinates_at(st, t)
        for label, cast, joint in (("tf", "tibia", "knee_r"), ("pf", "patella", "pf_r")):
            R, p = joint_pose(joint, q)
            F = ec.evaluate(_mesh(cast), _mesh("femur"), R, p)["total"]["force_C"]
            Fj = np.array([float(np.interp(t, fo.time, fo[f"{label}_contact.casting.total.contact_force_{a}"])) for a in "xyz"])
            assert F == pytest.approx(expected * Fj, rel=0.01, abs=0.5), (run, t, label)


# --- our hydroelastic contact (the cartilage knee's SDF) against the law past the old layer's depth ----------


def _hydro_forces(sdf: Path, R, p) -> dict:
    """{"medial", "lateral"}: |force| (N) of Drake's hydroelastic pressure integral on the tibia of
    ``sdf`` (femur welded at the origin, the tibia at (R, p) in femur_distal_r), geometry only."""
    from pydrake.geometry import HydroelasticContactRepresentation
    from pydrake.math import RigidTransform, RotationMatrix
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlant(MultibodyPlantConfig(time_step=1e-3, contact_model="hydroelastic_with_fallback"), builder)
    Parser(plant).AddModels(str(sdf))
    femur, tibia = plant.GetBodyByName("femur"), plant.GetBodyByName("tibia")
    plant.WeldFrames(plant.world_frame(), femur.body_frame(), RigidTransform())
    plant.Finalize()
    ctx = builder.Build().CreateDefaultContext()
    plant.SetFreeBodyPose(plant.GetMyMutableContextFromRoot(ctx), tibia, RigidTransform(RotationMatrix(R), p))
    qo = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(ctx))
    insp = sg.model_inspector()
    out = {"medial": np.zeros(3), "lateral": np.zeros(3)}
    for s in qo.ComputeContactSurfaces(HydroelasticContactRepresentation.kPolygon):
        m, e = s.poly_mesh_W(), s.poly_e_MN()
        F = sum(e.EvaluateCartesian(f, m.element_centroid(f)) * m.area(f) * m.face_normal(f) for f in range(m.num_faces()))
        names = insp.GetName(s.id_M()) + insp.GetName(s.id_N())
        out["medial" if "medial" in names else "lateral"] += F
    return {k: float(np.linalg.norm(v)) for k, v in out.items()}


def test_hydroelastic_follows_the_law_past_the_old_layer_depth(tmp_path):
    """The cartilage knee's TF contact at a JAM state (the healthy drawer at 3.0 s, 25°, committed
    table) with the tibia pushed 1.2 mm further up (overlap 1.59 mm medial / 1.90 mm lateral, no load
    within 3 mm of the cartilage's rim): the hydroelastic force per compartment is the file's law on
    the same surfaces within 3 % (measured 1.011 / 0.994). The 3 mm tibial layer (distance field
    peaking at its mid-depth, 1.51 mm) saturates there (docs/contact_law.md, "The layer's depth")."""
    row = next(r for r in _table() if r["run"] == "drawer_intact" and float(r["t_s"]) == 3.0 and r["contact"] == "tf")
    q = {k.rsplit("_", 1)[0]: float(v) for k, v in row.items() if k.startswith("knee_")}
    q["knee_ty_r"] += 1.2e-3
    R, p = joint_pose("knee_r", q)
    tib, fem = ec.read_mesh(MESHES / "tibia_cartilage.obj"), ec.read_mesh(MESHES / "femur_cartilage_coarse.obj")
    law = ec.evaluate(tib, fem, R, p, groups=ec.medial_lateral(tib))
    assert law["medial"]["max_depth_m"] > 1.55e-3 and law["lateral"]["max_depth_m"] > 1.85e-3
    sdf = MESHES.parent / "knee_cartilage.sdf"
    hyd = _hydro_forces(sdf, R, p)
    for side in ("medial", "lateral"):
        assert hyd[side] == pytest.approx(np.linalg.norm(law[side]["force_C"]), rel=0.03), side
    # the same knee with the mesh knee's 3 mm tibial layer (E_h = K * 1.51 mm): saturated
    text = sdf.read_text().replace('<uri>meshes/', f'<uri>{MESHES}/')
    mesh_sdf = (MESHES.parent / "knee_mesh.sdf").read_text()
    old = text[:text.index('<link name="tibia">')] + mesh_sdf[mesh_sdf.index('<link name="tibia">'):].replace(
        '<uri>meshes/', f'<uri>{MESHES}/')
    (tmp_path / "k.sdf").write_text(old)
    sat = _hydro_forces(tmp_path / "k.sdf", R, p)
    print("law", {k: np.linalg.norm(law[k]["force_C"]) for k in hyd}, "hydro", hyd, "3 mm layer", sat)
    assert sat["lateral"] < 0.9 * np.linalg.norm(law["lateral"]["force_C"])
