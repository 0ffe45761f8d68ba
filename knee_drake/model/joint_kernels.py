"""Small numba helpers shared by the compiled force kernels (systems/ligament_kernel,
systems/tendon_kernel, systems/loading): 3-vector and 3x3 products written out by hand (numba's
``@`` calls BLAS, microseconds for 3x3) and the knee joint's pose from its six coordinates in the
plant's state vector. SI units (m, rad)."""

from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["cross3", "mm", "mtv", "mv", "rpy_matrix", "tibia_pose_in_femur"]


@numba.njit(cache=True)
def mv(R, v):
    """R v for a 3x3 R."""
    return np.array([R[0, 0] * v[0] + R[0, 1] * v[1] + R[0, 2] * v[2],
                     R[1, 0] * v[0] + R[1, 1] * v[1] + R[1, 2] * v[2],
                     R[2, 0] * v[0] + R[2, 1] * v[1] + R[2, 2] * v[2]])


@numba.njit(cache=True)
def mtv(R, v):
    """R^T v for a 3x3 R."""
    return np.array([R[0, 0] * v[0] + R[1, 0] * v[1] + R[2, 0] * v[2],
                     R[0, 1] * v[0] + R[1, 1] * v[1] + R[2, 1] * v[2],
                     R[0, 2] * v[0] + R[1, 2] * v[1] + R[2, 2] * v[2]])


@numba.njit(cache=True)
def mm(A, B):
    """A B for 3x3 A, B."""
    C = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            C[i, j] = A[i, 0] * B[0, j] + A[i, 1] * B[1, j] + A[i, 2] * B[2, j]
    return C


@numba.njit(cache=True)
def cross3(a, b):
    """a x b for 3-vectors."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


@numba.njit(cache=True)
def rpy_matrix(r_, p_, y_):
    """Drake's RollPitchYaw rotation R = Rz(y) Ry(p) Rx(r) (angles in rad)."""
    cr, sr, cp, sp, cy, sy = math.cos(r_), math.sin(r_), math.cos(p_), math.sin(p_), math.cos(y_), math.sin(y_)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


@numba.njit(cache=True)
def tibia_pose_in_femur(x, q0, RJ):
    """(R_FT (3,3), p_FT (3) m): the tibia body's pose in the femur body's frame from the knee
    joint's six positions ``x[q0:q0+6]`` (an RpyFloatingJoint whose frames are both rotated by
    ``RJ`` from their bodies, no offset): R_FT = RJ M RJ^T with M the joint's roll-pitch-yaw
    rotation, p_FT = RJ x[q0+3:q0+6]."""
    R = mm(mm(RJ, rpy_matrix(x[q0], x[q0 + 1], x[q0 + 2])), RJ.T)
    t = mv(RJ, x[q0 + 3:q0 + 6])
    return R, t
