"""Anatomy data sets: the folders under ``sdf/`` (one per knee), loaded into one object.

A data set holds the ligament bundles (``ligaments.csv``), the contact fits (``contact.yaml``),
body data (``body.yaml``) and one SDFormat model per articular variant (``knee_<variant>.sdf``).
Every number in those files carries its source; this module only reads them.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from knee_drake import paths
from knee_drake.errors import KneeDrakeError

#: Root folder of the model data sets (``<repo>/sdf``).
SDF_ROOT = paths.SDF_ROOT

#: Environment variable naming extra folders of data sets (``os.pathsep``-separated), searched
#: after ``SDF_ROOT``: ``KNEE_DRAKE_SDF_PATH=/my/knees knee-drake run ...`` with
#: ``knee.anatomy: my_knee`` loads ``/my/knees/my_knee/``.
SDF_PATH_ENV = "KNEE_DRAKE_SDF_PATH"


def extra_sdf_dirs() -> list[Path]:
    """The folders listed in ``$KNEE_DRAKE_SDF_PATH`` (empty entries ignored)."""
    text = os.environ.get(SDF_PATH_ENV, "")
    return [Path(p) for p in text.split(os.pathsep) if p.strip()]


def find_anatomy_folder(name: str, root: Path | None = None) -> Path | None:
    """The folder of data set ``name``: ``<root or SDF_ROOT>/<name>`` or, failing that, the
    first ``<dir>/<name>`` of ``$KNEE_DRAKE_SDF_PATH``; None when none is a folder."""
    for base in [root or SDF_ROOT, *extra_sdf_dirs()]:
        folder = base / name
        if folder.is_dir():
            return folder
    return None

#: Articular variants and the SDF file each one loads.
ARTICULAR_VARIANTS = ("spherical", "constraint_based", "mesh", "cartilage")


def available_anatomies() -> list[str]:
    """Names of the data sets under ``sdf/`` that have a ``ligaments.csv``."""
    names = set()
    for base in [SDF_ROOT, *extra_sdf_dirs()]:
        if base.is_dir():
            names.update(p.name for p in base.iterdir() if (p / "ligaments.csv").is_file())
    return sorted(names)


@dataclass
class Anatomy:
    """One knee data set. Points are in metres, in the Lenhart frames
    (femur = ``femur_distal_r``, tibia = ``tibia_proximal_r``; +x anterior, +y superior, +z lateral)."""

    name: str
    folder: Path
    contact: dict
    body: dict
    reference_point_m: np.ndarray  # tibial pACL attachment, tibia frame (m)
    extra: dict = field(default_factory=dict)

    @property
    def ligaments_csv(self) -> Path:
        return self.folder / "ligaments.csv"

    def sdf_path(self, articular: str) -> Path:
        """The SDFormat model of this anatomy for an articular variant; a clear error if absent."""
        if articular not in ARTICULAR_VARIANTS:
            raise KneeDrakeError(
                f"knee.articular: unknown variant '{articular}'; known: {', '.join(ARTICULAR_VARIANTS)}")
        path = self.folder / f"knee_{articular}.sdf"
        if not path.is_file():
            have = sorted(p.stem.removeprefix("knee_") for p in self.folder.glob("knee_*.sdf"))
            raise KneeDrakeError(
                f"knee.articular: anatomy '{self.name}' has no '{articular}' model ({path.name} missing);"
                f" available: {', '.join(have) or 'none'}")
        return path

    @property
    def ligament_fibres_csv(self) -> Path:
        return self.folder / "ligament_fibres.csv"


def _read_yaml(path: Path) -> dict:
    try:
        # libyaml's parser when installed (the same objects, ~7x faster; read once per knee build)
        data = yaml.load(path.read_text(), Loader=getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except FileNotFoundError:
        raise KneeDrakeError(f"{path}: missing anatomy file") from None
    except yaml.YAMLError as e:
        raise KneeDrakeError(f"{path}: not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise KneeDrakeError(f"{path}: expected a mapping at the top level")
    return data


def load_anatomy(name: str) -> Anatomy:
    """Load the data set ``sdf/<name>/``; raises :class:`KneeDrakeError` naming what is missing."""
    folder = find_anatomy_folder(name) or SDF_ROOT / name
    if not (folder / "ligaments.csv").is_file():
        raise KneeDrakeError(
            f"knee.anatomy: unknown anatomy '{name}'; available: {', '.join(available_anatomies()) or 'none'}")
    contact = _read_yaml(folder / "contact.yaml")
    body = _read_yaml(folder / "body.yaml")
    try:
        ref = np.asarray(contact["reference_point_mm"], dtype=float) * 1e-3
    except (KeyError, TypeError, ValueError):
        raise KneeDrakeError(f"{folder / 'contact.yaml'}: reference_point_mm missing or not 3 numbers") from None
    if ref.shape != (3,):
        raise KneeDrakeError(f"{folder / 'contact.yaml'}: reference_point_mm must have 3 numbers")
    return Anatomy(name=name, folder=folder, contact=contact, body=body, reference_point_m=ref)
