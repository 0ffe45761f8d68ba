"""Tests of the cylinder wrap (knee_drake.model.wrap_cylinder) and of the lenhart_all wrapping option."""

import csv

import numpy as np
import pytest

from knee_drake.data.anatomy import load_anatomy
from knee_drake.model.kinematics import R_from_jcs
from knee_drake.model.wrap_cylinder import LENHART_WRAP_CYLINDERS, Cylinder, cylinder_wrap_path
from knee_drake.model.wrap_ellipsoid import _rot_xyz_body
from knee_drake.model.ligament_set import ligament_set

CAPSULE = LENHART_WRAP_CYLINDERS["Capsule_r"]
ANATOMY = load_anatomy("lenhart2015")
FIBRES = {f.name: f for f in ligament_set(ANATOMY, "lenhart_fibres")[0]}
PCAP = [f"pCAP{i}" for i in range(1, 9)]


def _cylinder(r=0.01, centre=(0.0, 0.0, 0.0), angles=(0.0, 0.0, 0.0)):
    return Cylinder.from_opensim("c", "femur", centre, angles, r, 0.5)


def test_helix_length_is_exact():
    """Points 30 and 25 mm from the axis of a 10 mm cylinder, 20 mm apart along it: the unrolled
    path is tangent + arc + tangent in the normal plane, hypotenuse with the axial offset."""
    r = 0.01
    P, Q = np.array([-0.03, 0.002, -0.008]), np.array([0.025, 0.003, 0.012])
    length, t1, t2, side = cylinder_wrap_path(_cylinder(r), P, Q)
    p, q = P[:2], Q[:2]
    dp, dq = np.linalg.norm(p), np.linalg.norm(q)
    arc = np.arccos(p @ q / (dp * dq)) - np.arccos(r / dp) - np.arccos(r / dq)  # the short side (+y)
    flat = np.sqrt(dp**2 - r**2) + r * arc + np.sqrt(dq**2 - r**2)
    assert length == pytest.approx(np.hypot(flat, Q[2] - P[2]), rel=1e-12)
    assert side == -1.0  # from -x to +x over +y: clockwise about z
    for t in (t1, t2):
        assert np.linalg.norm(t[:2]) == pytest.approx(r, rel=1e-12)
    assert (p - t1[:2]) @ t1[:2] == pytest.approx(0.0, abs=1e-15)  # tangent at T1
    # the path is a straight line unrolled: the three pieces add up to the total
    pieces = np.linalg.norm(P - t1) + np.hypot(r * arc, t2[2] - t1[2]) + np.linalg.norm(Q - t2)
    assert pieces == pytest.approx(length, rel=1e-12)
    # the same problem moved and turned with its cylinder gives the same path
    moved = _cylinder(r, (0.01, -0.02, 0.005), (0.3, -0.2, 0.9))
    to_body = lambda x: moved.centre_m + moved.R @ x  # noqa: E731
    length2, t1b, _, _ = cylinder_wrap_path(moved, to_body(P), to_body(Q))
    assert length2 == pytest.approx(length, rel=1e-12) and np.allclose(t1b, to_body(t1), atol=1e-15)


def test_straight_when_the_line_misses_or_an_end_is_inside():
    c = _cylinder(0.01)
    P, Q = np.array([-0.03, 0.012, 0.0]), np.array([0.03, 0.012, 0.01])
    length, t1, t2, side = cylinder_wrap_path(c, P, Q)
    assert length == pytest.approx(np.linalg.norm(Q - P)) and np.allclose(t1, Q) and side == 0.0
    inside = np.array([0.0, 0.005, 0.0])
    assert cylinder_wrap_path(c, P, inside)[0] == pytest.approx(np.linalg.norm(inside - P))
    # parallel to the axis: the projection is a point (outside the circle), straight
    assert cylinder_wrap_path(c, P, P + [0, 0, 0.02])[0] == pytest.approx(0.02)


def test_continuous_across_lift_off_and_never_shorter():
    """Q moves in y so the segment goes from through the cylinder to clear of it: the length is
    continuous at lift-off, equals the straight line past it and is never shorter."""
    c = _cylinder(0.01)
    P = np.array([-0.03, 0.0, -0.01])
    ys = np.linspace(-0.01, 0.04, 2001)
    lengths, straights = [], []
    for y in ys:
        Q = np.array([0.03, y, 0.01])
        lengths.append(cylinder_wrap_path(c, P, Q)[0])
        straights.append(np.linalg.norm(Q - P))
    lengths, straights = np.array(lengths), np.array(straights)
    excess = lengths - straights
    assert np.all(excess >= -1e-15)
    assert excess[0] > 1e-4 and excess[-1] == 0.0  # wraps at first, straight at the end
    assert np.max(np.abs(np.diff(lengths))) < 2.0 * np.max(np.abs(np.diff(straights)))
    # lift-off where the 2D line is tangent (distance from the axis = r) and the excess -> 0 there
    lifted = np.nonzero(excess == 0.0)[0][0]
    assert excess[lifted - 1] < 1e-7


def test_length_gradient_is_the_first_segment_direction():
    """Envelope theorem (what LigamentSystem uses): dL/dP = (P - T1)/|P - T1|."""
    c = _cylinder(0.012, (0.001, 0.002, 0.0), (0.1, 0.2, 0.3))
    P, Q = c.centre_m + c.R @ [-0.03, 0.004, -0.01], c.centre_m + c.R @ [0.02, 0.006, 0.015]
    length, t1, _, _ = cylinder_wrap_path(c, P, Q)
    assert length > np.linalg.norm(Q - P) + 1e-3
    u = (P - t1) / np.linalg.norm(P - t1)
    h = 1e-6
    for axis in np.eye(3):
        lp = cylinder_wrap_path(c, P + h * axis, Q)[0]
        lm = cylinder_wrap_path(c, P - h * axis, Q)[0]
        assert (lp - lm) / (2 * h) == pytest.approx(u @ axis, abs=1e-7)


def test_capsule_frame_and_rotation_as_the_osim():
    """Capsule_r copied from lenhart2015.osim: axis = local z turned by xyz_body_rotation."""
    assert np.allclose(CAPSULE.centre_m, [-0.004, -0.003, 0.0]) and CAPSULE.radius_m == 0.018
    assert np.allclose(CAPSULE.R, _rot_xyz_body((-0.0299066, 0.02, 0.331613)))
    assert CAPSULE.body == "femur"


def test_lenhart_pcap_reference_lengths_reproduced():
    """At the reference pose our wrap of every pCAP fibre over Capsule_r has the length OpenSim-JAM's
    Lenhart model implies (slack length x (1 + reference strain)) within 0.05 mm (found: < 0.001 mm),
    while the straight lines are 2.8-3.9 mm shorter: this checks the cylinder's frame, the rotation
    convention and the side."""
    with open(ANATOMY.ligament_fibres_csv, newline="") as handle:
        rows = {r["name"]: r for r in csv.DictReader(handle)}
    for name in PCAP:
        f = FIBRES[name]
        length = CAPSULE.wrap(f.p_b_m, f.p_a_m)[0]  # free end: the tibial point (as LigamentSystem)
        lenhart = 1e-3 * float(rows[name]["slack_length_mm"]) * (1.0 + float(rows[name]["reference_strain"]))
        assert length == pytest.approx(lenhart, abs=5e-5), name
        assert length == pytest.approx(CAPSULE.wrap(f.p_a_m, f.p_b_m)[0], abs=1e-12)  # either way round
        assert length > f.reference_length_m() + 2.5e-3


def test_pcap_wrap_over_flexion_is_continuous():
    """pCAP1 over 0-90° flexion (tibia rotated about the common origin, computed in the femur frame):
    never shorter than the straight line, continuous, and lifting off the cylinder as the capsule
    slackens in flexion."""
    f = FIBRES["pCAP1"]
    flex = np.linspace(0.0, 90.0, 361)
    lengths, straights = [], []
    for q in flex:
        p_tibia_in_femur = R_from_jcs(np.radians(q), 0.0, 0.0) @ f.p_b_m
        lengths.append(CAPSULE.wrap(p_tibia_in_femur, f.p_a_m)[0])
        straights.append(np.linalg.norm(p_tibia_in_femur - f.p_a_m))
    lengths, straights = np.array(lengths), np.array(straights)
    assert np.all(lengths >= straights - 1e-15)
    assert np.max(np.abs(np.diff(lengths))) < 2.0 * np.max(np.abs(np.diff(straights))) + 1e-6
    assert lengths[-1] < lengths[0]


def test_lenhart_all_wraps_mcl_and_pcap_and_keeps_reference_strains():
    from knee_drake.model.ligament_resolve import resolve_ligaments
    from knee_drake.app.scenarios import load_scenario

    s = load_scenario("scenarios/passive_flexion_fibres.yaml", ["knee.ligaments.wrapping=lenhart_all"])
    bundles = resolve_ligaments(ANATOMY, s.knee.ligaments).bundles
    wraps = resolve_ligaments(ANATOMY, s.knee.ligaments).wraps
    assert sorted(wraps) == sorted(n for n in FIBRES if n.startswith(("MCLs", "MCLd", "MCLp", "pCAP")))
    assert all(wraps[n] is CAPSULE for n in PCAP)
    with open(ANATOMY.ligament_fibres_csv, newline="") as handle:
        rows = {r["name"]: r for r in csv.DictReader(handle)}
    by_name = {b.name: b for b in bundles}
    for name in PCAP:
        b = by_name[name]
        length = CAPSULE.wrap(b.p_b_m, b.p_a_m)[0]
        assert length / b.slack_length_m - 1.0 == pytest.approx(float(rows[name]["reference_strain"]), abs=1e-9)
        # and so L0 is Lenhart's slack length
        assert b.slack_length_m == pytest.approx(1e-3 * float(rows[name]["slack_length_mm"]), abs=5e-5)
    # lenhart_ellipsoids is unchanged: MCL only
    s.knee.ligaments.wrapping = "lenhart_ellipsoids"
    assert not any(n.startswith("pCAP") for n in resolve_ligaments(ANATOMY, s.knee.ligaments).wraps)


def test_ligament_system_applies_the_capsule_wrap():
    """A knee with pCAP1 as its only ligament, 2° hyperextended: the length output is the cylinder
    wrap's (computed in the femur frame) and the tibia is pulled from its point towards T1 (a femur
    point) with the law's tension; the femur gets the opposite force through T1."""
    from single_fibre_knee import single_fibre_knee

    knee, plant_ctx, lig_ctx, _diagram = single_fibre_knee("pCAP1", "lenhart_all",
                                                           [np.radians(2.0), np.radians(1.0), np.radians(-2.0)])
    lig = knee.ligaments
    b = lig.bundles[0]
    state = lig.eval_state(lig_ctx)
    X_WF = knee.plant.EvalBodyPoseInWorld(plant_ctx, knee.femur)
    X_WT = knee.plant.EvalBodyPoseInWorld(plant_ctx, knee.tibia)
    length, t1, _, _ = CAPSULE.wrap(X_WF.inverse() @ (X_WT @ b.p_b_m), b.p_a_m)
    assert length > np.linalg.norm(X_WF @ b.p_a_m - X_WT @ b.p_b_m) + 1e-3  # wraps here
    tension = float(state.force[0])
    assert state.length[0] == pytest.approx(length, abs=1e-12)
    assert tension == pytest.approx(float(b.force(length)), rel=1e-9) and tension > 1.0
    P_W, T1_W = X_WT @ b.p_b_m, X_WF @ t1
    u = (T1_W - P_W) / np.linalg.norm(T1_W - P_W)
    forces = {int(f.body_index): f for f in lig.get_spatial_forces_output_port().Eval(lig_ctx)}
    for body, X, force, point in ((knee.tibia, X_WT, tension * u, P_W), (knee.femur, X_WF, -tension * u, T1_W)):
        f = forces[int(body.index())]
        assert np.allclose(f.F_Bq_W.translational(), force, atol=1e-9)
        assert np.allclose(f.F_Bq_W.rotational(), np.cross(point - X.translation(), force), atol=1e-9)
