"""Ellipsoidal wrap surfaces of the Lenhart 2015 knee and how far a straight ligament line cuts
into them (pure numpy, SI: m, rad).

Lenhart et al. 2015 (OpenSim-JAM ``lenhart2015.osim``) wrap the superficial and deep MCL fibres
(MCLs*, MCLd*) over the ellipsoid ``Med_Lig_r`` and the posterior-oblique fibres (MCLp*) over
``Med_LigP_r``, both fixed to ``tibia_proximal_r``. Our ligament elements are straight lines; this
module measures the consequence: the depth to which a straight femur-tibia line enters the
ellipsoid (0 when it passes outside). The numbers below are copied from the .osim
(``WrapEllipsoid`` translation, ``xyz_body_rotation``, ``dimensions``; Apache-2.0, see
``sdf/lenhart2015/LICENSE``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from knee_drake.errors import KneeDrakeError

__all__ = ["Ellipsoid", "LENHART_WRAP_ELLIPSOIDS", "LENHART_WRAPPED_GROUPS", "wrap_path", "wrapped_reference_lengths",
           "wrap_ends", "distance_inside", "segment_penetration"]


def _rot_xyz_body(angles_rad) -> np.ndarray:
    """OpenSim ``xyz_body_rotation``: body-fixed X, then Y, then Z: R = Rx(a) Ry(b) Rz(c)."""
    a, b, c = (float(v) for v in angles_rad)
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    rx = np.array([[1, 0, 0], [0, ca, -sa], [0, sa, ca]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cc, -sc, 0], [sc, cc, 0], [0, 0, 1]])
    return rx @ ry @ rz


@dataclass(frozen=True)
class Ellipsoid:
    """An ellipsoid fixed to a body: centre ``centre_m`` (m) and axes ``R`` (columns = the
    ellipsoid's principal axes, in the body frame), semi-axes ``semi_axes_m`` (m)."""

    name: str
    body: str
    centre_m: np.ndarray
    R: np.ndarray
    semi_axes_m: np.ndarray

    @classmethod
    def from_opensim(cls, name, body, translation_m, xyz_body_rotation_rad, dimensions_m):
        """From the three fields of an OpenSim ``WrapEllipsoid`` (m, rad, m)."""
        axes = np.asarray(dimensions_m, float)
        if axes.shape != (3,) or np.any(axes <= 0):
            raise KneeDrakeError(f"ellipsoid {name}: dimensions must be 3 positive numbers, got {dimensions_m}")
        return cls(name, body, np.asarray(translation_m, float), _rot_xyz_body(xyz_body_rotation_rad), axes)

    def to_local(self, p_body_m) -> np.ndarray:
        """Points (…,3) from the body frame to the ellipsoid's principal frame (m)."""
        return (np.asarray(p_body_m, float) - self.centre_m) @ self.R

    def level(self, p_body_m) -> np.ndarray:
        """|S⁻¹ q| for the local point q (dimensionless): < 1 inside, 1 on the surface."""
        return np.linalg.norm(self.to_local(p_body_m) / self.semi_axes_m, axis=-1)

    def wrap(self, p_from_body_m, p_to_body_m, hint=None):
        """:func:`wrap_path` on this ellipsoid (the interface wrap_cylinder.Cylinder.wrap shares)."""
        return wrap_path(self, p_from_body_m, p_to_body_m, hint)


# The two MCL wrap ellipsoids of lenhart2015.osim, body tibia_proximal_r.
LENHART_WRAP_ELLIPSOIDS = {
    "Med_Lig_r": Ellipsoid.from_opensim("Med_Lig_r", "tibia", (0.001, -0.0346, -0.0187),
                                        (-0.104907, -0.0349066, 0.181613), (0.03, 0.018, 0.012)),
    "Med_LigP_r": Ellipsoid.from_opensim("Med_LigP_r", "tibia", (-0.0104, -0.0314, -0.0227),
                                         (-0.139813, 0.349066, 0.181613), (0.025, 0.0054, 0.0053)),
}
# Which Lenhart fibre groups wrap which ellipsoid (ligament_fibres.csv source column).
LENHART_WRAPPED_GROUPS = {"MCLs": "Med_Lig_r", "MCLd": "Med_Lig_r", "MCLp": "Med_LigP_r"}


def distance_inside(ellipsoid: Ellipsoid, p_body_m) -> np.ndarray:
    """Distance (m) from each point (…,3; body frame) to the ellipsoid surface if the point is
    inside, else 0. Closest point x_i = a_i² y_i / (a_i² + t) with t ∈ (−a_min², 0] the root of
    Σ (a_i y_i / (a_i² + t))² = 1, found by bisection (the left side falls monotonically in t)."""
    y = np.atleast_2d(ellipsoid.to_local(p_body_m))
    a = ellipsoid.semi_axes_m
    inside = np.linalg.norm(y / a, axis=1) < 1.0
    out = np.zeros(len(y))
    a2 = a * a
    i_min = int(np.argmin(a))
    for k in np.nonzero(inside)[0]:
        yk = y[k].copy()
        # On the principal plane through the shortest axis the root can sit at t = -a_min²
        # itself; a nudge of 1e-12 m off that plane keeps the bisection bracket valid.
        if abs(yk[i_min]) < 1e-12:
            yk[i_min] = 1e-12
        lo, hi = -a2.min() * (1.0 - 1e-12), 0.0
        for _ in range(200):
            t = 0.5 * (lo + hi)
            if np.sum((a * yk / (a2 + t)) ** 2) > 1.0:
                lo = t
            else:
                hi = t
        x = a2 * yk / (a2 + 0.5 * (lo + hi))
        out[k] = np.linalg.norm(x - yk)
    return out.reshape(np.shape(p_body_m)[:-1]) if np.ndim(p_body_m) > 1 else out[0]


def segment_penetration(ellipsoid: Ellipsoid, p0_body_m, p1_body_m, samples: int = 201) -> tuple[float, float]:
    """How far a straight segment from ``p0`` to ``p1`` (body frame, m) cuts into the ellipsoid:
    (max depth below the surface (m), length of the segment inside (m)); (0, 0) if it misses.
    The segment is sampled at ``samples`` points (the depth is exact at the samples)."""
    p0 = np.asarray(p0_body_m, float)
    p1 = np.asarray(p1_body_m, float)
    s = np.linspace(0.0, 1.0, samples)
    pts = p0 + s[:, None] * (p1 - p0)
    lv = ellipsoid.level(pts)
    if not np.any(lv < 1.0):
        return 0.0, 0.0
    depth = float(np.max(distance_inside(ellipsoid, pts[lv < 1.0])))
    inside_len = float(np.mean(lv < 1.0) * np.linalg.norm(p1 - p0))
    return depth, inside_len


# ---------------------------------------------------------------------------
# Wrapped path: the shortest path from P to Q that stays outside the ellipsoid, searched among
# planar wraps (straight tangent, arc of the plane's section ellipse, straight tangent) in the
# planes through P and Q. Exact for a sphere; for an ellipsoid the true geodesic need not be
# planar, so this is an upper bound of it (tests/test_wrap_ellipsoid.py measures the gap against a
# free polyline optimum).
# ---------------------------------------------------------------------------

_ARC_SAMPLES = 48  # midpoint rule along the section ellipse (relative arc error < 1e-4 here)
_PHI_COARSE = np.radians(np.arange(0.0, 360.0, 10.0))
_PHI_FINE = np.radians(np.linspace(-10.0, 10.0, 21))


def _planar_wraps(a: np.ndarray, P: np.ndarray, Q: np.ndarray, phis: np.ndarray):
    """For each plane angle φ (the plane through P and Q turned by φ about PQ), the length (m) of
    the wrap P -> T1 -> arc -> T2 -> Q on that plane's section ellipse, going round the side of
    +e2(φ), and its tangent points T1, T2 (local frame, m). NaN where the plane misses the
    ellipsoid or an endpoint is inside its section."""
    A = 1.0 / (a * a)
    d = Q - P
    L = float(np.linalg.norm(d))
    e1 = d / L
    w1 = np.cross(e1, np.eye(3)[int(np.argmin(np.abs(e1)))])
    w1 /= np.linalg.norm(w1)
    w2 = np.cross(e1, w1)
    e2 = np.cos(phis)[:, None] * w1 + np.sin(phis)[:, None] * w2  # (m,3)
    m11 = np.full(len(phis), e1 @ (A * e1))
    m12 = e2 @ (A * e1)
    m22 = np.einsum("mi,mi->m", e2, A * e2)
    b1 = np.full(len(phis), e1 @ (A * P))
    b2 = e2 @ (A * P)
    c = P @ (A * P) - 1.0
    det = m11 * m22 - m12 * m12
    # centre z0 = -M^-1 b
    z0u = -(m22 * b1 - m12 * b2) / det
    z0v = -(-m12 * b1 + m11 * b2) / det
    r = -(b1 * z0u + b2 * z0v) - c  # b^T M^-1 b - c
    # G = sqrt(r) M^(-1/2) (symmetric 2x2): eigen-decomposition in closed form
    tr = m11 + m22
    disc = np.sqrt(np.maximum(0.0, (0.5 * (m11 - m22)) ** 2 + m12 * m12))
    lam1, lam2 = 0.5 * tr + disc, 0.5 * tr - disc
    ang = 0.5 * np.arctan2(2.0 * m12, m11 - m22)  # eigenvector of lam1
    ca, sa = np.cos(ang), np.sin(ang)
    with np.errstate(invalid="ignore", divide="ignore"):
        s1, s2 = np.sqrt(r / lam1), np.sqrt(r / lam2)
    G = np.empty((len(phis), 2, 2))
    G[:, 0, 0] = ca * ca * s1 + sa * sa * s2
    G[:, 0, 1] = G[:, 1, 0] = ca * sa * (s1 - s2)
    G[:, 1, 1] = sa * sa * s1 + ca * ca * s2
    Ginv = np.empty_like(G)
    with np.errstate(invalid="ignore", divide="ignore"):
        Ginv[:, 0, 0] = ca * ca / s1 + sa * sa / s2
        Ginv[:, 0, 1] = Ginv[:, 1, 0] = ca * sa * (1.0 / s1 - 1.0 / s2)
        Ginv[:, 1, 1] = sa * sa / s1 + ca * ca / s2
    z0 = np.stack([z0u, z0v], axis=1)
    wp = np.einsum("mij,mj->mi", Ginv, -z0)
    wq = np.einsum("mij,mj->mi", Ginv, np.array([L, 0.0]) - z0)
    rp, rq = np.linalg.norm(wp, axis=1), np.linalg.norm(wq, axis=1)
    with np.errstate(invalid="ignore"):
        bp, bq = np.arccos(1.0 / rp), np.arccos(1.0 / rq)
    tp = np.arctan2(wp[:, 1], wp[:, 0]) - bp
    tq = np.arctan2(wq[:, 1], wq[:, 0]) + bq
    span = np.mod(tp - tq, 2.0 * np.pi)  # arc from tq counter-clockwise to tp
    k = (np.arange(_ARC_SAMPLES) + 0.5) / _ARC_SAMPLES
    th = tq[:, None] + span[:, None] * k[None, :]
    tang = np.stack([-np.sin(th), np.cos(th)], axis=-1)  # (m,K,2)
    speed = np.linalg.norm(np.einsum("mij,mkj->mki", G, tang), axis=-1)
    arc = span * speed.mean(axis=1)
    zt1 = z0 + np.einsum("mij,mj->mi", G, np.stack([np.cos(tp), np.sin(tp)], axis=1))
    zt2 = z0 + np.einsum("mij,mj->mi", G, np.stack([np.cos(tq), np.sin(tq)], axis=1))
    length = np.linalg.norm(zt1, axis=1) + arc + np.linalg.norm(zt2 - np.array([L, 0.0]), axis=1)
    bad = ~((r > 0) & (rp > 1.0) & (rq > 1.0) & np.isfinite(length))
    length[bad] = np.nan
    T1 = P + zt1[:, :1] * e1 + zt1[:, 1:] * e2
    T2 = P + zt2[:, :1] * e1 + zt2[:, 1:] * e2
    return length, T1, T2


def wrap_path(ellipsoid: Ellipsoid, p_from_body_m, p_to_body_m, phi_hint: float | None = None):
    """Shortest planar wrap of a line from ``p_from`` to ``p_to`` (body frame of the ellipsoid, m).

    Returns ``(length_m, t1_body_m, t2_body_m, phi)``: the path length, the tangent point the
    path reaches first from ``p_from`` and the one it leaves towards ``p_to`` (body frame), and
    the plane angle found (pass it back as ``phi_hint`` at the next call to search only ±10°
    around it). When the straight segment does not enter the ellipsoid the path is the segment:
    (straight length, p_to, p_to, phi_hint). So is it when an end point lies inside the ellipsoid
    (OpenSim does not wrap then either; Lenhart's MCLp1 tibial point is such a case).
    """
    P_b = np.asarray(p_from_body_m, float)
    Q_b = np.asarray(p_to_body_m, float)
    straight = float(np.linalg.norm(Q_b - P_b))
    s = np.linspace(0.0, 1.0, 65)
    if (ellipsoid.level(P_b) <= 1.0 or ellipsoid.level(Q_b) <= 1.0
            or not np.any(ellipsoid.level(P_b + s[:, None] * (Q_b - P_b)) < 1.0)):
        return straight, Q_b.copy(), Q_b.copy(), phi_hint
    P, Q = ellipsoid.to_local(P_b), ellipsoid.to_local(Q_b)
    a = ellipsoid.semi_axes_m
    phis = _PHI_COARSE if phi_hint is None else phi_hint + _PHI_FINE
    for _ in range(4):
        length, T1, T2 = _planar_wraps(a, P, Q, phis)
        if np.all(np.isnan(length)):
            phis = _PHI_COARSE
            continue
        j = int(np.nanargmin(length))
        if phis is _PHI_COARSE:
            phis = phis[j] + _PHI_FINE
            continue
        if j in (0, len(phis) - 1):  # the optimum left the hint's window: search all planes
            phis = _PHI_COARSE
            continue
        break
    # parabola through the best sample and its neighbours (the length is smooth in φ)
    if 0 < j < len(phis) - 1 and np.all(np.isfinite(length[j - 1:j + 2])):
        y0, y1, y2 = length[j - 1:j + 2]
        h = phis[1] - phis[0]
        den = y0 - 2.0 * y1 + y2
        if den > 0:
            phi = phis[j] + 0.5 * h * (y0 - y2) / den
            l2, t1b, t2b = _planar_wraps(a, P, Q, np.array([phi]))
            if np.isfinite(l2[0]) and l2[0] <= length[j]:
                j, phis, length, T1, T2 = 0, np.array([phi]), l2, t1b, t2b
    to_body = lambda x: ellipsoid.centre_m + ellipsoid.R @ x  # noqa: E731
    return float(length[j]), to_body(T1[j]), to_body(T2[j]), float(phis[j])


def wrap_ends(bundle, surface):
    """The wrapped path's free and fixed end of ``bundle`` for a wrap ``surface`` on one of its
    bodies: (point on the other body, point on the surface's body), each in its own body's frame
    (m). The path runs from the free end, so its first tangent point T1 is the one the system fixes
    on the surface's body."""
    if surface.body == bundle.body_b:
        return bundle.p_a_m, bundle.p_b_m
    if surface.body == bundle.body_a:
        return bundle.p_b_m, bundle.p_a_m
    raise KneeDrakeError(f"bundle {bundle.name}: wrap surface {surface.name} is on {surface.body!r}, "
                         f"neither the bundle's body_a {bundle.body_a!r} nor body_b {bundle.body_b!r}")


def wrapped_reference_lengths(bundles, wraps: dict) -> dict:
    """Wrapped length (m) of each wrapped bundle at the reference pose (femur and tibia frames
    coincident): ``{name: length}`` for the names in ``wraps`` (name -> wrap surface, an Ellipsoid
    or a wrap_cylinder.Cylinder on the bundle's body_a or body_b)."""
    out = {}
    for b in bundles:
        if b.name in wraps:
            out[b.name] = wraps[b.name].wrap(*wrap_ends(b, wraps[b.name]))[0]
    return out
