"""Condyle method ``envelope`` (constraint-based knee M2): the femoral condyle as the envelope of
the tibial plateau plane along the traced mechanism path (a conjugate surface of the plateau).
Fast: analytic motions and committed files only."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from knee_drake.model import condyles as cd
from knee_drake.model import constraint_model as cm
from knee_drake.model import mechanism as mech
from knee_drake.errors import KneeDrakeError

ROOT = Path(__file__).resolve().parents[1]
LEN = ROOT / "sdf/lenhart2015"


def _hinge_path(axis_point_m, flexion_deg):
    """Tibia rotating in flexion about the femoral ML line through ``axis_point_m`` (no other motion)."""
    A = np.asarray(axis_point_m, float)
    q = []
    for f in np.radians(flexion_deg):
        R, _ = mech.pose([f, 0, 0, 0, 0, 0])
        q.append([f, 0.0, 0.0, *(A - R @ A)])
    n = len(q)
    return mech.Path(np.asarray(flexion_deg, float), np.array(q), np.zeros((n, 1)), ["hinge"], np.zeros(n),
                     np.full(n, np.nan), "analytic hinge")


def _plateau(z):
    return cd.Plateau(np.zeros(3), np.array([0.0, 1.0, 0.0]), z)


def test_hinge_envelope_is_the_circle_about_the_axis():
    """A plane rotating about a line at height h above it envelopes a circle of radius h about that
    line; the contact is the foot of the axis on the plane (a fixed tibial point), and every sphere
    centre sits at h − r from the axis. A contact point with the wrong velocity condition (e.g.
    v·n taken in the tibia frame, or a fixed contact elsewhere) gives neither."""
    h, z = 0.025, -0.02
    A = np.array([0.004, h, z])
    path = _hinge_path(A, np.arange(0.0, 90.01, 1.0))
    geo = cd.generate_envelope_condyles(path, {"medial": _plateau(z), "lateral": _plateau(-z)})
    c = geo.compartments["medial"]
    assert np.allclose(c.tibial_point_m, [A[0], 0.0, z], atol=1e-9)
    r = np.linalg.norm((c.profile_femur_m - A)[:, :2], axis=1)
    assert np.allclose(r, h, atol=1e-9)
    d = np.linalg.norm((c.sphere_centres_m - A)[:, :2], axis=1)
    assert np.allclose(d, h - geo.sphere_radius_m, atol=1e-6)
    clear = cd.plane_clearance(geo, path, {"medial": _plateau(z), "lateral": _plateau(-z)}, path.flexion_deg)
    # touches, never cuts; spheres 1 mm apart on a 22 mm circle: the nearest is ≤ 0.5² / (2·22) mm
    # ≈ 6 µm above the plane between two sphere positions
    assert clear["medial"].min() > -1e-7 and clear["medial"].max() < 1e-5


def test_rolling_envelope_moves_the_contact_with_the_roll():
    """Hinge axis translating forward by ρ per radian (rolling of a circle of radius ρ = h):
    the instantaneous centre is on the plane, so the contact is there, moving ρ·θ along the plateau."""
    h, z = 0.02, 0.0
    f = np.arange(0.0, 60.01, 1.0)
    q = []
    for th in np.radians(f):
        R, _ = mech.pose([th, 0, 0, 0, 0, 0])
        A_T = np.array([-h * th, h, z])  # axis in the tibia frame: rolls backwards on the plateau
        A_F = np.array([0.0, h, z])
        q.append([th, 0, 0, *(A_F - R @ A_T)])
    n = len(q)
    path = mech.Path(f, np.array(q), np.zeros((n, 1)), ["roll"], np.zeros(n), np.full(n, np.nan), "rolling")
    pt = [cd.envelope_contact_point(qq, dq, _plateau(z)) for qq, dq in
          zip(cd._path_spline(path)(np.radians(f)), cd._path_spline(path)(np.radians(f), 1))]
    assert np.allclose(np.array(pt)[:, 0], -h * np.radians(f), atol=1e-7)


def test_degenerate_characteristic_line_is_a_clear_error():
    # pure translation along the plateau normal: no point's velocity is tangent to the plane
    f = np.arange(0.0, 10.01, 1.0)
    q = np.zeros((len(f), 6))
    q[:, 0] = np.radians(f) * 0.0
    q[:, 4] = -1e-3 * f
    path = mech.Path(f, q, np.zeros((len(f), 1)), ["x"], np.zeros(len(f)), np.full(len(f), np.nan), "x")
    with pytest.raises(KneeDrakeError, match="characteristic line"):
        cd.generate_envelope_condyles(path, {"medial": _plateau(0.0), "lateral": _plateau(0.01)})


def _profile(folder, side):
    rows = [r for r in csv.DictReader(open(folder / "condyle_profiles.csv")) if r["compartment"] == side]
    P = np.array([[float(r[f"femur_{a}_mm"]) for a in "xyz"] for r in rows]) / 1e3
    N = np.array([[float(r[f"plateau_normal_femur_{a}"]) for a in "xyz"] for r in rows])
    return P, N


@pytest.mark.parametrize("folder", ["constraint_based/envelope", "constraint_based/sancisi2017/envelope"])
def test_committed_envelope_profiles_are_tangent_to_the_plateau(folder):
    """Envelope condition: along the profile the femoral contact point moves in the plateau's
    tangent plane (dP·N = 0); the Table 3.1 traced profile does not (it crosses the plane)."""
    for side in ("medial", "lateral"):
        P, N = _profile(LEN / folder, side)
        dP = np.gradient(P, axis=0)
        rate = np.abs(np.einsum("ij,ij->i", dP, N)) / np.maximum(np.linalg.norm(dP, axis=1), 1e-12)
        assert np.median(rate) < 2e-3, side
    P, N = _profile(LEN / "constraint_based", "medial")
    dP = np.gradient(P, axis=0)
    rate = np.abs(np.einsum("ij,ij->i", dP, N)) / np.maximum(np.linalg.norm(dP, axis=1), 1e-12)
    assert rate.max() > 0.05


@pytest.mark.parametrize("reference", ["thesis_4link", "sancisi2017"])
def test_committed_envelope_chain_never_cuts_the_plateau_along_its_trace(reference):
    """Along the traced mechanism path the shipped (trimmed) envelope chain stays on or above the
    plateau planes (≥ −trim tolerance) and the medial chain touches at every pose (the Table 3.1
    chain of the same path cuts 5.7 mm into the medial plateau)."""
    rows = list(csv.DictReader(open(LEN / cm.OUT_DIR[reference] / "mechanism_path.csv")))
    f = np.array([float(r["flexion_deg"]) for r in rows])
    q = np.array([[np.radians(float(r["flexion_deg"])), np.radians(float(r["adduction_deg"])),
                   np.radians(float(r["internal_rotation_deg"])),
                   *(float(r[k]) / 1e3 for k in ("tx_mm", "ty_mm", "tz_mm"))] for r in rows])
    n = len(q)
    path = mech.Path(f, q, np.zeros((n, 1)), ["trace"], np.zeros(n), np.full(n, np.nan), "committed trace")
    folder = LEN / cm.out_dir(reference, "envelope")
    spheres = list(csv.DictReader(open(folder / "condyle_spheres.csv")))
    pl = cm.plateaus()
    for side in ("medial", "lateral"):
        C = np.array([[float(r[f"centre_{a}_mm"]) for a in "xyz"] for r in spheres if r["compartment"] == side]) / 1e3
        comp = cd.Compartment(side, f, None, None, None, None, sphere_centres_m=C)
        geo = cd.CondyleGeometry({side: comp}, 3e-3, 0, 0, None)
        clear = cd.plane_clearance(geo, path, pl, f)[side]
        # the path CSV rounds translations to 1e-4 mm and angles to 1e-4 deg: ~2 µm of pose noise
        assert clear.min() > -cm.ENVELOPE_TRIM_M - 5e-6, (side, clear.min())
        if side == "medial":
            assert clear.max() < 0.05e-3
    meta = json.loads((folder / "condyles_meta.json").read_text())
    assert meta["condyle_method"] == "envelope" and "trimmed" in meta


def test_envelope_keys_select_the_envelope_sdf():
    assert cm.sdf_name("thesis_4link", "envelope") == "knee_constraint_based_envelope.sdf"
    assert cm.sdf_name("sancisi2017", "envelope") == "knee_constraint_based_sancisi2017_envelope.sdf"
    assert cm.sdf_name() == "knee_constraint_based.sdf"
    with pytest.raises(KneeDrakeError, match="condyle method"):
        cm.sdf_name("thesis_4link", "spline")
    from knee_drake.app.scenarios import load_and_validate

    with pytest.raises(KneeDrakeError, match="knee.condyle_method"):
        load_and_validate(ROOT / "scenarios/passive_flexion_constraint.yaml", ["knee.condyle_method=spline"])
    for name in ("knee_constraint_based_envelope.sdf", "knee_constraint_based_sancisi2017_envelope.sdf"):
        assert (LEN / name).is_file()
