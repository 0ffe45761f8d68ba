"""One run path: validate a scenario, run its experiment, write its run folder.

The CLI (``run``, ``rerun``), the sweeps (one call per case, in worker processes) and the report
(its scenarios) all call :func:`run_scenario`, so a run folder means the same whoever wrote it
(layout and STATUS rules: :mod:`knee_drake.app.runs`)."""

from __future__ import annotations

import time
from pathlib import Path

from knee_drake.app.runs import run_folder, write_failed_run
from knee_drake.app.scenarios import validate_scenario
from knee_drake.experiments import get_experiment


def run_scenario(scenario, out_dir, progress=None, force: bool = False, *, source: str = "scenario",
                 command: list[str] | None = None, record_invalid: bool = False) -> Path:
    """Validate ``scenario``, run its experiment and write the run folder ``out_dir``.

    Returns the completed folder (STATUS ``COMPLETE``). ``progress`` is the experiment's
    ``progress(fraction, message)`` (or None); it gets 1.0 when the experiment returns.

    Failures propagate after the folder is marked (:func:`knee_drake.app.runs.run_folder`):
    ``SimulationFailed`` or any other error in the run -> ``FAILED: <message>`` (with the partial
    time series), KeyboardInterrupt / SIGTERM -> ``INCOMPLETE``. An invalid scenario
    (``KneeDrakeError`` from validation, unknown experiment) raises before any folder is made,
    unless ``record_invalid`` (the sweeps: every case leaves a folder), which writes a
    ``FAILED`` folder first. An existing ``out_dir`` is refused unless ``force``. ``command`` is
    recorded in metadata.json (default ``sys.argv``); ``source`` names the scenario in messages.
    """
    out_dir = Path(out_dir)
    t0 = time.perf_counter()
    try:
        validate_scenario(scenario, source=source)
        run = get_experiment(scenario.experiment)
    except Exception as e:
        if record_invalid:
            try:
                write_failed_run(scenario, e, None, out_dir, force=force,
                                 wall_time_s=time.perf_counter() - t0, command=command)
            except Exception:  # noqa: BLE001 - the validation error is what the caller needs
                pass
        raise
    with run_folder(out_dir, scenario, force=force, command=command) as folder:
        result = run(scenario, progress)
        if progress is not None:
            progress(1.0)
        return folder.complete(result)
