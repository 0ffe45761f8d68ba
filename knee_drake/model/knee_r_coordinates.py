"""lenhart2015.osim's knee_r and pf_r CustomJoint coordinates from a femur->tibia (or femur->patella)
pose and back (pure numpy, SI: rad, m).

Why: OpenSim-JAM reports its runs in these coordinates (knee_flex_r, knee_add_r, knee_rot_r,
knee_tx_r, knee_ty_r, knee_tz_r; pf_flex_r, pf_rot_r, pf_tilt_r, pf_tx_r, pf_ty_r, pf_tz_r), so our
runs are compared with JAM's in JAM's own coordinates, not through a second angle convention.

The map is read from the model file's SpatialTransform (``sdf/lenhart2015/right_leg_muscles.yaml``,
the .osim's joints as ``tools/derive_lenhart_muscles.py`` wrote them): parent frame femur_distal_r,
child tibia_proximal_r (patella_r), no offset frames; R = R(a1, c1 q1) R(a2, c2 q2) R(a3, c3 q3)
body-fixed about the three rotation axes in their order (knee_r: z with c = -1, x, y), the
translation p = sum of q_i t_i along the translation axes in the parent frame (knee_r: x, y, z), so
knee_t*_r are the child origin in femur_distal_r. The inverse is the Tait-Bryan decomposition of
that axis order. ``tests/test_knee_r_coordinates.py`` checks both against OpenSim 4.6.

For knee_r this sequence (-z, x, y) is the Grood-Suntay one of :mod:`knee_drake.model.kinematics`
(flexion about the femoral medial axis, adduction about the floating axis, internal rotation about
the tibial long axis): knee_rot_r equals our internal rotation and knee_add_r our adduction.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.model.lenhart_leg import load_leg_data, rot_axis

__all__ = ["JOINT_NAMES", "joint_axes", "joint_coordinates", "joint_pose"]

#: The two CustomJoints this module maps (parent femur_distal_r).
JOINT_NAMES = ("knee_r", "pf_r")


@lru_cache(maxsize=4)
def joint_axes(joint: str) -> tuple:
    """((rotation axis index, coordinate, coefficient, offset) x 3, (translation axis index,
    coordinate, coefficient, offset) x 3) of ``joint`` (knee_r or pf_r) as the model file states
    them. Raises KneeDrakeError if the joint is not of the form this module inverts (unit
    coordinate axes, each rotation a linear function of its own coordinate, offset-free frames)."""
    if joint not in JOINT_NAMES:
        raise KneeDrakeError(f"knee_r coordinates: joint {joint!r} is not one of {', '.join(JOINT_NAMES)}")
    spec = next((j for j in load_leg_data()["joints"] if j["name"] == joint), None)
    if spec is None:
        raise KneeDrakeError(f"knee_r coordinates: joint {joint!r} not in the Lenhart leg data")
    for side in ("parent", "child"):
        if any(spec[side]["translation_m"]) or any(spec[side]["orientation_xyz_body_rad"]):
            raise KneeDrakeError(f"{joint}: {side} offset frame is not the identity; not handled here")
    rot, trans = [], []
    for ta in spec["transform_axes"]:
        axis = np.asarray(ta["axis"], float)
        idx = int(np.argmax(np.abs(axis)))
        if "linear" not in ta or not np.allclose(axis, np.eye(3)[idx]):
            raise KneeDrakeError(f"{joint}: transform axis {ta['name']} must be a unit +x/+y/+z axis of a "
                                 f"linear function, got {ta}")
        entry = (idx, ta["coordinate"], float(ta["linear"][0]), float(ta["linear"][1]))
        (rot if ta["name"].startswith("rotation") else trans).append(entry)
    if sorted(r[0] for r in rot) != [0, 1, 2] or sorted(t[0] for t in trans) != [0, 1, 2]:
        raise KneeDrakeError(f"{joint}: rotation and translation axes must each be x, y, z in some order")
    return tuple(rot), tuple(trans)


def joint_pose(joint: str, coordinates: dict) -> tuple[np.ndarray, np.ndarray]:
    """(R (3,3), p (3,) m) of the child frame in femur_distal_r for ``coordinates`` {name: rad or m}
    of ``joint`` (missing ones are 0)."""
    rot, trans = joint_axes(joint)
    R = np.eye(3)
    for idx, name, c, b in rot:
        R = R @ rot_axis(np.eye(3)[idx], c * float(coordinates.get(name, 0.0)) + b)
    p = np.zeros(3)
    for idx, name, c, b in trans:
        p[idx] += c * float(coordinates.get(name, 0.0)) + b
    return R, p


def joint_coordinates(joint: str, R, p) -> dict:
    """The coordinates {name: value (rad, m)} of ``joint`` for the child pose R (3,3) or (n,3,3), p (3,)
    or (n,3) m in femur_distal_r; arrays for many poses. Inverse of :func:`joint_pose` (the middle
    angle within ±90°)."""
    rot, trans = joint_axes(joint)
    R = np.asarray(R, float)
    p = np.asarray(p, float)
    i, j, k = (r[0] for r in rot)
    eps = 1.0 if (i, j, k) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0  # parity of the axis order
    v2 = np.arcsin(np.clip(eps * R[..., i, k], -1.0, 1.0))
    v1 = np.arctan2(-eps * R[..., j, k], R[..., k, k])
    v3 = np.arctan2(-eps * R[..., i, j], R[..., i, i])
    out = {}
    for (_, name, c, b), v in zip(rot, (v1, v2, v3)):
        out[name] = (v - b) / c
    for idx, name, c, b in trans:
        out[name] = (p[..., idx] - b) / c
    return out
