"""Reading the committed tetrahedral meshes (legacy-ASCII VTK, as TetGen's output is written by the
tools and as Drake reads it for compliant hydroelastic geometry)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from knee_drake.errors import KneeDrakeError

__all__ = ["read_vtk_tets"]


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
