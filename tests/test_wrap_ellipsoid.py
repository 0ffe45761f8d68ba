"""Tests of the ellipsoid wrap (knee_drake.model.wrap_ellipsoid) and of wrapped elements in LigamentSystem."""

import csv

import numpy as np
import pytest
from scipy.optimize import minimize

from knee_drake.data.anatomy import load_anatomy
from knee_drake.model.kinematics import R_from_jcs
from knee_drake.model.wrap_ellipsoid import (LENHART_WRAP_ELLIPSOIDS, Ellipsoid, distance_inside,
                                       segment_penetration, wrap_path)
from knee_drake.model.ligament_set import ligament_set

MED_LIG = LENHART_WRAP_ELLIPSOIDS["Med_Lig_r"]
ANATOMY = load_anatomy("lenhart2015")
FIBRES = {f.name: f for f in ligament_set(ANATOMY, "lenhart_fibres")[0]}


def _sphere(r=0.01):
    return Ellipsoid("s", "tibia", np.zeros(3), np.eye(3), np.array([r, r, r]))


def test_sphere_wrap_is_exact():
    r = 0.01
    P, Q = np.array([-0.02, 0.002, 0.0]), np.array([0.015, 0.003, 0.004])
    length, t1, t2, _ = wrap_path(_sphere(r), P, Q)
    dP, dQ = np.linalg.norm(P), np.linalg.norm(Q)
    angle = np.arccos(P @ Q / (dP * dQ)) - np.arccos(r / dP) - np.arccos(r / dQ)
    exact = np.sqrt(dP**2 - r**2) + np.sqrt(dQ**2 - r**2) + r * angle
    assert length == pytest.approx(exact, rel=1e-6)
    assert np.linalg.norm(t1) == pytest.approx(r, rel=1e-9) and np.linalg.norm(t2) == pytest.approx(r, rel=1e-9)
    assert (P - t1) @ t1 == pytest.approx(0.0, abs=1e-12)  # tangent at T1


def test_straight_when_the_line_misses():
    P, Q = np.array([-0.02, 0.02, 0.0]), np.array([0.02, 0.02, 0.0])
    length, t1, t2, _ = wrap_path(_sphere(), P, Q)
    assert length == pytest.approx(0.04) and np.allclose(t1, Q)
    assert segment_penetration(_sphere(), P, Q) == (0.0, 0.0)


def test_distance_inside():
    e = Ellipsoid("e", "tibia", np.array([0.001, 0.0, 0.0]), np.eye(3), np.array([0.03, 0.018, 0.012]))
    assert distance_inside(e, e.centre_m) == pytest.approx(0.012, abs=1e-7)  # bisection near t = -a_min²
    assert distance_inside(e, e.centre_m + [0, 0, 0.005]) == pytest.approx(0.007, rel=1e-6)
    assert distance_inside(e, e.centre_m + [0.025, 0, 0]) <= 0.005 + 1e-12  # nearest may not be on x
    assert distance_inside(e, e.centre_m + [0, 0.02, 0]) == 0.0  # outside
    depth, inside = segment_penetration(e, e.centre_m - [0.05, 0, 0], e.centre_m + [0.05, 0, 0])
    assert depth == pytest.approx(0.012, rel=1e-3) and inside == pytest.approx(0.06, abs=1e-3)


def test_lenhart_reference_lengths_reproduced():
    """At the reference pose our wrap of every MCLs fibre over Med_Lig_r has the length OpenSim-JAM's
    Lenhart model implies (slack length x (1 + reference strain)), and MCLd passes outside."""
    with open(ANATOMY.ligament_fibres_csv, newline="") as handle:
        rows = {r["name"]: r for r in csv.DictReader(handle)}
    for name in [f"MCLs{i}" for i in range(1, 7)] + [f"MCLd{i}" for i in range(1, 6)]:
        f = FIBRES[name]
        length = wrap_path(MED_LIG, f.p_a_m, f.p_b_m)[0]
        lenhart = 1e-3 * float(rows[name]["slack_length_mm"]) * (1.0 + float(rows[name]["reference_strain"]))
        assert length == pytest.approx(lenhart, abs=5e-5), name
        assert length >= f.reference_length_m() - 1e-12
        if name.startswith("MCLs"):
            assert length > f.reference_length_m() + 2e-4  # wraps: 0.2-0.9 mm longer
        else:
            assert length == pytest.approx(f.reference_length_m(), abs=1e-12)


def _femur_point_in_tibia(p_femur_m, flexion_deg, internal_deg=0.0):
    R = R_from_jcs(np.radians(flexion_deg), 0.0, np.radians(internal_deg))
    return R.T @ p_femur_m  # tibia frame, tibia rotated about the common origin


def test_wrapped_length_at_least_straight_and_continuous_over_flexion():
    f = FIBRES["MCLs1"]
    flex = np.linspace(0.0, 90.0, 361)
    lengths, straights, hint = [], [], None
    for q in flex:
        p = _femur_point_in_tibia(f.p_a_m, q)
        length, _, _, hint = wrap_path(MED_LIG, p, f.p_b_m, hint)
        lengths.append(length)
        straights.append(np.linalg.norm(p - f.p_b_m))
    lengths, straights = np.array(lengths), np.array(straights)
    assert np.all(lengths >= straights - 1e-12)
    assert np.max(lengths - straights) > 5e-4  # really wraps somewhere
    # continuity: the step-to-step change is bounded by the straight line's own (per 0.25°)
    assert np.max(np.abs(np.diff(lengths))) < 2.0 * np.max(np.abs(np.diff(straights))) + 1e-5
    # a warm-started search gives the same lengths as a cold one
    cold = [wrap_path(MED_LIG, _femur_point_in_tibia(f.p_a_m, q), f.p_b_m)[0] for q in flex[::40]]
    assert np.allclose(cold, lengths[::40], atol=1e-7)


def test_length_gradient_is_the_first_segment_direction():
    """Envelope theorem (what LigamentSystem uses): moving the free end P by dp changes the wrapped
    length by u·dp, u = (P - T1)/|P - T1|."""
    f = FIBRES["MCLs3"]
    p = _femur_point_in_tibia(f.p_a_m, 40.0, 5.0)
    length, t1, _, _ = wrap_path(MED_LIG, p, f.p_b_m)
    u = (p - t1) / np.linalg.norm(p - t1)
    h = 1e-5
    for axis in np.eye(3):
        lp = wrap_path(MED_LIG, p + h * axis, f.p_b_m)[0]
        lm = wrap_path(MED_LIG, p - h * axis, f.p_b_m)[0]
        assert (lp - lm) / (2 * h) == pytest.approx(u @ axis, abs=2e-3)


def test_planar_wrap_close_to_free_shortest_path():
    """The planar search is an upper bound of the geodesic wrap; against a free polyline minimised
    outside the ellipsoid (SLSQP, 30 interior points, every chord checked at 6 points) it is not
    shorter, and longer by less than 0.2 %."""
    f = FIBRES["MCLs2"]
    a = MED_LIG.semi_axes_m
    for flexion in (0.0, 60.0):
        p_from = _femur_point_in_tibia(f.p_a_m, flexion)
        planar = wrap_path(MED_LIG, p_from, f.p_b_m)[0]
        P, Q = MED_LIG.to_local(p_from), MED_LIG.to_local(f.p_b_m)
        n = 30
        x0 = P + np.linspace(0, 1, n + 2)[1:-1, None] * (Q - P)
        lv = np.linalg.norm(x0 / a, axis=1)
        x0 = np.where(lv[:, None] < 1.05, x0 / lv[:, None] * 1.05, x0)  # push outside
        sub = np.linspace(0.0, 1.0, 6)

        def polyline(x):
            return np.vstack([P, x.reshape(n, 3), Q])

        def length(x):
            return np.sum(np.linalg.norm(np.diff(polyline(x), axis=0), axis=1))

        def outside(x):
            pts = polyline(x)
            dense = pts[:-1, None, :] + sub[None, :, None] * np.diff(pts, axis=0)[:, None, :]
            return np.sum((dense.reshape(-1, 3) / a) ** 2, axis=1) - 1.0

        res = minimize(length, x0.ravel(), constraints=[{"type": "ineq", "fun": outside}], method="SLSQP",
                       options={"maxiter": 1000, "ftol": 1e-14})
        assert res.success and np.min(outside(res.x)) > -1e-6
        # the polyline may cut between its check points by at most ~chord^2/(8 R) per chord
        assert planar >= res.fun - 5e-5, flexion
        assert planar <= res.fun * 1.002, flexion


def test_ligament_system_applies_the_wrapped_tension():
    """A wrapped fibre in a knee: the length output is the wrap's, and the force on the femur lies
    along P -> T1 with the law's magnitude."""
    from pydrake.systems.framework import DiagramBuilder

    from knee_drake.build.knee import add_knee
    from knee_drake.app.scenarios import load_scenario

    s = load_scenario("scenarios/passive_flexion_fibres.yaml",
                      ["knee.ligaments.wrapping=lenhart_ellipsoids", "knee.ligaments.edits=[]"])
    builder = DiagramBuilder()
    knee = add_knee(builder, s.knee, s.plant_config)
    diagram = builder.Build()
    ctx = diagram.CreateDefaultContext()
    plant_ctx = knee.plant.GetMyContextFromRoot(ctx)
    # 50° flexion with 5° internal rotation: [internal, adduction, flexion] (knee_drake.model.kinematics)
    knee.joint.set_angles(plant_ctx, [np.radians(5.0), 0.0, np.radians(50.0)])
    lig = knee.ligaments
    lig_ctx = lig.GetMyContextFromRoot(ctx)
    state = lig.eval_state(lig_ctx)
    X_WF = knee.plant.EvalBodyPoseInWorld(plant_ctx, knee.femur)
    X_WT = knee.plant.EvalBodyPoseInWorld(plant_ctx, knee.tibia)
    for name in ("MCLs1", "MCLs4", "MCLd2"):
        i = lig.index(name)
        b = lig.bundles[i]
        p_from = X_WT.inverse() @ (X_WF @ b.p_a_m)
        length, t1, _, _ = wrap_path(MED_LIG, p_from, b.p_b_m)
        assert state.length[i] == pytest.approx(length, abs=1e-9), name
        assert state.force[i] == pytest.approx(float(b.force(length)), rel=1e-9)


def test_wrapped_force_acts_along_the_first_segment():
    """A knee with MCLs1 as its only ligament: the femur is pulled from P towards T1 and the tibia
    the opposite way through T1 (the frictionless wrap's resultant), with the law's tension."""
    from single_fibre_knee import single_fibre_knee

    knee, plant_ctx, lig_ctx, _diagram = single_fibre_knee("MCLs1", "lenhart_ellipsoids", [np.radians(-3.0), 0.0, np.radians(20.0)])
    lig = knee.ligaments
    b = lig.bundles[0]
    tension = float(lig.eval_state(lig_ctx).force[0])
    X_WF = knee.plant.EvalBodyPoseInWorld(plant_ctx, knee.femur)
    X_WT = knee.plant.EvalBodyPoseInWorld(plant_ctx, knee.tibia)
    length, t1, _, _ = wrap_path(MED_LIG, X_WT.inverse() @ (X_WF @ b.p_a_m), b.p_b_m)
    assert length > np.linalg.norm(X_WF @ b.p_a_m - X_WT @ b.p_b_m) + 1e-4  # wraps here
    assert tension == pytest.approx(float(b.force(length)), rel=1e-9) and tension > 1.0
    P_W, T1_W = X_WF @ b.p_a_m, X_WT @ t1
    u = (T1_W - P_W) / np.linalg.norm(T1_W - P_W)
    forces = {int(f.body_index): f for f in lig.get_spatial_forces_output_port().Eval(lig_ctx)}
    for body, force, point in ((knee.femur, tension * u, P_W), (knee.tibia, -tension * u, T1_W)):
        f = forces[int(body.index())]
        X = X_WF if body is knee.femur else X_WT
        assert np.allclose(f.F_Bq_W.translational(), force, atol=1e-9)
        assert np.allclose(f.F_Bq_W.rotational(), np.cross(point - X.translation(), force), atol=1e-9)


def test_wrapped_fibre_keeps_its_reference_strain_and_only_mcl_fibres_wrap():
    from knee_drake.model.ligament_resolve import resolve_ligaments
    from knee_drake.app.scenarios import load_scenario

    s = load_scenario("scenarios/passive_flexion_fibres.yaml", ["knee.ligaments.wrapping=lenhart_ellipsoids"])
    bundles = resolve_ligaments(ANATOMY, s.knee.ligaments).bundles
    wraps = resolve_ligaments(ANATOMY, s.knee.ligaments).wraps
    assert sorted(wraps) == sorted(n for n in FIBRES if n.startswith(("MCLs", "MCLd", "MCLp")))
    with open(ANATOMY.ligament_fibres_csv, newline="") as handle:
        rows = {r["name"]: r for r in csv.DictReader(handle)}
    for b in bundles:
        length = wrap_path(wraps[b.name], b.p_a_m, b.p_b_m)[0] if b.name in wraps else b.reference_length_m()
        assert length / b.slack_length_m - 1.0 == pytest.approx(float(rows[b.name]["reference_strain"]), abs=1e-9)
        assert b.linear_stiffness_N_per_strain == pytest.approx(FIBRES[b.name].linear_stiffness_N_per_strain)
