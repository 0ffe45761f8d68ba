"""ITB1, Lenhart's iliotibial band (``knee.ligaments.itb``, knee_drake.model.itb): the element
carries the whole pelvis -> femur_r -> tibia_r path's Blankevoort law with the hip locked, its
slack length is the .osim's, the hip angle tensions it, and the option's schema."""

from __future__ import annotations

import numpy as np
import pytest

from knee_drake.app.scenarios import load_scenario, validate_scenario
from knee_drake.data.anatomy import load_anatomy
from knee_drake.errors import KneeDrakeError
from knee_drake.laws.ligament import elastic_tension
from knee_drake.model.itb import itb_bundle, itb_path_m, load_itb
from knee_drake.model.ligament_resolve import resolve_ligaments

FOLDER = load_anatomy("lenhart2015").folder


def _opensim_blankevoort(strain, k, eps_t=0.06):
    """OpenSim's Blankevoort1991Ligament spring force (N) at ``strain``, transition strain 0.06."""
    if strain <= 0:
        return 0.0
    return 0.5 * k * strain ** 2 / eps_t if strain < eps_t else k * (strain - 0.5 * eps_t)


@pytest.mark.parametrize("hip_deg", [0.0, 25.0])
def test_the_element_has_the_whole_paths_force(hip_deg):
    """For any tibia position the element's force equals OpenSim's law on the full path (the
    pelvis piece at the locked hip + the moving piece): toe and linear region alike."""
    rec = load_itb(FOLDER)
    b = itb_bundle(FOLDER, np.radians(hip_deg))
    L1, p_f, p_t = itb_path_m(rec, np.radians(hip_deg))
    assert np.allclose(b.p_a_m, p_f) and np.allclose(b.p_b_m, p_t) and (b.body_a, b.body_b) == ("femur", "tibia")
    L0 = rec["slack_length_m"]
    for L2 in np.linspace(b.slack_length_m - 0.01, b.slack_length_m + 0.08, 37):
        ours = float(elastic_tension(L2, b.slack_length_m, b.k1, b.k2, b.eps1))
        assert ours == pytest.approx(_opensim_blankevoort((L1 + L2) / L0 - 1.0, rec["linear_stiffness_N_per_strain"]),
                                     rel=1e-4, abs=1e-6)


def test_slack_length_and_mri_pose_force():
    """The lenhart_fibres rule (MRI-pose path / 1.02) gives the .osim's slack length to 1e-4 mm, so
    ITB1 carries 0.5 k 0.02² / 0.06 = 33.3 N at the MRI pose with the hip at 0; flexing the hip 25°
    lengthens the pelvis piece (the band passes anterior-lateral of the hip centre)."""
    rec = load_itb(FOLDER)
    L1, p_f, p_t = itb_path_m(rec, 0.0)
    assert abs((L1 + np.linalg.norm(p_f - p_t)) / 1.02 - rec["slack_length_m"]) < 1e-7
    b0 = itb_bundle(FOLDER, 0.0)
    assert float(elastic_tension(b0.reference_length_m(), b0.slack_length_m, b0.k1, b0.k2, b0.eps1)) == \
        pytest.approx(100.0 / 3.0, rel=1e-3)
    L1_25, _, _ = itb_path_m(rec, np.radians(25.0))
    assert 1e-3 < L1_25 - L1 < 10e-3


def test_the_option_adds_itb1_to_the_resolved_set_and_its_schema():
    s = load_scenario("scenarios/drawer_jam_preset.yaml", ["knee.ligaments.itb=true"])
    names = [b.name for b in resolve_ligaments(load_anatomy("lenhart2015"), s.knee.ligaments, s.knee).bundles]
    assert names[-1] == "ITB1" and len(names) == 56  # the 55 tibiofemoral fibres + ITB1
    off = load_scenario("scenarios/drawer_jam_preset.yaml", ["knee.ligaments.itb=false"]).knee
    assert "ITB1" not in [b.name for b in resolve_ligaments(load_anatomy("lenhart2015"), off.ligaments, off).bundles]
    with pytest.raises(KneeDrakeError, match=r"knee\.ligaments\.itb: ITB1 is a Lenhart fibre"):
        validate_scenario(load_scenario("scenarios/drawer_anterior.yaml", ["knee.ligaments.itb=true"]))
    with pytest.raises(KneeDrakeError, match=r"knee\.ligaments\.itb"):
        validate_scenario(load_scenario("scenarios/drawer_jam_preset.yaml", ["knee.ligaments.itb=maybe"]))
