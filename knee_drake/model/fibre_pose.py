"""Straight ligament fibres' lengths and strains at given knee poses (pure numpy, SI: m, rad).

Why: to say at which knee pose a fibre (e.g. Lenhart's ACLam2) becomes taut, and which of the
knee's six coordinates makes it taut, the fibre's strain is evaluated on poses that are not our
simulation's own: OpenSim-JAM's states (lenhart2015.osim's knee_r coordinates) and our walk's
logged JCS angles and reference-point translations, one coordinate at a time
(docs/swing_load.md "Stance: the aACL"). Only straight (unwrapped) fibres: the ACL and PCL of
lenhart2015.osim have no wrap object.

Poses are the tibia frame in the femur frame, (R (n,3,3), p (n,3) m), with the femur and tibia
frames those of the fibres' attachment points (lenhart2015: femur_distal_r, tibia_proximal_r, which
are our femur and tibia body frames).
"""

from __future__ import annotations

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.model.kinematics import R_from_jcs
from knee_drake.model.knee_r_coordinates import joint_coordinates, joint_pose

__all__ = ["KNEE_R_COORDINATES", "coordinate_contributions", "fibre_lengths", "fibre_strains", "knee_r_poses",
           "pose_from_jcs", "poses_to_knee_r"]

#: lenhart2015.osim's knee_r coordinates (rad, rad, rad, m, m, m).
KNEE_R_COORDINATES = ("knee_flex_r", "knee_add_r", "knee_rot_r", "knee_tx_r", "knee_ty_r", "knee_tz_r")


def _poses(R, p):
    R = np.asarray(R, float)
    p = np.asarray(p, float)
    if R.ndim == 2:
        R, p = R[None], p[None]
    if R.shape[1:] != (3, 3) or p.shape != (R.shape[0], 3):
        raise KneeDrakeError(f"fibre_pose: poses must be R (n,3,3) and p (n,3), got {R.shape} and {p.shape}")
    return R, p


def fibre_lengths(bundles, R, p) -> np.ndarray:
    """Straight lengths (m), shape (n_poses, n_bundles), of ``bundles`` (femur point ``p_a_m``,
    tibia point ``p_b_m``: :class:`knee_drake.model.ligament_set.Bundle`) with the tibia at
    poses R, p (tibia frame in the femur frame, p in m)."""
    R, p = _poses(R, p)
    pa = np.array([b.p_a_m for b in bundles], float)  # (m, 3) femur frame
    pb = np.array([b.p_b_m for b in bundles], float)  # (m, 3) tibia frame
    tib = np.einsum("nij,mj->nmi", R, pb) + p[:, None, :]
    return np.linalg.norm(tib - pa[None], axis=2)


def fibre_strains(bundles, R, p) -> np.ndarray:
    """Strains L / L0 - 1 (shape (n_poses, n_bundles)) of ``bundles`` at poses R, p (m)."""
    L0 = np.array([b.slack_length_m for b in bundles], float)
    return fibre_lengths(bundles, R, p) / L0[None] - 1.0


def knee_r_poses(coordinates: dict) -> tuple[np.ndarray, np.ndarray]:
    """Poses (R (n,3,3), p (n,3) m) of tibia_proximal_r in femur_distal_r for arrays of
    lenhart2015.osim knee_r coordinates ``coordinates`` {name: (n,) rad or m}; missing ones 0."""
    n = max(np.size(v) for v in coordinates.values())
    cols = {k: np.broadcast_to(np.asarray(v, float), (n,)) for k, v in coordinates.items()}
    R, p = np.empty((n, 3, 3)), np.empty((n, 3))
    for i in range(n):
        R[i], p[i] = joint_pose("knee_r", {k: v[i] for k, v in cols.items()})
    return R, p


def pose_from_jcs(flexion_rad, adduction_rad, internal_rad, ref_translation_m, p_ref_T_m):
    """Poses (R, p m) from Grood-Suntay angles (rad; knee_r's rotation sequence, in which
    knee_flex_r / knee_add_r / knee_rot_r are our flexion / adduction / internal rotation) and the
    reference point's translation (n,3) m as :func:`knee_drake.model.kinematics.reference_point_translation`
    reports it ([anterior, proximal, medial] on femur axes from the point's position at the
    coincident-frames pose ``p_ref_T_m``, tibia frame m)."""
    R = R_from_jcs(flexion_rad, adduction_rad, internal_rad).reshape(-1, 3, 3)
    d = np.asarray(ref_translation_m, float).reshape(-1, 3) * np.array([1.0, 1.0, -1.0])  # medial = -z
    r = np.asarray(p_ref_T_m, float).reshape(3)
    p = d - np.einsum("nij,j->ni", R, r) + r[None]
    return R, p


def coordinate_contributions(bundles, base: dict, other: dict) -> dict:
    """How each knee_r coordinate moves the fibres' strains from pose ``base`` to pose ``other``
    (both {knee_r coordinate: (n,) rad or m}): {coordinate: (n, n_bundles) strain change when only
    that coordinate takes ``other``'s value}, plus "total" (all six) and "base" (the strain at
    ``base``). One at a time, so the parts need not add up to the total (they do to first order)."""
    Rb, pb = knee_r_poses(base)
    eb = fibre_strains(bundles, Rb, pb)
    out = {"base": eb}
    for c in KNEE_R_COORDINATES:
        mixed = dict(base)
        mixed[c] = other.get(c, 0.0)
        out[c] = fibre_strains(bundles, *knee_r_poses(mixed)) - eb
    out["total"] = fibre_strains(bundles, *knee_r_poses(other)) - eb
    return out


def poses_to_knee_r(R, p) -> dict:
    """knee_r coordinates {name: (n,) rad or m} of poses R (n,3,3), p (n,3) m."""
    R, p = _poses(R, p)
    return joint_coordinates("knee_r", R, p)
