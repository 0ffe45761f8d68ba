"""The sweep file: its schema, reading and checks (every problem named by key path).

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
``edits_not_applied`` (:func:`knee_drake.experiments.drawer.protocol.scenario_for`; README "Parameter
studies"): acl_graft's no-ACL sectioning sub-test cuts the graft.
"""

from __future__ import annotations

import dataclasses as dc
import json
import math
import re
import typing
from pathlib import Path

import yaml

from knee_drake import paths
from knee_drake.app.scenarios import load_scenario, load_scenario_text, scenario_to_yaml, SCENARIOS_DIR
from knee_drake.app.sweeps.metrics import MetricSpec, parse_selector
from knee_drake.errors import KneeDrakeError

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
    """The Monte Carlo block: samples, seed, method (random | lhs) and the sampled parameters."""

    samples: int = 0
    seed: int = 0
    method: str = "random"
    parameters: list[Parameter] = dc.field(default_factory=list)


@dc.dataclass
class PlotSpec:
    """One requested plot: kind (heatmap | line), the metric and the parameter(s) on its axes."""

    kind: str
    metric: str
    x: str
    y: str | None = None


@dc.dataclass
class Sweep:
    """A loaded sweep file: the base scenario and its overrides, the varied parameters, metrics, plots."""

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
    """One case of a sweep: its parameter values, its overrides and its resolved scenario."""

    index: int
    params: dict          # parameter name -> value
    overrides: list[str]  # base overrides + this case's
    scenario_yaml: str | None = None  # resolved scenario (None if it could not be loaded)
    case_id: str = ""
    error: str | None = None  # set when the scenario could not even be loaded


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
    """A :class:`Sweep` from a sweep file's YAML mapping; every problem named by key path in one
    ``KneeDrakeError``. ``base_dir`` resolves a relative base path; ``samples`` overrides random.samples."""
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


def base_yaml(sweep: Sweep) -> str:
    """The base scenario with the base overrides, fully resolved (every field written, so that
    case overrides such as ``edits[0].tibia_offset_mm[0]`` find the full lists)."""
    try:
        scenario = load_scenario(sweep.scenario, sweep.overrides)
    except KneeDrakeError as e:
        raise KneeDrakeError(f"{sweep.source}: base: {e}") from None
    if not scenario.name:
        scenario.name = sweep.scenario.stem
    return scenario_to_yaml(scenario)


def value_text(value) -> str:
    """A parameter value as the text of a ``--set`` override (JSON; floats stay floats)."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return repr(value)  # keep floats floats (1.0, not 1)
    return json.dumps(value)


def _check_keys(sweep: Sweep) -> None:
    """Every parameter key must be a settable scenario path (checked with its first value)."""
    base = base_yaml(sweep)
    problems = []
    for block, items in (("grid", sweep.grid), ("zip", sweep.zipped),
                         ("random.parameters", sweep.random.parameters)):
        for i, q in enumerate(items):
            value = q.values[0] if q.values else (q.low if q.low is not None else q.mean)
            for key in q.keys:
                try:
                    load_scenario_text(base, source="base", overrides=[f"{key}={value_text(value)}"])
                except KneeDrakeError as e:
                    msg = " ".join(str(e).split())
                    problems.append(f"{sweep.source}: parameters.{block}[{i}] ({q.name}): key "
                                    f"{key!r}: {msg}")
    if problems:
        raise KneeDrakeError(f"{sweep.source}: {len(problems)} problem(s) in sweep parameters", problems)
