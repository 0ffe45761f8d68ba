"""The reference motion's floor corrections (knee_drake.gait.ground, used by knee_drake.gait.reference:
toes flat in stance, loaded feet at their contact deflection, mid-swing toe clearance) on the gait_acl settings: the
measured causes they remove are checked on the posed model, without simulating."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
from knee_drake.build.fullbody import add_full_body
from knee_drake.errors import KneeDrakeError
from knee_drake.gait import ground, recording, reference

RULES = ["gait.toes=flat_in_stance", "gait.double_support=loaded_feet_on_ground", "gait.stance_deflection=true",
         "gait.swing_clearance=recorded", "gait.double_support_smooth_s=0.02"]


def _posed(overrides):
    sc = load_and_validate(SCENARIOS_DIR / "gait_forward.yaml",
                           ["gait.continuation=periodic", "gait.duration_s=1.85"] + overrides)
    fb = add_full_body(DiagramBuilder(), reference.plant_config_for(sc))
    t, Q, _ = reference.reference_motion(fb, sc.gait)
    ctx = fb.plant.CreateDefaultContext()
    z = []
    for q in Q:
        fb.set_coordinates(ctx, dict(zip(fb.coordinates, q)))
        b = fb.sphere_bottoms_world(ctx)
        z.append([min(p[2] for n, p in b.items() if f"_{s}_" in n) for s in ("r", "l")])
    return sc, t, Q, np.array(z), fb


def test_static_sinking():
    k = 1e5
    # one sphere: F/k; two level spheres: F/2k; a second sphere 5 mm up joins only past 5 mm
    assert ground.static_sinking_m([0.0], 800.0, k) == pytest.approx(8e-3)
    assert ground.static_sinking_m([0.0, 0.0], 800.0, k) == pytest.approx(4e-3)
    assert ground.static_sinking_m([0.0, 0.005], 400.0, k) == pytest.approx(4e-3)
    assert ground.static_sinking_m([0.0, 0.005], 800.0, k) == pytest.approx((8e-3 + 5e-3) / 2)
    assert ground.static_sinking_m([0.0, 0.01], 0.0, k) == 0.0
    assert ground.foot_contact_stiffness_N_per_m(None) == pytest.approx(1e5)  # 2e5 and 2e5 in series


def test_static_sinking_fast_path_is_numpy_bit_for_bit():
    """The floor rules' Python-float path (up to 7 spheres from the lowest) equals the numpy loop exactly."""
    def numpy_loop(heights, force, k):
        h = np.sort(np.asarray(heights, float))
        for n in range(1, len(h) + 1):
            d = (force / k + h[:n].sum()) / n
            if n == len(h) or d <= h[n]:
                return float(d)

    rng = np.random.default_rng(7)
    for _ in range(3000):
        z = rng.normal(size=int(rng.integers(1, 9))) * 10.0 ** rng.uniform(-4, -1)
        f = float(rng.uniform(1.0, 2000.0))
        assert ground.static_sinking_m(z - z.min(), f, 1e5) == numpy_loop(z - z.min(), f, 1e5)


def test_foot_kinematics_is_the_full_body_helpers_bit_for_bit():
    """FootKinematics (the floor rules' inner loops) gives the same bits as FullBody.set_coordinates +
    sphere_bottoms_world and calcn_pitch_deg, on random poses of the detailed-knee body."""
    from knee_drake.gait.detailed_knee import DetailedKnee

    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", [])
    fb = DetailedKnee(sc, 1.0).add_body(DiagramBuilder(), None)
    kin = ground.FootKinematics(fb)
    c1, c2 = fb.plant.CreateDefaultContext(), fb.plant.CreateDefaultContext()
    rng = np.random.default_rng(3)
    assert kin.keys == list(fb.sphere_bottoms_world(c1))
    for _ in range(50):
        q = rng.uniform(-0.6, 0.6, len(fb.coordinates))
        fb.set_coordinates(c1, dict(zip(fb.coordinates, q)))
        kin.set(c2, q)
        assert np.array_equal(fb.plant.GetPositions(c1), fb.plant.GetPositions(c2))
        ref = fb.sphere_bottoms_world(c1)
        assert all(np.array_equal(ref[n], b) for n, b in zip(kin.keys, kin.bottoms(c2)))
        assert all(kin.pitch_deg(c2, s) == ground.calcn_pitch_deg(fb, c1, s) for s in ("r", "l"))


def test_double_support_and_toe_clearance():
    """Plain reference: at the recorded right heel strike (+15 ms) the right foot hangs > 15 mm
    above the floor while the left carries the body, and the swinging left toe clears the floor by
    < 7 mm at mid-swing. With the rules: the right foot within 3 mm of the floor, the toes bent,
    the swinging toe >= 10 mm up."""
    _, t, _, z0, _ = _posed([])
    _, t1, Q1, z1, fb = _posed(RULES)
    k = int(np.argmin(np.abs(t - 0.633)))
    mid = (t > 0.95) & (t < 1.10)  # left mid-swing (recorded left swing 0.788-1.247 s)
    assert z0[k, 0] > 0.015 and z0[k, 1] < 0.0, z0[k]
    assert np.min(z0[mid, 1]) < 0.007
    assert z1[k, 0] < 0.003 and z1[k, 1] < 0.0, z1[k]
    assert np.min(z1[mid, 1]) > 0.010, np.min(z1[mid, 1])
    mtp_l = np.degrees(Q1[:, fb.coordinates.index("mtp_angle_l")])
    assert 40.0 < mtp_l.max() < 70.0  # the toes bend in terminal stance (the IK has 0°)
    rep = reference.reference_motion.last_double_support
    assert rep["max_pelvis_height_change_mm"] < 15.0
    assert max(rep["max_joint_change_deg"].values()) < 3.0


def test_stance_deflection_matches_the_recorded_load():
    """With the deflection rule the posed reference's static foot force (each touching sphere a
    spring of k: the sum of k x depth) is the recorded load scaled to this model's mass: over left
    single stance (0.45-0.60 s) its mean is within 15 % of the record's (measured: +9 %, the COM
    rule trades a little floor depth). The placement penetration added on top of the deflection
    (2 mm, 200 N per touching sphere) gave 1247 N at 0.60 s for 860 N (+45 %)."""
    sc, t, Q, _, fb = _posed(RULES + ["gait.com_height=recorded_grf", "gait.foot_pitch=recorded"])
    ctx = fb.plant.CreateDefaultContext()
    k = ground.foot_contact_stiffness_N_per_m(fb)
    load = recording.foot_load_weights(sc.gait, t)[:, 1] * fb.mass_kg(ctx) / 72.6
    m = (t > 0.45) & (t < 0.60)
    assert m.sum() >= 5
    f_left = []
    for i in np.flatnonzero(m):
        fb.set_coordinates(ctx, dict(zip(fb.coordinates, Q[i])))
        b = fb.sphere_bottoms_world(ctx)
        f_left.append(sum(k * max(0.0, -p[2]) for n, p in b.items() if "_l_" in n))
    assert np.mean(f_left) == pytest.approx(np.mean(load[m]), rel=0.15), (f_left, load[m])


def test_recorded_toe_clearance():
    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", [])
    c = recording.recorded_toe_clearance_mm(sc.gait)
    assert 10.0 < c["min_mm"] < 25.0  # subject01: 16-17 mm (toe-tip markers)


def test_rules_need_loaded_feet_on_ground():
    with pytest.raises(KneeDrakeError, match="gait.swing_clearance"):
        load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", ["gait.swing_clearance=recorded"])
    with pytest.raises(KneeDrakeError, match="gait.toes"):
        load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", ["gait.toes=curled"])


def _com_z(fb, Q):
    ctx = fb.plant.CreateDefaultContext()
    z = []
    for q in Q:
        fb.set_coordinates(ctx, dict(zip(fb.coordinates, q)))
        z.append(fb.plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model])[2])
    return np.array(z)


def _measured_com_accel_g(t):
    from knee_drake.build.fullbody import WALK_DIR
    from knee_drake.data.gait_data import read_mot

    grf = read_mot(WALK_DIR / "subject01_walk1_grf.mot")
    total = grf["ground_force_vy"] + grf["1_ground_force_vy"]
    return np.interp(t, grf.time, total) / (72.6 * 9.81) - 1.0


def test_com_height_follows_the_measured_grf():
    """gait.com_height: recorded_grf. Plain floor rules: at the recorded left toe-off (0.76-0.79 s)
    the reference's centre of mass accelerates upwards at ~0.6 g where the measured total GRF
    says ~0.1 g (the one-frame first-peak spike of the simulated GRF). With the rule the
    reference's acceleration follows the measured one there within 0.15 g."""
    _, t0, Q0, _, fb = _posed(RULES)
    _, t1, Q1, _, _ = _posed(RULES + ["gait.com_height=recorded_grf"])
    win = (t0 > 0.755) & (t0 < 0.79)
    assert len(t1) == len(t0)
    a0 = np.gradient(np.gradient(_com_z(fb, Q0), t0), t0) / 9.81
    a1 = np.gradient(np.gradient(_com_z(fb, Q1), t1), t1) / 9.81
    am = _measured_com_accel_g(t0)
    assert np.max(a0[win] - am[win]) > 0.3, (a0[win], am[win])
    assert np.max(np.abs(a1[win] - am[win])) < 0.15, (a1[win], am[win])
    rep = reference.reference_motion.last_double_support["com_height"]
    assert rep["rms_error_before_smoothing_mm"] < 3.0


def test_recorded_com_height_is_the_double_integral():
    """The target's second derivative is the measured total GRF / m - g minus its cycle mean; its
    mean and trend are the geometric reference's (the fitted integration constants)."""
    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", [])
    t = np.arange(0.4, 1.55, 1.0 / 60.0)
    zg = 1.0 + 0.002 * (t - 0.4)
    z = recording.recorded_com_height_m(sc.gait, t, zg)
    a = np.gradient(np.gradient(z, t), t)[3:-3] / 9.81
    am = _measured_com_accel_g(t)[3:-3]
    assert np.max(np.abs(a - (am - np.mean(am)))) < 0.06  # the cycle mean differs a little from this window's
    A = np.column_stack([np.ones_like(t), t])
    c = np.linalg.lstsq(A, z - zg, rcond=None)[0]
    assert np.max(np.abs(A @ c)) < 5e-3


def test_foot_pitch_follows_the_subject():
    """gait.foot_pitch: recorded. The plain floor rules keep the right foot's pitch within ~0.6° of
    subject01's (heel -> toe-tip markers) up to 0.8 s; the centre-of-mass rule alone changes the
    sagittal leg angles and pitches the foot 1.7-2° beyond the subject's flat (the forefoot then
    slaps the floor, 881 N in one 10 ms sample, measured; 1.3° since the loaded feet sit at their
    recorded-load deflection without the extra placement penetration). With the pitch rule the
    loaded foot's pitch is back within 1.3° (0.65-0.85 s), less than 60 % of the deviation
    without it."""
    from knee_drake.gait.ground import calcn_pitch_deg
    from knee_drake.gait.recording import recorded_foot_pitch_deg

    sc, t, Q0, _, fb = _posed(RULES + ["gait.com_height=recorded_grf"])
    _, _, Q1, _, _ = _posed(RULES + ["gait.com_height=recorded_grf", "gait.foot_pitch=recorded"])
    ctx = fb.plant.CreateDefaultContext()
    fb.set_coordinates(ctx, {n: 0.0 for n in fb.coordinates})
    flat = calcn_pitch_deg(fb, ctx, "r")
    target = recorded_foot_pitch_deg(sc.gait, t)[:, 0]

    def pitch(Q):
        out = []
        for q in Q:
            fb.set_coordinates(ctx, dict(zip(fb.coordinates, q)))
            out.append(calcn_pitch_deg(fb, ctx, "r") - flat)
        return np.array(out)

    win = (t > 0.65) & (t < 0.85)
    d0 = np.max(np.abs(pitch(Q0)[win] - target[win]))
    d1 = np.max(np.abs(pitch(Q1)[win] - target[win]))
    assert d0 > 1.2, d0
    assert d1 < 1.3 and d1 < 0.6 * d0, (d0, d1)
    # the subject's foot approaches flat gradually: still > 1.5° up at 0.767 s, < 0.6° by 0.85 s
    assert np.interp(0.767, t, target) > 1.5 and np.interp(0.85, t, target) < 0.6


def test_subtalar_levels_the_loaded_forefoot():
    """gait.subtalar: level_in_stance. The IK's locked subtalar angles (5.17° right) leave the
    loaded right foot's medial forefoot sphere 3.4-5 mm above the lateral one in mid-stance (it
    never carries load); with the rule the two are level within 1 mm there, and the swing
    keeps the recorded angle."""
    def forefoot_tilt_mm(overrides):
        sc, t, Q, _, fb = _posed(overrides)
        ctx = fb.plant.CreateDefaultContext()
        out = []
        for q in Q:
            fb.set_coordinates(ctx, dict(zip(fb.coordinates, q)))
            b = fb.sphere_bottoms_world(ctx)
            out.append(1e3 * (b["calcn_r_forefoot_medial"][2] - b["calcn_r_forefoot_lateral"][2]))
        return t, Q, np.array(out), fb

    t, Q0, d0, fb = forefoot_tilt_mm(RULES)
    _, Q1, d1, _ = forefoot_tilt_mm(RULES + ["gait.subtalar=level_in_stance"])
    mid = (t > 0.85) & (t < 1.1)  # right single support (recorded 0.788-1.247 s)
    assert np.min(d0[mid]) > 3.0, d0[mid]
    assert np.max(np.abs(d1[mid])) < 1.0, d1[mid]  # the later sagittal floor rules tilt it a little
    i = fb.coordinates.index("subtalar_angle_r")
    swing = (t > 1.5) & (t < 1.8)  # right swing (recorded 1.41-1.853 s)
    np.testing.assert_allclose(Q1[swing, i], Q0[swing, i], atol=1e-9)


def test_com_forward_follows_the_measured_ap_force():
    """gait.com_forward: recorded_grf. The stance-foot odometry reference's centre of mass
    accelerates forward at ~+0.46 g at 0.667 s where the measured total AP force is +0.17 BW;
    with the rule its forward acceleration follows the measured one within 0.25 g over 0.6-1.0 s
    (0.21 g at the right heel strike, 0.617 s; elsewhere < 0.18 g),
    the COM is on the target within 1 mm before smoothing and the loaded feet stay put."""
    from knee_drake.build.fullbody import WALK_DIR
    from knee_drake.data.gait_data import read_mot

    base = RULES + ["gait.com_height=recorded_grf", "gait.foot_pitch=recorded"]
    _, t, Q0, _, fb = _posed(base)
    _, _, Q1, _, _ = _posed(base + ["gait.com_forward=recorded_grf"])
    rep = reference.reference_motion.last_com_forward
    assert rep["max_com_error_before_smoothing_mm"] < 1.0, rep
    grf = read_mot(WALK_DIR / "subject01_walk1_grf.mot")
    am = np.interp(t, grf.time, grf["ground_force_vx"] + grf["1_ground_force_vx"]) / (72.6 * 9.81)
    ctx = fb.plant.CreateDefaultContext()

    def com_x(Q):
        out = []
        for q in Q:
            fb.set_coordinates(ctx, dict(zip(fb.coordinates, q)))
            out.append(fb.plant.CalcCenterOfMassPositionInWorld(ctx, [fb.model])[0])
        return np.array(out)

    win = (t > 0.6) & (t < 1.0)
    a0 = np.gradient(np.gradient(com_x(Q0), t), t) / 9.81
    a1 = np.gradient(np.gradient(com_x(Q1), t), t) / 9.81
    assert np.max(np.abs(a0[win] - am[win])) > 0.25
    assert np.max(np.abs(a1[win] - am[win])) < 0.25, np.max(np.abs(a1[win] - am[win]))
    with pytest.raises(KneeDrakeError, match="gait.com_forward"):
        load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", ["gait.pelvis_reference=belt",
                                                                "gait.com_forward=recorded_grf"])


def test_new_rules_need_loaded_feet_on_ground():
    with pytest.raises(KneeDrakeError, match="gait.com_height"):
        load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", ["gait.com_height=recorded_grf"])
    with pytest.raises(KneeDrakeError, match="gait.foot_pitch"):
        load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", ["gait.foot_pitch=recorded"])
    with pytest.raises(KneeDrakeError, match="gait.com_height"):
        load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["gait.com_height=measured"])
    with pytest.raises(KneeDrakeError, match="gait.subtalar"):
        load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", ["gait.subtalar=free"])


def test_forefoot_on_floor_gives_the_stance_foot_a_support_polygon():
    """gait.stance_support: forefoot_on_floor. With the lowest-sphere rule the loaded right foot in
    mid/late single stance stands on its toe sphere with the medial metatarsal-head sphere up
    (docs/gait.md, "Cycle time"); with the rule both metatarsal heads and the toe are on the floor
    (within 1 mm of the foot's lowest sphere) once subject01's forefoot is down, and the swing
    keeps the recorded subtalar angle (within 0.05°)."""
    rules = RULES + ["gait.foot_pitch=recorded"]

    def forefoot_spread_mm(overrides):
        sc, t, Q, z, fb = _posed(overrides)
        ctx = fb.plant.CreateDefaultContext()
        out = []
        for k, q in enumerate(Q):
            fb.set_coordinates(ctx, dict(zip(fb.coordinates, q)))
            b = fb.sphere_bottoms_world(ctx)
            out.append(1e3 * (max(b[n][2] for n in ("calcn_r_forefoot_medial", "calcn_r_forefoot_lateral",
                                                    "toes_r_toe")) - z[k, 0]))
        return t, Q, np.array(out), fb

    t, Q0, d0, fb = forefoot_spread_mm(rules)
    _, Q1, d1, _ = forefoot_spread_mm(rules + ["gait.stance_support=forefoot_on_floor"])
    mid = (t > 1.0) & (t < 1.2)  # right single support, forefoot down (recorded 0.788-1.247 s)
    assert np.min(d0[mid]) > 3.0, d0[mid]
    assert np.max(d1[mid]) < 1.0, d1[mid]
    i = fb.coordinates.index("subtalar_angle_r")
    swing = (t > 1.55) & (t < 1.75)  # right swing (recorded 1.41-1.853 s), after the smoothing tail
    # (in swing the angle still costs 1 mm/deg and moves < 0.01° for the centre-of-mass term)
    np.testing.assert_allclose(Q1[swing, i], Q0[swing, i], atol=np.radians(0.05))
    with pytest.raises(KneeDrakeError, match="gait.stance_support"):
        load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", RULES + ["gait.stance_support=forefoot_on_floor"])


def test_heel_off_from_the_measured_centre_of_pressure():
    """gait.heel_off: cop (docs/gait.md, "Cycle time"). Geometry and signs: this model's
    metatarsal-head spheres lie at 0.6-0.75 of subject01's heel -> toe-tip marker line placed on our
    calcn (the heel sphere near its start); subject01's CoP moves forward through the right stance
    (heel strike 0.618 s, toe-off 1.41 s) and reaches the metatarsal heads at the heel-off, after
    mid-stance and before the terminal double support (1.247 s). On the posed reference the
    marker-pitch rule lifts the right heel sphere > 2 mm above the foot's lowest sphere before that
    heel-off; with the rule it stays within 1 mm of it up to the heel-off."""
    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", [])
    fb = add_full_body(DiagramBuilder(), reference.plant_config_for(sc))
    frac = ground.metatarsal_head_fraction(fb)
    s = fb.data["scaling"]["length_scale"] / recording.SUBJECT01_CALCN_SCALE
    for side, body in (("right", "calcn_r"), ("left", "calcn_l")):
        assert 0.6 < frac[side] < 0.75, frac
        heel_x = fb.data["contact_spheres"][body]["heel"][0]
        h = s * recording.SUBJECT01_FOOT_MARKERS_CALCN_M[side]["heel"][0]
        tip = s * recording.SUBJECT01_FOOT_MARKERS_CALCN_M[side]["toe_tip"][0]
        assert 0.0 < (heel_x - h) / (tip - h) < 0.2
    cfg = sc.gait
    ho = next(h for hs, h in recording.recorded_heel_off_s(cfg, frac)["right"] if abs(hs - 0.6183) < 2e-3)
    assert 0.9 < ho < 1.1, ho
    cop = recording._cop_fraction(cfg, np.array([0.70, 0.85, ho - 0.02, ho, 1.30]))[:, 0]
    assert np.all(np.diff(cop) > 0.0), cop  # heel -> forefoot
    assert cop[2] < frac["right"] <= cop[3], cop
    pitch_rules = RULES + ["gait.com_height=recorded_grf", "gait.foot_pitch=recorded", "gait.com_forward=recorded_grf"]

    def heel_above_lowest_mm(overrides):
        _, t, Q, z, fb_ = _posed(overrides)
        ctx = fb_.plant.CreateDefaultContext()
        out = []
        for k, q in enumerate(Q):
            fb_.set_coordinates(ctx, dict(zip(fb_.coordinates, q)))
            out.append(1e3 * (fb_.sphere_bottoms_world(ctx)["calcn_r_heel"][2] - z[k, 0]))
        return t, np.array(out)

    t, d0 = heel_above_lowest_mm(pitch_rules)
    _, d1 = heel_above_lowest_mm(pitch_rules + ["gait.heel_off=cop"])
    before = (t > 0.80) & (t < ho - 0.01)
    assert np.max(d0[before]) > 2.0, d0[before]
    assert np.max(d1[before]) < 1.0, d1[before]
    with pytest.raises(KneeDrakeError, match="gait.heel_off"):
        load_and_validate(SCENARIOS_DIR / "gait_forward.yaml", RULES + ["gait.heel_off=cop"])
