"""Health monitors: deliberately broken scenarios trip the right monitor, the CLI exits 3 and
the FAILED run folder keeps the partial time series. Also the ligament strain energy (the
energy monitor's ingredient) and the scenario's ``health:`` section."""

import csv
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from knee_drake.app import cli
from knee_drake.app import scenarios as sc
from knee_drake.errors import KneeDrakeError
from knee_drake.model.ligaments import DEFAULT_EPS1, blankevoort_energy, blankevoort_force
from knee_drake.app.runs import read_status
from knee_drake.build.simulation import (HealthLimits, _health_monitor, build_knee_sim, input_power_is_zero,
                                   knee_energy)

REPO = Path(__file__).resolve().parents[1]
SCENARIO = REPO / "scenarios" / "passive_flexion.yaml"
#: Short runs: a monitor trips within the first 0.05 s; a healthy run is 0.7 s simulated.
SHORT = ["output.plots=false", "passive_flexion.duration_s=0.5", "passive_flexion.settle_time_s=0.2"]
EDITS = "knee.ligaments.edits"


def robustness(request, kind, label):
    """Record a case for the counts printed by tests/conftest.py (tools/robustness_counts.py)."""
    request.node.user_properties.append(("robustness", f"{kind}:{label}"))


def run_cli(tmp_path, *sets, name="run"):
    out = tmp_path / name
    argv = ["run", str(SCENARIO), "--out", str(out)]
    for s in [*SHORT, *sets]:
        argv += ["--set", s]
    return cli.main(argv), out


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], rows[1:]


# --- ligament strain energy ---------------------------------------------------------------


def test_blankevoort_energy_is_the_integral_of_the_force():
    L0, k2 = 0.03, 150e3
    k1 = k2 / (4 * DEFAULT_EPS1 * L0)
    lengths = np.linspace(0.9 * L0, 1.2 * L0, 3001)
    energy = blankevoort_energy(lengths, L0, k1, k2)
    force = blankevoort_force(lengths, L0, k1, k2)
    # dE/dL = F (central differences) and E(L0) = 0, E = 0 when slack
    dE = np.gradient(energy, lengths)
    assert np.allclose(dE[1:-1], force[1:-1], rtol=2e-2, atol=1e-3 * force.max())
    assert np.all(energy[lengths <= L0] == 0.0)
    # trapezoid integral of F up to each length
    cumulative = np.concatenate([[0.0], np.cumsum(0.5 * (force[1:] + force[:-1]) * np.diff(lengths))])
    assert np.allclose(energy, cumulative, rtol=1e-3, atol=1e-5 * energy.max())
    # by hand: toe region K1 s^3/3; continuous at the transition strain 2 eps1
    s = 0.01 * L0
    assert math.isclose(blankevoort_energy(L0 + s, L0, k1, k2), k1 * s**3 / 3)
    t = 2 * DEFAULT_EPS1 * L0
    below, above = blankevoort_energy([L0 + t - 1e-9, L0 + t + 1e-9], L0, k1, k2)
    assert math.isclose(below, above, rel_tol=1e-5)
    assert isinstance(blankevoort_energy(L0, L0, k1, k2), float)


# --- the health: section ------------------------------------------------------------------


def test_health_section_defaults_conversion_and_validation(request):
    s = sc.load_scenario(SCENARIO, ["health.max_penetration_mm=1.5", "health.max_separation_mm=40",
                                    "health.max_strain=0.2", "health.energy_growth_J=null"])
    limits = HealthLimits.from_scenario(s)
    assert math.isclose(limits.max_penetration_m, 1.5e-3) and math.isclose(limits.max_separation_m, 0.04)
    assert limits.max_strain == 0.2 and limits.energy_growth_J is None
    assert HealthLimits.from_scenario(sc.Scenario()) == HealthLimits()
    assert HealthLimits.from_scenario(object()) == HealthLimits()  # no health section at all
    for key, value in [("max_penetration_mm", "0"), ("max_strain", "-1"), ("max_separation_mm", ".nan"),
                       ("energy_growth_J", "0")]:
        robustness(request, "fuzz", f"health.{key}={value}")
        bad = sc.load_scenario(SCENARIO, [f"health.{key}={value}"])
        with pytest.raises(KneeDrakeError, match=rf"health\.{key}"):
            sc.validate_scenario(bad, "x.yaml")
    with pytest.raises(KneeDrakeError, match="health.max_strain: expected a number"):
        sc.load_scenario(SCENARIO, ["health.max_strain=lots"])
    with pytest.raises(KneeDrakeError, match="unknown key 'max_force'"):
        sc.load_scenario(SCENARIO, ["health.max_force=1"])


# --- broken scenarios through the CLI -----------------------------------------------------

def _stiff(scale, bundles=("aACL", "pACL", "aMCL")):
    return f"{EDITS}=[" + ", ".join(f"{{bundle: {b}, stiffness_scale: {scale}}}" for b in bundles) + "]"


BROKEN = {
    # bundles far too short: they are overstretched at the first check
    "slack_length_scale_0.5": (["knee.ligaments.edits=[{bundle: aACL, slack_length_scale: 0.5},"
                                " {bundle: pACL, slack_length_scale: 0.5}]"], "ligament_strain"),
    # absurd stiffness: the explicit ligament force diverges within a few steps
    "stiffness_scale_1e4": ([_stiff("1e4")], "separation"),
    # the validation maximum time step while the rig holds flexion: the tibia flies off
    "time_step_max_hold": ([f"plant_config.time_step={sc.MAX_TIME_STEP_S}"], "separation"),
    # the same, released at once (no external work): energy grows without input
    "time_step_max_free": ([f"plant_config.time_step={sc.MAX_TIME_STEP_S}",
                            "passive_flexion.settle_time_s=0"], "energy_growth"),
    # stiffer bundles with the coarse step: energy growth again, a different system
    "time_step_max_free_stiff": ([f"plant_config.time_step={sc.MAX_TIME_STEP_S}",
                                  "passive_flexion.settle_time_s=0", _stiff(3)], "energy_growth"),
    # a limit set from the scenario: normal contact exceeds a 1 µm allowance
    "max_penetration_1um": (["health.max_penetration_mm=0.001"], "penetration"),
    # a limit set from the scenario: normal strain exceeds 0.1 %
    "max_strain_0.001": (["health.max_strain=0.001"], "ligament_strain"),
}


@pytest.mark.parametrize("case", list(BROKEN))
def test_broken_scenario_trips_the_right_monitor(tmp_path, capsys, request, case):
    sets, monitor = BROKEN[case]
    robustness(request, "monitor", monitor)
    code, out = run_cli(tmp_path, *sets)
    err = capsys.readouterr().err
    assert code == cli.EXIT_SIMULATION_FAILED, err
    status = read_status(out)
    assert status.startswith(f"FAILED: monitor '{monitor}'"), status
    # the message names the time and the value
    assert re.search(r"at t = \d+\.\d{4} s", status), status
    assert re.search(r"\d+(\.\d+)?(e[+-]?\d+)? (mm|J)|strain \d\.\d{3}", status), status
    assert f"monitor '{monitor}'" in err
    # the partial time series is kept, up to the failure
    header, rows = read_csv(out / "timeseries.csv")
    assert header[0] == "time_s" and "flexion_deg" in header and len(rows) >= 1
    t_fail = float(re.search(r"at t = (\d+\.\d+) s", status).group(1))
    assert float(rows[-1][0]) <= t_fail + 1e-9
    assert (out / "scenario.yaml").is_file() and (out / "error.txt").is_file()
    assert not (out / "summary.json").exists()


def test_healthy_run_does_not_trip_a_tight_energy_monitor(tmp_path, capsys, request):
    """Over the free fall the knee's energy only falls: a 5 mJ margin is not exceeded."""
    robustness(request, "monitor", "energy_growth (no false alarm)")
    code, out = run_cli(tmp_path, "health.energy_growth_J=0.005", "passive_flexion.duration_s=1.0")
    assert code == 0, capsys.readouterr().err
    assert read_status(out) == "COMPLETE"


def test_removed_contact_is_a_clear_error(tmp_path, capsys, monkeypatch, request):
    """An anatomy whose SDF lacks the plateau collisions: refused before any simulation
    (the tibia would otherwise hang on its ligaments and no monitor would notice)."""
    robustness(request, "malformed", "sdf without plateau collisions")
    src = REPO / "sdf" / "lenhart2015"
    dst = tmp_path / "anat" / "nocontact"
    dst.mkdir(parents=True)
    for f in ("ligaments.csv", "contact.yaml", "body.yaml"):
        shutil.copy(src / f, dst / f)
    (dst / "meshes").symlink_to(src / "meshes")
    text = (src / "knee_spherical.sdf").read_text()
    i = text.index('<link name="tibia">')
    text = text[:i] + re.sub(r'<collision name="(medial|lateral)_plateau">.*?</collision>', "", text[i:],
                             flags=re.S)
    (dst / "knee_spherical.sdf").write_text(text)
    monkeypatch.setenv("KNEE_DRAKE_SDF_PATH", str(tmp_path / "anat"))
    code, out = run_cli(tmp_path, "knee.anatomy=nocontact")
    err = capsys.readouterr().err
    assert code == cli.EXIT_USER_ERROR
    assert "knee_spherical.sdf" in err and "link 'tibia' has no <collision> geometry" in err
    assert read_status(out).startswith("FAILED:")


# --- monitors directly ---------------------------------------------------------------------


@pytest.fixture(scope="module")
def knee_sim():
    from knee_drake.experiments.passive_flexion import schedule_for

    s = sc.load_scenario(SCENARIO)
    schedule, _ = schedule_for(s.passive_flexion)
    sim = build_knee_sim(s, schedule=schedule)
    return s, sim


def test_finite_state_monitor_names_itself_and_the_time(knee_sim, request):
    robustness(request, "monitor", "finite_state")
    _, sim = knee_sim
    ctx = sim.diagram.CreateDefaultContext()
    ctx.SetTime(0.25)
    pc = sim.knee.plant.GetMyMutableContextFromRoot(ctx)
    x = pc.get_mutable_discrete_state_vector()
    v = x.CopyToVector()
    v[sim.knee.q_start + 3] = np.nan
    x.SetFromVector(v)
    status = _health_monitor(sim, HealthLimits())(ctx)
    assert status.severity() == status.Severity.kFailed
    assert status.message() == "monitor 'finite_state': NaN/Inf in the state at t = 0.2500 s"


def test_energy_monitor_knows_when_input_power_is_zero(knee_sim):
    s, sim = knee_sim
    settle = s.passive_flexion.settle_time_s
    assert not input_power_is_zero(sim, 0.5 * settle)  # the rig holds flexion: it does work
    assert input_power_is_zero(sim, settle + 0.1)  # released: free fall
    drawer_like = build_knee_sim(s, schedule=None, extra_systems=lambda b, k: {})
    assert not input_power_is_zero(drawer_like, 1.0)  # extra loads: the monitor stays off
    ctx = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(ctx))
    e0 = knee_energy(sim, ctx)
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(ctx), translation_m=(0.0, 0.01, 0.0))
    # 10 mm up: gravity is along the femur's -x (supine), so only ligament energy changes
    assert knee_energy(sim, ctx) != e0 and np.isfinite(e0)


def test_compiled_health_check_decides_as_the_python_checks(knee_sim):
    """The periodic check's compiled common path (systems/health.health_kernel) against the Python
    checks alone, on perturbed states near contact with limits drawn around the values at each
    state, in sequences of three calls (the energy monitor keeps its lowest energy between calls):
    the same verdict and message every time, and every monitor trips in some cases."""
    from knee_drake.build.simulation import simulate

    s, sim = knee_sim
    settle = s.passive_flexion.settle_time_s
    ctx = sim.diagram.CreateDefaultContext()
    plant = sim.knee.plant
    sim.knee.set_jcs(plant.GetMyMutableContextFromRoot(ctx))
    simulate(sim, ctx, 0.3, s.simulator_config)
    pc = plant.GetMyMutableContextFromRoot(ctx)
    x0 = pc.get_discrete_state_vector().CopyToVector()
    nq, q0, v0 = plant.num_positions(), sim.knee.q_start, sim.knee.v_start
    lig, rep = sim.knee.ligaments, sim.knee.contact_reporter
    rng = np.random.default_rng(18)
    seen = {}
    for trial in range(60):
        states = []
        for _ in range(3):
            x = x0.copy()
            x[q0:q0 + 3] += rng.normal(0.0, 0.01, 3)
            x[q0 + 3:q0 + 6] += rng.normal(0.0, 4e-4, 3)
            x[nq + v0:nq + v0 + 6] += rng.normal(0.0, 0.3, 6)
            if rng.random() < 0.05:
                x[rng.integers(len(x))] = rng.choice([np.nan, np.inf])
            states.append(x)
        # limits around the values of the first state
        pc.get_mutable_discrete_state_vector().SetFromVector(np.nan_to_num(states[0]))
        ctx.SetTime(settle + 0.1 if rng.random() < 0.5 else 0.5 * settle)
        strain = lig.eval_state(lig.GetMyContextFromRoot(ctx)).strain
        depth = rep.get_output_port().Eval(rep.GetMyContextFromRoot(ctx)).reshape(3, 5)[:, 1]
        dist = np.linalg.norm(states[0][q0 + 3:q0 + 6])
        f = lambda: rng.choice([0.9, 1.0, 1.1, 10.0])  # noqa: E731 - one factor per limit
        limits = HealthLimits(max_separation_m=dist * f(), max_strain=float(np.max(strain)) * f(),
                              max_penetration_m=max(float(np.max(depth)), 1e-6) * f(),
                              energy_growth_J=rng.choice([None, 1e-4, 1e-3, 1.0]))
        fast = _health_monitor(sim, limits, periodic=True)
        slow = _health_monitor(sim, limits, periodic=True, compiled=False)
        assert fast is not slow and hasattr(fast, "python_checks")
        for x in states:
            pc.get_mutable_discrete_state_vector().SetFromVector(x)
            a, b = fast(ctx), slow(ctx)
            assert (a.severity(), a.message()) == (b.severity(), b.message())
            if b.severity() == b.Severity.kFailed:
                kind = re.match(r"monitor '(\w+)'", b.message()).group(1)
                seen[kind] = seen.get(kind, 0) + 1
                break
    assert set(seen) >= {"finite_state", "energy_growth", "separation", "ligament_strain", "penetration"}, seen
    # far from every limit the compiled test answers alone (the Python checks are not called)
    limits = HealthLimits(max_separation_m=10 * dist, max_strain=10 * float(np.max(strain)) + 1.0,
                          max_penetration_m=10 * max(float(np.max(depth)), 1e-3), energy_growth_J=1e3)
    fast = _health_monitor(sim, limits, periodic=True)
    for x in states:
        pc.get_mutable_discrete_state_vector().SetFromVector(np.nan_to_num(x))
        for t in (0.5 * settle, settle + 0.1):
            ctx.SetTime(t)
            assert fast(ctx).severity() == b.Severity.kDidNothing
    assert fast.python_calls == 0
