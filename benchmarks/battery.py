"""The thesis battery timed as one number (issue #18 acceptance: "under 10 s wall").

The battery: passive flexion on the spherical knee (M1, ``passive_flexion``) and on the derived
constraint-based knee (M2, ``passive_flexion_constraint``), the extension exercise (``extension``),
the drawer table (``drawer_anterior``: 0/30/60/90° x intact/no ACL with sequential sectioning) and
the rotational drawer (``drawer_rotational``). Each scenario's experiment ``run()`` exactly as
``knee-drake run`` calls it (plots off, no Meshcat, no run folder), one after the other in one
process, after one untimed warm-up of the imports and numba kernels (a short passive flexion run).
Reports wall and process CPU seconds per scenario and in total; the machine is shared, so the CPU
column is the stable one.

``--workers 2``: the members run in that many processes (forked from the warmed-up parent, so each
starts with the imports and kernels loaded), longest first; the battery's wall is then the time
from the first start to the last finish (the acceptance number: the battery's wall on 2 cores).

    python benchmarks/battery.py [--repeat 1] [--workers 1] [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))  # measure this tree's knee_drake

BATTERY = ("passive_flexion", "passive_flexion_constraint", "extension", "drawer_anterior", "drawer_rotational")
#: Start order with several workers: longest first (measured CPU, benchmarks/RESULTS.md), so the
#: short members fill the other core while the longest runs.
LONGEST_FIRST = ("drawer_anterior", "drawer_rotational", "extension", "passive_flexion_constraint", "passive_flexion")


def _scenario(name: str, overrides=()):
    from knee_drake.app.scenarios import load_and_validate

    sc = load_and_validate(REPO / "scenarios" / f"{name}.yaml", ["output.plots=false", *overrides])
    sc.output.meshcat_html = False
    return sc


def _run_one(name: str) -> tuple[str, float, float]:
    """One member's experiment run(): (name, wall s, CPU s of this process)."""
    from knee_drake.experiments import get_experiment

    sc = _scenario(name)
    run = get_experiment(sc.experiment)
    w, c = time.perf_counter(), time.process_time()
    run(sc)
    return name, time.perf_counter() - w, time.process_time() - c


def run_battery(repeat: int = 1, workers: int = 1) -> dict:
    import warnings

    warnings.filterwarnings("ignore")
    import matplotlib

    matplotlib.use("Agg")
    from knee_drake.experiments import get_experiment

    warm = _scenario("passive_flexion")
    get_experiment(warm.experiment)(warm)  # imports, numba cache loads, mesh boxes: not timed
    rows = {name: {"wall_s": [], "cpu_s": []} for name in BATTERY}
    battery_wall = []
    for _ in range(repeat):
        w0 = time.perf_counter()
        if workers <= 1:
            results = [_run_one(name) for name in BATTERY]
        else:  # fork: the children inherit the warmed-up imports and kernels
            with multiprocessing.get_context("fork").Pool(workers) as pool:
                results = list(pool.imap_unordered(_run_one, LONGEST_FIRST, chunksize=1))
        battery_wall.append(time.perf_counter() - w0)
        for name, w, c in results:
            rows[name]["wall_s"].append(w)
            rows[name]["cpu_s"].append(c)
    best = {k: {"wall_s": min(v["wall_s"]), "cpu_s": min(v["cpu_s"])} for k, v in rows.items()}
    return {"scenarios": best, "runs": rows, "workers": workers, "battery_wall_s": min(battery_wall),
            "battery_wall_runs_s": battery_wall, "total_wall_s": sum(r["wall_s"] for r in best.values()),
            "total_cpu_s": sum(r["cpu_s"] for r in best.values())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="battery repetitions; the best per scenario is kept")
    ap.add_argument("--workers", type=int, default=1, help="processes the members run in (2 = both cores)")
    ap.add_argument("--json", default=None)
    args = ap.parse_args(argv)
    load0 = os.getloadavg()
    res = run_battery(args.repeat, args.workers)
    res["load_before"], res["load_after"] = load0, os.getloadavg()
    for name, r in res["scenarios"].items():
        print(f"{name:<28} wall {r['wall_s']:7.2f} s   CPU {r['cpu_s']:7.2f} s")
    print(f"{'sum of the members':<28} wall {res['total_wall_s']:7.2f} s   CPU {res['total_cpu_s']:7.2f} s   "
          f"(load average {load0[0]:.1f} -> {res['load_after'][0]:.1f} on {os.cpu_count()} CPUs)")
    print(f"{'battery wall':<28} wall {res['battery_wall_s']:7.2f} s   ({res['workers']} worker"
          f"{'s' if res['workers'] > 1 else ''}, first start to last finish)")
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
