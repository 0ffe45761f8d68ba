"""Structured (prism-layer) tibial cartilage meshes (tools/mesh_layered_tibia.py; issue #18 item 3):
valid and refinement-free tet meshes, a conforming prism split, deterministic generation, and
contact patches that stay inside the mesh at every traced pose of passive flexion."""
from __future__ import annotations

import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest
import yaml

from knee_drake.data.meshes import read_vtk_tets

REPO = Path(__file__).resolve().parents[1]
MESH_DIR = REPO / "sdf" / "lenhart2015" / "meshes"
LAYERED = yaml.safe_load((MESH_DIR / "layered_meshes.yaml").read_text())
FILES = [(tag, name, e) for tag, m in LAYERED["meshes"].items() for name, e in m.items()]
GEOMETRY = Path("/work/shared/data/lenhart2015/geometry")

sys.path.insert(0, str(REPO / "tools"))


def _boundary(tets):
    f = np.vstack([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]], tets[:, [1, 2, 3]]])
    u, cnt = np.unique(np.sort(f, axis=1), axis=0, return_counts=True)
    assert cnt.max() <= 2, "a face is shared by more than two tets (non-conforming split)"
    return u[cnt == 1]


@pytest.mark.parametrize("tag,name,entry", FILES, ids=[f"{t}-{n}" for t, n, _ in FILES])
def test_layered_mesh_valid(tag, name, entry):
    pts, tets, types = read_vtk_tets(MESH_DIR / entry["file"])
    assert np.all(types == 10) and len(tets) == entry["tets"]
    a, b, c, d = (pts[tets[:, k]] for k in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0
    assert vol.min() > 1e-12, "inverted or sliver tet"  # 1e-3 mm^3; TetGen's medium mesh has 1e-12
    bf = _boundary(tets)
    e = np.sort(np.vstack([bf[:, [0, 1]], bf[:, [1, 2]], bf[:, [0, 2]]]), axis=1)
    assert np.all(np.unique(e, axis=0, return_counts=True)[1] == 2), "boundary not closed"
    on_b = np.zeros(len(pts), bool)
    on_b[np.unique(bf)] = True
    assert not np.all(on_b[tets], axis=1).any(), "a tet with zero pressure everywhere"
    D = entry["depth_mm"]  # 3 mm: the TetGen meshes' layer (2972-3003 mm^3); 6 mm: the lumped foundation's 3 + 3 mm
    assert D in (3.0, 6.0) and entry["layers"] == 2 * D / 3.0  # levels 1.5 mm apart in both
    assert 0.97 * D * 1e-6 < vol.sum() < 1.03 * D * 1e-6
    # mid-depth vertices at half the layer: H (Drake's max distance to the boundary) ~D/2
    assert 0.497 * D < entry["H_mm"] < 0.51 * D
    assert entry["hydroelastic_modulus_Pa"] == pytest.approx(LAYERED["K_foundation_Pa_per_m"] * entry["H_m"], rel=1e-12)


def test_drake_finds_nothing_to_refine():
    from pydrake.geometry import MeshSource, RefineVolumeMeshIntoVtkFileContents
    for _, _, entry in FILES:
        txt = RefineVolumeMeshIntoVtkFileContents(MeshSource(str(MESH_DIR / entry["file"])))
        tok = txt.split()
        assert int(tok[tok.index("CELLS") + 1]) == entry["tets"]


def test_prism_split_is_conforming():
    """Two triangles sharing an edge, listed in opposite orientations: the shared quad faces get
    the same diagonal, so every interior face has two tets and the volume is the prisms'."""
    import mesh_layered_tibia as mlt
    import trimesh

    top = trimesh.Trimesh([[0, 0, 0], [1, 0, 0], [0, 0, 1], [1, 0, 1.2]], [[0, 2, 1], [1, 2, 3]], process=False)
    pts, tets = mlt.layered_mesh(top, layers=2)
    assert len(tets) == 12
    bf = _boundary(tets)
    assert len(bf) == 2 * 2 + 2 * 4 * 2  # top + bottom triangles, 4 side quads x 2 layers x 2 triangles
    vol = mlt.mam.signed_volumes(pts, tets)
    assert vol.min() > 0


@pytest.mark.skipif(not GEOMETRY.exists(), reason="needs the Lenhart STL files of ../shared/data (not in CI)")
def test_generation_is_deterministic(tmp_path):
    """Regenerating the committed meshes from the STL gives the same bytes."""
    import mesh_layered_tibia as mlt
    spacings = [float(m["medial"]["surface_spacing_mm"]) for m in LAYERED["meshes"].values()]
    mlt.build(GEOMETRY, tmp_path, spacings)
    for _, _, entry in FILES:
        assert (tmp_path / entry["file"]).read_bytes() == (MESH_DIR / entry["file"]).read_bytes()


def _probe(sdf_text: str):
    from pydrake.math import RigidTransform
    from pydrake.multibody.parsing import Parser
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.systems.framework import DiagramBuilder

    import mesh_resolution_study as mrs
    builder = DiagramBuilder()
    plant, sg = AddMultibodyPlant(MultibodyPlantConfig(**mrs.PLANT_CONFIG), builder)
    with tempfile.TemporaryDirectory() as d:
        (Path(d) / "k.sdf").write_text(sdf_text)
        Parser(plant).AddModels(str(Path(d) / "k.sdf"))
    plant.WeldFrames(plant.world_frame(), plant.GetBodyByName("femur").body_frame(), RigidTransform())
    plant.Finalize()
    ctx = builder.Build().CreateDefaultContext()
    return plant, sg, ctx


def _compartment_forces(sdf_text: str, poses: np.ndarray, rim: dict | None = None):
    """Pressure-integrated force (N) per compartment (sorted by z: medial first) at each traced
    tibia pose; with ``rim`` (compartment -> side-wall points in the tibia frame), also the force
    carried by polygons whose centroid lies within 1 mm of the side wall."""
    from pydrake.common.eigen_geometry import Quaternion
    from pydrake.geometry import HydroelasticContactRepresentation
    from pydrake.math import RigidTransform, RotationMatrix
    from scipy.spatial import cKDTree

    plant, sg, ctx = _probe(sdf_text)
    pc, sgc = plant.GetMyMutableContextFromRoot(ctx), sg.GetMyContextFromRoot(ctx)
    tibia = plant.GetBodyByName("tibia")
    trees = {k: cKDTree(v) for k, v in (rim or {}).items()}
    out, near = [], []
    for row in poses:
        X = RigidTransform(RotationMatrix(Quaternion(row[2:6] / np.linalg.norm(row[2:6]))), row[6:9])
        plant.SetFreeBodyPose(pc, tibia, X)
        f, n = {"medial": 0.0, "lateral": 0.0}, {"medial": 0.0, "lateral": 0.0}
        for s in sg.get_query_output_port().Eval(sgc).ComputeContactSurfaces(HydroelasticContactRepresentation.kPolygon):
            m, field = s.poly_mesh_W(), s.poly_e_MN()
            c = np.array([m.element_centroid(i) for i in range(m.num_elements())])
            p = np.array([field.EvaluateCartesian(i, c[i]) for i in range(len(c))])
            a = np.array([m.area(i) for i in range(len(c))])
            comp = "medial" if c[:, 2].mean() < 0 else "lateral"
            f[comp] += float(np.sum(p * a))
            if comp in trees:
                c_T = X.inverse().multiply(c.T).T
                d, _ = trees[comp].query(c_T)
                n[comp] += float(np.sum((p * a)[d < 1e-3]))
        out.append(f)
        near.append(n)
    return out, near


def _side_wall_points(vtk: Path) -> np.ndarray:
    """Centroids of the side-wall faces (boundary faces neither on the top nor the bottom)."""
    pts, tets, _ = read_vtk_tets(vtk)
    bf = _boundary(tets)
    tri = pts[bf]
    n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    return tri.mean(1)[np.abs(n[:, 1]) < 0.5]


def test_layered_tibia_carries_every_traced_contact_patch():
    """At the traced tibia poses of passive flexion 0-90° (meshes/traced_tibia_poses.csv, every
    10th of 679) the shipped knee_mesh.sdf (layered tibiae) carries each compartment's force as
    the TetGen medium meshes do, and no patch reaches the layer's side wall (< 2 % of a
    compartment's force within 1 mm of it): the structured mesh covers every patch seen."""
    import make_articular_meshes as mam
    import mesh_resolution_study as mrs

    poses = np.loadtxt(MESH_DIR / "traced_tibia_poses.csv", delimiter=",")[::10]
    shipped = (REPO / "sdf" / "lenhart2015" / "knee_mesh.sdf").read_text().replace(
        "<uri>meshes/", f"<uri>{MESH_DIR.as_uri()}/")
    manifest = yaml.safe_load((MESH_DIR / "articular_meshes.yaml").read_text())
    files = mam.shipped_mesh_files(manifest)
    rim = {k: _side_wall_points(MESH_DIR / v) for k, v in files["tibia"].items()}
    f_new, near = _compartment_forces(shipped, poses, rim)
    f_ref, _ = _compartment_forces(mrs.sdf_for_resolution("medium"), poses)
    for row, a, b, n in zip(poses, f_new, f_ref, near):
        for comp in a:
            assert a[comp] == pytest.approx(b[comp], rel=0.08, abs=1.5), (row[1], comp, a, b)
            assert n[comp] <= 0.02 * a[comp] + 1e-9, (row[1], comp, n, a)
