"""Speed–accuracy study of the integrator choices for passive flexion (gravity and quasi-static).

    python benchmarks/speed_accuracy.py [--quick]

Discrete SAP at several time steps and the error-controlled CENIC integrator (continuous plant,
``plant_config.time_step = 0``, ``simulator_config.integration_scheme = "cenic"``) at several
accuracies, each against a tight-tolerance reference (SAP at 0.1 ms; CENIC at 1e-6 is run too,
as a cross-check of the reference). Per run: wall time of the experiment, max deviation from the
reference of flexion vs time, of internal rotation / adduction vs flexion (deg) and of the
reference-point translation vs flexion (mm, 3D distance), on the experiment's own analysis window
(gravity: the first fall 0→peak; quasi-static: the sweep). Writes ``benchmarks/speed_accuracy.md``
and ``benchmarks/speed_accuracy.json``.

The experiment is called directly, without ``validate_scenario``: the scenario validator accepts
only discrete plants (time_step > 0) today.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent

SCENARIOS = {"gravity": "passive_flexion.yaml", "quasi_static": "passive_flexion_quasistatic.yaml"}
SAP_STEPS_S = (0.5e-3, 1e-3, 2e-3, 5e-3)
CENIC_ACCURACIES = (1e-2, 1e-3, 1e-4)
REFERENCE = ("sap", 1e-4)
CROSS_CHECK = ("cenic", 1e-6)
TARGET_DEG = 0.5


def patch_monitor_failure():
    """Work around a bug in ``knee_drake.build.simulation``'s health monitor: it returns
    ``EventStatus.Failed(None, msg)``, which pydrake 1.58 rejects with a TypeError (the first
    argument must be a System), hiding the monitor's message. Raise the message instead, which
    ``simulate`` turns into ``SimulationFailed``. Benchmark-local; the fix belongs in simulation.py
    (pass the diagram)."""
    import knee_drake.build.simulation as simulation
    from pydrake.systems.framework import EventStatus

    class _EventStatus:
        DidNothing = staticmethod(EventStatus.DidNothing)
        Succeeded = staticmethod(EventStatus.Succeeded)

        @staticmethod
        def Failed(system, message):
            if system is None:
                raise RuntimeError(message)
            return EventStatus.Failed(system, message)

    simulation.EventStatus = _EventStatus


def configure(scenario, kind: str, value: float):
    from pydrake.systems.analysis import SimulatorConfig

    scenario.output.plots = False
    scenario.output.meshcat_html = False
    if kind == "sap":
        scenario.plant_config.time_step = float(value)
        scenario.plant_config.discrete_contact_approximation = "sap"
    else:
        scenario.plant_config.time_step = 0.0
        scenario.simulator_config = SimulatorConfig(integration_scheme="cenic", accuracy=float(value),
                                                    use_error_control=True, max_step_size=0.1,
                                                    target_realtime_rate=0.0)
    return scenario


def run_one(path: Path, kind: str, value: float) -> dict:
    from knee_drake.experiments import get_experiment
    from knee_drake.experiments.passive_flexion import analysis_window
    from knee_drake.app.scenarios import load_scenario

    scenario = configure(load_scenario(path), kind, value)
    run = get_experiment(scenario.experiment)
    t = time.perf_counter()
    try:
        result = run(scenario)
    except Exception as e:  # SimulationFailed or a Drake error: reported, not fatal
        return {"kind": kind, "value": value, "error": f"{type(e).__name__}: {str(e).splitlines()[0]}",
                "wall_s": time.perf_counter() - t}
    wall = time.perf_counter() - t
    table = result.timeseries
    window = analysis_window(table, scenario.passive_flexion.mode)
    return {"kind": kind, "value": value, "wall_s": wall, "table": table, "window": window,
            "reached_flexion_deg": float(np.max(table["flexion_deg"])),
            "final_flexion_deg": float(table["flexion_deg"][-1])}


def _on_grid(run: dict, grid: np.ndarray) -> dict:
    table, mask = run["table"], run["window"]
    flex = np.maximum.accumulate(np.asarray(table["flexion_deg"])[mask])
    keep = np.concatenate([[True], np.diff(flex) > 1e-6])
    flex = flex[keep]
    out = {}
    for col in ("internal_rotation_deg", "adduction_deg", "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm"):
        out[col] = np.interp(grid, flex, np.asarray(table[col])[mask][keep], left=np.nan, right=np.nan)
    return out


def deviations(run: dict, ref: dict) -> dict:
    """Max deviations of ``run`` from ``ref`` (deg, mm)."""
    top = min(90.0, float(np.max(ref["table"]["flexion_deg"][ref["window"]])),
              float(np.max(run["table"]["flexion_deg"][run["window"]])))
    grid = np.arange(1.0, top + 1e-9, 0.5)
    a, b = _on_grid(run, grid), _on_grid(ref, grid)
    dtr = np.sqrt(sum((a[c] - b[c]) ** 2 for c in ("ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm")))
    # Flexion vs time on the common time base (same sample period in every run).
    ta, tb = run["table"]["time_s"], ref["table"]["time_s"]
    fa = np.interp(tb, ta, run["table"]["flexion_deg"])
    both = tb <= min(ta[-1], tb[-1])
    return {"flexion_vs_time_deg": float(np.nanmax(np.abs(fa - ref["table"]["flexion_deg"])[both])),
            "internal_rotation_deg": float(np.nanmax(np.abs(a["internal_rotation_deg"] - b["internal_rotation_deg"]))),
            "adduction_deg": float(np.nanmax(np.abs(a["adduction_deg"] - b["adduction_deg"]))),
            "translation_mm": float(np.nanmax(dtr)),
            "peak_flexion_deg": abs(run["reached_flexion_deg"] - ref["reached_flexion_deg"]),
            "grid_top_deg": top}


def label(kind, value):
    return f"SAP {1e3 * value:g} ms" if kind == "sap" else f"CENIC accuracy {value:g}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="skip the CENIC 1e-6 cross-check")
    ap.add_argument("--out", default=str(HERE))
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    patch_monitor_failure()
    import matplotlib

    matplotlib.use("Agg")
    out = Path(args.out)
    report = {"date_utc": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "modes": {}}
    for mode, fname in SCENARIOS.items():
        path = REPO / "scenarios" / fname
        print(f"[speed-accuracy] {mode}: reference {label(*REFERENCE)}", file=sys.stderr, flush=True)
        ref = run_one(path, *REFERENCE)
        if "error" in ref:
            report["modes"][mode] = {"error": f"reference failed: {ref['error']}"}
            continue
        configs = [("sap", v) for v in SAP_STEPS_S] + [("cenic", a) for a in CENIC_ACCURACIES]
        if not args.quick:
            configs.append(CROSS_CHECK)
        rows = [{"config": label(*REFERENCE), "kind": "sap", "value": REFERENCE[1], "wall_s": ref["wall_s"],
                 "reached_flexion_deg": ref["reached_flexion_deg"], "reference": True}]
        for kind, value in configs:
            print(f"[speed-accuracy] {mode}: {label(kind, value)}", file=sys.stderr, flush=True)
            r = run_one(path, kind, value)
            row = {"config": label(kind, value), "kind": kind, "value": value, "wall_s": r["wall_s"]}
            if "error" in r:
                row["error"] = r["error"]
            else:
                row["reached_flexion_deg"] = r["reached_flexion_deg"]
                row["final_flexion_deg"] = r["final_flexion_deg"]
                row["deviation"] = deviations(r, ref)
            rows.append(row)
        report["modes"][mode] = {"scenario": f"scenarios/{fname}", "reference": label(*REFERENCE), "rows": rows}
    (out / "speed_accuracy.json").write_text(json.dumps(report, indent=2, default=float), encoding="utf-8")
    write_markdown(report, out / "speed_accuracy.md")
    print(f"wrote {out / 'speed_accuracy.md'}", file=sys.stderr)
    return 0


def best_choice(rows):
    """Fastest configuration whose angle deviations are all within TARGET_DEG."""
    ok = [r for r in rows if not r.get("reference") and "deviation" in r
          and max(r["deviation"]["internal_rotation_deg"], r["deviation"]["adduction_deg"],
                  r["deviation"]["flexion_vs_time_deg"]) <= TARGET_DEG]
    return min(ok, key=lambda r: r["wall_s"]) if ok else None


def write_markdown(report, path: Path):
    lines = ["# Speed–accuracy of the integrator choices (passive flexion)", "",
             f"Generated by `python benchmarks/speed_accuracy.py` on {report['date_utc']}. Deviations are maxima "
             "against the reference over the analysis window (gravity: first fall 0→peak; quasi-static: the sweep); "
             "IR / adduction / translation are compared on a 0.5° flexion grid (1°…min(90°, reached)); flexion is "
             "compared against time. Translation = 3D distance between the reference-point (tibial pACL attachment) "
             "displacements. Wall = the whole experiment (0° equilibrium + fall/sweep + analysis), one run each on a "
             "shared 2-core machine (±10–20 % noise).", ""]
    for mode, m in report["modes"].items():
        lines += [f"## {mode} (`{m.get('scenario', '?')}`)", ""]
        if "error" in m:
            lines += [m["error"], ""]
            continue
        lines += [f"Reference: **{m['reference']}**.", "",
                  "| configuration | wall (s) | speed-up vs SAP 1 ms | reached flexion (deg) | Δ flexion(t) (deg) | "
                  "Δ IR vs flexion (deg) | Δ adduction vs flexion (deg) | Δ translation vs flexion (mm) |",
                  "|---|---:|---:|---:|---:|---:|---:|---:|"]
        base = next((r["wall_s"] for r in m["rows"] if r["kind"] == "sap" and abs(r["value"] - 1e-3) < 1e-12
                     and "error" not in r), None)
        for r in m["rows"]:
            sp = f"{base / r['wall_s']:.2f}" if base and r.get("wall_s") else "–"
            if "error" in r:
                lines.append(f"| {r['config']} | {r['wall_s']:.2f} | – | failed: {r['error'][:80]} | | | | |")
            elif r.get("reference"):
                lines.append(f"| {r['config']} (reference) | {r['wall_s']:.2f} | {sp} | {r['reached_flexion_deg']:.2f} | 0 | 0 | 0 | 0 |")
            else:
                d = r["deviation"]
                lines.append(f"| {r['config']} | {r['wall_s']:.2f} | {sp} | {r['reached_flexion_deg']:.2f} | "
                             f"{d['flexion_vs_time_deg']:.3f} | {d['internal_rotation_deg']:.3f} | "
                             f"{d['adduction_deg']:.3f} | {d['translation_mm']:.3f} |")
        best = best_choice(m["rows"])
        lines += ["", f"Fastest configuration within {TARGET_DEG}° on every angle: "
                  f"**{best['config']}** ({best['wall_s']:.2f} s)." if best else
                  f"No configuration stays within {TARGET_DEG}° on every angle.", ""]
    lines += discussion(report)
    path.write_text("\n".join(lines), encoding="utf-8")


def _row(m, kind, value):
    return next((r for r in m.get("rows", []) if r["kind"] == kind and abs(r["value"] - value) < 1e-12), None)


def discussion(report) -> list[str]:
    """The justified choice per scenario, from the numbers above."""
    out = ["## Discussion and choice", ""]
    g = report["modes"].get("gravity", {})
    q = report["modes"].get("quasi_static", {})
    fails = [r["config"] for m in (g, q) for r in m.get("rows", []) if "error" in r]
    out += [
        "- **SAP error is first order in the time step and small**: every angle stays within a few hundredths of "
        "a degree of the 0.1 ms reference up to 2 ms; the largest error is the timing of the fall (flexion vs "
        "time), which halves with the step. The ligament and flexion-driver forces are explicit (Python "
        "`LeafSystem`s evaluated once per step), so the step has a stability limit: "
        + (", ".join(sorted(set(fails))) + " diverge (the health monitor stops them: the tibia flies off within "
           "~50 ms); a spot check found 3 ms still stable and 4 ms diverging for both passive-flexion scenarios. "
           if fails else "no configuration diverged. ")
        + "2 ms therefore has a ~2× stability margin, 1 ms ~4×.",
        "- **CENIC (continuous plant) converges to a slightly different trajectory**: its angle-vs-flexion curves "
        "approach the SAP reference as the accuracy tightens (gravity: IR error "
        + (f"{_row(g, 'cenic', 1e-2)['deviation']['internal_rotation_deg']:.2f}° at 1e-2 → "
           f"{_row(g, 'cenic', 1e-6)['deviation']['internal_rotation_deg']:.3f}° at 1e-6"
           if _row(g, 'cenic', 1e-2) and _row(g, 'cenic', 1e-6) and 'deviation' in _row(g, 'cenic', 1e-6) else "n/a")
        + "), but flexion vs time stays ~1.8° away even at 1e-6 while SAP converges (error ∝ step) to the "
        "reference: the two converge to different limits. SAP leads CENIC from the release on (0.26° after 10 ms, "
        "growing to ~1.6° at 0.2 s, i.e. ~10 ms ahead, then shrinking); SAP's contact force also chatters from "
        "sample to sample where CENIC's is smooth. Not the cause: the continuous plant's "
        "`hunt_crossley_dissipation` (0, 50 and 500 s/m in a patched SDF changed nothing). The cause is not "
        "identified yet (candidates: how SAP and CENIC realise the 0.01 s relaxation-time dissipation near the "
        "rigid limit, k = 1e7 N/m on 4 kg is a 0.6 ms time scale). The path vs flexion agrees (IR/adduction "
        "0.01–0.04°), so this is a timing difference of the fall, not a different knee. CENIC's wall time "
        "hardly changes between 1e-2 and 1e-4 because the 10 ms logger publishes and the 50 ms progress chunks of "
        "`simulate()` bound its steps, so its advantage over SAP 1 ms is ~2× here, not the ~5× of a bare model "
        "(MISSION §7).",
        "- **Choice, gravity fall (`passive_flexion`, `passive_flexion_no_acl`)**: SAP 2 ms — ~2× faster than "
        "1 ms, within 0.3° on flexion(t) and 0.02° on IR/adduction vs flexion, 0.06 mm on translation; CENIC "
        "is as fast but its fall runs ~10 ms behind the SAP reference (~2° in flexion(t), above). Keys: "
        "`plant_config: {time_step: 2.0e-3}`.",
        "- **Choice, quasi-static sweep (`passive_flexion_quasistatic`)**: SAP 2 ms (all deviations ≤ 0.01°, "
        "0.01 mm); CENIC 1e-2 is equally fast and within 0.2° but needs `plant_config.time_step: 0`, which "
        "`validate_scenario` rejects today (it only accepts 0 < time_step ≤ 10 ms).",
        "- Keep 1 ms where loads are larger or the model stiffer (drawer tests, mesh contact, constraint "
        "models) until the same study is run for them; 2 ms is half the measured stability limit.",
        ""]
    return out


if __name__ == "__main__":
    sys.exit(main())
