"""knee_drake.paths.osim_python: one lookup order for every OpenSim script and test."""

import sys

from knee_drake import paths


def test_lookup_order(tmp_path, monkeypatch):
    fake = tmp_path / "python"
    fake.write_text("")
    other = tmp_path / "other_python"
    other.write_text("")
    monkeypatch.setenv("KNEE_DRAKE_OSIM_PYTHON", str(other))
    assert paths.osim_python(str(fake)) == str(fake)  # an explicit --osim-python first
    assert paths.osim_python() == str(other)  # then the variable
    assert paths.osim_python(str(tmp_path / "missing")) is None  # a named one that is absent: None
    monkeypatch.delenv("KNEE_DRAKE_OSIM_PYTHON")
    monkeypatch.setattr(paths, "DEFAULT_OSIM_PYTHON", str(fake))
    import importlib.util

    has_opensim = importlib.util.find_spec("opensim") is not None
    # then this interpreter if it imports opensim, else the default venv
    assert paths.osim_python() == (sys.executable if has_opensim else str(fake))
    monkeypatch.setattr(paths, "DEFAULT_OSIM_PYTHON", str(tmp_path / "missing"))
    assert paths.osim_python() == (sys.executable if has_opensim else None)


def test_probe_rejects_an_interpreter_without_opensim(monkeypatch):
    monkeypatch.delenv("KNEE_DRAKE_OSIM_PYTHON", raising=False)
    import importlib.util

    if importlib.util.find_spec("opensim") is None:  # this interpreter cannot import it
        monkeypatch.setenv("KNEE_DRAKE_OSIM_PYTHON", sys.executable)
        assert paths.osim_python() == sys.executable
        assert paths.osim_python(probe=True) is None
