"""The `cartilage` articular variant: the Lenhart femoral cartilage as the femoral contact surface.

Committed files only (sdf/lenhart2015/meshes, from tools/make_cartilage_meshes.py); the contact
queries use tools/mesh_resolution_study (the set-up of docs/mesh_resolution.md)."""
from __future__ import annotations

import hashlib
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh
import yaml

REPO = Path(__file__).resolve().parents[1]
SDF_DIR = REPO / "sdf" / "lenhart2015"
MESH_DIR = SDF_DIR / "meshes"
CARTILAGE_STL = MESH_DIR / "lenhart2015-R-femur-cartilage.stl"
MANIFEST = yaml.safe_load((MESH_DIR / "cartilage_meshes.yaml").read_text())

sys.path.insert(0, str(REPO / "tools"))


def git_blob_sha1(path: Path) -> str:
    data = path.read_bytes()
    return hashlib.sha1(b"blob %d\0" % len(data) + data).hexdigest()


def test_cartilage_file_is_the_one_the_osim_names():
    """Byte-identical to lenhart2015.osim's femur_cartilage mesh (git blob in README_cartilage.md)."""
    assert git_blob_sha1(CARTILAGE_STL) == "bf696038d455f8c2885852880281aae13ea2f8c8"
    assert "bf696038d455f8c2885852880281aae13ea2f8c8" in (SDF_DIR / "README_cartilage.md").read_text()


@pytest.fixture(scope="module")
def cartilage():
    return trimesh.load(str(CARTILAGE_STL), process=True)


@pytest.fixture(scope="module")
def subchondral():
    return trimesh.load(str(MESH_DIR / "femur_subchondral.obj"), process=True)


def _thickness_mm(cart, sub):
    """Signed distance (mm) of cartilage face centroids from the subchondral surface along its
    normal (+ outside); faces whose closest bone point is off the normal ray (the rim beyond the
    bone file's border) left out, as tools/make_cartilage_meshes.thickness_stats. Also each
    face's distance (mm) to the cartilage's own border."""
    from scipy.spatial import cKDTree

    c = cart.triangles_center
    cp, d, tri = trimesh.proximity.closest_point(sub, c)
    s = np.einsum("ij,ij->i", c - cp, sub.face_normals[tri])
    ok = np.abs(s) / np.maximum(d, 1e-12) > 0.98
    edges = cart.edges_sorted
    border = np.unique(edges[trimesh.grouping.group_rows(edges, require_count=1)])
    to_border, _ = cKDTree(cart.vertices[border]).query(c)
    return s[ok] * 1e3, to_border[ok] * 1e3, ok.mean()


def test_cartilage_lies_1_to_4_mm_outside_the_subchondral_bone(cartilage, subchondral):
    t, to_border, used = _thickness_mm(cartilage, subchondral)
    assert used > 0.8
    assert np.median(t) == pytest.approx(2.1, abs=0.15)
    # away from its border (> 2 mm) the layer is 1-4 mm thick for the central 80-95 % of faces;
    # it thins to 0 only at the rim (measured: 10th / 95th percentile 1.11 / 3.21 mm)
    lo, hi = np.percentile(t[to_border > 2.0], [10, 95])
    assert 1.0 < lo and hi < 4.0, (lo, hi)
    assert np.mean(t[to_border > 2.0] < 0) < 0.02  # hardly ever inside the bone: frames and units agree


def test_cartilage_frame_matches_the_subchondral_surface(cartilage, subchondral):
    """In femur_distal_r (metres) the cartilage wraps the subchondral surface: its distal and
    posterior extremes lie 1-4 mm beyond the bone's (the layer), side-to-side extents within 3 mm.
    A wrong frame, axis or unit (mm) fails this."""
    cb, sb = cartilage.bounds, subchondral.bounds
    assert np.all(np.abs(cb) < 0.1)  # metres
    distal = sb[0, 1] - cb[0, 1]
    posterior = sb[0, 0] - cb[0, 0]
    assert 1e-3 < distal < 4e-3 and 1e-3 < posterior < 4e-3, (distal, posterior)
    assert abs(cb[0, 2] - sb[0, 2]) < 3e-3 and abs(cb[1, 2] - sb[1, 2]) < 3e-3
    # the condylar contact regions: medial at z < 0, lateral at z > 0, both distal (y < 0)
    cond = trimesh.load(str(MESH_DIR / MANIFEST["resolutions"]["medium"]["file"]), process=False)
    parts = cond.split(only_watertight=False)
    z = sorted(p.triangles_center[:, 2].mean() for p in parts)
    assert len(parts) == 2 and z[0] < -0.01 and z[1] > 0.01


@pytest.mark.parametrize("res", ["coarse", "medium", "fine"])
def test_condylar_contact_meshes(res):
    entry = MANIFEST["resolutions"][res]
    m = trimesh.load(str(MESH_DIR / entry["file"]), process=False)
    assert len(m.faces) == entry["faces"]
    assert m.is_winding_consistent
    n = (m.face_normals * m.area_faces[:, None]).sum(0)
    assert n[1] < 0 and n[0] < 0  # outward: distal and posterior on average
    assert m.triangles_center[:, 0].max() <= 0.0151  # condylar region only
    assert entry["deviation_from_stl"]["p99_mm"] < 0.2


def test_visual_meshes():
    bone = trimesh.load(str(MESH_DIR / "femur_bone.obj"), process=True)
    assert bone.is_watertight and bone.volume > 0
    assert len(bone.faces) == MANIFEST["femur_bone"]["faces"] <= 15000
    assert MANIFEST["femur_bone"]["deviation_from_stl"]["p99_mm"] < 0.2
    assert (MESH_DIR / "femur_bone.obj").stat().st_size < 1e6


def test_sdf_and_variant():
    sdf = (SDF_DIR / "knee_cartilage.sdf").read_text()
    import make_cartilage_meshes as mcm  # what knee_cartilage.sdf ships (session 6: coarse cartilage, layered tibiae)
    mesh_sdf = (SDF_DIR / "knee_mesh.sdf").read_text()
    assert mcm.SHIPPED == dict(femur="coarse", tibiae="layered_6mm")
    assert "meshes/femur_cartilage_coarse.obj" in sdf and "femur_articular" not in sdf
    assert sdf.count("<drake:rigid_hydroelastic/>") == 1 and sdf.count("<drake:compliant_hydroelastic/>") == 2
    # the tibia link is the mesh knee's but for the compliant layers: the 6 mm (3 + 3 mm lumped
    # foundation) layered tibiae with E_h = K * H, H ~ 3 mm (session 8; docs/contact_law.md)
    tib = sdf[sdf.index('<link name="tibia">'):]
    mesh_tib = mesh_sdf[mesh_sdf.index('<link name="tibia">'):]
    assert tib[:tib.index("<collision")] == mesh_tib[:mesh_tib.index("<collision")]
    layered = yaml.safe_load((MESH_DIR / "layered_meshes.yaml").read_text())
    for side, e in layered["meshes"]["layered16_6mm"].items():
        assert f"meshes/{e['file']}" in tib and f"{e['hydroelastic_modulus_Pa']:.6e}" in tib
        assert e["hydroelastic_modulus_Pa"] == pytest.approx(layered["K_foundation_Pa_per_m"] * e["H_m"], rel=1e-12)
    assert "meshes/femur_bone.obj" in sdf
    v = yaml.safe_load((SDF_DIR / "variants.yaml").read_text())
    assert v["cartilage"]["sdf"] == "knee_cartilage.sdf"
    assert v["cartilage"]["contact_model"] == "hydroelastic_with_fallback"
    assert v["cartilage"]["adjacent_bodies_collision_filters"] is False


def test_contact_at_the_mri_pose():
    """At the 0° (MRI) pose the segmented surfaces already overlap a little: both compartments
    carry load, and moving the tibia 0.5 mm away from the femur separates them (overlap < 0.5 mm)."""
    from mesh_resolution_study import pressure_integral_force

    sdf = SDF_DIR / "knee_cartilage.sdf"
    f0 = pressure_integral_force(sdf, 0.0)
    assert f0["medial"] > 30.0 and f0["lateral"] > 20.0, f0
    # shipped pair (coarse cartilage, layered 1.6 mm tibiae; session 6); the medium cartilage on the
    # TetGen medium tibiae gave 106.5 / 62.0 N (the coarser top surface carries ~5 % more here)
    assert f0["medial"] == pytest.approx(112.1, rel=0.02) and f0["lateral"] == pytest.approx(65.8, rel=0.02)
    away = pressure_integral_force(sdf, -0.5e-3)
    assert away == {"medial": 0.0, "lateral": 0.0}
    gap = MANIFEST["cartilage"]["gap_at_0deg"]
    for comp in ("medial", "lateral"):
        assert -0.5 < gap[comp]["min_gap_mm"] < 0.0


@pytest.mark.parametrize("articular", ["spherical", "cartilage"])
def test_viewers_see_the_whole_femur_bone(articular):
    """Meshcat draws the distal femur bone, not the subchondral condyle shell, for every knee."""
    from pydrake.geometry import Role

    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
    from knee_drake.build.simulation import build_knee_sim
    from knee_drake.build.visualization import make_meshcat

    s = load_and_validate(SCENARIOS_DIR / "passive_flexion.yaml", [f"knee.articular={articular}", "output.plots=false"])
    sim = build_knee_sim(s, meshcat=make_meshcat())
    insp = sim.knee.scene_graph.model_inspector()
    frame = sim.knee.plant.GetBodyFrameIdOrThrow(sim.knee.femur.index())
    names = [insp.GetName(g).split("::")[-1] for g in insp.GetGeometries(frame, Role.kIllustration)]
    assert "femur_bone" in names and "femur_subchondral" not in names
    # contact geometry untouched
    assert sim.knee.plant.GetCollisionGeometriesForBody(sim.knee.femur)
