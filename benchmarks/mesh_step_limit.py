"""Why the mesh knee's step stops at 3 ms (issue #18 item 3; docs/contact_speed.md, "the step limit").

    python benchmarks/mesh_step_limit.py            # ~1 min of CPU

Prints, for ``scenarios/passive_flexion_mesh.yaml``:

1. the flexion rig's explicit-damping ratio kd h / I_eff per step, where I_eff = 1 / (M⁻¹)_ff is the
   tibia's flexion inertia with its translations free (about its centre of mass) — an explicit
   viscous term is stable only below 2;
2. the 0° hold (0.12 s) at 4 ms with the rig as shipped, with its kd set to 0 (a diagnostic only:
   no scenario runs without it) and with the split damping (``passive_flexion.drive_damping:
   implicit``): which one trips the health monitor;
3. whether this Drake honours a per-velocity damping vector on an ``RpyFloatingJoint`` (it would make
   the rig's -kd v implicit in SAP): one 4 ms SAP step of a free body with damping on w_z only.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

MESH = REPO / "scenarios" / "passive_flexion_mesh.yaml"


def hold(h: float, kd_zero: bool, t_end: float = 0.12, implicit: bool = False) -> str:
    """The mesh knee's 0° hold at step ``h`` (s); 'held' or the monitor's message."""
    import knee_drake.build.simulation as simulation
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.errors import SimulationFailed
    from knee_drake.experiments.passive_flexion import schedule_for

    s = load_and_validate(MESH, [f"plant_config.time_step={h}", "output.plots=false"])
    schedule, _ = schedule_for(s.passive_flexion)
    kd = simulation.DEFAULT_KD_N_M_S_PER_RAD
    if kd_zero:
        simulation.DEFAULT_KD_N_M_S_PER_RAD = 0.0
    try:
        sim = simulation.build_knee_sim(s, schedule=schedule, implicit_drive_damping=implicit)
    finally:
        simulation.DEFAULT_KD_N_M_S_PER_RAD = kd
    ctx = sim.diagram.CreateDefaultContext()
    sim.knee.set_jcs(sim.knee.plant.GetMyMutableContextFromRoot(ctx))
    try:
        simulation.simulate(sim, ctx, t_end, s.simulator_config)
    except SimulationFailed as e:
        return f"FAILED: {str(e).splitlines()[0]}"
    return f"held {t_end} s"


def damping_ratio() -> None:
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.build.simulation import build_knee_sim
    from knee_drake.model.kinematics import IDX_FLEXION
    from knee_drake.systems.loading import DEFAULT_KD_N_M_S_PER_RAD as KD

    s = load_and_validate(MESH, ["output.plots=false"])
    sim = build_knee_sim(s)
    pc = sim.knee.plant.GetMyMutableContextFromRoot(sim.diagram.CreateDefaultContext())
    sim.knee.set_jcs(pc)
    M = sim.knee.plant.CalcMassMatrix(pc)
    i = sim.knee.v_start + IDX_FLEXION
    I_eff = 1.0 / np.linalg.inv(M)[i, i]
    print(f"flexion inertia: M_ff {M[i, i]:.4f} kg m² (about the knee origin), I_eff {I_eff:.4f} kg m² (translations free)")
    for h in (0.002, 0.003, 0.004, 0.005, 0.006):
        print(f"  h = {1e3 * h:g} ms: kd h / I_eff = {KD * h / I_eff:.2f}  (explicit viscous term stable below 2)")


def rpy_damping_vector() -> None:
    from pydrake.multibody.plant import AddMultibodyPlant, MultibodyPlantConfig
    from pydrake.multibody.tree import RpyFloatingJoint, SpatialInertia
    from pydrake.systems.analysis import Simulator
    from pydrake.systems.framework import DiagramBuilder

    for d in ([0.0, 0.0, 40.0, 0.0, 0.0, 0.0], [40.0, 40.0, 40.0, 0.0, 0.0, 0.0]):
        b = DiagramBuilder()
        plant, _ = AddMultibodyPlant(MultibodyPlantConfig(time_step=0.004, discrete_contact_approximation="sap"), b)
        body = plant.AddRigidBody("b", SpatialInertia.SolidSphereWithMass(1.0, 0.1))
        joint = plant.AddJoint(RpyFloatingJoint("j", plant.world_frame(), body.body_frame()))
        joint.set_default_damping_vector(np.array(d))
        plant.mutable_gravity_field().set_gravity_vector([0.0, 0.0, 0.0])
        plant.Finalize()
        diagram = b.Build()
        ctx = diagram.CreateDefaultContext()
        pc = plant.GetMyMutableContextFromRoot(ctx)
        plant.SetVelocities(pc, [1.0, 1.0, 1.0, 0.0, 0.0, 0.0])
        Simulator(diagram, ctx).AdvanceTo(0.004)
        inertia = 0.4 * 1.0 * 0.1**2
        print(f"  damping vector {d[:3]}: w after one step {np.round(plant.GetVelocities(pc)[:3], 4)} "
              f"(implicit d = 40 gives {inertia / (inertia + 0.004 * 40.0):.4f})")


def main() -> None:
    damping_ratio()
    print("0° hold at 4 ms:")
    print("  rig as shipped (kp 2000, kd 40):", hold(0.004, False))
    print("  diagnostic, rig kd = 0:         ", hold(0.004, True))
    print("  split damping (implicit):       ", hold(0.004, False, implicit=True))
    print("RpyFloatingJoint damping vector in SAP:")
    rpy_damping_vector()


if __name__ == "__main__":
    main()
