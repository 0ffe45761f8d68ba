"""Mapping of the Lenhart 2015 right-leg muscles onto the right leg of our full body (gait2354 scaled
uniformly by ``sdf/fullbody/model.yaml`` ``scaling.length_scale``, with the detailed Lenhart knee
between femur_r and tibia_r). Pure numpy, SI (m).

The two legs share frames' conventions (OpenSim: x anterior, y superior, z lateral) and the same
ankle and subtalar axes (both from Delp et al. 1990's foot), but not the segment lengths: our femur
(hip centre to the Lenhart knee frame) is 13.5 % longer, our shank (knee frame to ankle) 14 % longer,
our foot 6.4 % larger, our pelvis's hip centre 8 mm more posterior, 12 mm lower and 3 mm more medial
than Lenhart's. The map, per body (the only landmarks both models have are the joint centres):

- pelvis: per-axis scaling about the pelvis origin that takes Lenhart's hip centre onto ours
  (OpenSim's Scale tool with one marker pair per axis);
- femur_r: the proximal femur (y ≥ -0.08 m below the hip centre) rigid with the hip centre, the
  distal femur (within 0.08 m above the Lenhart knee frame) rigid with the knee frame, the shaft in
  between stretched along the femur's y axis (displacement interpolated linearly in y);
- femur_distal_r, patella_r, tibia_proximal_r: unchanged (the detailed knee is Lenhart's, unscaled);
- tibia_r: Lenhart's tibia_r is tibia_proximal_r + 6 mm x; our tibia_r IS the knee's tibia frame
  (``build.fullbody.add_full_body`` welds it with the identity), so points move to that frame, then the
  proximal tibia (0.08 m below the knee frame) stays, the distal 0.08 m moves with the ankle centre
  and the shaft stretches in between;
- talus_r, calcn_r, toes_r: uniform scaling by the ratio of the subtalar offsets (ours / Lenhart's;
  the mtp offsets give the same ratio within 0.03 %).

Wrap-object centres move with their body's map; their dimensions are not scaled (the knee's are
Lenhart's own; the pelvis and femoral-shaft ones change by < 3 % under the map). Optimal fibre and
tendon slack lengths are scaled by the ratio of each musculotendon length at the default pose
(mapped / Lenhart), as OpenSim's Scale tool does; max isometric forces are kept.
The mapped joint chain uses our joint offsets (gait2354 × length scale) and our mtp axis
(gait2354's, the opposite direction of Lenhart's: mtp_angle_r has gait2354's sign).
"""

from __future__ import annotations

import copy
from pathlib import Path

import numpy as np
import yaml

from knee_drake.model.lenhart_leg import LenhartLeg, load_leg_data
from knee_drake.model.muscle_paths import MusclePathSet
from knee_drake.paths import SDF_ROOT

__all__ = ["GAIT2354_RIGHT_LEG", "our_landmarks", "lenhart_landmarks", "map_point", "mapped_leg_data",
           "COORDINATE_NAMES"]

# gait2354_simbody.osim (generic, unscaled) right-leg joint offsets, m: hip_r in pelvis, ankle_r in
# tibia_r, subtalar_r in talus_r, mtp_r in calcn_r; and its mtp axis. The knee's frozen 0° translation
# (already scaled) is ``knee_translation_frozen_at_0deg_m`` of sdf/fullbody/model.yaml.
GAIT2354_RIGHT_LEG = {
    "hip_in_pelvis_m": (-0.0707, -0.0661, 0.0835),
    "ankle_in_tibia_m": (0.0, -0.43, 0.0),
    "subtalar_in_talus_m": (-0.04877, -0.04195, 0.00792),
    "mtp_in_calcn_m": (0.1788, -0.002, 0.00108),
    "mtp_axis": (-0.5809544, 0.0, 0.81393611),
}
# Lenhart (lenhart2015.osim) coordinate -> full-body coordinate (sign): the knee's own JCS flexion is
# -knee_angle_r (build.fullbody.FullBody.sign); the 5 secondary knee coordinates have no full-body name.
COORDINATE_NAMES = {"hip_flex_r": ("hip_flexion_r", 1.0), "hip_add_r": ("hip_adduction_r", 1.0),
                    "hip_rot_r": ("hip_rotation_r", 1.0), "knee_flex_r": ("knee_angle_r", -1.0),
                    "ankle_flex_r": ("ankle_angle_r", 1.0), "subt_angle_r": ("subtalar_angle_r", 1.0),
                    "mtp_angle_r": ("mtp_angle_r", 1.0)}
PROXIMAL_RIGID_M = 0.08  # the rigid end regions of femur and tibia (m)
TIBIA_R_IN_PROXIMAL_M = np.array([0.006, 0.0, 0.0])  # lenhart2015.osim weld tibia_proximal_r -> tibia_r


def _joint(data, name):
    return next(j for j in data["joints"] if j["name"] == name)


def lenhart_landmarks(data: dict | None = None) -> dict:
    """Joint centres of the Lenhart leg in its own body frames (m)."""
    data = data if data is not None else load_leg_data()
    return {"hip_in_pelvis": np.array(_joint(data, "hip_r")["parent"]["translation_m"]),
            "knee_in_femur": np.array(_joint(data, "femur_femur_distal_r")["parent"]["translation_m"]),
            "ankle_in_tibia": np.array(_joint(data, "ankle_r")["parent"]["translation_m"]),
            "subtalar_in_talus": np.array(_joint(data, "subtalar_r")["parent"]["translation_m"]),
            "mtp_in_calcn": np.array(_joint(data, "mtp_r")["parent"]["translation_m"])}


def our_landmarks(fullbody_model_yaml: Path | None = None) -> dict:
    """The same joint centres in our full body's frames (m): gait2354 × length scale, the knee frame
    at the frozen 0° knee translation; our tibia_r is the knee's tibia frame."""
    p = fullbody_model_yaml or SDF_ROOT / "fullbody" / "model.yaml"
    fb = yaml.safe_load(Path(p).read_text())
    s = float(fb["scaling"]["length_scale"])
    g = GAIT2354_RIGHT_LEG
    return {"hip_in_pelvis": s * np.array(g["hip_in_pelvis_m"]),
            "knee_in_femur": np.array(fb["knee_translation_frozen_at_0deg_m"], float),
            "ankle_in_tibia": s * np.array(g["ankle_in_tibia_m"]),  # in tibia_r = the knee's tibia frame
            "subtalar_in_talus": s * np.array(g["subtalar_in_talus_m"]),
            "mtp_in_calcn": s * np.array(g["mtp_in_calcn_m"]),
            "length_scale": s}


def _ramp(y, y_rigid_top, y_rigid_bottom):
    """0 above y_rigid_top, 1 below y_rigid_bottom, linear between (y decreasing distally)."""
    return float(np.clip((y_rigid_top - y) / (y_rigid_top - y_rigid_bottom), 0.0, 1.0))


def map_point(body: str, p_m, lm_L: dict, lm_O: dict) -> tuple[str, np.ndarray]:
    """(body, location m) of a Lenhart point on our leg; see the module docstring."""
    p = np.asarray(p_m, float)
    if body == "pelvis":
        return body, p * (lm_O["hip_in_pelvis"] / lm_L["hip_in_pelvis"])
    if body == "femur_r":
        kL, kO = lm_L["knee_in_femur"], lm_O["knee_in_femur"]
        w = _ramp(p[1], -PROXIMAL_RIGID_M, kL[1] + PROXIMAL_RIGID_M)
        return body, p + w * (kO - kL)
    if body == "tibia_r":
        q = p + TIBIA_R_IN_PROXIMAL_M
        aL = lm_L["ankle_in_tibia"] + TIBIA_R_IN_PROXIMAL_M
        aO = lm_O["ankle_in_tibia"]
        w = _ramp(q[1], -PROXIMAL_RIGID_M, aL[1] + PROXIMAL_RIGID_M)
        return body, q + w * (aO - aL)
    if body in ("talus_r", "calcn_r", "toes_r"):
        return body, p * foot_scale(lm_L, lm_O)
    return body, p  # femur_distal_r, patella_r, tibia_proximal_r: the knee is Lenhart's


def foot_scale(lm_L: dict, lm_O: dict) -> float:
    """Uniform foot scale: |subtalar offset| ours / Lenhart's."""
    return float(np.linalg.norm(lm_O["subtalar_in_talus"]) / np.linalg.norm(lm_L["subtalar_in_talus"]))


def mapped_leg_data(data: dict | None = None, fullbody_model_yaml: Path | None = None) -> dict:
    """A copy of ``right_leg_muscles.yaml``'s data with our joint offsets, mapped path points and
    wrap centres, and rescaled optimal fibre / tendon slack lengths (same schema: feed it to
    :class:`LenhartLeg` and :class:`~knee_drake.model.muscle_paths.MusclePathSet`)."""
    data = data if data is not None else load_leg_data()
    lm_L, lm_O = lenhart_landmarks(data), our_landmarks(fullbody_model_yaml)
    out = copy.deepcopy(data)
    _joint(out, "hip_r")["parent"]["translation_m"] = [float(v) for v in lm_O["hip_in_pelvis"]]
    _joint(out, "femur_femur_distal_r")["parent"]["translation_m"] = [float(v) for v in lm_O["knee_in_femur"]]
    _joint(out, "tibia_tibia_proximal_r")["parent"]["translation_m"] = [0.0, 0.0, 0.0]
    _joint(out, "ankle_r")["parent"]["translation_m"] = [float(v) for v in lm_O["ankle_in_tibia"]]
    _joint(out, "subtalar_r")["parent"]["translation_m"] = [float(v) for v in lm_O["subtalar_in_talus"]]
    _joint(out, "mtp_r")["parent"]["translation_m"] = [float(v) for v in lm_O["mtp_in_calcn"]]
    mtp = _joint(out, "mtp_r")
    rot1 = next(t for t in mtp["transform_axes"] if t["name"] == "rotation1")
    rot1["axis"] = [float(v) for v in GAIT2354_RIGHT_LEG["mtp_axis"]]
    for name, w in out["wrap_objects"].items():
        w["translation_m"] = [float(v) for v in map_point(w["body"], w["translation_m"], lm_L, lm_O)[1]]
    for m in out["muscles"]:
        for p in m["path_points"]:
            p["body"], loc = map_point(p["body"], p["location_m"], lm_L, lm_O)
            p["location_m"] = [float(v) for v in loc]
    # musculotendon lengths at the default pose, before and after
    L0 = MusclePathSet(data, LenhartLeg(data)).lengths()
    L1 = MusclePathSet(out, LenhartLeg(out)).lengths()
    for m, a, b in zip(out["muscles"], L0, L1):
        m["optimal_fiber_length_m"] *= float(b / a)
        m["tendon_slack_length_m"] *= float(b / a)
        m["length_scale_from_lenhart"] = float(b / a)
    return out
