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
