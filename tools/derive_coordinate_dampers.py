"""Write ``sdf/lenhart2015/coordinate_dampers.yaml``: the SpringGeneralizedForce dampers of
lenhart2015.osim on the knee_r and pf_r coordinates, and of smith2019.osim on its meniscus_medial_r /
meniscus_lateral_r coordinates (viscosity per coordinate, stiffness 0).

Usage: ``python tools/derive_coordinate_dampers.py [--shared /work/shared/data] [--check]``.
Reads lenhart2015.osim, lenhart2015_acld.osim and smith2019.osim and refuses to write unless the
three files give the same knee_r / pf_r values (each an applied force with stiffness 0 and rest
length 0: a pure damper); the meniscus dampers from smith2019.osim (the only file with menisci), after
checking that each meniscus CustomJoint is tibia_proximal_r -> meniscus with identity offset frames
and knee_r's SpatialTransform (rotations about -z, x, y; translations along x, y, z, unit linear),
so that its coordinates are knee_r's map of the meniscus pose in the tibia frame. ``--check``: compare with the committed file instead of writing it
(exit 1 on a difference). Numbers are copied verbatim from the .osim text.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "sdf" / "lenhart2015" / "coordinate_dampers.yaml"
FILES = ("lenhart2015/lenhart2015.osim", "lenhart2015/lenhart2015_acld.osim", "smith2019/smith2019.osim")
JOINTS = {"knee_r": ("knee_flex_r", "knee_add_r", "knee_rot_r", "knee_tx_r", "knee_ty_r", "knee_tz_r"),
          "pf_r": ("pf_flex_r", "pf_rot_r", "pf_tilt_r", "pf_tx_r", "pf_ty_r", "pf_tz_r")}
#: smith2019.osim's meniscus CustomJoints (their coordinates in the SpatialTransform's order).
MENISCUS_FILE = "smith2019/smith2019.osim"
MENISCUS_JOINTS = {f"meniscus_{s}_r": tuple(f"meniscus_{s}_{c}_r" for c in ("flex", "add", "rot", "tx", "ty", "tz"))
                   for s in ("medial", "lateral")}
#: knee_r's SpatialTransform (axis, linear coefficients) per transform axis; the menisci must have it.
KNEE_R_TRANSFORM = (((0, 0, 1), (-1, 0)), ((1, 0, 0), (1, 0)), ((0, 1, 0), (1, 0)),
                    ((1, 0, 0), (1, 0)), ((0, 1, 0), (1, 0)), ((0, 0, 1), (1, 0)))


def osim_dampers(path: Path, joints: dict = JOINTS) -> dict:
    """{coordinate: viscosity text} of the file's SpringGeneralizedForces on the coordinates of
    ``joints``; raises SystemExit for one that is not a pure damper or not applied."""
    wanted = {c for cs in joints.values() for c in cs}
    out = {}
    for e in ET.parse(path).getroot().iter("SpringGeneralizedForce"):
        coord = e.findtext("coordinate").strip()
        if coord not in wanted:
            continue
        if e.findtext("appliesForce", "true").strip() != "true" or float(e.findtext("stiffness")) != 0.0 \
                or float(e.findtext("rest_length", "0")) != 0.0:
            raise SystemExit(f"{path}: SpringGeneralizedForce {e.get('name')} is not a pure applied damper")
        if coord in out:
            raise SystemExit(f"{path}: two SpringGeneralizedForces on {coord}")
        out[coord] = e.findtext("viscosity").strip()
    missing = wanted - set(out)
    if missing:
        raise SystemExit(f"{path}: no damper on {sorted(missing)}")
    return out


def check_meniscus_joints(path: Path) -> None:
    """SystemExit unless each meniscus CustomJoint is tibia_proximal_r (identity offset) -> meniscus
    (identity offset) with knee_r's SpatialTransform, coordinates in MENISCUS_JOINTS' order."""
    root = ET.parse(path).getroot()
    for name, coords in MENISCUS_JOINTS.items():
        j = next((e for e in root.iter("CustomJoint") if e.get("name") == name), None)
        if j is None:
            raise SystemExit(f"{path}: no CustomJoint {name}")
        frames = {f.get("name"): f for f in j.iter("PhysicalOffsetFrame")}
        parent = frames.get(j.findtext("socket_parent_frame").strip())
        if parent is None or parent.findtext("socket_parent").strip() != "/bodyset/tibia_proximal_r":
            raise SystemExit(f"{path}: {name}'s parent is not tibia_proximal_r")
        for f in frames.values():
            if any(float(x) for x in f.findtext("translation").split() + f.findtext("orientation").split()):
                raise SystemExit(f"{path}: {name}: offset frame {f.get('name')} is not the identity")
        axes = j.find("SpatialTransform").findall("TransformAxis")
        if _transform(j) != KNEE_R_TRANSFORM or tuple(a.findtext("coordinates").strip() for a in axes) != coords:
            raise SystemExit(f"{path}: {name}'s SpatialTransform is not knee_r's: {_transform(j)}")
    knee = next(e for e in root.iter("CustomJoint") if e.get("name") == "knee_r")
    if _transform(knee) != KNEE_R_TRANSFORM:
        raise SystemExit(f"{path}: knee_r's SpatialTransform is not {KNEE_R_TRANSFORM}: {_transform(knee)}")


def _transform(joint) -> tuple:
    """((axis), (linear coefficients)) per TransformAxis of a CustomJoint element."""
    return tuple((tuple(int(float(x)) for x in a.findtext("axis").split()),
                  tuple(int(float(x)) for x in a.find("LinearFunction").findtext("coefficients").split()))
                 for a in joint.find("SpatialTransform").findall("TransformAxis"))


def render(shared: Path) -> str:
    values = [osim_dampers(shared / f) for f in FILES]
    if any(v != values[0] for v in values[1:]):
        raise SystemExit(f"the three files differ: {values}")
    v = values[0]
    check_meniscus_joints(shared / MENISCUS_FILE)
    v.update(osim_dampers(shared / MENISCUS_FILE, MENISCUS_JOINTS))
    lines = [
        "# The SpringGeneralizedForce dampers of lenhart2015.osim on its knee_r and pf_r CustomJoint",
        "# coordinates (stiffness 0, rest length 0: generalized force -viscosity * coordinate rate).",
        "# Generated by tools/derive_coordinate_dampers.py; do not edit by hand.",
        "# Source: OpenSim-JAM (github clnsmith/opensim-jam, models/lenhart2015; Apache-2.0, LICENSE) via",
        "# ../shared/data: lenhart2015/lenhart2015.osim (<SpringGeneralizedForce name=\"knee_flex_r\"> ff.,",
        "# near line 13270), identical values in lenhart2015_acld.osim and smith2019/smith2019.osim.",
        "# Units: rotational coordinates N*m*s/rad, translational N*s/m (the .osim's SI).",
        "# meniscus_medial_r / meniscus_lateral_r: smith2019/smith2019.osim only (<SpringGeneralizedForce",
        "# name=\"meniscus_medial_flex_r\"> ff., near line 14719; its CustomJoints meniscus_*_r near line 4974:",
        "# tibia_proximal_r -> meniscus, identity offset frames, knee_r's SpatialTransform (checked by the tool)).",
        "# Used by knee.coordinate_dampers: lenhart (knee_drake.systems.coordinate_dampers); the meniscus",
        "# ones with knee.menisci: true.",
    ]
    for joint, coords in {**JOINTS, **MENISCUS_JOINTS}.items():
        lines.append(f"{joint}:")
        lines += [f"  {c}: {v[c]}" for c in coords]
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--shared", type=Path, default=Path("/work/shared/data"))
    ap.add_argument("--check", action="store_true")
    a = ap.parse_args(argv)
    text = render(a.shared)
    if a.check:
        same = OUT.is_file() and OUT.read_text() == text
        print("same" if same else f"{OUT} differs from the .osim files")
        return 0 if same else 1
    OUT.write_text(text)
    print(f"wrote {OUT}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
