"""Tests of the Grood & Suntay angles and reference-point translations."""

import numpy as np
import pytest
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from knee_drake.errors import KneeDrakeError
from knee_drake.model.kinematics import (JCS_AXES, JCS_FRAME_ROTATION, R_from_jcs, jcs_angles,
                                   jcs_translations, reference_point_translation)

DISTAL = np.array([0.0, -0.3, 0.0])    # a point on the distal tibia (m, tibia frame)
ANTERIOR = np.array([0.05, 0.0, 0.0])  # a point anterior on the tibial axis


def _rodrigues(axis, angle):
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def test_jcs_rotation_is_proper_and_matches_axes():
    R = JCS_FRAME_ROTATION.matrix()
    assert np.allclose(R, JCS_AXES)
    assert np.isclose(np.linalg.det(R), 1.0)
    assert np.allclose(R[:, 0], [0, 1, 0])   # x_J = tibial long axis (+y)
    assert np.allclose(R[:, 1], [1, 0, 0])   # y_J = anterior (+x)
    assert np.allclose(R[:, 2], [0, 0, -1])  # z_J = medial (-z)


def test_identity_is_zero():
    assert np.allclose(jcs_angles(np.eye(3)), 0.0)


def test_pure_flexion():
    R = _rodrigues([0, 0, -1], np.radians(30))
    assert np.allclose(np.degrees(jcs_angles(R)), [30, 0, 0])
    distal = R @ DISTAL
    assert distal[0] < -0.1  # posterior
    assert np.allclose(R_from_jcs(np.radians(30), 0, 0), R)


def test_pure_internal_rotation_turns_anterior_tibia_medially():
    R = _rodrigues([0, 1, 0], np.radians(20))
    assert np.allclose(np.degrees(jcs_angles(R)), [0, 0, 20])
    assert (R @ ANTERIOR)[2] < 0  # medial is -z for a right knee


def test_pure_adduction_moves_distal_tibia_medially():
    R = _rodrigues([1, 0, 0], np.radians(10))
    assert np.allclose(np.degrees(jcs_angles(R)), [0, 10, 0])
    assert (R @ DISTAL)[2] < 0
    # same sign when combined with 90 deg flexion: the floating axis carries it
    R2 = R_from_jcs(np.radians(90), np.radians(10), 0.0)
    assert np.allclose(np.degrees(jcs_angles(R2)), [90, 10, 0])


def test_internal_rotation_is_about_tibial_axis_after_flexion():
    R = R_from_jcs(np.radians(60), 0.0, np.radians(15))
    # the tibial long axis (+y_T) is unchanged by the internal rotation
    R0 = R_from_jcs(np.radians(60), 0.0, 0.0)
    assert np.allclose(R @ [0, 1, 0], R0 @ [0, 1, 0])


def test_round_trip_random():
    rng = np.random.default_rng(0)
    n = 500
    ang = np.column_stack([rng.uniform(0, np.radians(120), n),
                           rng.uniform(-np.radians(30), np.radians(30), n),
                           rng.uniform(-np.radians(45), np.radians(45), n)])
    R = R_from_jcs(ang[:, 0], ang[:, 1], ang[:, 2])
    assert R.shape == (n, 3, 3)
    assert np.allclose(np.linalg.det(R), 1.0)
    assert np.allclose(jcs_angles(R), ang, atol=1e-12)
    # list-of-RotationMatrix input
    assert np.allclose(jcs_angles([RotationMatrix(r) for r in R[:5]]), ang[:5])


def test_hinge_moves_reference_point_posterior_and_proximal():
    c = np.array([0.004, 0.006, 0.0])          # condyle-centre axis point
    p_ref = c + np.array([0.0, -0.030, 0.0])   # 30 mm below the axis
    poses = []
    for deg in (0, 45, 90):
        R = R_from_jcs(np.radians(deg), 0, 0)
        poses.append(RigidTransform(RotationMatrix(R), c - R @ c))  # rotation about c
    t = reference_point_translation(poses, p_ref)
    assert np.allclose(t[0], 0.0)
    assert np.allclose(t[2], [-0.030, 0.030, 0.0], atol=1e-12)  # posterior 30, proximal 30
    # array input gives the same
    R = np.array([X.rotation().matrix() for X in poses])
    p = np.array([X.translation() for X in poses])
    assert np.allclose(reference_point_translation((R, p), p_ref, p_ref), t)


def test_translation_medial_column_sign():
    X = RigidTransform(RotationMatrix(), [0.0, 0.0, -0.002])  # tibia moves 2 mm medially
    t = reference_point_translation([X], [0.0, -0.02, 0.0])
    assert np.allclose(t, [[0.0, 0.0, 0.002]])


def test_left_knee_mirror_flips_adduction_and_internal():
    M = np.diag([1.0, 1.0, -1.0])
    R = R_from_jcs(np.radians(40), np.radians(5), np.radians(12))
    ang = jcs_angles(M @ R @ M)
    assert np.allclose(np.degrees(ang), [40, -5, -12])


def test_jcs_translations_pure_translation():
    X = RigidTransform(RotationMatrix(), [0.003, -0.001, -0.002])
    s = jcs_translations([X])
    assert np.allclose(s, [[0.002, 0.003, -0.001]])  # medial, anterior, superior


def test_bad_shape():
    with pytest.raises(KneeDrakeError):
        jcs_angles(np.zeros((2, 2)))
    with pytest.raises(KneeDrakeError):
        reference_point_translation("nope", [0, 0, 0])


def test_rpy_floating_joint_reports_jcs_angles():
    from pydrake.multibody.plant import MultibodyPlant
    from pydrake.multibody.tree import FixedOffsetFrame, RpyFloatingJoint, SpatialInertia, UnitInertia

    plant = MultibodyPlant(0.0)
    inertia = SpatialInertia(1.0, np.zeros(3), UnitInertia.SolidSphere(0.05))
    femur = plant.AddRigidBody("femur", inertia)
    tibia = plant.AddRigidBody("tibia", inertia)
    plant.WeldFrames(plant.world_frame(), femur.body_frame(),
                     RigidTransform(RotationMatrix(RollPitchYaw(0.3, -0.2, 1.1)), [0.1, 0.2, 0.3]))
    X_J = RigidTransform(JCS_FRAME_ROTATION, np.zeros(3))
    F = plant.AddFrame(FixedOffsetFrame("knee_F", femur.body_frame(), X_J))
    T = plant.AddFrame(FixedOffsetFrame("knee_T", tibia.body_frame(), X_J))
    joint = plant.AddJoint(RpyFloatingJoint("knee", F, T))
    plant.Finalize()
    context = plant.CreateDefaultContext()
    flex, add, internal = np.radians([70.0, -6.0, 18.0])
    joint.set_angles(context, [internal, add, flex])
    X_FT = plant.CalcRelativeTransform(context, femur.body_frame(), tibia.body_frame())
    assert np.allclose(X_FT.rotation().matrix(), R_from_jcs(flex, add, internal), atol=1e-12)
    assert np.allclose(jcs_angles(X_FT), [flex, add, internal], atol=1e-12)
    # and the other way: a pose built by R_from_jcs read back by the joint
    R = R_from_jcs(np.radians(35), np.radians(4), np.radians(-10))
    joint.SetPose(context, RigidTransform(RotationMatrix(JCS_AXES.T @ R @ JCS_AXES), np.zeros(3)))
    assert np.allclose(joint.get_angles(context), np.radians([-10, 4, 35]), atol=1e-12)
