"""What an experiment returns (:class:`ExperimentResult`) and the ``progress`` callback it is given;
defined here, below the run folder (``knee_drake.app.runs``) that writes it, so experiments need not import the app."""

import dataclasses as dc
import typing

import numpy as np


class Progress(typing.Protocol):
    """What experiments receive as ``progress``: a callable taking the fraction done
    (0..1) and a short message. Experiments call it at most every few percent; it must
    be cheap and must not raise. ``None`` means no progress reporting."""

    def __call__(self, fraction: float, message: str = "") -> None: ...


@dc.dataclass
class ExperimentResult:
    """What every experiment's ``run`` returns."""

    # Column name (with unit suffix, e.g. "flexion_deg") -> 1-D array; all the same length.
    timeseries: dict[str, np.ndarray] = dc.field(default_factory=dict)
    # JSON-able summary; "comparisons" holds a list of knee_drake.data.targets.compare rows.
    summary: dict = dc.field(default_factory=dict)
    # File stem -> matplotlib Figure, written as <stem>.png.
    figures: dict = dc.field(default_factory=dict)
    # Meshcat.StaticHtml() text, written as replay.html.
    replay_html: str | None = None
    # Relative file name -> text or bytes.
    extra_files: dict[str, str | bytes] = dc.field(default_factory=dict)
