"""Hill-type muscle law (knee_drake.laws.muscle): curve landmarks, rigid-tendon geometry, the
elastic tendon's equilibrium."""

from __future__ import annotations

import numpy as np
import pytest

from knee_drake.errors import KneeDrakeError
from knee_drake.laws import muscle as ml
from knee_drake.model.lenhart_leg import load_leg_data


def _params(name):
    return ml.MuscleParams.from_record(next(m for m in load_leg_data()["muscles"] if m["name"] == name))


def test_curve_landmarks():
    assert ml.active_force_length(1.0) == pytest.approx(1.0, abs=1e-12)
    assert ml.active_force_length(0.3) < 0.02 and ml.active_force_length(1.9) < 0.05
    lf = np.linspace(0.5, 1.6, 111)
    assert abs(lf[np.argmax(ml.active_force_length(lf))] - 1.0) < 0.06  # peak at optimal length
    assert ml.passive_force_length(1.0) < 0.02 and ml.passive_force_length(1.6) == pytest.approx(1.0, abs=1e-12)
    assert ml.passive_force_length(0.2) == pytest.approx(0.0, abs=1e-12)
    assert np.all(np.diff(ml.passive_force_length(np.linspace(0.2, 1.8, 50))) > 0)
    assert ml.force_velocity(0.0) == pytest.approx(1.0, abs=1e-12)
    assert ml.force_velocity(-1.0) == pytest.approx(0.0, abs=1e-9)
    assert 1.7 < ml.force_velocity(1.0) < 1.9
    v = np.linspace(-1, 1, 41)
    assert np.all(np.diff(ml.force_velocity(v)) > 0)  # shortening faster -> less force
    assert ml.tendon_force_strain(0.0) == pytest.approx(0.0, abs=1e-12)
    assert ml.tendon_force_strain(ml.TENDON_STRAIN_AT_FMAX) == pytest.approx(1.0, abs=1e-12)
    assert ml.tendon_force_strain(-0.01) == 0.0


def test_rigid_tendon_geometry_and_units():
    p = _params("soleus_r")
    # musculotendon length putting the fibre at optimal length
    along = p.optimal_fiber_length_m * np.cos(p.pennation_angle_at_optimal_rad)
    ln, vn, cos_a = ml.rigid_tendon_state(p, p.tendon_slack_length_m + along, 0.0)
    assert ln == pytest.approx(1.0, rel=1e-12)
    assert cos_a == pytest.approx(np.cos(p.pennation_angle_at_optimal_rad), rel=1e-12)
    F = ml.rigid_tendon_force(p, 1.0, p.tendon_slack_length_m + along)
    assert F == pytest.approx(p.max_isometric_force_N * (1.0 + ml.passive_force_length(1.0)) * cos_a, rel=1e-12)
    # shortening at the max speed along the fibre gives no active force
    v_mt = -p.max_contraction_velocity_per_s * p.optimal_fiber_length_m / cos_a
    ln2, vn2, _ = ml.rigid_tendon_state(p, p.tendon_slack_length_m + along, v_mt)
    assert vn2 == pytest.approx(-1.0, rel=1e-12)
    assert ml.rigid_tendon_force(p, 1.0, p.tendon_slack_length_m + along, v_mt) == pytest.approx(
        p.max_isometric_force_N * ml.passive_force_length(1.0) * cos_a, rel=1e-9)
    assert ml.rigid_tendon_force(p, 0.0, p.tendon_slack_length_m + along) < 0.02 * p.max_isometric_force_N


def test_elastic_tendon_equilibrium():
    p = _params("gasmed_r")
    along = p.optimal_fiber_length_m * np.cos(p.pennation_angle_at_optimal_rad)
    for lmt in (p.tendon_slack_length_m + 0.5 * along, p.tendon_slack_length_m + along,
                p.tendon_slack_length_m + 1.3 * along):
        lm = ml.equilibrium_fiber_length(p, 1.0, lmt)
        assert abs(ml._fiber_residual(p, 1.0, lmt, lm)) < 1e-6
        F = ml.elastic_tendon_force(p, 1.0, lmt)
        # the tendon stretches, so the fibre is shorter than with a rigid tendon and the tendon force
        # is the fibre's force along it
        ln_rigid = ml.rigid_tendon_state(p, lmt)[0]
        assert lm / p.optimal_fiber_length_m < ln_rigid
        assert 0.0 < F < p.max_isometric_force_N * 1.5
    # slack musculotendon: no force
    assert ml.elastic_tendon_force(p, 1.0, 0.9 * p.tendon_slack_length_m) == pytest.approx(0.0, abs=1e-6)


def test_bad_parameters_are_user_errors():
    with pytest.raises(KneeDrakeError, match="optimal_fiber_length_m"):
        ml.MuscleParams("x", 100.0, 0.0, 0.2, 0.1)
    with pytest.raises(KneeDrakeError, match="pennation_angle_at_optimal_rad"):
        ml.MuscleParams("x", 100.0, 0.1, 0.2, 2.0)
