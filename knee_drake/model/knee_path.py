"""The Lenhart subject's measured knee path as coupled coordinates of ``lenhart2015.osim``'s knee_r and
pf_r, and moment arms about knee flexion along it (pure numpy, SI: m, rad).

Why: in lenhart2015.osim the quadriceps end on the patella, a child of the femur, so their moment
arm about knee_flex_r with every other coordinate held is exactly 0 (docs/muscles.md). Along a path
on which the five secondary knee coordinates and the six patellofemoral ones are functions of the
flexion θ (a 1-DOF knee, as gait2354's coupled knee), the generalized force of a muscle of tension
T about θ is -T dL/dθ: the quadriceps' effective knee moment arm, the one a static optimization
over a 1-DOF knee needs (virtual work; the patellar tendon is then inextensible, as the measured
patella motion implies).

The path: the ``passive`` condition of ``sdf/lenhart2015/dynamic_mri_kinematics.csv`` (the subject's
own knee moved passively under dynamic MRI, 9-45° of flexion), each coordinate fitted by a cubic in θ
(least squares) and held at its end value outside the measured range. Conversions (checked against
``knee_drake.model.kinematics`` in ``tests/test_muscle_paths.py``): the Grood-Suntay angles (flexion,
adduction, internal rotation) ARE knee_r's body-fixed z(-θ)-x-y rotations (knee_flex_r, knee_add_r,
knee_rot_r); knee_r's translation is the tibia origin in femur_distal_r, t = p_ref + d - R p_ref with
p_ref the reference point (contact.yaml) and d its measured displacement (femur axes, medial = -z);
the patella's (flexion, medial rotation, medial tilt) are pf_flex_r, pf_rot_r, pf_tilt_r and its
origin is the MRI placement (pf_t*_r defaults) plus the measured displacement.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import yaml

from knee_drake.errors import KneeDrakeError
from knee_drake.model.lenhart_leg import rot_axis
from knee_drake.paths import SDF_ROOT
from knee_drake.data.subject_data import load_dynamic_mri

__all__ = ["KneePath", "measured_coordinates", "mri_knee_path", "coupled_moment_arms"]

_ANGLES = {"knee_add_r": "adduction_deg", "knee_rot_r": "internal_rotation_deg", "pf_flex_r": "patellar_flexion_deg",
           "pf_rot_r": "patellar_rotation_deg", "pf_tilt_r": "patellar_tilt_deg"}
_PATELLA = {"pf_tx_r": "patella_anterior_mm", "pf_ty_r": "patella_proximal_mm", "pf_tz_r": "patella_lateral_mm"}


@dataclass(frozen=True)
class KneePath:
    """Coupled knee coordinates as cubics in the flexion θ (rad): ``coeffs`` {coordinate:
    np.polyfit coefficients in θ}, valid on ``range_rad`` (held at the ends outside it)."""

    coeffs: dict
    range_rad: tuple

    def coordinates(self, flexion_rad: float) -> dict:
        """{lenhart2015.osim coordinate: value (rad or m)} at knee flexion θ, knee_flex_r included."""
        th = float(np.clip(flexion_rad, *self.range_rad))
        out = {k: float(np.polyval(c, th)) for k, c in self.coeffs.items()}
        out["knee_flex_r"] = float(flexion_rad)
        return out


def measured_coordinates(condition: str = "passive", mri_csv=None) -> tuple[np.ndarray, dict]:
    """(flexion θ (n,) rad, {coordinate: (n,) values}) of every frame of one dynamic-MRI condition,
    converted to lenhart2015.osim's knee_r / pf_r coordinates (module docstring)."""
    data = load_dynamic_mri(mri_csv) if mri_csv else load_dynamic_mri()
    if condition not in data:
        raise KneeDrakeError(f"knee path: condition {condition!r} not in the dynamic-MRI file ({sorted(data)})")
    d = data[condition]
    if any(np.isnan(d[c]).any() for c in list(_ANGLES.values()) + list(_PATELLA.values())):
        raise KneeDrakeError(f"knee path: condition {condition!r} has no valid patella poses (nan)")
    th = np.radians(d["flexion_deg"])
    contact = yaml.safe_load((SDF_ROOT / "lenhart2015" / "contact.yaml").read_text())
    p_ref = np.asarray(contact["reference_point_mm"], float) / 1000.0
    pf = yaml.safe_load((SDF_ROOT / "lenhart2015" / "patellofemoral.yaml").read_text())
    p_pat = np.asarray(pf["patella"]["placement_in_femur_mm"], float) / 1000.0
    cols = {k: np.radians(d[v]) for k, v in _ANGLES.items()}
    t = np.empty((len(th), 3))
    for i in range(len(th)):
        R = rot_axis((0, 0, 1), -th[i]) @ rot_axis((1, 0, 0), cols["knee_add_r"][i]) @ \
            rot_axis((0, 1, 0), cols["knee_rot_r"][i])
        disp = np.array([d["ref_anterior_mm"][i], d["ref_proximal_mm"][i], -d["ref_medial_mm"][i]]) / 1000.0
        t[i] = p_ref + disp - R @ p_ref
    cols.update({"knee_tx_r": t[:, 0], "knee_ty_r": t[:, 1], "knee_tz_r": t[:, 2]})
    for j, (k, v) in enumerate(_PATELLA.items()):
        cols[k] = p_pat[j] + d[v] / 1000.0
    return th, cols


def mri_knee_path(condition: str = "passive", degree: int = 3, mri_csv=None) -> KneePath:
    """The measured path of one dynamic-MRI condition, each coordinate a least-squares polynomial of
    ``degree`` in θ (module docstring; the moment arms' sensitivity to the degree is in
    docs/muscles.md)."""
    th, cols = measured_coordinates(condition, mri_csv)
    coeffs = {k: np.polyfit(th, v, degree) for k, v in cols.items()}
    return KneePath(coeffs, (float(th.min()), float(th.max())))


def coupled_moment_arms(paths, knee_path: KneePath, flexion_rad: float, q_other: dict | None = None,
                        h_rad: float = 1e-4) -> np.ndarray:
    """Every muscle's moment arm (m) about knee flexion along ``knee_path``: -dL/dθ by central
    differences, the other coordinates ``q_other`` (hip, ankle, ...) held."""
    base = dict(q_other or {})
    qp = {**base, **knee_path.coordinates(flexion_rad + h_rad)}
    qm = {**base, **knee_path.coordinates(flexion_rad - h_rad)}
    paths.lengths({**base, **knee_path.coordinates(flexion_rad)})  # wrap search hints at the centre
    return -(paths.lengths(qp) - paths.lengths(qm)) / (2.0 * h_rad)
