"""knee_drake.model.jam_coordinates: lenhart2015.osim's knee_r CustomJoint coordinates (rad, m) from
the femur->tibia pose and back, checked against OpenSim 4.6 loading the shared file."""

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

from opensim_python import osim_python

from knee_drake.model.jam_coordinates import knee_r_coordinates, knee_r_pose

REPO = Path(__file__).resolve().parents[1]
OSIM = Path("/work/shared/data/lenhart2015/lenhart2015.osim")
#: Poses (flex, add, rot rad; tx, ty, tz m): large enough that a wrong order or sign shows.
POSES = [(0.4363, 0.05, -0.1, 0.007, -0.004, 0.002),
         (1.2, -0.08, 0.3, -0.02, 0.01, -0.005),
         (-0.1, 0.2, -0.4, 0.0, 0.0, 0.0)]


def test_round_trip_and_known_signs():
    for q in POSES:
        R, p = knee_r_pose(*q)
        np.testing.assert_allclose(knee_r_coordinates(R, p), q, atol=1e-12)
    # knee_flex_r > 0 turns the tibia about -z of the femur: its long axis (y) swings to -x (posterior)
    R, _ = knee_r_pose(np.pi / 2, 0, 0, 0, 0, 0)
    np.testing.assert_allclose(R @ [0.0, 1.0, 0.0], [1.0, 0.0, 0.0], atol=1e-12)
    # vectorised
    Rs, ps = zip(*(knee_r_pose(*q) for q in POSES))
    np.testing.assert_allclose(knee_r_coordinates(np.array(Rs), np.array(ps)), POSES, atol=1e-12)


CHILD = r"""
import json, sys, tempfile
sys.path.insert(0, sys.argv[3])
import numpy as np, opensim as osim
from muscle_paths_opensim import stripped_model
job = json.load(open(sys.argv[1]))
with tempfile.TemporaryDirectory() as tmp:
    model = osim.Model(stripped_model(job["osim"], tmp))
state = model.initSystem()
cs = model.getCoordinateSet()
names = ["knee_flex_r", "knee_add_r", "knee_rot_r", "knee_tx_r", "knee_ty_r", "knee_tz_r"]
out = []
for q in job["poses"]:
    for n, v in zip(names, q):
        cs.get(n).setValue(state, v, False)
    model.realizePosition(state)
    F = model.getBodySet().get("femur_distal_r").getTransformInGround(state)
    T = model.getBodySet().get("tibia_proximal_r").getTransformInGround(state)
    Rm = lambda X: np.array([[X.R().asMat33().get(i, j) for j in range(3)] for i in range(3)])
    pv = lambda X: np.array([X.p().get(i) for i in range(3)])
    R_GF, R_GT = Rm(F), Rm(T)
    out.append({"R": (R_GF.T @ R_GT).tolist(), "p": (R_GF.T @ (pv(T) - pv(F))).tolist()})
json.dump(out, open(sys.argv[2], "w"))
"""


@pytest.mark.skipif(osim_python() is None, reason="opensim not importable here and no KNEE_DRAKE_OSIM_PYTHON "
                    "(or /work/osim_venv) with it: the map is checked by its round trip only")
@pytest.mark.skipif(not OSIM.is_file(), reason="lenhart2015.osim not present (shared data set)")
def test_matches_opensim_knee_r():
    with tempfile.TemporaryDirectory() as tmp:
        job, out = Path(tmp) / "job.json", Path(tmp) / "out.json"
        job.write_text(json.dumps({"osim": str(OSIM), "poses": POSES}))
        subprocess.run([osim_python(), "-c", CHILD, str(job), str(out), str(REPO / "benchmarks")], check=True,
                       cwd=tmp, capture_output=True)
        res = json.loads(out.read_text())
    for q, r in zip(POSES, res):
        R, p = knee_r_pose(*q)
        np.testing.assert_allclose(R, r["R"], atol=1e-9)
        np.testing.assert_allclose(p, r["p"], atol=1e-9)
        np.testing.assert_allclose(knee_r_coordinates(np.array(r["R"]), np.array(r["p"])), q, atol=1e-9)
