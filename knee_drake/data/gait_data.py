"""Readers for recorded gait data in OpenSim's text formats.

- ``.mot`` / ``.sto`` (motion / storage): a header of ``key=value`` lines (``nRows``, ``nColumns``,
  ``inDegrees``, ...) and free text, closed by a line ``endheader``; then one line of tab-separated
  column labels (``time`` first) and the numeric rows. :func:`read_mot` returns a :class:`Table`.
  Angles stay in the file's unit; ``Table.in_degrees`` says which, and :meth:`Table.radians`
  converts the rotational columns of an ``inDegrees=yes`` file.
- ``.trc`` (track row column, motion capture markers): line 1 ``PathFileType``; line 2 the keys
  (``DataRate CameraRate NumFrames NumMarkers Units ...``), line 3 their values; line 4
  ``Frame# Time`` and the marker names (each spans 3 columns); line 5 the ``X1 Y1 Z1 ...`` labels;
  then the rows ``frame time x y z ...``. :func:`read_trc` returns a :class:`MarkerData`
  (positions in the file's unit; :meth:`MarkerData.positions_m` converts to metres).

Every problem (missing file, no ``endheader``, a row with the wrong number of values, a non-numeric
value, a header count that disagrees with the data) raises :class:`KneeDrakeError` naming the file
and the line.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from knee_drake.errors import KneeDrakeError

#: Column-name fragments that mark a translational (not rotational) coordinate in an IK file.
#: subject01's body mass (kg): the OpenSim gait2354 example subject the walking data belong to
#: (../shared/data/README.md; sdf/fullbody/README.md).
SUBJECT01_MASS_KG = 72.6
_TRANSLATION_MARKERS = ("_tx", "_ty", "_tz")
_LENGTH_UNITS = {"m": 1.0, "mm": 1e-3, "cm": 1e-2, "dm": 0.1}


@dataclass
class Table:
    """A ``.mot``/``.sto`` file: ``data`` is (n_rows, n_columns) with ``time`` in column 0."""

    path: str
    columns: list[str]
    data: np.ndarray
    header: dict[str, str] = field(default_factory=dict)
    title: str = ""
    in_degrees: bool = False

    @property
    def time(self) -> np.ndarray:
        return self.data[:, 0]

    def column(self, name: str) -> np.ndarray:
        try:
            return self.data[:, self.columns.index(name)]
        except ValueError:
            raise KneeDrakeError(f"{self.path}: no column {name!r}; columns: {', '.join(self.columns)}") from None

    def __getitem__(self, name: str) -> np.ndarray:
        return self.column(name)

    def __contains__(self, name: str) -> bool:
        return name in self.columns

    def radians(self, name: str) -> np.ndarray:
        """Column ``name`` of a coordinate file in SI: rotational coordinates in rad (converted when
        the file says ``inDegrees=yes``), translations (``*_tx/_ty/_tz``) unchanged (m)."""
        col = self.column(name)
        if self.in_degrees and not any(name.endswith(m) for m in _TRANSLATION_MARKERS):
            return np.radians(col)
        return col.copy()

    def interpolate(self, name: str, t) -> np.ndarray:
        return np.interp(t, self.time, self.column(name))


@dataclass
class MarkerData:
    """A ``.trc`` file: ``positions`` is (n_frames, n_markers, 3) in ``units``."""

    path: str
    markers: list[str]
    frames: np.ndarray
    time: np.ndarray
    positions: np.ndarray
    units: str
    data_rate_hz: float
    metadata: dict[str, str] = field(default_factory=dict)

    def marker(self, name: str) -> np.ndarray:
        try:
            return self.positions[:, self.markers.index(name), :]
        except ValueError:
            raise KneeDrakeError(f"{self.path}: no marker {name!r}; markers: {', '.join(self.markers)}") from None

    def positions_m(self) -> np.ndarray:
        unit = self.units.strip().lower()
        if unit not in _LENGTH_UNITS:
            raise KneeDrakeError(f"{self.path}: unknown length unit {self.units!r} (known: {', '.join(_LENGTH_UNITS)})")
        return self.positions * _LENGTH_UNITS[unit]


def _read_lines(path) -> tuple[str, list[str]]:
    p = Path(path)
    if not p.is_file():
        raise KneeDrakeError(f"{p}: gait data file not found")
    try:
        text = p.read_text(encoding="utf-8", errors="strict")
    except (OSError, UnicodeDecodeError) as e:
        raise KneeDrakeError(f"{p}: cannot read ({e})") from None
    return str(p), text.splitlines()


def _numbers(fields: list[str], source: str, lineno: int) -> list[float]:
    out = []
    for j, f in enumerate(fields):
        try:
            x = float(f)
        except ValueError:
            raise KneeDrakeError(f"{source}: line {lineno}: value {j + 1} {f!r} is not a number") from None
        if not np.isfinite(x):
            raise KneeDrakeError(f"{source}: line {lineno}: value {j + 1} {f!r} is not finite")
        out.append(x)
    return out


#: Parsed tables by (path, text): one gait run reads the same few files ~100 times (events, foot
#: loads, continuation, COM rules: ~5 s of float parsing on gait_acl); reading the text is cheap.
_MOT_CACHE: dict[tuple, Table] = {}
_MOT_CACHE_MAX = 16


def _parsed_once(cache: dict, path, parse):
    """``parse(source, lines)`` of the file at ``path``, from ``cache`` when the same text at the
    same path was parsed before (the cache keeps at most ``_MOT_CACHE_MAX`` entries, oldest out)."""
    source, lines = _read_lines(path)
    key = (source, hash(tuple(lines)))
    cached = cache.get(key)
    if cached is None:
        cached = parse(source, lines)
        if len(cache) >= _MOT_CACHE_MAX:
            cache.pop(next(iter(cache)))
        cache[key] = cached
    return cached


def read_mot(path) -> Table:
    """Read an OpenSim ``.mot`` or ``.sto`` file (see the module docstring). The same text at the
    same path is parsed once; every call returns its own copy."""
    cached = _parsed_once(_MOT_CACHE, path, _parse_mot)
    return Table(path=cached.path, columns=list(cached.columns), data=cached.data.copy(), header=dict(cached.header),
                 title=cached.title, in_degrees=cached.in_degrees)


def _parse_mot(source: str, lines: list[str]) -> Table:
    end = next((i for i, ln in enumerate(lines) if ln.strip().lower() == "endheader"), None)
    if end is None:
        raise KneeDrakeError(f"{source}: no 'endheader' line: not an OpenSim .mot/.sto file")
    header: dict[str, str] = {}
    title = lines[0].strip() if end > 0 and "=" not in lines[0] else ""
    for ln in lines[:end]:
        if "=" in ln:
            k, v = ln.split("=", 1)
            header[k.strip()] = v.strip()
    in_deg = header.get("inDegrees", "no").strip().lower()
    if in_deg not in ("yes", "no"):
        raise KneeDrakeError(f"{source}: inDegrees={header['inDegrees']!r}: expected yes or no")
    i = end + 1
    while i < len(lines) and not lines[i].strip():
        i += 1
    if i >= len(lines):
        raise KneeDrakeError(f"{source}: no column labels after 'endheader' (truncated file?)")
    columns = lines[i].split()
    if not columns:
        raise KneeDrakeError(f"{source}: line {i + 1}: empty column-label line")
    if columns[0].lower() != "time":
        raise KneeDrakeError(f"{source}: line {i + 1}: the first column must be 'time', got {columns[0]!r}")
    if len(set(columns)) != len(columns):
        dup = sorted({c for c in columns if columns.count(c) > 1})
        raise KneeDrakeError(f"{source}: line {i + 1}: duplicate column labels {dup}")
    rows = []
    for k in range(i + 1, len(lines)):
        fields = lines[k].split()
        if not fields:
            continue
        if len(fields) != len(columns):
            raise KneeDrakeError(f"{source}: line {k + 1}: {len(fields)} values, expected {len(columns)} "
                                 f"(one per column label; truncated or malformed row)")
        rows.append(_numbers(fields, source, k + 1))
    if not rows:
        raise KneeDrakeError(f"{source}: no data rows (truncated file?)")
    data = np.array(rows, dtype=float)
    for key, n in (("nRows", data.shape[0]), ("nColumns", data.shape[1])):
        if key in header:
            try:
                declared = int(header[key])
            except ValueError:
                raise KneeDrakeError(f"{source}: header {key}={header[key]!r} is not an integer") from None
            if declared != n:
                raise KneeDrakeError(f"{source}: header says {key}={declared} but the file has {n} "
                                     f"(truncated or malformed file)")
    if np.any(np.diff(data[:, 0]) < 0):
        k = int(np.argmax(np.diff(data[:, 0]) < 0)) + 1
        raise KneeDrakeError(f"{source}: time decreases at data row {k + 1}")
    return Table(path=source, columns=columns, data=data, header=header, title=title, in_degrees=in_deg == "yes")


_TRC_CACHE: dict[tuple, MarkerData] = {}


def read_trc(path) -> MarkerData:
    """Read a ``.trc`` marker file (see the module docstring). The same text at the same path is
    parsed once (a gait run reads its marker file ~10 times); every call returns its own copy."""
    cached = _parsed_once(_TRC_CACHE, path, _parse_trc)
    return MarkerData(path=cached.path, markers=list(cached.markers), frames=cached.frames.copy(),
                      time=cached.time.copy(), positions=cached.positions.copy(), units=cached.units,
                      data_rate_hz=cached.data_rate_hz, metadata=dict(cached.metadata))


def _parse_trc(source: str, lines: list[str]) -> MarkerData:
    if len(lines) < 6:
        raise KneeDrakeError(f"{source}: {len(lines)} lines: a .trc needs 5 header lines and data (truncated file?)")
    if not lines[0].startswith("PathFileType"):
        raise KneeDrakeError(f"{source}: line 1 must start with 'PathFileType' (not a .trc file)")
    keys = lines[1].split("\t")
    values = lines[2].split("\t")
    keys = [k.strip() for k in keys if k.strip()]
    values = [v.strip() for v in values if v.strip()]
    if len(keys) != len(values):
        raise KneeDrakeError(f"{source}: lines 2-3: {len(keys)} header keys but {len(values)} values")
    meta = dict(zip(keys, values))
    for key in ("DataRate", "NumFrames", "NumMarkers", "Units"):
        if key not in meta:
            raise KneeDrakeError(f"{source}: line 2: header key {key!r} missing")
    try:
        rate = float(meta["DataRate"])
        n_frames = int(meta["NumFrames"])
        n_markers = int(meta["NumMarkers"])
    except ValueError:
        raise KneeDrakeError(f"{source}: line 3: DataRate/NumFrames/NumMarkers must be numbers, got "
                             f"{meta['DataRate']!r}/{meta['NumFrames']!r}/{meta['NumMarkers']!r}") from None
    names = [n.strip() for n in lines[3].split("\t")]
    if len(names) < 2 or names[0] != "Frame#" or names[1] != "Time":
        raise KneeDrakeError(f"{source}: line 4 must start with 'Frame#' and 'Time'")
    markers = [n for n in names[2:] if n]
    if len(markers) != n_markers:
        raise KneeDrakeError(f"{source}: line 4 names {len(markers)} markers but NumMarkers={n_markers}")
    n_cols = 2 + 3 * n_markers
    rows = []
    for k in range(5, len(lines)):
        fields = lines[k].split("\t")
        fields = [f.strip() for f in fields]
        if not any(fields):
            continue
        # Trailing empty tabs are common; interior empty fields are missing markers (NaN).
        while fields and fields[-1] == "":
            fields.pop()
        if len(fields) > n_cols or len(fields) < 2:
            raise KneeDrakeError(f"{source}: line {k + 1}: {len(fields)} values, expected {n_cols} "
                                 f"(Frame#, Time and 3 per marker)")
        if len(fields) < n_cols:
            raise KneeDrakeError(f"{source}: line {k + 1}: {len(fields)} values, expected {n_cols} "
                                 f"(truncated or malformed row)")
        row = []
        for j, f in enumerate(fields):
            if f == "" and j >= 2:
                row.append(np.nan)
                continue
            try:
                row.append(float(f))
            except ValueError:
                raise KneeDrakeError(f"{source}: line {k + 1}: value {j + 1} {f!r} is not a number") from None
        rows.append(row)
    if not rows:
        raise KneeDrakeError(f"{source}: no data rows (truncated file?)")
    data = np.array(rows, dtype=float)
    if data.shape[0] != n_frames:
        raise KneeDrakeError(f"{source}: header says NumFrames={n_frames} but the file has {data.shape[0]} "
                             f"rows (truncated or malformed file)")
    return MarkerData(path=source, markers=markers, frames=data[:, 0].astype(int), time=data[:, 1],
                      positions=data[:, 2:].reshape(data.shape[0], n_markers, 3), units=meta["Units"],
                      data_rate_hz=rate, metadata=meta)
