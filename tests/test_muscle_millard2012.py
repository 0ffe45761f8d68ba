"""Millard 2012 muscle curves (knee_drake.laws.muscle_millard2012) against OpenSim 4.6's
FiberForceLengthCurve / ActiveForceLengthCurve / ForceVelocityCurve as lenhart2015.osim uses them:
the committed table tests/references/millard2012_curves_opensim.csv (tools/millard2012_opensim_table.py),
and live OpenSim when an interpreter with it is available; landmarks of the curves; the curve option."""

from __future__ import annotations

import subprocess
import tempfile
from pathlib import Path

import numpy as np
import pytest
from opensim_python import osim_python

from knee_drake.config.passive_flexion import MUSCLE_CURVES
from knee_drake.errors import KneeDrakeError
from knee_drake.laws import muscle as M
from knee_drake.laws.muscle_millard2012 import (millard_active_force_length, millard_force_velocity,
                                                millard_passive_force_length)

REPO = Path(__file__).resolve().parents[1]
TABLE = REPO / "tests/references/millard2012_curves_opensim.csv"
TOOL = REPO / "tools/millard2012_opensim_table.py"


def _read(path):
    a = np.loadtxt(path, delimiter=",", skiprows=2)
    return a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4]


def _check(path):
    x, fa, fp, v, fv = _read(path)
    assert len(x) > 300 and fa.max() == pytest.approx(1.0, abs=1e-3) and fp.max() > 1.5 and fv.max() == 1.4
    for ours, ref in ((millard_active_force_length(x), fa), (millard_passive_force_length(x), fp),
                      (millard_force_velocity(v), fv)):
        assert np.max(np.abs(ours - ref)) < 1e-6, np.max(np.abs(ours - ref))


def test_curves_equal_opensims_committed_table():
    _check(TABLE)


@pytest.mark.skipif(osim_python() is None, reason="opensim not importable here and no KNEE_DRAKE_OSIM_PYTHON "
                    "(or /work/osim_venv) with it: compared against the committed table only")
def test_curves_equal_live_opensim():
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "table.csv"
        subprocess.run([osim_python(), str(TOOL), str(out)], check=True, capture_output=True, cwd=tmp)
        _check(out)


def test_landmarks_and_the_passive_force_at_optimal_length():
    """Millard's passive curve is zero up to optimal length (De Groote's is 0.018 there: the reason for
    the option, docs/muscles.md); 1 at 1.7; the active curve 1 at 1, 0 outside its domain; f_V 0 at
    full shortening speed, 1 isometric, 1.4 lengthening at max speed and beyond."""
    assert millard_passive_force_length([0.5, 1.0]).tolist() == [0.0, 0.0]
    assert M.passive_force_length(1.0) == pytest.approx(0.018, abs=1e-3)
    assert millard_passive_force_length(1.7) == pytest.approx(1.0, abs=1e-12)
    assert millard_passive_force_length(1.8) == pytest.approx(1.0 + 0.1 * 2.0 / 0.7, abs=1e-12)  # linear beyond
    assert millard_active_force_length(1.0) == pytest.approx(1.0, abs=1e-12)
    assert millard_active_force_length([0.4, 1.9]).tolist() == [0.0, 0.0]
    assert millard_force_velocity([-1.5, -1.0, 0.0, 1.0, 2.0]) == pytest.approx([0.0, 0.0, 1.0, 1.4, 1.4], abs=1e-12)
    x = np.linspace(1.0, 2.0, 201)
    assert np.all(np.diff(millard_passive_force_length(x)) >= 0.0)
    assert np.all(np.diff(millard_force_velocity(np.linspace(-1, 1, 201))) > 0.0)


def test_the_compiled_law_equals_the_numpy_law():
    """The kernel's law (rigid_tendon_force_arrays, compiled) equals rigid_tendon_force per muscle, both
    curve sets, to round-off."""
    from numba import njit

    law = njit(M.rigid_tendon_force_arrays)
    rng = np.random.default_rng(5)
    n = 50
    fm, lo, lts, al, vm = (rng.uniform(200, 2000, n), rng.uniform(0.05, 0.12, n), rng.uniform(0.05, 0.3, n),
                           rng.uniform(0, 0.3, n), np.full(n, 10.0))
    a, L, V = rng.uniform(0, 1, n), lts + lo * rng.uniform(0.3, 2.0, n), rng.uniform(-1.2, 1.2, n)
    for cid, curves in enumerate(M.CURVES):
        got = law(fm, lo, lts, al, vm, a, L, V, cid)
        ref = [float(M.rigid_tendon_force(M.MuscleParams("m", fm[i], lo[i], lts[i], al[i], vm[i], curves), a[i], L[i],
                                          V[i])) for i in range(n)]
        assert np.max(np.abs(got - ref)) < 1e-9 * np.max(np.abs(ref))
    assert np.max(np.abs(law(fm, lo, lts, al, vm, a, L, V, 1) - law(fm, lo, lts, al, vm, a, L, V, 0))) > 10.0


def test_the_option_names_and_unknown_values():
    assert MUSCLE_CURVES == M.CURVES
    with pytest.raises(KneeDrakeError, match="muscle m: curves: unknown muscle curves 'hill'"):
        M.MuscleParams("m", 1.0, 0.1, 0.1, 0.0, 10.0, "hill")
    with pytest.raises(KneeDrakeError, match="curves: unknown muscle curves 'x'"):
        M.active_force_length(1.0, "x")
    p = [M.MuscleParams("a", 1.0, 0.1, 0.1, 0.0), M.MuscleParams("b", 1.0, 0.1, 0.1, 0.0, curves="millard2012")]
    with pytest.raises(KneeDrakeError, match="one curve set for all muscles"):
        M.MuscleArrays.stack(p)
    assert M.MuscleArrays.stack(p[1:]).curves == "millard2012"


# OpenSim 4.6's FiberForceLengthCurve of vaslat_r in jam-resources' lenhart2015.osim
# (strain_at_one_norm_force 2, the rest default; sdf/lenhart2015/jam_resources_muscle_curves.yaml),
# calcValue at these normalised fibre lengths (read 2026-12-21 with /work/osim_venv).
_JAM_X = (0.95, 1.02, 1.05, 1.1, 1.2, 1.3, 1.5, 1.8, 2.0, 2.5, 3.0, 3.4)
_JAM_FP = (0.0, 7.664514703976801e-05, 0.0017187499999999807, 0.010000000000000009, 0.03003255950541904,
           0.05029398668941745, 0.09302926920802233, 0.17317486399781587, 0.2476788887777801, 0.5361949545013451,
           1.0, 1.4)


def test_a_muscles_own_passive_strain_equals_opensims_curve():
    """strain_at_one_norm_force 2.0 (jam-resources' quadriceps and gastrocnemii): our Millard curve
    equals OpenSim's to 1e-9; the default (0 or 0.7) is the shared .osim's curve; De Groote's
    exponential takes it as its e0 (1 max isometric force at l̃ = 1 + strain)."""
    assert np.allclose(millard_passive_force_length(np.array(_JAM_X), 2.0), _JAM_FP, rtol=0, atol=1e-9)
    x = np.linspace(0.9, 2.5, 33)
    assert np.array_equal(millard_passive_force_length(x, 0.7), millard_passive_force_length(x))
    assert np.array_equal(millard_passive_force_length(x, 0.0), millard_passive_force_length(x))
    assert M.passive_force_length(3.0, "de_groote2016", 2.0) == pytest.approx(1.0, abs=1e-12)
    assert M.passive_force_length(1.6, "de_groote2016") == pytest.approx(1.0, abs=1e-12)
    assert np.all(M.passive_force_length(x[x > 1.0], "de_groote2016", 2.0)
                  < M.passive_force_length(x[x > 1.0], "de_groote2016"))  # softer, never stiffer
    p = M.MuscleParams("m", 1000.0, 0.1, 0.2, 0.1, curves="millard2012", passive_strain_at_one_norm_force=2.0)
    q = M.MuscleParams("m", 1000.0, 0.1, 0.2, 0.1, curves="millard2012")
    lmt = 0.2 + 0.1 * 1.4 * np.cos(0.1)  # fibre well past optimal length: passive force dominates
    assert 0.0 < M.rigid_tendon_force(p, 0.0, lmt) < 0.5 * M.rigid_tendon_force(q, 0.0, lmt)
    with pytest.raises(KneeDrakeError, match="muscle m: passive_strain_at_one_norm_force"):
        M.MuscleParams("m", 1000.0, 0.1, 0.2, 0.1, passive_strain_at_one_norm_force=-1.0)
