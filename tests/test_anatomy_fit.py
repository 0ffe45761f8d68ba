"""Tests of the anatomy fits and of the committed ``sdf/lenhart2015/`` data set.

Everything here reads only committed files, except ``test_derivation_reproduces_committed_files``,
which re-runs ``tools/derive_lenhart2015.py`` and is SKIPPED when the Lenhart source data
(``/work/shared/data/lenhart2015`` or ``$KNEE_DRAKE_SHARED/data/lenhart2015``) is absent.
"""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from knee_drake.data.anatomy_fit import (
    cartilage_offset,
    fit_plane,
    fit_sphere,
    plane_box,
    sagittal_normal_angle_deg,
    select_faces,
)

REPO = Path(__file__).resolve().parents[1]
DATA = REPO / "sdf" / "lenhart2015"
BUNDLE_NAMES = ["aACL", "pACL", "aPCL", "pPCL", "aMCL", "dMCL", "oMCL", "LCL", "pCAPm", "pCAPl", "OPL", "APL"]
COLUMNS = [
    "name", "femur_x_mm", "femur_y_mm", "femur_z_mm", "tibia_x_mm", "tibia_y_mm", "tibia_z_mm",
    "slack_length_mm", "k_N_per_strain", "k1_N_per_mm2", "k2_N_per_mm", "eps1", "reference_strain",
    "fibres", "source", "derivation",
]
# The condyle centres this data set is built on. MISSION.md section 9 quotes a prototype's
# (5.3, 5.8, -23.7) / (3.9, 6.6, 26.1) mm; the literal section-9 region on the same mesh gives
# the values below instead (the prototype's selection could not be reproduced; README.md).
EXPECTED_CENTRES_MM = {"medial": (4.14, 3.64, -22.35), "lateral": (3.05, 4.57, 25.00)}
EXPECTED_NORMALS = {"medial": (-0.135, 0.966, -0.221), "lateral": (-0.100, 0.973, 0.206)}  # MISSION.md s. 9


def rows(name: str) -> list[dict]:
    with open(DATA / name, newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def contact() -> dict:
    return yaml.safe_load((DATA / "contact.yaml").read_text())


@pytest.fixture(scope="module")
def bundles() -> dict[str, dict]:
    return {r["name"]: r for r in rows("ligaments.csv")}


# ---------------------------------------------------------------- pure fit functions
def _sphere_cap(centre, radius, n, rng, noise=0.0):
    # Points on a cap (polar angle < 70 deg about -y), like a condyle.
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1)[:, None]
    u = u[u[:, 1] < -np.cos(np.radians(70))]
    return np.asarray(centre) + radius * u + noise * rng.normal(size=u.shape)


def test_fit_sphere_recovers_exact_sphere():
    rng = np.random.default_rng(1)
    pts = _sphere_cap((5.0, 6.0, -23.0), 26.0, 3000, rng)
    c, r, rms = fit_sphere(pts)
    np.testing.assert_allclose(c, (5.0, 6.0, -23.0), atol=1e-8)
    assert abs(r - 26.0) < 1e-8 and rms < 1e-8


def test_fit_sphere_with_noise():
    rng = np.random.default_rng(2)
    pts = _sphere_cap((-1.0, 2.0, 3.0), 20.0, 5000, rng, noise=0.2)
    c, r, rms = fit_sphere(pts)
    np.testing.assert_allclose(c, (-1.0, 2.0, 3.0), atol=0.1)
    assert abs(r - 20.0) < 0.1 and abs(rms - 0.2) < 0.02


def test_fit_sphere_rejects_bad_input():
    with pytest.raises(ValueError):
        fit_sphere(np.zeros((3, 3)))


def test_fit_plane_recovers_plane_and_orients_up():
    rng = np.random.default_rng(3)
    n_true = np.array([-0.135, 0.966, -0.221])
    n_true /= np.linalg.norm(n_true)
    a = np.cross(n_true, [1.0, 0, 0])
    a /= np.linalg.norm(a)
    b = np.cross(n_true, a)
    p0 = np.array([1.8, -23.0, -17.1])
    st = rng.uniform(-15, 15, size=(2000, 2))
    pts = p0 + st[:, :1] * a + st[:, 1:] * b
    p, n, rms = fit_plane(pts)
    np.testing.assert_allclose(n, n_true, atol=1e-10)  # +y component positive
    assert abs((p - p0) @ n_true) < 1e-10 and rms < 1e-10
    _, n_down, _ = fit_plane(pts, up=-n_true)
    np.testing.assert_allclose(n_down, -n_true, atol=1e-10)


def test_plane_box_covers_points():
    rng = np.random.default_rng(4)
    pts = np.column_stack([rng.uniform(-10, 30, 500), np.zeros(500), rng.uniform(5, 25, 500)])
    axes, centre, half = plane_box(pts, pts.mean(axis=0), np.array([0.0, 1.0, 0.0]), margin=2.0)
    np.testing.assert_allclose(axes[1], (0, 1, 0))
    np.testing.assert_allclose(np.cross(axes[0], axes[1]), axes[2], atol=1e-12)
    d = pts - centre
    assert np.all(np.abs(d @ axes[0]) <= half[0] - 2.0 + 1e-9)
    assert np.all(np.abs(d @ axes[2]) <= half[1] - 2.0 + 1e-9)


def test_cartilage_offset_and_sagittal_angle():
    assert cartilage_offset(np.array([0, 30.0, 0]), 25.0, np.zeros(3), np.array([0, 2.0, 0])) == pytest.approx(5.0)
    ang = sagittal_normal_angle_deg(np.array([[0, -1.0, 0], [-1.0, 0, 0], [1.0, 0, 0]]))
    np.testing.assert_allclose(ang, [0.0, 90.0, -90.0])


def test_select_faces_criteria():
    # four triangles: distal-facing medial, distal-facing lateral, anterior-facing, notch (|z| small)
    tri = np.array([[0, 0, 0], [1, 0, 0], [0, 0, 1]], dtype=float)  # normal (0,-1,0) for this winding
    assert np.cross(tri[1] - tri[0], tri[2] - tri[0])[1] < 0
    verts, faces = [], []
    for shift in ([0, 0, -20], [0, 0, 20], [0, 0, -3]):
        faces.append(np.arange(3) + len(verts))
        verts += list(tri + shift)
    ant = np.array([[20, 0, -20], [20, 1, -20], [20, 0, -19]], dtype=float)  # normal +x
    faces.append(np.arange(3) + len(verts))
    verts += list(ant)
    mesh = (np.array(verts), np.array(faces))
    reg = {"sagittal_angle_deg": [-15, 105], "min_abs_z_mm": 6, "max_x_mm": 15}
    assert select_faces(mesh, reg).tolist() == [0, 1]
    assert select_faces(mesh, dict(reg, side="medial")).tolist() == [0]
    assert select_faces(mesh, dict(reg, side="lateral")).tolist() == [1]
    with pytest.raises(ValueError):
        select_faces(mesh, {"bogus": 1})


# ---------------------------------------------------------------- committed contact.yaml
@pytest.mark.parametrize("side", ["medial", "lateral"])
def test_spheres_touch_plateaus_at_zero_pose(contact, side):
    c = contact["condyles"][side]
    p = contact["plateaus"][side]
    n = np.array(p["normal"], dtype=float)
    n /= np.linalg.norm(n)
    dist = (np.array(c["centre_mm"]) - np.array(p["point_mm"])) @ n
    assert dist == pytest.approx(c["radius_mm"] + c["cartilage_offset_mm"], abs=0.01)
    # the touching point lies on the box's top face
    touch = np.array(c["centre_mm"]) - dist * n - np.array(p["box_centre_mm"])
    assert abs(touch @ np.array(p["axis1"])) < p["half_extents_mm"][0]
    assert abs(touch @ np.array(p["axis2"])) < p["half_extents_mm"][1]


@pytest.mark.parametrize("side", ["medial", "lateral"])
def test_fitted_centres_and_normals(contact, side):
    c = contact["condyles"][side]
    assert np.linalg.norm(np.array(c["centre_mm"]) - EXPECTED_CENTRES_MM[side]) < 1.0
    assert 20.0 < c["radius_mm"] < 30.0 and 0.0 < c["cartilage_offset_mm"] < 4.0
    n = np.array(contact["plateaus"][side]["normal"])
    np.testing.assert_allclose(n, EXPECTED_NORMALS[side], atol=0.005)
    assert (c["centre_mm"][2] < 0) == (side == "medial")


def test_fit_regions_and_contact_law_are_data(contact):
    regs = contact["fit_regions"]
    assert set(regs) == {"medial_condyle", "lateral_condyle", "medial_plateau", "lateral_plateau"}
    assert regs["medial_condyle"]["sagittal_angle_deg"] == [-15.0, 105.0]
    law = contact["contact_law"]
    assert law["stiffness_N_per_m"] == pytest.approx(1.0e7)
    assert law["relaxation_time_s"] == pytest.approx(100.0 / 10000.0)  # cmax / k, thesis Eq. 3.3-3.6


def test_reference_point_is_pacl_tibial_attachment(contact, bundles):
    b = bundles["pACL"]
    np.testing.assert_allclose(contact["reference_point_mm"],
                               [float(b[f"tibia_{a}_mm"]) for a in "xyz"], atol=1e-3)
    body = yaml.safe_load((DATA / "body.yaml").read_text())
    np.testing.assert_allclose(np.array(body["tibia"]["com_m"]) * 1000, contact["tibia_com_mm"], atol=1e-3)
    np.testing.assert_allclose(body["tibia"]["com_m"], [0.006, -0.173133, 0.0], atol=1e-6)


# ---------------------------------------------------------------- committed ligaments.csv
def test_ligament_columns_and_names(bundles):
    with open(DATA / "ligaments.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header == COLUMNS
    assert list(bundles) == BUNDLE_NAMES
    assert len(rows("ligament_fibres.csv")) == 76


@pytest.mark.parametrize("name", BUNDLE_NAMES)
def test_ligament_law_parameters(bundles, name):
    r = bundles[name]
    L0, k = float(r["slack_length_mm"]), float(r["k_N_per_strain"])
    k1, k2, eps1 = float(r["k1_N_per_mm2"]), float(r["k2_N_per_mm"]), float(r["eps1"])
    assert eps1 == 0.03
    assert k2 == pytest.approx(k / L0, rel=1e-5)
    assert k1 == pytest.approx(k2 / (4 * eps1 * L0), rel=1e-5)
    # Eq. 3.2 continuity at L = (1 + 2 eps1) L0: K1 (L - L0)^2 == K2 (L - (1 + eps1) L0)
    L = (1 + 2 * eps1) * L0
    assert k1 * (L - L0) ** 2 == pytest.approx(k2 * (L - (1 + eps1) * L0), rel=1e-5)
    # L0 = straight length at the 0 deg pose / (1 + reference strain)
    f = np.array([float(r[f"femur_{a}_mm"]) for a in "xyz"])
    t = np.array([float(r[f"tibia_{a}_mm"]) for a in "xyz"])
    assert np.linalg.norm(f - t) / (1 + float(r["reference_strain"])) == pytest.approx(L0, rel=1e-4)
    assert r["source"] and r["derivation"] and r["fibres"]


def test_bundles_from_fibres(bundles):
    fib = {r["name"]: r for r in rows("ligament_fibres.csv")}
    for name, r in bundles.items():
        members = r["fibres"].split(";")
        assert float(r["k_N_per_strain"]) == pytest.approx(sum(float(fib[m]["k_N_per_strain"]) for m in members))
        for a in ("femur_x_mm", "femur_y_mm", "femur_z_mm", "tibia_x_mm", "tibia_y_mm", "tibia_z_mm"):
            assert float(r[a]) == pytest.approx(np.mean([float(fib[m][a]) for m in members]), abs=1e-3)
        assert all(fib[m]["p1_frame"] == "femur_distal_r" and fib[m]["pN_frame"] == "tibia_proximal_r"
                   for m in members)


def test_bundle_anatomy(bundles):
    def pt(name, side):
        return np.array([float(bundles[name][f"{side}_{a}_mm"]) for a in "xyz"])

    for name in BUNDLE_NAMES:  # every bundle runs from the femur down to the tibia
        assert pt(name, "tibia")[1] < pt(name, "femur")[1], name
    # ACL runs from posterior-lateral femur to anterior tibia; PCL from anterior femur to posterior tibia
    for name in ("aACL", "pACL"):
        assert pt(name, "tibia")[0] > pt(name, "femur")[0]
    for name in ("aPCL", "pPCL"):
        assert pt(name, "tibia")[0] < pt(name, "femur")[0]
    for name in ("aMCL", "dMCL", "oMCL", "pCAPm"):  # medial side
        assert pt(name, "femur")[2] < 0 and pt(name, "tibia")[2] < 0
    for name in ("LCL", "pCAPl", "APL"):  # lateral side
        assert pt(name, "femur")[2] > 0 and pt(name, "tibia")[2] > 0
    for name in ("pCAPm", "pCAPl", "OPL"):  # posterior capsule
        assert pt(name, "tibia")[0] < 0
    # MISSION.md s. 9: the cruciates are slack at 0 deg, the aACL by ~3 mm
    for name in ("aACL", "pACL", "aPCL", "pPCL"):
        assert float(bundles[name]["reference_strain"]) < 0
    aacl_slack = float(bundles["aACL"]["slack_length_mm"]) - np.linalg.norm(pt("aACL", "femur") - pt("aACL", "tibia"))
    assert 2.0 < aacl_slack < 5.0


# ---------------------------------------------------------------- SDF and meshes
def test_sdf_parses_and_geometry_matches_yaml(contact):
    pydrake = pytest.importorskip("pydrake.all")
    builder = pydrake.DiagramBuilder()
    plant, sg = pydrake.AddMultibodyPlantSceneGraph(builder, 0.001)
    pydrake.Parser(plant).AddModels(str(DATA / "knee_spherical.sdf"))
    plant.Finalize()
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    pc = plant.GetMyContextFromRoot(ctx)
    tibia = plant.GetBodyByName("tibia")
    for body in ("femur", "tibia"):
        plant.SetFreeBodyPose(pc, plant.GetBodyByName(body), pydrake.RigidTransform())
    assert tibia.default_mass() == pytest.approx(4.0)
    np.testing.assert_allclose(tibia.default_com(), [0.006, -0.173133, 0.0], atol=1e-6)
    q = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(ctx))
    insp = q.inspector()
    d = {(insp.GetName(p.id_A), insp.GetName(p.id_B)): p.distance
         for p in q.ComputeSignedDistancePairwiseClosestPoints(0.05)}
    d.update({(b, a): v for (a, b), v in list(d.items())})
    for side in ("medial", "lateral"):
        assert abs(d[(f"knee::{side}_condyle", f"knee::{side}_plateau")]) < 1e-5  # touching at 0 deg (m)
    # no cross-compartment touching at 0 deg
    assert d[("knee::medial_condyle", "knee::lateral_plateau")] > 0.005
    assert d[("knee::lateral_condyle", "knee::medial_plateau")] > 0.005


def test_meshes_present_and_small():
    objs = sorted((DATA / "meshes").glob("*.obj"))
    assert {p.name for p in objs} >= {"femur_subchondral.obj", "tibia_bone.obj", "tibia_cartilage.obj",
                                      "fibula_bone.obj", "patella_bone.obj", "patella_cartilage.obj"}
    for p in objs:
        assert p.stat().st_size < 1_500_000, p.name
    assert (DATA / "LICENSE").read_text().startswith(" " * 10) or "Apache" in (DATA / "LICENSE").read_text()


# ---------------------------------------------------------------- derivation re-run (needs source data)
def _shared_dir() -> Path | None:
    for cand in (os.environ.get("KNEE_DRAKE_SHARED"), "/work/shared"):
        if cand and (Path(cand) / "data" / "lenhart2015" / "lenhart2015_ligaments.csv").exists():
            return Path(cand)
    return None


@pytest.mark.skipif(_shared_dir() is None,
                    reason="SKIPPED: Lenhart source data (data/lenhart2015) not available in this checkout")
def test_derivation_reproduces_committed_files(tmp_path):
    out = tmp_path / "lenhart2015"
    subprocess.run([sys.executable, str(REPO / "tools" / "derive_lenhart2015.py"), "--shared",
                    str(_shared_dir()), "--out", str(out)], check=True, capture_output=True)
    for name in ("ligaments.csv", "ligament_fibres.csv", "contact.yaml", "body.yaml", "knee_spherical.sdf",
                 "README.md", "LICENSE", "meshes/femur_subchondral.obj", "meshes/tibia_bone.obj"):
        assert (out / name).read_bytes() == (DATA / name).read_bytes(), name
