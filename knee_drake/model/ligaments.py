"""Ligament bundles: the Eq. 3.2 force law, bundle data, surgery edits and a
vectorised Drake ``LeafSystem`` applying bundle tensions to a ``MultibodyPlant``.

Units are SI throughout (m, N, s); only ``load_bundles`` reads the mm-based CSV
format of ``docs/architecture.md`` and converts it.

Force law (MISSION.md §3, Wismans/Blankevoort, OpenSim ``Blankevoort1991Ligament``
with transition strain 2·eps1)::

    eps = (L - L0) / L0
    F = 0                          for eps <= 0
    F = K1 (L - L0)^2              for 0 < eps <= 2 eps1
    F = K2 (L - (1 + eps1) L0)     for eps > 2 eps1,   K2 = 4 K1 eps1 L0 (C1 continuity)
"""


import csv
import dataclasses
import math
import os
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.math import RigidTransform
from pydrake.multibody.math import SpatialForce, SpatialVelocity
from pydrake.multibody.plant import ExternallyAppliedSpatialForce
from pydrake.multibody.tree import BodyIndex
from pydrake.systems.framework import BasicVector, LeafSystem, ValueProducer

from knee_drake.config.knee import LIGAMENT_SETS, LIGAMENT_WRAPPINGS, LigamentEdit
from knee_drake.errors import KneeDrakeError
from knee_drake.data.tables import data_lines
from knee_drake.model.wrap_ellipsoid import wrap_ends

__all__ = [
    "blankevoort_force",
    "blankevoort_energy",
    "strain",
    "k1_from_k2",
    "k2_from_k1",
    "k2_from_linear_stiffness",
    "damping_force",
    "Bundle",
    "load_bundles",
    "LIGAMENT_SETS",
    "LIGAMENT_WRAPPINGS",
    "load_fibres",
    "lenhart_group",
    "LigamentEdit",
    "CONDITIONS",
    "apply_edits",
    "LigamentSystem",
]

DEFAULT_EPS1 = 0.03

# ---------------------------------------------------------------------------
# Pure force law (vectorised numpy)
# ---------------------------------------------------------------------------


def strain(length_m, slack_length_m):
    """Engineering strain (L - L0)/L0 (dimensionless); broadcasts over arrays."""
    length = np.asarray(length_m, dtype=float)
    slack = np.asarray(slack_length_m, dtype=float)
    return (length - slack) / slack


def _as_arrays(*values):
    """The law's arguments as float arrays (they broadcast against each other)."""
    return tuple(np.asarray(v, dtype=float) for v in values)


def blankevoort_force(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1=DEFAULT_EPS1):
    """Elastic tension (N) of Eq. 3.2 for bundle length(s) ``length_m`` (m).

    ``k1_N_per_m2`` is K1 (N/m²) of the toe region, ``k2_N_per_m`` is K2 (N/m) of the
    linear region, ``eps1`` half the transition strain. Zero in compression/slack.
    All arguments broadcast; returns a float for scalar input, else an array.
    """
    length, slack, k1, k2, eps1 = _as_arrays(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1)
    stretch = length - slack
    eps = stretch / slack
    toe = k1 * stretch**2
    linear = k2 * (length - (1.0 + eps1) * slack)
    force = np.where(eps <= 0.0, 0.0, np.where(eps <= 2.0 * eps1, toe, linear))
    return force[()] if force.ndim == 0 else force


def blankevoort_energy(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1=DEFAULT_EPS1):
    """Elastic strain energy (J) stored in a bundle at length(s) ``length_m``: the integral of
    :func:`blankevoort_force` from the slack length L0 to L::

        E = 0                                                   eps <= 0
        E = K1 (L - L0)^3 / 3                                   0 < eps <= 2 eps1
        E = K1 (2 eps1 L0)^3 / 3
            + K2/2 [(L - (1 + eps1) L0)^2 - (eps1 L0)^2]        eps > 2 eps1

    Same arguments and broadcasting as :func:`blankevoort_force`; C1 where K2 = 4 K1 eps1 L0."""
    length, slack, k1, k2, eps1 = _as_arrays(length_m, slack_length_m, k1_N_per_m2, k2_N_per_m, eps1)
    stretch = length - slack
    eps = stretch / slack
    toe_end = 2.0 * eps1 * slack
    toe = k1 * np.clip(stretch, 0.0, None) ** 3 / 3.0
    linear = (k1 * toe_end**3 / 3.0
              + 0.5 * k2 * ((length - (1.0 + eps1) * slack) ** 2 - (eps1 * slack) ** 2))
    energy = np.where(eps <= 0.0, 0.0, np.where(eps <= 2.0 * eps1, toe, linear))
    return energy[()] if energy.ndim == 0 else energy


def k1_from_k2(k2_N_per_m, slack_length_m, eps1=DEFAULT_EPS1):
    """K1 (N/m²) making the law C1-continuous: K1 = K2 / (4 eps1 L0)."""
    return np.asarray(k2_N_per_m, float) / (4.0 * eps1 * np.asarray(slack_length_m, float))


def k2_from_k1(k1_N_per_m2, slack_length_m, eps1=DEFAULT_EPS1):
    """K2 (N/m) from K1 (N/m²): K2 = 4 K1 eps1 L0."""
    return 4.0 * np.asarray(k1_N_per_m2, float) * eps1 * np.asarray(slack_length_m, float)


def k2_from_linear_stiffness(k_N_per_strain, slack_length_m):
    """K2 (N/m) from OpenSim's linear stiffness k (N per unit strain): K2 = k / L0."""
    return np.asarray(k_N_per_strain, float) / np.asarray(slack_length_m, float)


def damping_force(strain, lengthening_rate_m_per_s, c_N_s_per_m):
    """Damping tension (N) = c·dL/dt, only while taut (strain > 0) and lengthening.

    Never compressive: zero when slack or shortening.
    """
    eps = np.asarray(strain, dtype=float)
    rate = np.asarray(lengthening_rate_m_per_s, dtype=float)
    c = np.asarray(c_N_s_per_m, dtype=float)
    force = np.where((eps > 0.0) & (rate > 0.0), c * rate, 0.0)
    return force[()] if force.ndim == 0 else force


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


# ---------------------------------------------------------------------------
# Surgery edits
# ---------------------------------------------------------------------------

CONDITIONS: dict[str, list[str]] = {
    "intact": [],
    "no_acl": ["aACL", "pACL"],
    "no_aacl": ["aACL"],
    "no_pcl": ["aPCL", "pPCL"],
}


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


def _slack_for_tension(reference_length_m: float, tension_N: float, k_N_per_strain: float,
                       eps1: float) -> float:
    """Slack length L0 (m) at which a bundle of linear stiffness k (N/strain) carries
    ``tension_N`` at length ``reference_length_m``. Solves F(L; L0) = T, with
    K2 = k/L0 and K1 = K2/(4 eps1 L0), i.e. in strain: toe F = k eps²/(4 eps1),
    linear F = k (eps - eps1)."""
    if tension_N == 0.0:
        return reference_length_m
    eps_toe = math.sqrt(4.0 * eps1 * tension_N / k_N_per_strain)
    eps = eps_toe if eps_toe <= 2.0 * eps1 else tension_N / k_N_per_strain + eps1
    return reference_length_m / (1.0 + eps)


def _check_positive(value, what: str) -> float:
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise KneeDrakeError(f"{what}: expected a number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0.0):
        raise KneeDrakeError(f"{what}: must be > 0, got {value!r}")
    return x


def _offset(value, what: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise KneeDrakeError(f"{what}: expected 3 numbers (mm), got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise KneeDrakeError(f"{what}: expected 3 numbers (mm), got {value!r}")
    return arr * 1e-3


def _apply_one(b: Bundle, edit: LigamentEdit, where: str) -> Bundle:
    slack_scale = _check_positive(edit.slack_length_scale, f"{where}.slack_length_scale")
    stiff_scale = _check_positive(edit.stiffness_scale, f"{where}.stiffness_scale")
    p_a = b.p_a_m + _offset(edit.femur_offset_mm, f"{where}.femur_offset_mm")
    p_b = b.p_b_m + _offset(edit.tibia_offset_mm, f"{where}.tibia_offset_mm")
    slack, k1, k2 = b.slack_length_m, b.k1, b.k2
    k_lin = k2 * slack
    if edit.graft_stiffness_N_per_strain is not None:
        k_lin = _check_positive(edit.graft_stiffness_N_per_strain,
                                f"{where}.graft_stiffness_N_per_strain")
        k2 = k_lin / slack
        k1 = k2 / (4.0 * b.eps1 * slack)
    if edit.graft_pretension_N is not None:
        try:
            tension = float(edit.graft_pretension_N)
        except (TypeError, ValueError):
            raise KneeDrakeError(f"{where}.graft_pretension_N: expected a number, "
                                 f"got {edit.graft_pretension_N!r}") from None
        if not (math.isfinite(tension) and tension >= 0.0):
            raise KneeDrakeError(f"{where}.graft_pretension_N: must be >= 0, got {tension}")
        ref_length = float(np.linalg.norm(p_a - p_b))
        if ref_length <= 0.0:
            raise KneeDrakeError(f"{where}: attachment points coincide; cannot set pretension")
        slack = _slack_for_tension(ref_length, tension, k_lin, b.eps1)
        k2 = k_lin / slack
        k1 = k2 / (4.0 * b.eps1 * slack)
    if slack_scale != 1.0:
        slack *= slack_scale
        k1 = k2 / (4.0 * b.eps1 * slack)  # keep K2 (N/m), restore C1 continuity
    k1 *= stiff_scale
    k2 *= stiff_scale
    return dataclasses.replace(b, p_a_m=p_a, p_b_m=p_b, slack_length_m=slack, k1=k1, k2=k2)


def apply_edits(bundles: list[Bundle], edits: list[LigamentEdit] | None = None,
                condition: str = "intact", groups: dict[str, list[str]] | None = None) -> list[Bundle]:
    """Return new bundles after a named ``condition`` (see ``CONDITIONS``) and ``edits``.

    The condition's removals happen first; then edits apply in order. Errors name the
    edit as ``ligaments.edits[i]...``. Editing a removed bundle is an error.

    ``groups`` (name -> element names, e.g. from :func:`load_fibres`) lets a condition or an
    edit name several elements at once: the condition ``no_acl`` removes the groups aACL and pACL
    (every ACLam and ACLpl fibre), and an edit of ``MCLs`` applies to each remaining MCLs fibre.
    Graft edits (stiffness, pretension) need a single element: a group there is an error.
    """
    edits = list(edits or [])
    groups = dict(groups or {})
    if condition not in CONDITIONS:
        raise KneeDrakeError(f"ligaments.condition: unknown condition {condition!r}; "
                             f"known: {', '.join(CONDITIONS)}")
    by_name = {b.name: b for b in bundles}
    order = [b.name for b in bundles]
    known = ", ".join(order + [g for g in groups if g not in by_name])

    def members(name: str) -> list[str] | None:
        if name in by_name:
            return [name]
        if name in groups:
            return [m for m in groups[name] if m in by_name]
        return None

    removed: dict[str, str] = {}
    for name in CONDITIONS[condition]:
        names = members(name)
        if not names:
            raise KneeDrakeError(f"ligaments.condition: condition {condition!r} removes "
                                 f"'{name}', which is not a bundle; known: {known}")
        for m in names:
            removed[m] = f"condition {condition!r}"
    for i, edit in enumerate(edits):
        where = f"ligaments.edits[{i}]"
        if not isinstance(edit, LigamentEdit):
            raise KneeDrakeError(f"{where}: expected a LigamentEdit, got {type(edit).__name__}")
        names = members(edit.bundle)
        if not names:
            raise KneeDrakeError(f"{where}.bundle: unknown bundle {edit.bundle!r}; known: {known}")
        is_group = edit.bundle not in by_name
        if is_group and (edit.graft_stiffness_N_per_strain is not None
                         or edit.graft_pretension_N is not None):
            raise KneeDrakeError(f"{where}.bundle: {edit.bundle!r} is a group of {len(names)} "
                                 f"elements; a graft edit needs one element (name a fibre)")
        alive = [m for m in names if m not in removed]
        if not alive:
            raise KneeDrakeError(f"{where}.bundle: bundle {edit.bundle!r} was already removed "
                                 f"by {removed[names[0]]}")
        for m in alive:
            if edit.remove:
                removed[m] = where
            else:
                by_name[m] = _apply_one(by_name[m], edit, where)
    return [by_name[n] for n in order if n not in removed]


# ---------------------------------------------------------------------------
# Drake system
# ---------------------------------------------------------------------------


class _LigamentState:
    """Cached per-context results (arrays of length n, SI) plus the force list."""

    __slots__ = ("length", "strain", "force", "rate", "spatial_forces")

    def __init__(self, n: int):
        self.length = np.zeros(n)
        self.strain = np.zeros(n)
        self.force = np.zeros(n)
        self.rate = np.zeros(n)
        self.spatial_forces = []


class LigamentSystem(LeafSystem):
    """Applies bundle tensions (Eq. 3.2 + taut-lengthening damping) to a plant.

    Inputs:  ``body_poses`` (list[RigidTransform], from
             ``plant.get_body_poses_output_port()``), ``body_spatial_velocities``
             (list[SpatialVelocity], from ``plant.get_body_spatial_velocities_output_port()``).
    Outputs: ``spatial_forces`` (list[ExternallyAppliedSpatialForce], to
             ``plant.get_applied_spatial_force_input_port()``), ``length`` (m),
             ``strain`` (-), ``force`` (N, total tension incl. damping),
             ``lengthening_rate`` (m/s); vectors ordered as ``bundle_names``.

    The tension pulls body_b towards body_a along the line between the attachment
    points and body_a the opposite way. The forces of all bundles on one body are
    summed into one spatial force about that body's origin (equivalent to applying
    each at its attachment point; one ``ExternallyAppliedSpatialForce`` per body).
    All results are computed once per context in a cache entry.
    """

    def __init__(self, plant, bundles: list[Bundle], wraps: dict | None = None):
        super().__init__()
        bundles = list(bundles)
        wraps = dict(wraps or {})
        self.bundles = bundles
        self.bundle_names = [b.name for b in bundles]
        if len(set(self.bundle_names)) != len(self.bundle_names):
            raise KneeDrakeError("LigamentSystem: duplicate bundle names in "
                                 f"{self.bundle_names}")
        n = len(bundles)
        self._n = n
        body_index = {}
        for b in bundles:
            for body_name in (b.body_a, b.body_b):
                if body_name not in body_index:
                    if not plant.HasBodyNamed(body_name):
                        raise KneeDrakeError(f"bundle {b.name}: no body named "
                                             f"'{body_name}' in the plant")
                    body_index[body_name] = int(plant.GetBodyByName(body_name).index())
        # Unique bodies used, and per-bundle indices into that list.
        self._body_indices = np.array(sorted(set(body_index.values())), dtype=int)
        slot = {bi: k for k, bi in enumerate(self._body_indices)}
        self._ia = np.array([slot[body_index[b.body_a]] for b in bundles], dtype=int)
        self._ib = np.array([slot[body_index[b.body_b]] for b in bundles], dtype=int)
        self._pa = np.array([b.p_a_m for b in bundles], dtype=float).reshape(n, 3)
        self._pb = np.array([b.p_b_m for b in bundles], dtype=float).reshape(n, 3)
        self._slack = np.array([b.slack_length_m for b in bundles], dtype=float)
        self._k1 = np.array([b.k1 for b in bundles], dtype=float)
        self._k2 = np.array([b.k2 for b in bundles], dtype=float)
        self._eps1 = np.array([b.eps1 for b in bundles], dtype=float)
        self._c = np.array([b.damping_N_s_per_m for b in bundles], dtype=float)
        self._index = {name: i for i, name in enumerate(self.bundle_names)}
        # Precomputed arrays for the hot path (_calc_state). The 2n attachment points are
        # ordered: first the n on body_a, then the n on body_b; ``_slots`` is each point's body.
        k = len(self._body_indices)
        self._body_index_list = [int(bi) for bi in self._body_indices]
        self._slots = np.concatenate([self._ia, self._ib])
        self._points = np.concatenate([self._pa, self._pb])
        self._incidence = np.zeros((k, 2 * n))
        self._incidence[self._slots, np.arange(2 * n)] = 1.0
        self._eps_t = 2.0 * self._eps1
        self._slack_lin = (1.0 + self._eps1) * self._slack
        # Per-body pose [R | p] (GetAsMatrix34) and spatial velocity [w, v] (get_coeffs), filled
        # with two pybind calls per body per step.
        self._X34 = np.zeros((k, 3, 4))
        self._V6 = np.zeros((k, 6))
        # Cross products without np.cross (slow for small n) or a 9-ufunc helper: with
        # a1 = a[[1, 2, 0]] and a2 = a[[2, 0, 1]], a x b = a1 * b2 - a2 * b1 (the same products
        # and differences, so bitwise the same as the component formula). The permuted copies
        # come with the per-point gather each step: the rows of R and p in the order
        # 0 1 2 | 1 2 0 | 2 0 1 give r = R p and its two permutations from one einsum, and the
        # velocity columns are gathered as [w1, w2, v]. The gathers use ndarray.take with
        # precomputed flat indices (several times faster than the equivalent multi-array fancy
        # indexing for these small arrays).
        rows9 = np.array([0, 1, 2, 1, 2, 0, 2, 0, 1])
        cols9 = np.array([1, 2, 0, 2, 0, 1, 3, 4, 5])
        S = self._slots
        self._take_X = S[:, None, None] * 12 + rows9[None, :, None] * 4 + np.arange(4)  # (2n, 9, 4)
        self._take_V = S[:, None] * 6 + cols9[None, :]  # (2n, 9)
        # Wrapped bundles (name -> wrap surface: wrap_ellipsoid.Ellipsoid or wrap_cylinder.Cylinder,
        # fixed to body_b or body_a): each step the path runs from the other body's point (the free
        # end) to the surface body's point, and the latter is replaced by the path's first tangent
        # point T1 (a point of the surface's body); the rest of the path (arc + last straight piece)
        # is added to the length. For a frictionless shortest path this is exact: the string pulls
        # the free end towards T1 and the surface's body the opposite way through T1, and dL/dt is
        # that of the segment to T1 with T1 fixed on its body (envelope theorem). ``_wrap_hint``
        # keeps each path's search hint (the ellipsoid's plane angle) for the next step.
        self._wraps = []
        for name, surface in wraps.items():
            if name not in self._index:
                raise KneeDrakeError(f"LigamentSystem: wrap for unknown bundle {name!r}")
            i = self._index[name]
            wrap_ends(bundles[i], surface)  # raises unless the surface is on one of the bundle's bodies
            # (bundle, surface, body slots of the free end and of the surface, their rows in _points)
            if surface.body == bundles[i].body_a:
                self._wraps.append((i, surface, int(self._ib[i]), int(self._ia[i]), n + i, i))
            else:
                self._wraps.append((i, surface, int(self._ia[i]), int(self._ib[i]), i, n + i))
        self._wrap_hint = {}
        # Bodies that receive a force (not the world); their output objects are reused.
        self._force_slots = [(j, bi) for j, bi in enumerate(self._body_index_list) if bi != 0]

        self._poses_port = self.DeclareAbstractInputPort(
            "body_poses", AbstractValue.Make([RigidTransform()]))
        self._velocities_port = self.DeclareAbstractInputPort(
            "body_spatial_velocities", AbstractValue.Make([SpatialVelocity()]))
        self._cache = self.DeclareCacheEntry(
            "ligament_state",
            ValueProducer(allocate=lambda: AbstractValue.Make(_LigamentState(n)),
                          calc=self._calc_state),
            {self._poses_port.ticket(), self._velocities_port.ticket()})
        prereq = {self._cache.ticket()}
        self.DeclareAbstractOutputPort(
            "spatial_forces",
            lambda: AbstractValue.Make([ExternallyAppliedSpatialForce()]),
            self._calc_spatial_forces, prerequisites_of_calc=prereq)
        for port_name, attr in (("length", "length"), ("strain", "strain"),
                                ("force", "force"), ("lengthening_rate", "rate")):
            self.DeclareVectorOutputPort(
                port_name, BasicVector(n), self._make_vector_calc(attr),
                prerequisites_of_calc=prereq)

    # -- public helpers -------------------------------------------------
    def index(self, name: str) -> int:
        """Position of bundle ``name`` in the output vectors."""
        try:
            return self._index[name]
        except KeyError:
            raise KneeDrakeError(f"unknown bundle {name!r}; known: "
                                 f"{', '.join(self.bundle_names)}") from None

    def get_body_poses_input_port(self):
        return self._poses_port

    def get_body_spatial_velocities_input_port(self):
        return self._velocities_port

    def get_spatial_forces_output_port(self):
        return self.GetOutputPort("spatial_forces")

    def eval_state(self, context) -> _LigamentState:
        """The cached per-context results (length, strain, force, rate arrays). Its
        ``spatial_forces`` objects are the context's own and are updated in place at the next
        evaluation: copy them (or use the output port) to keep them."""
        return self._cache.Eval(context)

    # -- computation ----------------------------------------------------
    def _calc_state(self, context, abstract_value):
        # The hot path: once per time step. Python/numpy call overhead dominates for ~12
        # bundles, so the code minimises the number of numpy calls; every arithmetic operation
        # is the same (same operands, same order) as the plain formulation, so the results are
        # bitwise those of the straightforward implementation (checked on random states and
        # whole scenarios: benchmarks/force_system_profile.md).
        state = abstract_value.get_mutable_value()
        n = self._n
        if n == 0:  # the allocated state (empty arrays, no forces) is the answer
            return
        poses = self._poses_port.Eval(context)
        vels = self._velocities_port.Eval(context)
        X34 = self._X34
        V6 = self._V6
        for j, bi in enumerate(self._body_index_list):
            X34[j] = poses[bi].GetAsMatrix34()
            V6[j] = vels[bi].get_coeffs()
        # Per attachment point: [R | p] rows in the order 0 1 2 | 1 2 0 | 2 0 1 and [w1, w2, v].
        Xs = X34.take(self._take_X)  # (2n, 9, 4)
        Vs = V6.take(self._take_V)  # (2n, 9)
        points = self._points
        if self._wraps:
            points, extra = self._wrap_points(X34)
        r9 = np.einsum("mij,mj->mi", Xs[:, :, :3], points)  # [r, r1, r2], world
        r1 = r9[:, 3:6]
        r2 = r9[:, 6:9]
        pos9 = Xs[:, :, 3] + r9  # attachment points in world [pos, pos1, pos2]
        vel = Vs[:, 6:] + (Vs[:, 0:3] * r2 - Vs[:, 3:6] * r1)  # v + w x r
        d9 = pos9[:n] - pos9[n:]  # from the body_b point to the body_a point, [d, d1, d2]
        dv = vel[:n] - vel[n:]
        d = d9[:, :3]
        length = np.sqrt(np.einsum("ni,ni->n", d, d))
        u9 = d9 / np.maximum(length, 1e-12)[:, None]
        if self._wraps:
            length = length + extra
        rate = np.einsum("ni,ni->n", u9[:, :3], dv)
        stretch = length - self._slack
        eps = stretch / self._slack
        elastic = np.where(eps <= self._eps_t, self._k1 * stretch * stretch,
                           self._k2 * (length - self._slack_lin))
        # Taut: elastic + damping while lengthening; slack: 0 (one np.where fewer than
        # where(taut, elastic, 0) + where(taut & (rate > 0), c rate, 0), same values).
        damping = np.where(rate > 0.0, self._c * rate, 0.0)
        tension = np.where(eps > 0.0, elastic + damping, 0.0)
        f9 = tension[:, None] * u9  # force on body_b (towards a) [f, f1, f2]; body_a gets -f
        fall9 = np.concatenate([-f9, f9])
        # incidence @ (2n, 3) as before (a C-contiguous operand: the same BLAS call).
        force_sum = self._incidence @ np.ascontiguousarray(fall9[:, :3])
        torque_sum = self._incidence @ (r1 * fall9[:, 6:9] - r2 * fall9[:, 3:6])  # sum r x f
        # One ExternallyAppliedSpatialForce per body, created once per context (this state
        # object is the context's cache value) and updated in place: the output port copies
        # them into a C++ vector, so nothing downstream holds on to these Python objects.
        forces = state.spatial_forces
        if len(forces) != len(self._force_slots):
            forces = []
            for j, bi in self._force_slots:
                ext = ExternallyAppliedSpatialForce()
                ext.body_index = BodyIndex(bi)
                ext.p_BoBq_B = np.zeros(3)
                forces.append(ext)
            state.spatial_forces = forces
        for ext, (j, _) in zip(forces, self._force_slots):
            ext.F_Bq_W = SpatialForce(torque_sum[j], force_sum[j])
        state.length = length
        state.strain = eps
        state.force = tension
        state.rate = rate

    def _wrap_points(self, X34):
        """Attachment points with each wrapped bundle's point on the wrap surface's body moved to
        the path's first tangent point, and the extra length (m) of each bundle beyond the segment
        from its free end to that point."""
        points = self._points.copy()
        extra = np.zeros(self._n)
        for i, surface, jf, js, free_row, fixed_row in self._wraps:
            Rf, tf, Rs, ts = X34[jf, :, :3], X34[jf, :, 3], X34[js, :, :3], X34[js, :, 3]
            p_from = Rs.T @ (Rf @ self._points[free_row] + tf - ts)  # free end, surface body's frame
            length, t1, _, hint = surface.wrap(p_from, self._points[fixed_row], self._wrap_hint.get(i))
            self._wrap_hint[i] = hint
            points[fixed_row] = t1
            extra[i] = length - float(np.linalg.norm(t1 - p_from))
        return points, extra

    def _calc_spatial_forces(self, context, output):
        output.set_value(self._cache.Eval(context).spatial_forces)

    def _make_vector_calc(self, attr):
        def calc(context, output):
            output.SetFromVector(getattr(self._cache.Eval(context), attr))
        return calc
