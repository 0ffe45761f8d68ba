"""The Python interpreter the live OpenSim checks run in (shared by the tests that compare against
OpenSim 4.6): :func:`knee_drake.paths.osim_python`'s lookup (``$KNEE_DRAKE_OSIM_PYTHON``, else this
interpreter if it can ``import opensim``, else /work/osim_venv/bin/python), if that interpreter
imports opensim; None otherwise (the tests then compare against their committed tables only)."""

from __future__ import annotations

import functools

from knee_drake.paths import osim_python as _lookup


@functools.lru_cache(maxsize=1)
def osim_python() -> str | None:
    """Path of a Python that imports opensim, or None. Probed once per test session (each probe of a
    separate venv starts an interpreter that imports opensim)."""
    return _lookup(probe=True)
