"""Kinematic evaluator of the right-leg joint chain of ``lenhart2015.osim`` (pure numpy, SI: m, rad).

What it evaluates: the poses of the bodies pelvis, femur_r, femur_distal_r, patella_r,
tibia_proximal_r, tibia_r, talus_r, calcn_r, toes_r in the pelvis frame, from the model's own
coordinates (hip_flex_r/add/rot; knee_r's six coordinates knee_flex_r, knee_add_r, knee_rot_r,
knee_tx_r, knee_ty_r, knee_tz_r; pf_r's six; ankle_flex_r; subt_angle_r; mtp_angle_r). In this
model file none of the knee's or the patella's coordinates is coupled: each TransformAxis is
``a*q + b`` of its own coordinate (knee_flex_r and pf_flex_r with a = -1, i.e. flexion is a
negative rotation about the femur's z axis) or a constant, so the knee is an independent 6-DOF
joint whose secondary coordinates are inputs here (OpenSim-JAM's COMAK solves them from contact).

OpenSim's CustomJoint convention, as evaluated here: X_PC = X_PF · X_FM(q) · X_CM⁻¹ with F, M the
joint's parent and child offset frames; R_FM = R(a1, f1) R(a2, f2) R(a3, f3) (body-fixed sequence,
each axis given in the frame rotated by the previous ones) and p_FM = Σ f_i t_i with the translation
axes t_i in F. ``tests/test_muscle_paths.py`` checks it against OpenSim 4.6's body transforms.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np
import yaml

from knee_drake.errors import KneeDrakeError
from knee_drake.paths import SDF_ROOT

__all__ = ["DATA_FILE", "LenhartLeg", "load_leg_data", "rot_axis", "rot_xyz_body"]

DATA_FILE: Path = SDF_ROOT / "lenhart2015" / "right_leg_muscles.yaml"


def rot_axis(axis, angle_rad: float) -> np.ndarray:
    """Rotation matrix about the unit-normalised ``axis`` by ``angle_rad`` (rad), Rodrigues."""
    k = np.asarray(axis, float)
    k = k / np.linalg.norm(k)
    K = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle_rad) * K + (1.0 - np.cos(angle_rad)) * (K @ K)


def rot_xyz_body(angles_rad) -> np.ndarray:
    """OpenSim ``orientation`` / ``xyz_body_rotation``: R = Rx(a) Ry(b) Rz(c) (rad)."""
    a, b, c = (float(v) for v in angles_rad)
    return rot_axis((1, 0, 0), a) @ rot_axis((0, 1, 0), b) @ rot_axis((0, 0, 1), c)


def _pose(R: np.ndarray, p) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = R
    X[:3, 3] = p
    return X


def _inv(X: np.ndarray) -> np.ndarray:
    R, p = X[:3, :3], X[:3, 3]
    return _pose(R.T, -R.T @ p)


@lru_cache(maxsize=4)
def load_leg_data(path: str | None = None) -> dict:
    """The parsed ``right_leg_muscles.yaml`` (joints, coordinates, wrap_objects, muscles)."""
    p = Path(path) if path else DATA_FILE
    if not p.is_file():
        raise KneeDrakeError(f"muscle data file {p} not found (run tools/derive_lenhart_muscles.py)")
    return yaml.safe_load(p.read_text())


@dataclass(frozen=True)
class _Joint:
    name: str
    parent: str
    child: str
    X_PF: np.ndarray
    X_CM_inv: np.ndarray
    axes: tuple  # ((kind, axis, coordinate|None, a, b), ...) kind in {"rot", "trans"}


class LenhartLeg:
    """The right-leg chain of lenhart2015.osim. ``poses(q)`` gives every body's 4x4 pose in the
    pelvis frame (m) for a dict of coordinate values (rad or m; missing ones take the model's
    defaults)."""

    def __init__(self, data: dict | None = None):
        data = data if data is not None else load_leg_data()
        self.coordinates = {k: float(v["default"]) for k, v in data["coordinates"].items()}
        self.ranges = {k: tuple(v["range"]) for k, v in data["coordinates"].items()}
        joints = []
        for j in data["joints"]:
            X_PF = _pose(rot_xyz_body(j["parent"]["orientation_xyz_body_rad"]), j["parent"]["translation_m"])
            X_CM = _pose(rot_xyz_body(j["child"]["orientation_xyz_body_rad"]), j["child"]["translation_m"])
            axes = []
            for ta in j.get("transform_axes", []):
                kind = "rot" if ta["name"].startswith("rotation") else "trans"
                a, b = ta["linear"] if "linear" in ta else (0.0, ta["constant"])
                coord = ta["coordinate"] if "linear" in ta else None
                axes.append((kind, np.asarray(ta["axis"], float), coord, float(a), float(b)))
            joints.append(_Joint(j["name"], j["parent"]["body"], j["child"]["body"], X_PF, _inv(X_CM), tuple(axes)))
        self.joints = tuple(joints)
        self.bodies = ("pelvis",) + tuple(j.child for j in joints)

    def full_coordinates(self, q: dict | None) -> dict:
        """``q`` completed with the defaults; unknown names raise KneeDrakeError."""
        out = dict(self.coordinates)
        for k, v in (q or {}).items():
            if k not in out:
                raise KneeDrakeError(f"coordinate {k!r} is not one of the Lenhart right leg's: {sorted(out)}")
            out[k] = float(v)
        return out

    def joint_transform(self, joint: _Joint, q: dict) -> np.ndarray:
        """X_FM(q) of one CustomJoint (identity for a weld)."""
        R = np.eye(3)
        p = np.zeros(3)
        for kind, axis, coord, a, b in joint.axes:
            val = a * (q[coord] if coord else 0.0) + b
            if kind == "rot":
                if val != 0.0:
                    R = R @ rot_axis(axis, val)
            else:
                p = p + val * axis
        return _pose(R, p)

    def poses(self, q: dict | None = None) -> dict:
        """{body: X_pelvis_body (4x4)} for the coordinates ``q`` (rad, m)."""
        qq = self.full_coordinates(q)
        X = {"pelvis": np.eye(4)}
        for j in self.joints:
            X[j.child] = X[j.parent] @ j.X_PF @ self.joint_transform(j, qq) @ j.X_CM_inv
        return X
