"""E3 reporting conventions: the patellofemoral JCS (thesis §2.1.11.2 = Bull et al. 2002) for the
patellar angles and translations, and the sign of the tibia's frontal-plane moment balance. Pure
numpy / one plant-free helper each; these fail if a frame or a sign is wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.math import RigidTransform, RotationMatrix

from knee_drake.model import patellofemoral as pf
from knee_drake.data.anatomy import load_anatomy
from knee_drake.model import frontal_balance as fb

DATA = pf.load_patellofemoral(load_anatomy("lenhart2015").folder)


def _flexed(beta):
    """Patella flexed by beta about the femoral medial-lateral axis, in the knee-flexion sense
    (rotation about -z of the right knee: the superior pole tips anteriorly)."""
    return RotationMatrix.MakeZRotation(-beta)


def test_joint_angles_are_the_bull_jcs():
    """Flexion about the femoral ML axis, rotation about the floating axis, tilt about the patellar long
    axis, each with the documented sign (intrinsic sequence flexion -> rotation -> tilt)."""
    beta, rot, tilt = math.radians(60.0), math.radians(5.0), math.radians(3.0)
    R_flex = _flexed(beta)
    # Floating axis = patellar anterior-posterior axis after flexion (perpendicular to femoral z and the
    # patella's long axis); + medial rotation = the inferior pole moves medially (-z).
    floating = R_flex.matrix() @ np.array([1.0, 0.0, 0.0])
    R_rot = RotationMatrix(_axis_angle(floating, rot)) @ R_flex
    long_axis = R_rot.matrix() @ np.array([0.0, 1.0, 0.0])
    R = RotationMatrix(_axis_angle(long_axis, tilt)) @ R_rot
    rpy, _ = pf._joint_coordinates(DATA, R.matrix(), DATA.placement_m)
    tilt_j, rot_j, flex_j = rpy
    assert math.degrees(flex_j) == pytest.approx(60.0, abs=1e-9)
    assert abs(math.degrees(rot_j)) == pytest.approx(5.0, abs=1e-9)
    assert abs(math.degrees(tilt_j)) == pytest.approx(3.0, abs=1e-9)
    # Sign of rotation: inferior pole (-long axis) moves medially for + medial rotation.
    inferior = R_rot.matrix() @ np.array([0.0, -1.0, 0.0])
    assert (inferior[2] < 0.0) == (rot_j > 0.0)
    # Sign of tilt: + medial tilt turns the anterior surface medially.
    anterior = R.matrix() @ np.array([1.0, 0.0, 0.0])
    anterior_before = R_rot.matrix() @ np.array([1.0, 0.0, 0.0])
    assert ((anterior - anterior_before)[2] < 0.0) == (tilt_j > 0.0)


def _axis_angle(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


@pytest.mark.parametrize("beta_deg", [0.0, 30.0, 70.0])
def test_jcs_translations_follow_the_patellar_axes(beta_deg):
    """A displacement along the patella's own long axis is 'proximal', along its posterior direction
    'posterior', along femoral +z 'lateral' - whatever the patellar flexion; the femur-axes reading
    differs as soon as the patella is flexed."""
    R = _flexed(math.radians(beta_deg))
    p0 = np.array([0.03, -0.02, 0.004])
    base = pf.patellar_jcs_translations(RigidTransform(R, p0))[0]
    long_axis = R.matrix() @ np.array([0.0, 1.0, 0.0])
    posterior = R.matrix() @ np.array([-1.0, 0.0, 0.0])
    for move, expect in ((0.005 * long_axis, [0.0, 0.0, 0.005]), (0.004 * posterior, [0.0, -0.004, 0.0]),
                         (np.array([0.0, 0.0, 0.003]), [0.003, 0.0, 0.0])):
        s = pf.patellar_jcs_translations(RigidTransform(R, p0 + move))[0] - base
        assert s == pytest.approx(expect, abs=1e-12)


def test_frontal_moment_sign_is_varus_for_a_medial_pull():
    """A proximal pull on the medial side of a right tibia (z < 0) is a varus moment (+) about the
    anterior axis, i.e. it is balanced by medial compression; a pull on the lateral side is valgus."""
    u = np.array([[1.0, 0.0, 0.0]])
    O = np.zeros((1, 3))
    up = np.array([[0.0, 100.0, 0.0]])
    assert fb._moment_about(u, O, np.array([[0.0, 0.0, -0.02]]), up)[0] == pytest.approx(2.0)
    assert fb._moment_about(u, O, np.array([[0.0, 0.0, 0.02]]), up)[0] == pytest.approx(-2.0)
    # and medial compression (a push distally at z < 0) is valgus: it balances the medial pull.
    assert fb._moment_about(u, O, np.array([[0.0, 0.0, -0.02]]), -up)[0] == pytest.approx(-2.0)


def test_group_moments_sum_their_bundles():
    bal = {f"moment_{b}_N_m": np.full(2, i + 1.0) for i, b in enumerate(("aMCL", "dMCL", "oMCL", "LCL"))}
    g = fb.group_moments(bal)
    assert g["MCL"] == pytest.approx([6.0, 6.0]) and g["LCL"] == pytest.approx([4.0, 4.0])


def test_readings_of_a_patella_climbing_the_groove():
    """A patella rolling on a circular groove (centre c, radius r) from 70° to 10° of flexion with its
    plate normal radial: in femoral axes it moves anteriorly and proximally; in the JCS with the origin
    at the groove's centre it does not translate at all; with the origin at a knee centre posterior-
    distal of c it moves anteriorly (away from the origin) along the floating axis; on the release's
    patellar axes it moves proximally and posteriorly. The readings differ in sign: the report must
    say which one it uses."""
    c, r = np.array([0.0136, 0.0102, 0.0]), 0.03

    def pose(beta_deg):
        b = math.radians(beta_deg)
        R = _flexed(b)
        return RigidTransform(R, c + r * (R.matrix() @ np.array([1.0, 0.0, 0.0])))

    X = [pose(b) for b in (70.0, 40.0, 10.0)]
    femur = X[-1].translation() - X[0].translation()
    assert femur[0] > 0.0 and femur[1] > 0.0  # anterior, proximal
    at_c = pf.patellar_jcs_translations(X, p_F_origin_m=c)
    assert at_c[-1] - at_c[0] == pytest.approx([0.0, 0.0, 0.0], abs=1e-12)
    at_o = pf.patellar_jcs_translations(X)  # femur origin, posterior-distal of c
    assert at_o[-1, 1] - at_o[0, 1] > 0.0  # anterior along the floating axis
    rel = pf.patellar_release_axes_translations(X, 0)
    assert rel[-1, 1] > 0.0 and rel[-1, 0] < 0.0  # proximal and posterior on the release's axes
