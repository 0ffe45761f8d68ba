"""Constraint-based tibiofemoral model (M2): kinematic solver, Feikes 2003 mechanism, the Lenhart
4-link mechanism and the generated condyles. Reads committed files only."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "tools"))

from knee_drake.model import kinematics  # noqa: E402
from knee_drake.model import mechanism as mech  # noqa: E402
from knee_drake.model.condyles import generate_condyles, read_obj, table_3_1_contact_points  # noqa: E402
from knee_drake.errors import KneeDrakeError  # noqa: E402

FEIKES = ROOT / "sdf/feikes2003/feikes2003_generic_right_knee.csv"
LEN = ROOT / "sdf/lenhart2015"
LINKS4 = ["aACL", "aPCL", "aMCL", "dMCL"]


def lenhart_links(names=LINKS4):
    rows = mech.load_fibres_csv(LEN / "isometric_fibres.csv")
    return [mech.Link(n, rows[n]["p_femur_m"], rows[n]["p_tibia_m"], float(rows[n]["length_mm"]) / 1000) for n in names]


def lenhart_energy(exclude=LINKS4):
    return mech.SumEnergy([mech.BundleEnergy(mech.bundles_from_csv(LEN / "ligaments.csv", exclude=exclude)),
                           mech.GravityEnergy()])


@pytest.fixture(scope="module")
def feikes_path():
    return mech.solve_path(mech.load_feikes2003(FEIKES), np.arange(0.0, 120.0 + 1e-9, 2.0))


@pytest.fixture(scope="module")
def lenhart_path():
    return mech.solve_path(lenhart_links(), np.arange(0.0, 90.0 + 1e-9, 2.0), energy=lenhart_energy())


def test_fast_rotation_matches_kinematics():
    rng = np.random.default_rng(0)
    for f, a, i in rng.uniform(-1.5, 1.5, size=(20, 3)):
        assert np.allclose(mech._R_fast(f, a, i), kinematics.R_from_jcs(f, a, i), atol=1e-14)
        R, _ = mech.pose([f, a, i, 0, 0, 0])
        assert np.allclose(kinematics.jcs_angles(R), [f, a, i], atol=1e-12)


def test_recovers_known_pose():
    rng = np.random.default_rng(1)
    q_true = np.array([np.radians(40), np.radians(3), np.radians(10), -0.005, 0.002, 0.001])
    R, t = mech.pose(q_true)
    links = []
    for k in range(5):
        pf = rng.uniform(-0.04, 0.04, 3)
        pt = rng.uniform(-0.04, 0.04, 3) + [0, -0.03, 0]
        links.append(mech.Link(f"L{k}", pf, pt, float(np.linalg.norm(R @ pt + t - pf))))
    q0 = q_true + [0, 0.02, -0.03, 0.001, -0.001, 0.0005]
    path = mech.solve_path(links, [40.0], q0=q0)
    assert np.allclose(path.q[0], q_true, atol=1e-9)
    assert np.abs(path.residuals).max() < 1e-12


def test_feikes_is_a_1dof_mechanism_0_to_120(feikes_path):
    p = feikes_path
    assert p.flexion_deg[-1] == pytest.approx(120.0)
    assert np.abs(p.residuals).max() < 1e-6
    # 5 independent constraints on 5 free coordinates all along the path: full-rank Jacobian
    assert p.sigma_min.min() > 0.05
    cons = mech.load_feikes2003(FEIKES)
    L = p.link_lengths_m([c for c in cons if isinstance(c, mech.Link)])
    assert np.ptp(L, axis=0).max() < 1e-9  # isometric by construction
    A = p.angles_deg()
    # regression of the published generic-knee numbers as coded in the Dumas toolbox (see
    # sdf/feikes2003/README.md): IR peaks ~13.7 deg near 34 deg and falls to ~5.4 deg at 90 deg,
    # abduction ~14 deg at 90 deg
    i30, i90 = list(p.flexion_deg).index(30.0), list(p.flexion_deg).index(90.0)
    assert A[i30, 2] == pytest.approx(13.63, abs=0.05)
    assert A[i90, 2] == pytest.approx(5.40, abs=0.05)
    assert A[i90, 1] == pytest.approx(-14.14, abs=0.05)


def test_feikes_abduction_follows_from_sphere_offset():
    """With parallel plateau normals the two sphere–plane contacts force
    n_F · (c_med − c_lat) = r_med − r_lat: the 10 mm AP offset of the sphere centres sets the
    frontal tilt at 90 deg (documented in sdf/feikes2003/README.md)."""
    cons = mech.load_feikes2003(FEIKES)
    p = mech.solve_path(cons, np.arange(0.0, 90.1, 5.0))
    med, lat = cons[3], cons[4]
    for q in p.q:
        R, _ = mech.pose(q)
        n = R @ med.plane_normal_tibia
        assert n @ (med.centre_femur_m - lat.centre_femur_m) == pytest.approx(med.radius_m - lat.radius_m, abs=1e-9)


def test_overconstrained_raises_naming_angle_and_fibres():
    cons = mech.load_feikes2003(FEIKES)
    p_f, p_t = np.array([-0.001, 0.005, 0.04]), np.array([-0.013, -0.05, 0.045])
    extra = mech.Link("LCL_extra", p_f, p_t, 1.05 * float(np.linalg.norm(p_t - p_f)))
    with pytest.raises(KneeDrakeError) as e:
        mech.solve_path(cons + [extra], np.arange(0.0, 30.1, 5.0))
    msg = str(e.value)
    assert "flexion 0.00 deg" in msg and "LCL_extra" in msg and "ACL" in msg
    # consistent at 0 deg but rigid (6 constraints): locks as soon as it should move
    extra0 = mech.Link("LCL_extra", p_f, p_t)
    with pytest.raises(KneeDrakeError, match=r"locks at flexion 0\.0\d deg.*LCL_extra"):
        mech.solve_path(cons + [extra0], np.arange(0.0, 30.1, 5.0))


def test_mean_bundle_links_lock_and_the_error_names_the_fibres():
    """The Lenhart bundle-mean attachments of aACL, aPCL, aMCL, dMCL as rigid links (no isometry
    search) lock in mid flexion: aMCL and dMCL cannot both stay at their 0 deg length."""
    rows = mech.load_fibres_csv(LEN / "ligaments.csv")
    links = [mech.Link(n, rows[n]["p_femur_m"], rows[n]["p_tibia_m"]) for n in LINKS4]
    with pytest.raises(KneeDrakeError) as e:
        mech.solve_path(links, np.arange(0.0, 90.1, 5.0), energy=lenhart_energy())
    msg = str(e.value)
    assert "locks at flexion" in msg and "aMCL" in msg and "dMCL" in msg
    angle = float(msg.split("locks at flexion ")[1].split(" deg")[0])
    assert 20.0 < angle < 80.0


def test_underdetermined_without_energy_is_an_error():
    with pytest.raises(KneeDrakeError, match="minimum-energy"):
        mech.solve_path(lenhart_links(), [0.0, 10.0])


def test_lenhart_4link_mechanism_runs_0_to_90_without_locking(lenhart_path):
    p = lenhart_path
    assert p.flexion_deg[-1] == pytest.approx(90.0)
    assert np.abs(p.residuals).max() < 1e-9
    L = p.link_lengths_m(lenhart_links())
    assert np.ptp(L, axis=0).max() < 1e-9
    rows = mech.load_fibres_csv(LEN / "isometric_fibres.csv")
    assert np.allclose(L[0], [float(rows[n]["length_mm"]) / 1000 for n in LINKS4], atol=1e-9)
    assert np.all(np.isfinite(p.energy))


def test_lenhart_path_is_a_constrained_energy_minimum(lenhart_path):
    """At 44 deg: moving along the constraint manifold (null space of the link Jacobian, then
    projected back) does not lower the energy."""
    p = lenhart_path
    i = list(p.flexion_deg).index(44.0)
    links, E = lenhart_links(), lenhart_energy()
    f = np.radians(44.0)
    y = mech._y_of(p.q[i])
    J = mech._jac_mm(links, f, y)
    _, _, Vt = np.linalg.svd(J)
    e0 = E(mech._q_of(f, y))
    for v in Vt[4:]:
        for s in (-1e-3, 1e-3):
            y2 = mech._project(links, f, y + s * v)  # s in rad / mm (scaled coordinates)
            assert E(mech._q_of(f, y2)) >= e0 - 1e-7


def test_isometric_fibres_file():
    with open(LEN / "isometric_fibres.csv", newline="") as fh:
        rows = {r["name"]: r for r in csv.DictReader(fh)}
    assert set(LINKS4) <= set(rows) and {"pACL", "pPCL"} <= set(rows)
    for r in rows.values():
        assert float(r["rel_length_range"]) >= 0
        assert r["method"] and r["source_fibres"]
        assert float(r["rel_length_range"]) <= float(r["best_single_lenhart_range"]) + 1e-9


def test_table_3_1_mapping():
    contacts = mech.spherical_contacts_from_yaml(LEN / "contact.yaml")
    cp = table_3_1_contact_points(contacts, 90.0)
    assert list(cp.band_edges_deg) == [0, 10, 20, 30, 45, 90]
    lat = [c for c in contacts if "lateral" in c.name][0]
    p0 = lat.contact_point_tibia(np.eye(3), np.zeros(3))
    assert np.allclose(cp.points_tibia_m["lateral"][0], p0)
    d = cp.points_tibia_m["lateral"][-1] - p0
    assert np.linalg.norm(d) == pytest.approx(4.5e-3) and d[0] < 0  # 26.5 -> 22 mm: 4.5 mm posterior
    assert abs(d @ lat.plane_normal_tibia) < 1e-12  # stays in the plateau plane
    assert len({tuple(x) for x in cp.points_tibia_m["medial"]}) == 2
    assert len({tuple(x) for x in cp.points_tibia_m["lateral"]}) == 5


def test_traced_contacts_lie_on_generated_condyles(lenhart_path):
    trimesh = pytest.importorskip("trimesh")
    cp = table_3_1_contact_points(mech.spherical_contacts_from_yaml(LEN / "contact.yaml"), 90.0)
    geo = generate_condyles(lenhart_path, cp)
    for side, c in geo.compartments.items():
        m = trimesh.Trimesh(c.vertices_m, c.faces, process=False)
        assert m.is_watertight and m.volume > 0
        _, d, _ = trimesh.proximity.closest_point(m, c.profile_femur_m)
        assert d.max() < 0.05e-3, f"{side}: traced contact path off the surface by {d.max() * 1e3:.3f} mm"
        # sphere chain: 1 mm apart, each sphere touching the plateau at the traced point
        assert np.allclose(np.diff(c.sphere_arc_m), 1e-3)
        gaps = np.linalg.norm(np.diff(c.sphere_centres_m, axis=0), axis=1)
        assert gaps.max() < 1.2e-3
        dist = np.min(np.linalg.norm(c.sphere_centres_m[:, None] - c.profile_femur_m[None], axis=2), axis=1)
        assert np.all(dist <= geo.sphere_radius_m + 1e-5)


def test_committed_condyle_outputs():
    trimesh = pytest.importorskip("trimesh")
    out = LEN / "constraint_based"
    with open(out / "condyle_profiles.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    for side in ("medial", "lateral"):
        V, F = read_obj(out / f"{side}_condyle.obj")
        m = trimesh.Trimesh(V, F, process=False)
        assert m.is_watertight
        P = np.array([[float(r[f"femur_{a}_mm"]) for a in "xyz"] for r in rows if r["compartment"] == side]) / 1000
        _, d, _ = trimesh.proximity.closest_point(m, P)
        assert d.max() < 0.05e-3
    with open(out / "mechanism_path.csv", newline="") as fh:
        path_rows = list(csv.DictReader(fh))
    L = np.array([[float(r[f"length_{n}_mm"]) for n in LINKS4] for r in path_rows])
    assert np.ptp(L, axis=0).max() < 1e-5  # mm


def test_point_on_surface_equals_link_for_a_sphere():
    """A tibial point on a femoral sphere (PointOnSurface with a sphere SDF) is the same
    constraint as a rigid link from the sphere centre."""
    c, r, p_t = np.array([0.0, 0.01, -0.02]), 0.025, np.array([0.0, -0.015, -0.02])
    q = np.array([0.3, 0.02, 0.1, -0.004, 0.001, 0.0])
    R, t = mech.pose(q)
    r_now = float(np.linalg.norm(R @ p_t + t - c))
    s = mech.PointOnSurface("on_sphere", p_t, lambda p: float(np.linalg.norm(p - c) - r_now))
    link = mech.Link("link", c, p_t, r_now)
    assert mech.residuals([s], q)[0] == pytest.approx(0.0, abs=1e-15)
    q2 = q + [0, 0.01, 0.02, 0.001, 0, 0]
    assert mech.residuals([s], q2)[0] == pytest.approx(mech.residuals([link], q2)[0], abs=1e-15)


def test_sancisi2017_knee_couples_internal_rotation_with_flexion():
    """The Sancisi et al. 2017 knee (sdf/sancisi2017/README.md): a 1-DOF mechanism, closed at q = 0,
    internal rotation rising monotonically to ~16° at 90° with |adduction| < 1.5°."""
    from knee_drake.model import constraint_model as cm

    cons = mech.load_sancisi2017(ROOT / "sdf/sancisi2017/sancisi2017_bionc_knee.csv")
    assert np.abs(mech.residuals(cons, np.zeros(6))).max() < 1e-15
    path = cm.sancisi2017_path(np.arange(0.0, 90.01, 2.0))
    A = path.angles_deg()
    assert np.abs(path.residuals).max() < 1e-12 and path.sigma_min.min() > 0.05
    assert np.all(np.diff(A[:, 2]) > 0) and 15.5 < A[-1, 2] < 17.0
    assert np.abs(A[:, 1]).max() < 1.5


def test_motion_mapping_keeps_rotations_and_scales_the_condylar_midpoint_displacement():
    from knee_drake.model import constraint_model as cm

    src = np.array([[0.0, 0.0, -0.025], [0.0, 0.0, 0.025]])
    dst = np.array([[0.004, 0.003, -0.022], [0.003, 0.004, 0.025]])
    q = np.array([[0, 0, 0, 0, 0, 0], [0.5, 0.02, 0.1, -0.004, 0.001, 0.002]], float)
    p = mech.Path(np.array([0.0, 28.6]), q, np.zeros((2, 1)), ["x"], np.zeros(2), np.zeros(2), "x")
    m = cm.map_motion_to_anatomy(p, src, dst)
    assert np.allclose(m.q[:, :3], q[:, :3]) and np.allclose(m.q[0], 0)
    s = np.linalg.norm(dst[1] - dst[0]) / 0.05
    for k in range(2):
        R, t = mech.pose(q[k])
        Rm, tm = mech.pose(m.q[k])
        d_src = R @ src.mean(0) + t - src.mean(0)
        d_dst = Rm @ dst.mean(0) + tm - dst.mean(0)
        assert np.allclose(d_dst, s * d_src, atol=1e-15)
    with pytest.raises(KneeDrakeError, match="missing points"):
        import tempfile

        with tempfile.NamedTemporaryFile("w", suffix=".csv", delete=False) as fh:
            fh.write("segment,point,x_m,y_m,z_m,note\nTHIGH,ACL_femur,0,0,0,\n")
        mech.load_sancisi2017(fh.name)
