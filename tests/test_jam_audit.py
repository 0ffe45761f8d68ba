"""The force audit at OpenSim-JAM's states (knee_drake.experiments.jam_audit, docs/jam_audit.md):
single elements whose generalized force is known analytically, and (with the mirror of
clnsmith/opensim-jam fb77705; CI has none) our forces at JAM's own states against JAM's."""

from __future__ import annotations

import numpy as np
import pytest

from knee_drake.app.scenarios import load_and_validate
from knee_drake.errors import KneeDrakeError
from knee_drake.experiments import jam_audit as ja
from knee_drake.laws.ligament import elastic_tension
from knee_drake.model.knee_r_coordinates import joint_pose
from knee_drake.paths import SCENARIOS_DIR
from jam_mirror import needs_mirror  # noqa: E402

K = {c: i for i, c in enumerate(ja.COORDINATES)}
#: A pose near JAM's 30° state (rad, m): every coordinate non-zero so no term vanishes by symmetry.
POSE = {"knee_flex_r": np.radians(30.0), "knee_add_r": np.radians(1.8), "knee_rot_r": np.radians(0.9),
        "knee_tx_r": 2.7e-3, "knee_ty_r": 0.4e-3, "knee_tz_r": -1.9e-3, "pf_flex_r": np.radians(24.0),
        "pf_rot_r": np.radians(1.0), "pf_tilt_r": np.radians(-2.0), "pf_tx_r": 0.045, "pf_ty_r": -0.005, "pf_tz_r": 0.005}

#: JAM's 0° state of its passive flexion, rounded (its passive_flexion_states.sto at 0.5 s).
Q0 = {"knee_flex_r": 0.0, "knee_add_r": np.radians(-0.16), "knee_rot_r": np.radians(-0.23), "knee_tx_r": 2.09e-3,
      "knee_ty_r": 0.41e-3, "knee_tz_r": -0.33e-3, "pf_flex_r": np.radians(9.37), "pf_tx_r": 0.053, "pf_ty_r": 0.005,
      "pf_tz_r": 0.004}


@pytest.fixture(scope="module")
def model():
    sc = load_and_validate(SCENARIOS_DIR / "passive_flexion_jam_release.yaml", [])
    cfg = sc.passive_flexion
    return ja.build_audit_model(sc.knee, sc.plant_config, None, cfg.muscle_activation, cfg.muscle_curves,
                                cfg.muscle_passive_strain)


@pytest.fixture(scope="module")
def result(model):
    return ja.audit_at(model, POSE, load=(np.array([100.0, 0.0, 0.0]), np.array([0.0, -0.1, 0.0])))


def _rotation_axes(q):
    """World (femur-frame) axes of knee_r's three rotations at ``q``: -z_F, then x and y carried along."""
    R1, _ = joint_pose("knee_r", {"knee_flex_r": q["knee_flex_r"]})
    R, _ = joint_pose("knee_r", q)
    return -np.array([0, 0, 1.0]), R1 @ np.array([1.0, 0, 0]), R @ np.array([0, 1.0, 0])


def test_tibia_is_at_jams_pose(model, result):
    R, p = joint_pose("knee_r", POSE)
    X = model.knee.X_FT(model.plant_context)
    np.testing.assert_allclose(X.rotation().matrix(), R, atol=1e-12)
    np.testing.assert_allclose(X.translation(), p, atol=1e-12)


def test_gravity_alone_is_m_g_lever(model, result):
    """The tibia's gravity: along knee_t*_r it is m g on the femur axis, about knee_r's three rotation
    axes the moment of m g at the centre of mass about the tibia origin (rotations about the child origin)."""
    pc = model.plant_context
    tib = model.knee.tibia
    X_FW = model.knee.femur.EvalPoseInWorld(pc).inverse()
    f = tib.get_mass(pc) * (X_FW.rotation().matrix() @ model.plant.gravity_field().gravity_vector())
    R, p = joint_pose("knee_r", POSE)
    lever = R @ tib.CalcCenterOfMassInBodyFrame(pc)
    m = np.cross(lever, f)
    g = result.generalized["gravity:tibia"]
    np.testing.assert_allclose([g[K[f"knee_t{a}_r"]] for a in "xyz"], f, atol=1e-6)
    np.testing.assert_allclose([g[K[c]] for c in ("knee_flex_r", "knee_add_r", "knee_rot_r")],
                               [a @ m for a in _rotation_axes(POSE)], atol=1e-6)
    assert abs(f[0]) + abs(f[1]) > 30.0  # 4 kg supine: a real test of both components
    assert np.all(g[K["pf_flex_r"]:] == 0.0)  # the patella's coordinates do not move the tibia


def test_one_fibre_is_the_blankevoort_law_on_its_line(model):
    """The most loaded straight fibre (no wrap) at JAM's 0° pose: its force is the library law at its
    length, its generalized force -F dL/dq: along knee_t*_r F times the unit vector tibia -> femur,
    about the rotation axes the moment of that force about the tibia origin."""
    from knee_drake.data.anatomy import load_anatomy
    from knee_drake.model.ligament_resolve import resolve_ligaments

    sc = load_and_validate(SCENARIOS_DIR / "passive_flexion_jam_release.yaml", [])
    wraps = resolve_ligaments(load_anatomy(sc.knee.anatomy), sc.knee.ligaments, sc.knee).wraps
    result = ja.audit_at(model, Q0)
    straight = [i for i, (n, k) in enumerate(zip(result.names, result.kinds))
                if k == "ligament" and n not in wraps and n != "ITB1"]
    i = max(straight, key=lambda j: result.force_N[j])
    b = model.knee.bundles[i]
    assert b.name == result.names[i]
    R, p = joint_pose("knee_r", Q0)
    seg = np.asarray(b.p_a_m) - (R @ np.asarray(b.p_b_m) + p)  # femur point minus tibia point (femur frame)
    L = float(np.linalg.norm(seg))
    assert result.length_m[i] == pytest.approx(L, abs=1e-12)
    F = float(elastic_tension(L, b.slack_length_m, b.k1, b.k2, b.eps1))
    assert F > 1.0 and result.force_N[i] == pytest.approx(F, rel=1e-9)
    g = result.generalized[f"element:{b.name}"]
    np.testing.assert_allclose([g[K[f"knee_t{a}_r"]] for a in "xyz"], F * seg / L, atol=1e-6 * F)
    m = np.cross(R @ np.asarray(b.p_b_m), F * seg / L)  # about the tibia origin
    np.testing.assert_allclose([g[K[c]] for c in ("knee_flex_r", "knee_add_r", "knee_rot_r")],
                               [a @ m for a in _rotation_axes(Q0)], atol=1e-6 * F)


def test_load_is_its_lever(result):
    R, _ = joint_pose("knee_r", POSE)
    f = R @ np.array([100.0, 0.0, 0.0])
    g = result.generalized["load"]
    np.testing.assert_allclose([g[K[f"knee_t{a}_r"]] for a in "xyz"], f, atol=1e-6)
    np.testing.assert_allclose(g[K["knee_rot_r"]], (R @ [0, 1.0, 0]) @ np.cross(R @ [0, -0.1, 0], f), atol=1e-6)


def test_contact_pushes_the_tibia_away_from_the_femur(model):
    """At the 0° pose JAM settles to the TF contact pushes the tibia distally (−y of the femur) with a few
    hundred newtons, and about as much as the ligaments and the muscles pull it up."""
    r = ja.audit_at(model, Q0)
    f = r.contact["tf"]["force_F"]
    assert f[1] < -300.0 and abs(f[0]) < 0.2 * abs(f[1])
    assert r.generalized["contact:tf"][K["knee_ty_r"]] == pytest.approx(f[1])


def test_menisci_refused():
    sc = load_and_validate(SCENARIOS_DIR / "passive_flexion_jam_release.yaml", ["knee.menisci=true"])
    with pytest.raises(KneeDrakeError, match="menisci"):
        ja.build_audit_model(sc.knee, sc.plant_config)


@needs_mirror
def test_our_forces_at_jams_states_are_jams():
    """At JAM's own passive-flexion states (0° and 60°): every ligament fibre (ITB1 and the PF
    ligaments included) carries JAM's force within 0.5 N (attachments, slack lengths, stiffnesses and
    wraps are the .osim's), the muscles within 2 N at 0°, the TF contact within 10 %; JAM's forces on our
    moment arms balance to < 2 N on the tibia's translations and < 1 N·m on knee_add_r / knee_rot_r."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tools"))
    from jam_state_audit import build, time_at_flexion

    model, jam = build("passive_flexion", "trochlea")
    for angle in (0.0, 60.0):
        c = ja.compare(model, jam, time_at_flexion(jam.states, angle))
        r, jf = c["result"], c["jam_element_forces"]
        for i, (n, kind) in enumerate(zip(r.names, r.kinds)):
            if n in jf and kind in ("ligament", "pf_ligament"):
                assert r.force_N[i] == pytest.approx(jf[n], abs=0.5), n
            if n in jf and kind == "muscle" and angle == 0.0:
                assert r.force_N[i] == pytest.approx(jf[n], abs=2.0), n
        tf = c["groups"]["TF contact"]
        assert tf["ours_N"] == pytest.approx(tf["jam_N"], rel=0.1)
        jt = c["jam_total"]
        assert np.all(np.abs([jt[K[f"knee_t{a}_r"]] for a in "xyz"]) < 2.0)
        assert abs(jt[K["knee_add_r"]]) < 1.0 and abs(jt[K["knee_rot_r"]]) < 1.0
        assert not c["missing"]
    # the coordinate rig (the jam_release scenarios' flexion_drive): knee_flex_r alone, as JAM's
    c = ja.compare(model, jam, time_at_flexion(jam.states, 60.0), flexion_drive="coordinate")
    rig = c["groups"]["flexion rig"]["ours"]
    assert np.all(np.delete(rig, K["knee_flex_r"]) == 0.0) and rig[K["knee_flex_r"]] != 0.0
    assert abs(c["ours_total"][K["knee_flex_r"]]) < 1e-9
    with pytest.raises(KneeDrakeError, match="flexion_drive"):
        ja.compare(model, jam, time_at_flexion(jam.states, 60.0), flexion_drive="hip")
