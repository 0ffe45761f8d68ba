"""Parameter studies: surgical what-if sweeps and Monte Carlo over any scenario key.

A *sweep file* (YAML, ``sweeps/*.yaml``) names a base scenario, the parameters to vary and the
summary metrics to collect::

    name: acl_graft
    base:
      scenario: drawer_anterior          # a scenarios/ name or a path (relative to this file)
      set:                               # --set style overrides applied to the base
        - drawer.flexion_deg=[30, 90]
        - "knee.ligaments.edits=[{bundle: aACL}, {bundle: pACL}]"
    parameters:
      grid:                              # cartesian product
        - name: tunnel_offset_mm
          keys: [knee.ligaments.edits[0].tibia_offset_mm[0], knee.ligaments.edits[1].tibia_offset_mm[0]]
          values: [-5, 0, 5]             # or  linspace: [-5, 5, 3]
          unit: mm
      zip: []                            # lists of equal length, varied together
      random:                            # Monte Carlo (seeded; method random | lhs)
        samples: 30
        seed: 1
        method: random
        parameters:
          - {name: aACL_slack, key: knee.ligaments.edits[0].slack_length_scale,
             distribution: uniform, low: 0.95, high: 1.05}
          - {name: aACL_k, key: knee.ligaments.edits[0].stiffness_scale,
             distribution: normal, mean: 1.0, std: 0.1}
    metrics:
      - name: ant_translation_30
        path: table[condition=intact,flexion_deg=30].translation_mm
        unit: mm
    analysis:
      plots:                             # optional; grids get automatic heat maps / lines
        - {kind: heatmap, x: tunnel_offset_mm, y: graft_slack_scale, metric: ant_translation_30}

Bundle edits on a base with sub-tests of its own conditions (the drawer battery): a sub-test whose
condition removes a bundle runs without that bundle's edits and records them as
``edits_not_applied`` (:func:`knee_drake.experiments.drawer._scenario_for`; README "Parameter
studies"): acl_graft's no-ACL sectioning sub-test cuts the graft.

Cases = grid product × zipped lists × random samples (an absent block counts as one). Each case
is one scenario run (:func:`knee_drake.app.run.run_scenario`) written to ``<out>/cases/<case id>/``; the case
id is the sha256 of the resolved scenario (``scenario_to_yaml``), so a rerun skips the cases whose
folder says ``STATUS COMPLETE``. The results table (``results.csv``; ``results.parquet`` too if
pyarrow is installed) has one row per case: status, error, the varied parameters and the metrics.

Metric paths select into ``summary.json``: ``a.b.c`` walks mappings, ``x[2]`` indexes a list and
``table[condition=intact,flexion_deg=30]`` picks the one list element whose fields match (numbers
compare numerically, ``true``/``false``/``null`` as YAML).

Executors: :class:`LocalExecutor` (``concurrent.futures.ProcessPoolExecutor``, spawned workers,
all cores by default) or :class:`DaskExecutor` (``dask.distributed.Client(address)``; the workers
need ``knee_drake`` installed and the sweep folder on a shared file system; run them with one
thread each, e.g. ``dask worker ADDRESS --nthreads 1 --nworkers N``)::

    sweep = load_sweep("sweeps/acl_graft.yaml")
    result = run_sweep(sweep, out_dir="runs/sweeps/acl_graft", workers=2)   # or scheduler="tcp://..."
    result.table        # list of row dicts; result.summary: the sweep_summary.json content
"""

from __future__ import annotations

import concurrent.futures as cf
import dataclasses as dc
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import re
import sys
import threading
import time
import traceback
import typing
from pathlib import Path

import yaml

from knee_drake import paths
from knee_drake.errors import KneeDrakeError
from knee_drake.app.run import run_scenario
from knee_drake.app.runs import RunInterrupted, _write_json, read_status, run_folder, write_failed_run
from knee_drake.app.scenarios import SCENARIOS_DIR, load_scenario, load_scenario_text, scenario_to_yaml, validate_scenario
from knee_drake.experiments import get_experiment

SWEEPS_DIR = paths.SWEEPS_DIR
DISTRIBUTIONS = ("uniform", "normal")
SAMPLING_METHODS = ("random", "lhs")
PLOT_KINDS = ("heatmap", "line")
STATUS_COMPLETE = "COMPLETE"
STATUS_FAILED = "FAILED"
STATUS_PENDING = "PENDING"
RESULT_LEAD = ["case", "case_id", "status", "error", "resumed", "wall_time_s", "run_dir"]


# ---------------------------------------------------------------------------
# The sweep file
# ---------------------------------------------------------------------------


@dc.dataclass
class Parameter:
    """One varied quantity. ``keys`` are scenario override paths all set to the same value."""

    name: str
    keys: list[str]
    unit: str = ""
    # grid / zip
    values: list | None = None
    # random
    distribution: str | None = None
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    std: float | None = None


@dc.dataclass
class RandomSpec:
    samples: int = 0
    seed: int = 0
    method: str = "random"
    parameters: list[Parameter] = dc.field(default_factory=list)


@dc.dataclass
class MetricSpec:
    name: str
    path: str
    unit: str = ""

    @property
    def column(self) -> str:
        return metric_column(self.name, self.unit)


@dc.dataclass
class PlotSpec:
    kind: str
    metric: str
    x: str
    y: str | None = None


@dc.dataclass
class Sweep:
    name: str
    scenario: Path
    description: str = ""
    overrides: list[str] = dc.field(default_factory=list)
    grid: list[Parameter] = dc.field(default_factory=list)
    zipped: list[Parameter] = dc.field(default_factory=list)
    random: RandomSpec = dc.field(default_factory=RandomSpec)
    metrics: list[MetricSpec] = dc.field(default_factory=list)
    plots: list[PlotSpec] = dc.field(default_factory=list)
    source: str = "<sweep>"

    @property
    def parameters(self) -> list[Parameter]:
        return [*self.grid, *self.zipped, *self.random.parameters]


@dc.dataclass
class Case:
    index: int
    params: dict          # parameter name -> value
    overrides: list[str]  # base overrides + this case's
    scenario_yaml: str | None = None  # resolved scenario (None if it could not be loaded)
    case_id: str = ""
    error: str | None = None  # set when the scenario could not even be loaded


def metric_column(name: str, unit: str) -> str:
    """Table column of a metric: its name with the unit as suffix (``_mm``) unless already there."""
    suffix = re.sub(r"[^A-Za-z0-9]+", "_", unit or "").strip("_")
    if not suffix or suffix == "1" or name.endswith(f"_{suffix}"):
        return name
    return f"{name}_{suffix}"


class _Problems:
    def __init__(self, source: str):
        self.source = source
        self.items: list[str] = []

    def add(self, key: str, msg: str):
        self.items.append(f"{key}: {msg}")

    def raise_if_any(self):
        if self.items:
            raise KneeDrakeError(f"{self.source}: {len(self.items)} problem(s) in sweep file",
                                 [f"{self.source}: {p}" for p in self.items])


def _mapping(data, key, allowed, P: _Problems) -> dict:
    if data is None:
        return {}
    if not isinstance(data, dict):
        P.add(key or "(top level)", f"expected a mapping with keys {', '.join(allowed)}, got "
                                    f"{type(data).__name__}")
        return {}
    for k in data:
        if k not in allowed:
            P.add(f"{key}.{k}" if key else str(k),
                  f"unknown key {k!r}; valid keys: {', '.join(allowed)}")
    return data


def _num(value, key, P: _Problems, *, gt=None, ge=None, integer=False):
    if isinstance(value, bool) or value is None:
        P.add(key, f"expected a number, got {value!r}")
        return None
    try:
        x = float(value) if not isinstance(value, str) else float(value.strip())
    except (TypeError, ValueError):
        P.add(key, f"expected a number, got {value!r}")
        return None
    if not math.isfinite(x):
        P.add(key, f"must be finite, got {value!r}")
        return None
    if integer and not float(x).is_integer():
        P.add(key, f"expected an integer, got {value!r}")
        return None
    if gt is not None and not x > gt:
        P.add(key, f"must be > {gt:g}, got {value!r}")
        return None
    if ge is not None and not x >= ge:
        P.add(key, f"must be >= {ge:g}, got {value!r}")
        return None
    return int(x) if integer else x


_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.\-]*$")
_PARAM_KEYS = ("name", "key", "keys", "unit", "values", "linspace", "distribution", "low", "high",
               "mean", "std")


def _parameter(data, key, block, P: _Problems) -> Parameter | None:
    data = _mapping(data, key, _PARAM_KEYS, P)
    if not data:
        if not P.items or not P.items[-1].startswith(key):
            P.add(key, "expected a parameter mapping (name, key/keys, ...)")
        return None
    name = data.get("name")
    if not isinstance(name, str) or not _NAME.match(name):
        P.add(f"{key}.name", f"a parameter name (letters, digits, _ . -) is required, got {name!r}")
        name = None
    keys = data.get("keys", data.get("key"))
    if "key" in data and "keys" in data:
        P.add(f"{key}.keys", "give either key or keys, not both")
    if isinstance(keys, str):
        keys = [keys]
    if not isinstance(keys, list) or not keys or not all(isinstance(k, str) and k.strip() for k in keys):
        P.add(f"{key}.key", f"expected a scenario key path (e.g. knee.ligaments.edits[0]."
                            f"slack_length_scale) or a list of them, got {keys!r}")
        keys = None
    unit = data.get("unit", "")
    if not isinstance(unit, str):
        P.add(f"{key}.unit", f"expected a string, got {unit!r}")
        unit = ""
    p = Parameter(name=name or "?", keys=[k.strip() for k in keys or []], unit=unit)
    if block in ("grid", "zip"):
        for k in ("distribution", "low", "high", "mean", "std"):
            if k in data:
                P.add(f"{key}.{k}", f"only random parameters take {k!r} (this one is in {block})")
        if "values" in data and "linspace" in data:
            P.add(f"{key}.values", "give either values or linspace, not both")
        if "linspace" in data:
            ls = data["linspace"]
            if not isinstance(ls, list) or len(ls) != 3:
                P.add(f"{key}.linspace", f"expected [start, stop, count], got {ls!r}")
            else:
                a = _num(ls[0], f"{key}.linspace[0]", P)
                b = _num(ls[1], f"{key}.linspace[1]", P)
                n = _num(ls[2], f"{key}.linspace[2]", P, ge=1, integer=True)
                if None not in (a, b, n):
                    p.values = [a + (b - a) * i / (n - 1) if n > 1 else a for i in range(n)]
        else:
            values = data.get("values")
            if not isinstance(values, list) or not values:
                P.add(f"{key}.values", f"expected a non-empty list of values, got {values!r}")
            else:
                p.values = list(values)
    else:
        for k in ("values", "linspace"):
            if k in data:
                P.add(f"{key}.{k}", f"random parameters take a distribution, not {k!r}")
        dist = data.get("distribution")
        if dist not in DISTRIBUTIONS:
            P.add(f"{key}.distribution", f"must be one of {', '.join(DISTRIBUTIONS)}, got {dist!r}")
        p.distribution = dist
        if dist == "uniform":
            for k in ("mean", "std"):
                if k in data:
                    P.add(f"{key}.{k}", "a uniform distribution takes low and high")
            p.low = _num(data.get("low"), f"{key}.low", P)
            p.high = _num(data.get("high"), f"{key}.high", P)
            if p.low is not None and p.high is not None and not p.high > p.low:
                P.add(f"{key}.high", f"must be > low ({p.low:g}), got {p.high:g}")
        elif dist == "normal":
            for k in ("low", "high"):
                if k in data:
                    P.add(f"{key}.{k}", "a normal distribution takes mean and std")
            p.mean = _num(data.get("mean"), f"{key}.mean", P)
            p.std = _num(data.get("std"), f"{key}.std", P, gt=0)
    return p


def _resolve_base(text, sweep_path: Path) -> Path:
    p = Path(text)
    candidates = [p] if p.is_absolute() else [sweep_path.parent / p, p]
    candidates += [SCENARIOS_DIR / text, SCENARIOS_DIR / f"{text}.yaml"]
    for c in candidates:
        if c.is_file():
            return c.resolve()
    return candidates[0]


def resolve_sweep_path(text: str) -> Path:
    """A path, or a name in the repository's sweeps/ (``acl_graft`` -> sweeps/acl_graft.yaml)."""
    p = Path(text)
    if p.exists():
        return p
    for c in (SWEEPS_DIR / text, SWEEPS_DIR / f"{text}.yaml"):
        if c.is_file():
            return c
    return p


def load_sweep(path, extra_overrides: typing.Sequence[str] = (), samples: int | None = None) -> Sweep:
    """Read and check a sweep file; every problem is reported with its key path.

    ``extra_overrides`` are appended to ``base.set`` (the CLI's ``--set``); ``samples`` replaces
    ``parameters.random.samples``."""
    path = Path(path)
    if not path.is_file():
        raise KneeDrakeError(f"{path}: sweep file not found")
    try:
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (yaml.YAMLError, ValueError, UnicodeDecodeError, OSError) as e:
        raise KneeDrakeError(f"{path}: malformed sweep file: {e}") from None
    return sweep_from_data(raw, source=str(path), base_dir=path.parent,
                           extra_overrides=extra_overrides, samples=samples)


def sweep_from_data(raw, source: str = "<sweep>", base_dir: Path | None = None,
                    extra_overrides: typing.Sequence[str] = (), samples: int | None = None) -> Sweep:
    P = _Problems(source)
    if not isinstance(raw, dict):
        raise KneeDrakeError(f"{source}: a sweep file must be a YAML mapping (name, base, "
                             f"parameters, metrics, analysis), got {type(raw).__name__}")
    top = _mapping(raw, "", ("name", "description", "base", "parameters", "metrics", "analysis"), P)
    name = top.get("name", Path(source).stem)
    if not isinstance(name, str) or not re.fullmatch(r"[A-Za-z0-9_.\-]+", name):
        P.add("name", f"letters, digits, '_', '-', '.' only (it names the output folder), got {name!r}")
        name = "sweep"
    description = top.get("description", "")
    if not isinstance(description, str):
        P.add("description", "expected a string")
        description = ""
    base = _mapping(top.get("base"), "base", ("scenario", "set"), P)
    scen = base.get("scenario")
    scenario_path = Path("?")
    if not isinstance(scen, str) or not scen:
        P.add("base.scenario", f"a scenario file or name is required, got {scen!r}")
    else:
        scenario_path = _resolve_base(scen, (base_dir or Path(".")) / "x")
        if not scenario_path.is_file():
            P.add("base.scenario", f"scenario {scen!r} not found (relative to the sweep file, "
                                   f"the working directory or scenarios/)")
    overrides = base.get("set", []) or []
    if not isinstance(overrides, list) or not all(isinstance(o, str) and "=" in o for o in overrides):
        P.add("base.set", f"expected a list of 'key=value' strings, got {overrides!r}")
        overrides = []
    overrides = [*overrides, *extra_overrides]

    params = _mapping(top.get("parameters"), "parameters", ("grid", "zip", "random"), P)
    blocks = {}
    for block in ("grid", "zip"):
        items = params.get(block, []) or []
        if not isinstance(items, list):
            P.add(f"parameters.{block}", f"expected a list of parameters, got {type(items).__name__}")
            items = []
        blocks[block] = [q for i, d in enumerate(items)
                         if (q := _parameter(d, f"parameters.{block}[{i}]", block, P)) is not None]
    zipped = blocks["zip"]
    lengths = {q.name: len(q.values) for q in zipped if q.values is not None}
    if len(set(lengths.values())) > 1:
        P.add("parameters.zip", f"zipped lists must have equal lengths, got {lengths}")
    rnd = _mapping(params.get("random"), "parameters.random",
                   ("samples", "seed", "method", "parameters"), P)
    random_spec = RandomSpec()
    if rnd:
        n = _num(rnd.get("samples"), "parameters.random.samples", P, ge=1, integer=True)
        seed = _num(rnd.get("seed", 0), "parameters.random.seed", P, ge=0, integer=True)
        method = rnd.get("method", "random")
        if method not in SAMPLING_METHODS:
            P.add("parameters.random.method", f"must be one of {', '.join(SAMPLING_METHODS)}, got {method!r}")
        items = rnd.get("parameters")
        if not isinstance(items, list) or not items:
            P.add("parameters.random.parameters", "expected a non-empty list of parameters")
            items = []
        random_spec = RandomSpec(samples=n or 0, seed=seed or 0, method=method, parameters=[
            q for i, d in enumerate(items)
            if (q := _parameter(d, f"parameters.random.parameters[{i}]", "random", P)) is not None])
    if samples is not None:
        if not random_spec.parameters:
            P.add("parameters.random", "--samples given but the sweep has no random parameters")
        if int(samples) < 1:
            P.add("parameters.random.samples", f"--samples must be >= 1, got {samples}")
        random_spec.samples = int(samples)
    all_params = [*blocks["grid"], *zipped, *random_spec.parameters]
    if not all_params:
        P.add("parameters", "nothing to vary: give grid, zip or random parameters")
    seen = set()
    for q in all_params:
        if q.name in seen:
            P.add("parameters", f"parameter name {q.name!r} used twice")
        seen.add(q.name)

    metrics = []
    mraw = top.get("metrics")
    if isinstance(mraw, dict):  # name: path  or  name: {path, unit}
        mraw = [{"name": k, **(v if isinstance(v, dict) else {"path": v})} for k, v in mraw.items()]
    if not isinstance(mraw, list) or not mraw:
        P.add("metrics", "expected a non-empty list of {name, path, unit}")
        mraw = []
    for i, m in enumerate(mraw):
        key = f"metrics[{i}]"
        m = _mapping(m, key, ("name", "path", "unit"), P)
        mname, mpath, unit = m.get("name"), m.get("path"), m.get("unit", "")
        if not isinstance(mname, str) or not _NAME.match(mname or ""):
            P.add(f"{key}.name", f"a metric name is required, got {mname!r}")
            continue
        if not isinstance(mpath, str):
            P.add(f"{key}.path", f"a summary path is required, got {mpath!r}")
            continue
        try:
            parse_selector(mpath)
        except ValueError as e:
            P.add(f"{key}.path", str(e))
            continue
        if not isinstance(unit, str):
            P.add(f"{key}.unit", f"expected a string, got {unit!r}")
            unit = ""
        if mname in seen:
            P.add(f"{key}.name", f"{mname!r} is already a parameter or metric name")
        seen.add(mname)
        metrics.append(MetricSpec(mname, mpath, unit))

    plots = []
    analysis = _mapping(top.get("analysis"), "analysis", ("plots",), P)
    praw = analysis.get("plots", []) or []
    if not isinstance(praw, list):
        P.add("analysis.plots", "expected a list")
        praw = []
    metric_names = {m.name for m in metrics}
    param_names = {q.name for q in all_params}
    for i, d in enumerate(praw):
        key = f"analysis.plots[{i}]"
        d = _mapping(d, key, ("kind", "metric", "x", "y"), P)
        kind, metric, x, y = d.get("kind"), d.get("metric"), d.get("x"), d.get("y")
        if kind not in PLOT_KINDS:
            P.add(f"{key}.kind", f"must be one of {', '.join(PLOT_KINDS)}, got {kind!r}")
        if metric not in metric_names:
            P.add(f"{key}.metric", f"unknown metric {metric!r}; metrics: {', '.join(sorted(metric_names))}")
        for k, v in (("x", x), ("y", y)):
            if (v is not None or k == "x" or kind == "heatmap") and v not in param_names:
                P.add(f"{key}.{k}", f"unknown parameter {v!r}; parameters: {', '.join(sorted(param_names))}")
        plots.append(PlotSpec(kind=kind, metric=metric, x=x, y=y))
    P.raise_if_any()
    sweep = Sweep(name=name, scenario=scenario_path, description=description, overrides=overrides,
                  grid=blocks["grid"], zipped=zipped, random=random_spec, metrics=metrics, plots=plots,
                  source=source)
    _check_keys(sweep)
    return sweep


def _base_yaml(sweep: Sweep) -> str:
    """The base scenario with the base overrides, fully resolved (every field written, so that
    case overrides such as ``edits[0].tibia_offset_mm[0]`` find the full lists)."""
    try:
        scenario = load_scenario(sweep.scenario, sweep.overrides)
    except KneeDrakeError as e:
        raise KneeDrakeError(f"{sweep.source}: base: {e}") from None
    if not scenario.name:
        scenario.name = sweep.scenario.stem
    return scenario_to_yaml(scenario)


def _value_text(value) -> str:
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return repr(value)  # keep floats floats (1.0, not 1)
    return json.dumps(value)


def _check_keys(sweep: Sweep) -> None:
    """Every parameter key must be a settable scenario path (checked with its first value)."""
    base = _base_yaml(sweep)
    problems = []
    for block, items in (("grid", sweep.grid), ("zip", sweep.zipped),
                         ("random.parameters", sweep.random.parameters)):
        for i, q in enumerate(items):
            value = q.values[0] if q.values else (q.low if q.low is not None else q.mean)
            for key in q.keys:
                try:
                    load_scenario_text(base, source="base", overrides=[f"{key}={_value_text(value)}"])
                except KneeDrakeError as e:
                    msg = " ".join(str(e).split())
                    problems.append(f"{sweep.source}: parameters.{block}[{i}] ({q.name}): key "
                                    f"{key!r}: {msg}")
    if problems:
        raise KneeDrakeError(f"{sweep.source}: {len(problems)} problem(s) in sweep parameters", problems)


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
    return hashlib.sha256(scenario_yaml.encode("utf-8")).hexdigest()


def expand_cases(sweep: Sweep) -> list[Case]:
    """Every case of the sweep (grid product × zipped lists × random samples), each with its
    resolved scenario and its id (the first 16 hex digits of its sha256)."""
    base = _base_yaml(sweep)
    grid_sets = [dict(zip([q.name for q in sweep.grid], combo))
                 for combo in itertools.product(*[q.values for q in sweep.grid])] or [{}]
    n_zip = len(sweep.zipped[0].values) if sweep.zipped else 0
    zip_sets = [{q.name: q.values[i] for q in sweep.zipped} for i in range(n_zip)] or [{}]
    rnd_sets = random_samples(sweep.random) or [{}]
    by_name = {q.name: q for q in sweep.parameters}
    cases = []
    for g, z, r in itertools.product(grid_sets, zip_sets, rnd_sets):
        params = {**g, **z, **r}
        overrides = [f"{key}={_value_text(v)}" for name, v in params.items()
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


# ---------------------------------------------------------------------------
# Metric selectors
# ---------------------------------------------------------------------------

_STEP = re.compile(r"\s*([^.\[\]]+?)?\s*((?:\[[^\[\]]*\])*)\s*$")


def parse_selector(path: str) -> list:
    """``a.b[0].c[k=v,k2=v2]`` -> ["a", "b", 0, "c", {"k": v, "k2": v2}] (values YAML-parsed)."""
    if not isinstance(path, str) or not path.strip():
        raise ValueError("empty metric path")
    steps: list = []
    for part in _split_dots(path):
        m = _STEP.match(part)
        if not m or (m.group(1) is None and not m.group(2)):
            raise ValueError(f"malformed metric path {path!r} near {part!r} (expected e.g. "
                             f"table[condition=intact,flexion_deg=30].translation_mm)")
        if m.group(1) is not None:
            steps.append(m.group(1).strip())
        for inner in re.findall(r"\[([^\[\]]*)\]", m.group(2)):
            inner = inner.strip()
            if re.fullmatch(r"-?\d+", inner):
                steps.append(int(inner))
                continue
            conds = {}
            for c in inner.split(","):
                if "=" not in c:
                    raise ValueError(f"malformed selector [{inner}] in {path!r} (expected an index "
                                     f"or field=value[,field=value])")
                k, v = c.split("=", 1)
                try:
                    conds[k.strip()] = yaml.safe_load(v) if v.strip() else ""
                except yaml.YAMLError:
                    conds[k.strip()] = v.strip()
            steps.append(conds)
    return steps


def _split_dots(path: str) -> list[str]:
    parts, depth, cur = [], 0, ""
    for ch in path:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        if ch == "." and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return parts


def _matches(item, conds: dict) -> bool:
    if not isinstance(item, dict):
        return False
    for k, want in conds.items():
        if k not in item:
            return False
        have = item[k]
        if isinstance(want, (int, float)) and not isinstance(want, bool) and \
                isinstance(have, (int, float)) and not isinstance(have, bool):
            if not math.isclose(float(have), float(want), rel_tol=1e-9, abs_tol=1e-9):
                return False
        elif have != want and str(have) != str(want):
            return False
    return True


def select(summary, path: str):
    """The value at ``path`` in a summary; ``KeyError`` with a message naming the failing step."""
    node = summary
    walked = ""
    for step in parse_selector(path):
        if isinstance(step, str):
            if not isinstance(node, dict) or step not in node:
                keys = ", ".join(list(node)[:20]) if isinstance(node, dict) else type(node).__name__
                raise KeyError(f"{path}: no key {step!r} in {walked or 'the summary'} (has: {keys})")
            node = node[step]
            walked = f"{walked}.{step}" if walked else step
        elif isinstance(step, int):
            if not isinstance(node, list) or not -len(node) <= step < len(node):
                raise KeyError(f"{path}: index [{step}] out of range in {walked}")
            node = node[step]
            walked += f"[{step}]"
        else:
            if not isinstance(node, list):
                raise KeyError(f"{path}: {walked} is not a list, cannot select {step}")
            hits = [it for it in node if _matches(it, step)]
            sel = ",".join(f"{k}={v}" for k, v in step.items())
            if len(hits) != 1:
                raise KeyError(f"{path}: {len(hits)} elements of {walked} match [{sel}] "
                               f"(need exactly one)")
            node = hits[0]
            walked += f"[{sel}]"
    return node


def extract_metrics(summary, metrics: list[MetricSpec]) -> tuple[dict, list[str]]:
    values, errors = {}, []
    for m in metrics:
        try:
            v = select(summary, m.path)
            if isinstance(v, bool):
                v = float(v)
            if v is not None and not isinstance(v, (int, float, str)):
                raise KeyError(f"{m.path}: selects a {type(v).__name__}, not a number")
            values[m.column] = float(v) if isinstance(v, (int, float)) else v
        except KeyError as e:
            values[m.column] = None
            errors.append(f"{m.name}: {e.args[0] if e.args else e}")
    return values, errors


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


# ---------------------------------------------------------------------------
# The sweep
# ---------------------------------------------------------------------------


@dc.dataclass
class SweepResult:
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


# ---------------------------------------------------------------------------
# Analysis: heat maps / lines for grids, histograms + sensitivity for Monte Carlo
# ---------------------------------------------------------------------------


def _numeric(v):
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)) and math.isfinite(float(v)):
        return float(v)
    return None


def metric_stats(values: list[float]) -> dict:
    import numpy as np
    x = np.asarray([v for v in values if v is not None], dtype=float)
    if not len(x):
        return {"n": 0}
    q = np.percentile(x, [5, 50, 95])
    return {"n": int(len(x)), "mean": float(x.mean()), "std": float(x.std(ddof=1)) if len(x) > 1 else 0.0,
            "min": float(x.min()), "p05": float(q[0]), "median": float(q[1]), "p95": float(q[2]),
            "max": float(x.max())}


def sensitivity(table: list[dict], params: list[str], metric_cols: list[str]) -> dict:
    """Sensitivity of each metric to the numeric parameters, complete cases only:

    - ``src``: standardized regression coefficients (least squares on z-scores) and the fit's
      ``r2``, when there are at least 2 (d + 1) cases for d varied parameters (else null: too few
      cases for a multiple regression). SRC² sums to R² for uncorrelated inputs.
    - ``spearman``: Spearman rank correlation of the metric with each parameter (any n >= 3).
    - ``ranking``: the parameters by |src| (or |spearman| when src is null); ``method`` says which.
    """
    import numpy as np
    from scipy.stats import spearmanr
    out = {}
    for m in metric_cols:
        rows = [r for r in table if r["status"] == STATUS_COMPLETE and _numeric(r.get(m)) is not None
                and all(_numeric(r.get(p)) is not None for p in params)]
        if len(rows) < 3:
            continue
        X = np.array([[_numeric(r[p]) for p in params] for r in rows], dtype=float)
        y = np.array([_numeric(r[m]) for r in rows], dtype=float)
        keep = [j for j in range(X.shape[1]) if X[:, j].std() > 0]
        entry = {"n": len(rows), "src": None, "r2": None, "spearman": {}, "method": None, "ranking": []}
        if not keep or y.std() == 0:
            entry["note"] = "metric does not vary" if keep else "no varied numeric parameter"
            out[m] = entry
            continue
        for j in keep:
            rho = spearmanr(X[:, j], y).statistic
            entry["spearman"][params[j]] = float(rho) if np.isfinite(rho) else 0.0
        if len(rows) >= 2 * (len(keep) + 1):
            Z = (X[:, keep] - X[:, keep].mean(0)) / X[:, keep].std(0)
            zy = (y - y.mean()) / y.std()
            A = np.column_stack([Z, np.ones(len(zy))])
            coef, *_ = np.linalg.lstsq(A, zy, rcond=None)
            entry["r2"] = 1.0 - float(np.sum((zy - A @ coef) ** 2) / np.sum(zy ** 2))
            entry["src"] = {params[j]: float(c) for j, c in zip(keep, coef[:-1])}
            entry["method"] = "src"
        else:
            entry["method"] = "spearman"
            entry["note"] = (f"{len(rows)} cases for {len(keep)} parameters: too few for a multiple "
                             f"regression (need {2 * (len(keep) + 1)}); ranked by Spearman correlation")
        measure = entry["src"] if entry["src"] is not None else entry["spearman"]
        entry["ranking"] = [k for k, _ in sorted(measure.items(), key=lambda kv: -abs(kv[1]))]
        out[m] = entry
    return out


def _label(name, unit):
    return f"{name} ({unit})" if unit and not name.endswith(f"_{unit}") else name


def _grid_cells(table, x, y, m):
    """Mean of metric ``m`` per (x, y) cell over the complete cases (other parameters averaged)."""
    import numpy as np
    xs = sorted({r[x] for r in table}, key=_sort_key)
    ys = sorted({r[y] for r in table}, key=_sort_key) if y else [None]
    Z = np.full((len(ys), len(xs)), np.nan)
    for i, yv in enumerate(ys):
        for j, xv in enumerate(xs):
            vals = [_numeric(r.get(m)) for r in table if r["status"] == STATUS_COMPLETE and r[x] == xv
                    and (y is None or r[y] == yv)]
            vals = [v for v in vals if v is not None]
            if vals:
                Z[i, j] = float(np.mean(vals))
    return xs, ys, Z


def _sort_key(v):
    n = _numeric(v)
    return (0, n, "") if n is not None else (1, 0.0, str(v))


def _fmt(v):
    n = _numeric(v)
    return f"{n:g}" if n is not None else str(v)


def analyse(sweep: Sweep, table: list[dict], out: Path, wall_time_s: float | None = None,
            executor: str = "", n_run: int = 0) -> tuple[dict, list[Path]]:
    """Write the figures, ``sweep_summary.json`` and ``sweep_summary.md``; return the summary."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    units = {q.name: q.unit for q in sweep.parameters}
    munits = {m.column: m.unit for m in sweep.metrics}
    mnames = {m.column: m.name for m in sweep.metrics}
    complete = [r for r in table if r["status"] == STATUS_COMPLETE]
    failed = [r for r in table if r["status"] == STATUS_FAILED]
    figs: list[Path] = []

    def save(fig, stem):
        p = out / f"{stem}.png"
        fig.savefig(p, dpi=110, bbox_inches="tight")
        plt.close(fig)
        figs.append(p)

    # Grid plots: requested ones, else automatic (first two grid parameters, every metric).
    plots = list(sweep.plots)
    if not plots and sweep.grid:
        g = [q.name for q in sweep.grid]
        for m in sweep.metrics:
            if len(g) >= 2:
                plots.append(PlotSpec("heatmap", m.name, g[0], g[1]))
            plots.append(PlotSpec("line", m.name, g[0], g[1] if len(g) >= 2 else None))
    col_of = {m.name: m.column for m in sweep.metrics}
    grid_tables = {}
    if complete:
        for spec in plots:
            m = col_of[spec.metric]
            xs, ys, Z = _grid_cells(table, spec.x, spec.y, m)
            if not np.isfinite(Z).any():
                continue  # the metric is missing in every case (see metric_errors)
            if spec.kind == "heatmap":
                fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 3, 0.9 * len(ys) + 2.2))
                im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis")
                ax.set_xticks(range(len(xs)), [_fmt(v) for v in xs])
                ax.set_yticks(range(len(ys)), [_fmt(v) for v in ys])
                for i in range(len(ys)):
                    for j in range(len(xs)):
                        if np.isfinite(Z[i, j]):
                            lo, hi = np.nanmin(Z), np.nanmax(Z)
                            light = hi > lo and (Z[i, j] - lo) / (hi - lo) > 0.6
                            ax.text(j, i, f"{Z[i, j]:.3g}", ha="center", va="center",
                                    color="k" if light else "w", fontsize=9)
                ax.set_xlabel(_label(spec.x, units.get(spec.x)))
                ax.set_ylabel(_label(spec.y, units.get(spec.y)))
                fig.colorbar(im, ax=ax, label=_label(spec.metric, munits.get(m)))
                ax.set_title(f"{sweep.name}: {spec.metric}")
                save(fig, f"heatmap_{spec.metric}_{spec.x}_{spec.y}")
                grid_tables[f"{spec.metric}|{spec.x}|{spec.y}"] = {
                    "metric": spec.metric, "x": spec.x, "y": spec.y, "x_values": xs, "y_values": ys,
                    "mean": [[None if not np.isfinite(v) else float(v) for v in row] for row in Z]}
            else:
                fig, ax = plt.subplots(figsize=(5.5, 3.8))
                xn = [_numeric(v) for v in xs]
                xplot = xn if all(v is not None for v in xn) else list(range(len(xs)))
                for i, yv in enumerate(ys):
                    ax.plot(xplot, Z[i], "o-", label=None if yv is None else f"{spec.y} = {_fmt(yv)}")
                if xplot is not xn:
                    ax.set_xticks(xplot, [_fmt(v) for v in xs])
                ax.set_xlabel(_label(spec.x, units.get(spec.x)))
                ax.set_ylabel(_label(spec.metric, munits.get(m)))
                if spec.y:
                    ax.legend(fontsize=8)
                ax.grid(alpha=0.3)
                ax.set_title(f"{sweep.name}: {spec.metric}")
                save(fig, f"line_{spec.metric}_{spec.x}" + (f"_{spec.y}" if spec.y else ""))

    # Distributions and sensitivity (Monte Carlo, or any sweep with enough cases).
    metric_cols = [m.column for m in sweep.metrics]
    stats = {c: {"name": mnames[c], "unit": munits[c], "path": next(m.path for m in sweep.metrics if m.column == c),
                 **metric_stats([_numeric(r.get(c)) for r in complete])} for c in metric_cols}
    pnames = [q.name for q in sweep.parameters]
    sens = sensitivity(table, pnames, metric_cols)
    if sweep.random.parameters and complete:
        n = len(metric_cols)
        ncol = min(3, n)
        nrow = math.ceil(n / ncol)
        fig, axes = plt.subplots(nrow, ncol, figsize=(4.2 * ncol, 3.2 * nrow), squeeze=False)
        for ax, c in zip(axes.flat, metric_cols):
            vals = [v for v in (_numeric(r.get(c)) for r in complete) if v is not None]
            if vals:
                ax.hist(vals, bins=min(20, max(5, len(vals) // 3)), color="tab:blue", alpha=0.8)
                ax.axvline(float(np.mean(vals)), color="k", lw=1)
            ax.set_xlabel(_label(mnames[c], munits[c]))
            ax.set_ylabel("cases")
        for ax in list(axes.flat)[n:]:
            ax.axis("off")
        fig.suptitle(f"{sweep.name}: metric distributions ({len(complete)} cases)")
        fig.tight_layout()
        save(fig, "histograms")
        for c in metric_cols:
            e = sens.get(c) or {}
            if not e.get("ranking"):
                continue
            measure = e["src"] if e["method"] == "src" else e["spearman"]
            items = [(k, measure[k]) for k in e["ranking"][:15]][::-1]
            fig, ax = plt.subplots(figsize=(6, 0.32 * len(items) + 1.5))
            ax.barh([k for k, _ in items], [v for _, v in items],
                    color=["tab:red" if v > 0 else "tab:blue" for _, v in items])
            ax.axvline(0, color="k", lw=0.8)
            if e["method"] == "src":
                ax.set_xlabel("standardized regression coefficient")
                ax.set_title(f"{mnames[c]}: sensitivity (R² = {e['r2']:.2f}, n = {e['n']})", fontsize=10)
            else:
                ax.set_xlabel("Spearman rank correlation")
                ax.set_title(f"{mnames[c]}: sensitivity (n = {e['n']})", fontsize=10)
            fig.tight_layout()
            save(fig, f"tornado_{mnames[c]}")

    summary = {
        "name": sweep.name, "source": sweep.source, "base_scenario": str(sweep.scenario),
        "executor": executor, "cases": len(table), "complete": len(complete), "failed": len(failed),
        "pending": sum(1 for r in table if r["status"] == STATUS_PENDING),
        "resumed": sum(1 for r in complete if r.get("resumed")), "run_now": n_run,
        "wall_time_s": wall_time_s,
        "throughput_cases_per_min": (60.0 * n_run / wall_time_s) if wall_time_s and n_run else None,
        "parameters": {q.name: {"keys": q.keys, "unit": q.unit,
                                "kind": "grid" if q in sweep.grid else "zip" if q in sweep.zipped else "random",
                                **({"values": q.values} if q.values is not None else
                                   {"distribution": q.distribution, "low": q.low, "high": q.high,
                                    "mean": q.mean, "std": q.std})} for q in sweep.parameters},
        "random": {"samples": sweep.random.samples, "seed": sweep.random.seed, "method": sweep.random.method}
        if sweep.random.parameters else None,
        "metrics": stats,
        "sensitivity": sens,
        "grid": grid_tables,
        "failures": [{"case": r["case"], "case_id": r["case_id"], "error": r["error"]} for r in failed],
        "figures": [p.name for p in figs],
    }
    _write_json(out / "sweep_summary.json", summary)
    (out / "sweep_summary.md").write_text(_summary_md(summary), encoding="utf-8")
    return summary, figs


def _summary_md(s: dict) -> str:
    def f(v):
        return "" if v is None else (f"{v:.4g}" if isinstance(v, float) else str(v))
    lines = [f"# Sweep `{s['name']}`", "",
             f"- source: `{s['source']}`; base scenario: `{s['base_scenario']}`",
             f"- cases: {s['cases']} — complete {s['complete']} (resumed {s['resumed']}), failed "
             f"{s['failed']}, pending {s['pending']}",
             f"- executor: {s['executor']}; wall time {f(s['wall_time_s'])} s; "
             f"throughput {f(s['throughput_cases_per_min'])} cases/min", "",
             "## Parameters", "", "| name | kind | unit | values / distribution | keys |", "|---|---|---|---|---|"]
    for k, p in s["parameters"].items():
        vd = (", ".join(_fmt(v) for v in p["values"]) if "values" in p else
              f"uniform [{p['low']:g}, {p['high']:g}]" if p["distribution"] == "uniform" else
              f"normal({p['mean']:g}, {p['std']:g})")
        lines.append(f"| {k} | {p['kind']} | {p['unit']} | {vd} | {'<br>'.join(f'`{x}`' for x in p['keys'])} |")
    lines += ["", "## Metrics", "", "| metric | unit | n | mean | std | min | p05 | median | p95 | max |",
              "|---|---|---|---|---|---|---|---|---|---|"]
    for c, m in s["metrics"].items():
        lines.append(f"| {m['name']} (`{c}`) | {m['unit']} | {m['n']} | " + " | ".join(
            f(m.get(k)) for k in ("mean", "std", "min", "p05", "median", "p95", "max")) + " |")
    if s["grid"]:
        lines += ["", "## Grid (mean per cell)"]
        for g in s["grid"].values():
            lines += ["", f"**{g['metric']}**: rows {g['y']}, columns {g['x']}", "",
                      "| " + g["y"] + " \\ " + g["x"] + " | " + " | ".join(_fmt(v) for v in g["x_values"]) + " |",
                      "|---" * (len(g["x_values"]) + 1) + "|"]
            for yv, row in zip(g["y_values"], g["mean"]):
                lines.append(f"| {_fmt(yv)} | " + " | ".join(f(v) for v in row) + " |")
    if s["sensitivity"]:
        lines += ["", "## Sensitivity (ranked; SRC = standardized regression coefficient, "
                      "rho = Spearman rank correlation)", ""]
        for c, sv in s["sensitivity"].items():
            if not sv.get("ranking"):
                lines.append(f"- {c}: {sv.get('note', 'n/a')}")
                continue
            if sv["method"] == "src":
                top = ", ".join(f"{k} {sv['src'][k]:+.2f}" for k in sv["ranking"][:6])
                lines.append(f"- **{c}** (SRC, R² {sv['r2']:.2f}, n {sv['n']}): {top}")
            else:
                top = ", ".join(f"{k} {sv['spearman'][k]:+.2f}" for k in sv["ranking"][:6])
                lines.append(f"- **{c}** (rho, n {sv['n']}): {top}")
    if s["failures"]:
        lines += ["", "## Failed cases", ""]
        lines += [f"- case {r['case']} (`{r['case_id']}`): {r['error']}" for r in s["failures"]]
    if s["figures"]:
        lines += ["", "## Figures", ""] + [f"![{p}]({p})" for p in s["figures"]]
    return "\n".join(lines) + "\n"
