"""Where the package's data lives: the model data sets (``sdf/``), the named scenarios
(``scenarios/``) and the sweep files (``sweeps/``).

In a source checkout (or an editable install) they are the folders at the top of the repository;
in an installed wheel they are carried inside the package as ``knee_drake/_data/`` (see
``[tool.setuptools]`` in pyproject.toml)."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent
_CHECKOUT = _PACKAGE.parent

#: The repository root when running from a checkout, else None (an installed wheel).
REPO_ROOT: Path | None = _CHECKOUT if (_CHECKOUT / "sdf").is_dir() and (_CHECKOUT / "scenarios").is_dir() else None
#: Folder holding ``sdf/``, ``scenarios/`` and ``sweeps/``.
DATA_ROOT: Path = REPO_ROOT if REPO_ROOT is not None else _PACKAGE / "_data"
SDF_ROOT: Path = DATA_ROOT / "sdf"
SCENARIOS_DIR: Path = DATA_ROOT / "scenarios"
SWEEPS_DIR: Path = DATA_ROOT / "sweeps"


#: The OpenSim interpreter tried last by :func:`osim_python` (this project's machines keep OpenSim 4.6
#: in its own venv there: ``python3.12 -m venv /work/osim_venv && /work/osim_venv/bin/pip install opensim numpy``).
DEFAULT_OSIM_PYTHON = "/work/osim_venv/bin/python"


def osim_python(explicit: str | None = None, probe: bool = False) -> str | None:
    """The Python interpreter that runs the OpenSim side of the comparisons and live checks, in one
    lookup order for every script and test: ``explicit`` (a ``--osim-python`` argument), else
    ``$KNEE_DRAKE_OSIM_PYTHON``, else this interpreter if it can import opensim (the
    ``knee-drake[opensim]`` extra), else :data:`DEFAULT_OSIM_PYTHON`. Returns the first candidate
    given (``explicit`` or the variable), else the first that exists; None when none does.
    ``probe``: also require that the chosen interpreter imports opensim (starts it once; None if not)."""
    import importlib.util
    import os
    import subprocess
    import sys

    cand = explicit or os.environ.get("KNEE_DRAKE_OSIM_PYTHON")
    if cand is None:
        if importlib.util.find_spec("opensim") is not None:
            return sys.executable
        cand = DEFAULT_OSIM_PYTHON
    if not Path(cand).is_file():
        return None
    # a venv's python is a symlink to the base interpreter: compare the paths, not their targets
    if probe and os.path.abspath(cand) != os.path.abspath(sys.executable):
        if subprocess.run([cand, "-c", "import opensim"], capture_output=True).returncode != 0:
            return None
    elif probe and importlib.util.find_spec("opensim") is None:
        return None
    return cand
