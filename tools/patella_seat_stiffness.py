"""Is the patella's seat statically stable at the walk's states? (issue 17; docs/gait.md "Round 7")

    python tools/patella_seat_stiffness.py SCENARIO --times 0.70 0.80 0.826 --out PREFIX.json
        [--set key=value ...] [--partner lenhart_cartilage]

Runs the scenario's intact walk (as tools/patella_seat_probe.py, its options) up to each trial
time and there, on a clone of the state, moves the patella alone by +-h along / about each femur
axis (about its origin; everything else, the held muscle forces included, unchanged) and
evaluates the forces on it (PF contact from the plant's contact results, quadriceps lines, PT,
PF ligaments; tools/patella_seat_probe.py): K = -dW/dx, W = (force N, moment about the patella
origin N·m) in the femur frame, x = (translation m, rotation rad). A seat is statically stable
when the symmetric part of K (rotations scaled by 20 mm) is positive definite; a negative
eigenvalue is a direction the loads push the patella further out along. Writes the matrices,
eigenvalues and eigenvectors as JSON.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / "benchmarks"))
sys.path.insert(0, str(REPO / "tools"))

H_T, H_R = 1e-4, 2e-3  # m, rad (0.1 mm, 0.11 deg)
L_SCALE = 0.02  # m: rotations scaled by the patella's size in the eigen-analysis


def elastic_contact(root, fb):
    """(force, moment about the patella origin) on the patella from the PF hydroelastic pressure
    alone (no dissipation, no contact solve), femur frame."""
    plant, knee = fb.plant, fb.knee
    sg = knee.scene_graph
    pc = plant.GetMyContextFromRoot(root)
    query = sg.get_query_output_port().Eval(sg.GetMyContextFromRoot(root))
    pat = set(plant.GetCollisionGeometriesForBody(knee.patella))
    X_WF, X_WP = knee.femur.EvalPoseInWorld(pc), knee.patella.EvalPoseInWorld(pc)
    f, m = np.zeros(3), np.zeros(3)
    surfaces, _ = query.ComputeContactSurfacesWithFallback(plant.get_contact_surface_representation())
    for s in surfaces:
        if not (s.id_M() in pat or s.id_N() in pat):
            continue
        sign = 1.0 if s.id_M() in pat else -1.0  # pressure pushes M along the normal (out of N)
        mesh, field = (s.tri_mesh_W(), s.tri_e_MN()) if s.is_triangle() else (s.poly_mesh_W(), s.poly_e_MN())
        for k in range(s.num_faces()):
            c = mesh.element_centroid(k)
            fk = sign * field.EvaluateCartesian(k, c) * s.area(k) * s.face_normal(k)
            f += fk
            m += np.cross(c - X_WP.translation(), fk)
    R_FW = X_WF.rotation().inverse()
    return R_FW @ f, R_FW @ m


def wrench(diagram, root, seat, fb=None):
    """The patella's net wrench (femur frame): with ``fb``, the PF contact is the elastic pressure
    alone (:func:`elastic_contact`), else the plant's contact results."""
    v = seat.get_output_port(0).Eval(seat.GetMyContextFromRoot(root))
    if fb is None:
        fc, mc = v[0:3], v[19:22]
    else:
        fc, mc = elastic_contact(root, fb)
    f = fc + v[10:13] + v[13:16] + v[16:19]
    m = mc + v[22:25] + v[25:28] + v[28:31]
    return np.concatenate([f, m])


def stiffness(diagram, context, fb, elastic=False):
    from pydrake.math import RigidTransform, RotationMatrix

    seat = diagram.GetSubsystemByName("patella_seat")
    plant, knee = fb.plant, fb.knee
    joint = knee.patella_joint
    K = np.zeros((6, 6))
    ef = fb if elastic else None
    base = wrench(diagram, context, seat, ef)
    for j in range(6):
        cols = []
        for s in (+1.0, -1.0):
            c = context.Clone()
            pc = plant.GetMyMutableContextFromRoot(c)
            X_WF = knee.femur.EvalPoseInWorld(pc)
            X_WP = knee.patella.EvalPoseInWorld(pc)
            X_FP = X_WF.inverse() @ X_WP
            p, R = X_FP.translation().copy(), X_FP.rotation()
            if j < 3:
                p[j] += s * H_T
            else:
                axis = np.zeros(3)
                axis[j - 3] = 1.0
                from pydrake.common.eigen_geometry import AngleAxis
                R = RotationMatrix(AngleAxis(s * H_R, axis)) @ R
            X_FP_new = RigidTransform(R, p)
            X_FJf = joint.frame_on_parent().GetFixedPoseInBodyFrame()
            X_PJc = joint.frame_on_child().GetFixedPoseInBodyFrame()
            joint.SetPose(pc, X_FJf.inverse() @ X_FP_new @ X_PJc.inverse())
            cols.append(wrench(diagram, c, seat, ef))
        h = H_T if j < 3 else H_R
        K[:, j] = -(cols[0] - cols[1]) / (2 * h)
    S = np.diag([1, 1, 1, 1 / L_SCALE, 1 / L_SCALE, 1 / L_SCALE])  # moments / L, rotations * L
    Ks = S @ K @ S
    Ks = 0.5 * (Ks + Ks.T)
    w, V = np.linalg.eigh(Ks)
    return {"wrench_residual": base.tolist(), "K": K.tolist(), "eig_N_per_m": w.tolist(), "eigvec": V.T.tolist()}


def sweep(context, fb, d_from_mm, d_to_mm, steps):
    """The patella moved by -d along its current PF contact normal (femur frame; d > 0 pushes it
    into the femur), everything else held: [(d mm, |elastic PF force| N, force along -n N)]."""
    from pydrake.math import RigidTransform

    plant, knee = fb.plant, fb.knee
    joint = knee.patella_joint
    fc, _ = elastic_contact(context, fb)
    n = fc / np.linalg.norm(fc)  # the contact force on the patella: out of the femur
    rows = []
    for d in np.linspace(d_from_mm, d_to_mm, int(steps)):
        c = context.Clone()
        pc = plant.GetMyMutableContextFromRoot(c)
        X_FP = knee.femur.EvalPoseInWorld(pc).inverse() @ knee.patella.EvalPoseInWorld(pc)
        X_new = RigidTransform(X_FP.rotation(), X_FP.translation() - 1e-3 * d * n)
        X_FJf = joint.frame_on_parent().GetFixedPoseInBodyFrame()
        X_PJc = joint.frame_on_child().GetFixedPoseInBodyFrame()
        joint.SetPose(pc, X_FJf.inverse() @ X_new @ X_PJc.inverse())
        f, _ = elastic_contact(c, fb)
        rows.append([float(d), float(np.linalg.norm(f)), float(f @ n)])
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario")
    ap.add_argument("--out", required=True)
    ap.add_argument("--set", action="append", default=[])
    ap.add_argument("--times", type=float, nargs="+", required=True)
    ap.add_argument("--sweep-mm", type=float, nargs=3, default=None, metavar=("FROM", "TO", "N"),
                    help="also push the patella along minus its PF contact normal by FROM..TO mm (N steps) and "
                         "record the elastic PF force (the contact's force-penetration curve)")
    ap.add_argument("--partner", choices=("trochlea", "lenhart_cartilage"), default="trochlea")
    args = ap.parse_args(argv)
    import gait_events
    import patella_seat_probe as probe
    from pydrake.systems.analysis import ApplySimulatorConfig, Simulator
    from pydrake.systems.framework import EventStatus

    import knee_drake.gait.detailed_knee as dk
    import knee_drake.gait.tracking as tracking
    from knee_drake.errors import SimulationFailed

    if args.partner == "lenhart_cartilage":
        probe.patch_lenhart_cartilage()
    dk.knee_loads_instrument = probe.seat_instrument(dk.knee_loads_instrument, 0.01)
    out = {}

    plain = tracking.simulate

    def probe_simulate(diagram, context, fb, t_end, scenario, progress, label, min_pelvis_height_m=0.5):
        if not diagram.HasSubsystemNamed("patella_seat"):  # the hinge-knee tracking stage (stage_swing_id)
            return plain(diagram, context, fb, t_end, scenario, progress, label, min_pelvis_height_m)
        simulator = Simulator(diagram, context)
        ApplySimulatorConfig(scenario.simulator_config, simulator)
        hook = getattr(fb, "step_hook", None)
        if hook is not None:
            simulator.set_monitor(lambda c: (hook(c), EventStatus.DidNothing())[1])
        simulator.Initialize()
        t0 = scenario.gait.start_s
        for t in sorted(args.times):
            simulator.AdvanceTo(t - t0)
            out[f"{t:.3f}"] = stiffness(diagram, simulator.get_context(), fb)
            out[f"{t:.3f}_elastic"] = stiffness(diagram, simulator.get_context(), fb, elastic=True)
            if args.sweep_mm is not None:
                out[f"{t:.3f}_sweep"] = sweep(simulator.get_context(), fb, *args.sweep_mm)
                print(f"t {t:.3f} sweep: {out[f'{t:.3f}_sweep']}", flush=True)
            for key in (f"{t:.3f}", f"{t:.3f}_elastic"):
                print(f"t {key}: eig (N/m) {np.round(out[key]['eig_N_per_m'], 0)} "
                      f"residual {np.round(out[key]['wrench_residual'], 2)}", flush=True)
            Path(args.out).write_text(json.dumps(out, indent=1))
        raise SimulationFailed("probe done")

    tracking.simulate = probe_simulate
    gait_events.run(args.scenario, args.set)
    Path(args.out).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
