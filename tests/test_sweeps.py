"""Parameter sweeps (the package knee_drake.app.sweeps, ``knee-drake sweep``): the sweep file loader, case
expansion, metric selectors, the analysis outputs, and real (shortened) sweeps run locally and
through a Dask LocalCluster, resumed after an interruption, with a failing case."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from knee_drake.app.sweeps.analysis import analyse, sensitivity
from knee_drake.app.sweeps.cases import case_hash, expand_cases
from knee_drake.app.sweeps.metrics import select
from knee_drake.app.sweeps.runner import read_table, run_sweep
from knee_drake.app.sweeps.spec import load_sweep, sweep_from_data
from knee_drake.errors import KneeDrakeError

REPO = Path(__file__).resolve().parents[1]

# Shortened passive flexion: ~2 s per case.
SMALL = {
    "name": "small",
    "base": {"scenario": "passive_flexion",
             "set": ["passive_flexion.duration_s=0.3", "passive_flexion.settle_time_s=0.2",
                     "output.plots=false", "knee.ligaments.edits=[{bundle: pCAPm}]"]},
    "parameters": {"grid": [{"name": "pcapm_slack", "key": "knee.ligaments.edits[0].slack_length_scale",
                             # -1: an impossible edit; the case is recorded FAILED, the others run.
                             "values": [1.0, 1.05, -1.0]}]},
    "metrics": [{"name": "peak_ir", "path": "internal_rotation_deg.peak", "unit": "deg"},
                {"name": "reached", "path": "reached_flexion_deg", "unit": "deg"},
                {"name": "max_strain_pcapm", "path": "max_strain.pCAPm"}],
}


def write_sweep(tmp_path, data, name="sweep.yaml") -> Path:
    p = tmp_path / name
    p.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return p


def grid_sweep(**changes):
    data = {"name": "g", "base": {"scenario": "passive_flexion",
                                  "set": ["knee.ligaments.edits=[{bundle: aACL}, {bundle: pACL}]"]},
            "parameters": {"grid": [
                {"name": "offset", "keys": ["knee.ligaments.edits[0].tibia_offset_mm[0]",
                                            "knee.ligaments.edits[1].tibia_offset_mm[0]"],
                 "values": [-5.0, 0.0, 5.0], "unit": "mm"},
                {"name": "slack", "key": "knee.ligaments.edits[0].slack_length_scale",
                 "linspace": [0.95, 1.05, 2]}]},
            "metrics": [{"name": "ir", "path": "internal_rotation_deg.peak", "unit": "deg"}]}
    data.update(changes)
    return data


# ---------------------------------------------------------------------------
# Loader
# ---------------------------------------------------------------------------


def _error(data) -> str:
    with pytest.raises(KneeDrakeError) as e:
        sweep_from_data(data, source="s.yaml")
    return str(e.value)


def test_loader_errors_name_the_key():
    d = grid_sweep()
    d["parameters"]["grid"][0]["valuez"] = [1]
    msg = _error(d)
    assert "parameters.grid[0].valuez: unknown key 'valuez'" in msg

    d = grid_sweep()
    d["parameters"]["random"] = {"samples": 3, "parameters": [
        {"name": "r", "key": "knee.ligaments.edits[0].stiffness_scale", "distribution": "gamma"}]}
    assert "parameters.random.parameters[0].distribution: must be one of uniform, normal" in _error(d)

    d = grid_sweep()
    d["parameters"]["random"] = {"samples": 3, "parameters": [
        {"name": "r", "key": "knee.ligaments.edits[0].stiffness_scale", "distribution": "uniform",
         "low": 1.2, "high": 0.8}]}
    assert "parameters.random.parameters[0].high: must be > low" in _error(d)

    d = grid_sweep()
    d["parameters"]["grid"][1]["key"] = "knee.ligaments.edits[0].slack_scale"
    msg = _error(d)
    assert "parameters.grid[1] (slack)" in msg and "unknown key 'slack_scale'" in msg

    d = grid_sweep(metrics=[{"name": "x", "path": "table[condition=intact"}])
    assert "metrics[0].path" in _error(d)

    d = grid_sweep(metrics=[{"name": "x", "path": "a.b", "units": "mm"}])
    assert "metrics[0].units: unknown key" in _error(d)

    d = grid_sweep()
    d["base"]["scenario"] = "no_such_scenario"
    assert "base.scenario: scenario 'no_such_scenario' not found" in _error(d)

    d = grid_sweep(analysis={"plots": [{"kind": "heatmap", "metric": "ir", "x": "offset", "y": "nope"}]})
    assert "analysis.plots[0].y: unknown parameter 'nope'" in _error(d)

    d = grid_sweep()
    d["parameters"]["zip"] = [{"name": "a", "key": "passive_flexion.duration_s", "values": [1.0, 2.0]},
                              {"name": "b", "key": "passive_flexion.settle_time_s", "values": [0.1]}]
    assert "parameters.zip: zipped lists must have equal lengths" in _error(d)


def test_cli_sweep_user_errors_exit_2(tmp_path, capsys):
    from knee_drake.app.cli import main
    assert main(["sweep", str(tmp_path / "missing.yaml")]) == 2
    assert "sweep file not found" in capsys.readouterr().err
    bad = write_sweep(tmp_path, grid_sweep(metrics="nope"))
    assert main(["sweep", str(bad)]) == 2
    assert "metrics: expected a non-empty list" in capsys.readouterr().err


# ---------------------------------------------------------------------------
# Case expansion
# ---------------------------------------------------------------------------


def test_grid_is_a_cartesian_product_and_ids_are_scenario_hashes():
    cases = expand_cases(sweep_from_data(grid_sweep(), source="g.yaml"))
    assert [(c.params["offset"], c.params["slack"]) for c in cases] == [
        (-5.0, 0.95), (-5.0, 1.05), (0.0, 0.95), (0.0, 1.05), (5.0, 0.95), (5.0, 1.05)]
    assert len({c.case_id for c in cases}) == 6
    from knee_drake.app.scenarios import load_scenario_text
    s = load_scenario_text(cases[1].scenario_yaml)
    e0, e1 = s.knee.ligaments.edits
    assert (e0.bundle, e1.bundle) == ("aACL", "pACL")
    assert e0.tibia_offset_mm == [-5.0, 0.0, 0.0] and e1.tibia_offset_mm == [-5.0, 0.0, 0.0]
    assert e0.slack_length_scale == 1.05 and e1.slack_length_scale == 1.0
    assert cases[1].case_id == case_hash(cases[1].scenario_yaml)[:16]
    # Same file, same ids (resumability).
    assert [c.case_id for c in expand_cases(sweep_from_data(grid_sweep(), source="g.yaml"))] == \
        [c.case_id for c in cases]


def test_zip_and_random_seeded_reproducible():
    def mc(seed, method="random", n=8):
        d = grid_sweep()
        d["parameters"] = {
            "zip": [{"name": "dur", "key": "passive_flexion.duration_s", "values": [1.0, 2.0]},
                    {"name": "settle", "key": "passive_flexion.settle_time_s", "values": [0.1, 0.2]}],
            "random": {"samples": n, "seed": seed, "method": method, "parameters": [
                {"name": "k", "key": "knee.ligaments.edits[0].stiffness_scale", "distribution": "uniform",
                 "low": 0.8, "high": 1.2},
                {"name": "l0", "key": "knee.ligaments.edits[1].slack_length_scale", "distribution": "normal",
                 "mean": 1.0, "std": 0.02}]}}
        return expand_cases(sweep_from_data(d, source="mc.yaml"))

    a, b, c = mc(1), mc(1), mc(2)
    assert len(a) == 2 * 8
    assert [x.params for x in a] == [x.params for x in b]
    assert [x.params["k"] for x in a] != [x.params["k"] for x in c]
    assert [(x.params["dur"], x.params["settle"]) for x in a[:8]] == [(1.0, 0.1)] * 8
    assert all(0.8 <= x.params["k"] <= 1.2 for x in a)
    assert all(abs(x.params["l0"] - 1.0) < 0.2 for x in a)
    lhs = mc(3, "lhs", n=10)[:10]
    ks = sorted(x.params["k"] for x in lhs)  # Latin hypercube: one sample per tenth
    assert [int((k - 0.8) / 0.04) for k in ks] == list(range(10))


def test_shipped_sweeps_expand():
    acl = load_sweep(REPO / "sweeps" / "acl_graft.yaml")
    cases = expand_cases(acl)
    assert len(cases) == 9 and all(c.error is None for c in cases)
    from knee_drake.app.scenarios import load_scenario_text, validate_scenario
    s = validate_scenario(load_scenario_text(cases[0].scenario_yaml))
    assert s.experiment == "drawer" and s.drawer.flexion_deg == [30.0, 90.0]
    assert s.knee.ligaments.edits[1].tibia_offset_mm == [-5.0, 0.0, 0.0]
    mc = load_sweep(REPO / "sweeps" / "mc_passive_flexion.yaml", samples=5)
    cases = expand_cases(mc)
    assert len(cases) == 5 and len(mc.random.parameters) == 24
    s = load_scenario_text(cases[0].scenario_yaml)
    assert [e.bundle for e in s.knee.ligaments.edits] == [
        "aACL", "pACL", "aPCL", "pPCL", "aMCL", "dMCL", "oMCL", "LCL", "pCAPm", "pCAPl", "OPL", "APL"]
    assert len(expand_cases(load_sweep(REPO / "sweeps" / "mc_passive_flexion.yaml"))) == 30


# ---------------------------------------------------------------------------
# Metric selectors and analysis
# ---------------------------------------------------------------------------


def test_selector():
    summary = {"table": [{"condition": "intact", "flexion_deg": 30.0, "translation_mm": 8.9,
                          "bundle_forces_N": {"aACL": 1.5}},
                         {"condition": "no_acl", "flexion_deg": 30.0, "translation_mm": 15.0}],
               "a": {"b": [1, 2, {"c": 3}]}}
    assert select(summary, "table[condition=intact,flexion_deg=30].translation_mm") == 8.9
    assert select(summary, "table[condition=intact, flexion_deg=30.0].bundle_forces_N.aACL") == 1.5
    assert select(summary, "table[1].translation_mm") == 15.0
    assert select(summary, "a.b[2].c") == 3
    with pytest.raises(KeyError, match="0 elements of table match"):
        select(summary, "table[condition=intact,flexion_deg=90].translation_mm")
    with pytest.raises(KeyError, match="no key 'x' in a"):
        select(summary, "a.x")


def test_analysis_outputs(tmp_path):
    import numpy as np
    d = grid_sweep(analysis={"plots": [{"kind": "heatmap", "metric": "ir", "x": "offset", "y": "slack"},
                                       {"kind": "line", "metric": "ir", "x": "offset", "y": "slack"}]})
    sw = sweep_from_data(d, source="g.yaml")
    rows = [{"case": c.index, "status": "COMPLETE", "resumed": False, **c.params,
             "ir_deg": 2 * c.params["offset"] + 10 * c.params["slack"]} for c in expand_cases(sw)]
    summary, figs = analyse(sw, rows, tmp_path)
    assert {p.name for p in figs} == {"heatmap_ir_offset_slack.png", "line_ir_offset_slack.png"}
    g = summary["grid"]["ir|offset|slack"]
    assert g["mean"][0][0] == pytest.approx(-10 + 9.5)
    assert (tmp_path / "sweep_summary.json").is_file() and (tmp_path / "sweep_summary.md").is_file()

    rng = np.random.default_rng(0)
    table = [{"status": "COMPLETE", "a": float(a), "b": float(b), "y": 3 * a + 0.3 * b + 0.01 * e}
             for a, b, e in rng.normal(size=(40, 3))]
    sens = sensitivity(table, ["a", "b"], ["y"])["y"]
    assert sens["method"] == "src" and sens["ranking"] == ["a", "b"] and sens["r2"] > 0.99
    assert sens["src"]["a"] == pytest.approx(3 / math.hypot(3, 0.3), abs=0.05)
    assert sens["spearman"]["a"] > 0.9
    few = sensitivity(table[:5], ["a", "b"], ["y"])["y"]  # 5 < 2 (2 + 1): ranks only
    assert few["method"] == "spearman" and few["src"] is None and few["ranking"][0] == "a"


# ---------------------------------------------------------------------------
# Real sweeps: local (interrupted + resumed, one failing case) and Dask
# ---------------------------------------------------------------------------


@pytest.fixture(scope="module")
def local_sweep(tmp_path_factory):
    """Run SMALL with the CLI in a subprocess, killed (SIGTERM) once the first case is COMPLETE,
    then rerun it in-process: only the missing cases may run. Returns what the checks need."""
    tmp = tmp_path_factory.mktemp("sweep_local")
    path = write_sweep(tmp, SMALL)
    out = tmp / "out"
    proc = subprocess.Popen([sys.executable, "-m", "knee_drake", "sweep", str(path), "--out", str(out),
                             "--workers", "1"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + 90
    try:
        while time.monotonic() < deadline and proc.poll() is None:
            if any(p.read_text().strip() == "COMPLETE" for p in out.glob("cases/*/STATUS")):
                break
            time.sleep(0.05)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err.decode()[-2000:]  # interrupted by SIGTERM
    complete = {p.parent.name: {q.name: q.stat().st_mtime_ns for q in p.parent.iterdir()}
                for p in out.glob("cases/*/STATUS") if p.read_text().strip() == "COMPLETE"}
    first = read_table(out / "results.csv")  # written on the way out
    assert len(complete) == 1 and first[0]["status"] == "COMPLETE", first
    assert [r["status"] for r in first][1:] == ["PENDING", "PENDING"]
    time.sleep(0.05)
    second = run_sweep(load_sweep(path), out_dir=out, workers=2, progress=False)
    return out, complete, first, second


def test_resume_runs_only_missing_cases_and_records_failures(local_sweep):
    out, complete, first, second = local_sweep
    # The case finished before the kill was not touched by the rerun.
    for name, mtimes in complete.items():
        assert {q.name: q.stat().st_mtime_ns for q in (out / "cases" / name).iterdir()} == mtimes
    rows = second.table
    assert [r["status"] for r in rows] == ["COMPLETE", "COMPLETE", "FAILED"]
    assert [r["resumed"] for r in rows] == [True, False, False]
    assert rows[0]["peak_ir_deg"] == first[0]["peak_ir_deg"]
    assert "slack_length_scale: must be > 0" in rows[2]["error"]
    assert (out / rows[2]["run_dir"] / "STATUS").read_text().startswith("FAILED")
    assert (out / rows[1]["run_dir"] / "STATUS").read_text().strip() == "COMPLETE"
    assert all(isinstance(r["peak_ir_deg"], float) for r in rows[:2])
    assert rows[0]["max_strain_pcapm"] != rows[1]["max_strain_pcapm"]  # the parameter acts
    # The table on disk says the same; the summary counts it.
    disk = read_table(out / "results.csv")
    assert [r["status"] for r in disk] == ["COMPLETE", "COMPLETE", "FAILED"]
    assert disk[1]["peak_ir_deg"] == rows[1]["peak_ir_deg"]  # repr round trip: exact
    assert second.summary["complete"] == 2 and second.summary["failed"] == 1
    assert second.summary["resumed"] == 1 and second.summary["run_now"] == 2

    try:
        import pyarrow.parquet as pq
    except ImportError:
        pq = None
    if pq is not None:
        t = pq.read_table(out / "results.parquet").to_pylist()
        assert [r["status"] for r in t] == ["COMPLETE", "COMPLETE", "FAILED"]
        assert t[1]["peak_ir_deg"] == rows[1]["peak_ir_deg"]
    assert (out / "line_peak_ir_pcapm_slack.png").is_file()
    assert (out / "cases.json").is_file() and (out / "sweep_summary.md").is_file()


def test_max_cases_zero_runs_nothing(tmp_path):
    result = run_sweep(load_sweep(write_sweep(tmp_path, SMALL)), out_dir=tmp_path / "out", max_cases=0,
                       progress=False)
    assert [r["status"] for r in result.table] == ["PENDING", "PENDING", "PENDING"]
    assert not list((tmp_path / "out" / "cases").iterdir())
    with pytest.raises(KneeDrakeError, match="--workers must be >= 1"):
        run_sweep(load_sweep(write_sweep(tmp_path, SMALL)), out_dir=tmp_path / "o2", workers=0)


def test_dask_local_cluster_gives_identical_results(local_sweep, tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    out_local = local_sweep[0]
    path = write_sweep(tmp_path, SMALL)
    with distributed.LocalCluster(n_workers=1, processes=True, threads_per_worker=1,
                                  dashboard_address=None) as cluster:
        result = run_sweep(load_sweep(path), out_dir=tmp_path / "out", scheduler=cluster.scheduler_address,
                           progress=False)
    assert result.summary["executor"].startswith("dask")
    local = read_table(out_local / "results.csv")
    dask = read_table(tmp_path / "out" / "results.csv")
    keep = ["case", "case_id", "status", "pcapm_slack", "peak_ir_deg", "reached_deg", "max_strain_pcapm"]
    assert [{k: r[k] for k in keep} for r in dask] == [{k: r[k] for k in keep} for r in local]
    assert [r["resumed"] for r in dask] == [False, False, False]


def test_cli_dry_run(tmp_path, capsys):
    from knee_drake.app.cli import main
    path = write_sweep(tmp_path, SMALL)
    assert main(["sweep", str(path), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "sweep small: 3 case(s)" in out and "pcapm_slack" in out
    assert os.listdir(tmp_path) == ["sweep.yaml"]  # a dry run writes nothing


# ---------------------------------------------------------------------------
# Every shipped sweep file, end to end (the README's `knee-drake sweep sweeps/<file>`), shortened
# ---------------------------------------------------------------------------

#: Per shipped sweep: the CLI arguments that shorten it (few cases, short phases) and the metrics
#: that must come out finite at that size. A new sweep file needs an entry here.
SHIPPED_SWEEPS = {
    "acl_graft": (["--max-cases", "2", "--set", "drawer.settle_s=0.2", "--set", "drawer.foot_settle_s=0.2",
                   "--set", "drawer.ramp_s=0.2", "--set", "drawer.hold_s=0.2"],
                  ["anterior_translation_30_mm", "anterior_translation_90_mm", "graft_force_aACL_30_N",
                   "graft_force_pACL_30_N", "acl_load_share_30", "internal_rotation_change_30_deg"]),
    "mc_passive_flexion": (["--samples", "2", "--set", "passive_flexion.target_flexion_deg=15",
                            "--set", "passive_flexion.settle_time_s=0.2"],
                           ["peak_internal_rotation_deg", "peak_adduction_deg", "max_strain",
                            "max_contact_force_N"]),
}


def test_every_shipped_sweep_has_a_reduced_run():
    assert sorted(p.stem for p in (REPO / "sweeps").glob("*.yaml")) == sorted(SHIPPED_SWEEPS)


@pytest.mark.parametrize("name", sorted(SHIPPED_SWEEPS))
def test_shipped_sweep_runs_end_to_end(name, tmp_path, capsys):
    from knee_drake.app.cli import main

    args, finite = SHIPPED_SWEEPS[name]
    out = tmp_path / name
    code = main(["sweep", str(REPO / "sweeps" / f"{name}.yaml"), "--workers", "1", "--out", str(out), *args])
    printed = capsys.readouterr()
    assert code == 0, printed.out + printed.err
    assert f"sweep folder: {out}" in printed.out
    table = read_table(out / "results.csv")
    sweep = load_sweep(REPO / "sweeps" / f"{name}.yaml", samples=2 if name.startswith("mc_") else None)
    assert len(table) == len(expand_cases(sweep))
    done = [r for r in table if r["status"] == "COMPLETE"]
    assert len(done) == 2 and all(r["status"] == "PENDING" for r in table if r not in done), table
    for r in done:
        for col in finite:
            assert isinstance(r[col], float) and math.isfinite(r[col]), (col, r)
        assert (out / r["run_dir"] / "STATUS").read_text().strip() == "COMPLETE"
    assert (out / "sweep_summary.md").is_file() and (out / "sweep_summary.json").is_file()
    if name == "acl_graft":  # the sectioning sub-test cuts the graft: the rule is recorded
        import json

        summary = json.loads((out / done[0]["run_dir"] / "summary.json").read_text())
        assert [r["edits_not_applied"] for r in summary["tests"]] == [[], []]
        assert [r["edits_not_applied"] for r in summary["sectioning_tests"]] == [
            ["ligaments.edits[0] (bundle aACL)", "ligaments.edits[1] (bundle pACL)"]] * 2
