"""The derived constraint-based knee (M2): mechanism trace → sphere-chain SDF → passive flexion.
Reads committed files; the simulations are short (quasi-static, ~10 s)."""

from __future__ import annotations

import csv
import re
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tools"))

from knee_drake.model import constraint_model as cm  # noqa: E402
from knee_drake.model import mechanism as mech  # noqa: E402
from knee_drake.model.condyles import distance_to_polyline  # noqa: E402
from knee_drake.errors import KneeDrakeError  # noqa: E402
from knee_drake.model.ligament_set import anatomy_bundles

LEN = ROOT / "sdf/lenhart2015"
#: Residual tolerance of a traced (rigid-link) mechanism path, m.
TRACE_TOL_M = 1e-12


def _sdf_spheres(path):
    text = Path(path).read_text()
    out = {"medial": [], "lateral": []}
    for side, pose, r in re.findall(r'<collision name="(medial|lateral)_condyle_sphere_\d+">\s*<pose>([^<]+)</pose>\s*'
                                    r"<geometry><sphere><radius>([^<]+)<", text):
        out[side].append([float(v) for v in pose.split()[:3]] + [float(r)])
    return {k: np.array(v) for k, v in out.items()}


def test_derived_sdf_holds_the_committed_sphere_chains():
    spheres = _sdf_spheres(LEN / "knee_constraint_based.sdf")
    rows = list(csv.DictReader(open(LEN / "constraint_based/condyle_spheres.csv")))
    for side in ("medial", "lateral"):
        ref = np.array([[float(r[f"centre_{a}_mm"]) for a in "xyz"] for r in rows if r["compartment"] == side]) / 1e3
        assert len(spheres[side]) == len(ref) > 20
        assert np.allclose(spheres[side][:, :3], ref, atol=1e-6)
        assert np.allclose(spheres[side][:, 3], 3e-3)
    text = (LEN / "knee_constraint_based.sdf").read_text()
    assert 'name="medial_plateau"' in text and 'name="lateral_plateau"' in text
    assert "femur_subchondral.obj" in text


def test_sphere_chain_touches_plateau_at_the_traced_contact_points():
    """Each sphere centre is its traced contact point + r · plateau normal (femur frame)."""
    rows = list(csv.DictReader(open(LEN / "constraint_based/condyle_profiles.csv")))
    spheres = _sdf_spheres(LEN / "knee_constraint_based.sdf")
    for side in ("medial", "lateral"):
        P = np.array([[float(r[f"femur_{a}_mm"]) for a in "xyz"] for r in rows if r["compartment"] == side]) / 1e3
        # the lowest point of each sphere along the plateau normal lies on the traced path
        N = np.array([[float(r[f"plateau_normal_femur_{a}"]) for a in "xyz"] for r in rows if r["compartment"] == side])
        C = spheres[side][:, :3]
        # distance of (centre - r n_i) to P_i, minimised over the profile samples i
        d = np.min(np.linalg.norm(C[:, None, :] - 3e-3 * N[None] - P[None], axis=2), axis=1)
        assert d.max() < 0.1e-3  # 0.25° trace samples, spheres resampled every 1 mm of arc


def test_committed_trace_residuals_below_tolerance():
    rows = list(csv.DictReader(open(LEN / "constraint_based/mechanism_path.csv")))
    res = np.array([float(r["max_abs_residual_mm"]) for r in rows]) * 1e-3
    assert len(res) == 91 and res.max() < TRACE_TOL_M


def test_five_link_pacl_mechanism_traces_with_tiny_residuals():
    """4 thesis links + pACL: a 1-DOF mechanism through 0-90° (solved, not minimised)."""
    m = cm.build_mechanism("thesis_4link", "pACL")
    path = cm.solve(m, 90.0, 2.0)
    assert np.abs(path.residuals).max() < TRACE_TOL_M
    assert path.sigma_min.min() > 1e-3  # never near locking


def test_five_link_ppcl_locks_with_a_clear_error():
    with pytest.raises(KneeDrakeError, match=r"locks at flexion 7\d\.\d+ deg.*pPCL"):
        cm.solve(cm.build_mechanism("thesis_4link", "pPCL"), 90.0, 2.0)


def test_surface_contact_mechanism_locks_near_extension():
    """Alternative 1 (3 links + Table 3.1 points on the real femoral surface) has no motion: a
    clear error at ~0.5° (finding, constraint_based/README.md). Builds the distance grid (~20 s,
    cached in /tmp) the first time."""
    m = cm.build_mechanism("surface_contact")
    # the 0° pose satisfies every constraint (the contacts are offset to their 0° distance)
    assert np.abs(mech.residuals(m.constraints, np.zeros(6))).max() < 1e-12
    with pytest.raises(KneeDrakeError, match=r"locks at flexion 0\.\d+ deg.*medial_contact"):
        cm.solve(m, 10.0, 1.0)


def test_constraint_trace_experiment_reports_locking_as_knee_drake_error():
    from knee_drake.experiments import get_experiment
    from knee_drake.app.scenarios import load_and_validate

    sc = load_and_validate(ROOT / "scenarios/constraint_trace.yaml",
                           ["constraint.fifth_link=pPCL", "constraint.step_deg=2", "output.plots=false"])
    with pytest.raises(KneeDrakeError, match="locks"):
        get_experiment("constraint_trace")(sc)


def test_bad_constraint_keys_are_rejected():
    from knee_drake.app.scenarios import load_and_validate

    with pytest.raises(KneeDrakeError, match="constraint.fifth_link"):
        load_and_validate(ROOT / "scenarios/constraint_trace.yaml", ["constraint.fifth_link=LCL"])
    with pytest.raises(KneeDrakeError, match="constraint.reference"):
        load_and_validate(ROOT / "scenarios/constraint_trace.yaml", ["constraint.reference=circle"])
    with pytest.raises(KneeDrakeError, match="knee.constraint_reference"):
        load_and_validate(ROOT / "scenarios/passive_flexion_constraint.yaml", ["knee.constraint_reference=circle"])


@pytest.fixture(scope="module")
def comparison():
    from knee_drake.experiments import get_experiment
    from knee_drake.app.scenarios import load_and_validate

    sc = load_and_validate(ROOT / "scenarios/constraint_comparison.yaml",
                           ["comparison.articular=[constraint_based]", "output.plots=false"])
    return get_experiment("model_comparison")(sc).summary["models"]["constraint_based"]


def test_derived_model_runs_to_90_without_locking(comparison):
    assert comparison["reached_flexion_deg"] > 89.0
    # a chain of 1 mm spheres: only 1-2 spheres per compartment touch at once, so point contact
    # does not multiply the load (the sum balances the leg; see the README)
    ts = comparison["touching_spheres"]
    assert 1 <= ts["max_medial"] <= 3 and ts["max_lateral"] <= 3


def test_derived_model_keeps_the_constraining_fibres_within_5pct(comparison):
    """Thesis acceptance point (±5 % of each link length along the derived model's motion, 0–90°),
    on the shipped default: envelope condyles and the link bundles on the link lines (slack = link
    length). Measured: aACL 0.966–1.020, aPCL 1.009–1.035, aMCL 0.996–1.006, dMCL 0.985–1.022."""
    assert comparison["condyle_method"] == "envelope"  # the shipped default of constraint_comparison
    assert comparison["constraint_bundles"] == "link_line"
    fib = comparison["isometric_fibres"]
    assert set(fib) == {"aACL", "aPCL", "aMCL", "dMCL"}
    assert all(v["within_5pct"] for v in fib.values()), fib


def test_envelope_derived_model_follows_its_trace_closer_than_table_3_1(comparison):
    """Measured reason for the default (README): with envelope condyles the derived model stays
    within 3.5° IR / 4 mm of its traced path (1.4° / 2.1 mm with the link-line bundles; 2.9° /
    3.6 mm with the Lenhart ones); the Table 3.1 chain of the same path cut 5.7 mm into the plateau
    and gave 11.9° / 7 mm and 6-11 % stretch."""
    d = comparison["derived_vs_trace"]
    assert d["internal_rotation_deg"]["max_abs_diff"] < 3.5
    assert max(d[k]["max_abs_diff"] for k in ("ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm")) < 4.0
    fib = comparison["isometric_fibres"]
    assert all(fib[k]["within_5pct"] for k in ("aPCL", "aMCL", "dMCL"))
    # contact falls from its 0° maximum (thesis: 205 N at 0°, decreasing)
    assert comparison["max_contact_at_deg"] <= 5.0 and comparison["max_contact_N"] < 300.0


def test_beyond_60deg_the_leg_weight_pulls_the_traced_pose_apart_and_the_acl_bundle_is_slack():
    """Measured cause of the aACL stretch with ``knee.constraint_bundles: lenhart`` (README, "Why
    the aACL link stretches"): along the traced mechanism path the 12 Lenhart bundles plus the
    supine leg's weight (femur horizontal, gravity = femur posterior, the derived SDF's tibia mass)
    press the tibia onto the plateaus at 0° but pull it off them from 60° on, so no condyle shape
    can carry load there and the tibia hangs on the bundles; the Lenhart aACL mean bundle is 5-8 %
    below its slack length at the traced pose, so the tibia drops until it is taut, and the aACL
    link (rigid in the mechanism) stretches by that (hence ``link_line``, the default)."""
    import xml.etree.ElementTree as ET

    from knee_drake.data.anatomy import load_anatomy
    from knee_drake.experiments.model_comparison import mechanism_path_table
    from knee_drake.model.ligament_resolve import resolve_ligaments
    from knee_drake.app.scenarios import load_and_validate

    sc = load_and_validate(ROOT / "scenarios/constraint_comparison.yaml", [])
    bundles = resolve_ligaments(load_anatomy(sc.knee.anatomy), sc.knee.ligaments).bundles  # the Lenhart bundles
    tibia = [lk for lk in ET.parse(LEN / "knee_constraint_based_envelope.sdf").iter("link") if lk.get("name") == "tibia"][0]
    weight_N = float(tibia.find("inertial/mass").text) * 9.81
    pl = cm.plateaus("lenhart2015")
    n = pl["medial"].normal_tibia + pl["lateral"].normal_tibia
    n /= np.linalg.norm(n)
    tr = mechanism_path_table("lenhart2015")
    net, acl_strain = {}, {}
    for f in (0, 60, 70, 80, 90):
        i = int(np.argmin(np.abs(tr["flexion_deg"] - f)))
        q = np.radians([tr["flexion_deg"][i], tr["adduction_deg"][i], tr["internal_rotation_deg"][i], 0, 0, 0])
        q[3:] = [tr[c][i] * 1e-3 for c in ("tx_mm", "ty_mm", "tz_mm")]
        R, t = mech.pose(q)
        force_T = R.T @ np.array([-weight_N, 0.0, 0.0])  # gravity on the tibia, tibia frame
        for b in bundles:
            d = b.p_a_m - (R @ b.p_b_m + t)
            L = float(np.linalg.norm(d))
            force_T = force_T + float(b.force(L)) * (R.T @ d) / L
            if b.name == "aACL":
                acl_strain[f] = L / b.slack_length_m - 1
        net[f] = float(force_T @ n)  # > 0: pressed onto the plateaus (contact can carry it)
    assert net[0] > 100.0  # 192 N: the ligaments preload the joint at 0° (contact 190 N in the run)
    assert all(net[f] < -10.0 for f in (60, 70, 80, 90)), net  # -17 / -17 / -23 / -36 N
    assert all(acl_strain[f] < -0.05 for f in (60, 70, 80)), acl_strain  # -7.8 / -6.7 / -5.2 %


def test_with_the_lenhart_link_bundles_the_acl_link_stretches_beyond_5pct():
    """Why ``knee.constraint_bundles: link_line`` is the default (README): with the Lenhart mean
    bundles in place of the links (``lenhart``; the aACL 11 % slack at 0°, other attachments) the
    tibia, pulled off the plateaus by the leg's weight beyond ~55°, drops until the slack aACL is
    taut, and the aACL link stretches to ~1.08 (the other three stay within ±5 %)."""
    from knee_drake.experiments import get_experiment
    from knee_drake.app.scenarios import load_and_validate

    sc = load_and_validate(ROOT / "scenarios/constraint_comparison.yaml",
                           ["comparison.articular=[constraint_based]", "output.plots=false",
                            "knee.constraint_bundles=lenhart"])
    m = get_experiment("model_comparison")(sc).summary["models"]["constraint_based"]
    assert m["constraint_bundles"] == "lenhart"
    fib = m["isometric_fibres"]
    assert fib["aACL"]["max_relative_length"] > 1.06, fib  # 1.080
    assert all(fib[k]["within_5pct"] for k in ("aPCL", "aMCL", "dMCL")), fib


def test_link_line_bundles_sit_on_the_links_with_slack_equal_to_the_link_length():
    from knee_drake.data.anatomy import load_anatomy

    bundles = anatomy_bundles(load_anatomy("lenhart2015"))
    moved = {b.name: b for b in cm.link_line_bundles(bundles)}
    for lk in cm.load_links(cm.LINKS["thesis_4link"], "lenhart2015"):
        b, orig = moved[lk.name], {x.name: x for x in bundles}[lk.name]
        assert np.allclose(b.p_a_m, lk.p_femur_m) and np.allclose(b.p_b_m, lk.p_tibia_m)
        assert b.slack_length_m == pytest.approx(lk.length_m)
        assert b.linear_stiffness_N_per_strain == pytest.approx(orig.linear_stiffness_N_per_strain)
        assert b.force(lk.length_m) == 0.0 and b.force(1.02 * lk.length_m) > 0.0
    assert moved["LCL"] == {x.name: x for x in bundles}["LCL"]  # bundles that are no link stay
    with pytest.raises(KneeDrakeError, match="knee.constraint_bundles"):
        cm.link_line_bundles([b for b in bundles if b.name != "aACL"])


def test_constraint_bundles_option_is_validated():
    from knee_drake.app.scenarios import load_and_validate

    with pytest.raises(KneeDrakeError, match="knee.constraint_bundles: must be one of link_line, lenhart"):
        load_and_validate(ROOT / "scenarios/constraint_comparison.yaml", ["knee.constraint_bundles=rods"])
