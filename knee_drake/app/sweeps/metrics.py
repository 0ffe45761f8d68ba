"""Metrics: a case's summary values selected by path, and their table columns.

Metric paths select into ``summary.json``: ``a.b.c`` walks mappings, ``x[2]`` indexes a list and
``table[condition=intact,flexion_deg=30]`` picks the one list element whose fields match (numbers
compare numerically, ``true``/``false``/``null`` as YAML).
"""

from __future__ import annotations

import dataclasses as dc
import math
import re

import yaml


@dc.dataclass
class MetricSpec:
    """One summary metric of a sweep file: its name, its path into ``summary.json``, its unit."""

    name: str
    path: str
    unit: str = ""

    @property
    def column(self) -> str:
        return metric_column(self.name, self.unit)


def metric_column(name: str, unit: str) -> str:
    """Table column of a metric: its name with the unit as suffix (``_mm``) unless already there."""
    suffix = re.sub(r"[^A-Za-z0-9]+", "_", unit or "").strip("_")
    if not suffix or suffix == "1" or name.endswith(f"_{suffix}"):
        return name
    return f"{name}_{suffix}"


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
    """``({column: value}, [errors])`` of the sweep's metrics selected from a case's summary."""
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
