"""Schema checking shared by the scenario config sections (layer 1: imports only the base).

Two passes, both naming the key path in every message:

- :func:`check_data` checks plain YAML data against a config dataclass (or a Drake config struct)
  before ``yaml_load_typed`` reads it: unknown keys (listing the valid ones) and value types.
- :class:`Problems` collects the range / enum checks of the loaded dataclasses; each section's
  ``validate_<section>`` function (``config/<section>.py``) appends to one.

Checks that need data (an anatomy folder, bundle names, recorded files) are not here: they are
:func:`knee_drake.app.scenarios.validate_scenario`'s.
"""

import dataclasses as dc
import math
import types
import typing


# ---------------------------------------------------------------------------
# Schema introspection (dataclasses and Drake's bound config structs)
# ---------------------------------------------------------------------------


def schema_fields(schema) -> dict[str, typing.Any] | None:
    """``{field name: type}`` for a dataclass or a pydrake config struct, else None."""
    if dc.is_dataclass(schema) and isinstance(schema, type):
        hints = typing.get_type_hints(schema)
        return {f.name: hints[f.name] for f in dc.fields(schema)}
    fields = getattr(schema, "__fields__", None)
    if isinstance(schema, type) and isinstance(fields, tuple):
        return {f.name: f.type for f in fields}
    return None


def is_optional(tp) -> tuple[bool, typing.Any]:
    """``(True, T)`` for ``T | None``, else ``(False, tp)``."""
    origin = typing.get_origin(tp)
    if origin is typing.Union or origin is types.UnionType:
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if len(args) == 1 and len(typing.get_args(tp)) == 2:
            return True, args[0]
    return False, tp


def type_name(tp) -> str:
    """The schema type in words, for messages."""
    optional, inner = is_optional(tp)
    if optional:
        return f"{type_name(inner)} or null"
    if typing.get_origin(tp) is list:
        (arg,) = typing.get_args(tp)
        return f"a list of {type_name(arg)}"
    if schema_fields(tp) is not None:
        return "a mapping"
    return {float: "a number", int: "an integer", bool: "true/false", str: "a string"}.get(
        tp, getattr(tp, "__name__", str(tp)))


def describe(value) -> str:
    """A short repr of a YAML value with its type, for messages."""
    text = repr(value)
    if len(text) > 60:
        text = text[:57] + "..."
    return f"{text} ({type(value).__name__})" if not isinstance(value, str) else text


def _as_float(value):
    """Accept ints, floats and number-like strings (YAML 1.1 reads ``1e-3`` as a string)."""
    if isinstance(value, bool):
        return None
    try:
        if isinstance(value, (int, float)):
            return float(value)
        if isinstance(value, str):
            return float(value.strip())
    except (ValueError, OverflowError):
        return None
    return None


def check_data(data, tp, path: str, problems: list[str]):
    """Check plain YAML data against the schema type ``tp``; return normalised data
    (floats as floats) and append one message per problem, naming the key path."""
    where = path or "(top level)"
    optional, inner = is_optional(tp)
    if optional:
        if data is None:
            return None
        tp = inner
    fields = schema_fields(tp)
    if fields is not None:
        if not isinstance(data, dict):
            problems.append(f"{where}: expected a mapping with keys {', '.join(fields)}, "
                            f"got {describe(data)}")
            return None
        out = {}
        for key, value in data.items():
            sub = f"{path}.{key}" if path else str(key)
            if key not in fields:
                section = path or "the top level"
                problems.append(f"{sub}: unknown key {key!r} in {section}; valid keys: "
                                f"{', '.join(fields)}")
                continue
            checked = check_data(value, fields[key], sub, problems)
            out[key] = checked
        return out
    if typing.get_origin(tp) is list:
        (arg,) = typing.get_args(tp)
        if not isinstance(data, list):
            problems.append(f"{where}: expected {type_name(tp)}, got {describe(data)}")
            return None
        return [check_data(v, arg, f"{path}[{i}]", problems) for i, v in enumerate(data)]
    if tp is float:
        x = _as_float(data)
        if x is None:
            problems.append(f"{where}: expected a number, got {describe(data)}")
        return x
    if tp is int:
        if isinstance(data, bool) or not isinstance(data, int):
            problems.append(f"{where}: expected an integer, got {describe(data)}")
            return None
        return data
    if tp is bool:
        if not isinstance(data, bool):
            problems.append(f"{where}: expected true or false, got {describe(data)}")
            return None
        return data
    if tp is str:
        if not isinstance(data, str):
            problems.append(f"{where}: expected a string, got {describe(data)}")
            return None
        return data
    problems.append(f"{where}: unsupported schema type {tp!r} (a knee_drake bug)")
    return None


def yaml_problem(e: Exception) -> str:
    """Where and what a PyYAML error is (``line L, column C: problem``)."""
    mark = getattr(e, "problem_mark", None)
    problem = getattr(e, "problem", None) or (str(e).splitlines() or [type(e).__name__])[0]
    if mark is not None:
        return f"line {mark.line + 1}, column {mark.column + 1}: {problem}"
    return str(problem)


# ---------------------------------------------------------------------------
# Range and enum checks of loaded sections
# ---------------------------------------------------------------------------


def show(value) -> str:
    """A value as the user wrote it (``30``, not ``30.0``)."""
    if isinstance(value, float) and value.is_integer() and abs(value) < 1e15:
        return str(int(value))
    return repr(value)


class Problems(list):
    """The problems found so far, each ``"<key path>: <what is wrong>"``."""

    def bad(self, key: str, msg: str) -> None:
        """Record that ``key`` is wrong: ``msg`` says how."""
        self.append(f"{key}: {msg}")

    def number(self, key, value, *, gt=None, ge=None, le=None, lo_hi=None) -> None:
        """A finite number, optionally > gt, >= ge, <= le or within lo_hi (the field's units)."""
        try:
            x = float(value)
        except (TypeError, ValueError):
            self.bad(key, f"expected a number, got {show(value)}")
            return
        if not math.isfinite(x):
            self.bad(key, f"must be finite, got {show(value)}")
        elif gt is not None and not x > gt:
            self.bad(key, f"must be > {gt:g}, got {show(value)}")
        elif ge is not None and not x >= ge:
            self.bad(key, f"must be >= {ge:g}, got {show(value)}")
        elif le is not None and not x <= le:
            self.bad(key, f"must be <= {le:g}, got {show(value)}")
        elif lo_hi is not None and not lo_hi[0] <= x <= lo_hi[1]:
            self.bad(key, f"must be within [{lo_hi[0]:g}, {lo_hi[1]:g}], got {show(value)}")

    def enum(self, key, value, allowed) -> None:
        """``value`` must be one of ``allowed``."""
        if value not in allowed:
            self.bad(key, f"must be one of {', '.join(allowed)}, got {value!r}")
