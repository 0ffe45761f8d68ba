"""The ligaments' ``elements`` output (length, strain, force in one vector, logged by one logger) equals
the three separate outputs on both ligament systems, and the knee diagram's logs split it back."""

import numpy as np

from test_ligament_kernel import _both, random_knee_states

from knee_drake.app.scenarios import load_scenario
from knee_drake.build import simulation
from knee_drake.experiments.passive_flexion import schedule_for


def test_elements_output_is_length_strain_force():
    knee, compiled, diagram = _both("scenarios/passive_flexion.yaml", [])
    ctx = diagram.CreateDefaultContext()
    pc = knee.plant.GetMyMutableContextFromRoot(ctx)
    q, v = random_knee_states(5, seed=3)
    for qi, vi in zip(q, v):
        x = knee.plant.GetPositionsAndVelocities(pc)
        x[knee.q_start:knee.q_start + 6] = qi
        x[knee.plant.num_positions() + knee.v_start:knee.plant.num_positions() + knee.v_start + 6] = vi
        knee.plant.SetPositionsAndVelocities(pc, x)
        for system in (knee.ligaments, compiled):
            sc = system.GetMyContextFromRoot(ctx)
            parts = [system.GetOutputPort(p).Eval(sc) for p in ("length", "strain", "force")]
            assert np.array_equal(system.GetOutputPort("elements").Eval(sc), np.concatenate(parts))
            assert np.any(parts[2] > 0)  # some element taut: the check is not on zeros only


def test_logs_split_the_elements_log():
    s = load_scenario("scenarios/passive_flexion.yaml", ["output.plots=false"])
    schedule, _ = schedule_for(s.passive_flexion)
    sim = simulation.build_knee_sim(s, schedule=schedule)
    assert "ligament_elements" in sim.loggers and "strain" not in sim.loggers
    ctx = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(ctx))
    simulation.simulate(sim, ctx, 0.05, s.simulator_config)
    times, logs = simulation.logged(sim, ctx)
    lig = sim.knee.ligaments
    lc = lig.GetMyContextFromRoot(ctx)
    n = len(lig.bundle_names)
    assert abs(times[-1] - ctx.get_time()) < 1e-12  # the last sample is the final state
    for name in ("length", "strain", "force"):
        assert logs[name].shape == (len(times), n)
        assert np.array_equal(logs[name][-1], lig.GetOutputPort(name).Eval(lc))
