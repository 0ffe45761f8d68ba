"""OpenSim's Millard 2012 curve values on a grid, the reference of tests/test_muscle_millard2012.py.

    /work/osim_venv/bin/python tools/millard2012_opensim_table.py [OUT.csv]

Runs in an interpreter with ``opensim`` (4.6; a separate venv from Drake's). Curves as
lenhart2015.osim's Millard2012EquilibriumMuscle has them: OpenSim's default FiberForceLengthCurve and
ForceVelocityCurve, ActiveForceLengthCurve with minimum_value 0 (the .osim's value; set through
setMinValue, which rebuilds the curve). Writes normalised fibre length / speed and the three values;
default OUT: tests/references/millard2012_curves_opensim.csv.
"""

import sys
from pathlib import Path

import numpy as np
import opensim as osim

OUT = Path(sys.argv[1]) if len(sys.argv) > 1 else Path(__file__).resolve().parents[1] / \
    "tests/references/millard2012_curves_opensim.csv"


def main():
    fp, fa, fv = osim.FiberForceLengthCurve(), osim.ActiveForceLengthCurve(), osim.ForceVelocityCurve()
    fa.setMinValue(0.0)
    x = np.round(np.linspace(0.3, 2.0, 341), 6)  # normalised fibre length, step 0.005
    v = np.round(np.linspace(-1.2, 1.2, 341), 6)  # normalised fibre speed (lengthening +)
    with open(OUT, "w") as f:
        f.write(f"# OpenSim {osim.GetVersionAndDate()}: Millard 2012 curves as in lenhart2015.osim "
                "(tools/millard2012_opensim_table.py)\n")
        f.write("l_norm,active_force_length,passive_force_length,v_norm,force_velocity\n")
        for a, b in zip(x, v):
            f.write(f"{a:.6f},{fa.calcValue(a):.17g},{fp.calcValue(a):.17g},{b:.6f},{fv.calcValue(b):.17g}\n")


if __name__ == "__main__":
    main()
