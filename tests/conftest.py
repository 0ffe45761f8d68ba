"""Test options: ``--run-slow`` also runs the full-duration scenario runs (marked ``slow``);
``-m quick`` runs the quick suite (``make check``, see QUICK_MODULES below)."""

import pytest


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False,
                     help="also run tests marked slow (full-duration scenario runs)")


# --- make check: the quick suite (pytest -m quick) ------------------------------------------
# Laws, config, systems, kinematics, the app's plumbing and short physics checks: under 2 min on
# 2 cores. Chosen by measured time (pytest --durations): these modules minus the tests that need
# a long simulation (their fixtures or their own runs, each > 2 s). `make test` runs everything.
QUICK_MODULES = {
    "test_ligaments", "test_ligament_fibres", "test_wrap_cylinder", "test_wrap_ellipsoid",  # laws
    "test_scenarios", "test_packaging", "test_repository_root", "test_layers",  # config, layout
    "test_health", "test_kinematics", "test_knee", "test_extension_frames", "test_constraint_envelope",
    "test_gait_continuation", "test_gait_cycle", "test_anatomy_fit", "test_subject_data", "test_drawer",
    "test_constraint_model", "test_mechanism",  # systems, model data, short physics
    "test_cli",  # the run folder and the CLI's exit codes
    "test_muscle_law", "test_static_optimization",  # muscle law and static optimization (the path and
    # system tests stay out: the numba kernel compiles for ~25 s on a fresh checkout)
}
#: Module fixtures that run a long simulation (a test using one is not quick).
SLOW_FIXTURES = {"lenhart_path", "comparison", "foot_30", "anterior_30", "posterior_90"}
#: Tests of the quick modules that take > 2 s by themselves.
SLOW_TESTS = {
    "test_planar_wrap_close_to_free_shortest_path", "test_lenhart_4link_mechanism_runs_0_to_90_without_locking",
    "test_thesis_table_matches_reference", "test_with_the_lenhart_link_bundles_the_acl_link_stretches_beyond_5pct",
    "test_mutations_raise_only_knee_drake_error", "test_mean_bundle_links_lock_and_the_error_names_the_fibres",
    "test_foot_hold_rotational_drawer_locks_the_rotated_pose", "test_derivation_reproduces_committed_files",
    "test_surface_contact_mechanism_locks_near_extension",
    "test_subject01_knee_reaction_peaks_within_10_percent_of_opensim",
}


def _is_quick(item) -> bool:
    module = item.path.stem if hasattr(item, "path") else ""
    name = getattr(item, "originalname", None) or item.name.split("[")[0]
    return (module in QUICK_MODULES and name not in SLOW_TESTS
            and not SLOW_FIXTURES & set(getattr(item, "fixturenames", ())))


def pytest_collection_modifyitems(config, items):
    for item in items:
        if _is_quick(item):
            item.add_marker(pytest.mark.quick)
    if config.getoption("--run-slow"):
        return
    skip = pytest.mark.skip(reason="full-duration run: use --run-slow (make test-all)")
    for item in items:
        if "slow" in item.keywords:
            item.add_marker(skip)


# --- robustness counts (tools/robustness_counts.py quotes them in docs/robustness.md) --------
# Fuzzed inputs: the examples Hypothesis ran (its per-test statistics, summed). Monitors and
# malformed files: cases that tests record with
#     request.node.user_properties.append(("robustness", "monitor:<name>" | "malformed:<what>" | "fuzz:<what>"))

import re as _re

_ROBUSTNESS = {"fuzz_examples": 0, "fuzz_tests": 0, "cases": []}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    report = outcome.get_result()
    if report.when != "teardown":
        return
    stats = getattr(item, "hypothesis_statistics", None)
    if stats:
        n = sum(int(a) + int(b) + int(c) for a, b, c in
                _re.findall(r"(\d+) passing, (\d+) failing, and (\d+) invalid", stats))
        _ROBUSTNESS["fuzz_examples"] += n
        _ROBUSTNESS["fuzz_tests"] += 1
    for key, value in item.user_properties:
        if key == "robustness":
            _ROBUSTNESS["cases"].append((item.nodeid, str(value)))


def robustness_counts() -> dict:
    """The counts of this pytest session (see the comment above)."""
    cases = _ROBUSTNESS["cases"]
    by_kind = {}
    for _, value in cases:
        kind, _, label = value.partition(":")
        by_kind.setdefault(kind, []).append(label)
    return {"fuzzed_inputs": _ROBUSTNESS["fuzz_examples"] + len(by_kind.get("fuzz", [])),
            "hypothesis_examples": _ROBUSTNESS["fuzz_examples"],
            "hypothesis_tests": _ROBUSTNESS["fuzz_tests"],
            "hand_written_bad_values": len(by_kind.get("fuzz", [])),
            "monitor_cases": len(by_kind.get("monitor", [])),
            "monitors": sorted(set(label.split(" ")[0] for label in by_kind.get("monitor", []))),
            "malformed_files": len(by_kind.get("malformed", [])),
            "malformed_labels": by_kind.get("malformed", []),
            "atomicity_kills": len(by_kind.get("atomicity", [])),
            "reproducibility_checks": len(by_kind.get("reproducibility", []))}


def pytest_terminal_summary(terminalreporter):
    c = robustness_counts()
    if not (c["fuzzed_inputs"] or c["monitor_cases"] or c["malformed_files"] or c["atomicity_kills"]):
        return
    tr = terminalreporter
    tr.section("robustness counts")
    tr.write_line(f"fuzzed inputs tried: {c['fuzzed_inputs']} ({c['hypothesis_examples']} Hypothesis examples "
                  f"in {c['hypothesis_tests']} test(s) + {c['hand_written_bad_values']} hand-written bad values)")
    tr.write_line(f"health monitors tested: {len(c['monitors'])} ({', '.join(c['monitors'])}) "
                  f"in {c['monitor_cases']} broken-scenario cases")
    tr.write_line(f"malformed data files tried: {c['malformed_files']}")
    tr.write_line(f"SIGKILLed runs checked for atomicity: {c['atomicity_kills']}; "
                  f"byte-for-byte reproducibility checks: {c['reproducibility_checks']}")
