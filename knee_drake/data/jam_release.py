"""OpenSim-JAM's released example results (github clnsmith/opensim-jam, commit fb77705, the 2020
beta), read from a local mirror of that repository when one is present (SI: s, rad, m).

Why: its examples ran JAM's ForsimTool on exactly our shared lenhart2015.osim (its
``opensim-jam-release/models/lenhart2015/lenhart2015.osim`` equals ours after CRLF -> LF), so its
time series are the like-for-like reference of our JAM-protocol scenarios. The files are fetched
data: never committed. The few values the scenario summaries compare with are committed as
targets (``knee_drake.data.targets``, ``jam_release_pf_*``) with their provenance; tools and tests
that need the whole series call :func:`read_sto` and say so when the mirror is absent (CI).

The mirror: ``$KNEE_DRAKE_JAM_MIRROR`` (a bare git directory of that repository), else
:data:`DEFAULT_MIRROR`.
"""

from __future__ import annotations

import os
import subprocess
import tempfile
from pathlib import Path

from knee_drake.data.gait_data import Table, read_mot
from knee_drake.errors import KneeDrakeError

__all__ = ["COMMIT", "DEFAULT_MIRROR", "PASSIVE_FLEXION_STATES", "REPOSITORY", "mirror", "read_bytes", "read_sto", "read_text"]

REPOSITORY = "github.com/clnsmith/opensim-jam"
#: The commit whose files the targets were read from.
COMMIT = "fb777056217ec60e8eb2eedc93fefa5a6e4885e0"
DEFAULT_MIRROR = "/work/.mirror/clnsmith+opensim-jam/repo"
#: The passive-flexion example's ForsimTool states (lenhart2015.osim; see scenarios/passive_flexion_jam_release.yaml).
PASSIVE_FLEXION_STATES = "opensim-jam-release/examples/passive_flexion/results/forsim/passive_flexion_states.sto"
#: Its ForceReporter output (every force element's force, N or N·m, against time).
PASSIVE_FLEXION_FORCES = "opensim-jam-release/examples/passive_flexion/results/forsim/passive_flexion_ForceReporter_forces.sto"
#: The anterior-laxity example's ForsimTool states and forces, healthy (lenhart2015.osim) and ACL-deficient
#: (lenhart2015_acld.osim); scenarios/drawer_jam_release.yaml.
ANTERIOR_LAXITY_STATES = "opensim-jam-release/examples/anterior_laxity/results/forsim/anterior_laxity_states.sto"
ANTERIOR_LAXITY_FORCES = "opensim-jam-release/examples/anterior_laxity/results/forsim/anterior_laxity_ForceReporter_forces.sto"
ANTERIOR_LAXITY_ACLD_STATES = "opensim-jam-release/examples/anterior_laxity/results/forsim_acld/anterior_laxity_acld_states.sto"
ANTERIOR_LAXITY_ACLD_FORCES = ("opensim-jam-release/examples/anterior_laxity/results/forsim_acld/"
                               "anterior_laxity_acld_ForceReporter_forces.sto")
#: The model file the passive-flexion and healthy anterior-laxity examples ran (= the shared lenhart2015.osim).
LENHART2015_OSIM = "opensim-jam-release/models/lenhart2015/lenhart2015.osim"
#: Its prescribed input (knee_flex_r, pelvis_tilt in deg against time).
PASSIVE_FLEXION_INPUT = "opensim-jam-release/examples/passive_flexion/inputs/prescribed_coordinates.sto"


def mirror() -> Path | None:
    """The mirror's git directory, or None when it is absent or does not hold :data:`COMMIT`."""
    path = Path(os.environ.get("KNEE_DRAKE_JAM_MIRROR", DEFAULT_MIRROR))
    if not path.is_dir():
        return None
    ok = subprocess.run(["git", "-C", str(path), "cat-file", "-e", f"{COMMIT}^{{commit}}"], capture_output=True)
    return path if ok.returncode == 0 else None


def read_bytes(path_in_repo: str) -> bytes | None:
    """The bytes of ``path_in_repo`` at :data:`COMMIT` (e.g. a released figure); None without a mirror."""
    root = mirror()
    if root is None:
        return None
    res = subprocess.run(["git", "-C", str(root), "show", f"{COMMIT}:{path_in_repo}"], capture_output=True)
    if res.returncode != 0:
        raise KneeDrakeError(f"{REPOSITORY}@{COMMIT[:7]}: no file {path_in_repo!r} "
                             f"({res.stderr.decode(errors='replace').strip()})")
    return res.stdout


def read_text(path_in_repo: str) -> str | None:
    """The text of ``path_in_repo`` at :data:`COMMIT` (CRLF line ends removed); None without a mirror."""
    data = read_bytes(path_in_repo)
    return None if data is None else data.replace(b"\r\n", b"\n").decode()


def read_sto(path_in_repo: str) -> Table | None:
    """The .sto/.mot file ``path_in_repo`` at :data:`COMMIT`, read by
    :func:`knee_drake.data.gait_data.read_mot` (CRLF line ends removed); None without a mirror."""
    text = read_text(path_in_repo)
    if text is None:
        return None
    with tempfile.TemporaryDirectory() as tmp:
        f = Path(tmp) / Path(path_in_repo).name
        f.write_text(text)
        table = read_mot(f)
    table.path = f"{REPOSITORY}@{COMMIT[:7]}:{path_in_repo}"
    return table
