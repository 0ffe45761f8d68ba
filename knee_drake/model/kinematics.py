"""Grood & Suntay joint-coordinate-system (JCS) angles and reference-point translations
of the tibia relative to the femur (pure numpy, SI: m, rad).

Frames (right knee, Lenhart 2015): femur F = ``femur_distal_r``, tibia T =
``tibia_proximal_r``; +x anterior, +y superior, +z lateral; F and T coincide at 0°.

JCS joint frame J (same for the femur-side and tibia-side frames), axes in Lenhart
coordinates: x_J = +y (tibial long axis), y_J = +x (anterior), z_J = −z (medial). With
``R_J`` = ``JCS_FRAME_ROTATION`` (columns = those axes)::

    R_FT = R_J · Rz(flexion) · Ry(adduction) · Rx(internal) · R_J^T

i.e. an intrinsic z–y'–x'' (yaw–pitch–roll) sequence: flexion about the femoral medial
axis (−z_F), adduction about the floating axis, internal rotation about the tibial long
axis (+y_T). This is exactly what an ``RpyFloatingJoint`` with both joint frames oriented
by ``R_J`` reports: ``get_angles()`` = [roll, pitch, yaw] = [internal, adduction, flexion].
(R_J is symmetric and its own inverse, so R_J^T · M · R_J gives the same matrix.)

Signs (MISSION.md §5): + flexion moves the distal tibia posterior (−x); + adduction
(varus) moves the distal tibia medially (−z); + internal rotation turns the anterior
tibia medially (−z).
"""

from __future__ import annotations

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from knee_drake.errors import KneeDrakeError

__all__ = [
    "JCS_AXES",
    "JCS_FRAME_ROTATION",
    "jcs_angles",
    "R_from_jcs",
    "reference_point_translation",
    "jcs_translations",
    "poses_to_arrays",
]

#: Columns = JCS joint-frame axes x, y, z expressed in the Lenhart femur/tibia frames.
JCS_AXES = np.array([[0.0, 1.0, 0.0],
                     [1.0, 0.0, 0.0],
                     [0.0, 0.0, -1.0]])
#: ``RotationMatrix`` R_J for the joint frames of an ``RpyFloatingJoint`` femur→tibia.
JCS_FRAME_ROTATION = RotationMatrix(JCS_AXES)
#: Indices of the JCS coordinates within the femur→tibia joint's 6 positions / velocities.
#: positions q = [internal, adduction, flexion, tx, ty, tz] (rpy angles, then translation in the
#: joint frame); velocities v = [w_x, w_y, w_z, v_x, v_y, v_z] in the femoral joint frame, so a
#: generalized force on v[2] is a torque about the femoral medial (flexion) axis.
IDX_INTERNAL, IDX_ADDUCTION, IDX_FLEXION = 0, 1, 2


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, -s, z], -1), np.stack([s, c, z], -1), np.stack([z, z, o], -1)], -2)


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([c, z, s], -1), np.stack([z, o, z], -1), np.stack([-s, z, c], -1)], -2)


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    z, o = np.zeros_like(c), np.ones_like(c)
    return np.stack([np.stack([o, z, z], -1), np.stack([z, c, -s], -1), np.stack([z, s, c], -1)], -2)


def _as_matrices(R_FT) -> tuple[np.ndarray, bool]:
    """(n,3,3) array from a RotationMatrix, RigidTransform, (3,3) or (n,3,3) input."""
    if isinstance(R_FT, RigidTransform):
        R_FT = R_FT.rotation()
    if isinstance(R_FT, RotationMatrix):
        R_FT = R_FT.matrix()
    if isinstance(R_FT, (list, tuple)) and R_FT and isinstance(R_FT[0], (RigidTransform, RotationMatrix)):
        R_FT = np.array([(x.rotation() if isinstance(x, RigidTransform) else x).matrix() for x in R_FT])
    R = np.asarray(R_FT, dtype=float)
    if R.shape == (3, 3):
        return R[None], True
    if R.ndim != 3 or R.shape[1:] != (3, 3):
        raise KneeDrakeError(f"jcs_angles: expected a rotation (3,3) or (n,3,3), got shape {R.shape}")
    return R, False


def jcs_angles(R_FT) -> np.ndarray:
    """Grood & Suntay angles [flexion, adduction, internal] (rad) of the tibia in the femur.

    ``R_FT``: orientation of the tibia frame in the femur frame — a (3,3) array,
    ``RotationMatrix``/``RigidTransform``, a list of them, or an (n,3,3) array. Returns
    shape (3,) for one pose, (n,3) for many. Adduction is in [−90°, 90°]; flexion and
    internal rotation in (−180°, 180°].
    """
    R, single = _as_matrices(R_FT)
    M = JCS_AXES.T @ R @ JCS_AXES  # rotation in joint coordinates = Rz(f) Ry(a) Rx(i)
    flexion = np.arctan2(M[:, 1, 0], M[:, 0, 0])
    adduction = np.arcsin(np.clip(-M[:, 2, 0], -1.0, 1.0))
    internal = np.arctan2(M[:, 2, 1], M[:, 2, 2])
    out = np.stack([flexion, adduction, internal], axis=-1)
    return out[0] if single else out


def R_from_jcs(flexion, adduction, internal) -> np.ndarray:
    """Tibia-in-femur rotation R_FT (3,3) — or (n,3,3) for array inputs — from the
    Grood & Suntay angles (rad). Inverse of :func:`jcs_angles`."""
    f, a, i = np.broadcast_arrays(*(np.asarray(x, dtype=float) for x in (flexion, adduction, internal)))
    M = _rz(f) @ _ry(a) @ _rx(i)
    return JCS_AXES @ M @ JCS_AXES.T


def poses_to_arrays(X_FT) -> tuple[np.ndarray, np.ndarray]:
    """(R (n,3,3), p (n,3)) from a list of RigidTransforms, one RigidTransform, or an
    (R, p) pair of arrays (p in m)."""
    if isinstance(X_FT, RigidTransform):
        X_FT = [X_FT]
    if isinstance(X_FT, (list, tuple)) and len(X_FT) > 0 and isinstance(X_FT[0], RigidTransform):
        R = np.array([X.rotation().matrix() for X in X_FT])
        p = np.array([X.translation() for X in X_FT])
        return R, p
    if isinstance(X_FT, (list, tuple)) and len(X_FT) == 2:
        R = np.asarray(X_FT[0], dtype=float)
        p = np.asarray(X_FT[1], dtype=float)
        if R.shape == (3, 3):
            R, p = R[None], p.reshape(1, 3)
        if R.ndim == 3 and R.shape[1:] == (3, 3) and p.shape == (R.shape[0], 3):
            return R, p
    raise KneeDrakeError("poses: expected a list of RigidTransform or an (R (n,3,3), p (n,3)) pair")


def reference_point_translation(X_FT, p_T_ref_m, p_F_ref0_m=None) -> np.ndarray:
    """Displacement (m) of a tibial reference point from its 0° position, on femur axes.

    ``X_FT``: tibia poses in the femur frame (see :func:`poses_to_arrays`).
    ``p_T_ref_m``: the point in the tibia frame (the tibial pACL attachment).
    ``p_F_ref0_m``: its 0° position in the femur frame (default: ``p_T_ref_m``, since
    F and T coincide at the reference pose). Returns (n,3) columns
    [anterior (+x_F), proximal (+y_F), medial (−z_F)].
    """
    R, p = poses_to_arrays(X_FT)
    p_T = np.asarray(p_T_ref_m, dtype=float).reshape(3)
    p0 = p_T if p_F_ref0_m is None else np.asarray(p_F_ref0_m, dtype=float).reshape(3)
    d = p + R @ p_T - p0
    return d * np.array([1.0, 1.0, -1.0])


def jcs_translations(X_FT, p_F_origin_m=(0.0, 0.0, 0.0), p_T_origin_m=(0.0, 0.0, 0.0)) -> np.ndarray:
    """Grood & Suntay translations (m): coefficients (S1, S2, S3) of the vector from a
    femoral origin to a tibial origin written as S1 e1 + S2 e2 + S3 e3, with e1 the
    femoral medial axis (−z_F), e3 the tibial long axis (+y_T) and e2 = e1 × e3 the
    floating axis (anterior at 0°). Returns (n,3) [medial, anterior, superior (+ =
    tibia moves proximally along its own axis)]. Origins in their own body frames (m).
    """
    R, p = poses_to_arrays(X_FT)
    d = p + R @ np.asarray(p_T_origin_m, float).reshape(3) - np.asarray(p_F_origin_m, float).reshape(3)
    e1 = np.broadcast_to(np.array([0.0, 0.0, -1.0]), d.shape)
    e3 = R @ np.array([0.0, 1.0, 0.0])
    e2 = np.cross(e1, e3)
    norm = np.linalg.norm(e2, axis=1, keepdims=True)
    if np.any(norm < 1e-9):
        raise KneeDrakeError("jcs_translations: tibial axis parallel to the femoral axis (gimbal lock)")
    e2 = e2 / norm
    basis = np.stack([e1, e2, e3], axis=-1)  # columns e1, e2, e3
    return np.linalg.solve(basis, d[..., None])[..., 0]
