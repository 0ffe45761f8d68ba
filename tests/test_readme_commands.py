"""Every command the README shows runs here at reduced size and its output is checked.

The commands are read from the README itself (the ``.venv/bin/knee-drake ...`` lines of its
command block and the command ``make demo`` runs), so a command added to the README without a
check here fails ``test_every_readme_command_is_checked``. Each runs through ``knee_drake.app.cli.main``
in a temporary working folder (``runs/`` lands there) with a few ``--set`` overrides that shorten
it; the sweep and report commands run in tests/test_sweeps.py and tests/test_report.py (named
below), the notebook in tests/test_notebook.py."""

import json
import re
import shlex
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

from knee_drake.app import cli, runs

REPO = Path(__file__).resolve().parents[1]
README = REPO / "README.md"

PF_SHORT = ["--set", "passive_flexion.duration_s=0.5", "--set", "passive_flexion.settle_time_s=0.2"]
DRAWER_SHORT = ["--set", "drawer.flexion_deg=[30]", "--set", "drawer.settle_s=0.2", "--set", "drawer.foot_settle_s=0.2",
                "--set", "drawer.ramp_s=0.2", "--set", "drawer.hold_s=0.2", "--set", "output.plots=false"]
QS_SHORT = ["--set", "passive_flexion.target_flexion_deg=5", "--set", "passive_flexion.settle_time_s=0.2",
            "--set", "output.plots=false"]


def readme_commands() -> list[str]:
    """The README's knee-drake commands (without ``.venv/bin/`` and comments), in README order."""
    text = README.read_text(encoding="utf-8")
    demo = re.search(r"`make demo` runs `(knee-drake [^`]+)`", text)
    assert demo, "README no longer says which command `make demo` runs"
    out = [demo.group(1)]
    for line in text.splitlines():
        if line.startswith(".venv/bin/knee-drake "):
            out.append(line.split("#")[0].strip().removeprefix(".venv/bin/"))
    return out


def _status(folder) -> str:
    return runs.read_status(folder)


def _summary(folder) -> dict:
    return json.loads((Path(folder) / "summary.json").read_text(encoding="utf-8"))


def check_demo(out, cwd):
    assert _status(cwd / "runs/passive_flexion") == "COMPLETE"
    assert "run folder: runs/passive_flexion" in out and "plots:" in out
    assert sorted(p.name for p in (cwd / "runs/passive_flexion").glob("*.png"))  # the demo's plots


def check_list(out, cwd):
    for p in (REPO / "scenarios").glob("*.yaml"):
        assert re.search(rf"^{p.stem}\s", out, re.M), p.stem


def check_drawer(out, cwd):
    (folder,) = (cwd / "runs").glob("drawer_anterior-*")
    assert _status(folder) == "COMPLETE"
    s = _summary(folder)
    assert [(r["condition"], r["flexion_deg"]) for r in s["tests"]] == [("intact", 30.0), ("no_acl", 30.0)]
    assert [r["condition"] for r in s["sectioning_tests"]] == ["no_acl"]
    assert "E4" in out  # the comparison table


def check_no_acl(out, cwd):
    folder = cwd / "runs/no_acl"
    assert _status(folder) == "COMPLETE"
    assert "condition: no_acl" in (folder / "scenario.yaml").read_text(encoding="utf-8")
    assert _summary(folder)["knee"]["condition"] == "no_acl"


def check_meshcat(out, cwd):
    (folder,) = (cwd / "runs").glob("passive_flexion_quasistatic-*")
    assert _status(folder) == "COMPLETE"
    html = (folder / "replay.html").read_text(encoding="utf-8")
    assert html.lstrip().lower().startswith("<!doctype html") or "<html" in html[:500].lower()
    assert "replay:" in out


def check_show(out, cwd):
    assert "STATUS: COMPLETE" in out and "E1 peak tibial internal rotation" in out


def check_rerun(out, cwd):
    assert _status(cwd / "runs/no_acl_2") == "COMPLETE"
    assert "summary identical to the original run" in out


def check_osim(out, cwd):
    # OpenSim's "Force::Parameters" tags are XML 1.0 names but not namespace-well-formed
    # (tests/test_opensim_export.py::_parse): parse with "::" renamed.
    root = ET.fromstring((cwd / "knee.osim").read_text(encoding="utf-8").replace("::", "__"))
    assert root.tag == "OpenSimDocument" and len(root.findall(".//Blankevoort1991Ligament")) == 12


#: README command -> (extra arguments that shorten it, check(stdout, cwd)), or the test elsewhere
#: that runs it (module, function).
CHECKS = {
    "knee-drake run scenarios/passive_flexion.yaml --out runs/passive_flexion --force": (PF_SHORT, check_demo),
    "knee-drake list": ([], check_list),
    "knee-drake run drawer_anterior": (DRAWER_SHORT, check_drawer),
    "knee-drake run scenarios/passive_flexion.yaml --set knee.ligaments.condition=no_acl --out runs/no_acl":
        (PF_SHORT, check_no_acl),
    "knee-drake run passive_flexion_quasistatic --meshcat-html": (QS_SHORT, check_meshcat),
    "knee-drake show runs/no_acl": ([], check_show),
    "knee-drake rerun runs/no_acl --out runs/no_acl_2": ([], check_rerun),
    "knee-drake sweep sweeps/acl_graft.yaml --workers 2": ("test_sweeps", "test_shipped_sweep_runs_end_to_end"),
    "knee-drake report": ("test_report", "test_cli_report_runs_the_constraint_sections"),
    "knee-drake export-osim --out knee.osim": ([], check_osim),
}


def test_every_readme_command_is_checked():
    assert readme_commands() == list(CHECKS)
    import importlib

    for value in CHECKS.values():
        if isinstance(value[1], str):  # run in another test module: that test must exist
            assert callable(getattr(importlib.import_module(value[0]), value[1], None)), value
    assert (REPO / "tests" / "test_notebook.py").is_file()  # the README's notebook tour


def test_readme_commands_run(tmp_path, monkeypatch, capsys):
    """The README's commands in README order (show and rerun use the run before them)."""
    for name in ("scenarios", "sweeps"):  # the README's relative paths, from the repository
        (tmp_path / name).symlink_to(REPO / name)
    monkeypatch.chdir(tmp_path)
    for command, (extra, check) in CHECKS.items():
        if isinstance(check, str):
            continue
        argv = shlex.split(command)[1:] + list(extra)
        code = cli.main(argv)
        printed = capsys.readouterr()
        assert code == 0, (command, printed.err[-2000:])
        check(printed.out, tmp_path)
