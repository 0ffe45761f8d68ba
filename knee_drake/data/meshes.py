"""Reading the committed tetrahedral meshes (legacy-ASCII VTK, as TetGen's output is written by the
tools and as Drake reads it for compliant hydroelastic geometry)."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np

from knee_drake.errors import KneeDrakeError

__all__ = ["read_vtk_tets", "boundary_faces", "obj_vertex_box_if_clean"]


def read_vtk_tets(path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(points (n, 3), tets (m, 4) vertex indices, cell types (m,))`` of a legacy-ASCII VTK
    unstructured grid (units as stored: the committed meshes are in metres). Raises
    KneeDrakeError naming the file when a cell is not a tetrahedron (VTK type 10)."""
    tok = Path(path).read_text().split()
    i = tok.index("POINTS")
    n = int(tok[i + 1])
    pts = np.array(tok[i + 3:i + 3 + 3 * n], dtype=float).reshape(n, 3)
    j = tok.index("CELLS")
    m = int(tok[j + 1])
    cells = np.array(tok[j + 3:j + 3 + 5 * m], dtype=np.int64).reshape(m, 5)
    types = np.full(m, 10, dtype=int)
    if "CELL_TYPES" in tok:
        k = tok.index("CELL_TYPES")
        types = np.array(tok[k + 2:k + 2 + m], dtype=int)
    if not np.all(cells[:, 0] == 4):
        raise KneeDrakeError(f"{path}: only tetrahedra expected (a cell has {set(cells[:, 0]) - {4}} vertices)")
    return pts, cells[:, 1:], types


def boundary_faces(tets: np.ndarray) -> np.ndarray:
    """The boundary triangles (k, 3) of a tet mesh ``tets`` (m, 4) vertex indices: the faces that
    belong to exactly one tetrahedron, with the vertex order of the tet they come from."""
    f = np.vstack([tets[:, [0, 1, 2]], tets[:, [0, 1, 3]], tets[:, [0, 2, 3]], tets[:, [1, 2, 3]]])
    s = np.sort(f, axis=1)
    _, idx, cnt = np.unique(s, axis=0, return_index=True, return_counts=True)
    return f[idx[cnt == 1]]


# A vertex line "v x y z [...]" exactly as the tools write it; any other spelling of a "v" line
# sends the caller to its line-by-line reader.
_V_ANY = re.compile(rb"^[ \t]*v(?=\s|$)", re.M)
_V_LINE = re.compile(rb"^v[ \t]+(\S+)[ \t]+(\S+)[ \t]+(\S+)", re.M)
_F_FIRST = re.compile(rb"^f[ \t]", re.M)


def obj_vertex_box_if_clean(data: bytes):
    """``(min, max)`` corners (file units) of a Wavefront .obj's vertices, computed in bulk, or
    None unless the file is plainly valid as the tools write it: UTF-8, every vertex line three
    finite numbers, then only triangle lines "f i j k" with indices 1..(number of vertices).
    None means "read it line by line" (build.knee.obj_bounding_box, which names a bad line);
    for a file accepted here that reader gives the same box."""
    try:
        data.decode("utf-8", errors="strict")
    except UnicodeDecodeError:
        return None
    first = _F_FIRST.search(data)
    if first is None:
        return None
    head, tail = data[:first.start()], data[first.start():]
    verts, faces = _V_LINE.findall(head), tail.split()
    n = len(faces) // 4  # one "f i j k" per line: as many line-start f's as non-empty lines and f tokens
    if (not verts or len(verts) != len(_V_ANY.findall(head)) or len(faces) != 4 * n or faces[::4].count(b"f") != n
            or len(_F_FIRST.findall(tail)) != n or sum(1 for ln in tail.splitlines() if ln.strip()) != n):
        return None
    try:
        v = np.array([float(t) for row in verts for t in row]).reshape(-1, 3)
        idx = np.array(faces).reshape(-1, 4)[:, 1:].astype(np.int64)
    except ValueError:
        return None
    if not np.all(np.isfinite(v)) or idx.min() < 1 or idx.max() > len(v):
        return None
    return v.min(axis=0), v.max(axis=0)
