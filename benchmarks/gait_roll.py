"""The frontal-plane roll of the detailed-knee walk (issue 17 item 4) -> benchmarks/gait_roll.md.

    python benchmarks/gait_roll.py [--mode tracking|forward] [--only NAME ...]

Runs gait_acl's intact condition (its reference, knee muscles and tone) with, in turn: gait2354's
revolute right knee; the detailed knee as in gait_acl; the detailed knee with its adduction and/or
internal rotation held near the hinge the IK was solved with (0°) or near the knee's passive path,
by a stiff diagnostic spring on those joint coordinates (3000 N·m/rad, 2 N·m·s/rad; a probe of
the cause, not a model), and once with the tibia's translation also held at the MRI pose
(1e5 N/m, 200 N·s/m). Per run: the gait events and cycle (gait.analysis.gait_cycle_timing),
the pelvis list and rotation errors against the reference, the knee's adduction and internal
rotation in the right stance, and the left single stance's load on each foot sphere (k · depth
from the logged state). Where the list error comes from: the right foot's orientation to the
pelvis (simulated vs reference, pelvis axes) with the knee's rotations as simulated and set back
to 0°. Findings: docs/gait.md, "Round 3".
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
HOLD_K_N_M_PER_RAD = 3000.0
HOLD_C_N_M_S_PER_RAD = 2.0
RUNS = {  # name: (overrides, {coordinate: "hinge" | "passive"})
    "revolute": (["gait.right_knee=revolute"], {}),
    "detailed": ([], {}),
    "detailed, adduction held at 0°": ([], {"adduction": "hinge"}),
    "detailed, internal rotation held at 0°": ([], {"internal": "hinge"}),
    "detailed, both held at 0°": ([], {"adduction": "hinge", "internal": "hinge"}),
    "detailed, both held on the passive path": ([], {"adduction": "passive", "internal": "passive"}),
    "detailed, rotations and translations held at the MRI pose": (
        [], {"adduction": "hinge", "internal": "hinge", "translation": "hinge"}),
}
HOLD_TRANSLATION_K_N_PER_M = 1e5
HOLD_TRANSLATION_C_N_S_PER_M = 200.0


def _hold_system(fb, knee_config, hold):
    """A LeafSystem of generalized forces: stiff springs on the knee's adduction / internal
    rotation towards 0 ("hinge") or the passive path at the current flexion ("passive")."""
    from pydrake.systems.framework import LeafSystem

    from knee_drake.gait.detailed_knee import passive_path
    from knee_drake.model.kinematics import IDX_ADDUCTION, IDX_FLEXION, IDX_INTERNAL

    plant = fb.plant
    nq, nv = plant.num_positions(), plant.num_velocities()
    qs, vs = fb.knee.q_start, fb.knee.v_start
    f, a, i = passive_path(knee_config)
    slots = {"adduction": (IDX_ADDUCTION, a), "internal": (IDX_INTERNAL, i)}

    class Hold(LeafSystem):
        def __init__(self):
            super().__init__()
            self.DeclareVectorInputPort("state", nq + nv)
            self.DeclareVectorOutputPort("generalized_force", nv, self._calc)

        def _calc(self, context, out):
            x = self.get_input_port(0).Eval(context)
            tau = np.zeros(nv)
            flexion = x[qs + IDX_FLEXION]
            for name, where in hold.items():
                if name == "translation":  # the tibia origin in the femur's JCS frame, towards the MRI pose
                    for k in (3, 4, 5):
                        tau[vs + k] = (-HOLD_TRANSLATION_K_N_PER_M * x[qs + k]
                                       - HOLD_TRANSLATION_C_N_S_PER_M * x[nq + vs + k])
                    continue
                k, path = slots[name]
                target = 0.0 if where == "hinge" else np.interp(flexion, f, path)
                tau[vs + k] = (-HOLD_K_N_M_PER_RAD * (x[qs + k] - target)
                               - HOLD_C_N_M_S_PER_RAD * x[nq + vs + k])
            out.SetFromVector(tau)

    return Hold()


class _Instrument:
    """gait_acl's knee instrument plus a state logger (and the hold springs, if any)."""

    def __init__(self, inner, knee_config, hold):
        self.inner, self.knee_config, self.hold = inner, knee_config, hold
        self.num_force_inputs = getattr(inner, "num_force_inputs", 0)

    def __call__(self, builder, fb, info):
        from pydrake.systems.primitives import LogVectorOutput

        logs = self.inner(builder, fb, info) if self.inner is not None else {}
        nx = fb.plant.num_positions() + fb.plant.num_velocities()
        logs["state"] = (LogVectorOutput(fb.plant.get_state_output_port(), builder, 0.01), [f"x{i}" for i in range(nx)])
        if self.hold and fb.knee is not None:
            h = builder.AddSystem(_hold_system(fb, self.knee_config, self.hold))
            builder.Connect(fb.plant.get_state_output_port(), h.get_input_port(0))
            fb.knee.connect_generalized_force(builder, h.get_output_port(0))
        self.fb = fb
        return logs


def _rotvec_deg(R):
    from scipy.spatial.transform import Rotation

    return np.degrees(Rotation.from_matrix(R).as_rotvec())


def analyse(fb, scenario, T) -> dict:
    """The roll measures of one run (see the module docstring)."""
    from scipy.interpolate import CubicSpline

    from knee_drake.gait.ground import foot_contact_stiffness_N_per_m
    from knee_drake.gait.reference import reference_motion

    plant = fb.plant
    nq = plant.num_positions()
    t = np.asarray(T["trial_time_s"])
    X = np.column_stack([T[f"x{i}"] for i in range(nq)])
    t_ik, Q, _ = reference_motion(fb, scenario.gait)
    ref = CubicSpline(t_ik, Q, axis=0)
    k = foot_contact_stiffness_N_per_m(fb)
    pelvis = plant.GetBodyByName("pelvis", fb.model)
    calcn_r = plant.GetBodyByName("calcn_r", fb.model)
    ctx, ctx_ref = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    q_default = plant.GetPositions(ctx_ref).copy()

    def foot_in_pelvis(c):
        return pelvis.EvalPoseInWorld(c).rotation().matrix().T @ calcn_r.EvalPoseInWorld(c).rotation().matrix()

    rows = []
    for j in range(len(t)):
        fb.set_coordinates(ctx_ref, dict(zip(fb.coordinates, ref(t[j]))))  # knee rotations at 0 (default)
        R_ref = foot_in_pelvis(ctx_ref)
        plant.SetPositions(ctx, X[j])
        loads = {n: k * max(0.0, -p[2]) for n, p in fb.sphere_bottoms_world(ctx).items()}
        row = {"t": t[j], "loads": loads, "chain_deg": _rotvec_deg(foot_in_pelvis(ctx) @ R_ref.T)}
        if fb.knee is not None:
            row["knee_deg"] = np.degrees(fb.knee.jcs(ctx))
            q = X[j].copy()
            q[fb.knee.q_start:fb.knee.q_start + 6] = q_default[fb.knee.q_start:fb.knee.q_start + 6]
            q[fb.index["knee_angle_r"][0]] = X[j, fb.index["knee_angle_r"][0]]
            plant.SetPositions(ctx, q)
            row["chain_knee_rotations_removed_deg"] = _rotvec_deg(foot_in_pelvis(ctx) @ R_ref.T)
        rows.append(row)
    list_err = np.asarray(T["pelvis_list_deg"]) - np.asarray(T["pelvis_list_ref_deg"])
    rot_err = np.asarray(T["pelvis_rotation_deg"]) - np.asarray(T["pelvis_rotation_ref_deg"])

    def at(tt, arr):
        return float(arr[int(np.argmin(np.abs(t - tt)))])

    stance = (t >= 0.65) & (t <= 1.41)
    left = (t >= 1.45) & (t <= 1.85)
    tot = sum(sum(v for n, v in rows[j]["loads"].items() if "_l_" in n) for j in np.nonzero(left)[0])
    share = {s: sum(rows[j]["loads"][f"{b}_l_{s}"] for j in np.nonzero(left)[0]) / tot
             for b, s in (("calcn", "heel"), ("calcn", "forefoot_medial"), ("calcn", "forefoot_lateral"), ("toes", "toe"))}
    out = {"list_error_deg": {f"{tt:.2f}": at(tt, list_err) for tt in (0.9, 1.25, 1.41, 1.85)},
           "pelvis_rotation_error_deg_at_1.36": at(1.36, rot_err),
           "left_single_stance_load_share": share,
           "right_foot_in_pelvis_frontal_error_deg": {f"{tt:.2f}": float(rows[int(np.argmin(np.abs(t - tt)))]["chain_deg"][0])
                                                      for tt in (0.9, 1.25, 1.36)}}
    if fb.knee is not None:
        kd = np.array([r["knee_deg"] for r in rows])
        out["right_stance_knee_adduction_deg"] = [float(kd[stance, 1].min()), float(kd[stance, 1].max())]
        out["right_stance_knee_internal_rotation_deg"] = [float(kd[stance, 2].min()), float(kd[stance, 2].max())]
        out["right_foot_in_pelvis_frontal_error_knee_rotations_removed_deg"] = {
            f"{tt:.2f}": float(rows[int(np.argmin(np.abs(t - tt)))]["chain_knee_rotations_removed_deg"][0])
            for tt in (0.9, 1.25, 1.36)}
    return out


def run_one(name, mode):
    from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
    from knee_drake.gait.analysis import gait_cycle_timing
    from knee_drake.gait.detailed_knee import DetailedKnee, KneeGaitInstrument, tone_profile
    from knee_drake.gait.tracking import run_forward, run_tracking

    overrides, hold = RUNS[name]
    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml",
                           ["gait.conditions=[intact]", "output.plots=false", f"gait.mode={mode}"] + overrides)
    cfg = sc.gait
    detailed = cfg.right_knee == "detailed"
    inner = None
    if detailed:
        tone = tone_profile(cfg, cfg.start_s, cfg.start_s + cfg.duration_s)
        inner = KneeGaitInstrument(tone, cfg.knee_muscle_gamma).for_knee(sc.knee)
    inst = _Instrument(inner, sc.knee, hold)
    c0 = time.process_time()
    fn = run_forward if mode == "forward" else run_tracking
    T = fn(sc, instrument=inst, knee=DetailedKnee if detailed else None).timeseries
    cpu = time.process_time() - c0
    timing = gait_cycle_timing(T["trial_time_s"], T["grf_right_z_N"], T["grf_left_z_N"])
    return {"name": name, "cpu_s": cpu, "events_s": timing["events_s"], "cycle_s": timing["duration_s"],
            **analyse(inst.fb, sc, T)}


def table(results, mode) -> str:
    lines = [f"# The frontal roll of the detailed-knee walk ({mode} stage, gait_acl intact)", "",
             "Generated by `benchmarks/gait_roll.py` (docs/gait.md, \"Round 3\"). subject01: right strike "
             "0.618 s, left toe-off 0.788, left strike 1.247, right toe-off 1.410, next right strike 1.853 "
             "(cycle 1.235 s, band 1.173–1.297 s).", "",
             "| run | R strike | L toe-off | L strike | R toe-off | next R strike | cycle, s | list error at 0.90 / 1.25 / "
             "1.41 / 1.85 s, deg | pelvis rotation error at 1.36 s, deg | knee adduction / internal rotation in the "
             "right stance, deg | right foot-in-pelvis frontal error at 0.90 / 1.25 / 1.36 s, deg (knee rotations "
             "set to 0) | left single stance: heel / medial / lateral forefoot / toe share | CPU, s |",
             "|---|---:|---:|---:|---:|---:|---:|---|---:|---|---|---|---:|"]
    for r in results:
        ev = r["events_s"]
        le = " / ".join(f"{v:+.1f}" for v in r["list_error_deg"].values())
        ch = " / ".join(f"{v:+.1f}" for v in r["right_foot_in_pelvis_frontal_error_deg"].values())
        if "right_foot_in_pelvis_frontal_error_knee_rotations_removed_deg" in r:
            ch += " (" + " / ".join(f"{v:+.1f}" for v in
                                    r["right_foot_in_pelvis_frontal_error_knee_rotations_removed_deg"].values()) + ")"
        kn = "—"
        if "right_stance_knee_adduction_deg" in r:
            a, i = r["right_stance_knee_adduction_deg"], r["right_stance_knee_internal_rotation_deg"]
            kn = f"{a[0]:+.1f}…{a[1]:+.1f} / {i[0]:+.1f}…{i[1]:+.1f}"
        sh = " / ".join(f"{v:.2f}" for v in r["left_single_stance_load_share"].values())
        lines.append(f"| {r['name']} | {ev['right_heel_strike']:.2f} | {ev['left_toe_off']:.2f} | "
                     f"{ev['left_heel_strike']:.2f} | {ev['right_toe_off']:.2f} | {ev['next_right_heel_strike']:.2f} | "
                     f"{r['cycle_s']:.2f} | {le} | {r['pelvis_rotation_error_deg_at_1.36']:+.1f} | {kn} | {ch} | {sh} | "
                     f"{r['cpu_s']:.0f} |")
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", default="tracking", choices=("tracking", "forward"))
    ap.add_argument("--only", action="append", choices=list(RUNS))
    ap.add_argument("--out", default=str(REPO / "benchmarks" / "gait_roll.md"))
    args = ap.parse_args()
    results = [run_one(n, args.mode) for n in (args.only or RUNS)]
    Path(args.out).write_text(table(results, args.mode))
    Path(args.out).with_suffix(".json").write_text(json.dumps(results, indent=1, default=float))
    print(table(results, args.mode))


if __name__ == "__main__":
    main()
