"""knee_drake.model.fibre_pose: straight fibre strains at given knee poses (analytic cases, and
OpenSim-JAM's own reported strains of lenhart2015.osim's ACL fibres when the mirror is present)."""

import numpy as np
import pytest

from knee_drake.model.fibre_pose import (KNEE_R_COORDINATES, coordinate_contributions, fibre_lengths, fibre_strains,
                                         knee_r_poses, pose_from_jcs, poses_to_knee_r)
from knee_drake.model.kinematics import reference_point_translation
from knee_drake.model.ligament_set import Bundle


def _fibre(pa, pb, L0):
    return Bundle("f", "femur", np.asarray(pa, float), "tibia", np.asarray(pb, float), L0, 1.0, 1.0)


def test_translation_along_fibre_and_rotation_about_its_femoral_end():
    f = _fibre((0.0, 0.0, 0.0), (0.0, -0.03, 0.0), 0.025)  # 30 mm straight down the tibial axis
    R = np.repeat(np.eye(3)[None], 3, axis=0)
    p = np.array([[0.0, 0.0, 0.0], [0.0, -0.005, 0.0], [0.0, 0.004, 0.0]])  # tibia distal 5 mm, proximal 4 mm
    L = fibre_lengths([f], R, p)[:, 0]
    assert L == pytest.approx([0.030, 0.035, 0.026], abs=1e-12)
    assert fibre_strains([f], R, p)[:, 0] == pytest.approx([0.2, 0.4, 0.04], abs=1e-12)
    # a rotation about any axis through the femoral end keeps the length; a sideways shift of 30 mm
    # turns it into the diagonal
    th = 0.7
    Rz = np.array([[np.cos(th), -np.sin(th), 0.0], [np.sin(th), np.cos(th), 0.0], [0.0, 0.0, 1.0]])
    assert fibre_lengths([f], Rz, np.zeros(3))[0, 0] == pytest.approx(0.03, abs=1e-12)
    assert fibre_lengths([f], np.eye(3), np.array([0.03, 0.0, 0.0]))[0, 0] == pytest.approx(0.03 * np.sqrt(2), abs=1e-12)


def test_flexion_of_an_anterior_fibre_lengthens_it_by_the_chord():
    # femoral end 10 mm anterior of the knee_r origin, tibial end 20 mm below the origin: at knee_flex_r = q the
    # tibia (and its point) turns about -z (knee_r: rotation z with coefficient -1): point -> (-0.02 sin q ... )
    f = _fibre((0.01, 0.0, 0.0), (0.0, -0.02, 0.0), 0.02)
    q = np.radians([0.0, 30.0, 90.0])
    R, p = knee_r_poses({"knee_flex_r": q})
    tib = np.stack([-0.02 * np.sin(q), -0.02 * np.cos(q), 0 * q], axis=1)  # Rz(-q) @ (0, -0.02, 0)
    expect = np.linalg.norm(tib - np.array([0.01, 0.0, 0.0]), axis=1)
    assert fibre_lengths([f], R, p)[:, 0] == pytest.approx(expect, abs=1e-12)
    assert expect[2] > expect[0]  # flexing swings the tibial end posteriorly, away from the anterior femoral end


def test_pose_from_jcs_inverts_the_reference_point_translation():
    rng = np.random.default_rng(3)
    n = 5
    ang = rng.uniform(-0.3, 1.2, (n, 3))
    R, _ = knee_r_poses({"knee_flex_r": ang[:, 0], "knee_add_r": ang[:, 1], "knee_rot_r": ang[:, 2]})
    p = rng.uniform(-0.01, 0.01, (n, 3))
    ref = np.array([0.012, -0.021, 0.003])
    d = reference_point_translation((R, p), ref, ref)
    R2, p2 = pose_from_jcs(ang[:, 0], ang[:, 1], ang[:, 2], d, ref)
    assert np.allclose(R2, R, atol=1e-12) and np.allclose(p2, p, atol=1e-12)
    q = poses_to_knee_r(R2, p2)
    assert np.allclose(q["knee_flex_r"], ang[:, 0]) and np.allclose(q["knee_tx_r"], p[:, 0])


def test_coordinate_contributions_single_coordinate():
    f = _fibre((0.0, 0.0, 0.0), (0.0, -0.03, 0.0), 0.03)
    base = {c: np.zeros(2) for c in KNEE_R_COORDINATES}
    other = dict(base, knee_ty_r=np.array([-0.003, 0.0]))  # 3 mm distraction, then none
    out = coordinate_contributions([f], base, other)
    assert out["knee_ty_r"][:, 0] == pytest.approx([0.1, 0.0], abs=1e-12)
    assert out["total"][:, 0] == pytest.approx([0.1, 0.0], abs=1e-12)
    for c in KNEE_R_COORDINATES:
        if c != "knee_ty_r":
            assert np.all(out[c] == 0.0)


def test_acl_strains_equal_jam_reported_strains_in_its_passive_flexion():
    from knee_drake.data import jam_release
    from knee_drake.data.anatomy import load_anatomy
    from knee_drake.model.ligament_set import ligament_set

    states = jam_release.read_sto(jam_release.PASSIVE_FLEXION_STATES)
    if states is None:
        pytest.skip("no OpenSim-JAM mirror (knee_drake.data.jam_release.mirror(); CI has none)")
    forces = jam_release.read_sto(jam_release.PASSIVE_FLEXION_FORCES)
    fibres = [b for b in ligament_set(load_anatomy("lenhart2015"), "lenhart_fibres")[0] if b.name.startswith("ACL")]
    assert len(fibres) == 12
    R, p = knee_r_poses({c: states[f"/jointset/knee_r/{c}/value"] for c in KNEE_R_COORDINATES})
    e = fibre_strains(fibres, R, p)
    for k, b in enumerate(fibres):
        assert np.max(np.abs(e[:, k] - forces[f"{b.name}.strain"])) < 1e-4, b.name
