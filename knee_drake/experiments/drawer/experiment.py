"""E4/E5 clinical laxity tests on the knee alone: anterior and posterior drawer, Lachman,
rotational drawer, with the flexion rig or the thesis's foot hold, and Butler's sequential
sectioning (``experiment: drawer``, the ``drawer`` section of the scenario). Translations in mm
along the tibia's anterior axis, loads in N, torques in N·m. The rig, the procedure and what the
battery measured: docs/drawer_findings.md."""

from __future__ import annotations

import time

import numpy as np

from knee_drake.experiments.drawer.figures import drawer_figures
from knee_drake.experiments.drawer.protocol import sectioning_subtests, subtests
from knee_drake.experiments.drawer.subtest import run_subtest
from knee_drake.experiments.drawer.summary import summarise
from knee_drake.experiments.result import ExperimentResult


def run(scenario, progress=None, meshcat=None) -> ExperimentResult:
    """Run every sub-test of ``scenario.drawer`` (conditions × axial torques × angles)."""
    cfg = scenario.drawer
    tests = subtests(cfg)
    results = []
    wall0 = time.perf_counter()
    for i, test in enumerate(tests):
        def sub_progress(f, msg, i=i):
            if progress is not None:
                progress((i + f) / len(tests), f"sub-test {i + 1}/{len(tests)}: {msg}")
        results.append(run_subtest(scenario, test, sub_progress))
    # Sequential sectioning: the listed knees driven to the intact knee's translation at load_N.
    n_force = len(results)
    sect_tests = sectioning_subtests(cfg, [r["row"] for r in results], n_force)
    for k, test in enumerate(sect_tests):
        def sub_progress(f, msg, k=k):
            if progress is not None:
                progress(1.0, f"sectioning {k + 1}/{len(sect_tests)}: {msg}")
        results.append(run_subtest(scenario, test, sub_progress))
    wall = time.perf_counter() - wall0
    all_bundles = []
    for r in results:
        for n in r["bundles"]:
            if n not in all_bundles:
                all_bundles.append(n)
    table = _concat([r["table"] for r in results], all_bundles)
    rows = [r["row"] for r in results[:n_force]]
    summary = summarise(scenario, rows, wall, [r["wall_time_s"] for r in results],
                        [r["row"] for r in results[n_force:]])
    figures = drawer_figures(table, summary) if scenario.output.plots else {}
    if progress is not None:
        progress(1.0, "done")
    return ExperimentResult(timeseries=table, summary=summary, figures=figures)


def _concat(tables: list[dict], all_bundles: list[str]) -> dict:
    """One table from the sub-tests' tables; a bundle absent from a sub-test (removed) has force 0
    and NaN strain/length there."""
    cols = []
    for t in tables:
        for k in t:
            if k not in cols:
                cols.append(k)
    out = {}
    for k in cols:
        parts = []
        for t in tables:
            n = len(t["time_s"])
            if k in t:
                parts.append(np.asarray(t[k], dtype=float))
            else:
                parts.append(np.zeros(n) if k.startswith("force_") else np.full(n, np.nan))
        out[k] = np.concatenate(parts)
    lead = ["test", "condition_code", "test_flexion_deg", "test_axial_torque_N_m", "time_s", "load_N",
            "axial_torque_N_m", "translation_mm", "translation_femur_axes_mm"]
    return {k: out[k] for k in lead + [c for c in cols if c not in lead]}
