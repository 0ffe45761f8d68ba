"""OpenSim-JAM's knee coordinates: lenhart2015.osim's CustomJoint ``knee_r`` (femur_distal_r ->
tibia_proximal_r, no offset frames) as a pure map from the femur->tibia pose and back.

The joint's SpatialTransform (lenhart2015.osim): rotation1 knee_flex_r about z with coefficient
-1, rotation2 knee_add_r about x, rotation3 knee_rot_r about y (successive, body-fixed), then
knee_tx_r / knee_ty_r / knee_tz_r along the femur_distal_r axes x / y / z. So
R_FT = Rz(-flex) Rx(add) Ry(rot) and p_FT = (tx, ty, tz). Checked against OpenSim 4.6
(tests/test_jam_coordinates.py). Our lenhart2015 femur and tibia body frames are those two
frames (sdf/lenhart2015/ligament_fibres.csv p1_frame / pN_frame). Angles in rad, lengths in m."""

from __future__ import annotations

import numpy as np

#: The knee_r coordinates, in the order of :func:`knee_r_coordinates`' columns.
KNEE_R_COORDINATES = ("knee_flex_r", "knee_add_r", "knee_rot_r", "knee_tx_r", "knee_ty_r", "knee_tz_r")


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def _rz(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def knee_r_pose(flex, add, rot, tx, ty, tz) -> tuple[np.ndarray, np.ndarray]:
    """The femur->tibia pose (R 3x3, p (3,) m) at knee_r coordinates (rad, m)."""
    return _rz(-flex) @ _rx(add) @ _ry(rot), np.array([tx, ty, tz], dtype=float)


def knee_r_coordinates(R_FT, p_FT) -> np.ndarray:
    """knee_r coordinates (flex, add, rot rad; tx, ty, tz m) of femur->tibia poses: ``R_FT``
    (3x3 or (n,3,3)), ``p_FT`` ((3,) or (n,3), m, the tibia origin in the femur frame). Returns (6,)
    or (n,6). Unique for |add| < 90°."""
    R = np.asarray(R_FT, dtype=float)
    p = np.asarray(p_FT, dtype=float)
    single = R.ndim == 2
    R, p = R.reshape(-1, 3, 3), p.reshape(-1, 3)
    # M = Rz(c) Rx(a) Ry(r): Rz leaves the third row of Rx(a) Ry(r) = (-cos a sin r, sin a, cos a cos r);
    # the second column is Rz(c) (0, cos a, sin a).
    add = np.arcsin(np.clip(R[:, 2, 1], -1.0, 1.0))
    rot = np.arctan2(-R[:, 2, 0], R[:, 2, 2])
    flex = -np.arctan2(-R[:, 0, 1], R[:, 1, 1])
    out = np.column_stack([flex, add, rot, p])
    return out[0] if single else out
