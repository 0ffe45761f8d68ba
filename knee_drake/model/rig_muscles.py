"""The Lenhart 2015 right-leg muscles that cross the knee, on the knee-alone rig (femur fixed, tibia
and patella free), as OpenSim-JAM's passive-flexion protocol has them. Pure numpy, SI (m, rad).

JAM's protocol (jam-resources ``matlab/example/PassiveFlexion/examplePassiveFlexion.m``): ForsimTool
on lenhart2015.osim with ``pelvis_tilt`` prescribed at 90° (supine), ``knee_flex_r`` prescribed
0 -> 90°, the knee's five other coordinates and the patella's six unconstrained; every other
coordinate (hip_flex_r/add/rot, ankle_flex_r, subt_angle_r, mtp_angle_r) is neither prescribed nor
unconstrained, so ForsimTool locks it at its default value, 0 in lenhart2015.osim
(:data:`JAM_PASSIVE_FLEXION_POSE`). Every muscle at constant activation 0.02, rigid tendons
(``set_ignore_tendon_compliance(true)``), no activation dynamics.

On our rig the femur (Lenhart ``femur_distal_r``) is welded to the world and the tibia
(``tibia_proximal_r``) and patella (``patella_r``) are the knee's bodies; with the hip and ankle
locked, pelvis and femur_r are rigid with the femur, tibia_r, talus_r, calcn_r and toes_r rigid with
the tibia. A muscle whose path stays on one side exerts no net force on the knee (its pull is
internal to one rigid group), so only the muscles with points on both sides act:
:func:`knee_crossing_muscles`. The quadriceps end on ``patella_r``: without a patella body
(``knee.patella: false``) they are left out (they would need a body to pull)."""

from __future__ import annotations

import copy

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.model.lenhart_leg import LenhartLeg, load_leg_data
from knee_drake.model.muscle_paths import MusclePathSet

__all__ = ["JAM_PASSIVE_FLEXION_POSE", "FEMUR_SIDE", "TIBIA_SIDE", "knee_crossing_muscles", "rig_leg_data",
           "rig_body_transforms", "HAMSTRINGS", "QUADRICEPS", "jam_resources_passive_strains"]

#: The coordinates ForsimTool locks in JAM's passive flexion (rad): lenhart2015.osim's defaults.
JAM_PASSIVE_FLEXION_POSE = {"hip_flex_r": 0.0, "hip_add_r": 0.0, "hip_rot_r": 0.0, "ankle_flex_r": 0.0,
                            "subt_angle_r": 0.0, "mtp_angle_r": 0.0}
#: Lenhart bodies rigid with the rig's femur / tibia (hip and ankle locked).
FEMUR_SIDE = ("pelvis", "femur_r", "femur_distal_r")
TIBIA_SIDE = ("tibia_proximal_r", "tibia_r", "talus_r", "calcn_r", "toes_r")
#: Muscle groups the tests check by moment sign (lenhart2015.osim names).
HAMSTRINGS = ("bflh_r", "bfsh_r", "semimem_r", "semiten_r")
QUADRICEPS = ("recfem_r", "vasint_r", "vaslat_r", "vasmed_r")


def _muscle_bodies(m: dict, data: dict) -> set:
    bodies = {p["body"] for p in m["path_points"]}
    return bodies | {data["wrap_objects"][w["wrap_object"]]["body"] for w in m["path_wraps"]}


def knee_crossing_muscles(data: dict | None = None, patella: bool = True) -> list[str]:
    """Names of the muscles with path points (or wraps) on both the femur side and the tibia/patella
    side (see the module docstring); the patella-ending ones only if ``patella``."""
    data = data if data is not None else load_leg_data()
    out = []
    for m in data["muscles"]:
        b = _muscle_bodies(m, data)
        distal = b & (set(TIBIA_SIDE) | ({"patella_r"} if patella else set()))
        if b & set(FEMUR_SIDE) and distal and (patella or "patella_r" not in b):
            out.append(m["name"])
    return out


def rig_leg_data(names, data: dict | None = None) -> dict:
    """A copy of ``right_leg_muscles.yaml``'s data with only the muscles ``names`` (and their wrap
    objects), in that order: feed it to :class:`MusclePathSet`."""
    data = data if data is not None else load_leg_data()
    by_name = {m["name"]: m for m in data["muscles"]}
    unknown = [n for n in names if n not in by_name]
    if unknown:
        raise KneeDrakeError(f"muscles {unknown} are not Lenhart right-leg muscles")
    out = copy.deepcopy({k: v for k, v in data.items() if k not in ("muscles", "wrap_objects")})
    out["muscles"] = [copy.deepcopy(by_name[n]) for n in names]
    used = {w["wrap_object"] for m in out["muscles"] for w in m["path_wraps"]}
    out["wrap_objects"] = {k: copy.deepcopy(v) for k, v in data["wrap_objects"].items() if k in used}
    return out


def rig_body_transforms(pose: dict | None = None, data: dict | None = None) -> dict:
    """{Lenhart body: (rig link "femur" | "tibia" | "patella", X_link_body 4x4, m)}: where each path
    body sits in the rig link it is rigid with, at the locked ``pose`` (default
    :data:`JAM_PASSIVE_FLEXION_POSE`). Independent of the knee's own coordinates: femur_distal_r is
    the femur link, tibia_proximal_r the tibia link, patella_r the patella link."""
    data = data if data is not None else load_leg_data()
    X = LenhartLeg(data).poses(JAM_PASSIVE_FLEXION_POSE if pose is None else pose)
    inv = np.linalg.inv
    out = {b: ("femur", inv(X["femur_distal_r"]) @ X[b]) for b in FEMUR_SIDE}
    out.update({b: ("tibia", inv(X["tibia_proximal_r"]) @ X[b]) for b in TIBIA_SIDE})
    out["patella_r"] = ("patella", np.eye(4))
    return out


def jam_resources_passive_strains() -> dict:
    """{muscle: passive strain at one max isometric force} of jam-resources' lenhart2015.osim
    (``sdf/lenhart2015/jam_resources_muscle_curves.yaml``, provenance in its header)."""
    import yaml

    from knee_drake.paths import SDF_ROOT

    with open(SDF_ROOT / "lenhart2015" / "jam_resources_muscle_curves.yaml") as f:
        return {k: float(v) for k, v in yaml.safe_load(f)["passive_strain_at_one_norm_force"].items()}


def rig_path_set(patella: bool, data: dict | None = None, passive_strain: str = "osim") -> MusclePathSet:
    """The :class:`MusclePathSet` of :func:`knee_crossing_muscles` on Lenhart's own leg.
    ``passive_strain``: osim (the curve defaults, as the shared .osim) | jam_resources (each muscle's
    ``passive_strain_at_one_norm_force`` from :func:`jam_resources_passive_strains`)."""
    data = data if data is not None else load_leg_data()
    sub = rig_leg_data(knee_crossing_muscles(data, patella), data)
    if passive_strain == "jam_resources":
        strains = jam_resources_passive_strains()
        for m in sub["muscles"]:
            if m["name"] in strains:
                m["passive_strain_at_one_norm_force"] = strains[m["name"]]
    elif passive_strain != "osim":
        raise KneeDrakeError(f"passive_strain: expected osim or jam_resources, got {passive_strain!r}")
    return MusclePathSet(sub, LenhartLeg(sub))
