"""What goes unstable first in the muscle walk's pre-swing (issue #17) -> docs/muscle_walk_speed.md "Session 5".

    python benchmarks/muscle_walk_linearize.py [--condition intact] [--step 0.002] [--time 0.984]
        [--modes full,held_controller,frozen_directions] [--set KEY=VALUE ...]

Runs gait_muscles (one condition, the scenario's duration, so the reference filtering is the
walk's) to ``--time`` and linearizes the closed loop's one-control-period map there by central
differences: the plant's whole state (positions, velocities) and the controller's (activations,
held tendon forces, the servo hand-over filters), each perturbed alone, one fresh simulator per
evaluation (initialization events suppressed; the simulator's monitor hook, if any, runs as in
the walk). Prints the largest |lambda| with their eigenvectors' largest components. |lambda| > 1 is
an unstable mode; a negative real lambda < -1 is the period-2 blow-up of an explicit stiffness past
omega*h = 2. Modes: ``full``; ``held_controller`` (the controller's state frozen over the
period: a mode that survives is not the controller's); ``frozen_directions`` (the muscles' spatial
forces frozen at the unperturbed state: their directions' stiffness removed). A diagnostic, not
a test; ~2N+1 one-period runs (N ~ 180).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


class _Done(Exception):
    pass


def linearize(condition, step, t_star, modes, overrides):
    import knee_drake.gait.tracking as tr
    import knee_drake.systems.muscle_control as mc
    from pydrake.systems.analysis import InitializeParams, Simulator
    from pydrake.systems.framework import EventStatus

    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
    from knee_drake.gait.detailed_knee import knee_loads_instrument
    from knee_drake.gait.muscle_walk import MuscleKnee

    period = max(step, 0.001)
    sc = load_and_validate(SCENARIOS_DIR / "gait_muscles.yaml", [
        f"gait.conditions=[{condition}]", "output.plots=false", f"plant_config.time_step={step}",
        f"gait.muscle_control_period_s={period}"] + list(overrides))
    knees = []

    class Knee(MuscleKnee):
        def connect_forces(self, builder, fb, marker, reference):
            super().connect_forces(builder, fb, marker, reference)
            knees.append(self)

    def with_hook(sim, fb):
        hook = getattr(fb, "step_hook", None)
        if hook is not None:
            sim.set_monitor(lambda c: (hook(c), EventStatus.DidNothing())[1])

    def run(diagram, context, fb, *args, **kwargs):
        t0 = time.process_time()
        sim = Simulator(diagram, context)
        tr.ApplySimulatorConfig(sc.simulator_config, sim)
        with_hook(sim, fb)
        sim.Initialize()
        sim.AdvanceTo(t_star)
        print(f"reached t = {context.get_time():.4f} s ({time.process_time() - t0:.1f} s CPU)", flush=True)
        analyse(diagram, context, fb, knees[0])
        raise _Done()

    def analyse(diagram, context, fb, knee):
        plant, ctrl, ms = fb.plant, knee.controller, knee.muscles
        nx, nq, n, m = plant.num_multibody_states(), plant.num_positions(), ctrl.n, ctrl.m
        nc = 2 * n + 3 * m
        base = context.Clone()
        t_k = base.get_time()

        def get(ctx):
            xd = ctrl.GetMyContextFromRoot(ctx).get_discrete_state(ctrl._xd).value()
            return np.concatenate([plant.GetPositionsAndVelocities(plant.GetMyContextFromRoot(ctx)), xd[:nc]])

        def one_period(z):
            ctx = base.Clone()
            plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(ctx), z[:nx])
            c = ctrl.GetMyMutableContextFromRoot(ctx)
            xd = c.get_discrete_state(ctrl._xd).value().copy()
            xd[:nc] = z[nx:]
            c.get_mutable_discrete_state(ctrl._xd).SetFromVector(xd)
            s = Simulator(diagram, ctx)
            with_hook(s, fb)
            s.Initialize(InitializeParams(suppress_initialization_events=True))
            s.AdvanceTo(t_k + period)
            return get(ctx)

        labels = (list(plant.GetStateNames(False)) + [f"a_{k}" for k in ms.muscle_names]
                  + [f"F_{k}" for k in ms.muscle_names] + [f"filter{k}" for k in range(3 * m)])
        scale = np.concatenate([np.full(nq, 1e-6), np.full(nx - nq, 1e-4), np.full(n, 1e-5), np.full(n, 1e-2),
                                np.full(3 * m, 1e-3)])
        z0 = get(base)
        for mode in modes:
            solve = mc.MuscleController.solve
            if mode == "held_controller":
                mc.MuscleController.solve = lambda self, context, x, u, xd, **kw: np.array(xd, float).copy()
            elif mode == "frozen_directions":
                frozen = list(ms.GetOutputPort("spatial_forces").Eval(ms.GetMyContextFromRoot(base.Clone())))
                ms._force_list = lambda per_body: frozen  # instance attribute: _calc looks it up per call
            elif mode != "full":
                raise SystemExit(f"unknown mode {mode!r}")
            t0 = time.process_time()
            J = np.zeros((z0.size, z0.size))
            for j in range(z0.size):
                dz = np.zeros(z0.size)
                dz[j] = scale[j]
                J[:, j] = (one_period(z0 + dz) - one_period(z0 - dz)) / (2 * scale[j])
            mc.MuscleController.solve = solve
            ms.__dict__.pop("_force_list", None)
            w, V = np.linalg.eig(J)
            print(f"{mode}: t = {t_k:.4f} s, period {period * 1e3:.1f} ms ({time.process_time() - t0:.0f} s CPU); "
                  f"largest |lambda|:", flush=True)
            for i in np.argsort(-np.abs(w))[:4]:
                v = V[:, i] / scale
                v = v / np.max(np.abs(v))
                top = np.argsort(-np.abs(v))[:6]
                print(f"  lambda {w[i]:.4f} (|{abs(w[i]):.4f}|): "
                      + ", ".join(f"{labels[k]} {v[k].real:+.2f}" for k in top), flush=True)

    simulate = tr.simulate
    tr.simulate = run
    try:
        tr.run_tracking(sc, None, instrument=knee_loads_instrument, knee=Knee)
    except _Done:
        pass
    finally:
        tr.simulate = simulate


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--condition", default="intact")
    ap.add_argument("--step", type=float, default=0.002)
    ap.add_argument("--time", type=float, default=0.984, help="s of the run (a multiple of the control period)")
    ap.add_argument("--modes", default="full,held_controller,frozen_directions")
    ap.add_argument("--set", nargs="*", default=["knee.patellar_tendon=implicit"], help="scenario overrides")
    a = ap.parse_args()
    linearize(a.condition, a.step, a.time, a.modes.split(","), a.set)


if __name__ == "__main__":
    main()
