"""Count what the robustness tests try, so the numbers can be quoted.

    python tools/robustness_counts.py            # print the counts
    python tools/robustness_counts.py --write    # also rewrite docs/robustness.md

Runs the robustness test files under pytest; tests/conftest.py prints a "robustness counts"
section (Hypothesis examples run by the fuzz tests + hand-written bad values, health
monitors tripped by broken scenarios, malformed data files tried, SIGKILLed runs). The
counts of Hypothesis examples vary a little from run to run (it stops early on duplicates).
"""

import argparse
import datetime as dt
import re
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
#: The Hypothesis fuzz tests, plus every test file that records robustness cases (found below).
FUZZ_FILES = ["tests/test_scenarios.py", "tests/test_cli.py"]


def test_files() -> list[str]:
    recording = sorted(str(p.relative_to(REPO)) for p in (REPO / "tests").glob("test_*.py")
                       if '"robustness"' in p.read_text(encoding="utf-8"))
    return [f for f in FUZZ_FILES if (REPO / f).is_file()] + [f for f in recording if f not in FUZZ_FILES]
DOC = REPO / "docs" / "robustness.md"


def run_counts() -> tuple[str, str]:
    files = test_files()
    proc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *files],
                          cwd=REPO, capture_output=True, text=True)
    out = proc.stdout
    m = re.search(r"=+ robustness counts =+\n(.*?)(?:\n=+|\Z)", out, flags=re.S)
    counts = "\n".join(line for line in m.group(1).strip().splitlines()
                        if not re.match(r"\d+ (passed|failed|error)", line)) if m else \
        "(no robustness counts section: did the tests run?)"
    result = out.strip().splitlines()[-1] if out.strip() else f"pytest exit {proc.returncode}"
    return counts, result


DOC_TEMPLATE = """# Robustness: validated inputs, health checks, atomic run folders, reproducibility

Counts from `python tools/robustness_counts.py --write` ({when}; pytest on
{files}):

```
{counts}
pytest: {result}
```

## What is checked

- **Validated inputs** (schema: `knee_drake/config/`; data checks: `knee_drake/app/scenarios.py`): every scenario key is checked for type, range and
  enum; Hypothesis mutates a valid scenario (delete/rename/swap keys, damage the text) and
  only `KneeDrakeError`s naming the file may come out (`tests/test_scenarios.py`,
  `tests/test_cli.py`); every prefix of a real scenario file is either valid or a clear error.
- **Health monitors** (`knee_drake/build/simulation.py`, limits in the scenario's `health:` section):
  `finite_state` (NaN/Inf, every step), `separation` (`max_separation_mm`), `ligament_strain`
  (`max_strain`), `penetration` (`max_penetration_mm`) and `energy_growth` (`energy_growth_J`: the
  knee's kinetic + gravitational + ligament strain energy, `ligaments.blankevoort_energy`, may not rise
  while no external work is done: it is active only while the flexion rig is "free" and no drawer
  load, quadriceps or tendon system is connected). Checks run every 0.01 s of simulated time (every
  step for coarse steps). A tripped monitor stops the run: exit code 3, `STATUS FAILED: monitor
  '<name>': <value> at t = <time> s (limit ...)`, and the logged time series up to the failure in
  `timeseries.csv` (`tests/test_health.py`). Broken scenarios used: slack length ×0.5 (strain),
  stiffness ×1e4 (separation), the validation's maximum time step 0.01 s with the rig holding
  (separation) and released (energy growth), tight limits from the `health:` section (penetration,
  strain). A healthy fall keeps its energy falling monotonically (a 5 mJ margin is not exceeded).
- **Removed contact**: an SDF without the plateau collisions is refused before simulating (the tibia
  would hang on its ligaments and no monitor would notice).
- **Malformed data files** (`tests/test_robustness.py`, anatomy copies found through
  `$KNEE_DRAKE_SDF_PATH`): ligaments.csv with wrong columns, text in a number, empty, header only,
  truncated mid-row, an attachment point outside its bone's mesh bounding box (+10 mm; the tibial box
  is the union of tibia and fibula); contact.yaml without `reference_point_mm`, not YAML, empty;
  body.yaml not a mapping; a truncated, empty or missing .obj mesh; a truncated SDF (Drake's parser
  error is rephrased naming the file); an SDF without the `tibia` link. Each gives exit code 2 and
  one `error: <file>: ...` line, no traceback.
- **Atomic run folders**: a real `knee-drake run` killed with SIGKILL mid-simulation leaves no
  folder; killed while writing leaves only a `<out>.tmp-<pid>` sibling (never a folder that looks
  complete); running again succeeds.
- **Reproducibility**: two `knee-drake run`s in separate processes write byte-identical
  `timeseries.csv`; `knee-drake rerun RUN_DIR` reproduces `timeseries.csv`, `summary.json` and
  `scenario.yaml` byte for byte.

## Known gaps

- A ligaments.csv cut inside a row's last (free-text) column is still a valid file with fewer
  bundles; it cannot be told from an intentionally shorter file.
- Point-contact elastic energy is not part of the energy monitor's total (the penalty layer is thin);
  the monitor is off whenever external work is done (drawer loads, quadriceps), so a drawer run is
  guarded by the other four monitors only.
- `finite_state` is hard to reach from a scenario (Drake itself refuses NaN forces first, which is
  reported as `simulation failed at t = ...`); it is tested on a context directly.
- The gait readers' malformed .mot/.trc cases live in `tests/test_gait.py` (counted above when that
  file records them).
- Only .obj meshes are pre-checked; a malformed .vtk (hydroelastic) mesh is left to Drake's own error,
  rephrased with the SDF's name.
"""


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--write", action="store_true", help=f"rewrite {DOC.relative_to(REPO)}")
    args = ap.parse_args(argv)
    counts, result = run_counts()
    print(counts)
    print(f"pytest: {result}")
    if args.write:
        DOC.write_text(DOC_TEMPLATE.format(
            when=dt.datetime.now(dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            files=", ".join(f"`{f}`" for f in test_files()), counts=counts, result=result), encoding="utf-8")
        print(f"wrote {DOC}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
