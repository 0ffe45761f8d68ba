"""What limits the muscle-driven walk's step (issue #17/#18) -> docs/muscle_walk_speed.md "Session 4".

    python benchmarks/muscle_walk_step.py [--step 0.002] [--duration S] [--times 0.9 0.97 0.986 0.99]

Runs gait_muscles' intact condition with the implicit patellar tendon at ``--step`` (controller
period = step), logged every step until it ends or diverges (the failure is printed, the logs up to
it are kept). Then, at each of ``--times``, it finds the explicit stiffness of the held muscle forces on
the patella, K = -d(tau_patella)/d(q_patella). K comes from central differences with the muscles'
forces held at their logged values, and its frequencies from the patella's 6x6 mass matrix
(other joints held). It reports the largest omega and omega*h at 0.5 / 1 / 2 ms, for all muscles
and per quadriceps head, and vaslat's path pieces (mm). A diagnostic, not a test.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

QUADRICEPS = ("recfem_r", "vasint_r", "vaslat_r", "vasmed_r")


def run_logged(step_s: float, duration_s=None):
    """(time series, states (n, nx)) of the intact walk at ``step_s`` up to its end or failure."""
    import knee_drake.gait.tracking as tr
    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
    from knee_drake.errors import SimulationFailed
    from knee_drake.gait.detailed_knee import knee_loads_instrument
    from knee_drake.gait.muscle_walk import MuscleKnee

    simulate = tr.simulate

    def keep_logs(*a, **k):  # a diverging run: keep what was logged up to the failure
        try:
            return simulate(*a, **k)
        except SimulationFailed as e:
            print("run failed:", str(e)[:300])

    states = {}

    class Knee(MuscleKnee):
        def results(self, fb, X, times, table, context, joint_power):
            states["X"] = X
            return super().results(fb, X, times, table, context, joint_power)

    sc = load_and_validate(SCENARIOS_DIR / "gait_muscles.yaml", [
        "gait.conditions=[intact]", "output.plots=false", f"output.sample_period_s={step_s}",
        f"plant_config.time_step={step_s}", f"gait.muscle_control_period_s={max(step_s, 0.001)}",
        "knee.patellar_tendon=implicit"] + ([f"gait.duration_s={duration_s}"] if duration_s else []))
    tr.simulate = keep_logs
    try:
        r = tr.run_tracking(sc, None, instrument=knee_loads_instrument, knee=Knee)
    finally:
        tr.simulate = simulate
    return sc, r.timeseries, states["X"]


def patella_stiffness(sc, T, X, times):
    from pydrake.multibody.tree import MultibodyForces
    from pydrake.systems.framework import DiagramBuilder

    from knee_drake.gait.detailed_knee import add_detailed_body
    from knee_drake.gait.muscle_walk import mapped_muscle_paths, muscle_body_frames
    from knee_drake.systems.muscle_control import HeldForceMuscles

    b = DiagramBuilder()
    fb = add_detailed_body(b, sc, 1.0, 1)
    plant = fb.plant
    paths = mapped_muscle_paths()
    ms = b.AddNamedSystem("muscles", HeldForceMuscles(plant, paths, muscle_body_frames(fb)))
    b.Connect(plant.get_body_poses_output_port(), ms.GetInputPort("body_poses"))
    b.Connect(plant.get_body_spatial_velocities_output_port(), ms.GetInputPort("body_spatial_velocities"))
    ctx = b.Build().CreateDefaultContext()
    pc = plant.GetMyMutableContextFromRoot(ctx)
    fb.init_context(pc)
    mc = ms.GetMyMutableContextFromRoot(ctx)
    ms.GetInputPort("activation").FixValue(mc, np.zeros(len(paths.names)))
    pj = fb.knee.patella_handles.joint
    pv = np.arange(pj.velocity_start(), pj.velocity_start() + 6)
    nq = plant.num_positions()

    def tau(q, F):
        plant.SetPositions(pc, q)
        ms.GetInputPort("tendon_force").FixValue(mc, F)
        f = MultibodyForces(plant)
        for sf in ms.GetOutputPort("spatial_forces").Eval(mc):
            plant.get_body(sf.body_index).AddInForce(pc, sf.p_BoBq_B, sf.F_Bq_W, plant.world_frame(), f)
        return plant.CalcGeneralizedForces(pc, f)[pv]

    def omega_max(q0, F, M, eps=1e-6):
        K = np.zeros((6, 6))
        for k in range(6):
            v = np.zeros(plant.num_velocities())
            v[pv[k]] = eps
            plant.SetPositions(pc, q0)
            dq = np.asarray(plant.MapVelocityToQDot(pc, v)).ravel()
            K[:, k] = -(tau(q0 + dq, F) - tau(q0 - dq, F)) / (2 * eps)
        return float(np.max(np.sqrt(np.abs(np.linalg.eigvals(np.linalg.solve(M, K)).real))))

    j_vl = paths.names.index("vaslat_r")
    for t in times:
        i = int(np.argmin(np.abs(T["time_s"] - t)))
        q0 = X[i, :nq].copy()
        F = np.array([T[f"muscle_{n}_N"][i] for n in paths.names])
        plant.SetPositions(pc, q0)
        M = plant.CalcMassMatrix(pc)[np.ix_(pv, pv)]
        w = omega_max(q0, F, M)
        heads = []
        for n in QUADRICEPS:
            Fi = np.zeros_like(F)
            Fi[paths.names.index(n)] = F[paths.names.index(n)]
            heads.append(f"{n} {F[paths.names.index(n)]:.0f} N: {omega_max(q0, Fi, M):.0f}")
        plant.SetPositions(pc, q0)
        pieces = np.linalg.norm(np.diff(ms.polylines(plant, pc)[j_vl], axis=0), axis=1)
        print(f"t = {T['time_s'][i]:.3f} s: all muscles omega {w:.0f} rad/s, omega*h at 0.5/1/2 ms "
              f"{np.round(w * np.array([5e-4, 1e-3, 2e-3]), 2).tolist()}; per head {'; '.join(heads)}; "
              f"vaslat pieces {np.round(1e3 * pieces, 1).tolist()} mm")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--step", type=float, default=0.002)
    ap.add_argument("--duration", type=float, default=None, help="simulated s (default: the scenario's)")
    ap.add_argument("--times", type=float, nargs="+", default=[0.0, 0.3, 0.6, 0.9, 0.97, 0.986, 0.99])
    a = ap.parse_args()
    sc, T, X = run_logged(a.step, a.duration)
    print(f"logged until {T['time_s'][-1]:.4f} s; max patella angular speed {np.max(T['patella_angular_speed_rad_s']):.0f} rad/s")
    patella_stiffness(sc, T, X, [t for t in a.times if t <= T["time_s"][-1]])


if __name__ == "__main__":
    main()
