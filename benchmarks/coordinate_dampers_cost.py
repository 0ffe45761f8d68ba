"""Step cost of knee.coordinate_dampers (A/B, CPU time, interleaved in one run).

A: the knee of ``drawer_jam_release`` with the isotropic joint damping 5 N·m·s/rad (before session 8);
B: the same knee with ``knee.coordinate_dampers: lenhart`` (lenhart2015.osim's per-coordinate dampers).
Both knees alone (femur welded supine, no rig, no muscles), released from the default pose and
stepped at the scenario's 3 ms; rounds alternate A, B, A, B, ... and report the CPU time per step
(time.process_time: the machine may be loaded). Usage: ``python benchmarks/coordinate_dampers_cost.py
[--steps 200] [--rounds 3]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

from knee_drake.app.scenarios import load_scenario
from knee_drake.build.knee import add_knee


def build(knee, plant_config):
    b = DiagramBuilder()
    model = add_knee(b, knee, plant_config)
    sim = Simulator(b.Build())
    sim.Initialize()
    return sim


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--rounds", type=int, default=3)
    a = ap.parse_args(argv)
    from knee_drake.paths import SCENARIOS_DIR
    s = load_scenario(SCENARIOS_DIR / "drawer_jam_release.yaml")
    knees = {"A isotropic 5": dataclasses.replace(s.knee, coordinate_dampers="none", joint_angular_damping_N_m_s=5.0),
             "B coordinate_dampers lenhart": s.knee}
    sims = {k: build(v, s.plant_config) for k, v in knees.items()}
    h = s.plant_config.time_step
    cpu = {k: [] for k in sims}
    for r in range(a.rounds):
        for k, sim in sims.items():
            t0 = time.process_time()
            sim.AdvanceTo(sim.get_context().get_time() + a.steps * h)
            cpu[k].append((time.process_time() - t0) / a.steps)
    for k, v in cpu.items():
        print(f"{k}: {1e3 * np.median(v):.3f} ms CPU per step (median of {a.rounds} rounds of {a.steps}; "
              f"rounds {', '.join(f'{1e3 * x:.3f}' for x in v)})")


if __name__ == "__main__":
    main()
