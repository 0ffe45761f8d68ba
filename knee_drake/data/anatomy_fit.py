"""Geometric fits that turn anatomy meshes into the spherical knee's primitives.

Pure functions (numpy only), used by ``tools/derive_lenhart2015.py`` to derive
``sdf/lenhart2015/contact.yaml`` and by the tests.

Units: whatever the caller passes in comes back in the same unit. The derivation
script works in millimetres (the Lenhart STL files are in metres and are scaled
by 1000 first), so the fit-region thresholds in ``contact.yaml`` are in mm and degrees.

Frames: the Lenhart frames (``femur_distal_r`` / ``tibia_proximal_r``): +x anterior,
+y superior, +z lateral (right knee; medial is z < 0).
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

__all__ = [
    "fit_sphere",
    "fit_plane",
    "face_centroids_normals",
    "sagittal_normal_angle_deg",
    "select_faces",
    "plane_box",
    "cartilage_offset",
]


def fit_sphere(points: np.ndarray) -> tuple[np.ndarray, float, float]:
    """Least-squares sphere through ``points``.

    Algebraic (linear) fit |p|^2 = 2 c.p + (r^2 - |c|^2), then refined by
    Gauss-Newton on the geometric residual |p - c| - r.

    Args:
        points: (N, 3) array, N >= 4, any length unit.
    Returns:
        centre (3,), radius, rms of the geometric residual |p - c| - r
        (all in the unit of ``points``).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 4:
        raise ValueError(f"fit_sphere needs an (N>=4, 3) array, got shape {p.shape}")
    a = np.hstack([2.0 * p, np.ones((p.shape[0], 1))])
    b = np.einsum("ij,ij->i", p, p)
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    c = sol[:3]
    r = float(np.sqrt(max(sol[3] + c @ c, 0.0)))
    # Gauss-Newton on the geometric distance (the algebraic fit is biased for arcs).
    for _ in range(50):
        d = p - c
        dist = np.linalg.norm(d, axis=1)
        res = dist - r
        jac = np.hstack([-d / dist[:, None], -np.ones((p.shape[0], 1))])
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        c = c + step[:3]
        r = r + float(step[3])
        if np.linalg.norm(step) < 1e-12 * max(1.0, r):
            break
    res = np.linalg.norm(p - c, axis=1) - r
    return c, float(r), float(np.sqrt(np.mean(res**2)))


def fit_plane(points: np.ndarray, up: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, float]:
    """Total-least-squares plane through ``points``.

    Args:
        points: (N, 3) array, N >= 3.
        up: optional direction; the returned normal is flipped to have a
            non-negative component along it (default +y, superior).
    Returns:
        point (centroid of ``points``), unit normal (3,), rms of the
        perpendicular distances (unit of ``points``).
    """
    p = np.asarray(points, dtype=float)
    if p.ndim != 2 or p.shape[1] != 3 or p.shape[0] < 3:
        raise ValueError(f"fit_plane needs an (N>=3, 3) array, got shape {p.shape}")
    centroid = p.mean(axis=0)
    _, _, vt = np.linalg.svd(p - centroid, full_matrices=False)
    n = vt[-1]
    up = np.array([0.0, 1.0, 0.0]) if up is None else np.asarray(up, dtype=float)
    if n @ up < 0:
        n = -n
    n = n / np.linalg.norm(n)
    dist = (p - centroid) @ n
    return centroid, n, float(np.sqrt(np.mean(dist**2)))


def face_centroids_normals(vertices: np.ndarray, faces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroids (N, 3) and unit normals (N, 3) of triangle faces (right-hand winding)."""
    v = np.asarray(vertices, dtype=float)
    f = np.asarray(faces, dtype=int)
    tri = v[f]
    cen = tri.mean(axis=1)
    nrm = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
    length = np.linalg.norm(nrm, axis=1)
    length[length == 0] = 1.0
    return cen, nrm / length[:, None]


def sagittal_normal_angle_deg(normals: np.ndarray) -> np.ndarray:
    """Angle of each normal's sagittal (x-y) projection, in degrees.

    0 deg = distal (-y), +90 deg = posterior (-x), -90 deg = anterior (+x),
    +/-180 deg = superior (+y). So an angle of -15 deg points 15 deg anterior of
    distal, and 105 deg points 15 deg superior of posterior.
    """
    n = np.asarray(normals, dtype=float)
    return np.degrees(np.arctan2(-n[:, 0], -n[:, 1]))


def _faces_of(mesh: Any) -> tuple[np.ndarray, np.ndarray]:
    if isinstance(mesh, tuple):
        return np.asarray(mesh[0], dtype=float), np.asarray(mesh[1], dtype=int)
    return np.asarray(mesh.vertices, dtype=float), np.asarray(mesh.faces, dtype=int)


def select_faces(mesh: Any, region: Mapping[str, Any]) -> np.ndarray:
    """Indices of the faces of ``mesh`` inside a fit region.

    Args:
        mesh: a trimesh.Trimesh or a (vertices, faces) tuple, in mm.
        region: dict of criteria, all optional, all applied (logical AND):
            - ``sagittal_angle_deg: [lo, hi]`` — outward face normal's sagittal
              angle (see :func:`sagittal_normal_angle_deg`) within [lo, hi];
            - ``min_normal_y`` / ``max_normal_y`` — bounds on the unit normal's y;
            - ``min_abs_z_mm`` — |centroid z| above this (mm);
            - ``max_x_mm`` / ``min_x_mm`` / ``max_y_mm`` / ``min_y_mm`` — centroid bounds (mm);
            - ``side: medial | lateral`` — centroid z < 0 (medial) or z > 0 (lateral).
    Returns:
        1-D integer array of face indices (sorted).
    """
    verts, faces = _faces_of(mesh)
    cen, nrm = face_centroids_normals(verts, faces)
    keep = np.ones(len(faces), dtype=bool)
    known = {
        "sagittal_angle_deg", "min_normal_y", "max_normal_y", "min_abs_z_mm",
        "max_x_mm", "min_x_mm", "max_y_mm", "min_y_mm", "side",
    }
    unknown = set(region) - known - {"description", "mesh", "margin_mm"}
    if unknown:
        raise ValueError(f"select_faces: unknown fit-region keys {sorted(unknown)}; known: {sorted(known)}")
    if "sagittal_angle_deg" in region:
        lo, hi = (float(a) for a in region["sagittal_angle_deg"])
        ang = sagittal_normal_angle_deg(nrm)
        keep &= (ang >= lo) & (ang <= hi)
    if "min_normal_y" in region:
        keep &= nrm[:, 1] > float(region["min_normal_y"])
    if "max_normal_y" in region:
        keep &= nrm[:, 1] < float(region["max_normal_y"])
    if "min_abs_z_mm" in region:
        keep &= np.abs(cen[:, 2]) > float(region["min_abs_z_mm"])
    for key, axis, sign in (("max_x_mm", 0, 1), ("min_x_mm", 0, -1), ("max_y_mm", 1, 1), ("min_y_mm", 1, -1)):
        if key in region:
            keep &= sign * cen[:, axis] < sign * float(region[key])
    if "side" in region:
        side = region["side"]
        if side == "medial":
            keep &= cen[:, 2] < 0
        elif side == "lateral":
            keep &= cen[:, 2] > 0
        else:
            raise ValueError(f"select_faces: side must be 'medial' or 'lateral', got {side!r}")
    return np.flatnonzero(keep)


def plane_box(points: np.ndarray, point: np.ndarray, normal: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Smallest in-plane rectangle (fixed axes) covering ``points``, plus ``margin``.

    Axis 1 = the anterior direction (+x) projected into the plane, axis 2 =
    axis1 x normal (approximately +z, lateral). The rectangle spans the range of
    the points' projections on each axis, widened by ``margin`` on every side.

    Args:
        points: (N, 3) points to cover (e.g. the fitted face centroids).
        point: a point of the plane (e.g. the fitted centroid).
        normal: the plane normal.
        margin: added to each half-extent (same unit as ``points``).
    Returns:
        axes (3, 3) with rows (axis1, normal, axis2) — a right-handed frame whose
        local y is the plane normal; centre (3,) of the rectangle (in the plane);
        half_extents (2,) along axis1, axis2.
    """
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    ex = np.array([1.0, 0.0, 0.0])
    a1 = ex - (ex @ n) * n
    a1 /= np.linalg.norm(a1)
    a2 = np.cross(a1, n)
    p0 = np.asarray(point, dtype=float)
    d = np.asarray(points, dtype=float) - p0
    u, w = d @ a1, d @ a2
    centre = p0 + 0.5 * (u.max() + u.min()) * a1 + 0.5 * (w.max() + w.min()) * a2
    half = np.array([0.5 * (u.max() - u.min()), 0.5 * (w.max() - w.min())]) + margin
    return np.vstack([a1, n, a2]), centre, half


def cartilage_offset(centre: np.ndarray, radius: float, point: np.ndarray, normal: np.ndarray) -> float:
    """Radius increase that makes a sphere just touch a plane.

    offset = (signed distance from ``centre`` to the plane through ``point`` with
    unit ``normal``) - ``radius``. Positive if the sphere is above the plane and
    clear of it (same unit as the inputs).
    """
    n = np.asarray(normal, dtype=float) / np.linalg.norm(normal)
    return float((np.asarray(centre, dtype=float) - np.asarray(point, dtype=float)) @ n - radius)
