"""Step-size study of a passive-flexion scenario against its regression reference (issue #18).

    python benchmarks/step_size_study.py [--scenario passive_flexion] [--steps-ms 2,3,4,5,8,10]
        [--drive-damping explicit] [--repeats 2] [--out /tmp/step_study]

For each SAP time step (and flexion-rig damping form, ``passive_flexion.drive_damping``) the scenario
runs as the regression test runs it (``output.plots=false``). Per configuration:

- the summary against ``tests/references/<scenario>.json``, split by unit: the largest |Δ| of the
  leaves in degrees (``*_deg``, angle comparisons), millimetres (``*_mm``, shifts, reference-point
  RMS) and newtons (``*_N``, contact-force comparisons) — issue #18's tolerance is 0.05° / 0.05 mm /
  0.5 N — plus the largest relative |Δ| of the unitless leaves (strains, relative lengths) and the
  booleans / discrete flexion angles that changed;
- the curves against the scenario's own time step run in this process (the reference's): flexion vs
  time, internal rotation, adduction, the reference point's three translations and the two contact
  forces vs flexion (first fall / sweep, 1° grid), max |Δ|;
- CPU (``time.process_time``) and wall of the whole ``run()`` (build + equilibrium + fall +
  analysis), minimum of ``--repeats`` runs, the configurations interleaved round by round.

Writes ``<out>/step_size_study.json`` and prints a Markdown table. A failed run (health monitor)
is reported with its message.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import warnings
from pathlib import Path

import numpy as np

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "tests"))

CURVES = ("internal_rotation_deg", "adduction_deg", "ref_anterior_mm", "ref_proximal_mm", "ref_medial_mm",
          "contact_medial_N", "contact_lateral_N")


def unit_of(key: str) -> str:
    """The unit class of a flattened summary key: deg, mm, N, bool or 1 (unitless)."""
    k = key.lower()
    if k.endswith(".inside") or k.endswith("isometric") or k in ("settled", "locked_before_80deg") or \
            k.endswith("gt_lateral_at_0") or k.endswith("falls_with_flexion"):
        return "bool"
    if "_deg" in k or "flexion]" in k or "adduction" in k or "rotation" in k:
        return "deg"
    if "_mm" in k or "shift" in k or "reference_point" in k:
        return "mm"
    if "_n." in k or k.endswith("_n") or "contact_force]" in k or "_n_" in k:
        return "N"
    return "1"


def summary_deltas(ref: dict, got: dict) -> dict:
    out = {"deg": 0.0, "mm": 0.0, "N": 0.0, "rel_unitless": 0.0, "changed_bools": [], "worst": {}}
    for key, r in ref.items():
        if key.startswith(("versions", "knee.bundles", "comparisons.", "wall_time")) or key not in got:
            continue
        g = got[key]
        u = unit_of(key)
        if u == "bool" or not isinstance(r, float) or not isinstance(g, float):
            if g != r:
                out["changed_bools"].append(f"{key}: {r} -> {g}")
            continue
        d = abs(g - r)
        if u == "1":
            d = d / max(abs(r), 1e-12)
            if d > out["rel_unitless"]:
                out["rel_unitless"], out["worst"]["1"] = d, key
        elif d > out[u]:
            out[u], out["worst"][u] = d, key
    return out


def run_once(path: Path, overrides: list[str]) -> dict:
    import regression
    from knee_drake.app.scenarios import load_and_validate
    from knee_drake.experiments import get_experiment
    from knee_drake.experiments.passive_flexion import analysis_window

    scenario = load_and_validate(path, overrides + ["output.plots=false"])
    w, c = time.perf_counter(), time.process_time()
    try:
        result = get_experiment(scenario.experiment)(scenario)
    except Exception as e:  # SimulationFailed: reported, not fatal
        return {"error": f"{type(e).__name__}: {str(e).splitlines()[0]}",
                "cpu_s": time.process_time() - c, "wall_s": time.perf_counter() - w}
    cpu, wall = time.process_time() - c, time.perf_counter() - w
    summary = json.loads(json.dumps(result.summary, default=regression._jsonable))
    table = {k: np.asarray(result.timeseries[k]) for k in ("time_s", "flexion_deg") + CURVES if k in result.timeseries}
    return {"cpu_s": cpu, "wall_s": wall, "flat": regression.flatten(summary), "table": table,
            "window": analysis_window(result.timeseries, scenario.passive_flexion.mode),
            "time_step_s": scenario.plant_config.time_step}


def curve_deltas(run: dict, base: dict) -> dict:
    def on_grid(r, grid):
        t, m = r["table"], r["window"]
        flex = np.maximum.accumulate(t["flexion_deg"][m])
        keep = np.concatenate([[True], np.diff(flex) > 1e-6])
        return {c: np.interp(grid, flex[keep], t[c][m][keep], left=np.nan, right=np.nan) for c in CURVES if c in t}

    top = min(90.0, float(np.max(run["table"]["flexion_deg"][run["window"]])),
              float(np.max(base["table"]["flexion_deg"][base["window"]])))
    grid = np.arange(1.0, top + 1e-9, 1.0)
    a, b = on_grid(run, grid), on_grid(base, grid)
    out = {c: float(np.nanmax(np.abs(a[c] - b[c]))) for c in a}
    ta, tb = run["table"]["time_s"], base["table"]["time_s"]
    both = tb <= min(ta[-1], tb[-1])
    fa = np.interp(tb[both], ta, run["table"]["flexion_deg"])
    out["flexion_vs_time_deg"] = float(np.max(np.abs(fa - base["table"]["flexion_deg"][both])))
    out["grid_top_deg"] = top
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="passive_flexion")
    ap.add_argument("--steps-ms", default="2,3,4,5,8,10")
    ap.add_argument("--drive-damping", default="explicit")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", default="/tmp/step_study")
    args = ap.parse_args(argv)
    warnings.filterwarnings("ignore")
    import matplotlib

    matplotlib.use("Agg")
    path = REPO / "scenarios" / f"{args.scenario}.yaml"
    ref = json.loads((REPO / "tests" / "references" / f"{args.scenario}.json").read_text())
    configs = [(float(s), d) for d in args.drive_damping.split(",") for s in args.steps_ms.split(",")]
    base = run_once(path, ref["overrides"])  # the scenario as written: warm-up and the curves' base
    assert "error" not in base, base
    results = {c: [] for c in configs}
    for rnd in range(args.repeats):
        for ms, damping in configs:
            if results[(ms, damping)] and "error" in results[(ms, damping)][0]:
                continue  # a failed configuration is not repeated
            ov = ref["overrides"] + [f"plant_config.time_step={ms * 1e-3}", f"passive_flexion.drive_damping={damping}"]
            r = run_once(path, ov)
            results[(ms, damping)].append(r)
            print(f"[step-study] round {rnd} {ms} ms {damping}: {r.get('error') or ''} cpu {r['cpu_s']:.3f} s",
                  file=sys.stderr, flush=True)
    rows = []
    for (ms, damping), runs in results.items():
        row = {"time_step_ms": ms, "drive_damping": damping, "cpu_s": min(r["cpu_s"] for r in runs),
               "wall_s": min(r["wall_s"] for r in runs), "runs": len(runs)}
        if "error" in runs[0]:
            row["error"] = runs[0]["error"]
        else:
            row["summary_vs_reference"] = summary_deltas(ref["values"], runs[0]["flat"])
            row["curves_vs_scenario_step"] = curve_deltas(runs[0], base)
        rows.append(row)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    report = {"scenario": args.scenario, "scenario_time_step_s": base["time_step_s"],
              "date_utc": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()), "rows": rows}
    (out / "step_size_study.json").write_text(json.dumps(report, indent=1))
    print(f"| step (ms) | drive damping | CPU (s) | Δ summary deg / mm / N | Δ unitless (rel) | changed | "
          f"Δ flexion(t) | Δ IR | Δ add | Δ ant / prox / med (mm) | Δ contact med / lat (N) |")
    print("|---|---|---:|---|---:|---|---:|---:|---:|---|---|")
    for r in rows:
        if "error" in r:
            print(f"| {r['time_step_ms']:g} | {r['drive_damping']} | {r['cpu_s']:.3f} | failed: {r['error'][:90]} | | | | | | | |")
            continue
        s, c = r["summary_vs_reference"], r["curves_vs_scenario_step"]
        print(f"| {r['time_step_ms']:g} | {r['drive_damping']} | {r['cpu_s']:.3f} | {s['deg']:.3f} / {s['mm']:.3f} / {s['N']:.2f} | "
              f"{s['rel_unitless']:.1e} | {len(s['changed_bools'])} | {c['flexion_vs_time_deg']:.3f} | "
              f"{c['internal_rotation_deg']:.3f} | {c['adduction_deg']:.3f} | {c['ref_anterior_mm']:.3f} / "
              f"{c['ref_proximal_mm']:.3f} / {c['ref_medial_mm']:.3f} | {c['contact_medial_N']:.2f} / {c['contact_lateral_N']:.2f} |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
