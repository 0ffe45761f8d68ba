"""Case generation: grid product × zipped lists × Monte Carlo samples (seeded random or Latin
hypercube), each case a resolved scenario identified by its hash.

Cases = grid product × zipped lists × random samples (an absent block counts as one). Each case
is one scenario run (:func:`knee_drake.app.run.run_scenario`) written to ``<out>/cases/<case id>/``; the case
id is the sha256 of the resolved scenario (``scenario_to_yaml``), so a rerun skips the cases whose
folder says ``STATUS COMPLETE``. The results table (``results.csv``; ``results.parquet`` too if
pyarrow is installed) has one row per case: status, error, the varied parameters and the metrics.
"""

from __future__ import annotations

import hashlib
import itertools

from knee_drake.app.scenarios import load_scenario_text, scenario_to_yaml
from knee_drake.app.sweeps.spec import base_yaml, value_text, Case, RandomSpec, Sweep
from knee_drake.errors import KneeDrakeError

# ---------------------------------------------------------------------------
# Case expansion
# ---------------------------------------------------------------------------


def random_samples(spec: RandomSpec) -> list[dict]:
    """``spec.samples`` draws of the random parameters (seeded: the same file gives the same
    numbers). ``random``: numpy's default_rng(seed); ``lhs``: scipy's Latin hypercube."""
    if not spec.parameters or spec.samples <= 0:
        return []
    import numpy as np
    d = len(spec.parameters)
    if spec.method == "lhs":
        from scipy.stats import qmc
        u = qmc.LatinHypercube(d=d, seed=spec.seed).random(spec.samples)
    else:
        u = np.random.default_rng(spec.seed).random((spec.samples, d))
    out = []
    for row in u:
        sample = {}
        for q, ui in zip(spec.parameters, row):
            if q.distribution == "uniform":
                x = q.low + float(ui) * (q.high - q.low)
            else:
                from scipy.stats import norm
                x = q.mean + q.std * float(norm.ppf(min(max(float(ui), 1e-12), 1 - 1e-12)))
            sample[q.name] = float(x)
        out.append(sample)
    return out


def case_hash(scenario_yaml: str) -> str:
    """The sha256 (hex) of a resolved scenario: the case id's source (its first 16 digits)."""
    return hashlib.sha256(scenario_yaml.encode("utf-8")).hexdigest()


def expand_cases(sweep: Sweep) -> list[Case]:
    """Every case of the sweep (grid product × zipped lists × random samples), each with its
    resolved scenario and its id (the first 16 hex digits of its sha256)."""
    base = base_yaml(sweep)
    grid_sets = [dict(zip([q.name for q in sweep.grid], combo))
                 for combo in itertools.product(*[q.values for q in sweep.grid])] or [{}]
    n_zip = len(sweep.zipped[0].values) if sweep.zipped else 0
    zip_sets = [{q.name: q.values[i] for q in sweep.zipped} for i in range(n_zip)] or [{}]
    rnd_sets = random_samples(sweep.random) or [{}]
    by_name = {q.name: q for q in sweep.parameters}
    cases = []
    for g, z, r in itertools.product(grid_sets, zip_sets, rnd_sets):
        params = {**g, **z, **r}
        overrides = [f"{key}={value_text(v)}" for name, v in params.items()
                     for key in by_name[name].keys]
        case = Case(index=len(cases), params=params, overrides=overrides)
        try:
            scenario = load_scenario_text(base, source=f"case {case.index}", overrides=overrides)
            case.scenario_yaml = scenario_to_yaml(scenario)
            case.case_id = case_hash(case.scenario_yaml)[:16]
        except KneeDrakeError as e:
            case.error = " ".join(str(e).split())
            case.case_id = "invalid-" + case_hash("\n".join([base, *overrides]))[:16]
        cases.append(case)
    return cases
