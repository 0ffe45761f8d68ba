"""Robustness of the CLI and the data files: a run killed with SIGKILL leaves no folder that
looks complete, reruns reproduce the numbers byte for byte, and every malformed data file
gives a clear ``error: <file>: ...`` (exit 2, no traceback).

Not covered here: the gait readers (.mot/.trc) are being written elsewhere; their malformed-file
tests belong with them."""

import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from knee_drake.app import cli
from knee_drake.app.runs import read_status

REPO = Path(__file__).resolve().parents[1]
SRC = REPO / "sdf" / "lenhart2015"
SCENARIO = REPO / "scenarios" / "passive_flexion.yaml"
SHORT = ["output.plots=false", "passive_flexion.duration_s=0.5", "passive_flexion.settle_time_s=0.2"]
KNEE_DRAKE = [sys.executable, "-m", "knee_drake"]


def robustness(request, kind, label):
    request.node.user_properties.append(("robustness", f"{kind}:{label}"))


def run_args(out, *sets, scenario=SCENARIO):
    argv = ["run", str(scenario), "--out", str(out)]
    for s in sets:
        argv += ["--set", s]
    return argv


# --- atomic run folders under SIGKILL ---------------------------------------------------------


def _spawn(out, *sets, log=None):
    return subprocess.Popen(KNEE_DRAKE + run_args(out, *sets), cwd=REPO, stdout=subprocess.DEVNULL,
                            stderr=log if log is not None else subprocess.DEVNULL, start_new_session=True)


def _assert_nothing_looks_complete(out: Path):
    if out.exists():
        assert read_status(out) != "COMPLETE", f"{out} looks complete after SIGKILL"
    siblings = [p.name for p in out.parent.iterdir() if p.name != out.name]
    assert all(re.fullmatch(re.escape(out.name) + r"\.(tmp|old)-\d+", n) for n in siblings), siblings


def test_sigkill_mid_simulation_and_mid_write_leave_no_complete_folder(tmp_path, request):
    robustness(request, "atomicity", "SIGKILL mid-simulation")
    base = tmp_path / "runs"
    base.mkdir()
    # 1. mid-simulation: a very long fall (minutes of wall time), killed after 3 s
    #    (tqdm draws no progress bar without a terminal, so time it)
    out = base / "killed"
    proc = _spawn(out, "output.plots=false", "passive_flexion.duration_s=600")
    time.sleep(3.0)
    assert proc.poll() is None
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=30)
    assert proc.returncode == -signal.SIGKILL
    _assert_nothing_looks_complete(out)
    assert not out.exists()  # nothing is on disk until the run is over

    # 2. while the folder is being written (figures take a while): kill as soon as the .tmp
    #    sibling appears
    out2 = base / "killed_writing"
    proc = _spawn(out2, *SHORT[1:])  # plots on: writing the PNGs is the slow part
    seen_tmp = False
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if any(p.name.startswith("killed_writing.tmp-") for p in base.iterdir()):
            seen_tmp = True
            os.killpg(proc.pid, signal.SIGKILL)
            break
        time.sleep(0.002)
    proc.wait(timeout=30)
    if seen_tmp:  # (if the write won the race the folder is complete, which is also fine)
        robustness(request, "atomicity", "SIGKILL while writing the folder")
        _assert_nothing_looks_complete(out2)
        assert any(p.name.startswith("killed_writing.tmp-") for p in base.iterdir())

    # 3. running again succeeds (no --force needed: the killed run left no folder behind)
    code = subprocess.run(KNEE_DRAKE + run_args(out, *SHORT), cwd=REPO, capture_output=True,
                          text=True, timeout=120).returncode
    assert code == 0 and read_status(out) == "COMPLETE"


def test_rerun_reproduces_identical_numbers(tmp_path, capsys, request):
    """``knee-drake rerun RUN_DIR`` runs the saved scenario.yaml again: identical numbers."""
    robustness(request, "reproducibility", "rerun")
    first = tmp_path / "first"
    assert cli.main(run_args(first, *SHORT)) == 0
    capsys.readouterr()
    second = tmp_path / "second"
    assert cli.main(["rerun", str(first), "--out", str(second)]) == 0
    assert "summary identical to the original run" in capsys.readouterr().out
    assert (first / "timeseries.csv").read_bytes() == (second / "timeseries.csv").read_bytes()
    assert (first / "summary.json").read_bytes() == (second / "summary.json").read_bytes()
    assert (first / "scenario.yaml").read_bytes() == (second / "scenario.yaml").read_bytes()


def test_two_cli_runs_in_separate_processes_are_byte_identical(tmp_path, request):
    robustness(request, "reproducibility", "two processes")
    outs = [tmp_path / "a", tmp_path / "b"]
    for out in outs:
        r = subprocess.run(KNEE_DRAKE + run_args(out, *SHORT), cwd=REPO, capture_output=True, text=True,
                           timeout=120)
        assert r.returncode == 0, r.stderr
    a, b = ((o / "timeseries.csv").read_bytes() for o in outs)
    assert a == b and len(a) > 1000


# --- malformed data files ----------------------------------------------------------------------

SDF_FILES = ("ligaments.csv", "contact.yaml", "body.yaml", "knee_spherical.sdf")
MESHES = ("femur_subchondral.obj", "tibia_bone.obj", "tibia_cartilage.obj", "fibula_bone.obj")


@pytest.fixture
def anatomy_copy(tmp_path, monkeypatch):
    """A copy of sdf/lenhart2015 (spherical variant) under $KNEE_DRAKE_SDF_PATH as 'broken'."""
    root = tmp_path / "anatomies"
    dst = root / "broken"
    (dst / "meshes").mkdir(parents=True)
    for f in SDF_FILES:
        shutil.copy(SRC / f, dst / f)
    for f in MESHES:
        (dst / "meshes" / f).symlink_to(SRC / "meshes" / f)
    monkeypatch.setenv("KNEE_DRAKE_SDF_PATH", str(root))
    return dst


def _run_broken(tmp_path, capsys):
    code = cli.main(run_args(tmp_path / "out", *SHORT, "knee.anatomy=broken"))
    err = capsys.readouterr().err
    return code, err


def _lines(path):
    return path.read_text().splitlines(keepends=True)


def _edit_csv_cell(path, row, column, value):
    lines = _lines(path)
    header = lines[0].rstrip("\n").split(",")
    cells = lines[row].split(",")
    cells[header.index(column)] = value
    lines[row] = ",".join(cells)
    path.write_text("".join(lines))


def _truncate(path, fraction=0.5, real_copy=True):
    if path.is_symlink():
        target = path.resolve()
        path.unlink()
        data = target.read_bytes()
    else:
        data = path.read_bytes()
    path.write_bytes(data[: int(len(data) * fraction)])


MALFORMED = {
    # ligaments.csv
    "ligaments.csv wrong columns": (
        lambda d: d.joinpath("ligaments.csv").write_text(
            "".join(_lines(d / "ligaments.csv")).replace("k2_N_per_mm", "k2", 1)),
        ["ligaments.csv", "missing column(s) k2_N_per_mm"]),
    "ligaments.csv text in a number": (
        lambda d: _edit_csv_cell(d / "ligaments.csv", 3, "slack_length_mm", "thirty"),
        ["ligaments.csv", "row 3 (aPCL), column slack_length_mm: not a number: 'thirty'"]),
    "ligaments.csv empty": (lambda d: d.joinpath("ligaments.csv").write_text(""),
                            ["ligaments.csv", "missing column(s)"]),
    "ligaments.csv header only": (
        lambda d: d.joinpath("ligaments.csv").write_text(_lines(d / "ligaments.csv")[0]),
        ["ligaments.csv", "no bundles"]),
    # (a cut inside a row's last, free-text column leaves a valid file with fewer bundles:
    # that cannot be told from an intentionally shorter file)
    "ligaments.csv truncated mid-row": (
        lambda d: d.joinpath("ligaments.csv").write_text(
            "".join(_lines(d / "ligaments.csv")[:4]) + _lines(d / "ligaments.csv")[4][:40]),
        ["ligaments.csv", "row 4 (pPCL), column", "not a number: ''"]),
    # attachment points off the bone
    "ligaments.csv femoral point 200 mm off": (
        lambda d: _edit_csv_cell(d / "ligaments.csv", 1, "femur_x_mm", "200.0"),
        ["ligaments.csv", "bundle aACL: femoral attachment (200.0,", "outside the femur meshes' bounding box"]),
    "ligaments.csv tibial point 80 mm off": (
        lambda d: _edit_csv_cell(d / "ligaments.csv", 8, "tibia_y_mm", "80.0"),
        ["ligaments.csv", "bundle LCL: tibial attachment", "outside the tibia meshes' bounding box"]),
    # contact.yaml / body.yaml
    "contact.yaml missing reference_point_mm": (
        lambda d: d.joinpath("contact.yaml").write_text(
            re.sub(r"(?m)^reference_point_mm:.*\n(?:[ -].*\n)*", "", (d / "contact.yaml").read_text())),
        ["contact.yaml", "reference_point_mm missing"]),
    "contact.yaml not YAML": (lambda d: d.joinpath("contact.yaml").write_text("a: [1, 2\nb: }"),
                              ["contact.yaml", "not valid YAML"]),
    "contact.yaml empty": (lambda d: d.joinpath("contact.yaml").write_text(""),
                           ["contact.yaml", "expected a mapping"]),
    "body.yaml a list": (lambda d: d.joinpath("body.yaml").write_text("- 1\n- 2\n"),
                         ["body.yaml", "expected a mapping"]),
    # meshes and the SDF
    "tibia_bone.obj truncated": (lambda d: _truncate(d / "meshes" / "tibia_bone.obj", 0.37),
                                 ["tibia_bone.obj", "truncated or corrupt mesh"]),
    "femur_subchondral.obj empty": (lambda d: _truncate(d / "meshes" / "femur_subchondral.obj", 0.0),
                                    ["femur_subchondral.obj", "0 vertices and 0 faces"]),
    "fibula_bone.obj missing": (lambda d: (d / "meshes" / "fibula_bone.obj").unlink(),
                                ["fibula_bone.obj", "mesh file not found"]),
    "knee_spherical.sdf truncated": (lambda d: _truncate(d / "knee_spherical.sdf", 0.6),
                                     ["knee_spherical.sdf", "Drake cannot load the knee model"]),
    "knee_spherical.sdf without tibia link": (
        lambda d: d.joinpath("knee_spherical.sdf").write_text(
            (d / "knee_spherical.sdf").read_text().replace('<link name="tibia">', '<link name="shin">')),
        ["knee_spherical.sdf", "no link named 'tibia'"]),
}


@pytest.mark.parametrize("case", list(MALFORMED))
def test_malformed_data_file_gives_a_clear_error(anatomy_copy, tmp_path, capsys, request, case):
    robustness(request, "malformed", case)
    damage, expected = MALFORMED[case]
    damage(anatomy_copy)
    code, err = _run_broken(tmp_path, capsys)
    assert code == cli.EXIT_USER_ERROR, err
    assert "Traceback" not in err
    for text in expected:
        assert text in err, f"{text!r} not in:\n{err}"
    assert str(anatomy_copy) in err  # the message names the file with its folder
    out = tmp_path / "out"
    assert not out.exists() or read_status(out) != "COMPLETE"


@pytest.mark.parametrize("content,expected", [
    ("", "empty scenario file"),
    ("knee:\n  anatomy: lenhart2015\n  ligaments:\n    condition: [intact\n", "malformed YAML"),
    ("\x00\x01\x02garbage: [", "malformed YAML"),
    ("- just\n- a list\n", "a scenario must be a YAML mapping"),
], ids=["empty", "truncated", "binary", "list"])
def test_malformed_scenario_file_gives_a_clear_error(tmp_path, capsys, request, content, expected):
    robustness(request, "malformed", f"scenario yaml ({expected})")
    path = tmp_path / "bad.yaml"
    path.write_text(content)
    code = cli.main(["run", str(path), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == cli.EXIT_USER_ERROR and str(path) in err and expected in err and "Traceback" not in err
    assert not (tmp_path / "out").exists()


def test_truncated_scenario_copy_of_a_real_scenario(tmp_path, capsys, request):
    """Cut a real scenario at every line: each prefix either loads or is a clear error."""
    text = SCENARIO.read_text()
    from knee_drake.errors import KneeDrakeError
    from knee_drake.app.scenarios import load_scenario_text, validate_scenario

    for cut in range(0, len(text), 7):
        robustness(request, "fuzz", f"scenario prefix {cut}")
        try:
            validate_scenario(load_scenario_text(text[:cut], "cut.yaml"), "cut.yaml")
        except KneeDrakeError as e:
            assert "cut.yaml" in str(e)


def test_sdf_path_env_lists_extra_anatomies(anatomy_copy):
    from knee_drake.data.anatomy import available_anatomies, find_anatomy_folder, load_anatomy

    assert "broken" in available_anatomies() and "lenhart2015" in available_anatomies()
    assert find_anatomy_folder("broken") == anatomy_copy
    assert load_anatomy("broken").folder == anatomy_copy
