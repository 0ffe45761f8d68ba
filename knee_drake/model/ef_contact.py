"""Geometry of the elastic-foundation contact (Smith2018ArticularContactForce as lenhart2015.osim
configures it): triangle meshes, ray casting along each casting face's normal, per-face proximity,
and the integrated force / moment / area / peak pressure, per compartment. The law itself
(pressure of a depth) is knee_drake.laws.elastic_foundation. docs/jam_audit.md item 8 uses it.

Conventions: a casting mesh's face normals point out of its cartilage, towards the partner. A face's
ray starts at its centroid and runs along -n (into its own layer) over [min_proximity,
max_proximity] m; the first crossing of the target surface whose face looks back at the caster
(n_target . n_cast < 0) gives the proximity d (> 0: the surfaces overlap by d along the ray). The
pressure acts on the casting face along -n: the force on the casting body is -sum p A n.
Vectorised numpy; candidates by a k-d tree on the target's face centroids (scipy).
"""

from __future__ import annotations

import itertools
import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.spatial import cKDTree

from knee_drake.errors import KneeDrakeError
from knee_drake.laws import elastic_foundation as ef


@dataclass
class TriMesh:
    """A triangle mesh: vertices (n, 3) m, faces (m, 3) int; centroids, unit normals, areas derived."""

    vertices: np.ndarray
    faces: np.ndarray
    name: str = ""
    _tree: object = field(default=None, repr=False)

    def __post_init__(self):
        self.vertices = np.asarray(self.vertices, float)
        self.faces = np.asarray(self.faces, int)
        tri = self.vertices[self.faces]
        self.centroids = tri.mean(axis=1)
        cr = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        dbl = np.linalg.norm(cr, axis=1)
        self.areas = 0.5 * dbl
        self.normals = cr / np.where(dbl > 0.0, dbl, 1.0)[:, None]
        # largest centroid-to-vertex distance: every point of a face is this close to its centroid
        self.radius = float(np.linalg.norm(tri - self.centroids[:, None, :], axis=2).max()) if len(tri) else 0.0

    @property
    def tree(self) -> cKDTree:
        if self._tree is None:
            self._tree = cKDTree(self.centroids)
        return self._tree

    def transformed(self, R: np.ndarray, p: np.ndarray) -> "TriMesh":
        """This mesh with its vertices mapped by x -> R x + p."""
        return TriMesh(self.vertices @ np.asarray(R, float).T + np.asarray(p, float), self.faces, self.name)


def read_mesh(path) -> TriMesh:
    """A triangle mesh from an STL (ASCII or binary; vertices merged to 1e-9 m) or a Wavefront OBJ
    (``v`` / ``f`` lines, polygons fanned), coordinates as stored (m)."""
    path = Path(path)
    if not path.exists():
        raise KneeDrakeError(f"elastic foundation: mesh file not found: {path}")
    if path.suffix.lower() == ".obj":
        V, F = [], []
        for line in path.read_text().splitlines():
            t = line.split()
            if not t:
                continue
            if t[0] == "v":
                V.append([float(x) for x in t[1:4]])
            elif t[0] == "f":
                idx = [int(x.split("/")[0]) for x in t[1:]]
                idx = [i - 1 if i > 0 else len(V) + i for i in idx]
                F.extend([idx[0], idx[k], idx[k + 1]] for k in range(1, len(idx) - 1))
        return TriMesh(np.array(V, float), np.array(F, int), path.stem)
    if path.suffix.lower() != ".stl":
        raise KneeDrakeError(f"elastic foundation: mesh must be .stl or .obj, got {path}")
    raw = path.read_bytes()
    n = struct.unpack("<I", raw[80:84])[0] if len(raw) >= 84 else -1
    if len(raw) == 84 + 50 * n:  # binary
        rec = np.frombuffer(raw, dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]), count=n, offset=84)
        P = rec["v"].reshape(-1, 3).astype(float)
    else:
        P = np.array([[float(x) for x in line.split()[1:4]] for line in raw.decode("ascii", "replace").splitlines()
                      if line.lstrip().startswith("vertex")], float)
    uniq, inv = np.unique(np.round(P, 9), axis=0, return_inverse=True)
    return TriMesh(uniq, inv.reshape(-1, 3), path.stem)


def cast_rays(origins: np.ndarray, directions: np.ndarray, target: TriMesh, t_min: float, t_max: float,
              facing: np.ndarray | None = None, step: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """First crossing of each ray x = o + t u (``origins``, unit ``directions`` (n, 3), m) with
    ``target`` for t in [t_min, t_max] (m). ``facing`` (n, 3) or None: only target faces with
    n_target . facing < 0 count. Returns (t (n,) m, nan where none; target face index (n,), -1)."""
    o = np.asarray(origins, float)
    u = np.asarray(directions, float)
    n = len(o)
    t_hit = np.full(n, np.nan)
    f_hit = np.full(n, -1, int)
    if n == 0 or len(target.faces) == 0:
        return t_hit, f_hit
    # candidates: target faces whose centroid is within radius + step/2 of a sample along the ray
    s = step if step is not None else max(target.radius, 2e-4)
    ns = int(np.ceil((t_max - t_min) / s)) + 1
    ts = np.linspace(t_min, t_max, ns)
    half = 0.5 * (ts[1] - ts[0]) if ns > 1 else 0.0
    pts = o[:, None, :] + ts[None, :, None] * u[:, None, :]
    lists = target.tree.query_ball_point(pts.reshape(-1, 3), r=target.radius + half + 1e-12)
    counts = np.fromiter(map(len, lists), dtype=np.int64, count=len(lists))
    if counts.sum() == 0:
        return t_hit, f_hit
    fi = np.fromiter(itertools.chain.from_iterable(lists), dtype=np.int64, count=int(counts.sum()))
    ri = np.repeat(np.arange(len(lists)) // ns, counts)  # duplicates (one face seen from two samples) are harmless
    if facing is not None:
        keep = np.einsum("ij,ij->i", target.normals[fi], np.asarray(facing, float)[ri]) < 0.0
        ri, fi = ri[keep], fi[keep]
    tri = target.vertices[target.faces[fi]]
    # Moller-Trumbore ray-triangle intersection
    e1, e2 = tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    pv = np.cross(u[ri], e2)
    det = np.einsum("ij,ij->i", e1, pv)
    ok = np.abs(det) > 1e-18
    inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
    tv = o[ri] - tri[:, 0]
    bu = np.einsum("ij,ij->i", tv, pv) * inv
    qv = np.cross(tv, e1)
    bv = np.einsum("ij,ij->i", u[ri], qv) * inv
    t = np.einsum("ij,ij->i", e2, qv) * inv
    eps = 1e-12
    ok &= (bu >= -eps) & (bv >= -eps) & (bu + bv <= 1.0 + eps) & (t >= t_min) & (t <= t_max)
    ri, fi, t = ri[ok], fi[ok], t[ok]
    order = np.lexsort((t, ri))  # per ray, smallest t first
    ri, fi, t = ri[order], fi[order], t[order]
    first = np.concatenate([[True], ri[1:] != ri[:-1]]) if len(ri) else np.zeros(0, bool)
    t_hit[ri[first]] = t[first]
    f_hit[ri[first]] = fi[first]
    return t_hit, f_hit


def layer_thickness(mesh: TriMesh, back: TriMesh, h_min: float, h_max: float, fallback: float) -> np.ndarray:
    """Per-face layer thickness (m): the distance from each face centroid along -n to the ``back``
    (bone) mesh (same frame), clipped to [h_min, h_max]; ``fallback`` where the ray misses within
    2 h_max (use_variable_thickness of Smith2018ContactMesh, as its property text describes)."""
    t, _ = cast_rays(mesh.centroids, -mesh.normals, back, 0.0, 2.0 * h_max)
    h = np.where(np.isnan(t), fallback, t)
    return np.clip(h, h_min, h_max)


@dataclass
class EFSettings:
    """One Smith2018ArticularContactForce with its two Smith2018ContactMesh (SI)."""

    E_cast: float = 1.0e7
    nu_cast: float = 0.45
    h_cast: float = 3.0e-3
    E_target: float = 1.0e7
    nu_target: float = 0.45
    h_target: float = 3.0e-3
    min_proximity: float = 0.0
    max_proximity: float = 0.02
    formulation: str = "linear"
    lumped: bool = True
    #: per-face thickness arrays (m) for use_variable_thickness; None = the uniform h_*
    h_cast_faces: np.ndarray | None = None
    h_target_faces: np.ndarray | None = None
    #: only target faces that look back at the caster (n_t . n_c < 0) are hit
    facing_only: bool = True


#: lenhart2015.osim tf_contact and pf_contact (both identical; lenhart2015_acld.osim too):
#: E 10 MPa, nu 0.45, thickness 3 mm on every mesh, use_variable_thickness false, lumped, linear,
#: proximity 0 ... 0.02 m.
LENHART2015 = EFSettings()


def evaluate(casting: TriMesh, target: TriMesh, R_TC: np.ndarray, p_TC: np.ndarray,
             settings: EFSettings = LENHART2015, groups: dict | None = None) -> dict:
    """The elastic-foundation contact of ``casting`` (in its body frame C) on ``target`` (frame T),
    with C at (``R_TC``, ``p_TC`` m) in T. ``groups`` {name: boolean mask over casting faces} adds
    per-group results. Returns {"depth_m" (m,), "pressure_Pa" (m,), "target_face" (m,),
    "total": result, name: result...}; each result: "force_C" (3,) N on the casting body in C,
    "force_T" (3,) N in T, "moment_C" (3,) N·m about C's origin in C, "cop_C" (3,) m (the centroid of
    the pressure-weighted face centroids), "area_m2" (faces with p > 0), "max_pressure_Pa",
    "mean_pressure_Pa" (area-weighted over the contact), "max_depth_m", "faces" (count)."""
    R_TC = np.asarray(R_TC, float)
    p_TC = np.asarray(p_TC, float)
    c_T = casting.centroids @ R_TC.T + p_TC
    n_T = casting.normals @ R_TC.T
    s = settings
    t, fi = cast_rays(c_T, -n_T, target, s.min_proximity, s.max_proximity, facing=n_T if s.facing_only else None)
    hit = ~np.isnan(t)
    d = np.where(hit, t, 0.0)
    h1 = s.h_cast if s.h_cast_faces is None else np.asarray(s.h_cast_faces, float)
    h2 = np.full(len(d), s.h_target) if s.h_target_faces is None else np.where(
        fi >= 0, np.asarray(s.h_target_faces, float)[np.maximum(fi, 0)], s.h_target)
    if s.lumped:
        p = ef.lumped_pressure(d, h1, h2, s.E_cast, s.nu_cast, s.E_target, s.nu_target, s.formulation)
    else:
        if s.formulation != "linear":
            raise KneeDrakeError("elastic foundation: the non-lumped model is implemented for the linear formulation only")
        p = ef.series_pressure(d, h1, h2, s.E_cast, s.nu_cast, s.E_target, s.nu_target)
    p = np.where(hit & (d > 0.0), p, 0.0)
    out = {"depth_m": np.where(hit, t, np.nan), "pressure_Pa": p, "target_face": fi}
    f_C = -(p * casting.areas)[:, None] * casting.normals

    def summarise(mask):
        m = mask & (p > 0.0)
        F = f_C[m].sum(axis=0)
        w = (p * casting.areas)[m]
        a = float(casting.areas[m].sum())
        return {"force_C": F, "force_T": R_TC @ F,
                "moment_C": np.cross(casting.centroids[m], f_C[m]).sum(axis=0),
                "cop_C": (casting.centroids[m] * w[:, None]).sum(axis=0) / w.sum() if w.sum() > 0 else np.full(3, np.nan),
                "area_m2": a, "max_pressure_Pa": float(p[m].max()) if m.any() else 0.0,
                "mean_pressure_Pa": float(w.sum() / a) if a > 0 else 0.0,
                "max_depth_m": float(d[m].max()) if m.any() else 0.0, "faces": int(m.sum())}

    out["total"] = summarise(np.ones(len(p), bool))
    for name, mask in (groups or {}).items():
        out[name] = summarise(np.asarray(mask, bool))
    return out


def medial_lateral(mesh: TriMesh) -> dict:
    """{"medial", "lateral"} masks over a tibial mesh's faces in tibia_proximal_r (+z lateral)."""
    z = mesh.centroids[:, 2]
    return {"medial": z < 0.0, "lateral": z >= 0.0}
