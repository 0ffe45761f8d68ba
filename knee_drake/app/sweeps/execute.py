"""Running cases: one case in a worker process (:func:`run_case`) and the executors.

Executors: :class:`LocalExecutor` (``concurrent.futures.ProcessPoolExecutor``, spawned workers,
all cores by default) or :class:`DaskExecutor` (``dask.distributed.Client(address)``; the workers
need ``knee_drake`` installed and the sweep folder on a shared file system; run them with one
thread each, e.g. ``dask worker ADDRESS --nthreads 1 --nworkers N``)::

    from knee_drake.app.sweeps.runner import run_sweep
    from knee_drake.app.sweeps.spec import load_sweep

    sweep = load_sweep("sweeps/acl_graft.yaml")
    result = run_sweep(sweep, out_dir="runs/sweeps/acl_graft", workers=2)   # or scheduler="tcp://..."
    result.table        # list of row dicts; result.summary: the sweep_summary.json content
"""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import os
import threading
import time
import traceback
import typing
from pathlib import Path

from knee_drake.app.run import run_scenario
from knee_drake.app.scenarios import load_scenario_text
from knee_drake.app.sweeps.spec import STATUS_COMPLETE, STATUS_FAILED
from knee_drake.errors import KneeDrakeError

# ---------------------------------------------------------------------------
# Running one case (in a worker process)
# ---------------------------------------------------------------------------

_CASE_LOCK = threading.Lock()  # one case at a time per process (matplotlib/pyplot is not thread-safe)


def run_case(scenario_yaml: str, out_dir: str, label: str = "case") -> dict:
    """Run one case into ``out_dir`` (a run folder; replaced if not COMPLETE). Returns
    ``{"status", "error", "wall_time_s", "summary"}``; never raises for a failing case."""
    with _CASE_LOCK:
        t0 = time.perf_counter()
        out = Path(out_dir)
        try:
            scenario = load_scenario_text(scenario_yaml, source=label)
            # Errors before the run (validation) still get a run folder with STATUS FAILED.
            run_scenario(scenario, out, None, force=True, source=label,
                         command=["knee-drake", "sweep", f"({label})"], record_invalid=True)
        except Exception as e:  # noqa: BLE001 - a failing case must not stop the sweep
            error = " ".join(str(e).split()) or type(e).__name__
            return {"status": STATUS_FAILED, "error": error,
                    "wall_time_s": time.perf_counter() - t0, "summary": None,
                    "traceback": traceback.format_exc(limit=5)}
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
        return {"status": STATUS_COMPLETE, "error": None, "wall_time_s": time.perf_counter() - t0,
                "summary": summary}


# ---------------------------------------------------------------------------
# Executors
# ---------------------------------------------------------------------------


class Executor(typing.Protocol):
    """Runs ``fn(*args)`` for every item; yields ``(key, result | BaseException)`` as they finish."""

    def run(self, fn, jobs: dict[str, tuple]) -> typing.Iterator[tuple[str, typing.Any]]: ...

    def close(self) -> None: ...


def default_workers() -> int:
    """The CPU cores this process may use (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


class LocalExecutor:
    """``concurrent.futures.ProcessPoolExecutor`` with spawned workers (no fork of a process
    that holds Drake / tqdm threads)."""

    def __init__(self, workers: int | None = None):
        self.workers = workers or default_workers()
        self.name = f"local ({self.workers} process{'es' if self.workers != 1 else ''})"
        self._pool = None

    def run(self, fn, jobs):
        if not jobs:
            return
        self._pool = cf.ProcessPoolExecutor(max_workers=min(self.workers, len(jobs)),
                                            mp_context=multiprocessing.get_context("spawn"))
        futures = {self._pool.submit(fn, *args): key for key, args in jobs.items()}
        try:
            for f in cf.as_completed(futures):
                try:
                    yield futures[f], f.result()
                except BaseException as e:  # noqa: BLE001 - e.g. BrokenProcessPool
                    yield futures[f], e
        finally:
            for f in futures:
                f.cancel()

    def close(self):
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor:
    """``dask.distributed.Client(address)``: ``submit`` per case, ``as_completed`` to collect."""

    def __init__(self, address: str):
        try:
            from dask.distributed import Client
        except ImportError:
            raise KneeDrakeError("--scheduler needs Dask: pip install 'dask[distributed]' "
                                 "(or knee-drake[dask])") from None
        try:
            self.client = Client(address, timeout="20s")
        except (OSError, TimeoutError) as e:
            raise KneeDrakeError(f"--scheduler {address}: cannot connect ({e})") from None
        self.name = f"dask ({address})"

    def run(self, fn, jobs):
        from dask.distributed import as_completed
        import uuid
        tag = uuid.uuid4().hex[:8]
        futures = {self.client.submit(fn, *args, key=f"knee_drake-case-{key}-{tag}", pure=False): key
                   for key, args in jobs.items()}
        try:
            for f in as_completed(list(futures)):
                try:
                    yield futures[f], f.result()
                except BaseException as e:  # noqa: BLE001 - a worker died, etc.
                    yield futures[f], e
        finally:
            self.client.cancel(list(futures))

    def close(self):
        self.client.close()
