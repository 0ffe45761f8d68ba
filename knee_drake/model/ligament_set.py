"""Ligament element sets (SI): the :class:`Bundle` (a straight line element between two bodies),
the readers of an anatomy's ``ligaments.csv`` (the thesis's 12 lumped bundles, mm-based columns of
``docs/architecture.md``) and ``ligament_fibres.csv`` (every Lenhart tibiofemoral fibre), the sets
of a scenario (:data:`LIGAMENT_SETS`) and the wrap surfaces of its wrapping option
(:data:`LIGAMENT_WRAPPINGS`, :func:`ligament_wraps`). What a scenario's ligaments finally are
(set, condition, edits, wraps) is decided in one place: :func:`knee_drake.model.ligament_resolve.resolve_ligaments`.
"""

import csv
import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np

from knee_drake.config.knee import LIGAMENT_SETS, LIGAMENT_WRAPPINGS
from knee_drake.errors import KneeDrakeError
from knee_drake.data.tables import data_lines
from knee_drake.model.ligaments import DEFAULT_EPS1, blankevoort_force
from knee_drake.model.wrap_cylinder import LENHART_ALL_WRAPPED_GROUPS, LENHART_WRAP_OBJECTS
from knee_drake.model.wrap_ellipsoid import LENHART_WRAPPED_GROUPS

__all__ = [
    "Bundle",
    "load_bundles",
    "LIGAMENT_SETS",
    "LIGAMENT_WRAPPINGS",
    "load_fibres",
    "lenhart_group",
    "anatomy_bundles",
    "ligament_set",
    "ligament_wraps",
    "bundle_arrays",
]


def _as_point(p, what: str) -> np.ndarray:
    arr = np.asarray(p, dtype=float).reshape(-1)
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise KneeDrakeError(f"{what}: expected 3 finite numbers, got {p!r}")
    return arr


# ---------------------------------------------------------------------------
# Bundle data
# ---------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Bundle:
    """One ligament bundle as a straight line element between two bodies (SI).

    ``p_a_m``/``p_b_m`` are the attachment points (m) in the frames of ``body_a``
    and ``body_b`` (body names in the plant, e.g. "femur" and "tibia").
    ``k1`` in N/m², ``k2`` in N/m, ``damping_N_s_per_m`` in N·s/m.
    """

    name: str
    body_a: str
    p_a_m: np.ndarray
    body_b: str
    p_b_m: np.ndarray
    slack_length_m: float
    k1: float
    k2: float
    eps1: float = DEFAULT_EPS1
    damping_N_s_per_m: float = 0.0
    source: str = ""

    def __post_init__(self):
        object.__setattr__(self, "p_a_m", _as_point(self.p_a_m, f"bundle {self.name}: p_a_m"))
        object.__setattr__(self, "p_b_m", _as_point(self.p_b_m, f"bundle {self.name}: p_b_m"))
        for fname in ("slack_length_m", "k1", "k2", "eps1"):
            value = float(getattr(self, fname))
            if not (math.isfinite(value) and value > 0.0):
                raise KneeDrakeError(f"bundle {self.name}: {fname} must be > 0, got {value}")
            object.__setattr__(self, fname, value)
        damping = float(self.damping_N_s_per_m)
        if not (math.isfinite(damping) and damping >= 0.0):
            raise KneeDrakeError(f"bundle {self.name}: damping_N_s_per_m must be >= 0, got {damping}")
        object.__setattr__(self, "damping_N_s_per_m", damping)

    def _key(self):
        return (self.name, self.body_a, tuple(self.p_a_m), self.body_b, tuple(self.p_b_m),
                self.slack_length_m, self.k1, self.k2, self.eps1, self.damping_N_s_per_m, self.source)

    def __eq__(self, other):
        return isinstance(other, Bundle) and self._key() == other._key()

    def __hash__(self):
        return hash(self._key())

    @property
    def linear_stiffness_N_per_strain(self) -> float:
        """OpenSim-style linear stiffness k = K2·L0 (N per unit strain)."""
        return self.k2 * self.slack_length_m

    def force(self, length_m):
        """Elastic tension (N) at length(s) ``length_m`` (m)."""
        return blankevoort_force(length_m, self.slack_length_m, self.k1, self.k2, self.eps1)

    def reference_length_m(self) -> float:
        """Straight length (m) with both body frames coincident (the reference pose)."""
        return float(np.linalg.norm(self.p_a_m - self.p_b_m))



def bundle_arrays(bundles) -> tuple[np.ndarray, ...]:
    """The elements' law and attachment data as arrays for the force systems:
    ``(p_a (n, 3) m, p_b (n, 3) m, slack (n,) m, k1 (n,) N/m², k2 (n,) N/m, eps1 (n,), c (n,) N·s/m)``."""
    n = len(bundles)
    return (np.array([b.p_a_m for b in bundles], dtype=float).reshape(n, 3),
            np.array([b.p_b_m for b in bundles], dtype=float).reshape(n, 3),
            np.array([b.slack_length_m for b in bundles], dtype=float),
            np.array([b.k1 for b in bundles], dtype=float),
            np.array([b.k2 for b in bundles], dtype=float),
            np.array([b.eps1 for b in bundles], dtype=float),
            np.array([b.damping_N_s_per_m for b in bundles], dtype=float))


_REQUIRED_COLUMNS = (
    "name",
    "femur_x_mm", "femur_y_mm", "femur_z_mm",
    "tibia_x_mm", "tibia_y_mm", "tibia_z_mm",
    "slack_length_mm", "k_N_per_strain", "k1_N_per_mm2", "k2_N_per_mm", "eps1",
)
_POSITIVE_COLUMNS = ("slack_length_mm", "k_N_per_strain", "k1_N_per_mm2", "k2_N_per_mm", "eps1")


def load_bundles(csv_path, body_a: str = "femur", body_b: str = "tibia",
                 damping_N_s_per_m: float = 0.0) -> list[Bundle]:
    """Read bundles from a ``ligaments.csv`` (mm, N/mm, N/mm² columns) into SI ``Bundle``s.

    The femur point goes on ``body_a``, the tibia point on ``body_b``. An optional
    ``damping_N_s_per_m`` column overrides the ``damping_N_s_per_m`` argument.
    Blank lines and lines starting with ``#`` are skipped. Raises ``KneeDrakeError``
    naming the file, the row (1-based data row, header and comments not counted), the
    bundle and the column, for every problem found in the file at once.
    """
    path = os.fspath(csv_path)
    if not os.path.isfile(path):
        raise KneeDrakeError(f"{path}: ligament file not found")
    reader = csv.DictReader(data_lines(path))
    header = [h.strip() for h in (reader.fieldnames or [])]
    reader.fieldnames = header
    missing = [c for c in _REQUIRED_COLUMNS if c not in header]
    if missing:
        raise KneeDrakeError(
            f"{path}: missing column(s) {', '.join(missing)}; found: {', '.join(header) or '(none)'}")

    problems: list[str] = []
    bundles: list[Bundle] = []
    seen: dict[str, int] = {}
    for row_number, row in enumerate(reader, start=1):
        where = f"{path}: row {row_number}"
        name = (row.get("name") or "").strip()
        if not name:
            problems.append(f"{where}, column name: empty bundle name")
            continue
        where = f"{where} ({name})"
        if name in seen:
            problems.append(f"{where}, column name: duplicate bundle name '{name}' "
                            f"(first at row {seen[name]})")
            continue
        seen[name] = row_number
        values: dict[str, float] = {}
        numeric_cols = list(_REQUIRED_COLUMNS[1:])
        if "damping_N_s_per_m" in header and (row.get("damping_N_s_per_m") or "").strip():
            numeric_cols.append("damping_N_s_per_m")
        ok = True
        for col in numeric_cols:
            text = (row.get(col) or "").strip()
            try:
                value = float(text)
            except ValueError:
                problems.append(f"{where}, column {col}: not a number: {text!r}")
                ok = False
                continue
            if not math.isfinite(value):
                problems.append(f"{where}, column {col}: not finite: {text!r}")
                ok = False
                continue
            if col in _POSITIVE_COLUMNS and value <= 0.0:
                problems.append(f"{where}, column {col}: must be > 0, got {value}")
                ok = False
            if col == "damping_N_s_per_m" and value < 0.0:
                problems.append(f"{where}, column {col}: must be >= 0, got {value}")
                ok = False
            values[col] = value
        if not ok:
            continue
        bundles.append(Bundle(
            name=name,
            body_a=body_a,
            p_a_m=np.array([values["femur_x_mm"], values["femur_y_mm"], values["femur_z_mm"]]) * 1e-3,
            body_b=body_b,
            p_b_m=np.array([values["tibia_x_mm"], values["tibia_y_mm"], values["tibia_z_mm"]]) * 1e-3,
            slack_length_m=values["slack_length_mm"] * 1e-3,
            k1=values["k1_N_per_mm2"] * 1e6,
            k2=values["k2_N_per_mm"] * 1e3,
            eps1=values["eps1"],
            damping_N_s_per_m=values.get("damping_N_s_per_m", damping_N_s_per_m),
            source=(row.get("source") or "").strip() or path,
        ))
    if problems:
        raise KneeDrakeError(f"{path}: {len(problems)} problem(s) in ligament file", problems)
    if not bundles:
        raise KneeDrakeError(f"{path}: no bundles (file has a header but no rows)")
    return bundles


# ---------------------------------------------------------------------------
# Ligament sets: the 12 lumped bundles or every Lenhart tibiofemoral fibre
# ---------------------------------------------------------------------------

# LIGAMENT_SETS and LIGAMENT_WRAPPINGS (the scenario's names of them) live in knee_drake.config.knee.

# The Lenhart frames of the two bodies of the tibiofemoral joint (fibres between other frames,
# e.g. the patellar tendon and the patellofemoral ligaments on ``patella_r``, or the ITB from
# ``pelvis``, belong to other joints' models).
FEMUR_FRAME = "femur_distal_r"
TIBIA_FRAME = "tibia_proximal_r"


def lenhart_group(fibre_name: str) -> str:
    """The Lenhart group of a fibre: its name without the trailing fibre number (MCLs3 -> MCLs)."""
    return fibre_name.rstrip("0123456789")


def load_fibres(fibres_csv, bundles_csv, body_a: str = "femur", body_b: str = "tibia",
                damping_N_s_per_m: float = 0.0) -> tuple[list[Bundle], dict[str, list[str]]]:
    """Every tibiofemoral fibre of a ``ligament_fibres.csv`` as its own straight element (SI), and
    the groups that name several fibres at once.

    Kept: rows with ``p1_frame`` = femur_distal_r and ``pN_frame`` = tibia_proximal_r (fibula
    attachments, LCL and PFL, are already expressed in tibia_proximal_r: the fibula is welded to the
    tibia). Stiffness k (N/strain) is the fibre's own. The slack length follows the rule of the
    lumped bundles in ``ligaments.csv``, so that the two sets differ only by the lumping:
    L0 = straight length at the reference (0°) pose / (1 + the fibre's Lenhart reference strain),
    K2 = k/L0 (N/m), K1 = K2/(4 eps1 L0) (N/m²). (For the fibres Lenhart wraps, MCLs over an
    ellipsoid and pCAP over a cylinder, this L0 is shorter than the Lenhart slack length, which
    belongs to the longer wrapped path; for all others the two agree within 0.02 mm.)

    Groups (name -> fibre names, in file order): each bundle of ``bundles_csv`` (its ``fibres``
    column, e.g. aMCL -> MCLs1..MCLs6) and each Lenhart group (name without the fibre number,
    e.g. MCLs). Raises ``KneeDrakeError`` naming the file and column for a missing frame or
    reference-strain column, a bundle listing an unknown fibre, or a file without tibiofemoral rows.
    """
    fpath = os.fspath(fibres_csv)
    raw = load_bundles(fpath, body_a=body_a, body_b=body_b, damping_N_s_per_m=damping_N_s_per_m)
    rows = list(csv.DictReader(data_lines(fpath)))
    for col in ("p1_frame", "pN_frame", "reference_strain"):
        if col not in rows[0]:
            raise KneeDrakeError(f"{fpath}: missing column {col} (needed for the lenhart_fibres set)")
    by_row = {r["name"].strip(): r for r in rows}
    fibres: list[Bundle] = []
    for b in raw:
        row = by_row[b.name]
        if (row["p1_frame"].strip(), row["pN_frame"].strip()) != (FEMUR_FRAME, TIBIA_FRAME):
            continue
        try:
            ref_strain = float(row["reference_strain"])
        except ValueError:
            raise KneeDrakeError(f"{fpath}: fibre {b.name}, column reference_strain: not a number: "
                                 f"{row['reference_strain']!r}") from None
        k_lin = float(row["k_N_per_strain"])
        slack = b.reference_length_m() / (1.0 + ref_strain)
        k2 = k_lin / slack
        fibres.append(dataclasses.replace(b, slack_length_m=slack, k2=k2, k1=k2 / (4.0 * b.eps1 * slack)))
    if not fibres:
        raise KneeDrakeError(f"{fpath}: no fibre runs from {FEMUR_FRAME} to {TIBIA_FRAME}")
    names = [f.name for f in fibres]
    groups: dict[str, list[str]] = {}
    for name in names:
        groups.setdefault(lenhart_group(name), []).append(name)
    bpath = os.fspath(bundles_csv)
    brows = list(csv.DictReader(data_lines(bpath)))
    if not brows or "fibres" not in brows[0]:
        raise KneeDrakeError(f"{bpath}: missing column fibres (the bundle -> fibre map)")
    for r in brows:
        bundle = r["name"].strip()
        members = [m.strip() for m in (r["fibres"] or "").split(";") if m.strip()]
        unknown = [m for m in members if m not in names]
        if unknown:
            raise KneeDrakeError(f"{bpath}: bundle {bundle}, column fibres: {', '.join(unknown)} "
                                 f"not a tibiofemoral fibre of {fpath}")
        if bundle in names or (bundle in groups and groups[bundle] != members):
            raise KneeDrakeError(f"{bpath}: bundle name {bundle!r} clashes with a fibre or group name")
        groups[bundle] = members
    return fibres, groups


#: lenhart2015.osim's patellofemoral ligaments run femur_distal_r -> patella_r.
PATELLA_FRAME = "patella_r"


def load_patellofemoral_fibres(fibres_csv, damping_N_s_per_m: float = 0.0) -> list[Bundle]:
    """The patellofemoral fibres (mPFL, lPFL) of a ``ligament_fibres.csv``: the rows with ``p1_frame``
    femur_distal_r and ``pN_frame`` patella_r, femur point on body ``femur``, patella point on body
    ``patella``, with the file's slack lengths and K1/K2 as read (Lenhart's own: the patella's
    reference pose is not the tibiofemoral 0° pose of :func:`load_fibres`' rule). Raises
    ``KneeDrakeError`` naming the file when it has none."""
    fpath = os.fspath(fibres_csv)
    raw = load_bundles(fpath, body_a="femur", body_b="patella", damping_N_s_per_m=damping_N_s_per_m)
    rows = {r["name"].strip(): r for r in csv.DictReader(data_lines(fpath))}
    out = [b for b in raw if (rows[b.name].get("p1_frame", "").strip(), rows[b.name].get("pN_frame", "").strip())
           == (FEMUR_FRAME, PATELLA_FRAME)]
    if not out:
        raise KneeDrakeError(f"{fpath}: no fibre runs from {FEMUR_FRAME} to {PATELLA_FRAME} "
                             "(knee.patellofemoral_ligaments)")
    return out


# ---------------------------------------------------------------------------
# An anatomy's sets and the wrap surfaces
# ---------------------------------------------------------------------------


def anatomy_bundles(anatomy) -> list[Bundle]:
    """The ligament bundles of a data set (``anatomy``: :class:`knee_drake.data.anatomy.Anatomy`),
    read from its ``ligaments.csv``."""
    return load_bundles(anatomy.ligaments_csv)


def ligament_set(anatomy, set_name: str = "bundles12"):
    """The ligament elements of a set (:data:`LIGAMENT_SETS`) of a data set (``anatomy``:
    :class:`knee_drake.data.anatomy.Anatomy`) and the groups that name several of them
    (name -> element names; empty for ``bundles12``)."""
    if set_name == "bundles12":
        return anatomy_bundles(anatomy), {}
    if set_name == "lenhart_fibres":
        if not anatomy.ligament_fibres_csv.is_file():
            raise KneeDrakeError(f"knee.ligaments.set: anatomy '{anatomy.name}' has no "
                                 f"{anatomy.ligament_fibres_csv.name}; use bundles12")
        return load_fibres(anatomy.ligament_fibres_csv, anatomy.ligaments_csv)
    raise KneeDrakeError(f"knee.ligaments.set: unknown set {set_name!r}; "
                         f"known: {', '.join(LIGAMENT_SETS)}")


def ligament_wraps(bundles, ligaments_config) -> dict:
    """Wrap surfaces of the scenario's wrapping option: ``{bundle name: surface}`` for the bundles
    present (empty for ``none``). ``lenhart_ellipsoids``: each fibre of a Lenhart MCL group gets its
    tibia-fixed ellipsoid (knee_drake.model.wrap_ellipsoid.LENHART_WRAPPED_GROUPS); ``lenhart_all``: also
    each pCAP fibre the femur-fixed cylinder Capsule_r (wrap_cylinder.LENHART_ALL_WRAPPED_GROUPS)."""
    mode = ligaments_config.wrapping
    if mode == "none":
        return {}
    if mode not in LIGAMENT_WRAPPINGS:
        raise KneeDrakeError(f"knee.ligaments.wrapping: unknown option {mode!r}; "
                             f"known: {', '.join(LIGAMENT_WRAPPINGS)}")
    groups = LENHART_ALL_WRAPPED_GROUPS if mode == "lenhart_all" else LENHART_WRAPPED_GROUPS
    out = {}
    for b in bundles:
        group = lenhart_group(b.name)
        if group in groups:
            out[b.name] = LENHART_WRAP_OBJECTS[groups[group]]
    return out
