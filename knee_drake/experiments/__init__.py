"""The experiment registry.

Each experiment is one module (``knee_drake.experiments.<name>``, or a package's entry module such
as ``knee_drake.gait.experiment`` or ``knee_drake.experiments.drawer.experiment``) defining::

    def run(scenario: knee_drake.config.scenario.Scenario,
            progress: knee_drake.experiments.result.Progress | None = None) -> knee_drake.experiments.result.ExperimentResult

``run`` reads its own section of the scenario (e.g. ``scenario.passive_flexion``), calls
``progress(fraction, message)`` now and then if ``progress`` is given, raises
``SimulationFailed(message, partial=timeseries_so_far)`` when the simulation diverges, and
returns an ``ExperimentResult``. To add one: write the module and add a line to
``EXPERIMENTS`` below. A scenario names it with ``experiment: <name>``.

Modules are imported only when used (``get_experiment``), so listing and validating
scenarios stays fast and a broken experiment cannot break the others.
"""

from __future__ import annotations

import importlib

from knee_drake.errors import KneeDrakeError

EXPERIMENTS: dict[str, str] = {
    "passive_flexion": "knee_drake.experiments.passive_flexion",
    "drawer": "knee_drake.experiments.drawer.experiment",
    "constraint_trace": "knee_drake.experiments.constraint_trace",
    "model_comparison": "knee_drake.experiments.model_comparison",
    "gait": "knee_drake.gait.experiment",
    "extension": "knee_drake.experiments.extension",
}


def get_experiment(name: str):
    """Return the ``run(scenario, progress=None) -> ExperimentResult`` of experiment ``name``."""
    if name not in EXPERIMENTS:
        raise KneeDrakeError(f"experiment: unknown experiment {name!r}; known: "
                             f"{', '.join(sorted(EXPERIMENTS)) or '(none)'}")
    module_path = EXPERIMENTS[name]
    try:
        module = importlib.import_module(module_path)
    except ModuleNotFoundError as e:
        if e.name and module_path.startswith(e.name):
            raise KneeDrakeError(f"experiment: {name!r} is registered as {module_path}, "
                                 f"which is not installed yet") from None
        raise
    run = getattr(module, "run", None)
    if not callable(run):
        raise KneeDrakeError(f"experiment: module {module_path} has no run(scenario, progress)")
    return run
