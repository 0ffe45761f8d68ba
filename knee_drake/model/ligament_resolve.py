"""What a scenario's ligaments are: the one place that turns ``knee.ligaments`` (and the knee keys
that change the elements) into the elements, groups and wrap surfaces the ligament system gets.

Scenario validation (:func:`knee_drake.app.scenarios.validate_scenario`) and the knee builder
(:func:`knee_drake.build.knee.add_knee_forces`) both call :func:`resolve_ligaments`; its result is
memoised on the values of its inputs, so a run resolves once.
"""

from __future__ import annotations

import dataclasses
import math
import os
from dataclasses import dataclass, field

from knee_drake.model.constraint_model import link_line_bundles
from knee_drake.model.ligament_edits import apply_edits
from knee_drake.model.ligament_set import Bundle, ligament_set, ligament_wraps
from knee_drake.model.wrap_ellipsoid import wrapped_reference_lengths

__all__ = ["ResolvedLigaments", "resolve_ligaments"]


@dataclass(frozen=True)
class ResolvedLigaments:
    """The resolved ligament elements of a knee (SI :class:`Bundle`, in set order without the
    removed ones), the set's groups (name -> element names, for plots and messages; empty for
    ``bundles12``) and the wrap surfaces of the wrapped elements (name -> surface)."""

    bundles: list[Bundle]
    groups: dict = field(default_factory=dict)
    wraps: dict = field(default_factory=dict)


_CACHE: dict = {}
_CACHE_SIZE = 16


def _file_key(path) -> tuple:
    try:
        st = os.stat(path)
    except OSError:
        return (os.fspath(path), None)
    return (os.fspath(path), st.st_mtime_ns, st.st_size)


def resolve_ligaments(anatomy, ligaments_config, knee_config=None) -> ResolvedLigaments:
    """The ligaments of a knee, in this order (each step acts on the result of the previous one):

    1. **set**: the elements of ``ligaments_config.set`` of ``anatomy``
       (:func:`knee_drake.model.ligament_set.ligament_set`) with their native slack lengths;
    2. **set geometry**, the rules that define a native slack length (not edits):
       with ``knee_config`` of the constraint-based knee and ``constraint_bundles: link_line`` the
       mechanism's link bundles move onto its links, slack = link length
       (:func:`knee_drake.model.constraint_model.link_line_bundles`); with a ``wrapping`` option each
       wrapped fibre keeps its Lenhart reference strain at 0°, so L0 scales by wrapped / straight
       reference length (k in N/strain kept, K2 = k/L0, K1 = K2/(4 eps1 L0));
    3. **condition** (``ligaments_config.condition``) removes its bundles, then
    4. **edits** (``ligaments_config.edits``, in order) act on what is left
       (:func:`knee_drake.model.ligament_edits.apply_edits`): a ``slack_length_scale`` multiplies the
       native slack length of step 2 (the one the system uses; K2 kept, K1 recomputed);
    5. **damping** ``ligaments_config.damping_N_s_per_m`` (N·s/m), if non-zero, on every element;
    6. **wraps**: the surfaces of the wrapping option for the elements still present.

    ``anatomy`` is a :class:`knee_drake.data.anatomy.Anatomy`; ``knee_config`` a ``KneeConfig`` (None:
    no articular rule, the straight set, as the OpenSim export uses). Raises ``KneeDrakeError``
    naming the key (``ligaments.edits[i]...``, ``ligaments.condition``, ``knee.constraint_bundles``).
    The result is memoised on the inputs' values and the data files' stamps; treat it as read-only.
    """
    link_line = (knee_config is not None and knee_config.articular == "constraint_based"
                 and knee_config.constraint_bundles == "link_line")
    reference = knee_config.constraint_reference if link_line else None
    key = (os.fspath(anatomy.folder), anatomy.name, _file_key(anatomy.ligaments_csv),
           _file_key(anatomy.ligament_fibres_csv), repr(ligaments_config), reference)
    hit = _CACHE.get(key)
    if hit is None:
        hit = _resolve(anatomy, ligaments_config, reference)
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = hit
    return ResolvedLigaments(bundles=list(hit.bundles), groups=dict(hit.groups), wraps=dict(hit.wraps))


def _resolve(anatomy, ligaments_config, link_line_reference) -> ResolvedLigaments:
    elements, groups = ligament_set(anatomy, ligaments_config.set)  # 1
    if getattr(ligaments_config, "itb", False):  # Lenhart's ITB1 at the rig's locked hip (model.itb)
        from knee_drake.model.itb import itb_bundle

        elements = list(elements) + [itb_bundle(anatomy.folder, math.radians(ligaments_config.itb_hip_flexion_deg))]
        groups = {**groups, "ITB": ["ITB1"]}
    if link_line_reference is not None:  # 2
        elements = link_line_bundles(elements, link_line_reference, anatomy.name)
    wraps = ligament_wraps(elements, ligaments_config)
    if wraps:
        wrapped = wrapped_reference_lengths(elements, wraps)
        rescaled = []
        for b in elements:
            if b.name in wrapped:
                slack = b.slack_length_m * wrapped[b.name] / b.reference_length_m()
                k2 = b.linear_stiffness_N_per_strain / slack
                b = dataclasses.replace(b, slack_length_m=slack, k2=k2, k1=k2 / (4.0 * b.eps1 * slack))
            rescaled.append(b)
        elements = rescaled
    bundles = apply_edits(elements, list(ligaments_config.edits),  # 3, 4
                          condition=ligaments_config.condition, groups=groups)
    damping = float(ligaments_config.damping_N_s_per_m)
    if damping:  # 5
        bundles = [dataclasses.replace(b, damping_N_s_per_m=damping) for b in bundles]
    return ResolvedLigaments(bundles=bundles, groups=groups,  # 6
                             wraps=ligament_wraps(bundles, ligaments_config))
