"""The constraint-based tibiofemoral model (M2, thesis §3.1): from mechanism to derived knee.

Stages (each a function here, driven by ``tools/generate_constraint_condyles.py`` and by the
``constraint_trace`` experiment):

1. **mechanism** (:func:`build_mechanism`): rigid links + (optionally) contacts, solved 0→90° by
   :func:`knee_drake.model.mechanism.solve_path`. Two structures (``reference``):

   * ``thesis_4link`` — the thesis's: the isometric fibres aACL, aPCL, aMCL, dMCL (chosen by
     ``tools/isometry_search.py`` along the spherical model's path, ``isometric_fibres.csv``) as
     rigid links; the two remaining DOF at fixed flexion follow the quasi-static minimum energy
     of the other bundles + gravity. Optional 5th link pACL or pPCL (``fifth_link``).
   * ``surface_contact`` — a Feikes-style 1-DOF mechanism: 3 links (aACL, aPCL and aMCL, the
     same fibres) + 2 **contacts**: the Table 3.1 tibial contact point of each compartment must
     lie on the *real* femoral articular surface (Lenhart subchondral bone + cartilage layer,
     ``meshes/femur_articular_coarse.obj``) — a :class:`ContactOnSurface` constraint with a signed
     distance grid of the mesh. The contact points, not an energy, decide the rotation.
     (``fifth_link`` adds dMCL / pACL / pPCL: over-constrained, it must lock with a clear error.)
     Finding: it locks at ~0.4° (constraint_based/README.md).
   * ``mesh_isometric`` — the thesis's structure with fibres chosen isometric along the
     mesh-contact knee's passive flexion (real articular surfaces) instead of the spherical path
     (``isometric_fibres_mesh_reference.csv``, ``tools/generate_constraint_condyles.py
     --mesh-reference``).
   * ``sancisi2017`` — the thesis's structure with fibres chosen isometric along the Sancisi et
     al. 2017 knee's passive motion (a 5-5 mechanism fitted to a cadaver knee) mapped onto the
     Lenhart frames (:func:`sancisi2017_reference_path`, ``isometric_fibres_sancisi2017.csv``).

2. **trace** (:func:`trace`, ``condyle_method``): ``table_3_1`` — the Table 3.1 points traced in
   the femur frame (:func:`knee_drake.model.condyles.generate_condyles`, the thesis's); ``envelope`` —
   the envelope of the plateau plane along the path (a conjugate surface,
   :func:`knee_drake.model.condyles.generate_envelope_condyles`, trimmed at folds by
   :func:`trim_envelope`) → profile, sphere chain (1 mm spacing, 3 mm radius), tube mesh.

3. **derived model** (:func:`write_constraint_sdf`): ``knee_spherical.sdf`` with the two condyle
   spheres replaced by the sphere chains (point contact on the same plateau boxes), links replaced
   by the 12 ligament bundles; run by ``knee.articular: constraint_based``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

from knee_drake import paths
from knee_drake.config.constraint import FIFTH_LINKS, REFERENCES
from knee_drake.config.knee import CONSTRAINT_BUNDLES
from knee_drake.model import mechanism as mech
from knee_drake.model.condyles import (ContactPoints, generate_condyles, generate_envelope_condyles,
                                 plateaus_from_contacts, table_3_1_contact_points)
from knee_drake.errors import KneeDrakeError
from knee_drake.model.kinematics import jcs_angles

ROOT = paths.DATA_ROOT

#: Mechanism structures (``constraint.reference``): REFERENCES, from knee_drake.config.constraint.
#: Links of each structure before an optional 5th.
LINKS = {"thesis_4link": ["aACL", "aPCL", "aMCL", "dMCL"], "surface_contact": ["aACL", "aPCL", "aMCL"],
         "mesh_isometric": ["aACL", "aPCL", "aMCL", "dMCL"], "sancisi2017": ["aACL", "aPCL", "aMCL", "dMCL"]}
#: Isometric-fibre table of each structure (``sdf/<anatomy>/``): chosen along the spherical model's
#: path (circular condyles) or along the mesh-contact knee's passive flexion (real articular surfaces).
ISOMETRIC_CSV = {"thesis_4link": "isometric_fibres.csv", "surface_contact": "isometric_fibres.csv",
                 "mesh_isometric": "isometric_fibres_mesh_reference.csv",
                 "sancisi2017": "isometric_fibres_sancisi2017.csv"}
#: Optional 5th constraints (``constraint.fifth_link``; "" = none): FIFTH_LINKS, from knee_drake.config.constraint.
#: SDF file (in ``sdf/<anatomy>/``) of the derived model of each reference.
SDF_NAME = {"thesis_4link": "knee_constraint_based.sdf",
            "surface_contact": "knee_constraint_based_surface_contact.sdf",
            "mesh_isometric": "knee_constraint_based_mesh_isometric.sdf",
            "sancisi2017": "knee_constraint_based_sancisi2017.sdf"}
#: Folder (in ``sdf/<anatomy>/``) of the generated condyles of each reference.
OUT_DIR = {"thesis_4link": "constraint_based", "surface_contact": "constraint_based/surface_contact",
           "mesh_isometric": "constraint_based/mesh_isometric", "sancisi2017": "constraint_based/sancisi2017"}
#: How the femoral condyles are generated from the traced path (``knee.condyle_method``):
#: ``table_3_1`` — the thesis's: Table 3.1 tibial contact points carried into the femur frame;
#: ``envelope`` — the envelope of the plateau plane along the path (a conjugate surface,
#: :func:`knee_drake.model.condyles.generate_envelope_condyles`).
CONDYLE_METHODS = ("table_3_1", "envelope")
#: Spheres of an envelope chain cut by the plateau plane at another pose of the path by more than
#: this (m) are removed (the swept-volume boundary keeps only the uncut part of the envelope).
ENVELOPE_TRIM_M = 0.05e-3


def sdf_name(reference: str = "thesis_4link", condyle_method: str = "table_3_1") -> str:
    """File name (in ``sdf/<anatomy>/``) of the derived model of a mechanism and condyle method."""
    if reference not in SDF_NAME or condyle_method not in CONDYLE_METHODS:
        raise KneeDrakeError(f"no derived model for reference {reference!r} / condyle method {condyle_method!r}")
    name = SDF_NAME[reference]
    return name if condyle_method == "table_3_1" else name.replace(".sdf", "_envelope.sdf")


def out_dir(reference: str = "thesis_4link", condyle_method: str = "table_3_1") -> str:
    """Folder (in ``sdf/<anatomy>/``) of the generated condyles of a mechanism and condyle method."""
    if reference not in OUT_DIR or condyle_method not in CONDYLE_METHODS:
        raise KneeDrakeError(f"no condyle folder for reference {reference!r} / condyle method {condyle_method!r}")
    return OUT_DIR[reference] + ("" if condyle_method == "table_3_1" else "/envelope")


def anatomy_folder(anatomy: str = "lenhart2015") -> Path:
    return ROOT / "sdf" / anatomy


# ----------------------------------------------------------------------------------------------
# Signed distance of the femoral articular surface (grid, trilinear)
# ----------------------------------------------------------------------------------------------
class GridSDF:
    """Signed distance (m, + outside) of a closed triangle mesh, precomputed on a regular grid
    (``trimesh.proximity.signed_distance``, cached as .npz next to the mesh) and interpolated
    trilinearly. Only the box ``lo..hi`` around the condyles is sampled."""

    def __init__(self, mesh_path, lo_m, hi_m, spacing_m=0.5e-3, cache=True):
        mesh_path = Path(mesh_path)
        lo, hi = np.asarray(lo_m, float), np.asarray(hi_m, float)
        n = np.ceil((hi - lo) / spacing_m).astype(int) + 1
        key = f"{mesh_path.stem}_sdf_{'_'.join(f'{v * 1e3:.0f}' for v in (*lo, *hi))}_{spacing_m * 1e6:.0f}um.npz"
        cache_path = Path("/tmp") / key
        self.lo, self.h, self.n = lo, spacing_m, n
        if cache and cache_path.is_file():
            self.values = np.load(cache_path)["values"]
        else:
            self.values = _signed_distance_grid(mesh_path, lo, n, spacing_m)
            if cache:
                np.savez_compressed(cache_path, values=self.values)

    def __call__(self, p) -> float:
        p = np.asarray(p, float)
        u = (p - self.lo) / self.h
        uc = np.clip(u, 0.0, self.n - 1.0)
        outside = float(np.linalg.norm(u - uc)) * self.h  # beyond the grid: distance to it, added (+)
        u = uc
        i = np.clip(np.floor(u).astype(int), 0, self.n - 2)
        f = u - i
        v = self.values
        x0, y0, z0 = i
        fx, fy, fz = f
        c00 = v[x0, y0, z0] * (1 - fx) + v[x0 + 1, y0, z0] * fx
        c10 = v[x0, y0 + 1, z0] * (1 - fx) + v[x0 + 1, y0 + 1, z0] * fx
        c01 = v[x0, y0, z0 + 1] * (1 - fx) + v[x0 + 1, y0, z0 + 1] * fx
        c11 = v[x0, y0 + 1, z0 + 1] * (1 - fx) + v[x0 + 1, y0 + 1, z0 + 1] * fx
        c0 = c00 * (1 - fy) + c10 * fy
        c1 = c01 * (1 - fy) + c11 * fy
        return float(c0 * (1 - fz) + c1 * fz) + outside


def _signed_distance_grid(mesh_path, lo, n, h, sample_spacing_m=0.15e-3):
    """Signed distance (+ outside, along the outward face normal) at the grid nodes: distance to
    the tangent plane of the nearest of a dense, even sample of the surface (the mesh is an open
    surface patch, so no inside/outside test: the sign comes from the face normal). Error at a node
    ~ spacing² / (8 R): < 1e-4 mm."""
    import trimesh
    from scipy.spatial import cKDTree

    tm = trimesh.load(mesh_path, force="mesh", process=True)
    count = int(tm.area / (sample_spacing_m ** 2)) + 1
    pts, fid = trimesh.sample.sample_surface(tm, 2 * count, seed=0)
    pts = np.vstack([pts, tm.vertices])
    nrm = np.vstack([tm.face_normals[fid], tm.vertex_normals])
    tree = cKDTree(pts)
    axes = [lo[i] + h * np.arange(n[i]) for i in range(3)]
    P = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, 3)
    # near the surface (< 3 mm): the dense sample; farther: the mesh vertices suffice (and keep the
    # k-d tree query fast: an unbounded query of far points visits most of the tree)
    d, j = tree.query(P, workers=-1, distance_upper_bound=3e-3)
    far = ~np.isfinite(d)
    j = np.where(far, 0, j)
    out = np.einsum("ij,ij->i", P - pts[j], nrm[j])
    if np.any(far):
        _, jv = cKDTree(tm.vertices).query(P[far], workers=-1)
        out[far] = np.einsum("ij,ij->i", P[far] - tm.vertices[jv], tm.vertex_normals[jv])
    return out.reshape(n)


def femur_surface_sdf(anatomy: str = "lenhart2015") -> GridSDF:
    """Distance grid of the femoral articular surface (subchondral bone + stand-in cartilage
    layer, ``meshes/femur_articular_coarse.obj``) over the distal condyles (femur frame)."""
    return GridSDF(anatomy_folder(anatomy) / "meshes" / "femur_articular_coarse.obj",
                   lo_m=(-0.032, -0.035, -0.045), hi_m=(0.022, 0.005, 0.045))


@dataclass
class ContactOnSurface:
    """The Table 3.1 tibial contact point of one compartment (which moves with the flexion band)
    lies on the femoral surface, offset by ``offset_m`` (its signed distance at the 0° pose, so the
    0° pose is in contact: the thesis's 'matching the 0° contact point'). Flexion is read from R."""

    name: str
    side: str
    contact_points: ContactPoints
    sdf_femur: object
    offset_m: float = 0.0

    def residual(self, R, t) -> float:
        flex_deg = math.degrees(jcs_angles(R)[0])
        p_T = self.contact_points.point_at(self.side, flex_deg)
        return float(self.sdf_femur(R @ p_T + t)) - self.offset_m


# ----------------------------------------------------------------------------------------------
# Mechanism
# ----------------------------------------------------------------------------------------------
def load_links(names, anatomy: str = "lenhart2015", table: str = "isometric_fibres.csv") -> list[mech.Link]:
    path = anatomy_folder(anatomy) / table
    if not path.is_file():
        raise KneeDrakeError(f"constraint: {path} missing (tools/generate_constraint_condyles.py --mesh-reference)")
    rows = mech.load_fibres_csv(path)
    missing = [n for n in names if n not in rows]
    if missing:
        raise KneeDrakeError(f"constraint: no isometric fibre for {', '.join(missing)} in isometric_fibres.csv; "
                             f"have {', '.join(rows)}")
    return [mech.Link(n, rows[n]["p_femur_m"], rows[n]["p_tibia_m"], float(rows[n]["length_mm"]) / 1000) for n in names]


#: How the derived model represents the mechanism's rigid links (``knee.constraint_bundles``):
#: ``link_line`` — the thesis's (§3, "the rods ... were then removed with string like structures
#: representing the ligaments"): each link's bundle runs between the link's attachments with slack
#: length = the link length, so it is taut, unstrained, along the traced path; ``lenhart`` — the
#: Lenhart mean bundles of ``ligaments.csv`` as they are (the aACL is 11 % below its slack length at 0°).
#: (CONSTRAINT_BUNDLES, the scenario's names, is knee_drake.config.knee's.)


def link_line_bundles(bundles, reference: str = "thesis_4link", anatomy: str = "lenhart2015") -> list:
    """``bundles`` (:class:`knee_drake.model.ligaments.Bundle`) with each bundle named like a link of the
    ``reference`` mechanism moved onto that link: femur/tibia attachments = the link's (m), slack
    length = the link length (m), linear stiffness k (N/strain) kept (K2 = k/L0, K1 = K2/(4 eps1
    L0), the ligaments.csv convention). A link with no bundle of its name is an error."""
    import dataclasses

    links = {lk.name: lk for lk in load_links(LINKS[reference], anatomy, ISOMETRIC_CSV[reference])}
    names = {b.name for b in bundles}
    missing = sorted(set(links) - names)
    if missing:
        raise KneeDrakeError(f"knee.constraint_bundles: link_line needs a bundle named {', '.join(missing)} "
                             f"(ligament set has {', '.join(sorted(names))}); use the bundles12 set or "
                             "constraint_bundles: lenhart")
    out = []
    for b in bundles:
        lk = links.get(b.name)
        if lk is not None:
            k = b.linear_stiffness_N_per_strain
            L0 = lk.length_m
            k2 = k / L0
            b = dataclasses.replace(b, p_a_m=np.array(lk.p_femur_m, float), p_b_m=np.array(lk.p_tibia_m, float),
                                    slack_length_m=L0, k2=k2, k1=k2 / (4.0 * b.eps1 * L0),
                                    source=f"{b.source}; on the {reference} mechanism's {b.name} link, "
                                           f"slack = link length")
        out.append(b)
    return out


def contact_points(anatomy: str = "lenhart2015", max_flexion_deg: float = 90.0) -> ContactPoints:
    folder = anatomy_folder(anatomy)
    return table_3_1_contact_points(mech.spherical_contacts_from_yaml(folder / "contact.yaml"), max_flexion_deg)


@dataclass
class Mechanism:
    reference: str
    constraints: list
    links: list
    energy: object | None
    contact_points: ContactPoints

    @property
    def names(self):
        return [c.name for c in self.constraints]


def build_mechanism(reference: str = "thesis_4link", fifth_link: str = "", anatomy: str = "lenhart2015",
                    max_flexion_deg: float = 90.0) -> Mechanism:
    if reference not in REFERENCES:
        raise KneeDrakeError(f"constraint.reference: must be one of {', '.join(REFERENCES)}, got {reference!r}")
    if fifth_link not in FIFTH_LINKS:
        raise KneeDrakeError(f"constraint.fifth_link: must be one of {', '.join(repr(f) for f in FIFTH_LINKS)}, "
                             f"got {fifth_link!r}")
    names = list(LINKS[reference])
    if fifth_link:
        if fifth_link in names:
            raise KneeDrakeError(f"constraint.fifth_link: {fifth_link} is already a link of {reference}")
        names.append(fifth_link)
    links = load_links(names, anatomy, ISOMETRIC_CSV[reference])
    folder = anatomy_folder(anatomy)
    cp = contact_points(anatomy, max_flexion_deg)
    energy = None
    if reference == "surface_contact":
        # one consistent 0° pose for links and contacts: the MRI pose (q = 0), where the Table 3.1
        # 0° points are defined; link lengths = fibre lengths there (isometric_fibres.csv lengths
        # are at the spherical path's 0° equilibrium, 0.1-0.7 mm different)
        links = [mech.Link(l.name, l.p_femur_m, l.p_tibia_m, None) for l in links]
        sdf = femur_surface_sdf(anatomy)
        contacts = []
        for side in ("medial", "lateral"):
            off = sdf(cp.point_at(side, 0.0))
            contacts.append(ContactOnSurface(f"{side}_contact", side, cp, sdf, off))
    constraints = list(links) + (contacts if reference == "surface_contact" else [])
    if len(constraints) < 5:
        energy = mech.SumEnergy([mech.BundleEnergy(mech.bundles_from_csv(folder / "ligaments.csv", exclude=names)),
                                 mech.GravityEnergy()])
    return Mechanism(reference, constraints, links, energy, cp)


#: Residual tolerance of the solved path (m): rigid links / planes are solved to machine precision;
#: a contact on the trilinear distance grid of a mesh only to ~1 µm (the grid's gradient jumps at
#: cell faces).
TOLERANCE_M = {"thesis_4link": 1e-9, "mesh_isometric": 1e-9, "sancisi2017": 1e-9, "surface_contact": 1e-6}


def solve(mechanism: Mechanism, max_flexion_deg: float = 90.0, step_deg: float = 1.0) -> mech.Path:
    """Solve the mechanism's path 0→max (raises KneeDrakeError when it locks)."""
    grid = np.arange(0.0, max_flexion_deg + 1e-9, step_deg)
    return mech.solve_path(mechanism.constraints, grid, energy=mechanism.energy,
                           tol_m=TOLERANCE_M[mechanism.reference])


def trace(mechanism: Mechanism, path: mech.Path, condyle_method: str = "table_3_1", anatomy: str = "lenhart2015"):
    """Condyles of a solved path: Table 3.1 points traced (the thesis's) or the plateau envelope,
    trimmed where the plateau cuts it at another pose (:data:`ENVELOPE_TRIM_M`)."""
    if condyle_method == "table_3_1":
        return generate_condyles(path, mechanism.contact_points)
    if condyle_method != "envelope":
        raise KneeDrakeError(f"condyle method: must be one of {', '.join(CONDYLE_METHODS)}, got {condyle_method!r}")
    pl = plateaus(anatomy)
    return trim_envelope(generate_envelope_condyles(path, pl), path, pl)


def plateaus(anatomy: str = "lenhart2015") -> dict:
    """The spherical model's plateau planes (``contact.yaml``) as :class:`knee_drake.model.condyles.Plateau`."""
    return plateaus_from_contacts(mech.spherical_contacts_from_yaml(anatomy_folder(anatomy) / "contact.yaml"))


def trim_envelope(geo, path: mech.Path, pl: dict, tol_m: float = ENVELOPE_TRIM_M, step_deg: float = 0.5):
    """Remove the spheres of an envelope chain that the plateau plane cuts (by more than ``tol_m``)
    at any pose of ``path`` (sampled every ``step_deg``): where the path makes the envelope fold
    (a cusp / swallowtail, e.g. a fast change of the rotation rate), a rigid condyle can only be the
    uncut part; the trimmed spheres, the flexion range they were traced at and the depth of the cut
    go to ``geo.meta['trimmed']``. The profile and tube mesh stay the full envelope."""
    F = np.arange(path.flexion_deg[0], path.flexion_deg[-1] + 1e-9, step_deg)
    Q = np.column_stack([np.interp(F, path.flexion_deg, path.q[:, j]) for j in range(6)])
    trimmed = {}
    for side, c in geo.compartments.items():
        p = pl[side]
        worst = np.full(len(c.sphere_centres_m), np.inf)
        for q in Q:
            R, t = mech.pose(q)
            d = ((c.sphere_centres_m - t) @ R - p.point_tibia_m) @ p.normal_tibia - geo.sphere_radius_m
            worst = np.minimum(worst, d)
        keep = worst >= -tol_m
        # flexion at which each sphere was traced: its nearest profile sample
        foot = c.sphere_centres_m[:, None, :] - geo.sphere_radius_m * c.normal_femur[None]
        traced_at = c.flexion_deg[np.argmin(np.linalg.norm(foot - c.profile_femur_m[None], axis=2), axis=1)]
        trimmed[side] = {"removed": int((~keep).sum()), "kept": int(keep.sum()),
                         "removed_traced_at_deg": [float(x) for x in traced_at[~keep]],
                         "deepest_cut_mm": float(-worst.min() * 1e3) if (~keep).any() else 0.0}
        c.sphere_centres_m = c.sphere_centres_m[keep]
        c.sphere_arc_m = c.sphere_arc_m[keep]
    geo.meta["trimmed"] = trimmed
    geo.meta["trim_tolerance_mm"] = tol_m * 1e3
    return geo


# ----------------------------------------------------------------------------------------------
# A published knee's motion as isometry reference (``sancisi2017``)
# ----------------------------------------------------------------------------------------------
SANCISI_CSV = paths.DATA_ROOT / "sdf" / "sancisi2017" / "sancisi2017_bionc_knee.csv"


def sancisi2017_path(flexion_deg, csv_path=SANCISI_CSV) -> mech.Path:
    """The Sancisi et al. 2017 knee (:func:`knee_drake.model.mechanism.load_sancisi2017`) solved over
    ``flexion_deg``, in its own frames."""
    return mech.solve_path(mech.load_sancisi2017(csv_path), flexion_deg, q0=np.zeros(6))


def map_motion_to_anatomy(path: mech.Path, centres_src_m, centres_dst_m) -> mech.Path:
    """Carry a knee's relative motion onto another anatomy's frames.

    Both knees use femur and tibia frames with the same axis layout (x anterior, y proximal, z
    lateral) that coincide at 0°. The JCS rotations are kept as they are; the translation is
    rebuilt so that the point midway between the two femoral condyle centres (``centres_*_m``:
    medial, lateral, (2, 3), femur frame, = tibia frame at 0°), carried by the tibia, is displaced
    relative to the femur by the source knee's displacement of its own midpoint scaled by
    s = |c_lat − c_med|_dst / |c_lat − c_med|_src (the inter-condylar distance ratio):
    t_dst = o_dst + s (R o_src + t_src − o_src) − R o_dst."""
    cs, cd = np.asarray(centres_src_m, float), np.asarray(centres_dst_m, float)
    o_s, o_d = cs.mean(axis=0), cd.mean(axis=0)
    scale = float(np.linalg.norm(cd[1] - cd[0]) / np.linalg.norm(cs[1] - cs[0]))
    q_out = path.q.copy()
    for i, q in enumerate(path.q):
        R, t = mech.pose(q)
        q_out[i, 3:6] = o_d + scale * (R @ o_s + t - o_s) - R @ o_d
    n = len(q_out)
    p = mech.Path(path.flexion_deg.copy(), q_out, np.zeros((n, 1)), [f"mapped ({', '.join(path.names)})"],
                  np.zeros(n), np.full(n, np.nan), f"{path.method}; mapped onto another anatomy, scale {scale:.4f}")
    p.scale = scale
    return p


def sancisi2017_reference_path(flexion_deg, anatomy: str = "lenhart2015", csv_path=SANCISI_CSV) -> mech.Path:
    """The Sancisi 2017 knee's passive motion on ``anatomy``'s frames (:func:`map_motion_to_anatomy`
    with the spherical model's condyle centres of ``contact.yaml``): the isometry reference of the
    ``sancisi2017`` mechanism."""
    src = mech.load_sancisi2017(csv_path)
    dst = mech.spherical_contacts_from_yaml(anatomy_folder(anatomy) / "contact.yaml")
    sp = {c.name.split("_")[0]: c.centre_femur_m for c in src if isinstance(c, mech.SpherePlane)}
    dp = {c.name.split("_")[0]: c.centre_femur_m for c in dst}
    return map_motion_to_anatomy(sancisi2017_path(flexion_deg, csv_path), [sp["medial"], sp["lateral"]],
                                 [dp["medial"], dp["lateral"]])


# ----------------------------------------------------------------------------------------------
# Derived model (SDF)
# ----------------------------------------------------------------------------------------------
_PROX = """        <drake:proximity_properties>
          <drake:point_contact_stiffness>{k:g}</drake:point_contact_stiffness>
          <drake:relaxation_time>{tau:g}</drake:relaxation_time>
          <drake:mu_dynamic>0</drake:mu_dynamic>
          <drake:mu_static>0</drake:mu_static>
        </drake:proximity_properties>"""


def write_constraint_sdf(spheres: dict, radius_m: float, out_path, anatomy: str = "lenhart2015",
                         note: str = "") -> Path:
    """``knee_spherical.sdf`` with each condyle sphere replaced by a chain of spheres
    (``spheres[side]`` (n, 3) centres, femur frame, m); tibia (plateau boxes), inertias and visuals
    unchanged. Collision names ``<side>_condyle_sphere_NNN`` (the contact reporter groups by side)."""
    folder = anatomy_folder(anatomy)
    text = (folder / "knee_spherical.sdf").read_text()
    m = re.search(r"<drake:point_contact_stiffness>([^<]+)<", text)
    k = float(m.group(1)) if m else 1e7
    m = re.search(r"<drake:relaxation_time>([^<]+)<", text)
    tau = float(m.group(1)) if m else 0.01
    blocks = []
    for side in ("medial", "lateral"):
        for i, c in enumerate(np.asarray(spheres[side])):
            blocks.append(f'      <collision name="{side}_condyle_sphere_{i:03d}">\n'
                          f"        <pose>{c[0]:.6f} {c[1]:.6f} {c[2]:.6f} 0 0 0</pose>\n"
                          f"        <geometry><sphere><radius>{radius_m:.6f}</radius></sphere></geometry>\n"
                          + _PROX.format(k=k, tau=tau) + "\n      </collision>")
    pat = re.compile(r'      <collision name="(medial|lateral)_condyle">.*?</collision>\n', re.S)
    if len(pat.findall(text)) != 2:
        raise KneeDrakeError(f"{folder / 'knee_spherical.sdf'}: expected the two condyle sphere collisions")
    first = True

    def repl(_m):
        nonlocal first
        if first:
            first = False
            return "\n".join(blocks) + "\n"
        return ""

    text = pat.sub(repl, text)
    header = ("<!-- Constraint-based knee (thesis model M2) on the Lenhart et al. 2015 anatomy, DERIVED MODEL.\n"
              "     Written by tools/generate_constraint_condyles.py - do not edit. Same links, inertias,\n"
              "     visuals and tibial plateau boxes as knee_spherical.sdf; the femoral condyles are the chains\n"
              "     of spheres traced by the constraint mechanism (sdf/lenhart2015/constraint_based/README.md)\n"
              f"     {note}\n     in point contact with the plateau boxes. -->\n")
    text = re.sub(r"<!-- Spherical knee.*?-->\n", header, text, count=1, flags=re.S)
    out_path = Path(out_path)
    out_path.write_text(text)
    return out_path


def reference_point_m(anatomy: str = "lenhart2015") -> np.ndarray:
    import yaml

    d = yaml.safe_load((anatomy_folder(anatomy) / "contact.yaml").read_text())
    return np.asarray(d["reference_point_mm"], float) / 1000.0


def reconstruct_poses(grid: dict, bundles) -> list[tuple[np.ndarray, np.ndarray]]:
    """(R_FT, t) per grid row from the JCS angles and the logged bundle lengths."""
    out = []
    t = np.zeros(3)
    for i in range(len(grid["flexion_deg"])):
        R, _ = mech.pose(np.radians([grid["flexion_deg"][i], grid["adduction_deg"][i],
                                     grid["internal_rotation_deg"][i], 0, 0, 0]))
        L = np.array([grid[f"length_{b.name}_mm"][i] for b in bundles]) * 1e-3
        pf = np.array([b.p_a_m for b in bundles])
        pt = np.array([b.p_b_m for b in bundles])
        sol = least_squares(lambda x: np.linalg.norm(pt @ R.T + x - pf, axis=1) - L, t, xtol=1e-14, ftol=1e-14)
        t = sol.x
        out.append((R, t.copy()))
    return out


def path_from_motion(grid: dict, bundles) -> mech.Path:
    """A :class:`mech.Path` from a simulated motion on a flexion grid (``analysis_on_flexion_grid``
    of a passive-flexion table): JCS angles logged, tibia origin rebuilt from the bundle lengths."""
    poses = reconstruct_poses(grid, bundles)
    q = np.array([[*jcs_angles(R), *t] for R, t in poses])
    n = len(q)
    return mech.Path(np.asarray(grid["flexion_deg"], float), q, np.zeros((n, 1)), ["simulated"], np.zeros(n),
                     np.full(n, np.nan), "simulated passive flexion")
