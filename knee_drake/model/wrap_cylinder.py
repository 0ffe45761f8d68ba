"""Cylindrical wrap surface of the Lenhart 2015 knee: the exact shortest path of a ligament line
around a cylinder (pure numpy, SI: m, rad).

Lenhart et al. 2015 (OpenSim-JAM ``lenhart2015.osim``) wrap the eight posterior-capsule fibres
(pCAP1-8) over the cylinder ``Capsule_r`` fixed to ``femur_distal_r``. On a cylinder the shortest
path between two points outside it is a helix between two straight tangents: unrolled, it is a
straight line, so in the plane normal to the axis it is the 2D wrap (tangent, arc, tangent) and
the axial coordinate varies linearly with the 2D length. The numbers below are copied from the
.osim (``WrapCylinder`` translation, ``xyz_body_rotation``, ``radius``, ``length``; Apache-2.0,
see ``sdf/lenhart2015/LICENSE``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.model.wrap_ellipsoid import LENHART_WRAP_ELLIPSOIDS, LENHART_WRAPPED_GROUPS, _rot_xyz_body

__all__ = ["Cylinder", "cylinder_wrap_path", "LENHART_WRAP_CYLINDERS", "LENHART_WRAP_OBJECTS",
           "LENHART_ALL_WRAPPED_GROUPS"]


@dataclass(frozen=True)
class Cylinder:
    """A cylinder fixed to a body: centre ``centre_m`` (m), axes ``R`` (columns = the cylinder's
    local axes in the body frame; its axis is local z), radius ``radius_m`` and length
    ``length_m`` (m; the wrap treats it as infinite, as Lenhart's 0.5 m cylinder is for a knee)."""

    name: str
    body: str
    centre_m: np.ndarray
    R: np.ndarray
    radius_m: float
    length_m: float

    @classmethod
    def from_opensim(cls, name, body, translation_m, xyz_body_rotation_rad, radius_m, length_m):
        """From the fields of an OpenSim ``WrapCylinder`` (m, rad, m, m)."""
        if not radius_m > 0 or not length_m > 0:
            raise KneeDrakeError(f"cylinder {name}: radius and length must be positive, got {radius_m}, {length_m}")
        return cls(name, body, np.asarray(translation_m, float), _rot_xyz_body(xyz_body_rotation_rad),
                   float(radius_m), float(length_m))

    def to_local(self, p_body_m) -> np.ndarray:
        """Points (…,3) from the body frame to the cylinder's frame (m; z along the axis)."""
        return (np.asarray(p_body_m, float) - self.centre_m) @ self.R

    def wrap(self, p_from_body_m, p_to_body_m, hint=None):
        """:func:`cylinder_wrap_path` on this cylinder (the interface Ellipsoid.wrap shares)."""
        return cylinder_wrap_path(self, p_from_body_m, p_to_body_m, hint)


def _arc_side(p2, q2, r, side):
    """2D wrap from p2 to q2 round the circle of radius r about the origin, going counter-clockwise
    (side = +1) or clockwise (-1): (tangent angle at the p end, at the q end, arc angle (rad))."""
    ap, aq = np.arctan2(p2[1], p2[0]), np.arctan2(q2[1], q2[0])
    bp, bq = np.arccos(r / np.linalg.norm(p2)), np.arccos(r / np.linalg.norm(q2))
    th1, th2 = ap + side * bp, aq - side * bq
    return th1, th2, np.mod(side * (th2 - th1), 2.0 * np.pi)


def cylinder_wrap_path(cylinder: Cylinder, p_from_body_m, p_to_body_m, hint=None):
    """Shortest path from ``p_from`` to ``p_to`` (body frame of the cylinder, m) outside the cylinder.

    Returns ``(length_m, t1_body_m, t2_body_m, side)`` like :func:`knee_drake.model.wrap_ellipsoid.wrap_path`:
    the path length, the tangent point reached first from ``p_from`` and the one left towards
    ``p_to`` (body frame), and the side wrapped (+1 counter-clockwise about the local z axis, -1
    clockwise; the closed form needs no search, so ``hint`` is accepted and ignored). As in OpenSim
    the path wraps only when the straight segment passes through the cylinder (its projection on
    the plane normal to the axis cuts the circle), on the side with the shorter path (quadrant
    "all"); otherwise, or when an end point lies inside the cylinder, it is the segment:
    (straight length, p_to, p_to, 0.0).
    """
    P_b = np.asarray(p_from_body_m, float)
    Q_b = np.asarray(p_to_body_m, float)
    straight = float(np.linalg.norm(Q_b - P_b))
    P, Q = cylinder.to_local(P_b), cylinder.to_local(Q_b)
    r = cylinder.radius_m
    p2, q2 = P[:2], Q[:2]
    d2 = q2 - p2
    s = 0.0 if d2 @ d2 == 0.0 else float(np.clip(-(p2 @ d2) / (d2 @ d2), 0.0, 1.0))
    if np.linalg.norm(p2) <= r or np.linalg.norm(q2) <= r or np.linalg.norm(p2 + s * d2) >= r:
        return straight, Q_b.copy(), Q_b.copy(), 0.0
    lp = np.sqrt(p2 @ p2 - r * r)  # 2D tangent lengths
    lq = np.sqrt(q2 @ q2 - r * r)
    # the shorter of the two sides (counter-clockwise first on a tie)
    th1, th2, arc, side = min((_arc_side(p2, q2, r, sd) + (sd,) for sd in (1.0, -1.0)), key=lambda c: c[2])
    flat = lp + r * arc + lq  # unrolled 2D length; z varies linearly along it
    dz = Q[2] - P[2]
    t1 = np.array([r * np.cos(th1), r * np.sin(th1), P[2] + dz * lp / flat])
    t2 = np.array([r * np.cos(th2), r * np.sin(th2), P[2] + dz * (lp + r * arc) / flat])
    to_body = lambda x: cylinder.centre_m + cylinder.R @ x  # noqa: E731
    return float(np.hypot(flat, dz)), to_body(t1), to_body(t2), side


# The posterior-capsule wrap cylinder of lenhart2015.osim, body femur_distal_r.
LENHART_WRAP_CYLINDERS = {
    "Capsule_r": Cylinder.from_opensim("Capsule_r", "femur", (-0.004, -0.003, 0.0),
                                       (-0.0299066, 0.02, 0.331613), 0.018, 0.5),
}
# Every Lenhart wrap object of the tibiofemoral fibres, and which fibre groups wrap which
# (``knee.ligaments.wrapping: lenhart_all``; lenhart_ellipsoids keeps the MCL ones only).
LENHART_WRAP_OBJECTS = {**LENHART_WRAP_ELLIPSOIDS, **LENHART_WRAP_CYLINDERS}
LENHART_ALL_WRAPPED_GROUPS = {**LENHART_WRAPPED_GROUPS, "pCAP": "Capsule_r"}
