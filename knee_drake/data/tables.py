"""Reading the project's CSV data files (``#`` comment lines carry their provenance)."""

from __future__ import annotations


def data_lines(path: str) -> list[str]:
    """The lines of a CSV data file without blank lines and ``#`` comment lines."""
    with open(path, newline="", encoding="utf-8") as handle:
        return [ln for ln in handle if ln.strip() and not ln.lstrip().startswith("#")]
