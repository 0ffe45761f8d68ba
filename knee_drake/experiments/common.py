"""Analysis shared by the experiments: results resampled on a flexion grid, isometry."""

from __future__ import annotations

import numpy as np


def analysis_on_flexion_grid(table: dict, mask, step_deg: float = 1.0, max_deg: float = 90.0) -> dict:
    """Every column of ``table`` (restricted to ``mask``) resampled on a flexion grid
    0, step, … up to min(max_deg, reached flexion). Flexion is made monotone first (running
    maximum) so a small back-swing does not fold the curves."""
    flex = np.maximum.accumulate(np.asarray(table["flexion_deg"])[mask])
    keep = np.concatenate([[True], np.diff(flex) > 1e-6])
    flex = flex[keep]
    top = min(max_deg, float(flex[-1]))
    start = max(0.0, float(flex[0]))
    grid = np.arange(np.ceil(start / step_deg) * step_deg, top + 1e-9, step_deg)
    if len(grid) == 0 or top - grid[-1] > 1e-6:  # end on the last angle reached
        grid = np.append(grid, top)
    out = {"flexion_deg": grid}
    for name, col in table.items():
        if name == "flexion_deg":
            continue
        out[name] = np.interp(grid, flex, np.asarray(col)[mask][keep])
    return out


def isometry_table(grid: dict, names, tolerance: float = 0.05) -> dict:
    """Relative length L(θ)/L(first grid angle) of each bundle over the grid; a bundle is
    isometric when it stays within ±``tolerance`` (thesis §3.1: ±0.05)."""
    result = {}
    for name in names:
        length = grid[f"length_{name}_mm"]
        rel = length / length[0]
        result[name] = {"reference_length_mm": float(length[0]),
                        "min_relative_length": float(np.min(rel)), "max_relative_length": float(np.max(rel)),
                        "isometric": bool(np.all(np.abs(rel - 1.0) <= tolerance))}
    return result
