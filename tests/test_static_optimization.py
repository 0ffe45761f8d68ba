"""Static optimization (knee_drake.model.static_optimization) on cases with a known answer."""

from __future__ import annotations

import numpy as np
import pytest

from knee_drake.errors import KneeDrakeError
from knee_drake.model.static_optimization import StaticOptimizer

R = np.array([[0.05, 0.03]])   # m: two flexors of one joint
FA = np.array([1000.0, 2000.0])  # N at full activation


@pytest.mark.parametrize("solver", ["daqp", "osqp"])
def test_two_muscles_one_joint_lagrange(solver):
    """min a1² + a2² s.t. c1 a1 + c2 a2 = τ (c_i = r_i F_i): a_i = τ c_i / (c1² + c2²)."""
    so = StaticOptimizer(2, 1, reserve_torque_Nm=1.0, reserve_weight=1e8, solver=solver)
    c = R[0] * FA
    tau = 30.0
    res = so.solve(R, FA, np.zeros(2), [tau])
    assert res.success
    tol = 1e-6 if solver == "daqp" else 1e-3
    np.testing.assert_allclose(res.activation, tau * c / (c @ c), atol=tol)
    assert R[0] @ res.muscle_force_N == pytest.approx(tau, rel=tol)


def test_reserve_share_analytic():
    """With reserve torque T and weight w: a_i = λ c_i, ρ = λ T / w, λ = τ / (c·c + T²/w)."""
    T, w = 10.0, 4.0
    so = StaticOptimizer(2, 1, reserve_torque_Nm=T, reserve_weight=w)
    c = R[0] * FA
    tau = 30.0
    lam = tau / (c @ c + T * T / w)
    res = so.solve(R, FA, np.zeros(2), [tau])
    np.testing.assert_allclose(res.activation, lam * c, atol=1e-9)
    assert res.reserve[0] == pytest.approx(lam * T / w, rel=1e-7)
    assert res.reserve_torque_Nm[0] == pytest.approx(lam * T * T / w, rel=1e-7)


def test_activation_bound_active():
    """τ beyond what the unconstrained optimum can give with a2 ≤ 1: a2 saturates at 1, a1 makes up
    the rest (KKT: a1 = (τ - c2) / c1 while ≤ 1)."""
    so = StaticOptimizer(2, 1, reserve_torque_Nm=1.0, reserve_weight=1e8)
    c = R[0] * FA  # 50, 60 N·m
    tau = 105.0  # unconstrained optimum a = τ c / (c·c) would give a2 = 1.033: saturates
    res = so.solve(R, FA, np.zeros(2), [tau])
    assert res.activation[1] == pytest.approx(1.0, abs=1e-7)
    assert res.activation[0] == pytest.approx((tau - c[1]) / c[0], abs=1e-6)


def test_signs_antagonist_and_passive():
    """An extension moment recruits the extensor only; passive force counts towards the moment; a
    twice stronger muscle needs half the activation (units)."""
    Rj = np.array([[0.04, -0.03]])  # flexor, extensor
    Fa = np.array([1000.0, 1000.0])
    so = StaticOptimizer(2, 1, reserve_torque_Nm=1.0, reserve_weight=1e8)
    res = so.solve(Rj, Fa, np.zeros(2), [-15.0])
    assert res.activation[0] == pytest.approx(0.0, abs=1e-7)
    assert res.activation[1] == pytest.approx(15.0 / 30.0, abs=1e-7)
    res_p = so.solve(Rj, Fa, np.array([0.0, 100.0]), [-15.0])  # 3 N·m of it passive
    assert res_p.activation[1] == pytest.approx(12.0 / 30.0, abs=1e-7)
    res2 = so.solve(Rj, 2 * Fa, np.zeros(2), [-15.0])
    assert res2.activation[1] == pytest.approx(0.5 * res.activation[1], rel=1e-7)


def test_infeasible_goes_to_reserves():
    so = StaticOptimizer(2, 1, reserve_torque_Nm=1.0, reserve_weight=10.0)
    res = so.solve(R, FA, np.zeros(2), [500.0])  # far beyond 110 N·m of capacity
    np.testing.assert_allclose(res.activation, 1.0, atol=1e-7)
    assert res.reserve_torque_Nm[0] == pytest.approx(390.0, rel=1e-6)


def test_bad_input_is_a_user_error():
    with pytest.raises(KneeDrakeError, match="solver"):
        StaticOptimizer(2, 1, solver="gurobi")
    with pytest.raises(KneeDrakeError, match="reserve_weight"):
        StaticOptimizer(2, 1, reserve_weight=0.0)
    so = StaticOptimizer(2, 1)
    with pytest.raises(KneeDrakeError, match="finite"):
        so.solve(R, FA, np.zeros(2), [np.nan])


# --- subject01: our static optimization on OpenSim's geometry and inverse dynamics ------------------

import csv  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import tempfile  # noqa: E402
from pathlib import Path  # noqa: E402

from opensim_python import osim_python  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
REFS = REPO / "tests" / "references"
sys.path.insert(0, str(REPO / "benchmarks"))


@pytest.fixture(scope="module")
def subject01():
    from static_optimization_subject01 import run_ours

    inp = json.loads((REFS / "so_subject01_inputs.json").read_text())
    return inp, run_ours(inp)


def test_subject01_moments_balanced_with_small_reserves(subject01):
    inp, ours = subject01
    assert len(ours["time"]) == 73 and len(ours["names"]) == 54
    assert ours["residual"].max() < 1e-6
    for c in ("hip_flexion_r", "knee_angle_r", "ankle_angle_r"):
        j = ours["coords"].index(c)
        peak_moment = np.max(np.abs(inp["tau"][c]))
        assert np.abs(ours["reserve"][:, j]).max() < 0.05 * peak_moment, c
    assert np.all(ours["activation"] >= -1e-9) and np.all(ours["activation"] <= 1 + 1e-9)


def test_subject01_forces_match_committed_run(subject01):
    _, ours = subject01
    with (REFS / "so_subject01_ours.csv").open() as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("#")))
    ix = {n: k for k, n in enumerate(ours["names"])}
    for i, r in enumerate(rows):
        for n in ("vas_int_r", "rect_fem_r", "med_gas_r", "bifemlh_r", "soleus_r"):
            assert ours["force"][i, ix[n]] == pytest.approx(float(r[f"{n}_N"]), abs=0.5), (r["time_s"], n)


@pytest.mark.skipif(osim_python() is None, reason="opensim not importable here and no KNEE_DRAKE_OSIM_PYTHON "
                    "(or /work/osim_venv) with it: the knee reaction needs OpenSim's JointReaction")
@pytest.mark.skipif(not Path("/work/shared/data/subject01_walk").is_dir(), reason="shared subject01 data not present")
def test_subject01_knee_reaction_peaks_within_10_percent_of_opensim(subject01):
    from static_optimization_subject01 import MASS_KG, G, peaks, write_forces_sto

    _, ours = subject01
    with tempfile.TemporaryDirectory() as tmp:
        sto, out = Path(tmp) / "ours_force.sto", Path(tmp) / "jr.json"
        write_forces_sto(sto, ours["time"], ours["names"] + [f"reserve_{c}" for c in ours["coords"]],
                         np.hstack([ours["force"], ours["reserve"]]))
        subprocess.run([osim_python(), str(REPO / "benchmarks" / "static_optimization_subject01.py"), "--osim-jr",
                        str(sto), str(out)], check=True, capture_output=True, cwd=tmp)
        j = json.loads(out.read_text())
    mag = np.linalg.norm(np.array(j["F"]), axis=1) / (MASS_KG * G)
    with (REFS / "opensim_so_subject01.csv").open() as f:
        ref = list(csv.DictReader(line for line in f if not line.startswith("#")))
    rt = np.array([float(r["time_s"]) for r in ref])
    stance = np.array([float(r["right_grf_vy_N"]) for r in ref]) > 20.0
    (o1, _), (o2, _) = peaks(rt, np.array([float(r["knee_reaction_BW"]) for r in ref]), stance)
    (u1, _), (u2, _) = peaks(rt, np.interp(rt, np.array(j["time"]), mag), stance)
    assert u1 == pytest.approx(o1, rel=0.10) and u2 == pytest.approx(o2, rel=0.10)
