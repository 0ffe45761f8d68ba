"""Kinematic solver for parallel mechanisms of the knee (constraint-based model, M2).

The tibia pose relative to the femur is ``q = (flexion, adduction, internal, tx, ty, tz)``:
Grood–Suntay JCS angles (rad; + = flexion / adduction (varus) / internal rotation, right knee,
see ``docs/architecture.md``) and the position of the tibia-frame origin in the femur frame (m).
A point ``p_T`` on the tibia is at ``p_F = R_FT(q) p_T + t`` in the femur frame.

Constraints (all residuals in metres):

* :class:`Link` — rigid (isometric) fibre: ``|X_FT p_T − p_F| − L``.
* :class:`SpherePlane` — femoral sphere on a tibial plane: signed distance of the sphere centre to
  the plane minus the radius.
* :class:`PointOnSurface` — a tibial point on a femoral surface given by a signed-distance function.

Given the flexion angle, :func:`solve_path` solves the five other coordinates with continuation
along a flexion grid:

* 5 constraints (e.g. Feikes 2003: 3 links + 2 sphere–plane contacts): a 1-DOF mechanism, solved by
  Gauss–Newton / Levenberg–Marquardt (``scipy.optimize.least_squares``) from the previous solution.
* fewer than 5 constraints (e.g. the thesis's 4 links aACL, aPCL, aMCL, dMCL: 2 DOF after flexion
  is fixed): the extra coordinate(s) are made well-posed as a quasi-static **minimum-energy path**:
  minimise an energy (non-isometric ligament bundles, :class:`BundleEnergy`, plus gravity,
  :class:`GravityEnergy`) subject to the constraints, with **scipy SLSQP** (equality constraints),
  followed by a Gauss–Newton projection onto the constraint manifold so residuals are at machine
  precision.
* more than 5 constraints: solved in the least-squares sense; succeeds only if they are consistent.

Locking (no solution within tolerance, a jump of the solution, or a Jacobian rank drop that stops
the continuation) raises :class:`~knee_drake.errors.KneeDrakeError` naming the flexion angle and the
constraints in conflict (found by dropping each constraint in turn and re-solving).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
from scipy.optimize import least_squares, minimize

from knee_drake.errors import KneeDrakeError
from knee_drake.model.kinematics import R_from_jcs, jcs_angles  # noqa: F401  (re-exported)

# ----------------------------------------------------------------------------------------------
# JCS rotation (private helper; same convention as knee_drake.model.kinematics / the RpyFloatingJoint)
# ----------------------------------------------------------------------------------------------
# Joint-frame axes expressed in the Lenhart frames: x' = +y (tibial long axis), y' = +x
# (anterior, floating axis at zero), z' = -z (medial, flexion axis).  R_FT = C · Rz(f) Ry(a) Rx(i) · Cᵀ
_C = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])


def _rpy(roll: float, pitch: float, yaw: float) -> np.ndarray:
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _R_fast(flexion: float, adduction: float, internal: float) -> np.ndarray:
    """Scalar, allocation-light version of :func:`knee_drake.model.kinematics.R_from_jcs` used in the
    solver's inner loop (tested equal)."""
    return _C @ _rpy(internal, adduction, flexion) @ _C.T


def pose(q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """(R_FT, t_F) of the tibia frame in the femur frame for ``q`` (rad, m)."""
    q = np.asarray(q, dtype=float)
    return _R_fast(q[0], q[1], q[2]), q[3:6].copy()


def tibia_point_in_femur(q: Sequence[float], p_T: Sequence[float]) -> np.ndarray:
    R, t = pose(q)
    return R @ np.asarray(p_T, dtype=float) + t


# ----------------------------------------------------------------------------------------------
# Constraints
# ----------------------------------------------------------------------------------------------
@dataclass
class Link:
    """Rigid link (isometric fibre) between a femoral and a tibial point. ``length_m=None``
    means: its length at the 0° pose (frames coincide, q = 0)."""

    name: str
    p_femur_m: np.ndarray
    p_tibia_m: np.ndarray
    length_m: float | None = None

    def __post_init__(self):
        self.p_femur_m = np.asarray(self.p_femur_m, dtype=float)
        self.p_tibia_m = np.asarray(self.p_tibia_m, dtype=float)
        if self.length_m is None:
            self.length_m = float(np.linalg.norm(self.p_tibia_m - self.p_femur_m))

    def current_length(self, R, t) -> float:
        return float(np.linalg.norm(R @ self.p_tibia_m + t - self.p_femur_m))

    def residual(self, R, t) -> float:
        return self.current_length(R, t) - self.length_m


@dataclass
class SpherePlane:
    """A femoral sphere (centre, radius) resting on a tibial plane (point, outward normal)."""

    name: str
    centre_femur_m: np.ndarray
    radius_m: float
    plane_point_tibia_m: np.ndarray
    plane_normal_tibia: np.ndarray

    def __post_init__(self):
        self.centre_femur_m = np.asarray(self.centre_femur_m, dtype=float)
        self.plane_point_tibia_m = np.asarray(self.plane_point_tibia_m, dtype=float)
        n = np.asarray(self.plane_normal_tibia, dtype=float)
        self.plane_normal_tibia = n / np.linalg.norm(n)

    def residual(self, R, t) -> float:
        n = R @ self.plane_normal_tibia
        p = R @ self.plane_point_tibia_m + t
        return float((self.centre_femur_m - p) @ n - self.radius_m)

    def contact_point_tibia(self, R, t) -> np.ndarray:
        """Foot of the sphere centre on the plane, in the tibia frame."""
        c_T = R.T @ (self.centre_femur_m - t)
        n = self.plane_normal_tibia
        return c_T - ((c_T - self.plane_point_tibia_m) @ n) * n


@dataclass
class PointOnSurface:
    """A tibial point on a femoral surface given by a signed-distance function ``sdf(p_F) -> m``
    (zero on the surface)."""

    name: str
    point_tibia_m: np.ndarray
    sdf_femur: Callable[[np.ndarray], float]

    def __post_init__(self):
        self.point_tibia_m = np.asarray(self.point_tibia_m, dtype=float)

    def residual(self, R, t) -> float:
        return float(self.sdf_femur(R @ self.point_tibia_m + t))


Constraint = Link | SpherePlane | PointOnSurface


def residuals(constraints: Sequence[Constraint], q: Sequence[float]) -> np.ndarray:
    R, t = pose(q)
    return np.array([c.residual(R, t) for c in constraints])


# ----------------------------------------------------------------------------------------------
# Energies (for the minimum-energy path of under-constrained mechanisms)
# ----------------------------------------------------------------------------------------------
@dataclass
class Bundle:
    """A non-isometric ligament bundle with the Blankevoort / Eq. 3.2 law (SI)."""

    name: str
    p_femur_m: np.ndarray
    p_tibia_m: np.ndarray
    slack_length_m: float
    k_N_per_strain: float
    eps1: float = 0.03

    def __post_init__(self):
        self.p_femur_m = np.asarray(self.p_femur_m, dtype=float)
        self.p_tibia_m = np.asarray(self.p_tibia_m, dtype=float)

    def energy(self, L: float) -> float:
        """∫F dL with F = K1 (L−L0)² up to 2ε1, K2 [L − (1+ε1) L0] beyond (J)."""
        L0, e1 = self.slack_length_m, self.eps1
        K2 = self.k_N_per_strain / L0  # N/m
        K1 = K2 / (4.0 * e1 * L0)  # N/m²
        d = L - L0
        if d <= 0.0:
            return 0.0
        dt = 2.0 * e1 * L0
        if d <= dt:
            return K1 * d**3 / 3.0
        Et = K1 * dt**3 / 3.0
        # F = K2 (L - (1+e1) L0) = K2 (d - e1 L0)
        return Et + K2 * (0.5 * (d**2 - dt**2) - e1 * L0 * (d - dt))

    def force(self, L: float) -> float:
        L0, e1 = self.slack_length_m, self.eps1
        K2 = self.k_N_per_strain / L0
        K1 = K2 / (4.0 * e1 * L0)
        d = L - L0
        if d <= 0:
            return 0.0
        if d <= 2 * e1 * L0:
            return K1 * d * d
        return K2 * (d - e1 * L0)


@dataclass
class BundleEnergy:
    bundles: list[Bundle]

    def __call__(self, q) -> float:
        R, t = pose(q)
        return sum(b.energy(float(np.linalg.norm(R @ b.p_tibia_m + t - b.p_femur_m))) for b in self.bundles)


@dataclass
class GravityEnergy:
    """Potential energy of the tibia in the supine position: gravity along femur −x (posterior)."""

    mass_kg: float = 4.0
    com_tibia_m: np.ndarray = field(default_factory=lambda: np.array([0.006, -0.173, 0.0]))
    g_femur: np.ndarray = field(default_factory=lambda: np.array([-9.81, 0.0, 0.0]))

    def __call__(self, q) -> float:
        p = tibia_point_in_femur(q, self.com_tibia_m)
        return float(-self.mass_kg * (self.g_femur @ p))


@dataclass
class SumEnergy:
    terms: list

    def __call__(self, q) -> float:
        return float(sum(term(q) for term in self.terms))


# ----------------------------------------------------------------------------------------------
# Solver
# ----------------------------------------------------------------------------------------------
@dataclass
class Path:
    """Solution along a flexion grid. ``q`` (n, 6) in rad / m, ``residuals`` (n, k) in m,
    ``sigma_min`` the smallest singular value of the constraint Jacobian (w.r.t. the 5 free
    coordinates, translations in mm), ``energy`` (n,) in J (NaN if none)."""

    flexion_deg: np.ndarray
    q: np.ndarray
    residuals: np.ndarray
    names: list[str]
    sigma_min: np.ndarray
    energy: np.ndarray
    method: str

    def angles_deg(self) -> np.ndarray:
        """(n, 3): flexion, adduction, internal rotation in degrees."""
        return np.degrees(self.q[:, :3])

    def point_in_femur(self, p_T) -> np.ndarray:
        return np.array([tibia_point_in_femur(q, p_T) for q in self.q])

    def translations_mm(self, ref_tibia_m) -> np.ndarray:
        """(n, 3) displacement of a tibial point from its first-row position, femur axes, mm:
        columns anterior(+x), proximal(+y), medial(+ = −z)."""
        p = self.point_in_femur(ref_tibia_m)
        d = (p - p[0]) * 1000.0
        return np.column_stack([d[:, 0], d[:, 1], -d[:, 2]])

    def link_lengths_m(self, links: Sequence[Link]) -> np.ndarray:
        out = np.empty((len(self.q), len(links)))
        for i, q in enumerate(self.q):
            R, t = pose(q)
            for j, l in enumerate(links):
                out[i, j] = l.current_length(R, t)
        return out


_SCALE = np.array([1.0, 1.0, 1e-3, 1e-3, 1e-3])  # free vars: (add, int rad; tx, ty, tz in mm)


def _q_of(flex: float, y: np.ndarray) -> np.ndarray:
    x = y * _SCALE
    return np.array([flex, x[0], x[1], x[2], x[3], x[4]])


def _y_of(q: np.ndarray) -> np.ndarray:
    return np.asarray(q[1:6], dtype=float) / _SCALE


def _res_mm(constraints, flex, y):
    return residuals(constraints, _q_of(flex, y)) * 1000.0


def _jac_mm(constraints, flex, y, h=1e-7):
    r0 = _res_mm(constraints, flex, y)
    J = np.empty((len(r0), 5))
    for j in range(5):
        yp = y.copy()
        yp[j] += h
        ym = y.copy()
        ym[j] -= h
        J[:, j] = (_res_mm(constraints, flex, yp) - _res_mm(constraints, flex, ym)) / (2 * h)
    return J


def _project(constraints, flex, y, iters=20, tol_mm=1e-10):
    """Gauss–Newton minimal-norm projection onto the constraint manifold (k ≤ 5)."""
    for _ in range(iters):
        r = _res_mm(constraints, flex, y)
        if np.max(np.abs(r)) < tol_mm:
            break
        J = _jac_mm(constraints, flex, y)
        if not (np.all(np.isfinite(J)) and np.all(np.isfinite(r))):
            break
        try:
            y = y - np.linalg.lstsq(J, r, rcond=None)[0]
        except np.linalg.LinAlgError:
            break
    return y


def _solve_at(constraints, flex, y0, energy, tol_mm):
    """Solve the 5 free coordinates at fixed flexion from y0. Returns (y, max|r| mm, fun);
    numerical failures come back as an infinite residual (the caller then sub-steps / reports)."""
    try:
        y, err, fun = _solve_at_raw(constraints, flex, y0, energy, tol_mm)
    except (np.linalg.LinAlgError, ValueError, FloatingPointError):
        return np.asarray(y0, dtype=float), float("inf"), float("nan")
    if not (np.all(np.isfinite(y)) and np.isfinite(err)):
        return np.asarray(y0, dtype=float), float("inf"), float("nan")
    return y, err, fun


def _solve_at_raw(constraints, flex, y0, energy, tol_mm):
    k = len(constraints)
    if energy is not None and k < 5:
        E = lambda y: energy(_q_of(flex, y))  # noqa: E731
        cons = [{"type": "eq", "fun": lambda y: _res_mm(constraints, flex, y)}]
        y_start = _project(constraints, flex, y0.copy())
        sol = minimize(E, y_start, method="SLSQP", constraints=cons,
                       options={"ftol": 1e-14, "maxiter": 500})
        y = _project(constraints, flex, sol.x)
        r = _res_mm(constraints, flex, y)
        return y, float(np.max(np.abs(r))), E(y)
    if k == 0:
        raise KneeDrakeError("solve_path: no constraints given")
    sol = least_squares(lambda y: _res_mm(constraints, flex, y), y0, method="lm" if k >= 5 else "trf",
                        xtol=1e-15, ftol=1e-15, gtol=1e-15, max_nfev=2000)
    y = sol.x
    r = _res_mm(constraints, flex, y)
    return y, float(np.max(np.abs(r))), float("nan")


def _conflict_report(constraints, flex, y0, energy, tol_mm) -> list[str]:
    """Which constraints conflict: those whose removal makes the rest solvable at ``flex``."""
    names = [c.name for c in constraints]
    culprits = []
    if len(constraints) > 1:
        for j in range(len(constraints)):
            sub = [c for i, c in enumerate(constraints) if i != j]
            try:
                en = energy if len(sub) < 5 else None
                if len(sub) < 5 and en is None:
                    _, err, _ = _solve_at(sub, flex, y0, None, tol_mm)
                else:
                    _, err, _ = _solve_at(sub, flex, y0, en, tol_mm)
            except Exception:  # noqa: BLE001
                continue
            if err < tol_mm:
                culprits.append(names[j])
    return culprits


def solve_path(
    constraints: Sequence[Constraint],
    flexion_deg_grid: Sequence[float],
    energy: Callable[[np.ndarray], float] | None = None,
    q0: Sequence[float] | None = None,
    tol_m: float = 1e-9,
    max_jump_deg: float = 3.0,
    max_jump_mm: float = 3.0,
    min_substep_deg: float = 1e-3,
) -> Path:
    """Solve the pose at each flexion of ``flexion_deg_grid`` (degrees, monotonic) by continuation.

    ``energy(q) -> J`` is required when fewer than 5 constraints are given (minimum-energy path,
    SLSQP). A step is accepted when all residuals are below ``tol_m`` and the change of the solution
    per degree of flexion stays below ``max_jump_deg`` / ``max_jump_mm``; otherwise the step is
    halved down to ``min_substep_deg`` and then :class:`KneeDrakeError` is raised naming the angle
    and the conflicting constraints.
    """
    constraints = list(constraints)
    k = len(constraints)
    names = [c.name for c in constraints]
    if k < 5 and energy is None:
        raise KneeDrakeError(
            f"solve_path: {k} constraints ({', '.join(names)}) leave {5 - k} DOF free at fixed flexion; "
            "give an energy (e.g. BundleEnergy + GravityEnergy) for a minimum-energy path")
    grid = np.asarray(flexion_deg_grid, dtype=float)
    tol_mm = tol_m * 1000.0
    y = np.zeros(5) if q0 is None else _y_of(np.asarray(q0, dtype=float))
    flex_prev = grid[0]
    out_q, out_r, out_s, out_e = [], [], [], []

    y_last = [y]

    def fail(angle_deg, y_here, why):
        culprits = _conflict_report(constraints, math.radians(angle_deg), y_here, energy, tol_mm)
        r = _res_mm(constraints, math.radians(angle_deg), y_here)
        worst = ", ".join(f"{n}: {v:+.3g} mm" for n, v in sorted(zip(names, r), key=lambda z: -abs(z[1]))[:4])
        msg = f"mechanism locks at flexion {angle_deg:.2f} deg ({why}); constraints: {', '.join(names)}."
        if np.max(np.abs(r)) > tol_mm:
            msg += f" Largest residuals of the best fit: {worst}."
        if culprits and len(culprits) < len(names):
            msg += f" Conflicting constraints (removing any one of them frees the motion): {', '.join(culprits)}."
        # the constraints that become dependent: left singular vector of the smallest singular
        # value of the constraint Jacobian at the last accepted pose
        J = _jac_mm(constraints, math.radians(angle_deg), y_last[0])
        U, S, _ = np.linalg.svd(J, full_matrices=True)
        if len(S) and J.shape[0] <= 5:
            u = np.abs(U[:, len(S) - 1])
            dep = [names[i] for i in np.argsort(-u) if u[i] > 0.2]
            msg += (f" Jacobian singular values {np.array2string(S, precision=3)} (mm/rad); the constraints "
                    f"becoming dependent (rank drop / end of the branch): {', '.join(dep)}.")
        elif not culprits or len(culprits) == len(names):
            msg += (" Over-constrained: removing any one constraint leaves a solvable set, so the conflict "
                    "involves all of " + ", ".join(names) + ".")
        raise KneeDrakeError(msg)

    # first point: solve from y (q0 or zeros)
    y, err, e = _solve_at(constraints, math.radians(grid[0]), y, energy, tol_mm)
    if err > tol_mm:
        fail(grid[0], y, f"no pose satisfies the constraints, max residual {err:.3g} mm")
    dy_rate = None  # dy/dflexion (per degree) for the predictor
    y_last[0] = y
    for idx, f_deg in enumerate(grid):
        if idx > 0:
            f_a, y_a = flex_prev, y
            step = f_deg - f_a
            while True:
                f_b = min(f_a + step, f_deg) if step > 0 else max(f_a + step, f_deg)
                h = f_b - f_a
                guess = y_a + (dy_rate * h if dy_rate is not None else 0.0)
                y_b, err, e_b = _solve_at(constraints, math.radians(f_b), guess, energy, tol_mm)
                d = np.abs(y_b - y_a)
                jump = (np.degrees(d[:2]).max() > max_jump_deg * max(abs(h), 1.0)
                        or d[2:].max() > max_jump_mm * max(abs(h), 1.0))
                if err <= tol_mm and not jump:
                    dy_rate = (y_b - y_a) / h
                    f_a, y_a, e = f_b, y_b, e_b
                    y_last[0] = y_a
                    if f_a == f_deg:
                        break
                    step = math.copysign(min(abs(step) * 2, abs(f_deg - f_a)), step)
                    continue
                step /= 2.0
                if abs(step) < min_substep_deg:
                    why = ((f"no pose within {tol_m:.1e} m (max residual {err:.3g} mm)" if np.isfinite(err)
                            else "the solver did not converge") if err > tol_mm
                           else "the solution jumps (branch change / singular configuration)")
                    fail(f_b, y_b if err > tol_mm else y_a, why)
            y = y_a
            flex_prev = f_deg
        q = _q_of(math.radians(f_deg), y)
        out_q.append(q)
        out_r.append(residuals(constraints, q))
        J = _jac_mm(constraints, math.radians(f_deg), y)
        s = np.linalg.svd(J, compute_uv=False)
        out_s.append(float(s.min()))
        out_e.append(e if energy is not None else float("nan"))
    method = "least_squares (LM) continuation" if (k >= 5 or energy is None) else \
        "SLSQP minimum energy subject to constraints + Gauss-Newton projection, continuation"
    return Path(grid, np.array(out_q), np.array(out_r), names, np.array(out_s), np.array(out_e), method)


# ----------------------------------------------------------------------------------------------
# Data loaders
# ----------------------------------------------------------------------------------------------
def load_feikes2003(csv_path) -> list[Constraint]:
    """The Feikes et al. 2003 generic right knee (3 isometric links + 2 sphere–plane contacts)
    from ``sdf/feikes2003/feikes2003_generic_right_knee.csv`` (mm, X anterior, Y proximal, Z lateral;
    tibia frame = femur frame at full extension)."""
    import csv

    pts = {}
    with open(csv_path, newline="") as fh:
        for row in csv.DictReader(fh):
            try:
                pts[row["point"]] = np.array([float(row["x_mm"]), float(row["y_mm"] or "nan"),
                                              float(row["z_mm"] or "nan")]) / 1000.0
            except ValueError:
                continue
    cons: list[Constraint] = []
    for lig in ("ACL", "PCL", "MCL"):
        cons.append(Link(lig, pts[f"{lig}_femur"], pts[f"{lig}_tibia"]))
    for side in ("medial", "lateral"):
        c = pts[f"{side}_centre_femur"]
        p = pts[f"{side}_contact_tibia"]
        n = pts[f"tibial_plateau_normal_{side}"] * 1000.0
        n = n / np.linalg.norm(n)
        r = float((c - p) @ n)  # distance of the centre to the plane at full extension
        cons.append(SpherePlane(f"{side}_contact", c, r, p, n))
    return cons


def load_fibres_csv(csv_path) -> dict[str, dict]:
    """Rows of an ``sdf/lenhart2015/*.csv`` fibre/bundle table keyed by name, points in m."""
    import csv

    out = {}
    with open(csv_path, newline="") as fh:
        for row in csv.DictReader(fh):
            d = dict(row)
            d["p_femur_m"] = np.array([float(row[f"femur_{a}_mm"]) for a in "xyz"]) / 1000.0
            d["p_tibia_m"] = np.array([float(row[f"tibia_{a}_mm"]) for a in "xyz"]) / 1000.0
            out[row["name"]] = d
    return out


def bundles_from_csv(csv_path, exclude: Sequence[str] = ()) -> list[Bundle]:
    """:class:`Bundle` list from an ``sdf/<anatomy>/ligaments.csv`` table."""
    rows = load_fibres_csv(csv_path)
    out = []
    for name, r in rows.items():
        if name in exclude:
            continue
        eps1 = float(r.get("eps1") or 0.03)
        out.append(Bundle(name, r["p_femur_m"], r["p_tibia_m"], float(r["slack_length_mm"]) / 1000.0,
                          float(r["k_N_per_strain"]), eps1))
    return out


_SPHERE_GROUPS = ("condyles", "spheres", "condyle_spheres")
_PLANE_GROUPS = ("plateaus", "planes", "plateau_planes")


def _first(d: dict, keys):
    for k in keys:
        if isinstance(d, dict) and k in d and d[k] is not None:
            return d[k]
    return None


def spherical_contacts_from_yaml(path) -> list[SpherePlane]:
    """Medial / lateral :class:`SpherePlane` contacts of the spherical model (M1) from an
    ``sdf/<anatomy>/contact.yaml`` (``condyles: {medial: {centre_mm, radius_mm,
    cartilage_offset_mm}}``, ``plateaus: {medial: {point_mm, normal}}``; ``spheres`` / ``planes``
    are accepted as group names, ``cartilage_mm`` as the offset). If a plane has no point it is put
    at the 0° contact. The constraint radius is the centre–plane distance at the 0° pose (frames
    coincide), so the 0° pose is in contact (equal to radius + cartilage offset for the committed
    Lenhart fits)."""
    import yaml

    with open(path) as fh:
        data = yaml.safe_load(fh) or {}
    spheres = _first(data, _SPHERE_GROUPS)
    planes = _first(data, _PLANE_GROUPS)
    if not isinstance(spheres, dict) or not isinstance(planes, dict):
        raise KneeDrakeError(f"{path}: needs groups {_SPHERE_GROUPS[0]!r} and {_PLANE_GROUPS[0]!r} "
                             "with 'medial' and 'lateral' entries")
    out = []
    for side in ("medial", "lateral"):
        sph, pla = spheres.get(side), planes.get(side)
        c = _first(sph, ("centre_mm", "center_mm"))
        r = _first(sph, ("radius_mm",))
        n = _first(pla, ("normal",))
        if c is None or r is None or n is None:
            raise KneeDrakeError(f"{path}: {side}: needs centre_mm and radius_mm (sphere) and normal (plane)")
        c = np.asarray(c, dtype=float) / 1000.0
        r = float(r) / 1000.0 + float(_first(sph, ("cartilage_offset_mm", "cartilage_mm")) or 0.0) / 1000.0
        n = np.asarray(n, dtype=float)
        n = n / np.linalg.norm(n)
        p = _first(pla, ("point_mm",))
        p = c - r * n if p is None else np.asarray(p, dtype=float) / 1000.0
        r0 = float((c - p) @ n)
        out.append(SpherePlane(f"{side}_sphere_plane", c, r0, p, n))
    return out


def load_sancisi2017(csv_path) -> list[Constraint]:
    """The Sancisi et al. 2017 knee (Meccanica 52:695–711; parameters as coded in the bioNC
    example ``knee_sancisi.py``, ``data/parallel_mechanism/sancisi2017_bionc_knee.csv``): 3 isometric
    links ACL, PCL, MCL + 2 sphere–plane contacts (medial, lateral), a 1-DOF mechanism fitted to
    a cadaver knee's passive motion. Frames (m): X anterior, Y proximal, Z lateral (right knee),
    femur points about the distal femoral origin, tibia points about the proximal tibial origin;
    the two frames coincide at the reference pose (q = 0). Link lengths and sphere radii are their
    values at q = 0 (they agree with the paper's lengths / radii within 0.5 mm / 0.15 mm, see
    ``sdf/sancisi2017/README.md``); the LCL points of the file are not a constraint."""
    import csv

    pts = {}
    with open(csv_path, newline="") as fh:
        for row in csv.DictReader(fh):
            if row["segment"] not in ("THIGH", "SHANK"):
                continue
            try:
                pts[row["point"].split("(")[0]] = np.array([float(row[f"{a}_m"]) for a in "xyz"])
            except (KeyError, ValueError) as e:
                raise KneeDrakeError(f"{csv_path}: point {row.get('point')!r}: bad coordinates ({e})") from e
    need = [f"{l}_{s}" for l in ("ACL", "PCL", "MCL") for s in ("femur", "shank")] + \
        [f"{s}_{k}" for s in ("medial", "lateral") for k in ("centre_femur", "contact_shank", "normal_shank")]
    missing = [n for n in need if n not in pts]
    if missing:
        raise KneeDrakeError(f"{csv_path}: missing points {', '.join(missing)}")
    cons: list[Constraint] = [Link(l, pts[f"{l}_femur"], pts[f"{l}_shank"]) for l in ("ACL", "PCL", "MCL")]
    for side in ("medial", "lateral"):
        c, p = pts[f"{side}_centre_femur"], pts[f"{side}_contact_shank"]
        n = pts[f"{side}_normal_shank"] / np.linalg.norm(pts[f"{side}_normal_shank"])
        cons.append(SpherePlane(f"{side}_contact", c, float((c - p) @ n), p, n))
    return cons
