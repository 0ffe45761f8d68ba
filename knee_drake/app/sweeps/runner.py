"""The sweep: cases run (or resumed) through an executor, the results table and the manifest.

Cases = grid product × zipped lists × random samples (an absent block counts as one). Each case
is one scenario run (:func:`knee_drake.app.run.run_scenario`) written to ``<out>/cases/<case id>/``; the case
id is the sha256 of the resolved scenario (``scenario_to_yaml``), so a rerun
skips the cases whose folder says ``STATUS COMPLETE``. The results table (``results.csv``;
``results.parquet`` too if pyarrow is installed) has one row per case: status, error, the varied
parameters and the metrics.
"""

from __future__ import annotations

import dataclasses as dc
import json
import os
import sys
import threading
import time
from pathlib import Path

from knee_drake.app.runs import read_status, RunInterrupted
from knee_drake.app.sweeps.analysis import analyse
from knee_drake.app.sweeps.cases import expand_cases
from knee_drake.app.sweeps.execute import DaskExecutor, Executor, LocalExecutor, run_case
from knee_drake.app.sweeps.metrics import extract_metrics
from knee_drake.app.sweeps.spec import Case, RESULT_LEAD, STATUS_COMPLETE, STATUS_FAILED, STATUS_PENDING, Sweep
from knee_drake.errors import KneeDrakeError

# ---------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------


@dc.dataclass
class SweepResult:
    """A finished sweep: its folder, results table (row dicts), summary and the files written."""

    out_dir: Path
    table: list[dict]
    summary: dict
    files: list[Path]


def _row(case: Case, sweep: Sweep, cases_dir: Path) -> dict:
    row = {"case": case.index, "case_id": case.case_id, "status": STATUS_PENDING, "error": None,
           "resumed": False, "wall_time_s": None,
           "run_dir": str(Path("cases") / case.case_id) if case.scenario_yaml else None}
    row.update({q.name: case.params.get(q.name) for q in sweep.parameters})
    row.update({m.column: None for m in sweep.metrics})
    row["metric_errors"] = None
    return row


def _fill(row: dict, sweep: Sweep, status: str, error, summary, wall=None, resumed=False):
    row["status"], row["error"], row["resumed"] = status, error, resumed
    row["wall_time_s"] = wall
    if summary is not None:
        values, errs = extract_metrics(summary, sweep.metrics)
        row.update(values)
        row["metric_errors"] = "; ".join(errs) or None


def _completed_wall_time(folder: Path):
    try:
        return json.loads((folder / "metadata.json").read_text(encoding="utf-8")).get("wall_time_s")
    except (OSError, ValueError, AttributeError):
        return None


def run_sweep(sweep: Sweep, out_dir=None, workers: int | None = None, scheduler: str | None = None,
              max_cases: int | None = None, progress: bool = True,
              executor: Executor | None = None) -> SweepResult:
    """Run (or resume) a sweep into ``out_dir`` and write the table, plots and summary.

    ``max_cases`` limits how many *new* cases are run (the others stay PENDING; rerun to go on).
    """
    if workers is not None and int(workers) < 1:
        raise KneeDrakeError(f"--workers must be >= 1, got {workers}")
    if max_cases is not None and int(max_cases) < 0:
        raise KneeDrakeError(f"--max-cases must be >= 0, got {max_cases}")
    out = Path(out_dir) if out_dir else Path("runs") / "sweeps" / sweep.name
    cases_dir = out / "cases"
    cases_dir.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    cases = expand_cases(sweep)
    _write_manifest(out, sweep, cases)
    rows = {c.case_id: _row(c, sweep, cases_dir) for c in cases}
    if len(rows) != len(cases):
        seen = {}
        for c in cases:
            seen.setdefault(c.case_id, []).append(c.index)
        dup = {k: v for k, v in seen.items() if len(v) > 1}
        raise KneeDrakeError(f"{sweep.source}: cases {list(dup.values())} resolve to the same "
                             f"scenario (duplicate parameter values?)")
    jobs = {}
    n_resumed = 0
    for c in cases:
        row = rows[c.case_id]
        if c.error is not None:
            _fill(row, sweep, STATUS_FAILED, c.error, None)
            continue
        folder = cases_dir / c.case_id
        if read_status(folder) == STATUS_COMPLETE:
            try:
                summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
                _fill(row, sweep, STATUS_COMPLETE, None, summary, _completed_wall_time(folder), True)
                n_resumed += 1
                continue
            except (OSError, ValueError):
                pass  # damaged: run again
        jobs[c.case_id] = (c.scenario_yaml, str(folder.resolve()), f"{sweep.name} case {c.index}")
    if max_cases is not None:
        jobs = dict(list(jobs.items())[:max(0, int(max_cases))])

    bar = None
    if progress:
        from tqdm import tqdm
        n_invalid = _n_invalid(rows)
        bar = tqdm(total=n_resumed + n_invalid + len(jobs), initial=n_resumed + n_invalid,
                   desc=f"sweep {sweep.name}", unit="case", file=sys.stderr, dynamic_ncols=True)
    counts = {"done": 0, "failed": 0, "resumed": n_resumed}

    def tick():
        if bar is not None:
            bar.set_postfix(done=counts["done"], failed=counts["failed"] + _n_invalid(rows),
                            resumed=counts["resumed"], refresh=False)
            bar.update(1)

    owned = executor is None
    if executor is None:
        executor = DaskExecutor(scheduler) if scheduler else LocalExecutor(workers)
    interrupted = None
    previous = None
    if threading.current_thread() is threading.main_thread():
        import signal

        def _on_sigterm(signum, frame):  # SIGTERM: stop like Ctrl-C (table written, rerun resumes)
            raise RunInterrupted(signum)
        previous = (signal, signal.signal(signal.SIGTERM, _on_sigterm))
    try:
        for key, res in executor.run(run_case, jobs):
            row = rows[key]
            if isinstance(res, BaseException):
                _fill(row, sweep, STATUS_FAILED, f"worker error: {type(res).__name__}: {res}", None)
                counts["failed"] += 1
            else:
                _fill(row, sweep, res["status"], res["error"], res["summary"], res["wall_time_s"])
                counts["done" if res["status"] == STATUS_COMPLETE else "failed"] += 1
            tick()
    except KeyboardInterrupt as e:
        interrupted = e
    finally:
        if previous is not None:
            previous[0].signal(previous[0].SIGTERM, previous[1])
        if owned:
            try:
                executor.close()
            except Exception:  # noqa: BLE001
                pass
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - t0
    # After an interruption, cases already handed to a worker may have finished meanwhile.
    for key, row in rows.items():
        folder = cases_dir / key
        if row["status"] == STATUS_PENDING and read_status(folder) == STATUS_COMPLETE:
            try:
                summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
            except (OSError, ValueError):
                continue
            _fill(row, sweep, STATUS_COMPLETE, None, summary, _completed_wall_time(folder))
    table = [rows[c.case_id] for c in cases]
    files = write_table(out, table)
    summary, figs = analyse(sweep, table, out, wall_time_s=wall,
                                           executor=getattr(executor, "name", type(executor).__name__),
                                           n_run=counts["done"] + counts["failed"])
    files += figs
    if interrupted is not None:
        raise interrupted
    return SweepResult(out_dir=out, table=table, summary=summary, files=files)


def _n_invalid(rows) -> int:
    return sum(1 for r in rows.values() if r["run_dir"] is None)


def _write_manifest(out: Path, sweep: Sweep, cases: list[Case]) -> None:
    src = Path(sweep.source)
    if src.is_file():
        (out / "sweep.yaml").write_text(src.read_text(encoding="utf-8"), encoding="utf-8")
    manifest = {"name": sweep.name, "source": sweep.source, "base_scenario": str(sweep.scenario),
                "base_overrides": sweep.overrides,
                "parameters": [dc.asdict(q) for q in sweep.parameters],
                "metrics": [dc.asdict(m) | {"column": m.column} for m in sweep.metrics],
                "cases": [{"case": c.index, "case_id": c.case_id, "params": c.params,
                           "overrides": c.overrides, "error": c.error} for c in cases]}
    tmp = out / "cases.json.tmp"
    tmp.write_text(json.dumps(manifest, indent=1, default=str) + "\n", encoding="utf-8")
    os.replace(tmp, out / "cases.json")


def write_table(out: Path, table: list[dict]) -> list[Path]:
    """``results.csv`` (always) and ``results.parquet`` (if pyarrow is installed)."""
    import csv
    cols = list(table[0]) if table else list(RESULT_LEAD)
    tmp = out / "results.csv.tmp"
    with open(tmp, "w", encoding="utf-8", newline="") as f:
        w = csv.writer(f)
        w.writerow(cols)
        for r in table:
            w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r[c], float) else r[c])
                        for c in cols])
    os.replace(tmp, out / "results.csv")
    files = [out / "results.csv"]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return files
    arrays = {}
    for c in cols:
        vals = [r.get(c) for r in table]
        if all(v is None or (isinstance(v, (int, float)) and not isinstance(v, bool)) for v in vals) \
                and any(v is not None for v in vals) and c not in ("case",):
            arrays[c] = pa.array([None if v is None else float(v) for v in vals], pa.float64())
        elif c == "case":
            arrays[c] = pa.array(vals, pa.int64())
        elif all(v is None or isinstance(v, bool) for v in vals):
            arrays[c] = pa.array(vals, pa.bool_())
        else:
            arrays[c] = pa.array([None if v is None else str(v) for v in vals], pa.string())
    pq.write_table(pa.table(arrays), out / "results.parquet")
    files.append(out / "results.parquet")
    return files


def read_table(path) -> list[dict]:
    """Read ``results.csv`` back (numbers as floats, empty cells as None)."""
    import csv
    rows = []
    with open(path, encoding="utf-8", newline="") as f:
        for r in csv.DictReader(f):
            row = {}
            for k, v in r.items():
                if v == "":
                    row[k] = None
                elif k in ("case",):
                    row[k] = int(v)
                elif v in ("True", "False"):
                    row[k] = v == "True"
                else:
                    try:
                        row[k] = float(v)
                    except ValueError:
                        row[k] = v
            rows.append(row)
    return rows
