"""The installable package carries its data: pyproject maps sdf/, scenarios/ and sweeps/ into
knee_drake/_data/ and knee_drake.paths finds the data in a checkout or an installed wheel."""

import tomllib
from pathlib import Path

from knee_drake import paths

REPO = Path(__file__).resolve().parents[1]


def test_pyproject_maps_every_data_folder_into_the_package():
    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]
    mapping = cfg["package-dir"]
    for folder in ("sdf", "scenarios", "sweeps"):
        package = f"knee_drake._data.{folder}"
        assert mapping[package] == folder and (REPO / folder).is_dir()
        assert package in cfg["packages"]
        assert cfg["package-data"][package], package
    assert cfg["package-data"]["knee_drake._data.sdf"] == ["**/*"]  # nested meshes, READMEs, licences


def test_pyproject_lists_every_package():
    """A package left out of the list is missing from the wheel (an installed knee-drake fails on import)."""
    listed = set(tomllib.loads((REPO / "pyproject.toml").read_text())["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(REPO).parts) for p in (REPO / "knee_drake").rglob("__init__.py")}
    assert sorted(found - listed) == []


def test_paths_point_at_the_checkout_data():
    assert paths.REPO_ROOT == REPO
    assert (paths.SDF_ROOT / "lenhart2015" / "knee_spherical.sdf").is_file()
    assert (paths.SCENARIOS_DIR / "passive_flexion.yaml").is_file()
    assert (paths.SWEEPS_DIR / "acl_graft.yaml").is_file()
