"""Run folders: what one experiment run leaves on disk.

A run folder ``runs/<scenario name>-<YYYYmmdd-HHMMSS>/`` holds::

    scenario.yaml    the resolved scenario (every field), rerunnable as is
    metadata.json    knee_drake / drake / python versions, platform, git commit + dirty flag,
                     UTC timestamp, command line, wall time
    timeseries.csv   one header row (unit-suffixed column names), values as %.6g
    summary.json     the experiment's summary (``comparisons`` = list of targets.compare rows)
    <figure>.png     one per figure (dpi 120)
    replay.html      self-contained Meshcat replay, if recorded
    <extra files>    anything else the experiment returned
    STATUS           COMPLETE | FAILED: <message> | INCOMPLETE

Folders are written atomically: everything goes into a sibling ``<out>.tmp-<pid>`` that is
renamed to ``<out>`` at the end, so ``<out>`` either does not exist or carries a STATUS.
An existing ``<out>`` is never overwritten unless ``force=True``.

The CLI uses :func:`run_folder`::

    with run_folder(out_dir, scenario, force=False) as folder:
        result = run(scenario, progress)
        folder.complete(result)
    # KeyboardInterrupt / SIGTERM inside -> STATUS INCOMPLETE (+ folder.partial timeseries)
    # SimulationFailed or any other exception -> STATUS FAILED: <message>
"""

import contextlib
import datetime as _dt
import json
import math
import os
import platform
import shutil
import signal
import subprocess
import sys
import threading
import time
import traceback
from pathlib import Path

import numpy as np

from knee_drake.errors import KneeDrakeError
from knee_drake.experiments.result import ExperimentResult, Progress
from knee_drake.app.scenarios import scenario_to_yaml

REPO_ROOT = Path(__file__).resolve().parents[2]


class RunInterrupted(KeyboardInterrupt):
    """Raised inside :func:`run_folder` when the process receives SIGTERM."""

    def __init__(self, signum: int = signal.SIGINT):
        super().__init__(f"interrupted by signal {signum}")
        self.signum = signum


# ---------------------------------------------------------------------------
# Metadata
# ---------------------------------------------------------------------------


def _drake_version() -> str:
    try:
        import pydrake
        version = getattr(pydrake, "__version__", None)
        if version:
            return str(version)
    except ImportError:
        return "not installed"
    try:
        from importlib.metadata import version as _v
        return _v("drake")
    except Exception:  # PackageNotFoundError: a source build of drake
        return "unknown"


def _git_info() -> dict:
    def git(*args):
        return subprocess.run(["git", "-C", str(REPO_ROOT), *args], capture_output=True,
                              text=True, timeout=10)
    try:
        head = git("rev-parse", "HEAD")
        if head.returncode != 0:
            return {"commit": None, "dirty": None}
        status = git("status", "--porcelain", "--untracked-files=no")
        return {"commit": head.stdout.strip(),
                "dirty": bool(status.stdout.strip()) if status.returncode == 0 else None}
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}


def run_metadata(wall_time_s: float | None = None, command: list[str] | None = None) -> dict:
    import knee_drake
    return {
        "knee_drake_version": knee_drake.__version__,
        "drake_version": _drake_version(),
        "python": sys.version.split()[0],
        "platform": platform.platform(),
        "git": _git_info(),
        "utc_time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": list(sys.argv if command is None else command),
        "wall_time_s": wall_time_s,
    }


def default_run_dir(scenario, base="runs", now: _dt.datetime | None = None) -> Path:
    """``<base>/<scenario name>-<YYYYmmdd-HHMMSS>`` (local time; name "run" if empty)."""
    stamp = (now or _dt.datetime.now()).strftime("%Y%m%d-%H%M%S")
    return Path(base) / f"{scenario.name or 'run'}-{stamp}"


# ---------------------------------------------------------------------------
# Writers
# ---------------------------------------------------------------------------


def _jsonable(x):
    if isinstance(x, dict):
        return {str(k): _jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_jsonable(v) for v in x]
    if isinstance(x, np.ndarray):
        return _jsonable(x.tolist())
    if isinstance(x, (bool, np.bool_)):
        return bool(x)
    if isinstance(x, (int, np.integer)):
        return int(x)
    if isinstance(x, (float, np.floating)):
        x = float(x)
        return x if math.isfinite(x) else None  # strict JSON: NaN/inf -> null
    if x is None or isinstance(x, str):
        return x
    if isinstance(x, Path):
        return str(x)
    return repr(x)


def _write_json(path: Path, data) -> None:
    path.write_text(json.dumps(_jsonable(data), indent=2, allow_nan=False) + "\n",
                    encoding="utf-8")


def write_timeseries_csv(path: Path, timeseries: dict) -> None:
    """One header row, comma separated, %.6g. Columns must be 1-D and equally long."""
    names = list(timeseries)
    for n in names:
        if not n or any(c in n for c in ',"\n\r'):
            raise ValueError(f"timeseries column name {n!r} is not CSV-safe")
    cols = [np.asarray(timeseries[n], dtype=float).reshape(-1) for n in names]
    lengths = {n: len(c) for n, c in zip(names, cols)}
    if len(set(lengths.values())) > 1:
        raise ValueError(f"timeseries columns differ in length: {lengths}")
    with open(path, "w", encoding="utf-8", newline="") as f:
        f.write(",".join(names) + "\n")
        if cols:
            np.savetxt(f, np.column_stack(cols), fmt="%.6g", delimiter=",")


def _safe_relative(name: str, what: str) -> str:
    p = Path(name)
    if not name or p.is_absolute() or ".." in p.parts:
        raise ValueError(f"{what} {name!r} must be a relative path inside the run folder")
    return name


def _scenario_yaml(scenario) -> str:
    return scenario_to_yaml(scenario)


def _tmp_sibling(out_dir: Path) -> Path:
    return out_dir.with_name(f"{out_dir.name}.tmp-{os.getpid()}")


def _prepare_tmp(out_dir: Path, force: bool) -> Path:
    if out_dir.exists() and not force:
        raise KneeDrakeError(f"{out_dir}: run folder exists; choose another --out or use "
                             f"--force to replace it")
    tmp = _tmp_sibling(out_dir)
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.parent.mkdir(parents=True, exist_ok=True)
    tmp.mkdir()
    return tmp


def _commit(tmp: Path, out_dir: Path, force: bool) -> Path:
    """Rename ``tmp`` to ``out_dir``; with ``force`` an existing folder is replaced."""
    old = None
    if out_dir.exists():
        if not force:
            shutil.rmtree(tmp, ignore_errors=True)
            raise KneeDrakeError(f"{out_dir}: run folder appeared while running; result "
                                 f"discarded (use --force to replace)")
        old = out_dir.with_name(f"{out_dir.name}.old-{os.getpid()}")
        os.replace(out_dir, old)
    os.replace(tmp, out_dir)
    if old is not None:
        shutil.rmtree(old, ignore_errors=True)
    return out_dir


def _close_figure(fig) -> None:
    """Release a saved figure (pyplot keeps every open figure alive otherwise)."""
    import matplotlib.pyplot as plt

    plt.close(fig)


def _write_contents(folder: Path, scenario, result: ExperimentResult, wall_time_s,
                    command) -> None:
    (folder / "scenario.yaml").write_text(_scenario_yaml(scenario), encoding="utf-8")
    _write_json(folder / "metadata.json", run_metadata(wall_time_s, command))
    write_timeseries_csv(folder / "timeseries.csv", result.timeseries)
    _write_json(folder / "summary.json", result.summary)
    for name, fig in result.figures.items():
        _safe_relative(name, "figure name")
        fig.savefig(folder / f"{name}.png", dpi=120)
        _close_figure(fig)
    if result.replay_html is not None:
        (folder / "replay.html").write_text(result.replay_html, encoding="utf-8")
    for name, content in result.extra_files.items():
        target = folder / _safe_relative(name, "extra file")
        target.parent.mkdir(parents=True, exist_ok=True)
        if isinstance(content, bytes):
            target.write_bytes(content)
        else:
            target.write_text(str(content), encoding="utf-8")


def _status_text(status: str) -> str:
    return status.replace("\r", " ").rstrip() + "\n"


def write_run(scenario, result: ExperimentResult, out_dir, force: bool = False, *,
              wall_time_s: float | None = None, command: list[str] | None = None) -> Path:
    """Write a complete run folder atomically and return its path."""
    out_dir = Path(out_dir)
    tmp = _prepare_tmp(out_dir, force)
    try:
        _write_contents(tmp, scenario, result, wall_time_s, command)
        (tmp / "STATUS").write_text(_status_text("COMPLETE"), encoding="utf-8")
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return _commit(tmp, out_dir, force)


def _write_partial(folder: Path, scenario, status: str, partial_timeseries, error=None,
                   wall_time_s=None, command=None) -> None:
    """Best effort: a failing run must still leave its STATUS."""
    notes = []
    try:
        (folder / "scenario.yaml").write_text(_scenario_yaml(scenario), encoding="utf-8")
    except Exception as e:  # noqa: BLE001 - keep going, the STATUS matters most
        notes.append(f"scenario.yaml not written: {e}")
    try:
        _write_json(folder / "metadata.json", run_metadata(wall_time_s, command))
    except Exception as e:  # noqa: BLE001
        notes.append(f"metadata.json not written: {e}")
    if partial_timeseries:
        try:
            write_timeseries_csv(folder / "timeseries.csv", partial_timeseries)
        except Exception as e:  # noqa: BLE001
            notes.append(f"timeseries.csv not written: {e}")
    if error is not None or notes:
        lines = []
        if error is not None:
            lines.append(f"{type(error).__name__}: {error}")
            tb = "".join(traceback.format_exception(error))
            lines += ["", tb]
        lines += notes
        (folder / "error.txt").write_text("\n".join(lines) + "\n", encoding="utf-8")
    (folder / "STATUS").write_text(_status_text(status), encoding="utf-8")


def _one_line(error) -> str:
    return " ".join(str(error).split()) or type(error).__name__


def write_failed_run(scenario, error, partial_timeseries, out_dir, force: bool = False, *,
                     wall_time_s: float | None = None, command=None) -> Path:
    """Write a run folder whose STATUS is ``FAILED: <message>``, with whatever time series
    was computed (``partial_timeseries``, may be None) and ``error.txt`` (traceback)."""
    out_dir = Path(out_dir)
    tmp = _prepare_tmp(out_dir, force)
    _write_partial(tmp, scenario, f"FAILED: {_one_line(error)}", partial_timeseries, error,
                   wall_time_s, command)
    return _commit(tmp, out_dir, force)


def read_status(run_dir) -> str | None:
    p = Path(run_dir) / "STATUS"
    return p.read_text(encoding="utf-8").strip() if p.is_file() else None


# ---------------------------------------------------------------------------
# The context manager used by the CLI
# ---------------------------------------------------------------------------


class RunFolder:
    """Handle yielded by :func:`run_folder`. Set ``partial`` (a timeseries dict) to have it
    kept if the run is interrupted; call ``complete(result)`` when done."""

    def __init__(self, out_dir: Path, scenario, force: bool, command):
        self.out_dir = Path(out_dir)
        self.scenario = scenario
        self.force = force
        self.command = command
        self.partial: dict | None = None
        self.status: str | None = None
        self.path: Path | None = None
        self._t0 = time.perf_counter()

    @property
    def wall_time_s(self) -> float:
        return time.perf_counter() - self._t0

    def complete(self, result: ExperimentResult) -> Path:
        self.path = write_run(self.scenario, result, self.out_dir, force=self.force,
                              wall_time_s=self.wall_time_s, command=self.command)
        self.status = "COMPLETE"
        return self.path

    def _finish(self, status: str, partial, error=None) -> Path:
        tmp = _prepare_tmp(self.out_dir, force=True)  # existence was checked on entry
        _write_partial(tmp, self.scenario, status, partial, error, self.wall_time_s,
                       self.command)
        self.path = _commit(tmp, self.out_dir, force=True)
        self.status = status
        return self.path


@contextlib.contextmanager
def run_folder(out_dir, scenario, force: bool = False, command: list[str] | None = None):
    """Reserve ``out_dir`` for one run (refusing an existing folder unless ``force``).

    Inside, call ``folder.complete(result)``. On KeyboardInterrupt or SIGTERM the folder
    gets STATUS ``INCOMPLETE`` (and ``folder.partial``), on any other exception
    ``FAILED: <message>`` (with ``SimulationFailed.partial``); the exception propagates.
    Leaving the block without ``complete`` also marks it INCOMPLETE.
    """
    out_dir = Path(out_dir)
    if out_dir.exists() and not force:
        raise KneeDrakeError(f"{out_dir}: run folder exists; choose another --out or use "
                             f"--force to replace it")
    folder = RunFolder(out_dir, scenario, force, command)

    previous = None
    in_main = threading.current_thread() is threading.main_thread()
    if in_main:
        def _on_sigterm(signum, frame):
            raise RunInterrupted(signum)
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        yield folder
    except KeyboardInterrupt:
        folder._finish("INCOMPLETE", folder.partial)
        raise
    except BaseException as e:
        if folder.status is None:
            partial = getattr(e, "partial", None)
            folder._finish(f"FAILED: {_one_line(e)}",
                           partial if partial is not None else folder.partial, e)
        raise
    else:
        if folder.status is None:
            folder._finish("INCOMPLETE", folder.partial)
    finally:
        if in_main:
            signal.signal(signal.SIGTERM, previous)
