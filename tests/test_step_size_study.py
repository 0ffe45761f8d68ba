"""benchmarks/step_size_study.py's comparison against a reference: each summary leaf is judged in its
own unit (issue #18's 0.05° / 0.05 mm / 0.5 N), so a newton difference never hides behind a degree."""

import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "benchmarks"))

import step_size_study as study  # noqa: E402


def test_units_of_the_passive_flexion_summary_keys():
    assert study.unit_of("adduction_deg.max") == "deg"
    assert study.unit_of("cmp[e1_peak_internal_rotation].value") == "deg"
    assert study.unit_of("cmp[e1_lateral_contact_zero_flexion].value") == "deg"
    assert study.unit_of("cmp[e1_posterior_shift].value") == "mm"
    assert study.unit_of("centre_of_pressure.medial.rollback_mm") == "mm"
    assert study.unit_of("contact_N.lateral_at_0") == "N"
    assert study.unit_of("cmp[e1_max_contact_force].value") == "N"
    assert study.unit_of("max_strain.aACL") == "1"
    assert study.unit_of("equilibrium_0deg.relative_force") == "1"
    assert study.unit_of("settled") == "bool"
    assert study.unit_of("cmp[e1_peak_adduction].inside") == "bool"


def test_summary_deltas_keep_each_unit_and_the_worst_leaf():
    ref = {"adduction_deg.max": 3.0, "cmp[e1_posterior_shift].value": 31.8, "contact_N.lateral_at_0": 28.8,
           "contact_N.medial_at_0": 98.3, "max_strain.aACL": 0.02, "settled": True, "versions.drake": 1.0}
    got = dict(ref, **{"adduction_deg.max": 3.01, "contact_N.medial_at_0": 99.6, "contact_N.lateral_at_0": 28.9,
                       "max_strain.aACL": 0.021, "settled": False, "versions.drake": 2.0})
    d = study.summary_deltas(ref, got)
    assert abs(d["deg"] - 0.01) < 1e-12 and d["mm"] == 0.0
    assert abs(d["N"] - 1.3) < 1e-9 and d["worst"]["N"] == "contact_N.medial_at_0"
    assert abs(d["rel_unitless"] - 0.05) < 1e-9
    assert d["changed_bools"] == ["settled: True -> False"]  # versions.* are ignored like the regression test
