"""The anatomy's own subject as a reference: an anatomy folder may carry its subject's knee
kinematics measured in vivo as ``dynamic_mri_kinematics.csv`` (the Lenhart 2015 knee does:
``sdf/lenhart2015/dynamic_mri_kinematics.csv``, derived by ``tools/derive_dynamic_mri.py``;
provenance in the file's header).

The literature bands of MISSION.md §6 describe knees in general; this is the one knee our
anatomy comes from. :func:`compare_with_dynamic_mri` puts a passive-flexion result (values on a
flexion grid) beside the subject's frames at the same flexion angles.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.data.tables import data_lines
from knee_drake.paths import SDF_ROOT

#: File name of the measured kinematics inside an anatomy folder.
MRI_FILE = "dynamic_mri_kinematics.csv"
MRI_CSV = SDF_ROOT / "lenhart2015" / MRI_FILE
CONDITIONS = ("passive", "elastic", "inertia")
#: Compared quantities: column -> unit (columns named as in the passive-flexion time series).
QUANTITIES = {
    "internal_rotation_deg": "deg",
    "adduction_deg": "deg",
    "ref_anterior_mm": "mm",
    "ref_proximal_mm": "mm",
    "ref_medial_mm": "mm",
}
#: The patella's (columns named as in the extension exercise's time series); nan in the file
#: where a condition's patella tracking is unusable.
PATELLA_QUANTITIES = {
    "patellar_flexion_deg": "deg",
    "patellar_rotation_deg": "deg",
    "patellar_tilt_deg": "deg",
    "patella_anterior_mm": "mm",
    "patella_proximal_mm": "mm",
    "patella_lateral_mm": "mm",
}
_UNITS = {**QUANTITIES, **PATELLA_QUANTITIES}


def load_dynamic_mri(path: Path | str = MRI_CSV) -> dict[str, dict[str, np.ndarray]]:
    """The subject's frames per condition: {condition: {column: (n,) array}}, sorted by
    flexion (deg / mm, columns as :data:`QUANTITIES` plus ``flexion_deg`` and ``frame``)."""
    path = Path(path)
    if not path.is_file():
        raise KneeDrakeError(f"{path}: dynamic-MRI kinematics file not found "
                             "(regenerate it with tools/derive_dynamic_mri.py)")
    rows = list(csv.DictReader(data_lines(str(path))))
    out: dict[str, dict[str, np.ndarray]] = {}
    for cond in sorted({r["condition"] for r in rows}):
        sel = [r for r in rows if r["condition"] == cond]
        names = ("frame", "flexion_deg", *QUANTITIES, *(q for q in PATELLA_QUANTITIES if q in sel[0]))
        cols = {k: np.array([float(r[k]) for r in sel]) for k in names}
        order = np.argsort(cols["flexion_deg"], kind="stable")
        out[cond] = {k: v[order] for k, v in cols.items()}
    return out


def compare_with_dynamic_mri(grid: dict, conditions=CONDITIONS, path: Path | str = MRI_CSV,
                             quantities=None) -> dict:
    """Model vs subject at the subject's frames.

    ``grid``: model values vs flexion (``flexion_deg`` increasing plus the ``quantities``
    columns, default :data:`QUANTITIES`), e.g.
    :func:`knee_drake.experiments.common.analysis_on_flexion_grid`. The model is interpolated at
    each MRI frame's flexion angle; frames outside the model's flexion range are left out, and a
    quantity the condition has no usable frames of is None. Returns, per condition, the
    subject's flexion range and frame count, and per quantity the RMS and mean (model − subject)
    differences, the subject's own min / max and the model's min / max over the same frames.
    """
    data = load_dynamic_mri(path)
    flex = np.asarray(grid["flexion_deg"], dtype=float)
    out: dict = {"source": _source_line(path), "conditions": {}}
    for cond in conditions:
        if cond not in data:
            raise KneeDrakeError(f"dynamic MRI: no condition '{cond}' (have {', '.join(data)})")
        d = data[cond]
        keep = (d["flexion_deg"] >= flex[0]) & (d["flexion_deg"] <= flex[-1])
        if not np.any(keep):
            out["conditions"][cond] = None
            continue
        f = d["flexion_deg"][keep]
        entry = {"n_frames": int(np.count_nonzero(keep)),
                 "flexion_range_deg": [float(f.min()), float(f.max())]}
        for q in (quantities or QUANTITIES):
            if q not in d or not np.all(np.isfinite(d[q][keep])):
                entry[q] = None
                continue
            subject = d[q][keep]
            model = np.interp(f, flex, np.asarray(grid[q], dtype=float))
            diff = model - subject
            entry[q] = {"unit": _UNITS[q], "rms_difference": float(np.sqrt(np.mean(diff ** 2))),
                        "mean_difference": float(np.mean(diff)),
                        "subject_min": float(subject.min()), "subject_max": float(subject.max()),
                        "model_min": float(model.min()), "model_max": float(model.max())}
        out["conditions"][cond] = entry
    return out


def compare_for_anatomy(grid: dict, anatomy_folder, conditions=CONDITIONS, quantities=None) -> dict | None:
    """:func:`compare_with_dynamic_mri` with the anatomy folder's own file, or None when the
    anatomy carries no measured kinematics."""
    path = mri_file_for(anatomy_folder)
    if path is None:
        return None
    return compare_with_dynamic_mri(grid, conditions=conditions, path=path, quantities=quantities)


def combined_rms(entry: dict, columns) -> float:
    """The RMS differences of several axes of one condition (``entry`` as in
    :func:`compare_with_dynamic_mri`) combined as a 3-D RMS distance (same unit)."""
    return float(np.sqrt(sum(entry[q]["rms_difference"] ** 2 for q in columns)))


def mri_file_for(anatomy_folder: Path | str) -> Path | None:
    """The anatomy folder's measured-kinematics file, or None when it has none."""
    path = Path(anatomy_folder) / MRI_FILE
    return path if path.is_file() else None


def _source_line(path: Path | str) -> str:
    """First header comment of the data file (what was measured, on whom) and its path."""
    with open(path, encoding="utf-8") as handle:
        first = handle.readline().lstrip("#").strip()
    return f"{first} ({Path(path).parent.name}/{Path(path).name})"
