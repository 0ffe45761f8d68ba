"""The gait conditions in parallel processes (``gait.workers``, knee_drake.gait.conditions).

Checks: how many processes ``auto`` and an explicit value give, and 1 inside a multiprocessing
worker (a sweep case: no nested pools); the scenario check names ``gait.workers``; the pool's
plumbing on stand-in conditions (results in condition order, progress through the queue, a
failed simulation and a dying worker reported per condition, an error raised); and a short
gait_acl run in two processes bitwise equal to the same run in one (summary and time series)."""

from __future__ import annotations

import concurrent.futures as cf
import json
import multiprocessing
import os

import numpy as np
import pytest

from knee_drake.app.scenarios import SCENARIOS_DIR, load_and_validate
from knee_drake.errors import KneeDrakeError
from knee_drake.gait import conditions as gc


def _cores():
    return len(os.sched_getaffinity(0))


def _workers_in_child(cfg):
    return gc.condition_workers(cfg, 3)


def test_condition_workers_auto_explicit_and_nested():
    cfg = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml").gait
    assert cfg.workers == 0
    assert gc.condition_workers(cfg, 3) == min(3, _cores())
    assert gc.condition_workers(cfg, 1) == 1
    cfg.workers = 1
    assert gc.condition_workers(cfg, 3) == 1
    cfg.workers = 8
    assert gc.condition_workers(cfg, 3) == 3
    cfg.workers = 0
    # a sweep's LocalExecutor worker (spawned) and a forked worker run the conditions serially
    for method in ("spawn", "fork"):
        with cf.ProcessPoolExecutor(1, mp_context=multiprocessing.get_context(method)) as pool:
            assert pool.submit(_workers_in_child, cfg).result() == 1, method


@pytest.mark.parametrize("value", ["-1", "2.5", "100", "auto"])
def test_workers_validation_names_the_field(value):
    with pytest.raises(KneeDrakeError, match=r"gait\.workers"):
        load_and_validate(SCENARIOS_DIR / "gait_acl.yaml", [f"gait.workers={value}"])


class _StandIn:
    """Condition runs without a simulation: 0 completes, 1 fails its simulation, 2 per ``mode``."""

    conditions = ["intact", "no_aacl", "no_acl"]

    def __init__(self, mode):
        self.mode = mode

    def run(self, k, progress=None):
        if progress is not None:
            progress(0.5, "tracking")
            progress(1.0, "tracking")
        if k == 2 and self.mode == "die":
            os._exit(7)
        if k == 2 and self.mode == "error":
            raise KneeDrakeError("gait.something: a bad value")
        done = k != 1
        return {"run": {"completed": done, **({} if done else {"failure": f"gait ({self.conditions[k]}): fell"})},
                "table": {"time_s": np.arange(3.0) + k} if done else None, "wall": {"total": 0.0},
                "replay_data": None, "pid": os.getpid()}


def test_pool_results_progress_and_failures():
    seen = []
    out = gc._run_parallel(_StandIn("ok"), 2, lambda f, m: seen.append((f, m)))
    assert [r["run"]["completed"] for r in out] == [True, False, True]
    assert out[1]["run"]["failure"] == "gait (no_aacl): fell"
    np.testing.assert_array_equal(out[2]["table"]["time_s"], [2.0, 3.0, 4.0])
    assert all(r["pid"] != os.getpid() for r in out)
    assert len(seen) == 6 and seen[-1][0] == pytest.approx(1.0)
    assert {m.split(":")[0] for _, m in seen} == set(_StandIn.conditions)
    assert all(b[0] >= a[0] for a, b in zip(seen, seen[1:]))  # the overall fraction only grows

    out = gc._run_parallel(_StandIn("die"), 2, None)
    assert not out[2]["run"]["completed"]
    assert "no_acl" in out[2]["run"]["failure"] and "worker process died" in out[2]["run"]["failure"]

    with pytest.raises(KneeDrakeError, match="gait.something: a bad value"):
        gc._run_parallel(_StandIn("error"), 2, None)


def _short_run(workers):
    """A 0.1 s two-condition gait_acl from empty caches (so that the parallel run computes the
    passive path in its helper process and the reference before forking)."""
    from knee_drake.gait import detailed_knee, reference
    from knee_drake.gait.experiment import run

    detailed_knee._PASSIVE_PATH_CACHE.clear()
    reference._REFERENCE_CACHE.clear()

    sc = load_and_validate(SCENARIOS_DIR / "gait_acl.yaml",
                           ["gait.duration_s=0.1", "gait.conditions=[intact, no_acl]", "output.plots=false",
                            f"gait.workers={workers}"])
    progress = []
    r = run(sc, lambda f, m="": progress.append(f))
    s = dict(r.summary)
    assert s.pop("wall_time_parallel")["workers"] == workers
    s.pop("wall_time_s")
    return json.dumps(s, sort_keys=True, default=repr), r.timeseries, progress


@pytest.mark.skipif(_cores() < 2, reason="needs 2 CPU cores to fork 2 workers")
def test_two_workers_bitwise_equal_to_one():
    s2, t2, p2 = _short_run(2)
    s1, t1, p1 = _short_run(1)
    assert s1 == s2
    assert list(t1) == list(t2)
    for k in t1:
        np.testing.assert_array_equal(np.asarray(t1[k]), np.asarray(t2[k]), err_msg=k)
    assert p1[-1] == pytest.approx(1.0) and p2[-1] == pytest.approx(1.0)
