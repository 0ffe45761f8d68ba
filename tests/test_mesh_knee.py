"""The `mesh` articular variant (hydroelastic cartilage contact), committed files only.

Meshes and SDF come from tools/make_articular_meshes.py; the static-load set-up is
tools/mesh_resolution_study.static_load (the same one that wrote docs/mesh_resolution.md).
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from knee_drake.data.meshes import read_vtk_tets

REPO = Path(__file__).resolve().parents[1]
SDF_DIR = REPO / "sdf" / "lenhart2015"
MESH_DIR = SDF_DIR / "meshes"
MANIFEST = yaml.safe_load((MESH_DIR / "articular_meshes.yaml").read_text())
VTK_FILES = [t["file"] for r in MANIFEST["resolutions"].values() for t in r["tibia"].values()]
OBJ_FILES = [r["femur"]["file"] for r in MANIFEST["resolutions"].values()] + ["femur_trochlea.obj"]

sys.path.insert(0, str(REPO / "tools"))


def boundary(tets):
    f = np.vstack([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]], tets[:, [1, 2, 3]]])
    s = np.sort(f, axis=1)
    u, cnt = np.unique(s, axis=0, return_counts=True)
    assert cnt.max() <= 2, "a face is shared by more than two tets"
    return u[cnt == 1]


@pytest.mark.parametrize("name", VTK_FILES)
def test_tet_mesh_valid(name):
    pts, tets, types = read_vtk_tets(MESH_DIR / name)  # raises unless every cell has 4 vertices
    assert tets.shape[1] == 4 and np.all(types == 10), "linear tetrahedra only"
    a, b, c, d = (pts[tets[:, k]] for k in range(4))
    vol = np.einsum("ij,ij->i", np.cross(b - a, c - a), d - a) / 6.0
    assert vol.min() > 1e-15, f"inverted or degenerate tet: min volume {vol.min():.3e} m^3"
    assert np.unique(tets).size == len(pts), "unreferenced vertices"
    bf = boundary(tets)
    # closed 2-manifold boundary: every boundary edge in exactly two boundary faces
    e = np.sort(np.vstack([bf[:, [0, 1]], bf[:, [1, 2]], bf[:, [0, 2]]]), axis=1)
    _, ecnt = np.unique(e, axis=0, return_counts=True)
    assert np.all(ecnt == 2)
    # every tet has an interior vertex (else Drake's pressure field is 0 in it)
    on_b = np.zeros(len(pts), bool)
    on_b[np.unique(bf)] = True
    assert not np.all(on_b[tets], axis=1).any()
    # a ~3 mm layer of ~1000 mm^2
    assert 2.5e-6 < vol.sum() < 3.5e-6
    entry = next(t for r in MANIFEST["resolutions"].values() for t in r["tibia"].values()
                 if t["file"] == name)
    assert entry["tets"] == len(tets)
    assert (MESH_DIR / name).stat().st_size < 3e6


@pytest.mark.parametrize("name", [v for v in VTK_FILES if v.count("_") == 2])
def test_drake_reads_default_tet_meshes(name):
    """Drake's own VTK reader accepts the file, and its RefineVolumeMesh finds nothing to refine."""
    from pydrake.geometry import MeshSource, RefineVolumeMeshIntoVtkFileContents
    txt = RefineVolumeMeshIntoVtkFileContents(MeshSource(str(MESH_DIR / name)))
    tok = txt.split()
    ncells = int(tok[tok.index("CELLS") + 1])
    assert ncells == read_vtk_tets(MESH_DIR / name)[1].shape[0]


@pytest.mark.parametrize("name", OBJ_FILES)
def test_femur_surfaces(name):
    import trimesh
    m = trimesh.load(str(MESH_DIR / name), process=False)
    assert m.is_winding_consistent
    assert (MESH_DIR / name).stat().st_size < 3e6
    if name.startswith("femur_articular"):
        assert len(m.split(only_watertight=False)) == 1
        # outward normals: the condylar region faces distally/posteriorly on average
        n = (m.face_normals * m.area_faces[:, None]).sum(0)
        assert n[1] < 0 and n[0] < 0
        assert m.triangles_center[:, 0].max() <= 0.0151
    else:
        assert m.triangles_center[:, 0].min() > 0.0149


def test_modulus_mapping_in_manifest_and_sdf():
    mat = MANIFEST["material"]
    E, nu, h = mat["E_Pa"], mat["nu"], mat["h_tibia_m"] + mat["h_femur_lenhart_m"]
    K = (1 - nu) * E / ((1 + nu) * (1 - 2 * nu) * h)
    assert K == pytest.approx(mat["K_foundation_Pa_per_m"], rel=1e-12)
    assert K == pytest.approx(6.3218e9, rel=1e-4)
    sdf = (SDF_DIR / "knee_mesh.sdf").read_text()
    from make_articular_meshes import shipped_manifest  # femur of one resolution, layered tibiae
    shipped = shipped_manifest(MANIFEST, MESH_DIR)["resolutions"]["shipped"]
    assert f"meshes/{shipped['femur']['file']}<" in sdf
    for t in shipped["tibia"].values():
        assert t["hydroelastic_modulus_Pa"] == pytest.approx(K * t["H_m"], rel=1e-12)
        assert f"{t['hydroelastic_modulus_Pa']:.6e}" in sdf
        assert t["file"] in sdf
        assert 1.2 < t["H_mm"] < 1.6  # half the 3 mm layer, less the discretisation
    assert "<drake:rigid_hydroelastic/>" in sdf and sdf.count("<drake:compliant_hydroelastic/>") == 2


def test_variants_yaml():
    v = yaml.safe_load((SDF_DIR / "variants.yaml").read_text())
    assert v["mesh"]["contact_model"] == "hydroelastic_with_fallback"
    assert v["spherical"]["contact_model"] == "point"
    assert all(x["adjacent_bodies_collision_filters"] is False for x in v.values())


def _elastic_force(q_m: float, sdf=SDF_DIR / "knee_mesh.sdf") -> dict:
    from mesh_resolution_study import pressure_integral_force
    return pressure_integral_force(sdf, q_m)


def _study_sdf() -> str:
    """The medium TetGen meshes of the committed resolution study (docs/mesh_resolution.md); the
    shipped knee_mesh.sdf has the layered tibiae since session 6 (tests/test_layered_tibia.py)."""
    from mesh_resolution_study import sdf_for_resolution
    return sdf_for_resolution("medium")


def test_zero_pose_just_touches():
    """The femoral layer was sized to touch at 0 deg: no force below, ~0 at q=0, rising above."""
    assert sum(_elastic_force(-0.05e-3).values()) == 0.0
    assert sum(_elastic_force(0.0).values()) < 1.0
    f1, f2 = _elastic_force(0.2e-3), _elastic_force(0.4e-3)
    assert all(f2[k] > f1[k] > 1.0 for k in f1)  # both compartments, increasing with the approach


def test_static_equilibrium_matches_pressure_integral():
    """At the settled SAP state the pressure integral alone balances the 300 N load."""
    f = _elastic_force(0.6275e-3, _study_sdf())
    assert sum(f.values()) == pytest.approx(300.0, rel=0.01)


def test_static_compressive_load_300N():
    from mesh_resolution_study import static_load
    r = static_load(_study_sdf(), 300.0)
    print({k: v for k, v in r.items() if k != "compartments"})
    for k, c in r["compartments"].items():
        print(k, c)
    assert r["balance_error"] < 0.01
    assert abs(r["v_mm_s"]) < 1e-2  # settled
    med = -r["compartments"]["medial"]["force_y_N"]
    lat = -r["compartments"]["lateral"]["force_y_N"]
    assert med > 30 and lat > 30  # both compartments carry load
    assert 0 < r["penetration_mm"] < 3.0  # less than the tibial cartilage thickness
    # and inside the monotone part of Drake's distance field (< H)
    H = min(t["H_mm"] for t in MANIFEST["resolutions"]["medium"]["tibia"].values())
    assert r["penetration_mm"] < H
    # regression against the committed study (runs are bitwise repeatable; loose anyway)
    assert r["penetration_mm"] == pytest.approx(0.6275, abs=0.02)
    assert med / (med + lat) == pytest.approx(125.6 / 300, abs=0.02)


def test_resolution_study_committed():
    text = (REPO / "docs" / "mesh_resolution.md").read_text()
    for res in ("coarse", "medium", "fine"):
        assert f"| {res} |" in text


def test_pressure_maps_integrate_to_the_contact_force():
    """Mesh passive flexion records pressure maps; at 0° the pressure integrated over each
    compartment's contact surface matches that compartment's contact force."""
    from knee_drake.experiments import passive_flexion
    from knee_drake.app.scenarios import load_and_validate

    s = load_and_validate(REPO / "scenarios" / "passive_flexion_mesh.yaml",
                          ["passive_flexion.target_flexion_deg=3", "passive_flexion.sweep_rate_deg_per_s=30",
                           "passive_flexion.settle_time_s=1.0", "output.plots=true"])
    # A 1 s settle: while the tibia still moves, SAP's dissipative part of the contact force (not in
    # the pressure) is 11 % after 0.3 s at 5 ms; after the scenario's 0.5 s the lateral contact is
    # still rising (63.5 N, 70.9 N at 1 s; layered tibiae, session 6) and differs by 5.1 %, at 1 s by 1.8 %.
    r = passive_flexion.run(s)
    assert r.summary["pressure_maps_at_deg"] == [0.0]
    assert 0.2 < r.summary["peak_pressure_MPa"]["medial"] < 20.0  # cartilage-like MPa, not Pa or GPa
    assert "pressure_maps" in r.figures
    # The snapshot is taken at the first sample of the sweep (t = 0 of the table).
    t = r.timeseries
    assert abs(t["time_s"][0]) < 1e-9
    for comp in ("medial", "lateral"):
        m = r.summary["pressure_maps"]["0"][comp]
        assert m["area_mm2"] > 10.0
        assert m["integrated_force_N"] == pytest.approx(t[f"contact_{comp}_N"][0], rel=0.05)
        assert t[f"peak_pressure_{comp}_MPa"][0] == pytest.approx(m["peak_MPa"], rel=1e-9)


@pytest.mark.parametrize("representation", ["kPolygon", "kTriangle"])
def test_surface_peak_pressure_equals_the_pressure_maps_maximum(representation):
    """PressureRecorder's per-sample peak (knee_drake.systems.contact.surface_peak_pressure) is
    bitwise the maximum of surface_pressures' face pressures on real contact surfaces."""
    from pydrake.geometry import HydroelasticContactRepresentation

    from knee_drake.systems.contact import surface_peak_pressure, surface_pressures
    from mesh_resolution_study import tibia_probe

    plant, sg, _, j, ctx = tibia_probe(SDF_DIR / "knee_mesh.sdf")
    for q in (0.1e-3, 0.5e-3, 0.9e-3):
        j.set_translation(plant.GetMyMutableContextFromRoot(ctx), q)
        qo = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(ctx))
        surfaces = qo.ComputeContactSurfaces(getattr(HydroelasticContactRepresentation, representation))
        assert len(surfaces) == 2
        for s in surfaces:
            _, p, _ = surface_pressures(s)
            assert len(p) > 20 and surface_peak_pressure(s) == float(np.max(p)) > 1e4
