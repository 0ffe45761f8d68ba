"""Surgery on ligament elements: named conditions (:data:`CONDITIONS`, e.g. ``no_acl``) and
:class:`LigamentEdit` (remove, slack-length and stiffness scales, attachment offsets, grafts),
applied by :func:`apply_edits`. This is the only code that changes an element's slack length,
stiffness or attachments for a scenario; :func:`knee_drake.model.ligament_resolve.resolve_ligaments`
says on which elements it acts (after the set's own slack-length rules).
"""

import dataclasses
import math

import numpy as np

from knee_drake.config.knee import LigamentEdit
from knee_drake.errors import KneeDrakeError
from knee_drake.model.ligament_set import Bundle

__all__ = ["CONDITIONS", "LigamentEdit", "apply_edits"]

# ---------------------------------------------------------------------------
# Surgery edits
# ---------------------------------------------------------------------------

CONDITIONS: dict[str, list[str]] = {
    "intact": [],
    "no_acl": ["aACL", "pACL"],
    "no_aacl": ["aACL"],
    "no_pcl": ["aPCL", "pPCL"],
}


# LigamentEdit (the scenario's edit, YAML-loadable) is knee_drake.config.knee's.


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


def _members(name: str, names, groups: dict[str, list[str]]) -> list[str] | None:
    """The elements an edit or condition naming ``name`` acts on: the element itself, a group's
    elements among ``names``, or None for an unknown name."""
    if name in names:
        return [name]
    if name in groups:
        return [m for m in groups[name] if m in names]
    return None


def edits_the_condition_overrides(names, groups: dict[str, list[str]], edits: list[LigamentEdit],
                                  condition: str) -> tuple[list[LigamentEdit], list[int]]:
    """``(kept, dropped)``: ``edits`` without those whose every element ``condition`` removes, and
    the indices (in ``edits``) of the dropped ones. The drawer's sub-test rule (README "Parameter
    studies"): a sub-test's condition wins over the edits of the bundles it removes. ``names``:
    the set's element names; unknown names are kept (:func:`apply_edits` reports them)."""
    names = set(names)
    removed = set()
    for n in CONDITIONS.get(condition, ()):
        removed |= set(_members(n, names, groups) or ())
    kept, dropped = [], []
    for i, e in enumerate(edits):
        m = set(_members(e.bundle, names, groups) or ())
        if m and m <= removed:
            dropped.append(i)
        else:
            kept.append(e)
    return kept, dropped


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
        return _members(name, by_name, groups)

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
