"""Muscle paths of the Lenhart 2015 right leg: length, lengthening speed and moment arms from body
poses (pure numpy, SI: m, rad, m/s).

A path is the polyline through its path points (each fixed to a body) with, where the model says
so, one segment replaced by the wrap over a surface fixed to a body, as OpenSim's GeometryPath does:
for each path wrap, the segments in its point range are tried in order; the first one the straight
line crosses the surface on ("mandatory" wrap) is wrapped; for a quadrant-constrained cylinder a
segment may also wrap without crossing, and then the one adding the least length is taken.

Wrap surfaces: ``wrap_ellipsoid.wrap_path`` (the shortest path among the plane sections through the
two end points) and, for the cylinders, :func:`cylinder_wrap` here: the exact helical geodesic with
OpenSim's rules for a quadrant constraint ("x" = "+x": wrap on the +x side only) and its finite
length (no wrap when both tangent points lie beyond the ends). What differs from OpenSim's own
algorithms, and by how much, is measured in ``benchmarks/muscle_paths_opensim.md``.

Moment arm about a coordinate q: r = -dL/dq (the path's generalised-force definition when no
constraint couples the coordinates, which is the case in lenhart2015.osim), by central differences
on the coordinates with the wrap's plane angle held at the central evaluation's as search hint.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.model.lenhart_leg import LenhartLeg, load_leg_data
from knee_drake.model.wrap_cylinder import Cylinder, _arc_side
from knee_drake.model.wrap_ellipsoid import Ellipsoid

__all__ = ["MusclePath", "MusclePathSet", "cylinder_wrap", "load_wrap_objects", "compare_with_reference",
           "format_comparison", "FD_STEP_RAD", "FD_STEP_M"]

FD_STEP_RAD = 1e-4  # central-difference step for angular coordinates (rad)
FD_STEP_M = 1e-5    # and for translational ones (m)
_QUADRANT_AXIS = {"x": 0, "y": 1, "z": 2}


@dataclass(frozen=True)
class WrapSurface:
    """A wrap object of the model: the surface (Ellipsoid or Cylinder, its own body frame) plus its
    quadrant constraint (axis index 0/1/2 and sign ±1, or None for "all")."""

    surface: object
    constraint: tuple | None


def _quadrant(text: str):
    t = text.strip().lower()
    if t == "all":
        return None
    sign = -1.0 if t.startswith("-") else 1.0
    ax = t.lstrip("+-")
    if ax not in _QUADRANT_AXIS:
        raise KneeDrakeError(f"wrap quadrant {text!r}: expected all, x, +x, -x, y, ... ")
    return _QUADRANT_AXIS[ax], sign


def load_wrap_objects(data: dict | None = None) -> dict:
    """{name: WrapSurface} for the wrap objects of ``right_leg_muscles.yaml``."""
    data = data if data is not None else load_leg_data()
    out = {}
    for name, w in data["wrap_objects"].items():
        if w["type"] == "WrapEllipsoid":
            s = Ellipsoid.from_opensim(name, w["body"], w["translation_m"], w["xyz_body_rotation_rad"], w["dimensions_m"])
        elif w["type"] == "WrapCylinder":
            s = Cylinder.from_opensim(name, w["body"], w["translation_m"], w["xyz_body_rotation_rad"], w["radius_m"],
                                      w["length_m"])
        else:
            raise KneeDrakeError(f"wrap object {name}: type {w['type']!r} not supported")
        q = _quadrant(w["quadrant"])
        if q is not None and w["type"] != "WrapCylinder":
            raise KneeDrakeError(f"wrap object {name}: a quadrant constraint is supported on cylinders only")
        out[name] = WrapSurface(s, q)
    return out


def cylinder_wrap(cyl: Cylinder, p_body_m, q_body_m, constraint=None):
    """Wrap of the segment p -> q (cylinder's body frame, m) over ``cyl``.

    Returns ``(status, length_m, t1_body_m, t2_body_m)``: status "none" (straight segment; length =
    its length; tangent points None), "mandatory" (the segment crosses the cylinder) or "wrapped" (a
    constrained wrap without crossing); length of the wrapped path p -> t1 -> helix -> t2 -> q. ``constraint``
    = (axis index, sign) restricts the wrap to the side where that local coordinate has that
    sign, with OpenSim's WrapCylinder decision rules (described in the module docstring).
    """
    P_b, Q_b = np.asarray(p_body_m, float), np.asarray(q_body_m, float)
    straight = float(np.linalg.norm(Q_b - P_b))
    P, Q = cyl.to_local(P_b), cyl.to_local(Q_b)
    r = cyl.radius_m
    p2, q2 = P[:2], Q[:2]
    if np.linalg.norm(p2) < r or np.linalg.norm(q2) < r:
        return "none", straight, None, None
    d2 = q2 - p2
    t = 0.0 if d2 @ d2 == 0.0 else float(-(p2 @ d2) / (d2 @ d2))  # closest approach to the axis
    crosses = 0.0 < t < 1.0 and np.linalg.norm(p2 + t * d2) < r
    if constraint is None:
        if not crosses:
            return "none", straight, None, None
        status = "mandatory"
    else:
        ax, sign = constraint
        on_side = lambda v: np.sign(v) == sign  # noqa: E731
        status = "wrapped"
        if on_side(P[ax]) or on_side(Q[ax]):
            if crosses:
                status = "mandatory"
            else:
                near = P + t * (Q - P)
                if not (np.sign(P[ax]) != np.sign(Q[ax]) and not on_side(near[ax])):
                    return "none", straight, None, None
    cands = [_arc_side(p2, q2, r, sd) + (sd,) for sd in (1.0, -1.0)]
    if constraint is None:
        th1, th2, arc, side = min(cands, key=lambda c: c[2])
    else:
        ax, sign = constraint

        def side_ok(c):  # the arc's mid-point lies on the allowed side of the cylinder
            th1, _, arc, sd = c
            mid = th1 + sd * 0.5 * arc
            return ax == 2 or np.sign((np.cos(mid), np.sin(mid))[ax]) == sign
        ok = [c for c in cands if side_ok(c)] or cands
        th1, th2, arc, side = min(ok, key=lambda c: c[2])
    lp = np.sqrt(p2 @ p2 - r * r)
    lq = np.sqrt(q2 @ q2 - r * r)
    flat = lp + r * arc + lq
    dz = Q[2] - P[2]
    z1 = P[2] + dz * lp / flat
    z2 = P[2] + dz * (lp + r * arc) / flat
    half = 0.5 * cyl.length_m
    if abs(z1) > half and abs(z2) > half:
        return "none", straight, None, None
    t1 = cyl.centre_m + cyl.R @ np.array([r * np.cos(th1), r * np.sin(th1), z1])
    t2 = cyl.centre_m + cyl.R @ np.array([r * np.cos(th2), r * np.sin(th2), z2])
    return status, float(np.hypot(flat, dz)), t1, t2


@dataclass(frozen=True)
class MusclePath:
    """One muscle's path: points ((body, location_m (3,)), ...) and wraps ((object, first, last), ...)
    with 0-based point indices of the range the wrap may act on."""

    name: str
    points: tuple
    wraps: tuple


class MusclePathSet:
    """The 44 right-leg muscle paths of lenhart2015.osim on its own leg (:class:`LenhartLeg`)."""

    def __init__(self, data: dict | None = None, leg: LenhartLeg | None = None):
        data = data if data is not None else load_leg_data()
        self.leg = leg if leg is not None else LenhartLeg(data)
        self.wrap_objects = load_wrap_objects(data)
        paths = []
        for m in data["muscles"]:
            pts = tuple((p["body"], np.asarray(p["location_m"], float)) for p in m["path_points"])
            n = len(pts)
            wraps = []
            for w in m["path_wraps"]:
                a, b = (int(v) for v in w["range"])
                wraps.append((w["wrap_object"], 0 if a < 1 else a - 1, n - 1 if b < 1 else b - 1))
            paths.append(MusclePath(m["name"], pts, tuple(wraps)))
        self.paths = tuple(paths)
        self.names = tuple(p.name for p in paths)
        self.params = {m["name"]: m for m in data["muscles"]}
        self._hints: dict = {}

    def _segment_wrap(self, X: dict, ws: WrapSurface, pa, pb, key):
        """(status, wrapped length, t1, t2) of the segment between two points given in the common
        frame of ``X``; the tangent points in that frame too (None when it does not wrap)."""
        s = ws.surface
        Xb = X[s.body]
        Rb, pbody = Xb[:3, :3], Xb[:3, 3]
        pa_b, pb_b = Rb.T @ (pa - pbody), Rb.T @ (pb - pbody)
        if isinstance(s, Cylinder):
            status, length, t1, t2 = cylinder_wrap(s, pa_b, pb_b, ws.constraint)
            if status == "none":
                return status, length, None, None
        else:
            length, t1, t2, phi = s.wrap(pa_b, pb_b, self._hints.get(key))
            if np.array_equal(t1, pb_b) and np.array_equal(t2, pb_b):
                return "none", length, None, None
            self._hints[key] = phi
            status = "mandatory"
        return status, length, Rb @ t1 + pbody, Rb @ t2 + pbody

    def path_geometry(self, path: MusclePath, X: dict):
        """(length m, [(body, point), ...]) of one path for body poses ``X`` ({body: 4x4 in a common
        frame}): the polyline the muscle pulls along, its points in that frame, each with the body it
        acts on (a wrap's two tangent points belong to the wrap surface's body; the arc between them
        is the entry pair (t1, t2) with no straight segment: :meth:`body_forces` skips it)."""
        pts = [X[b][:3, :3] @ p + X[b][:3, 3] for b, p in path.points]
        bodies = [b for b, _ in path.points]
        seg = [float(np.linalg.norm(pts[i + 1] - pts[i])) for i in range(len(pts) - 1)]
        inserted = {}  # segment index -> (wrap body, t1, t2)
        for w_name, first, last in path.wraps:
            ws = self.wrap_objects[w_name]
            best = None
            for i in range(first, last):
                status, length, t1, t2 = self._segment_wrap(X, ws, pts[i], pts[i + 1], (path.name, w_name, i))
                if status == "mandatory":
                    best = (i, length, t1, t2)
                    break
                if status == "wrapped" and (best is None or length - seg[i] < best[1] - seg[best[0]]):
                    best = (i, length, t1, t2)
            if best is not None:
                seg[best[0]] = best[1]
                inserted[best[0]] = (ws.surface.body, best[2], best[3])
        poly = []
        for i, (b, p) in enumerate(zip(bodies, pts)):
            poly.append((b, p, False))
            if i in inserted:
                wb, t1, t2 = inserted[i]
                poly += [(wb, t1, False), (wb, t2, True)]  # True: the arc t1 -> t2 ends here
        return float(sum(seg)), poly

    def path_length(self, path: MusclePath, X: dict) -> float:
        """Length (m) of one path for body poses ``X`` ({body: 4x4 in a common frame})."""
        return self.path_geometry(path, X)[0]

    @staticmethod
    def body_forces(poly, tension_N: float) -> list:
        """Forces of a muscle with tension ``tension_N`` (N, ≥ 0 pulls) on its path's bodies:
        [(body, application point, force vector)] in the frame of the polyline, each straight
        segment pulling its two end points towards each other (the wrap arc's ends pull the wrap
        body along the two tangents). Their virtual work is -tension·dL (a shortest path's tangent
        points are stationary)."""
        out = []
        for (b0, p0, _), (b1, p1, arc_end) in zip(poly[:-1], poly[1:]):
            if arc_end:
                continue
            d = p1 - p0
            n = float(np.linalg.norm(d))
            if n == 0.0:
                continue
            u = d / n
            out.append((b0, p0, tension_N * u))
            out.append((b1, p1, -tension_N * u))
        return out

    def lengths(self, q: dict | None = None) -> np.ndarray:
        """Every muscle's path length (m) at the coordinates ``q`` (rad, m; defaults elsewhere)."""
        X = self.leg.poses(q)
        return np.array([self.path_length(p, X) for p in self.paths])

    def _step(self, coord: str) -> float:
        return FD_STEP_M if coord.endswith(("_tx_r", "_ty_r", "_tz_r")) else FD_STEP_RAD

    def moment_arms(self, q: dict | None, coords) -> np.ndarray:
        """Moment arms (m for angular coordinates; dimensionless for translations), shape
        (n_muscles, len(coords)): r = -dL/dq by central differences."""
        base = self.leg.full_coordinates(q)
        self.lengths(base)  # primes the wrap hints at the central pose
        out = np.empty((len(self.paths), len(coords)))
        for j, c in enumerate(coords):
            h = self._step(c)
            qp, qm = dict(base), dict(base)
            qp[c] += h
            qm[c] -= h
            out[:, j] = -(self.lengths(qp) - self.lengths(qm)) / (2.0 * h)
        return out

    def lengthening_speeds(self, q: dict | None, qdot: dict) -> np.ndarray:
        """dL/dt (m/s) of every path for coordinate rates ``qdot`` (rad/s, m/s): the directional
        central difference of L along qdot."""
        base = self.leg.full_coordinates(q)
        norm = float(np.sqrt(sum(v * v for v in qdot.values())))
        if norm == 0.0:
            return np.zeros(len(self.paths))
        h = FD_STEP_RAD / norm
        qp, qm = dict(base), dict(base)
        for c, v in qdot.items():
            qp[c] += h * v
            qm[c] -= h * v
        self.lengths(base)
        return (self.lengths(qp) - self.lengths(qm)) / (2.0 * h)


# ---------------------------------------------------------------------------
# Comparison with OpenSim's values (tests/references/muscle_paths_opensim.csv)
# ---------------------------------------------------------------------------

MA_COORDS = ("hip_flex_r", "knee_flex_r", "ankle_flex_r")


def read_reference(path) -> tuple[list[dict], dict]:
    """The OpenSim reference CSV: (poses as coordinate dicts in rad/m, {(pose, muscle): (L, r_hip,
    r_knee, r_ankle) in m})."""
    with open(path) as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    poses, values = {}, {}
    for r in rows:
        i = int(r["pose"])
        if i not in poses:
            q = {}
            for k, v in r.items():
                if v == "" or k in ("pose", "muscle", "length_mm") or k.startswith("ma_"):
                    continue
                name, unit = k.rsplit("_", 1)
                q[name] = float(v) / 1000.0 if unit == "mm" else np.radians(float(v))
            poses[i] = q
        values[(i, r["muscle"])] = tuple(float(r[k]) / 1000.0 for k in
                                         ["length_mm", *[f"ma_{c}_mm" for c in MA_COORDS]])
    return [poses[i] for i in sorted(poses)], values


def compare_with_reference(path, paths: MusclePathSet | None = None, pose_ids=None) -> dict:
    """Ours vs the reference CSV: per muscle the max |ΔL| (m) and, per coordinate, the max moment-arm
    error and whether each sample is within 2 mm or 5 % (of OpenSim's value)."""
    poses, ref = read_reference(path)
    ps = paths if paths is not None else MusclePathSet()
    ids = range(len(poses)) if pose_ids is None else pose_ids
    per = {n: {"dL": 0.0, "dr": [0.0] * 3, "r_fail": [0] * 3, "n": 0} for n in ps.names}
    for i in ids:
        L = ps.lengths(poses[i])
        R = ps.moment_arms(poses[i], MA_COORDS)
        for k, n in enumerate(ps.names):
            if (i, n) not in ref:
                raise KneeDrakeError(f"reference {path}: no row for pose {i}, muscle {n}")
            v = ref[(i, n)]
            e = per[n]
            e["n"] += 1
            e["dL"] = max(e["dL"], abs(L[k] - v[0]))
            for j in range(3):
                d = abs(R[k, j] - v[1 + j])
                e["dr"][j] = max(e["dr"][j], d)
                if d > max(0.002, 0.05 * abs(v[1 + j])):
                    e["r_fail"][j] += 1
    return per


def format_comparison(per: dict, opensim_version="", opensim_wall_s=None, body_check=None, ours_wall_s=None) -> str:
    """The comparison as a Markdown table (mm). ``body_check`` = (number of body poses compared, max
    abs error of their rotation matrix entries and positions (m))."""
    lines = ["# Lenhart 2015 right-leg muscle paths: knee_drake vs OpenSim " + opensim_version, "",
             "Generated by `benchmarks/muscle_paths_opensim.py`; reference values (OpenSim) in "
             "`tests/references/muscle_paths_opensim.csv`. Grid: knee 0-90° (15°), hip -10..40° (10°), ankle "
             "±20° (10°), other coordinates at defaults, plus 6 poses with every knee / patella coordinate "
             "moved, plus 9 poses (knee 0-120°) with the patella turned along the trochlea (pf_flex = 0.75 knee flexion) so "
             "that the quadriceps wrap over the femoral cylinders. Quadriceps end on the patella, a child of the femur "
             "in this model: their moment arm about knee_flex_r is 0 in both programs. Targets: length within 1 mm; moment arm within 2 mm or 5 % of OpenSim's.", ""]
    if body_check is not None:
        lines += [f"Kinematic evaluator (`knee_drake.model.lenhart_leg`) vs OpenSim's body poses in the pelvis frame: "
                  f"{body_check[0]} body poses, max |ΔR_ij| or |Δp| (m) = {body_check[1]:.1e}.", ""]
    if opensim_wall_s is not None:
        lines += [f"Wall time for the grid (lengths + 3 moment arms per muscle): OpenSim {opensim_wall_s:.1f} s"
                  + (f", ours (central differences, 7 path evaluations per pose) {ours_wall_s:.1f} s." if ours_wall_s
                     else "."), ""]
    lines += ["| muscle | max ΔL mm | max Δr hip mm | max Δr knee mm | max Δr ankle mm | samples outside 2 mm/5 % "
              "(hip/knee/ankle) | n |", "|---|---|---|---|---|---|---|"]
    for n, e in per.items():
        lines.append(f"| {n} | {e['dL'] * 1000:.3f} | " + " | ".join(f"{d * 1000:.3f}" for d in e["dr"])
                     + f" | {'/'.join(str(x) for x in e['r_fail'])} | {e['n']} |")
    worst = max(per.values(), key=lambda e: e["dL"])
    n_bad_L = sum(e["dL"] > 0.001 for e in per.values())
    n_bad_r = sum(sum(e["r_fail"]) > 0 for e in per.values())
    lines += ["", f"Muscles with a length error > 1 mm: {n_bad_L} of {len(per)} (worst {worst['dL'] * 1000:.3f} mm). "
              f"Muscles with any moment-arm sample outside 2 mm / 5 %: {n_bad_r}."]
    return "\n".join(lines) + "\n"
