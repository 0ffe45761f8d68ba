#!/usr/bin/env python
"""Derive ``sdf/lenhart2015/right_leg_muscles.yaml`` from the Lenhart et al. 2015 model.

Run from the repository root::

    python tools/derive_lenhart_muscles.py --shared /work/shared

Reads (read-only) ``<shared>/data/lenhart2015/lenhart2015.osim`` and writes one YAML file with

- ``joints``: the right-leg joint chain pelvis -> femur_r -> femur_distal_r -> {patella_r,
  tibia_proximal_r -> tibia_r -> talus_r -> calcn_r -> toes_r}: parent/child offset frames and, for
  each CustomJoint, the six TransformAxis entries (axis, coordinate, function as a linear
  ``a*q + b`` or a constant; a MultiplierFunction around a Constant is written as that constant
  times the scale);
- ``coordinates``: default value and range of every coordinate of those joints;
- ``wrap_objects``: every wrap surface that one of the right-leg muscles uses (body, type,
  translation, xyz_body_rotation, dimensions or radius/length, quadrant);
- ``muscles``: the 44 right-leg ``Millard2012EquilibriumMuscle`` entries: max isometric force (N),
  optimal fibre length (m), tendon slack length (m), pennation at optimal fibre length (rad), max
  contraction velocity (optimal fibre lengths per second; the model's <defaults> value where the
  muscle has none), the force-velocity curve parameters, path points (body, location m) and path
  wraps (object, method, range).

The model has no ConditionalPathPoint or MovingPathPoint (checked: the script fails if it finds
one) and no WrapSphere / WrapTorus. Numbers are copied verbatim (repr of the parsed float);
the output is deterministic. Licence: Apache-2.0 (``sdf/lenhart2015/LICENSE``).
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
OUT = REPO / "sdf" / "lenhart2015" / "right_leg_muscles.yaml"
JOINTS = ["hip_r", "femur_femur_distal_r", "pf_r", "knee_r", "tibia_tibia_proximal_r", "ankle_r",
          "subtalar_r", "mtp_r"]
MUSCLE_TAG = "Millard2012EquilibriumMuscle"
FV_FIELDS = ["concentric_slope_at_vmax", "concentric_slope_near_vmax", "isometric_slope",
             "eccentric_slope_at_vmax", "eccentric_slope_near_vmax",
             "max_eccentric_velocity_force_multiplier"]


def _vec(text: str) -> list[float]:
    return [float(v) for v in text.split()]


def _frame_name(path: str) -> str:
    return path.strip().split("/")[-1]


def _function(ta: ET.Element) -> dict:
    """One TransformAxis function as {'linear': [a, b]} or {'constant': c}."""
    for child in ta:
        if child.tag == "LinearFunction":
            a, b = _vec(child.findtext("coefficients"))
            return {"linear": [a, b]}
        if child.tag == "Constant":
            return {"constant": float(child.findtext("value"))}
        if child.tag == "MultiplierFunction":
            inner = child.find("function")[0]
            scale = float(child.findtext("scale"))
            if inner.tag != "Constant":
                raise SystemExit(f"unsupported MultiplierFunction around {inner.tag}")
            return {"constant": scale * float(inner.findtext("value"))}
        if child.tag not in ("axis", "coordinates"):
            raise SystemExit(f"unsupported TransformAxis function {child.tag}")
    raise SystemExit("TransformAxis without a function")


def _offset_frames(joint: ET.Element) -> dict:
    out = {}
    frames = joint.find("frames")
    for f in (frames if frames is not None else []):
        out[f.get("name")] = {"parent": _frame_name(f.findtext("socket_parent")),
                              "translation_m": _vec(f.findtext("translation")),
                              "orientation_xyz_body_rad": _vec(f.findtext("orientation"))}
    return out


def _resolve(frame: str, offsets: dict) -> dict:
    """A joint socket: a body name plus the offset (identity when the socket is a body)."""
    if frame in offsets:
        o = offsets[frame]
        return {"body": o["parent"], "translation_m": o["translation_m"],
                "orientation_xyz_body_rad": o["orientation_xyz_body_rad"]}
    return {"body": frame, "translation_m": [0.0, 0.0, 0.0], "orientation_xyz_body_rad": [0.0, 0.0, 0.0]}


def derive(osim_path: Path) -> dict:
    root = ET.parse(osim_path).getroot()
    model = root.find("Model")
    for bad in ("ConditionalPathPoint", "MovingPathPoint", "WrapSphere", "WrapTorus"):
        if model.find(f".//{bad}") is not None:
            raise SystemExit(f"{osim_path} has a {bad}: not supported by this derivation")
    defaults = model.find(f"defaults/{MUSCLE_TAG}")
    vmax_default = float(defaults.findtext("max_contraction_velocity"))

    joints, coords = [], {}
    by_name = {j.get("name"): j for j in model.find("JointSet/objects")}
    for name in JOINTS:
        j = by_name[name]
        offsets = _offset_frames(j)
        entry = {"name": name, "type": j.tag,
                 "parent": _resolve(_frame_name(j.findtext("socket_parent_frame")), offsets),
                 "child": _resolve(_frame_name(j.findtext("socket_child_frame")), offsets)}
        if j.tag == "CustomJoint":
            axes = []
            for ta in j.find("SpatialTransform"):
                cn = (ta.findtext("coordinates") or "").split()
                axes.append({"name": ta.get("name"), "axis": _vec(ta.findtext("axis")),
                             "coordinate": cn[0] if cn else None, **_function(ta)})
            entry["transform_axes"] = axes
            for c in j.iter("Coordinate"):
                coords[c.get("name")] = {"joint": name, "default": float(c.findtext("default_value")),
                                         "range": _vec(c.findtext("range"))}
        elif j.tag != "WeldJoint":
            raise SystemExit(f"unsupported joint type {j.tag} ({name})")
        joints.append(entry)
    leg_bodies = {e["child"]["body"] for e in joints} | {"pelvis"}

    wraps_all = {}
    for body in model.find("BodySet/objects"):
        for w in body.iter():
            if w.tag not in ("WrapEllipsoid", "WrapCylinder"):
                continue
            d = {"body": body.get("name"), "type": w.tag, "translation_m": _vec(w.findtext("translation")),
                 "xyz_body_rotation_rad": _vec(w.findtext("xyz_body_rotation")),
                 "quadrant": w.findtext("quadrant").strip(), "active": w.findtext("active").strip() == "true"}
            if w.tag == "WrapEllipsoid":
                d["dimensions_m"] = _vec(w.findtext("dimensions"))
            else:
                d["radius_m"] = float(w.findtext("radius"))
                d["length_m"] = float(w.findtext("length"))
            wraps_all[w.get("name")] = d

    muscles, used_wraps = [], set()
    for f in model.find("ForceSet/objects"):
        if f.tag != MUSCLE_TAG or not f.get("name").endswith("_r"):
            continue
        pts = []
        for p in f.find("GeometryPath/PathPointSet/objects"):
            if p.tag != "PathPoint":
                raise SystemExit(f"{f.get('name')}: unsupported path point {p.tag}")
            pts.append({"body": _frame_name(p.findtext("socket_parent_frame")), "location_m": _vec(p.findtext("location"))})
        wraps = []
        pws = f.find("GeometryPath/PathWrapSet/objects")
        for w in (pws if pws is not None else []):
            rng = w.findtext("range")
            wraps.append({"wrap_object": w.findtext("wrap_object").strip(),
                          "method": (w.findtext("method") or "hybrid").strip(),
                          "range": _vec(rng) if rng else [-1, -1]})
            used_wraps.add(wraps[-1]["wrap_object"])
        if any(p["body"] not in leg_bodies for p in pts):
            raise SystemExit(f"{f.get('name')}: path point on a body outside the right leg")
        fv = f.find("ForceVelocityCurve")
        vmax = f.findtext("max_contraction_velocity")
        muscles.append({
            "name": f.get("name"),
            "max_isometric_force_N": float(f.findtext("max_isometric_force")),
            "optimal_fiber_length_m": float(f.findtext("optimal_fiber_length")),
            "tendon_slack_length_m": float(f.findtext("tendon_slack_length")),
            "pennation_angle_at_optimal_rad": float(f.findtext("pennation_angle_at_optimal")),
            "max_contraction_velocity_per_s": float(vmax) if vmax else vmax_default,
            "minimum_activation": float(f.findtext("minimum_activation") or 0.0),
            "force_velocity": {k: float(fv.findtext(k)) for k in FV_FIELDS},
            "active_force_length_minimum_value": float(f.findtext("ActiveForceLengthCurve/minimum_value")),
            "path_points": pts,
            "path_wraps": wraps,
        })
    wrap_objects = {k: wraps_all[k] for k in sorted(used_wraps)}
    return {"joints": joints, "coordinates": coords, "wrap_objects": wrap_objects, "muscles": muscles}


HEADER = """\
# Right-leg muscles of Lenhart et al. 2015 (lenhart2015.osim, OpenSim-JAM; Apache-2.0, see LICENSE):
# joint chain, coordinates, wrap surfaces used by these muscles, and 44 Millard2012EquilibriumMuscle
# entries (parameters in SI, path points in their body frames, path wraps).
# Generated by tools/derive_lenhart_muscles.py from the .osim; numbers copied verbatim; do not edit.
# Source: Lenhart RL, Kaiser J, Smith CR, Thelen DG (2015) Ann Biomed Eng 43(11):2675-2685; muscle
# parameters as in that model (Arnold et al. 2010 lower-limb model, rescaled by the authors).
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", default="/work/shared", help="folder holding data/lenhart2015/")
    ap.add_argument("--out", default=str(OUT))
    a = ap.parse_args(argv)
    data = derive(Path(a.shared) / "data" / "lenhart2015" / "lenhart2015.osim")
    text = HEADER + yaml.safe_dump(data, sort_keys=False, default_flow_style=None, width=120)
    Path(a.out).write_text(text)
    print(f"wrote {a.out}: {len(data['muscles'])} muscles, {len(data['wrap_objects'])} wrap objects")
    return 0


if __name__ == "__main__":
    sys.exit(main())
