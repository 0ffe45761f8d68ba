"""knee_drake.model.jam_profiles: OpenSim-JAM's pchip input curves (the passive-flexion and
anterior-laxity examples) against JAM's own .sto files (when the mirror is present) and against
the analytic shape: endpoints, monotone, zero slopes at the held knots, MATLAB's three-point end
slope, value and slope continuous; the repeated-knot rule (settle 0) and the jump error."""

import numpy as np
import pytest

from knee_drake.data import jam_release
from knee_drake.errors import KneeDrakeError
from knee_drake.model.jam_profiles import JAM_SAMPLE_S, constant_rate_pieces, jam_pchip, jam_pchip_samples
from jam_mirror import needs_mirror  # noqa: E402

LAXITY = "opensim-jam-release/examples/anterior_laxity/inputs"
#: generate_anterior_laxity_input_files.m's phase ends (s): settle, flex, settle, force.
LAXITY_TIMES = [0.0, 0.5, 1.5, 2.0, 3.0]


def _hermite(t, settle, sweep, target):
    """The passive-flexion curve written out: MATLAB's pchip through (0, 0), (settle, 0),
    (settle + sweep, target) is one cubic Hermite piece with slope 0 at settle (the secants 0 and
    target/sweep: no sign change -> 0 when one is 0) and the three-point end slope
    (2 sweep + settle) d / (settle + sweep), d = target/sweep (< 2 d: MATLAB's 3 d limit never acts)."""
    d = target / sweep
    m1 = (2.0 * sweep + settle) * d / (settle + sweep)
    s = np.clip((np.asarray(t, float) - settle) / sweep, 0.0, 1.0)
    return (3.0 * s**2 - 2.0 * s**3) * target + (s**3 - s**2) * sweep * m1


@needs_mirror
def test_passive_flexion_samples_are_jams_file():
    inp = jam_release.read_sto(jam_release.PASSIVE_FLEXION_INPUT)
    k = np.array(jam_pchip_samples([0.0, 0.5, 2.5], [0.0, 0.0, 90.0]))
    np.testing.assert_allclose(k[:, 0], inp.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(k[:, 1], inp["knee_flex_r"], rtol=0, atol=1e-12)


@needs_mirror
@pytest.mark.parametrize("name, col, values", [
    ("prescribed_coordinates.sto", "knee_flex_r", [0, 0, 25, 25, 25]),
    ("prescribed_coordinates.sto", "hip_flex_r", [0, 0, 25, 25, 25]),
    ("external_loads.sto", "tibia_proximal_r_force_vx", [0, 0, 0, 0, 100])])
def test_anterior_laxity_samples_are_jams_files(name, col, values):
    table = jam_release.read_sto(f"{LAXITY}/{name}")
    k = np.array(jam_pchip_samples(LAXITY_TIMES, values))
    np.testing.assert_allclose(k[:, 0], table.time, rtol=0, atol=1e-12)
    np.testing.assert_allclose(k[:, 1], table.column(col), rtol=0, atol=1e-12)


@pytest.mark.parametrize("settle, sweep, target", [(0.5, 2.0, 90.0), (0.2, 0.125, 5.0), (1.0, 3.0, 60.0), (0.1, 2.0, -10.0)])
def test_three_knot_curve_is_the_hermite_piece(settle, sweep, target):
    t = np.linspace(-0.1, settle + sweep + 0.1, 801)
    np.testing.assert_allclose(jam_pchip([0.0, settle, settle + sweep], [0.0, 0.0, target], t),
                               _hermite(t, settle, sweep, target), rtol=0, atol=1e-12 * abs(target))


def test_shape_endpoints_monotone_slopes_continuity():
    h = 1e-7
    for times, values in ((LAXITY_TIMES, [0, 0, 25, 25, 25]), (LAXITY_TIMES, [0, 0, 0, 0, 100]), ([0, 0.5, 2.5], [0, 0, 90])):
        f = lambda t: jam_pchip(times, values, t)  # noqa: E731
        t = np.linspace(times[0], times[-1], 30001)
        q = f(t)
        assert q[0] == values[0] and q[-1] == values[-1]
        assert np.all(np.diff(q) >= -1e-12), "a monotone data set gives a monotone curve"
        assert q.min() >= min(values) - 1e-12 and q.max() <= max(values) + 1e-12, "no overshoot"
        for tk, vk in zip(times[1:-1], values[1:-1]):
            left, right = (f(tk) - f(tk - h)) / h, (f(tk + h) - f(tk)) / h
            assert float(f(tk)) == pytest.approx(vk, abs=1e-12)  # through the knot
            assert float(f(tk - 1e-12)) == pytest.approx(float(f(tk + 1e-12)), abs=1e-9)  # continuous value
            assert left == pytest.approx(right, abs=1e-4 * max(1.0, abs(left)))  # continuous slope
        # the held phases' knots: slope 0 (a hold next to a ramp: the secants are 0 and not 0)
        for k in range(1, len(times) - 1):
            if values[k - 1] == values[k] or values[k] == values[k + 1]:
                assert abs(float(f(times[k] + h) - f(times[k])) / h) < 1e-4
    # where the curve ends on its ramp, MATLAB's three-point end slope: JAM's passive flexion 81°/s
    # (1.8x the mean 45°/s), the anterior force (2 h1 + h0) d1 / (h0 + h1) = 2.5 / 1.5 x 100 N/s
    assert float(jam_pchip([0, 0.5, 2.5], [0, 0, 90], 2.5) - jam_pchip([0, 0.5, 2.5], [0, 0, 90], 2.5 - h)) / h == \
        pytest.approx(81.0, abs=1e-4)
    assert float(jam_pchip(LAXITY_TIMES, [0, 0, 0, 0, 100], 3.0) - jam_pchip(LAXITY_TIMES, [0, 0, 0, 0, 100], 3.0 - h)) / h \
        == pytest.approx(2.5 / 1.5 * 100.0, abs=1e-3)
    # held outside the knots
    assert jam_pchip([0, 0.5, 2.5], [0, 0, 90], [-1.0, 3.0]).tolist() == [0.0, 90.0]


def test_samples_and_pieces():
    s = jam_pchip_samples([0.0, 0.5, 2.5], [0.0, 0.0, 90.0])
    assert len(s) == 251 and s[50] == (0.5, 0.0) and s[-1] == (2.5, 90.0)
    assert np.allclose(np.diff([t for t, _ in s]), JAM_SAMPLE_S, rtol=0, atol=1e-12)
    # an interval that is no multiple of 10 ms: equal pieces, the knots are samples
    s = jam_pchip_samples([0.0, 0.2, 0.325], [0.0, 0.0, 5.0])
    t = np.array([x for x, _ in s])
    assert len(s) == 33 and t[20] == 0.2 and t[-1] == 0.325
    np.testing.assert_allclose(np.diff(t[20:]), 0.125 / 12, rtol=0, atol=1e-12)  # times to 1e-12 s
    pieces = constant_rate_pieces(s, 0.2, 0.325)
    assert len(pieces) == 12 and pieces[-1][0] == 0.325 and pieces[-1][3] == 5.0 and pieces[0][1] == 0.0
    for (ta, qa, rate, qb), (tb, qb2) in zip(pieces, s[21:]):
        assert (ta, qb) == (tb, qb2)
    # the chords stay within 1e-3° of JAM's 0->90° in 2 s cubic
    tt = np.linspace(0.5, 2.5, 4001)
    knots = jam_pchip_samples([0.0, 0.5, 2.5], [0.0, 0.0, 90.0])
    assert np.max(np.abs(np.interp(tt, *zip(*knots)) - jam_pchip([0.0, 0.5, 2.5], [0.0, 0.0, 90.0], tt))) < 1e-3


def test_repeated_knot_is_one_knot():
    # passive flexion with settle 0: the two-knot pchip, a straight ramp at the mean rate
    t = np.linspace(0.0, 2.0, 101)
    np.testing.assert_allclose(jam_pchip([0.0, 0.0, 2.0], [0.0, 0.0, 90.0], t), 45.0 * t, rtol=0, atol=1e-12)
    s = jam_pchip_samples([0.0, 0.0, 2.0], [0.0, 0.0, 90.0])
    assert len(s) == 201 and s[0] == (0.0, 0.0) and s[-1] == (2.0, 90.0)
    # a drawer at 0° flexion: the zero-length flexion phase drops out of the force curve
    np.testing.assert_allclose(jam_pchip([0, 0.5, 0.5, 1.0, 2.0], [0, 0, 0, 0, 100], t),
                               jam_pchip([0, 0.5, 1.0, 2.0], [0, 0, 0, 100], t), rtol=0, atol=0)
    assert jam_pchip_samples([1.0, 1.0], [3.0, 3.0]) == [(1.0, 3.0)]


def test_bad_knots_name_the_field():
    with pytest.raises(KneeDrakeError, match=r"drawer.hip_ramp: two values at t = 0.5 s \(0 and 25\)"):
        jam_pchip_samples([0.0, 0.5, 0.5, 1.0], [0.0, 0.0, 25.0, 25.0], name="drawer.hip_ramp")
    with pytest.raises(KneeDrakeError, match="x: the knot times must not decrease"):
        jam_pchip([0.0, 1.0, 0.5], [0.0, 1.0, 2.0], 0.3, name="x")
    with pytest.raises(KneeDrakeError, match="x: needs as many values as times"):
        jam_pchip([0.0, 1.0], [0.0], 0.3, name="x")
