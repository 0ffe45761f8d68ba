"""Tests of the ``lenhart_fibres`` ligament set: which fibres it holds, how conditions and edits
map onto fibres and groups, and its consistency with the 12 lumped bundles."""

import csv

import numpy as np
import pytest

from knee_drake.data.anatomy import load_anatomy
from knee_drake.errors import KneeDrakeError
from knee_drake.model.ligament_edits import LigamentEdit, apply_edits
from knee_drake.model.ligament_set import LIGAMENT_SETS, anatomy_bundles, ligament_set, load_fibres
from knee_drake.app.scenarios import LigamentsConfig, load_scenario, validate_scenario

ANATOMY = load_anatomy("lenhart2015")
FIBRES, GROUPS = ligament_set(ANATOMY, "lenhart_fibres")
NAMES = [f.name for f in FIBRES]
SCENARIO = "scenarios/passive_flexion_quasistatic.yaml"


def _csv_rows(path):
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _prefixed(prefix):
    return [n for n in NAMES if n.rstrip("0123456789") == prefix]


def test_sets_known():
    assert LIGAMENT_SETS == ("bundles12", "lenhart_fibres")
    bundles, groups = ligament_set(ANATOMY, "bundles12")
    assert len(bundles) == 12 and groups == {}
    with pytest.raises(KneeDrakeError, match="knee.ligaments.set.*'fibers'.*lenhart_fibres"):
        ligament_set(ANATOMY, "fibers")


def test_fibre_set_holds_every_tibiofemoral_fibre_and_nothing_else():
    rows = _csv_rows(ANATOMY.ligament_fibres_csv)
    assert len(rows) == 76
    expected = [r["name"] for r in rows
                if (r["p1_frame"], r["pN_frame"]) == ("femur_distal_r", "tibia_proximal_r")]
    assert NAMES == expected
    assert len(NAMES) == 55
    counts = {g: len(_prefixed(g)) for g in
              ("MCLd", "MCLs", "MCLp", "ACLam", "ACLpl", "PCLal", "PCLpm", "LCL", "PFL", "pCAP")}
    assert counts == {"MCLd": 5, "MCLs": 6, "MCLp": 5, "ACLam": 6, "ACLpl": 6, "PCLal": 5,
                      "PCLpm": 5, "LCL": 4, "PFL": 5, "pCAP": 8}
    # Patellar tendon and patellofemoral ligaments (patella_r) and the ITB (pelvis) are not here.
    assert not any(n.startswith(("PT", "lPFL", "mPFL", "ITB")) for n in NAMES)
    assert all((f.body_a, f.body_b) == ("femur", "tibia") for f in FIBRES)


def test_each_bundle_is_the_sum_of_its_fibres():
    """k of a lumped bundle = sum of its fibres' k; each fibre keeps its Lenhart reference strain."""
    rows = {r["name"]: r for r in _csv_rows(ANATOMY.ligament_fibres_csv)}
    by_name = dict(zip(NAMES, FIBRES))
    bundles = anatomy_bundles(ANATOMY)
    for b in bundles:
        members = GROUPS[b.name]
        assert len(members) >= 2 or b.name == "LCL"
        k_sum = sum(by_name[m].linear_stiffness_N_per_strain for m in members)
        assert k_sum == pytest.approx(b.linear_stiffness_N_per_strain, rel=1e-5), b.name
        for m in members:
            f = by_name[m]
            assert f.linear_stiffness_N_per_strain == pytest.approx(float(rows[m]["k_N_per_strain"]))
            strain0 = f.reference_length_m() / f.slack_length_m - 1.0
            assert strain0 == pytest.approx(float(rows[m]["reference_strain"]), abs=1e-12)
            assert f.k2 == pytest.approx(4.0 * f.k1 * f.eps1 * f.slack_length_m)  # C1 law
    assert sorted(m for b in bundles for m in GROUPS[b.name]) == sorted(NAMES)  # a partition


@pytest.mark.parametrize("condition, removed", [
    ("intact", []),
    ("no_acl", ["ACLam", "ACLpl"]),
    ("no_aacl", ["ACLam"]),
    ("no_pcl", ["PCLal", "PCLpm"]),
])
def test_conditions_remove_the_right_fibres(condition, removed):
    left = [b.name for b in apply_edits(FIBRES, condition=condition, groups=GROUPS)]
    gone = [n for n in NAMES if n not in left]
    assert gone == [n for n in NAMES if n.rstrip("0123456789") in removed]
    assert left == [n for n in NAMES if n not in gone]  # order kept


def test_edits_by_fibre_and_by_group():
    by_name = dict(zip(NAMES, FIBRES))
    out = apply_edits(FIBRES, [LigamentEdit(bundle="MCLs", stiffness_scale=2.0),
                               LigamentEdit(bundle="PFL3", remove=True),
                               LigamentEdit(bundle="aACL", slack_length_scale=1.1)], groups=GROUPS)
    new = {b.name: b for b in out}
    assert "PFL3" not in new and len(out) == 54
    for n in NAMES:
        if n == "PFL3":
            continue
        if n.startswith("MCLs"):
            assert new[n].k2 == pytest.approx(2.0 * by_name[n].k2)
        elif n.startswith("ACLam"):
            assert new[n].slack_length_m == pytest.approx(1.1 * by_name[n].slack_length_m)
        else:
            assert new[n] == by_name[n]


def test_group_edit_errors():
    with pytest.raises(KneeDrakeError, match=r"edits\[0\].bundle: unknown bundle 'MCLx'.*MCLs1.*aMCL"):
        apply_edits(FIBRES, [LigamentEdit(bundle="MCLx", stiffness_scale=2.0)], groups=GROUPS)
    with pytest.raises(KneeDrakeError, match=r"edits\[0\].bundle: 'aMCL' is a group of 6"):
        apply_edits(FIBRES, [LigamentEdit(bundle="aMCL", graft_pretension_N=10.0)], groups=GROUPS)
    with pytest.raises(KneeDrakeError, match="already removed by condition 'no_acl'"):
        apply_edits(FIBRES, [LigamentEdit(bundle="ACLam2", stiffness_scale=2.0)],
                    condition="no_acl", groups=GROUPS)
    # a graft on a single fibre is fine
    out = apply_edits(FIBRES, [LigamentEdit(bundle="ACLam2", graft_pretension_N=10.0)], groups=GROUPS)
    g = out[NAMES.index("ACLam2")]
    assert float(g.force(g.reference_length_m())) == pytest.approx(10.0)


def test_bad_bundle_to_fibre_map(tmp_path):
    bundles_csv = tmp_path / "ligaments.csv"
    bundles_csv.write_text(ANATOMY.ligaments_csv.read_text().replace("ACLam6", "ACLam7", 1))
    with pytest.raises(KneeDrakeError, match="bundle aACL, column fibres: ACLam7"):
        load_fibres(ANATOMY.ligament_fibres_csv, bundles_csv)


def test_scenario_selects_the_set():
    s = validate_scenario(load_scenario(SCENARIO, ["knee.ligaments.set=lenhart_fibres",
                                                   "knee.ligaments.condition=no_aacl"]))
    assert s.knee.ligaments.set == "lenhart_fibres"
    assert LigamentsConfig().set == "bundles12"  # the default is unchanged
    with pytest.raises(KneeDrakeError, match="knee.ligaments.set"):
        validate_scenario(load_scenario(SCENARIO, ["knee.ligaments.set=fibres76"]))


def test_scenario_edit_names_checked_against_the_set(tmp_path):
    text = open(SCENARIO).read().replace(
        "  articular: spherical\n",
        "  articular: spherical\n  ligaments:\n    set: lenhart_fibres\n"
        "    edits:\n      - bundle: MCLs\n        stiffness_scale: 0.5\n")
    path = tmp_path / "fib.yaml"
    path.write_text(text)
    assert validate_scenario(load_scenario(path)).knee.ligaments.edits[0].bundle == "MCLs"
    # MCLs is a fibre group, not one of the 12 bundles
    with pytest.raises(KneeDrakeError, match="unknown bundle 'MCLs'"):
        validate_scenario(load_scenario(path, ["knee.ligaments.set=bundles12"]))


def test_knee_builds_one_element_per_fibre():
    from pydrake.systems.framework import DiagramBuilder

    from knee_drake.build.knee import add_knee

    s = load_scenario(SCENARIO, ["knee.ligaments.set=lenhart_fibres", "knee.ligaments.condition=no_pcl"])
    knee = add_knee(DiagramBuilder(), s.knee, s.plant_config)
    assert knee.ligaments.bundle_names == [n for n in NAMES if not n.startswith("PCL")]
    assert len(knee.ligaments.bundle_names) == 45
    assert np.isfinite(knee.ligaments._slack).all()


@pytest.mark.parametrize("override, message", [
    ("knee.ligaments.itb=3", "knee.ligaments.itb: expected true or false"),
])
def test_the_itb_option_names_the_field(override, message):
    with pytest.raises(KneeDrakeError, match=message):
        validate_scenario(load_scenario(SCENARIO, [override]))


def test_the_itb_is_refused_where_the_hip_moves():
    with pytest.raises(KneeDrakeError, match="knee.ligaments.itb: the ITB element assumes the hip locked"):
        validate_scenario(load_scenario("scenarios/gait_acl.yaml", ["knee.ligaments.itb=true"]))
