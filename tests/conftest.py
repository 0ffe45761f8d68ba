"""Test options: ``--run-slow`` also runs the full-duration scenario runs (marked ``slow``)."""

import pytest


def pytest_addoption(parser):
    parser.addoption("--run-slow", action="store_true", default=False,
                     help="also run tests marked slow (full-duration scenario runs)")


def pytest_collection_modifyitems(config, items):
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
