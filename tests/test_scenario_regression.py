"""Every shipped scenario runs and reproduces its stored summary.

The default test command runs each scenario with the overrides its reference names (a shortened
run where the full one is long); ``--run-slow`` also runs the full-duration references."""

import json
from pathlib import Path

import pytest

import regression

SCENARIOS = sorted((regression.REPO / "scenarios").glob("*.yaml"))


def _check(path: Path, full: bool):
    ref_path = regression.reference_path(path.stem, full)
    if not ref_path.exists():
        pytest.fail(f"no regression reference for {path.name}: run tools/update_references.py {path.stem}"
                    f"{' --full' if full else ''}")
    ref = json.loads(ref_path.read_text())
    actual = regression.flatten(regression.run_summary(path, ref["overrides"]))
    problems = regression.compare(ref["values"], actual)
    assert not problems, f"{path.name} differs from {ref_path.name}:\n" + "\n".join(problems[:40])


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_matches_reference(path):
    _check(path, full=False)


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_scenario_full_duration_matches_reference(path):
    short = regression.reference_path(path.stem, False)
    if not regression.reference_path(path.stem, True).exists():
        if short.exists() and not json.loads(short.read_text())["overrides"]:
            pytest.skip(f"{path.name} already runs in full in the default test")
        pytest.fail(f"no full-duration reference for {path.name}: run tools/update_references.py {path.stem} --full")
    _check(path, full=True)
