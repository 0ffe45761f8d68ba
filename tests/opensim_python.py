"""The Python interpreter the live OpenSim checks run in (shared by the tests that compare against
OpenSim 4.6): this one if it can ``import opensim``, else ``$KNEE_DRAKE_OSIM_PYTHON`` (default
/work/osim_venv/bin/python) if that interpreter can; None otherwise (the tests then compare against
their committed tables only)."""

from __future__ import annotations

import functools
import importlib.util
import os
import subprocess
import sys
from pathlib import Path


@functools.lru_cache(maxsize=1)
def osim_python() -> str | None:
    """Path of a Python that imports opensim, or None. Probed once per test session (each probe of a
    separate venv starts an interpreter that imports opensim)."""
    if importlib.util.find_spec("opensim") is not None:
        return sys.executable
    cand = os.environ.get("KNEE_DRAKE_OSIM_PYTHON", "/work/osim_venv/bin/python")
    if Path(cand).is_file() and subprocess.run([cand, "-c", "import opensim"], capture_output=True).returncode == 0:
        return cand
    return None
