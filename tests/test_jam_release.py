"""OpenSim-JAM's released passive-flexion run (clnsmith/opensim-jam fb77705) as our reference: the
committed targets, the pchip flexion schedule (its curve: tests/test_jam_profiles.py), and the comparison in JAM's coordinates. The checks
against JAM's files run when the mirror is present (knee_drake.data.jam_release); CI has none."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from knee_drake.app.scenarios import load_and_validate
from knee_drake.config.passive_flexion import PassiveFlexionConfig
from knee_drake.data import targets
from knee_drake.errors import KneeDrakeError
from knee_drake.model.jam_profiles import jam_pchip
from knee_drake.experiments.passive_flexion import schedule_for
from knee_drake.experiments.passive_flexion_jam import ANGLES_DEG, QUANTITIES, jam_release_comparison
from knee_drake.paths import SCENARIOS_DIR
from jam_mirror import needs_mirror  # noqa: E402

REPO = Path(__file__).resolve().parents[1]


@needs_mirror
def test_committed_targets_are_the_release_files():
    res = subprocess.run([sys.executable, str(REPO / "tools" / "jam_release_passive_flexion.py"), "--targets"],
                         capture_output=True, text=True)
    assert res.returncode == 0, res.stdout + res.stderr


def test_pchip_schedule_follows_the_profile():
    cfg = PassiveFlexionConfig(mode="quasi_static", sweep_rate_deg_per_s=45.0, flexion_profile="pchip_jam")
    schedule, total = schedule_for(cfg)
    assert total == pytest.approx(2.75)
    t = np.linspace(0.0, 2.5, 2001)
    got = np.degrees([schedule(x) for x in t])
    assert np.max(np.abs(got - jam_pchip([0.0, 0.5, 2.5], [0.0, 0.0, 90.0], t))) < 1e-3
    linear, _ = schedule_for(PassiveFlexionConfig(mode="quasi_static", sweep_rate_deg_per_s=45.0))
    assert np.degrees(linear(1.5)) == pytest.approx(45.0) and np.degrees(schedule(1.5)) == pytest.approx(
        float(jam_pchip([0.0, 0.5, 2.5], [0.0, 0.0, 90.0], 1.5)))
    # settle 0: the repeated knot is one knot (model.jam_profiles), a straight ramp at the mean rate
    zero, total = schedule_for(PassiveFlexionConfig(mode="quasi_static", sweep_rate_deg_per_s=45.0,
                                                    flexion_profile="pchip_jam", settle_time_s=0.0))
    assert total == pytest.approx(2.25) and np.degrees(zero(1.0)) == pytest.approx(45.0)


def test_flexion_profile_is_validated():
    with pytest.raises(KneeDrakeError, match="passive_flexion.flexion_profile: must be one of"):
        load_and_validate(SCENARIOS_DIR / "passive_flexion_jam_release.yaml", ["passive_flexion.flexion_profile=cubic"])


def test_scenario_is_the_like_for_like_run():
    s = load_and_validate(SCENARIOS_DIR / "passive_flexion_jam_release.yaml")
    assert s.knee.menisci is False and s.knee.patella and s.knee.articular == "cartilage"
    pf = s.passive_flexion
    assert (pf.flexion_profile, pf.muscle_passive_strain, pf.muscle_activation, pf.settle_time_s) == \
        ("pchip_jam", "osim", 0.02, 0.5)
    assert pf.target_flexion_deg / pf.sweep_rate_deg_per_s == pytest.approx(2.0)


def test_comparison_of_jams_own_numbers_is_zero():
    """A grid equal to the committed JAM numbers compares with zero difference, inside every band;
    shifted by a band and a bit, outside."""
    def grid(shift):
        g = {"flexion_deg": np.array(ANGLES_DEG, float)}
        for j, (col, _) in enumerate(QUANTITIES):
            g[col] = np.array([targets.JAM_RELEASE_PF[int(a)][j] for a in ANGLES_DEG]) + shift
        return g
    same = jam_release_comparison(grid(0.0))
    assert len(same["rows"]) == len(ANGLES_DEG) * len(QUANTITIES)
    assert all(r["inside"] in (True, None) for r in same["rows"])
    assert all(abs(v["difference"]) < 1e-12 for a in same["curve"].values() for v in a.values())
    off = jam_release_comparison(grid(1.6))
    assert not any(r["inside"] for r in off["rows"])


def test_patellofemoral_fibres_are_the_osims():
    """mPFL1-6 and lPFL1-8, femur -> patella, with the slack lengths of ligament_fibres.csv (the
    .osim's own: checked against the shared lenhart2015.osim when it is on this machine; note the
    file's reference_strain column disagrees for lPFL4, -0.12 against -0.08 at the MRI pose)."""
    import re

    from knee_drake.model.ligament_set import load_patellofemoral_fibres

    fibres = load_patellofemoral_fibres(REPO / "sdf" / "lenhart2015" / "ligament_fibres.csv")
    assert sorted(b.name for b in fibres) == sorted([f"mPFL{i}" for i in range(1, 7)] + [f"lPFL{i}" for i in range(1, 9)])
    assert {(b.body_a, b.body_b) for b in fibres} == {("femur", "patella")}
    osim = Path("/work/shared/data/lenhart2015/lenhart2015.osim")
    if osim.is_file():
        text = osim.read_text()
        for b in fibres:
            block = text[text.index(f'<Blankevoort1991Ligament name="{b.name}"'):]
            slack = float(re.search(r"<slack_length>([^<]+)</slack_length>", block).group(1))
            assert abs(slack - b.slack_length_m) < 1e-6, b.name


def test_patellofemoral_ligaments_need_the_patella():
    with pytest.raises(KneeDrakeError, match="knee.patellofemoral_ligaments: the patellofemoral ligaments need the patella"):
        load_and_validate(SCENARIOS_DIR / "passive_flexion_quasistatic.yaml", ["knee.patellofemoral_ligaments=true"])
