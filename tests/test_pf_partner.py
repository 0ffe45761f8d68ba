"""knee.patellofemoral_partner (knee_drake.model.patellofemoral.partner_mesh, docs/jam_audit.md "The
patella's partner"): the option's validation, the one femoral surface the patella touches, the
menisci kept off it, and the PF contact with Lenhart's cartilage at OpenSim-JAM's 60° state."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import load_and_validate, load_scenario
from knee_drake.build import knee as kb
from knee_drake.data.anatomy import load_anatomy
from knee_drake.errors import KneeDrakeError
from knee_drake.experiments import jam_audit as ja
from knee_drake.model import patellofemoral as pf
from knee_drake.paths import SCENARIOS_DIR
from knee_drake.systems.contact import COMPARTMENTS

#: OpenSim-JAM's passive-flexion state at knee_flex_r = 60° (github clnsmith/opensim-jam fb77705,
#: opensim-jam-release/examples/passive_flexion/results/forsim/passive_flexion_states.sto at
#: t = 2.1014 s, linear between samples; rounded): degrees and mm.
JAM_60_DEG = {"knee_flex_r": 60.0, "knee_add_r": 2.674, "knee_rot_r": -0.743, "pf_flex_r": 48.5, "pf_rot_r": 3.123,
              "pf_tilt_r": -1.874}
JAM_60_MM = {"knee_tx_r": 3.203, "knee_ty_r": -2.828, "knee_tz_r": -2.439, "pf_tx_r": 29.061, "pf_ty_r": -26.835,
             "pf_tz_r": 5.636}
#: JAM's pf_contact force on the patella cartilage at that time, in patella_r (its ForceReporter
#: passive_flexion_ForceReporter_forces.sto, pf_contact.casting.total.contact_force_x/y/z): N.
JAM_60_PF_FORCE_N = np.array([353.19, -78.54, -31.76])
STL_SHA256 = "5386574e76964f5d4d3b60d22e7b7447a53bcd69ec5f28d5af93c23f0278322e"


def _jam_release(partner: str, overrides=()):
    return load_and_validate(SCENARIOS_DIR / "passive_flexion_jam_release.yaml",
                             [f"knee.patellofemoral_partner={partner}", *overrides])


def test_option_validation():
    with pytest.raises(KneeDrakeError, match=r"knee.patellofemoral_partner"):
        _jam_release("femur")
    with pytest.raises(KneeDrakeError, match=r"knee.patellofemoral_partner: the patella's contact partner needs the patella"):
        load_and_validate(SCENARIOS_DIR / "passive_flexion.yaml",
                          ["knee.patellofemoral_partner=lenhart_cartilage", "knee.patella=false"])
    assert load_scenario(SCENARIOS_DIR / "passive_flexion.yaml").knee.patellofemoral_partner == "trochlea"


@pytest.mark.parametrize("name", ["passive_flexion_jam_release", "drawer_jam_release", "passive_flexion_jam_preset",
                                  "drawer_jam_preset"])
def test_jam_scenarios_use_the_files_partner(name):
    assert load_scenario(SCENARIOS_DIR / f"{name}.yaml").knee.patellofemoral_partner == "lenhart_cartilage"
    assert load_scenario(SCENARIOS_DIR / f"{name}.yaml", ["knee.preset=lenhart_jam"]).knee.patellofemoral_partner \
        == "lenhart_cartilage"


def test_partner_mesh_needs_the_lenhart_data(tmp_path):
    data = pf.load_patellofemoral(load_anatomy("lenhart2015").folder)
    with pytest.raises(KneeDrakeError, match=r"knee.patellofemoral_partner: lenhart_cartilage needs Lenhart's femoral"):
        pf.partner_mesh(dataclasses.replace(data, folder=tmp_path), "lenhart_cartilage")
    with pytest.raises(KneeDrakeError, match=r"knee.patellofemoral_partner: unknown partner 'x'"):
        pf.partner_mesh(data, "x")
    path, name = pf.partner_mesh(data, "lenhart_cartilage")
    assert "patellofemoral" in name  # the contact reporter's PF compartment
    text = path.read_text()
    assert STL_SHA256 in text  # derived from the committed .osim file (README_cartilage.md's hash)
    faces = sum(1 for line in text.splitlines() if line.startswith("f "))
    assert faces == 7445  # the STL's 29,782 triangles decimated to 25 % (tools/make_pf_partner_mesh.py)
    stl = data.folder / "meshes" / "lenhart2015-R-femur-cartilage.stl"
    assert hashlib.sha256(stl.read_bytes()).hexdigest() == STL_SHA256


@pytest.mark.parametrize("menisci", [False, True])
def test_one_partner_and_filters(menisci):
    """lenhart_cartilage: the stand-in trochlea is not registered (no double PF contact), the patella
    touches only the partner, the partner touches neither the tibia nor the menisci, and the
    contact reporter counts it as PF."""
    sc = _jam_release("lenhart_cartilage", [f"knee.menisci={str(menisci).lower()}"])
    knee = kb.add_knee(DiagramBuilder(), sc.knee, sc.plant_config)
    insp = knee.scene_graph.model_inspector()
    plant = knee.plant
    names = {insp.GetName(g) for g in plant.GetCollisionGeometriesForBody(knee.femur)}
    assert pf.LENHART_CARTILAGE_PARTNER[1] in {n.split("::")[-1] for n in names}
    assert not any("trochlea" in n for n in names)
    partner = knee.patella_handles.partner_id
    assert insp.GetName(partner).endswith(pf.LENHART_CARTILAGE_PARTNER[1])
    pat = plant.GetCollisionGeometriesForBody(knee.patella)
    for g in plant.GetCollisionGeometriesForBody(knee.femur):
        assert insp.CollisionFiltered(pat[0], g) == (g != partner)
    assert all(insp.CollisionFiltered(partner, g) for g in plant.GetCollisionGeometriesForBody(knee.tibia))
    # the contact reporter counts the pair as PF contact
    assert knee.contact_reporter.compartment(partner, pat[0]) == COMPARTMENTS.index("patellofemoral")
    if menisci:
        for side in knee.menisci.superior:
            assert insp.CollisionFiltered(partner, knee.menisci.superior[side])
            assert insp.CollisionFiltered(partner, knee.menisci.inferior[side])


def _pf_at_jam_60(partner: str):
    sc = _jam_release(partner)
    cfg = sc.passive_flexion
    model = ja.build_audit_model(sc.knee, sc.plant_config, None, cfg.muscle_activation, cfg.muscle_curves,
                                 cfg.muscle_passive_strain)
    q = {k: np.radians(v) for k, v in JAM_60_DEG.items()} | {k: 1e-3 * v for k, v in JAM_60_MM.items()}
    ja.set_jam_pose(model, q)
    contact = ja.contact_wrenches(model)
    X_FP = model.knee.femur.EvalPoseInWorld(model.plant_context).inverse() @ \
        model.knee.patella.EvalPoseInWorld(model.plant_context)
    return contact.get("pf"), X_FP


@pytest.fixture(scope="module")
def pf_60():
    return {p: _pf_at_jam_60(p) for p in ("lenhart_cartilage", "trochlea")}


def test_pf_contact_at_jam_60deg_pushes_the_patella_anterior(pf_60):
    """At JAM's own 60° pose JAM's pf_contact carries 363 N; the stand-in trochlea is clear of the
    patella there (0 N, docs/jam_audit.md item 2); Lenhart's cartilage carries a force that pushes
    the patella anterior (patella_r +x) and out of the trochlea (femur +x), along JAM's direction
    (measured: 273 N against JAM's 363 N, 2.6° apart; docs/jam_audit.md "The patella's partner")."""
    contact, X_FP = pf_60["lenhart_cartilage"]
    assert contact is not None and contact["body"] == "patella"
    F_F = contact["force_F"]
    F_P = X_FP.rotation().inverse().multiply(F_F)
    jam = np.linalg.norm(JAM_60_PF_FORCE_N)
    assert 0.5 * jam < np.linalg.norm(F_F) < 1.2 * jam
    assert F_P[0] > 0.9 * np.linalg.norm(F_P)  # pushes the patella anterior (a flipped normal fails)
    assert F_F[0] > 0.2 * np.linalg.norm(F_F)  # out of the trochlea: anterior in the femur
    assert F_P @ JAM_60_PF_FORCE_N / (np.linalg.norm(F_P) * jam) > 0.99
    troch, _ = pf_60["trochlea"]
    assert troch is None or np.linalg.norm(troch["force_F"]) < 1.0
